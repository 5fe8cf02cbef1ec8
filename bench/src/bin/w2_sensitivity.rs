//! The W2 sign rule's sensitivity to its two settings, on finished runs: for every run of the
//! constant-volume groups under a results folder (`g3…`, `g4…`, `g5…`), the detectors are run
//! again on its `series.parquet` with `w2_hold` and `w2_noise` over a grid, and the
//! `w2_micro` point of the group's stage is printed minus the group's reference (`stress`; for
//! GV `q_peak`, the first held decrease of q).
//!
//!   cargo run -p jam-bench --release --bin w2_sensitivity -- results/paper-quick

use jam::criteria::detect::{detect_run, split_stages, DetectConfig, Transition};
use jam::output::series::read_series;
use jam::program::StageKind;
use std::path::Path;

fn value(ts: &[Transition], stage: u32, id: &str) -> Option<f64> {
    ts.iter()
        .find(|t| t.stage == stage && t.detector == id && t.fired)
        .and_then(|t| t.value)
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:+.4}"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::env::args()
        .nth(1)
        .unwrap_or("results/paper-quick".into());
    let mut exps: Vec<_> = std::fs::read_dir(&root)?
        .flatten()
        .map(|e| e.path())
        .collect();
    exps.sort();
    let holds = [0.5e-3, 1e-3, 2e-3];
    let noises = [0.0, 0.1, 0.3];
    for exp in exps.iter().filter(|p| {
        let n = p.file_name().unwrap().to_string_lossy().to_string();
        n.starts_with("g3") || n.starts_with("g4") || n.starts_with("g5")
    }) {
        let mut runs: Vec<_> = std::fs::read_dir(exp)?
            .flatten()
            .map(|e| e.path())
            .collect();
        runs.sort();
        for run in runs.iter().filter(|r| r.join("series.parquet").is_file()) {
            report(run, &holds, &noises)?;
        }
    }
    Ok(())
}

fn report(run: &Path, holds: &[f64], noises: &[f64]) -> Result<(), Box<dyn std::error::Error>> {
    let rows = read_series(run.join("series.parquet"))?;
    let stages = split_stages(&rows)?;
    let Some(stage) = stages
        .iter()
        .rev()
        .find(|s| matches!(s.kind, StageKind::Triaxial | StageKind::Cyclic))
    else {
        return Ok(());
    };
    let base = DetectConfig {
        p_tol_pa: 1e3,
        q_tol_pa: 1e3,
        ..DetectConfig::default()
    };
    let ts = detect_run(&stages, &base);
    let refs = ["stress", "q_peak", "q_max"].map(|id| value(&ts, stage.index, id));
    let name = run.strip_prefix(run.parent().unwrap().parent().unwrap())?;
    println!(
        "{} stage {} ({}): stress {} q_peak {} q_max {}",
        name.display(),
        stage.index,
        stage.kind,
        fmt(refs[0]),
        fmt(refs[1]),
        fmt(refs[2])
    );
    for &noise in noises {
        let mut line = format!("  noise {noise:.1}:");
        for &hold in holds {
            let cfg = DetectConfig {
                w2_hold: hold,
                w2_hold_cycles: 50.0 * hold,
                w2_noise: noise,
                ..base.clone()
            };
            let t = detect_run(&stages, &cfg);
            let w = value(&t, stage.index, "w2_micro");
            // GV (static liquefaction) against its first held decrease of q, the others against
            // the stress reference.
            let gv = name.to_string_lossy().starts_with("g5");
            let r = if gv { refs[1] } else { refs[0] };
            let d = match (w, r) {
                (Some(w), Some(r)) => format!("{:+.4}", w - r),
                (Some(w), None) => format!("{w:.4}(no ref)"),
                _ => "–".into(),
            };
            line.push_str(&format!(
                "  hold {:.2}%/{:.3}cyc: {d}",
                100.0 * hold,
                50.0 * hold
            ));
        }
        println!("{line}");
    }
    Ok(())
}
