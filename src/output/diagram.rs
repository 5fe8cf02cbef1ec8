//! The jamming diagram of a swept experiment: each detector's transition against the swept
//! keys, averaged over seeds — for example φ_J of every criterion against friction.
//!
//! A point of the diagram is one combination of the swept keys other than `seed` (read back
//! from the run ids, [`crate::program::swept_values`]); the runs of a point are its seeds.
//! For every point, stage and detector the table holds how many runs there are, in how many
//! the detector fired, and the mean, sample standard deviation, minimum and maximum of the
//! fired values (in the stage's coordinate, as in `transitions.parquet`).
//!
//! Files in `results/<experiment>/`: `diagram.parquet` and `diagram.csv` (the same table).
//!
//! Owns: that table and its files. May not touch: the detectors (it only reads their rows).

use super::atomic::write_atomic;
use super::layout::{DIAGRAM_CSV, DIAGRAM_PARQUET};
use super::parquet_io::{field, write_table};
use super::summary::{push_csv_line, RunTransitions, NOT_FIRED};
use super::table3::cell_stats;
use super::{OutputError, Provenance};
use crate::criteria::detect::Direction;
use crate::program::StageKind;
use crate::program::{swept_values, SweptValue};
use arrow_array::{ArrayRef, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Schema};
use std::path::Path;
use std::sync::Arc;

/// The key that is averaged over rather than drawn.
pub const SEED_KEY: &str = "seed";

/// One swept key of the diagram.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagramKey {
    /// The key (`friction`, `q_cyc`).
    pub name: String,
    /// The unit every run wrote it in, when they agree (`kPa`); the diagram's axis unit.
    pub unit: Option<String>,
}

/// One row: a point of the diagram, a stage and a detector.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagramRow {
    /// The point: one value per [`Diagram::keys`], as written in the run ids.
    pub point: Vec<SweptValue>,
    /// Stage index.
    pub stage: u32,
    /// Stage kind.
    pub stage_kind: StageKind,
    /// Jamming or unjamming.
    pub direction: Direction,
    /// The coordinate the values are in (`phi`, `eps_a_stage` in %, `cycle`, `gamma_stage`).
    pub coordinate: String,
    /// Detector id.
    pub detector: String,
    /// Runs (seeds) at this point that have this stage.
    pub runs: u32,
    /// Of those, the runs in which the detector fired.
    pub fired: u32,
    /// Mean of the fired values.
    pub mean: Option<f64>,
    /// Sample standard deviation of the fired values (n − 1 in the denominator; needs two).
    pub std: Option<f64>,
    /// Smallest fired value.
    pub min: Option<f64>,
    /// Largest fired value.
    pub max: Option<f64>,
}

/// The diagram of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagram {
    /// The swept keys other than `seed`, in the order the run ids name them.
    pub keys: Vec<DiagramKey>,
    /// Rows ordered by point (in the order of the runs' sorted SI values), stage, detector.
    pub rows: Vec<DiagramRow>,
}

