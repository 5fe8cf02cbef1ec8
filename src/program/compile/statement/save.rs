//! `save "<label>"`: a labelled state that another experiment may start from.

use super::*;

impl Compiler {
    /// `save "<label>"`: one label per save of a run; the solid fraction at the save, when it
    /// is known, goes with the label.
    pub(super) fn save(
        &mut self,
        stage: &mut Stage,
        label: &ast::Str,
        phi: Option<f64>,
        saves: &mut Saves,
    ) -> Option<()> {
        stage.kind = StageKind::Save;
        if label.value.trim().is_empty() {
            self.err_main(label.span, "a save label cannot be empty")
                .hint = Some("write e.g. 'save \"phi_0.6164\"'".into());
            return None;
        }
        if saves.contains_key(&label.value) {
            self.err_main(
                label.span,
                format!("the label \"{}\" is saved twice", label.value),
            )
            .hint = Some("give each save its own label".into());
            return None;
        }
        saves.insert(label.value.clone(), phi);
        stage.save_label = Some(label.value.clone());
        Some(())
    }
}
