//! Which figures a run gets and what is on them (the paper's figure numbers in each builder's
//! doc). Each builder reads columns by name and returns `None`, with a note, when a column it
//! needs is absent or holds no data; the others are still drawn.

use plotters::style::RGBColor;

use super::canvas::{Curve, Figure, LegendEntry, Marker, Panel, Scale, Swatch};
use super::coordinate::Coordinate;
use super::run::{Run, Stage};
use super::{FigureError, RenderOptions};

/// Pa → kPa on stress axes.
pub(crate) const KPA_PER_PA: f64 = 1e-3;

/// Colours of a figure's series, stages or sweep values (a colour-blind-safe ten-colour
/// cycle: six of Okabe and Ito's "Color Universal Design" colours, without black and yellow,
/// and four more).
pub(crate) const SERIES_COLOURS: [RGBColor; 10] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(120, 94, 240),
    RGBColor(100, 100, 100),
    RGBColor(170, 51, 119),
    RGBColor(68, 119, 170),
];

/// Transitions drawn on every panel whose coordinate matches.
const COMMON_DETECTORS: [&str; 4] = ["stress", "w2_micro", "coord_cr_6", "percolation_k1"];

/// A fixed colour per detector so that a transition looks the same on every figure.
pub(crate) fn detector_colour(detector: &str) -> RGBColor {
    match detector {
        "stress" => RGBColor(0, 0, 0),
        "q_peak" | "yield_stress" => RGBColor(90, 90, 90),
        "q_max" => RGBColor(0, 150, 170),
        "w2_micro" | "w2_macro" => RGBColor(200, 0, 0),
        "w2_micro_vanish" | "w2_macro_vanish" => RGBColor(120, 0, 40),
        "coord_cr_6" | "coord_star_6" => RGBColor(0, 70, 200),
        "coord_mech_iso" | "coord_mech_thornton_iso" | "nonrattler_0.83" => RGBColor(0, 140, 70),
        "energy_ratio" | "epot_zero" => RGBColor(150, 60, 170),
        "pressure_fit" => RGBColor(140, 100, 0),
        d if d.starts_with("percolation_k") => RGBColor(220, 120, 0),
        _ => RGBColor(120, 120, 120),
    }
}

/// All figures of a run, drawn with the default options, with notes on what was skipped.
pub fn figures_of(run: &Run, notes: &mut Vec<String>) -> Result<Vec<Figure>, FigureError> {
    figures_with(run, &RenderOptions::default(), notes)
}

/// All figures of a run, drawn with `options`, with notes on what was skipped.
pub fn figures_with(
    run: &Run,
    options: &RenderOptions,
    notes: &mut Vec<String>,
) -> Result<Vec<Figure>, FigureError> {
    let mut figures = Vec::new();
    let mut push = |f: Option<Figure>| figures.extend(f);
    let p_scale = if options.log_p {
        Scale::Log10
    } else {
        Scale::Linear
    };
    push(pressure_phi_on(run, p_scale, notes)?);
    push(energy_ratio_phi(run, notes)?);
    push(potential_energy_phi(run, notes)?);
    for c in coordinates_present(run) {
        push(coordination(run, c, notes)?);
        push(second_order_work(run, c, notes)?);
        push(percolation(run, c, notes)?);
    }
    push(deviator(run, Coordinate::EpsAStage, notes)?);
    push(deviator(run, Coordinate::Cycle, notes)?);
    push(super::stress_path::stress_path(run, notes)?);
    push(super::size_distribution::size_distribution(run, notes)?);
    Ok(figures)
}

/// The natural coordinates of the run's stages, in a fixed order.
fn coordinates_present(run: &Run) -> Vec<Coordinate> {
    let mut cs: Vec<Coordinate> = run.stages.iter().filter_map(|s| s.coordinate).collect();
    cs.sort();
    cs.dedup();
    cs
}

