//! The jamming diagram as a figure: each detector's transition (mean over seeds, bars from the
//! smallest to the largest seed) against the first swept key, one panel per stage that has a
//! transition — for example φ_J of every criterion against the friction coefficient.
//!
//! Other swept keys split the curves (one per detector and value of the other keys). Only the
//! detectors of the paper's Table 3 and the pressure fit are drawn, so that the legend stays
//! readable; the table `diagram.csv` has them all. Owns: this drawing. May not touch: the
//! table's numbers (it draws [`Diagram`] as read).

use super::canvas::{Curve, Figure, Panel, Scale};
use super::coordinate::Coordinate;
use super::plots::{detector_colour, SERIES_COLOURS};
use crate::output::diagram::{compare_points, same_point, Diagram, DiagramRow};
use crate::output::summary::TABLE3_DETECTORS;
use crate::program::SweptValue;

/// Detectors drawn on the diagram by default.
fn drawn_by_default(detector: &str) -> bool {
    TABLE3_DETECTORS.contains(&detector) || matches!(detector, "pressure_fit" | "coord_star_6")
}

/// What to draw of a diagram (`jam diagram`'s options).
#[derive(Clone, Copy, Debug, Default)]
pub struct DiagramView<'a> {
    /// Only these stages (all when `None`).
    pub stages: Option<&'a [u32]>,
    /// Only these detectors (the Table 3 ones, the pressure fit and C* = 6 when `None`).
    pub detectors: Option<&'a [String]>,
    /// The swept key on the y axis and the transition on x (the geotechnical way to draw a
    /// resistance curve: the cyclic stress against the number of cycles).
    pub flip: bool,
    /// The drawn x axis in decades.
    pub log_x: bool,
    /// The drawn y axis in decades (cycles to liquefaction spanning 1 to 30, say).
    pub log_y: bool,
}

impl DiagramView<'_> {
    fn draws(&self, detector: &str) -> bool {
        match self.detectors {
            Some(d) => d.iter().any(|x| x == detector),
            None => drawn_by_default(detector),
        }
    }
}

/// The x value of a row: the first key as written (in its unit, π included) when every run
/// wrote it in the same unit, else in SI.
fn x_of(d: &Diagram, r: &DiagramRow) -> Option<f64> {
    let v = r.point.first()?;
    if d.keys[0].unit.is_some() {
        v.number
    } else {
        v.si
    }
}

