//! Where a batch stands, for the person watching it: an overall bar (runs done / total, ETA)
//! and one bar per active run (stage, the stop condition's progress, steps per second) on a
//! terminal; nothing extra otherwise (the runs' periodic log lines stay).
//!
//! Owns: the displays of [`Progress`]. May not touch: the run itself — a run calls
//! [`Progress::update`] at most every [`crate::run::progress::UPDATE_INTERVAL_S`] of wall time,
//! never per step, and does not know about indicatif.

use crate::run::progress::{Progress, RunProgress};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::BTreeMap;
use std::sync::Mutex;

/// indicatif bars on stderr: one overall, one per active run.
pub struct Bars {
    multi: MultiProgress,
    overall: ProgressBar,
    runs: Mutex<BTreeMap<String, ProgressBar>>,
}

/// Resolution of a run bar (positions per stage's way).
const RUN_BAR_LENGTH: u64 = 1000;

impl Bars {
    /// Bars drawn on stderr (call only when stderr is a terminal).
    pub fn new() -> Bars {
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let overall = multi.add(ProgressBar::new(0));
        overall.set_style(
            ProgressStyle::with_template(
                "runs {pos}/{len} [{bar:30}] {elapsed_precise} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        // Redraw once a second so that elapsed time and ETA move between run ends.
        overall.enable_steady_tick(std::time::Duration::from_secs(1));
        Bars {
            multi,
            overall,
            runs: Mutex::new(BTreeMap::new()),
        }
    }
}

impl Default for Bars {
    fn default() -> Self {
        Bars::new()
    }
}

impl Progress for Bars {
    fn batch_started(&self, total: usize) {
        self.overall.set_length(total as u64);
    }

    fn run_started(&self, key: &str) {
        let bar = self.multi.add(ProgressBar::new(RUN_BAR_LENGTH));
        bar.set_style(
            ProgressStyle::with_template("  {prefix:24} [{bar:20}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(key.to_string());
        bar.set_message("starting");
        if let Ok(mut m) = self.runs.lock() {
            m.insert(key.to_string(), bar);
        }
    }

    fn update(&self, key: &str, p: &RunProgress) {
        let Ok(m) = self.runs.lock() else { return };
        let Some(bar) = m.get(key) else { return };
        bar.set_position((p.stop_fraction.unwrap_or(0.0) * RUN_BAR_LENGTH as f64) as u64);
        bar.set_message(format!(
            "stage {}/{} {}: {}  {:.0} steps/s",
            p.stage + 1,
            p.n_stages,
            p.stage_kind,
            p.stop_text,
            p.steps_per_s
        ));
    }

    fn run_finished(&self, key: &str, how: &str) {
        if let Ok(mut m) = self.runs.lock() {
            if let Some(bar) = m.remove(key) {
                bar.finish_and_clear();
                self.multi.remove(&bar);
            }
        }
        let _ = self.multi.println(format!("{key}: {how}"));
        self.overall.inc(1);
    }
}

impl Drop for Bars {
    fn drop(&mut self) {
        self.overall.finish();
    }
}