impl Diagram {
    /// The diagram of an experiment's runs; `None` when nothing was swept (a single `base`
    /// run).
    pub fn from_runs(runs: &[RunTransitions]) -> Option<Diagram> {
        if runs.iter().all(|r| r.run_id == "base") {
            return None;
        }
        // Each run's point: its swept values without the seed.
        let points: Vec<Vec<SweptValue>> = runs
            .iter()
            .map(|r| {
                swept_values(&r.run_id)
                    .into_iter()
                    .filter(|v| v.key != SEED_KEY)
                    .collect()
            })
            .collect();
        let mut keys: Vec<DiagramKey> = Vec::new();
        for p in &points {
            for v in p {
                if !keys.iter().any(|k| k.name == v.key) {
                    keys.push(DiagramKey {
                        name: v.key.clone(),
                        unit: v.unit.clone(),
                    });
                }
            }
        }
        for k in &mut keys {
            let units: Vec<Option<&String>> = points
                .iter()
                .flatten()
                .filter(|v| v.key == k.name)
                .map(|v| v.unit.as_ref())
                .collect();
            if units.windows(2).any(|w| w[0] != w[1]) {
                k.unit = None;
            }
        }
        // Every point, its values in key order (a run without a key gets an empty text).
        let aligned: Vec<Vec<SweptValue>> = points
            .iter()
            .map(|p| {
                keys.iter()
                    .map(|k| {
                        p.iter()
                            .find(|v| v.key == k.name)
                            .cloned()
                            .unwrap_or(SweptValue {
                                key: k.name.clone(),
                                text: String::new(),
                                number: None,
                                unit: None,
                                si: None,
                            })
                    })
                    .collect()
            })
            .collect();
        let mut distinct: Vec<&Vec<SweptValue>> = Vec::new();
        for p in &aligned {
            if !distinct.iter().any(|d| same_point(d, p)) {
                distinct.push(p);
            }
        }
        distinct.sort_by(|a, b| compare_points(a, b));
        let mut rows = Vec::new();
        for point in distinct {
            let members: Vec<&RunTransitions> = runs
                .iter()
                .zip(&aligned)
                .filter(|(_, p)| same_point(p, point))
                .map(|(r, _)| r)
                .collect();
            // (stage, detector) in order of first appearance over the members.
            let mut cells: Vec<(u32, &str)> = Vec::new();
            for r in &members {
                for t in &r.transitions {
                    if !cells.contains(&(t.stage, t.detector.as_str())) {
                        cells.push((t.stage, t.detector.as_str()));
                    }
                }
            }
            cells.sort_by_key(|c| c.0);
            for (stage, detector) in cells {
                let hits: Vec<_> = members
                    .iter()
                    .filter_map(|r| {
                        r.transitions
                            .iter()
                            .find(|t| t.stage == stage && t.detector == detector)
                    })
                    .collect();
                let first = hits[0];
                let values: Vec<f64> = hits
                    .iter()
                    .filter(|t| t.fired)
                    .filter_map(|t| t.value)
                    .collect();
                let stats = cell_stats(&values);
                rows.push(DiagramRow {
                    point: point.clone(),
                    stage,
                    stage_kind: first.stage_kind,
                    direction: first.direction,
                    coordinate: first.coordinate.clone(),
                    detector: detector.to_string(),
                    runs: hits.len() as u32,
                    fired: values.len() as u32,
                    mean: stats.map(|c| c.mean),
                    std: stats.filter(|c| c.fired > 1).map(|c| c.spread),
                    min: stats.map(|c| c.min),
                    max: stats.map(|c| c.max),
                });
            }
        }
        Some(Diagram { keys, rows })
    }

    /// The same diagram with the key `name` first (the figure's x axis), the other keys in
    /// their order after it, and the rows ordered again by point; an error naming the swept
    /// keys when `name` is not one of them.
    pub fn with_key_first(&self, name: &str) -> Result<Diagram, String> {
        let Some(at) = self.keys.iter().position(|k| k.name == name) else {
            let keys: Vec<&str> = self.keys.iter().map(|k| k.name.as_str()).collect();
            let hint = did_you_mean(name, &keys);
            return Err(format!(
                "`{name}` is not a swept key of this diagram; {hint}its keys are: {} (the seeds \
                 are averaged over)",
                keys.join(", ")
            ));
        };
        let order: Vec<usize> = std::iter::once(at)
            .chain((0..self.keys.len()).filter(|&k| k != at))
            .collect();
        let mut d = Diagram {
            keys: order.iter().map(|&k| self.keys[k].clone()).collect(),
            rows: self
                .rows
                .iter()
                .map(|r| DiagramRow {
                    point: order.iter().map(|&k| r.point[k].clone()).collect(),
                    ..r.clone()
                })
                .collect(),
        };
        // A stable sort: within a point, the rows keep their stage and detector order.
        d.rows.sort_by(|a, b| compare_points(&a.point, &b.point));
        Ok(d)
    }

    /// An error naming the first of `wanted` that has no row, with the detectors that do.
    pub fn check_detectors(&self, wanted: &[String]) -> Result<(), String> {
        let known = self.detectors();
        match wanted.iter().find(|w| !known.contains(&w.as_str())) {
            Some(w) => Err(format!(
                "no detector `{w}` in this diagram; {}its detectors are: {}",
                did_you_mean(w, &known),
                known.join(", ")
            )),
            None => Ok(()),
        }
    }

