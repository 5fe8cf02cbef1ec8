//! Transition detectors: where, in each stage of a run, each jamming criterion of the spec's
//! detector table says the sample jams or unjams (criteria spec, "Detectors").
//!
//! Owns: the detector table ([`detect_run`]), the stage direction, the natural coordinate of a
//! stage, and one file per detector. May not touch: the series columns (computed elsewhere, read
//! here as `&[SeriesRow]`) or files ([`crate::output`] writes the transition table).
//!
//! Which detectors run on which stage kind ([`detectors_for`]):
//!
//! | detector | stage kinds |
//! | --- | --- |
//! | `stress`, `coord_cr_6`, `coord_star_6`, `coord_mech_iso`, `coord_mech_thornton_iso`, `nonrattler_0.83`, `epot_zero`, `percolation_k{K}` (and `_fragile`, `_wrap`, `_wrap_fragile`), `w2_micro`, `w2_macro`, `w2_micro_vanish`, `w2_macro_vanish` | every kind (the vanishing rules fire in unjamming stages only) |
//! | `q_peak`, `q_max`, `yield_stress` | `triaxial`, `shear` |
//! | `energy_ratio` | `decompress` |
//! | `pressure_fit` | `compress`, `decompress`, `consolidate` |

#![deny(missing_docs)]

pub mod coordination;
pub mod crossing;
pub mod energy_ratio;
pub mod epot;
pub mod nonrattler;
pub mod percolation;
pub mod pressure_fit;
pub mod q_max;
pub mod q_peak;
pub mod second_order_work;
pub mod second_order_work_vanish;
pub mod stress;
pub mod yield_stress;

use crate::criteria::series::SeriesRow;
use crate::program::StageKind;
use crossing::{crossing_fraction, first_held_crossing, lerp, HeldCrossing};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The `detect` block of a `.jam` file: thresholds and persistence of the detectors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectConfig {
    /// Mean stress below which the sample counts as stress-free, `p_tol` (Pa).
    pub p_tol_pa: f64,
    /// Deviatoric stress threshold of the shear detectors, `q_tol` (Pa).
    pub q_tol_pa: f64,
    /// Extent of the stage coordinate over which a W2 sign must hold, `w2_hold`, in φ and
    /// strain stages (a φ, or a strain as a fraction: 0.1 % is 1e-3).
    pub w2_hold: f64,
    /// The same extent in cyclic stages, in cycles (`w2_hold = … cycles`).
    pub w2_hold_cycles: f64,
    /// Increments whose `|δσ|` is below this multiple of the stage's median `|δσ|` count
    /// neither way in the W2 sign rule, `w2_noise`.
    pub w2_noise: f64,
    /// Fraction of its running stage maximum below which `|W2| / |Δε|²` counts as vanished,
    /// `w2_vanish` (default 1e-3; the `w2_*_vanish` detectors, an extension of the spec).
    pub w2_vanish_frac: f64,
    /// Number of consecutive records a crossing must hold for.
    pub persist: usize,
    /// The k values of the strong-force networks (`|f| ≥ k ⟨|f|⟩`, paper §2.6).
    pub percolation_k: Vec<f64>,
    /// Scale of the Göncü pressure `P = p r_0 / k_n` (paper §2.3). φ_c of the fit does not
    /// depend on it (it only scales P_ref); `None` fits in Pa.
    pub pressure_scale: Option<PressureScale>,
}

/// The normalisation of the Göncü fit: `P = p r_0 / k_n` (paper §2.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PressureScale {
    /// Mean particle radius r_0 (m).
    pub r0_m: f64,
    /// Normal contact stiffness k_n (N/m).
    pub kn_n_per_m: f64,
}

impl Default for DetectConfig {
    /// The spec's example `detect` block: 1 kPa, 1 kPa, 3 records, k = 1.0, 1.5, 2.2; the
    /// W2 defaults of [`second_order_work`]; `w2_vanish` = 1e-3.
    fn default() -> Self {
        DetectConfig {
            p_tol_pa: 1e3,
            q_tol_pa: 1e3,
            w2_hold: second_order_work::DEFAULT_HOLD,
            w2_hold_cycles: second_order_work::DEFAULT_HOLD_CYCLES,
            w2_noise: second_order_work::DEFAULT_NOISE,
            w2_vanish_frac: 1e-3,
            persist: 3,
            percolation_k: vec![1.0, 1.5, 2.2],
            pressure_scale: None,
        }
    }
}

