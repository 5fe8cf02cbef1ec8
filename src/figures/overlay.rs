//! Overlays of a sweep: the runs of one experiment folder on common axes, one colour per run
//! (the run id in the legend), so that seeds and swept values can be compared at a glance.
//! Written into `<experiment>/figures/` as `overlay_p_phi` (p against φ, every stage) and, per
//! stage coordinate other than φ, the coordinate's main curve: `overlay_q_eps_a` (q against
//! ε_a of the triaxial and cyclic stages) and `overlay_q_cycle` (q against the cycle count).

use plotters::style::RGBColor;

use super::canvas::{Curve, Figure, LegendEntry, Panel, Swatch};
use super::coordinate::Coordinate;
use super::plots::{per_stage_curves, KPA_PER_PA, SERIES_COLOURS};
use super::run::{Run, Stage};
use super::FigureError;

/// What one overlay draws: its file stem, title, axes, the stages it takes and its columns.
struct Overlay {
    stem: &'static str,
    title: &'static str,
    x: Coordinate,
    y_column: &'static str,
    y_label: &'static str,
    kinds: Option<&'static [&'static str]>,
}

const OVERLAYS: [Overlay; 3] = [
    Overlay {
        stem: "overlay_p_phi",
        title: "Mean stress p against φ, every run (paper Figs 5, 10)",
        x: Coordinate::Phi,
        y_column: "p",
        y_label: "mean stress p (kPa)",
        kinds: None,
    },
    Overlay {
        stem: "overlay_q_eps_a",
        title: "Deviator stress q against ε_a, every run (paper Figs 15, 22)",
        x: Coordinate::EpsAStage,
        y_column: "q",
        y_label: "deviator stress q (kPa)",
        kinds: Some(&["triaxial", "cyclic"]),
    },
    Overlay {
        stem: "overlay_q_cycle",
        title: "Deviator stress q against the cycle count, every run (paper Fig. 19)",
        x: Coordinate::Cycle,
        y_column: "q",
        y_label: "deviator stress q (kPa)",
        kinds: Some(&["cyclic"]),
    },
];

/// The colour and dash of the `i`-th run: the ten series colours, then dashed.
fn run_style(i: usize) -> (RGBColor, bool) {
    (
        SERIES_COLOURS[i % SERIES_COLOURS.len()],
        (i / SERIES_COLOURS.len()) % 2 == 1,
    )
}

/// The overlay figures of `runs` (id, run), each with at least two runs that have its data.
pub fn overlays(runs: &[(String, Run)]) -> Result<Vec<Figure>, FigureError> {
    let mut figures = Vec::new();
    for o in &OVERLAYS {
        if let Some(f) = overlay(o, runs)? {
            figures.push(f);
        }
    }
    Ok(figures)
}

fn overlay(o: &Overlay, runs: &[(String, Run)]) -> Result<Option<Figure>, FigureError> {
    let mut curves = Vec::new();
    let mut legend = Vec::new();
    for (i, (id, run)) in runs.iter().enumerate() {
        let (Some(x), Some(y)) = (
            run.series.numbers(o.x.column())?,
            run.series.numbers(o.y_column)?,
        ) else {
            continue;
        };
        let stages: Vec<&Stage> = run
            .stages
            .iter()
            .filter(|s| o.kinds.is_none_or(|k| k.contains(&s.kind.as_str())))
            .collect();
        let (colour, dashed) = run_style(i);
        let mine: Vec<Curve> = per_stage_curves(&stages, x, o.x.column_scale(), y, KPA_PER_PA)
            .into_iter()
            .filter(|c| !c.is_empty())
            .map(|c| Curve {
                label: format!("{id}, {}", c.label),
                colour,
                dashed,
                ..c
            })
            .collect();
        if mine.is_empty() {
            continue;
        }
        legend.push(LegendEntry {
            colour,
            swatch: if dashed { Swatch::Dashed } else { Swatch::Line },
            label: id.clone(),
        });
        curves.extend(mine);
    }
    if legend.len() < 2 {
        return Ok(None);
    }
    Ok(Some(Figure {
        stem: o.stem.to_string(),
        panels: vec![Panel {
            title: o.title.to_string(),
            x_label: o.x.axis_label().to_string(),
            y_label: o.y_label.to_string(),
            curves,
            legend: Some(legend),
            zero_line: o.y_column == "q",
            ..Default::default()
        }],
    }))
}