/// The diagram's figure `diagram.{png,svg}` against its first key, one panel per stage (as
/// `view` chooses stages, detectors and the scale); `None` when no key is swept besides the
/// seed, or when the first key is not numeric, or when no drawn detector fired.
pub fn diagram_figure(d: &Diagram, view: &DiagramView<'_>) -> Option<Figure> {
    let key = d.keys.first()?;
    let unitless = d
        .rows
        .iter()
        .all(|r| r.point.first().is_none_or(|v| v.unit.is_none()));
    let x_label = match &key.unit {
        Some(u) => format!("{} ({u})", key.name),
        None if unitless => key.name.clone(),
        None => format!("{} (SI units)", key.name),
    };
    // Stages in order, each its own panel.
    let wanted_stages = view.stages;
    let mut stages: Vec<u32> = d.rows.iter().map(|r| r.stage).collect();
    stages.sort_unstable();
    stages.dedup();
    let chosen = stages_filter(stages, wanted_stages);
    let mut panels = Vec::new();
    for stage in chosen {
        let rows: Vec<&DiagramRow> = d
            .rows
            .iter()
            .filter(|r| r.stage == stage && view.draws(&r.detector) && r.mean.is_some())
            .collect();
        let Some(first) = rows.first() else {
            continue;
        };
        let xs: Vec<f64> = rows.iter().filter_map(|r| x_of(d, r)).collect();
        // Every x of the stage, fired or not.
        let all_x: Vec<f64> = d
            .rows
            .iter()
            .filter(|r| r.stage == stage)
            .filter_map(|r| x_of(d, r))
            .collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if !lo.is_finite() {
            continue;
        }
        let tick = if hi > lo {
            0.012 * (hi - lo)
        } else {
            0.02 * lo.abs().max(1.0)
        };
        // One curve per detector and combination of the other keys, in the detectors' order
        // (as asked, else Table 3's), then the combinations' (by value).
        let mut series: Vec<Series> = Vec::new();
        for r in &rows {
            let others: Vec<String> = r.point[1..]
                .iter()
                .map(|v| format!("{}={}", v.key, v.text))
                .collect();
            let label = if others.is_empty() {
                r.detector.clone()
            } else {
                format!("{}, {}", r.detector, others.join(", "))
            };
            match series.iter_mut().find(|s| s.label == label) {
                Some(s) => s.rows.push(r),
                None => series.push(Series {
                    label,
                    detector: r.detector.clone(),
                    others: r.point[1..].to_vec(),
                    rows: vec![r],
                }),
            }
        }
        let rank = |detector: &str| match view.detectors {
            Some(d) => d.iter().position(|x| x == detector),
            None => TABLE3_DETECTORS.iter().position(|d| *d == detector),
        };
        series.sort_by(|a, b| {
            let (ra, rb) = (rank(&a.detector), rank(&b.detector));
            ra.unwrap_or(usize::MAX)
                .cmp(&rb.unwrap_or(usize::MAX))
                .then_with(|| compare_points(&a.others, &b.others))
        });
        // Each series' combination of the other keys, as an index in value order.
        let mut combos: Vec<Vec<SweptValue>> = Vec::new();
        for s in &series {
            if !combos.iter().any(|c| same_point(c, &s.others)) {
                combos.push(s.others.clone());
            }
        }
        combos.sort_by(|a, b| compare_points(a, b));
        let combo_of: Vec<usize> = series
            .iter()
            .map(|s| {
                combos
                    .iter()
                    .position(|c| same_point(c, &s.others))
                    .unwrap_or(0)
            })
            .collect();
        // Colour: by the other keys' values when one detector is drawn (one curve per value,
        // from the figures' colour-blind-safe cycle), else by detector.
        let one_detector = series.iter().all(|s| s.detector == series[0].detector);
        let by_value = one_detector && combos.len() > 1;
        let coordinate = Coordinate::from_transition_name(&first.coordinate);
        let y_label = coordinate.map_or(first.coordinate.clone(), |c| {
            format!("transition at {}", c.axis_label())
        });
        let mut curves = Vec::new();
        for (
            n,
            (
                Series {
                    label,
                    detector,
                    others,
                    rows: mut pts,
                },
                combo,
            ),
        ) in series.into_iter().zip(combo_of).enumerate()
        {
            let colour = if by_value {
                SERIES_COLOURS[combo % SERIES_COLOURS.len()]
            } else {
                detector_colour(&detector)
            };
            pts.sort_by(|a, b| {
                x_of(d, a)
                    .partial_cmp(&x_of(d, b))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            let line: Vec<(f64, f64)> = pts
                .iter()
                .filter_map(|r| Some((x_of(d, r)?, r.mean?)))
                .collect();
            // The line breaks where the detector did not fire at a point between two that did.
            let mut segments: Vec<Vec<(f64, f64)>> = Vec::new();
            for (i, &p) in line.iter().enumerate() {
                let adjacent = i > 0 && {
                    let prev = line[i - 1].0;
                    !all_x.iter().any(|&x| x > prev && x < p.0)
                };
                match segments.last_mut() {
                    Some(seg) if adjacent => seg.push(p),
                    _ => segments.push(vec![p]),
                }
            }
            for (r, (x, y)) in pts.iter().zip(&line) {
                // A short horizontal tick at the mean, and a bar over the seeds' range.
                if tick > 0.0 {
                    segments.push(vec![(x - tick, *y), (x + tick, *y)]);
                }
                if let (Some(a), Some(b)) = (r.min, r.max) {
                    if b > a {
                        segments.push(vec![(*x, a), (*x, b)]);
                    }
                }
            }
            // Curves sharing a colour are told apart by dashes: the percolation family, and
            // every second combination of the other keys when colour tells detectors apart.
            let dashed = if by_value {
                false
            } else if combos.len() > 1 {
                combo % 2 == 1
            } else {
                n % 2 == 1 && detector.starts_with("percolation")
            };
            // The points of the stage where this detector fired in no run, named in the
            // legend: where a diagram's curve stops is as much its content as where it runs.
            let unfired: Vec<&str> = d
                .rows
                .iter()
                .filter(|r| {
                    r.stage == stage
                        && r.detector == detector
                        && r.mean.is_none()
                        && same_point(&r.point[1..], &others)
                })
                .map(|r| r.point[0].text.as_str())
                .collect();
            let label = if unfired.is_empty() {
                label
            } else {
                format!("{label}; none at {}", unfired.join(", "))
            };
            // Flipped: the swept key up the y axis, the transition along x (a resistance
            // curve, q_cyc against the cycles to liquefaction); the bars turn horizontal.
            let segments = if view.flip {
                segments
                    .into_iter()
                    .map(|seg| seg.into_iter().map(|(x, y)| (y, x)).collect())
                    .collect()
            } else {
                segments
            };
            curves.push(Curve {
                label,
                colour,
                dashed,
                segments,
            });
        }
        let (x_label, y_label) = if view.flip {
            (y_label, x_label.clone())
        } else {
            (x_label.clone(), y_label)
        };
        let scale = |log: bool| if log { Scale::Log10 } else { Scale::Linear };
        panels.push(Panel {
            title: format!(
                "Stage {}, {} ({}): mean over seeds, bars: range",
                stage + 1,
                first.stage_kind.name(),
                first.direction.name(),
            ),
            x_label,
            y_label,
            curves,
            markers: Vec::new(),
            zero_line: false,
            x_scale: scale(view.log_x),
            y_scale: scale(view.log_y),
            y_range: None,
            ..Default::default()
        });
    }
    (!panels.is_empty()).then(|| Figure {
        stem: "diagram".to_string(),
        panels,
    })
}

/// One curve of a panel: a detector at one combination of the other keys.
struct Series<'a> {
    label: String,
    detector: String,
    others: Vec<SweptValue>,
    rows: Vec<&'a DiagramRow>,
}

/// The stages to draw: all, or those asked for.
fn stages_filter(all: Vec<u32>, wanted: Option<&[u32]>) -> Vec<u32> {
    match wanted {
        Some(w) => all.into_iter().filter(|s| w.contains(s)).collect(),
        None => all,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::{Direction, Transition};
    use crate::output::summary::RunTransitions;
    use crate::program::StageKind;

    fn run(id: &str, value: Option<f64>) -> RunTransitions {
        RunTransitions {
            run_id: id.into(),
            transitions: vec![Transition {
                stage: 1,
                stage_kind: StageKind::Triaxial,
                detector: "stress".into(),
                fired: value.is_some(),
                ambiguous: false,
                direction: Direction::Jamming,
                coordinate: "eps_a_stage".into(),
                value,
                step: None,
                time: None,
            }],
        }
    }

    /// A 2 × 2 diagram put on its second key, one detector: one curve per value of the
    /// other key, in value order and in two colours, each through its own points; the point
    /// where a detector fired in no run is named in its curve's legend, not drawn.
    #[test]
    fn one_detector_is_one_curve_per_value_with_its_unfired_points_named() {
        let runs = vec![
            run("phi=0.61,seed=1,mu=0.5", Some(9.0)),
            run("phi=0.63,seed=1,mu=0.5", Some(1.0)),
            run("phi=0.61,seed=1,mu=0.1", None),
            run("phi=0.63,seed=1,mu=0.1", Some(11.0)),
        ];
        let d = Diagram::from_runs(&runs).unwrap();
        let detectors = ["stress".to_string()];
        let view = DiagramView {
            stages: None,
            detectors: Some(&detectors),
            log_y: true,
            ..DiagramView::default()
        };
        let f = diagram_figure(&d, &view).unwrap();
        assert_eq!(f.panels.len(), 1);
        let p = &f.panels[0];
        assert!(matches!(p.y_scale, Scale::Log10));
        assert_eq!(p.x_label, "phi");
        let labels: Vec<&str> = p.curves.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["stress, mu=0.1; none at 0.61", "stress, mu=0.5"]);
        assert_ne!(p.curves[0].colour, p.curves[1].colour);
        // Curve mu=0.5 joins (0.61, 9) and (0.63, 1); mu=0.1 is the single point (0.63, 11).
        let first = |c: &Curve| c.segments[0].clone();
        assert_eq!(first(&p.curves[1]), vec![(0.61, 9.0), (0.63, 1.0)]);
        assert_eq!(first(&p.curves[0]), vec![(0.63, 11.0)]);
        // Put on mu instead, the curves are per phi.
        let e = d.with_key_first("mu").unwrap();
        let f = diagram_figure(&e, &view).unwrap();
        let labels: Vec<&str> = f.panels[0]
            .curves
            .iter()
            .map(|c| c.label.as_str())
            .collect();
        assert_eq!(
            labels,
            ["stress, phi=0.61; none at 0.1", "stress, phi=0.63"]
        );
        // Flipped, with decades along x: the same curves with x and y swapped, the axis labels
        // swapped, and the figure draws.
        let flipped = DiagramView {
            flip: true,
            log_x: true,
            log_y: false,
            ..view
        };
        let g = diagram_figure(&d, &flipped).unwrap();
        let q = &g.panels[0];
        assert_eq!(q.y_label, "phi");
        assert_eq!(q.x_label, p.y_label);
        assert!(matches!(
            (q.x_scale, q.y_scale),
            (Scale::Log10, Scale::Linear)
        ));
        assert_eq!(q.curves[1].segments[0], vec![(9.0, 0.61), (1.0, 0.63)]);
        let dir = std::env::temp_dir().join(format!("jam-diagram-flip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = g.write(&dir).unwrap();
        assert!(files
            .iter()
            .all(|f| std::fs::metadata(f).unwrap().len() > 5_000));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