/// (x, y) runs of one stage, broken at nulls and non-finite values.
fn segments(
    stage: &Stage,
    x: &[Option<f64>],
    x_scale: f64,
    y: &[Option<f64>],
    y_scale: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &r in &stage.rows {
        match (x[r], y[r]) {
            (Some(a), Some(b)) if a.is_finite() && b.is_finite() => {
                out.last_mut()
                    .expect("never empty")
                    .push((a * x_scale, b * y_scale));
            }
            _ => {
                if !out.last().expect("never empty").is_empty() {
                    out.push(Vec::new());
                }
            }
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// Vertical lines of the fired transitions located in `c`, of the stages in `stages`, whose
/// detector `wanted` accepts.
fn markers(
    run: &Run,
    c: Coordinate,
    stages: &[&Stage],
    wanted: &dyn Fn(&str) -> bool,
) -> Vec<Marker> {
    run.transitions
        .iter()
        .filter(|t| t.coordinate == c && stages.iter().any(|s| s.index == t.stage))
        .filter(|t| COMMON_DETECTORS.contains(&t.detector.as_str()) || wanted(&t.detector))
        .map(|t| {
            let unit = if c == Coordinate::EpsAStage { " %" } else { "" };
            Marker {
                detector: t.detector.clone(),
                // Stages numbered from 1, as `jam check` numbers them.
                label: format!(
                    "{}, stage {}: {} = {:.4}{unit}{}",
                    t.detector,
                    t.stage + 1,
                    c.symbol(),
                    t.value,
                    if t.ambiguous { " (ambiguous)" } else { "" }
                ),
                x: t.value,
                colour: detector_colour(&t.detector),
            }
        })
        .collect()
}

/// Grey of the line-style entries of a grouped legend.
const STYLE_KEY_GREY: RGBColor = RGBColor(90, 90, 90);

/// A grouped legend for curves coloured by quantity and dashed by stage: one entry per quantity
/// that has data, then (with more than one stage) one grey entry per stage's line style.
fn grouped_legend(
    curves: &[Curve],
    quantities: &[(&str, RGBColor)],
    stages: &[&Stage],
) -> Vec<LegendEntry> {
    let mut out: Vec<LegendEntry> = quantities
        .iter()
        .filter(|(name, _)| {
            curves
                .iter()
                .any(|c| !c.is_empty() && c.label.starts_with(&format!("{name}, ")))
        })
        .map(|&(name, colour)| LegendEntry {
            colour,
            swatch: Swatch::Line,
            label: name.to_string(),
        })
        .collect();
    if stages.len() > 1 {
        out.extend(stages.iter().enumerate().map(|(j, s)| LegendEntry {
            colour: STYLE_KEY_GREY,
            swatch: if j % 2 == 1 {
                Swatch::Dashed
            } else {
                Swatch::Line
            },
            label: s.label(),
        }));
    }
    out
}

/// A note that a figure is skipped for want of a column.
pub(crate) fn skipped(run: &Run, figure: &str, column: &str, notes: &mut Vec<String>) {
    notes.push(format!(
        "{}: figure {figure} skipped: column `{column}` missing or empty",
        run.dir.display()
    ));
}

/// One curve per stage of `y` against `x`.
pub(crate) fn per_stage_curves(
    stages: &[&Stage],
    x: &[Option<f64>],
    x_scale: f64,
    y: &[Option<f64>],
    y_scale: f64,
) -> Vec<Curve> {
    stages
        .iter()
        .enumerate()
        .map(|(i, s)| Curve {
            label: s.label(),
            colour: SERIES_COLOURS[i % SERIES_COLOURS.len()],
            dashed: false,
            segments: segments(s, x, x_scale, y, y_scale),
        })
        .collect()
}

/// One curve per stage of the series column `column` against the coordinate `c` (values `x`),
/// labelled `<name>, <stage>`, alternate stages dashed; none, with a note, when the column is
/// missing.
#[allow(clippy::too_many_arguments)]
fn column_curves(
    run: &Run,
    stem: &str,
    column: &str,
    name: &str,
    colour: RGBColor,
    stages: &[&Stage],
    x: &[Option<f64>],
    c: Coordinate,
    notes: &mut Vec<String>,
) -> Result<Vec<Curve>, FigureError> {
    let Some(y) = run.series.numbers(column)? else {
        notes.push(format!(
            "{}: {stem}: column `{column}` missing; its curve is left out",
            run.dir.display()
        ));
        return Ok(Vec::new());
    };
    Ok(stages
        .iter()
        .enumerate()
        .map(|(j, s)| Curve {
            label: format!("{name}, {}", s.label()),
            colour,
            dashed: j % 2 == 1,
            segments: segments(s, x, c.column_scale(), y, 1.0),
        })
        .collect())
}

/// (a) Mean stress p (kPa) against φ, each stage its own branch — paper Figs 5, 10.
pub fn pressure_phi(run: &Run, notes: &mut Vec<String>) -> Result<Option<Figure>, FigureError> {
    pressure_phi_on(run, Scale::Linear, notes)
}

/// As [`pressure_phi`], with the p axis of `p_scale`: on [`Scale::Log10`] the jamming region is
/// not squeezed, and the records with p ≤ 0 (unjammed) are left out with a note.
pub fn pressure_phi_on(
    run: &Run,
    p_scale: Scale,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let (Some(phi), Some(p)) = (run.series.numbers("phi")?, run.series.numbers("p")?) else {
        skipped(run, "p_phi", "phi or p", notes);
        return Ok(None);
    };
    let stages: Vec<&Stage> = run.stages.iter().collect();
    let curves = per_stage_curves(&stages, phi, 1.0, p, KPA_PER_PA);
    let drawable = |v: f64| p_scale == Scale::Linear || v > 0.0;
    if !curves
        .iter()
        .flat_map(|c| c.segments.iter().flatten())
        .any(|pt| drawable(pt.1))
    {
        skipped(run, "p_phi", "p", notes);
        return Ok(None);
    }
    if p_scale == Scale::Log10 {
        let left_out = stages
            .iter()
            .flat_map(|s| &s.rows)
            .filter(|&&r| p[r].is_some_and(|v| v <= 0.0))
            .count();
        if left_out > 0 {
            notes.push(format!(
                "{}: p_phi: {left_out} record(s) with p ≤ 0 left out of the log-p axis",
                run.dir.display()
            ));
        }
    }
    let phi_stages = run.stages_in(Coordinate::Phi);
    let wanted = |d: &str| matches!(d, "pressure_fit" | "energy_ratio" | "coord_star_6");
    let log = if p_scale == Scale::Log10 {
        ", log p"
    } else {
        ""
    };
    Ok(Some(Figure {
        stem: "p_phi".to_string(),
        panels: vec![Panel {
            title: format!("Mean stress p against φ{log} (paper Figs 5, 10)"),
            x_label: Coordinate::Phi.axis_label().to_string(),
            y_label: "mean stress p (kPa)".to_string(),
            curves,
            markers: markers(run, Coordinate::Phi, &phi_stages, &wanted),
            y_scale: p_scale,
            ..Default::default()
        }],
    }))
}

/// (b) Kinetic-to-potential energy ratio against φ, log y — paper Figs 7, 12.
pub fn energy_ratio_phi(run: &Run, notes: &mut Vec<String>) -> Result<Option<Figure>, FigureError> {
    let (Some(phi), Some(ratio)) = (
        run.series.numbers("phi")?,
        run.series.numbers("energy_ratio")?,
    ) else {
        skipped(run, "energy_ratio_phi", "phi or energy_ratio", notes);
        return Ok(None);
    };
    let stages: Vec<&Stage> = run.stages.iter().collect();
    let curves = per_stage_curves(&stages, phi, 1.0, ratio, 1.0);
    let any_positive = curves
        .iter()
        .flat_map(|c| c.segments.iter().flatten())
        .any(|p| p.1 > 0.0);
    if !any_positive {
        skipped(run, "energy_ratio_phi", "energy_ratio", notes);
        return Ok(None);
    }
    let phi_stages = run.stages_in(Coordinate::Phi);
    let wanted = |d: &str| matches!(d, "energy_ratio" | "epot_zero");
    Ok(Some(Figure {
        stem: "energy_ratio_phi".to_string(),
        panels: vec![Panel {
            title: "Energy ratio E_kin/E_pot against φ (paper Figs 7, 12)".to_string(),
            x_label: Coordinate::Phi.axis_label().to_string(),
            y_label: "energy ratio E_kin / E_pot".to_string(),
            curves,
            markers: markers(run, Coordinate::Phi, &phi_stages, &wanted),
            zero_line: false,
            x_scale: Scale::Linear,
            y_scale: Scale::Log10,
            y_range: None,
            ..Default::default()
        }],
    }))
}

/// (b′) Potential (elastic) energy E_pot (J) against φ, each stage its own branch — paper Figs
/// 8, 13, where it drops to zero at unjamming.
pub fn potential_energy_phi(
    run: &Run,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let (Some(phi), Some(e_pot)) = (run.series.numbers("phi")?, run.series.numbers("e_pot")?)
    else {
        skipped(run, "e_pot_phi", "phi or e_pot", notes);
        return Ok(None);
    };
    let stages: Vec<&Stage> = run.stages.iter().collect();
    let curves = per_stage_curves(&stages, phi, 1.0, e_pot, 1.0);
    if curves.iter().all(Curve::is_empty) {
        skipped(run, "e_pot_phi", "e_pot", notes);
        return Ok(None);
    }
    let phi_stages = run.stages_in(Coordinate::Phi);
    let wanted = |d: &str| matches!(d, "epot_zero");
    Ok(Some(Figure {
        stem: "e_pot_phi".to_string(),
        panels: vec![Panel {
            title: "Potential energy E_pot against φ (paper Figs 8, 13)".to_string(),
            x_label: Coordinate::Phi.axis_label().to_string(),
            y_label: "potential energy E_pot (J)".to_string(),
            curves,
            markers: markers(run, Coordinate::Phi, &phi_stages, &wanted),
            ..Default::default()
        }],
    }))
}

/// The x column of coordinate `c`, or a note and `None`.
fn x_column<'a>(
    run: &'a Run,
    c: Coordinate,
    figure: &str,
    notes: &mut Vec<String>,
) -> Result<Option<&'a [Option<f64>]>, FigureError> {
    let x = run.series.numbers(c.column())?;
    if x.is_none() {
        skipped(run, figure, c.column(), notes);
    }
    Ok(x)
}

/// (c) C^r, C*, Z_m and Z_iso against the stages' natural coordinate — paper Figs 9, 14, 17,
/// 21, 25.
pub fn coordination(
    run: &Run,
    c: Coordinate,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let stem = format!("coordination_{}", c.file_suffix());
    let Some(x) = x_column(run, c, &stem, notes)? else {
        return Ok(None);
    };
    let stages = run.stages_in(c);
    let quantities: [(&str, &str, RGBColor); 4] = [
        ("coord_cr", "C^r", RGBColor(0, 114, 178)),
        ("coord_star", "C*", RGBColor(213, 94, 0)),
        ("coord_mech", "Z_m", RGBColor(0, 158, 115)),
        ("coord_iso", "Z_iso", RGBColor(120, 94, 240)),
    ];
    let symbols: Vec<(&str, RGBColor)> = quantities.iter().map(|q| (q.1, q.2)).collect();
    let mut curves = Vec::new();
    for (column, symbol, colour) in quantities {
        curves.extend(column_curves(
            run, &stem, column, symbol, colour, &stages, x, c, notes,
        )?);
    }
    if curves.iter().all(Curve::is_empty) {
        skipped(
            run,
            &stem,
            "coord_cr, coord_star, coord_mech, coord_iso",
            notes,
        );
        return Ok(None);
    }
    let wanted = |d: &str| {
        matches!(
            d,
            "coord_star_6" | "coord_mech_iso" | "coord_mech_thornton_iso" | "nonrattler_0.83"
        )
    };
    Ok(Some(Figure {
        stem,
        panels: vec![Panel {
            title: "Coordination numbers (paper Figs 9, 14, 17, 21, 25)".to_string(),
            x_label: c.axis_label().to_string(),
            y_label: "coordination number".to_string(),
            markers: markers(run, c, &stages, &wanted),
            legend: Some(grouped_legend(&curves, &symbols, &stages)),
            curves,
            zero_line: false,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            y_range: None,
            ..Default::default()
        }],
    }))
}

/// (d) Normalised micro second-order work against the natural coordinate, with the zero line —
/// paper Figs 9, 14, 17, 18, 21, 24.
pub fn second_order_work(
    run: &Run,
    c: Coordinate,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let stem = format!("w2_micro_{}", c.file_suffix());
    let Some(x) = x_column(run, c, &stem, notes)? else {
        return Ok(None);
    };
    let Some(w2) = run.series.numbers("w2_micro_norm")? else {
        skipped(run, &stem, "w2_micro_norm", notes);
        return Ok(None);
    };
    let stages = run.stages_in(c);
    let curves = per_stage_curves(&stages, x, c.column_scale(), w2, 1.0);
    if curves.iter().all(Curve::is_empty) {
        skipped(run, &stem, "w2_micro_norm", notes);
        return Ok(None);
    }
    let wanted = |d: &str| matches!(d, "w2_macro" | "w2_micro_vanish");
    Ok(Some(Figure {
        stem,
        panels: vec![Panel {
            title: "Second-order work (paper Figs 9, 14, 17, 18, 21, 24)".to_string(),
            x_label: c.axis_label().to_string(),
            y_label: "W2_micro / Σ|δf||δl|".to_string(),
            markers: markers(run, c, &stages, &wanted),
            curves,
            zero_line: true,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            y_range: None,
            ..Default::default()
        }],
    }))
}

/// The configured percolation thresholds: the `K` of every `perc_k{K}_x` column, as written
/// (`1`, `1p5`), sorted by value.
pub fn percolation_ks(run: &Run) -> Vec<String> {
    let mut ks: Vec<(f64, String)> = run
        .series
        .columns
        .keys()
        .filter_map(|name| {
            let k = name.strip_prefix("perc_k")?.strip_suffix("_x")?;
            if k.ends_with("_wrap") {
                return None;
            }
            let value: f64 = k.replace('p', ".").parse().ok()?;
            Some((value, k.to_string()))
        })
        .collect();
    ks.sort_by(|a, b| a.0.total_cmp(&b.0));
    ks.into_iter().map(|(_, k)| k).collect()
}

/// (e) Percolation indices of the strong-force network, one panel per k, one colour per
/// direction — paper Figs 6, 11, 16, 20, 23.
pub fn percolation(
    run: &Run,
    c: Coordinate,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let stem = format!("percolation_{}", c.file_suffix());
    let ks = percolation_ks(run);
    if ks.is_empty() {
        skipped(run, &stem, "perc_k*_x", notes);
        return Ok(None);
    }
    let Some(x) = x_column(run, c, &stem, notes)? else {
        return Ok(None);
    };
    let stages = run.stages_in(c);
    let directions: [(&str, RGBColor); 3] = [
        ("x", RGBColor(0, 114, 178)),
        ("y", RGBColor(213, 94, 0)),
        ("z", RGBColor(0, 158, 115)),
    ];
    let mut panels = Vec::new();
    for k in &ks {
        let k_text = k.replace('p', ".");
        let mut curves = Vec::new();
        for (dir, colour) in directions {
            let column = format!("perc_k{k}_{dir}");
            curves.extend(column_curves(
                run, &stem, &column, dir, colour, &stages, x, c, notes,
            )?);
        }
        let own = format!("percolation_k{k}");
        // The extent detector and its variants (`_fragile`, `_wrap`, …) of this k.
        let wanted = |d: &str| {
            d.strip_prefix(own.as_str())
                .is_some_and(|rest| rest.is_empty() || rest.starts_with('_'))
        };
        let mut markers = markers(run, c, &stages, &wanted);
        if k != "1" {
            // NOTE: percolation_k1 is a common detector; on another k's panel it would mislead.
            markers.retain(|m| m.detector != "percolation_k1");
        }
        panels.push(Panel {
            title: format!("Strong network f ≥ {k_text}·f_avg (paper Figs 6, 11, 16, 20, 23)"),
            x_label: c.axis_label().to_string(),
            y_label: "percolation index min(1, ξ_i/L_i)".to_string(),
            legend: Some(grouped_legend(&curves, &directions, &stages)),
            curves,
            markers,
            zero_line: false,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            y_range: Some((0.0, 1.05)),
            ..Default::default()
        });
    }
    if panels.iter().all(|p| p.curves.iter().all(Curve::is_empty)) {
        skipped(run, &stem, "perc_k*", notes);
        return Ok(None);
    }
    Ok(Some(Figure { stem, panels }))
}

/// (f) Deviator stress q (kPa, solid) and mean stress p (kPa, dashed) of the triaxial and
/// cyclic stages against ε_a of the stage (%) — paper Figs 15, 18, 22, 24, 25 — or of the cyclic
/// stages against the cycle count — paper Fig. 19.
pub fn deviator(
    run: &Run,
    c: Coordinate,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let kinds: &[&str] = match c {
        Coordinate::EpsAStage => &["triaxial", "cyclic"],
        Coordinate::Cycle => &["cyclic"],
        _ => return Ok(None),
    };
    let stages: Vec<&Stage> = run
        .stages
        .iter()
        .filter(|s| kinds.contains(&s.kind.as_str()))
        .collect();
    if stages.is_empty() {
        return Ok(None);
    }
    let stem = format!("q_{}", c.file_suffix());
    let Some(x) = x_column(run, c, &stem, notes)? else {
        return Ok(None);
    };
    let Some(q) = run.series.numbers("q")? else {
        skipped(run, &stem, "q", notes);
        return Ok(None);
    };
    let mut curves: Vec<Curve> = per_stage_curves(&stages, x, c.column_scale(), q, KPA_PER_PA)
        .into_iter()
        .map(|mut k| {
            k.label = format!("q, {}", k.label);
            k
        })
        .collect();
    if curves.iter().all(Curve::is_empty) {
        skipped(run, &stem, "q", notes);
        return Ok(None);
    }
    // The mean stress beside q, dashed in the stage's colour, as the paper's stress–strain
    // figures draw both (Figs 15, 22).
    match run.series.numbers("p")? {
        Some(p) => curves.extend(
            per_stage_curves(&stages, x, c.column_scale(), p, KPA_PER_PA)
                .into_iter()
                .map(|mut k| {
                    k.label = format!("p, {}", k.label);
                    k.dashed = true;
                    k
                }),
        ),
        None => notes.push(format!(
            "{}: {stem}: column `p` missing; its curve is left out",
            run.dir.display()
        )),
    }
    let wanted = |d: &str| matches!(d, "q_peak" | "q_max" | "yield_stress" | "w2_macro");
    Ok(Some(Figure {
        stem,
        panels: vec![Panel {
            title: match c {
                Coordinate::Cycle => "q and p against the cycle count (paper Fig. 19)",
                _ => "Stress–strain: q and p (paper Figs 15, 18, 22, 24, 25)",
            }
            .to_string(),
            x_label: c.axis_label().to_string(),
            y_label: "q, p (kPa)".to_string(),
            markers: markers(run, c, &stages, &wanted),
            curves,
            zero_line: true,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            y_range: None,
            ..Default::default()
        }],
    }))
}