    /// The detectors that have a row, in order of first appearance.
    pub fn detectors(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !out.contains(&r.detector.as_str()) {
                out.push(&r.detector);
            }
        }
        out
    }

    /// Column names: one per key (its SI value), one `<key>_text` per key (as written), then
    /// the row's fields.
    fn column_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.keys.iter().map(|k| k.name.clone()).collect();
        names.extend(self.keys.iter().map(|k| format!("{}_text", k.name)));
        names.extend(
            [
                "stage",
                "stage_kind",
                "direction",
                "coordinate",
                "detector",
                "runs",
                "fired",
                "mean",
                "std",
                "min",
                "max",
            ]
            .map(String::from),
        );
        names
    }

    /// The table as CSV; key values in SI, statistics in full precision, an empty field where
    /// no run fired (and for `std` with fewer than two).
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        push_csv_line(&mut out, &self.column_names());
        let num = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
        for r in &self.rows {
            let mut cells: Vec<String> = r.point.iter().map(|v| num(v.si)).collect();
            cells.extend(r.point.iter().map(|v| v.text.clone()));
            cells.extend([
                r.stage.to_string(),
                r.stage_kind.name().to_string(),
                r.direction.name().to_string(),
                r.coordinate.clone(),
                r.detector.clone(),
                r.runs.to_string(),
                r.fired.to_string(),
                num(r.mean),
                num(r.std),
                num(r.min),
                num(r.max),
            ]);
            push_csv_line(&mut out, &cells);
        }
        out
    }

    /// The table's Arrow schema.
    pub fn schema(&self) -> Schema {
        let mut fields = Vec::new();
        for k in &self.keys {
            fields.push(field(&k.name, DataType::Float64, true, Some("SI")));
        }
        for k in &self.keys {
            fields.push(field(
                &format!("{}_text", k.name),
                DataType::Utf8,
                false,
                None,
            ));
        }
        fields.extend([
            field("stage", DataType::UInt32, false, Some("1")),
            field("stage_kind", DataType::Utf8, false, None),
            field("direction", DataType::Utf8, false, None),
            field("coordinate", DataType::Utf8, false, None),
            field("detector", DataType::Utf8, false, None),
            field("runs", DataType::UInt32, false, Some("1")),
            field("fired", DataType::UInt32, false, Some("1")),
        ]);
        for s in ["mean", "std", "min", "max"] {
            fields.push(field(s, DataType::Float64, true, Some("see coordinate")));
        }
        Schema::new(fields)
    }

    /// Writes `diagram.parquet` and `diagram.csv` into `dir`.
    pub fn write(&self, dir: impl AsRef<Path>, provenance: &Provenance) -> Result<(), OutputError> {
        let dir = dir.as_ref();
        let rows = &self.rows;
        let mut cols: Vec<ArrayRef> = Vec::new();
        for i in 0..self.keys.len() {
            cols.push(Arc::new(
                rows.iter().map(|r| r.point[i].si).collect::<Float64Array>(),
            ));
        }
        for i in 0..self.keys.len() {
            cols.push(Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| &r.point[i].text),
            )));
        }
        cols.push(Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.stage),
        )));
        cols.push(Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| r.stage_kind.name()),
        )));
        cols.push(Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| r.direction.name()),
        )));
        cols.push(Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| &r.coordinate),
        )));
        cols.push(Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| &r.detector),
        )));
        cols.push(Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.runs),
        )));
        cols.push(Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.fired),
        )));
        for stat in [
            |r: &DiagramRow| r.mean,
            |r: &DiagramRow| r.std,
            |r: &DiagramRow| r.min,
            |r: &DiagramRow| r.max,
        ] {
            cols.push(Arc::new(rows.iter().map(stat).collect::<Float64Array>()));
        }
        write_table(&dir.join(DIAGRAM_PARQUET), self.schema(), cols, provenance)?;
        write_atomic(dir.join(DIAGRAM_CSV), self.to_csv().as_bytes())?;
        Ok(())
    }

    /// A text table for the terminal: one line per point and stage, `mean ± std (fired/runs)`
    /// for each of `detectors` (all that fired somewhere when `None`).
    pub fn render(&self, detectors: Option<&[&str]>) -> String {
        let mut shown: Vec<String> = Vec::new();
        for r in &self.rows {
            let wanted = detectors.is_none_or(|d| d.contains(&r.detector.as_str()));
            if wanted && r.fired > 0 && !shown.contains(&r.detector) {
                shown.push(r.detector.clone());
            }
        }
        if let Some(order) = detectors {
            shown.sort_by_key(|d| order.iter().position(|o| o == d));
        }
        let mut head: Vec<String> = self.keys.iter().map(|k| k.name.clone()).collect();
        head.extend(["stage".into(), "coordinate".into()]);
        head.extend(shown.iter().cloned());
        let mut lines: Vec<Vec<String>> = vec![head];
        let mut i = 0;
        while i < self.rows.len() {
            let r = &self.rows[i];
            let group: Vec<&DiagramRow> = self.rows[i..]
                .iter()
                .take_while(|o| o.stage == r.stage && same_point(&o.point, &r.point))
                .collect();
            i += group.len();
            let mut line: Vec<String> = r.point.iter().map(|v| v.text.clone()).collect();
            line.push(format!("{} {}", r.stage + 1, r.stage_kind.name()));
            line.push(r.coordinate.clone());
            for d in &shown {
                line.push(match group.iter().find(|g| &g.detector == d) {
                    Some(g) if g.fired > 0 => {
                        let spread = g.std.map_or(String::new(), |s| format!(" ± {s:.2e}"));
                        format!(
                            "{:.4}{spread} ({}/{})",
                            g.mean.unwrap_or(f64::NAN),
                            g.fired,
                            g.runs
                        )
                    }
                    Some(g) => format!("{NOT_FIRED} (0/{})", g.runs),
                    None => NOT_FIRED.to_string(),
                });
            }
            lines.push(line);
        }
        let widths: Vec<usize> = (0..lines[0].len())
            .map(|c| {
                lines
                    .iter()
                    .map(|l| l[c].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = String::new();
        for l in &lines {
            let cells: Vec<String> = l
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:<w$}", w = *w))
                .collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
        }
        out
    }
}

/// "did you mean `x`? " for the nearest of `known` to a mistyped `name`, else nothing.
fn did_you_mean(name: &str, known: &[&str]) -> String {
    crate::lang::diagnostic::closest(name, known.iter().copied())
        .map(|k| format!("did you mean `{k}`? "))
        .unwrap_or_default()
}

/// Whether two points name the same values (as written).
pub(crate) fn same_point(a: &[SweptValue], b: &[SweptValue]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.text == y.text)
}

