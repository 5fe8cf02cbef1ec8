//! `size_distribution` (paper Fig. 4): the grading curve of the sample, percent passing by mass
//! against the diameter on a log axis, from the run's `sample.parquet` (`radius`, `mass`), and,
//! where the run's `run.toml` records it, the target distribution it was drawn from. Only the
//! columns' values are drawn: the sample's curve is their cumulative share, sorted by size.

use std::path::Path;

use super::canvas::{Curve, Figure, Panel, Scale};
use super::plots::SERIES_COLOURS;
use super::run::Run;
use super::table::Table;
use super::FigureError;

/// m → mm on the diameter axis.
const MM_PER_M: f64 = 1e3;

/// The figure, or `None` with a note when the run has no `sample.parquet` or no radii.
pub fn size_distribution(
    run: &Run,
    notes: &mut Vec<String>,
) -> Result<Option<Figure>, FigureError> {
    let path = run.dir.join("sample.parquet");
    if !path.is_file() {
        notes.push(format!(
            "{}: figure size_distribution skipped: no sample.parquet",
            run.dir.display()
        ));
        return Ok(None);
    }
    let sample = Table::read(&path)?;
    let Some(radius) = sample.numbers("radius")? else {
        notes.push(format!(
            "{}: figure size_distribution skipped: column `radius` missing",
            path.display()
        ));
        return Ok(None);
    };
    let mass = sample.numbers("mass")?;
    let mut grains: Vec<(f64, f64)> = (0..sample.rows)
        .filter_map(|i| {
            let d = 2.0 * radius[i]? * MM_PER_M;
            let w = mass.map_or(Some(1.0), |m| m[i])?;
            (d > 0.0 && w.is_finite()).then_some((d, w))
        })
        .collect();
    if grains.is_empty() {
        return Ok(None);
    }
    grains.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = grains.iter().map(|g| g.1).sum();
    let mut passing = 0.0;
    let mut points = Vec::with_capacity(grains.len());
    for (d, w) in grains {
        passing += w;
        points.push((d, 100.0 * passing / total));
    }
    let by = if mass.is_some() { "mass" } else { "number" };
    let mut curves = vec![Curve {
        label: format!("sample ({} spheres)", points.len()),
        colour: SERIES_COLOURS[0],
        dashed: false,
        segments: vec![points],
    }];
    match target_curve(&run.dir)? {
        Ok(target) => curves.push(target),
        Err(why) => notes.push(format!(
            "{}: size_distribution: {why}; the sample is drawn alone",
            run.dir.display()
        )),
    }
    Ok(Some(Figure {
        stem: "size_distribution".to_string(),
        panels: vec![Panel {
            title: "Size distribution: sample and target (paper Fig. 4)".to_string(),
            x_label: "diameter d (mm)".to_string(),
            y_label: format!("percent passing by {by} (%)"),
            curves,
            x_scale: Scale::Log10,
            y_range: Some((0.0, 102.0)),
            ..Default::default()
        }],
    }))
}

/// The target distribution of `run.toml`'s resolved parameters (`sample.psd`) as a curve: a
/// grading table's rows as given, a single size as a step. `Err` says why there is none.
fn target_curve(dir: &Path) -> Result<Result<Curve, String>, FigureError> {
    let Ok(text) = std::fs::read_to_string(dir.join("run.toml")) else {
        return Ok(Err("no run.toml, so the target is not recorded".to_string()));
    };
    let Ok(manifest) = text.parse::<toml::Table>() else {
        return Ok(Err("run.toml does not parse".to_string()));
    };
    let psd = manifest
        .get("parameters")
        .and_then(|p| p.get("sample"))
        .and_then(|s| s.get("psd"));
    let Some(psd) = psd else {
        return Ok(Err(
            "run.toml records no target psd (sample not generated)".to_string()
        ));
    };
    let kind = psd.get("kind").and_then(|k| k.as_str()).unwrap_or("");
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let points: Vec<(f64, f64)> = match kind {
        "table" => psd
            .get("rows")
            .and_then(|r| r.as_array())
            .into_iter()
            .flatten()
            .filter_map(|row| {
                let d = number(row.get("diameter_m")?)?;
                let pass = number(row.get("percent_passing")?)?;
                Some((d * MM_PER_M, pass))
            })
            .collect(),
        "mono" => match psd.get("d_m").and_then(number) {
            Some(d) => vec![(d * MM_PER_M, 0.0), (d * MM_PER_M, 100.0)],
            None => Vec::new(),
        },
        other => {
            return Ok(Err(format!(
                "the target psd `{other}` is given by number, not as a grading curve; not drawn"
            )))
        }
    };
    if points.is_empty() {
        return Ok(Err(format!("the target psd `{kind}` has no points")));
    }
    Ok(Ok(Curve {
        label: format!("target ({kind} psd of run.toml)"),
        colour: SERIES_COLOURS[1],
        dashed: true,
        segments: vec![points],
    }))
}