impl DetectConfig {
    /// Checks the thresholds: finite and positive tolerances, `persist ≥ 1`, distinct positive k.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("detect: {name} must be a positive number, got {v}"))
            }
        };
        positive("p_tol", self.p_tol_pa)?;
        positive("q_tol", self.q_tol_pa)?;
        positive("w2_hold", self.w2_hold)?;
        positive("w2_hold (cycles)", self.w2_hold_cycles)?;
        if !(self.w2_noise >= 0.0 && self.w2_noise < 1.0) {
            return Err(format!(
                "detect: w2_noise must be at least 0 and below 1 (a fraction of the stage's \
                 median |δσ|), got {}",
                self.w2_noise
            ));
        }
        if !(self.w2_vanish_frac > 0.0 && self.w2_vanish_frac < 1.0) {
            return Err(format!(
                "detect: w2_vanish must be between 0 and 1 (a fraction of the stage maximum), got {}",
                self.w2_vanish_frac
            ));
        }
        if self.persist == 0 {
            return Err("detect: persist must be at least 1 record".into());
        }
        for (n, &k) in self.percolation_k.iter().enumerate() {
            positive("percolation k", k)?;
            if self.percolation_k[..n].contains(&k) {
                return Err(format!("detect: percolation k = {k} is listed twice"));
            }
        }
        if let Some(s) = self.pressure_scale {
            positive("pressure_fit r0", s.r0_m)?;
            positive("pressure_fit kn", s.kn_n_per_m)?;
        }
        Ok(())
    }
}

/// The natural coordinate of a row of a stage of `kind`: φ, ε_a since the stage start in %,
/// the cycle number, or γ since the stage start. `None` only for a cyclic row without a cycle
/// number.
pub fn coordinate_of(kind: StageKind, row: &SeriesRow) -> Option<f64> {
    match kind {
        StageKind::Triaxial => Some(100.0 * row.eps_a_stage),
        StageKind::Cyclic => row.cycle,
        StageKind::Shear => Some(row.gamma_stage),
        _ => Some(row.phi),
    }
}

/// Which way a stage goes: one that starts stress-free (`p < p_tol`) looks for jamming, one
/// that starts stressed for unjamming.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// From stress-free to stressed.
    Jamming,
    /// From stressed to stress-free.
    Unjamming,
}

impl Direction {
    /// `jamming` or `unjamming`, as in the transition table.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Jamming => "jamming",
            Direction::Unjamming => "unjamming",
        }
    }

    /// The direction of a stage from the state it starts in, its first record: it starts
    /// jammed, and looks for unjamming, when that record [`is_jammed`]; otherwise (a
    /// stress-free start, or a flowing gas whose collisions carry a contact pressure above
    /// `p_tol`) it looks for jamming. An empty stage counts as jamming. (Not over the first
    /// `persist` records: a decompression that starts at 200 kPa and unjams within its first
    /// 0.001 in φ is still a stage that starts jammed.)
    pub fn of_stage(rows: &[SeriesRow], p_tol_pa: f64) -> Direction {
        if rows.first().is_some_and(|r| is_jammed(r, p_tol_pa)) {
            Direction::Unjamming
        } else {
            Direction::Jamming
        }
    }
}

/// A jammed record: `p ≥ p_tol` and a static network, `energy_ratio < 1` (criteria spec). A
/// record without an energy ratio (`e_pot = 0`, which real records have only when nothing
/// touches, so never with `p ≥ p_tol`) is judged on p alone.
pub fn is_jammed(row: &SeriesRow, p_tol_pa: f64) -> bool {
    row.p >= p_tol_pa && !is_dynamic(row)
}

/// A flowing record: its kinetic energy exceeds its elastic energy (`energy_ratio > 1`). A
/// crossing of `p_tol` at such a record is a gas's collisional pressure, not a transition.
pub fn is_dynamic(row: &SeriesRow) -> bool {
    row.energy_ratio.is_some_and(|e| e > 1.0)
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The records of one stage of a run.
#[derive(Clone, Copy, Debug)]
pub struct StageSeries<'a> {
    /// Index of the stage in the path (0-based), the `stage` column.
    pub index: u32,
    /// What the stage does.
    pub kind: StageKind,
    /// Its records, in order.
    pub rows: &'a [SeriesRow],
}

/// Splits a run's series into its stages: consecutive rows with the same `stage` index. The
/// rows of one stage must agree on `stage_kind`, and a stage index may not come back.
pub fn split_stages(rows: &[SeriesRow]) -> Result<Vec<StageSeries<'_>>, String> {
    let mut stages: Vec<StageSeries> = Vec::new();
    let mut start = 0;
    while start < rows.len() {
        let index = rows[start].stage;
        let kind = StageKind::from_name(&rows[start].stage_kind)
            .map_err(|e| format!("record at step {}: {e}", rows[start].step))?;
        let mut end = start;
        while end < rows.len() && rows[end].stage == index {
            if rows[end].stage_kind != rows[start].stage_kind {
                return Err(format!(
                    "stage {} changes kind from `{}` to `{}` at step {}",
                    index + 1,
                    rows[start].stage_kind,
                    rows[end].stage_kind,
                    rows[end].step
                ));
            }
            end += 1;
        }
        if stages.iter().any(|s| s.index == index) {
            return Err(format!(
                "stage {} appears twice in the series (at step {})",
                index + 1,
                rows[start].step
            ));
        }
        stages.push(StageSeries {
            index,
            kind,
            rows: &rows[start..end],
        });
        start = end;
    }
    Ok(stages)
}

