//! The `detect` block: the transition detectors' tolerances, holds and percolation thresholds.

use super::*;

/// Percolation thresholds k a `detect` block may give (six series columns each).
pub(super) const MAX_PERCOLATION_KS: usize = 8;

impl Compiler {
    /// A dimensionless `detect` key: `Some(None)` when it is not set, `Some(Some(x))` when `ok`
    /// accepts its value, `None` (after a range error saying `expect`) when not.
    pub(super) fn detect_number(
        &mut self,
        env: &Env,
        block: Option<&ast::Block>,
        key: &str,
        ok: impl Fn(f64) -> bool,
        expect: &str,
    ) -> Option<Option<f64>> {
        let Some(v) = self.key_value(env, block, key) else {
            return Some(None);
        };
        let (x, _, sv) = self.number_of(env, key, &v, DIMLESS)?;
        if !ok(x) {
            self.range_err(key, &sv, x, expect);
            return None;
        }
        Some(Some(x))
    }

    /// The `detect` block, each key in its range; the defaults where it is silent.
    pub(super) fn detect(&mut self, env: &Env, block: Option<&ast::Block>) -> Option<DetectSpec> {
        let mut d = DetectSpec::default();
        let Some(b) = block else {
            return Some(d);
        };
        let known: Vec<&str> = DETECT_KEYS.iter().copied().chain([RETIRED_W_TOL]).collect();
        self.unknown_keys(b, &known, "detect");
        if let Some(v) = self.key_value(env, block, "p_tol") {
            d.p_tol_pa = self.positive(env, "p_tol", &v, STRESS)?;
        }
        if let Some(v) = self.key_value(env, block, "q_tol") {
            d.q_tol_pa = self.positive(env, "q_tol", &v, STRESS)?;
        }
        self.retired_w_tol(b);
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_hold",
            |x| x > 0.0 && x < 0.1,
            "above 0 and below 10 % (an extent of phi or strain, such as '0.1 %')",
        )? {
            d.w2_hold = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_hold_cycles",
            |x| x > 0.0 && x <= 1.0,
            "above 0 and at most 1 (a fraction of a load cycle)",
        )? {
            d.w2_hold_cycles = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_noise",
            |x| (0.0..1.0).contains(&x),
            "at least 0 and below 1 (a fraction of the stage's median stress increment)",
        )? {
            d.w2_noise = x;
        }
        if let Some(x) = self.detect_number(
            env,
            block,
            "w2_vanish",
            |x| x > 0.0 && x < 1.0,
            "between 0 and 1 (a fraction of the stage maximum of |W2|/|de|^2)",
        )? {
            d.w2_vanish_frac = x;
        }
        if let Some(v) = self.key_value(env, block, "persist") {
            let (x, _, sv) = self.number_of(env, "persist", &v, DIMLESS)?;
            d.persist = self.integer("persist", &sv, x, 1.0, 1e6)? as u32;
        }
        if let Some(v) = self.key_value(env, block, "percolation") {
            d.percolation_k = self.percolation(env, &v)?;
        }
        Some(d)
    }

    /// `w_tol`, replaced by `w2_hold` and `w2_noise`: an error that says so.
    fn retired_w_tol(&mut self, b: &ast::Block) {
        if let Some(e) = b.entries.iter().find(|e| e.key.name == RETIRED_W_TOL) {
            self.err_main(
                e.key.span,
                "'w_tol' is retired: the W2 detectors now use the sign of W2, held over \
             'w2_hold' of the stage coordinate, with 'w2_noise' setting which increments count",
            );
            self.hint("write for example 'w2_hold = 0.1 %' and 'w2_noise = 0.1' (or drop the line for the defaults)");
        }
    }

    /// `percolation = [k, …]`: positive thresholds, each once, at most [`MAX_PERCOLATION_KS`].
    fn percolation(&mut self, env: &Env, v: &Val) -> Option<Vec<f64>> {
        let v = self.resolve(env, v)?;
        let items = match &v.value {
            Value::List { items, .. } => items.clone(),
            Value::Scalar(s) => vec![s.clone()],
            other => {
                self.err(
                    &v.origin,
                    other.span(),
                    "percolation expects a list of k values such as '[1.0, 1.5, 2.2]'",
                );
                return None;
            }
        };
        let mut ks = Vec::new();
        for s in &items {
            let (x, sv) = self.scalar_number(env, "percolation", s, &v.origin, DIMLESS)?;
            if x <= 0.0 {
                self.range_err("percolation", &sv, x, "positive");
                return None;
            }
            self.percolation_k_fits(&ks, x, &sv)?;
            ks.push(x);
        }
        Some(ks)
    }

    /// A further percolation threshold `k`: refused when one before it names the same columns
    /// (`1` and `1.0`) or when there are already [`MAX_PERCOLATION_KS`].
    pub(super) fn percolation_k_fits(&mut self, before: &[f64], k: f64, sv: &Sv) -> Option<()> {
        let column = |k: f64| crate::output::series::percolation_columns(k)[0].clone();
        let why = if before.iter().any(|&b| column(b) == column(k)) {
            format!(
                "the percolation threshold k = {k} is given twice (column {})",
                column(k)
            )
        } else if before.len() >= MAX_PERCOLATION_KS {
            format!("at most {MAX_PERCOLATION_KS} percolation thresholds may be given")
        } else {
            return Some(());
        };
        let origin = sv.origin.clone();
        self.err(&origin, sv.scalar.span(), why).hint =
            Some("give each k once, e.g. 'percolation = [1, 1.5, 2.2]'".into());
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::program::compile::tests::*;

    #[test]
    fn w2_vanish_is_read_and_bounded() {
        let src = |v: &str| format!("{HEAD}path {{ relax; }}\ndetect {{ w2_vanish = {v} }}\n");
        let p = compile(&src("1e-2"), Path::new("t.jam")).unwrap();
        assert_eq!(p.runs[0].detect.w2_vanish_frac, 1e-2);
        let d = compile(&src("1.5"), Path::new("t.jam"))
            .unwrap_err()
            .remove(0);
        assert!(d.message.contains("w2_vanish"), "{}", d.message);
        let p = compile(&format!("{HEAD}path {{ relax; }}\n"), Path::new("t.jam")).unwrap();
        assert_eq!(p.runs[0].detect.w2_vanish_frac, 1e-3);
    }
}
