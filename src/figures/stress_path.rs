//! The stress path: deviator stress q against mean stress p (both kPa) of the triaxial and
//! cyclic stages, what geotechnical readers look at for liquefaction, with each fired transition
//! of those stages drawn as a dot at the record nearest to it in the stage's coordinate. Every
//! plotted number is a column value (Pa → kPa); nothing is interpolated.

use super::canvas::{Figure, Panel, Point};
use super::coordinate::Coordinate;
use super::plots::{detector_colour, per_stage_curves, skipped, KPA_PER_PA};
use super::run::{Run, Stage, Transition};
use super::FigureError;

/// Stage kinds that have a stress path.
const PATH_KINDS: [&str; 2] = ["triaxial", "cyclic"];

/// `q_p`: q against p of the triaxial and cyclic stages; `None` when the run has none (no note:
/// there is nothing to skip) or, with a note, when `p` or `q` is missing.
pub fn stress_path(run: &Run, notes: &mut Vec<String>) -> Result<Option<Figure>, FigureError> {
    let stages: Vec<&Stage> = run
        .stages
        .iter()
        .filter(|s| PATH_KINDS.contains(&s.kind.as_str()))
        .collect();
    if stages.is_empty() {
        return Ok(None);
    }
    let (Some(p), Some(q)) = (run.series.numbers("p")?, run.series.numbers("q")?) else {
        skipped(run, "q_p", "p or q", notes);
        return Ok(None);
    };
    let curves = per_stage_curves(&stages, p, KPA_PER_PA, q, KPA_PER_PA);
    if curves.iter().all(|c| c.is_empty()) {
        skipped(run, "q_p", "p or q", notes);
        return Ok(None);
    }
    let mut points = Vec::new();
    for t in &run.transitions {
        let Some(stage) = stages.iter().find(|s| s.index == t.stage) else {
            continue;
        };
        if let Some(row) = nearest_record(run, stage, t)? {
            if let (Some(pv), Some(qv)) = (p[row], q[row]) {
                points.push(Point {
                    label: format!(
                        "{}, stage {}: {} = {:.4}{}",
                        t.detector,
                        t.stage + 1,
                        t.coordinate.symbol(),
                        t.value,
                        if t.coordinate == Coordinate::EpsAStage {
                            " %"
                        } else {
                            ""
                        }
                    ),
                    at: (pv * KPA_PER_PA, qv * KPA_PER_PA),
                    colour: detector_colour(&t.detector),
                });
            }
        }
    }
    Ok(Some(Figure {
        stem: "q_p".to_string(),
        panels: vec![Panel {
            title: "Stress path q against p (triaxial and cyclic stages)".to_string(),
            x_label: "mean stress p (kPa)".to_string(),
            y_label: "deviator stress q (kPa)".to_string(),
            curves,
            points,
            zero_line: true,
            ..Default::default()
        }],
    }))
}

/// The row of `stage` whose value of the transition's coordinate (in axis units) is nearest to
/// the transition's value; `None` when the series lacks that coordinate there.
fn nearest_record(run: &Run, stage: &Stage, t: &Transition) -> Result<Option<usize>, FigureError> {
    let Some(x) = run.series.numbers(t.coordinate.column())? else {
        return Ok(None);
    };
    let scale = t.coordinate.column_scale();
    Ok(stage
        .rows
        .iter()
        .filter_map(|&r| Some((r, (x[r]? * scale - t.value).abs())))
        .filter(|(_, d)| d.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, _)| r))
}