/// One row of the transition table: what one detector says about one stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    /// Index of the stage.
    pub stage: u32,
    /// Kind of the stage.
    pub stage_kind: StageKind,
    /// Detector id, from the spec's table (`stress`, `coord_mech_iso`, `percolation_k1p5`, …).
    pub detector: String,
    /// The detector found a transition in the stage.
    pub fired: bool,
    /// It found more than one held crossing; the first is reported.
    pub ambiguous: bool,
    /// The stage's direction.
    pub direction: Direction,
    /// The coordinate `value` is given in: `phi`, `eps_a_stage` (%), `gamma_stage`, `cycle`.
    pub coordinate: String,
    /// Where it fired, in `coordinate` (interpolated); `None` when it did not.
    pub value: Option<f64>,
    /// The step of the first record of the held run.
    pub step: Option<u64>,
    /// The simulated time of the transition (s), interpolated like `value`.
    pub time: Option<f64>,
}

/// The detector ids that apply to a stage kind, in the order [`detect_run`] reports them.
pub fn detectors_for(kind: StageKind, cfg: &DetectConfig) -> Vec<String> {
    let mut ids: Vec<String> = vec!["stress".into()];
    if kind.is_shearing() {
        ids.push(q_peak::ID.into());
        ids.push(q_max::ID.into());
    }
    ids.extend(coordination::IDS.iter().map(|s| s.to_string()));
    ids.push(nonrattler::ID.into());
    if kind == StageKind::Decompress {
        ids.push(energy_ratio::ID.into());
    }
    ids.push(epot::ID.into());
    for &k in &cfg.percolation_k {
        ids.extend(percolation::Rule::ALL.map(|r| percolation::rule_id(k, r)));
    }
    ids.push(second_order_work::ID_MICRO.into());
    ids.push(second_order_work::ID_MACRO.into());
    ids.push(second_order_work_vanish::ID_MICRO.into());
    ids.push(second_order_work_vanish::ID_MACRO.into());
    if kind.is_shearing() {
        ids.push(yield_stress::ID.into());
    }
    if kind.is_isotropic_path() {
        ids.push(pressure_fit::ID.into());
    }
    ids
}

/// Runs every applicable detector on every stage of one run: one [`Transition`] per (stage,
/// detector), stages in order, detectors in the order of [`detectors_for`]. The stages must be
/// those of one run, in path order (the energy-ratio detector compares a decompression with the
/// last compression before it).
pub fn detect_run(stages: &[StageSeries], cfg: &DetectConfig) -> Vec<Transition> {
    let mut out = Vec::new();
    for (n, stage) in stages.iter().enumerate() {
        let view = StageView::new(stage, cfg);
        out.push(stress::detect(&view, cfg));
        if stage.kind.is_shearing() {
            out.push(q_peak::detect(&view, cfg));
            out.push(q_max::detect(&view, cfg));
        }
        out.extend(coordination::detect(&view, cfg));
        out.push(nonrattler::detect(&view, cfg));
        if stage.kind == StageKind::Decompress {
            let compression = stages[..n]
                .iter()
                .rev()
                .find(|s| s.kind == StageKind::Compress);
            out.push(energy_ratio::detect(&view, compression, cfg));
        }
        out.push(epot::detect(&view, cfg));
        for &k in &cfg.percolation_k {
            for rule in percolation::Rule::ALL {
                out.push(percolation::detect(&view, k, rule, cfg));
            }
        }
        out.extend(second_order_work::detect(&view, cfg));
        out.extend(second_order_work_vanish::detect(&view, cfg));
        if stage.kind.is_shearing() {
            out.push(yield_stress::detect(&view, cfg));
        }
        if stage.kind.is_isotropic_path() {
            out.push(pressure_fit::detect(&view, cfg));
        }
    }
    out
}

/// A stress-free, motionless record of stage `stage` of kind `kind` at φ (unit tests).
#[cfg(test)]
pub(crate) fn test_row(stage: u32, kind: &str, step: u64, phi: f64) -> SeriesRow {
    SeriesRow {
        coord_iso: 6.0,
        ..crate::criteria::testing::quiet_row(stage, kind, step, 1e-4 * step as f64, phi)
    }
}