/// Points ordered key by key: by SI value where both have one, else by text.
pub(crate) fn compare_points(a: &[SweptValue], b: &[SweptValue]) -> std::cmp::Ordering {
    for (x, y) in a.iter().zip(b) {
        let o = match (x.si, y.si) {
            (Some(p), Some(q)) => p.total_cmp(&q),
            _ => x.text.cmp(&y.text),
        };
        if o.is_ne() {
            return o;
        }
    }
    std::cmp::Ordering::Equal
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criteria::detect::Transition;

    fn t(stage: u32, detector: &str, value: Option<f64>) -> Transition {
        Transition {
            stage,
            stage_kind: StageKind::Decompress,
            detector: detector.into(),
            fired: value.is_some(),
            ambiguous: false,
            direction: Direction::Unjamming,
            coordinate: "phi".into(),
            value,
            step: None,
            time: None,
        }
    }

    fn run(id: &str, ts: Vec<Transition>) -> RunTransitions {
        RunTransitions {
            run_id: id.into(),
            transitions: ts,
        }
    }

    /// Two frictions × two seeds: each point averages its two seeds; the sample standard
    /// deviation of {0.64, 0.65} is 0.01/√2; a detector that fired in one seed only has a
    /// mean of that value and no spread.
    #[test]
    fn points_average_their_seeds() {
        let runs = vec![
            run(
                "friction=0.25,seed=1",
                vec![t(2, "stress", Some(0.59)), t(2, "w2_micro", None)],
            ),
            run(
                "friction=0,seed=1",
                vec![t(2, "stress", Some(0.64)), t(2, "w2_micro", Some(0.63))],
            ),
            run(
                "friction=0,seed=2",
                vec![t(2, "stress", Some(0.65)), t(2, "w2_micro", None)],
            ),
            run(
                "friction=0.25,seed=2",
                vec![t(2, "stress", Some(0.60)), t(2, "w2_micro", None)],
            ),
        ];
        let d = Diagram::from_runs(&runs).unwrap();
        assert_eq!(d.keys.len(), 1);
        assert_eq!(d.keys[0].name, "friction");
        assert_eq!(d.rows.len(), 4);
        let stress0 = &d.rows[0];
        assert_eq!(
            (stress0.point[0].text.as_str(), stress0.detector.as_str()),
            ("0", "stress")
        );
        assert!((stress0.mean.unwrap() - 0.645).abs() < 1e-12);
        assert!((stress0.std.unwrap() - 0.01 / 2f64.sqrt()).abs() < 1e-12);
        assert_eq!((stress0.runs, stress0.fired), (2, 2));
        let w2 = &d.rows[1];
        assert_eq!(
            (w2.detector.as_str(), w2.fired, w2.runs),
            ("w2_micro", 1, 2)
        );
        assert_eq!((w2.mean, w2.std), (Some(0.63), None));
        let stress25 = &d.rows[2];
        assert_eq!(stress25.point[0].si, Some(0.25));
        assert!((stress25.mean.unwrap() - 0.595).abs() < 1e-12);
        assert_eq!(d.rows[3].fired, 0);
        assert_eq!(d.rows[3].mean, None);
        let csv = d.to_csv();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "friction,friction_text,stage,stage_kind,direction,coordinate,detector,runs,fired,\
             mean,std,min,max"
        );
        assert!(lines
            .next()
            .unwrap()
            .starts_with("0,0,2,decompress,unjamming,phi,stress,2,2,0.645"));
        let text = d.render(Some(&["stress", "w2_micro"]));
        assert!(text.contains("0.6450 ± 7.07e-3 (2/2)"), "{text}");
        assert!(text.contains("– (0/2)"), "{text}");
    }

    /// Points sort by their SI value, not their text: 5 kPa before 10 kPa.
    #[test]
    fn points_sort_numerically_in_si() {
        let runs = vec![
            run("q_cyc=10kPa", vec![t(3, "stress", Some(4.0))]),
            run("q_cyc=5kPa", vec![t(3, "stress", Some(9.0))]),
        ];
        let d = Diagram::from_runs(&runs).unwrap();
        assert_eq!(d.keys[0].unit.as_deref(), Some("kPa"));
        assert_eq!(d.rows[0].point[0].si, Some(5e3));
        assert_eq!(d.rows[1].point[0].si, Some(1e4));
    }

    /// A consumer's run ids name the producer's keys first (`mu_prep=…,seed=…,q_cyc=…`):
    /// with `q_cyc` put first, every row keeps its own point and statistics, and the rows are
    /// ordered by q_cyc, then by mu_prep; an unknown key is an error that names the keys.
    #[test]
    fn a_key_can_be_put_first() {
        let mut runs = Vec::new();
        for (mu, q, cycles) in [
            ("0.22", "5kPa", 20.0),
            ("0.22", "10kPa", 4.0),
            ("0.24", "5kPa", 2.0),
            ("0.24", "10kPa", 1.0),
        ] {
            for seed in [1, 2] {
                runs.push(run(
                    &format!("mu_prep={mu},seed={seed},q_cyc={q}"),
                    vec![t(0, "stress", Some(cycles + seed as f64))],
                ));
            }
        }
        let d = Diagram::from_runs(&runs).unwrap();
        let names = |d: &Diagram| d.keys.iter().map(|k| k.name.clone()).collect::<Vec<_>>();
        assert_eq!(names(&d), ["mu_prep", "q_cyc"]);
        let e = d.with_key_first("q_cyc").unwrap();
        assert_eq!(names(&e), ["q_cyc", "mu_prep"]);
        let points: Vec<(String, String, f64)> = e
            .rows
            .iter()
            .map(|r| {
                (
                    r.point[0].text.clone(),
                    r.point[1].text.clone(),
                    r.mean.unwrap(),
                )
            })
            .collect();
        let want = [
            ("5kPa", "0.22", 21.5),
            ("5kPa", "0.24", 3.5),
            ("10kPa", "0.22", 5.5),
            ("10kPa", "0.24", 2.5),
        ];
        assert_eq!(points.len(), want.len());
        for (got, want) in points.iter().zip(want) {
            assert_eq!((got.0.as_str(), got.1.as_str()), (want.0, want.1));
            assert!((got.2 - want.2).abs() < 1e-12, "{got:?}");
        }
        assert_eq!(e.rows[0].std, d.rows[0].std);
        let err = d.with_key_first("friction").unwrap_err();
        assert!(err.contains("its keys are: mu_prep, q_cyc"), "{err}");
        let err = d.with_key_first("q_cy").unwrap_err();
        assert!(err.contains("did you mean `q_cyc`?"), "{err}");
        assert_eq!(d.detectors(), ["stress"]);
    }

    #[test]
    fn an_unswept_experiment_has_no_diagram() {
        assert!(Diagram::from_runs(&[run("base", vec![t(0, "stress", Some(0.6))])]).is_none());
    }
}