/// Whether a signal must rise above or fall below its threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    /// `s > threshold`.
    Above,
    /// `s < threshold`.
    Below,
}

impl Sense {
    /// Rising for a jamming stage, falling for an unjamming one.
    pub fn of(direction: Direction) -> Sense {
        match direction {
            Direction::Jamming => Sense::Above,
            Direction::Unjamming => Sense::Below,
        }
    }

    /// Whether `s` is past `threshold` in this sense.
    pub fn holds(self, s: f64, threshold: f64) -> bool {
        match self {
            Sense::Above => s > threshold,
            Sense::Below => s < threshold,
        }
    }
}

/// Where a detector's per-record values sit: the records' own coordinates and times, or the
/// midpoints of the increments ending at each record.
#[derive(Clone, Copy, Debug)]
pub struct Placement<'a> {
    /// Coordinate of each entry.
    pub coords: &'a [Option<f64>],
    /// Time of each entry (s).
    pub times: &'a [Option<f64>],
}

/// A stage prepared for the detectors: its direction and the per-record coordinate, time and
/// step arrays.
pub struct StageView<'a> {
    /// The stage.
    pub stage: &'a StageSeries<'a>,
    /// Jamming or unjamming.
    pub direction: Direction,
    /// Natural coordinate of each record.
    pub coords: Vec<Option<f64>>,
    /// Simulated time of each record (s).
    pub times: Vec<Option<f64>>,
}

impl<'a> StageView<'a> {
    /// Prepares a stage.
    pub fn new(stage: &'a StageSeries<'a>, cfg: &DetectConfig) -> StageView<'a> {
        StageView {
            stage,
            direction: Direction::of_stage(stage.rows, cfg.p_tol_pa),
            coords: stage
                .rows
                .iter()
                .map(|r| coordinate_of(stage.kind, r))
                .collect(),
            times: stage.rows.iter().map(|r| Some(r.time)).collect(),
        }
    }

    /// The stage's records.
    pub fn rows(&self) -> &'a [SeriesRow] {
        self.stage.rows
    }

    /// A row of this stage for `detector` that did not fire.
    pub fn not_fired(&self, detector: &str) -> Transition {
        Transition {
            stage: self.stage.index,
            stage_kind: self.stage.kind,
            detector: detector.to_string(),
            fired: false,
            ambiguous: false,
            direction: self.direction,
            coordinate: self.stage.kind.coordinate().to_string(),
            value: None,
            step: None,
            time: None,
        }
    }

    /// The records' own coordinates and times.
    pub fn at_records(&self) -> Placement<'_> {
        Placement {
            coords: &self.coords,
            times: &self.times,
        }
    }

    /// A fired row at the held crossing `c`, `t` of the way from entry `c.index − 1` to
    /// `c.index` of `at` (the records' own places, or the increments' midpoints).
    pub fn fired_at(&self, detector: &str, c: HeldCrossing, t: f64, at: Placement) -> Transition {
        let i = c.index;
        let (coords, times) = (at.coords, at.times);
        Transition {
            fired: true,
            ambiguous: c.ambiguous,
            // NOTE: without a value before the crossing (the first increment of a stage) the
            // point is the crossing record's own.
            value: lerp(coords[i - 1], coords[i], t).or(coords[i]),
            step: Some(self.rows()[i].step),
            time: lerp(times[i - 1], times[i], t).or(times[i]),
            ..self.not_fired(detector)
        }
    }

    /// The common threshold detector: `signal` crosses `threshold` in `sense`, held for
    /// `persist` records, the crossing interpolated linearly in the signal; records without a
    /// value count as not past the threshold.
    pub fn threshold(
        &self,
        detector: &str,
        signal: &[Option<f64>],
        threshold: f64,
        sense: Sense,
        persist: usize,
        at: Placement,
    ) -> Transition {
        let holds: Vec<bool> = signal
            .iter()
            .map(|s| s.is_some_and(|s| sense.holds(s, threshold)))
            .collect();
        match first_held_crossing(&holds, persist) {
            Some(c) => {
                let t = crossing_fraction(signal[c.index - 1], signal[c.index], threshold);
                self.fired_at(detector, c, t, at)
            }
            None => self.not_fired(detector),
        }
    }

    /// [`Self::threshold`] placed at the records themselves, in the stage's direction.
    pub fn threshold_at_records(
        &self,
        detector: &str,
        signal: &[Option<f64>],
        threshold: f64,
        persist: usize,
    ) -> Transition {
        self.threshold(
            detector,
            signal,
            threshold,
            Sense::of(self.direction),
            persist,
            self.at_records(),
        )
    }
}
