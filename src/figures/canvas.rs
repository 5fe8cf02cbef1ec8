//! Drawing: a figure is a stack of panels, each a 2-D line chart with its legend to the right,
//! drawn the same way onto a PNG (1200 px wide, text ≥ 18 px) and an SVG. This file knows
//! plotters and pixels; it knows nothing of which physical quantity a curve is.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::FAMILY;
use super::FigureError;

/// Width of every figure (px).
pub const WIDTH_PX: u32 = 1200;
/// Height of one panel (px); a figure of one panel is 1200 × 900.
pub const PANEL_HEIGHT_PX: u32 = 900;
/// Width of the legend column at the right of each panel (px).
const LEGEND_WIDTH_PX: u32 = 400;
/// plotters' text size is the line height: the em (the CSS font size its SVG writes) is the
/// size / 1.24, and its ab_glyph PNG text is slightly larger still.
const LINE_PER_EM: f64 = 1.24;
/// Tick labels, tags and legend text: an 18.5 px em.
const TEXT_PX: f64 = 23.0;
/// Axis descriptions: a 21 px em.
const AXIS_PX: f64 = 26.0;
/// Panel titles: a 22.6 px em.
const TITLE_PX: f64 = 28.0;
/// Height of one legend row (px).
const LEGEND_ROW_PX: i32 = 29;

/// The smallest font size (em, px) any text of a figure has.
pub const MIN_FONT_EM_PX: f64 = TEXT_PX / LINE_PER_EM;

/// One branch of data: a polyline, broken where a value is null.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub colour: RGBColor,
    /// Dashed instead of solid (used to tell stages apart when colour tells quantities apart).
    pub dashed: bool,
    /// Unbroken runs of (x, y) points.
    pub segments: Vec<Vec<(f64, f64)>>,
}

impl Curve {
    /// Whether the curve has at least one point.
    pub fn is_empty(&self) -> bool {
        self.segments.iter().all(Vec::is_empty)
    }
}

/// A detected transition: a labelled vertical line at `x`.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Short tag written next to the line, in the plot.
    pub tag: String,
    /// Legend text (detector, stage, value).
    pub label: String,
    /// Position on the x axis.
    pub x: f64,
    /// Line colour.
    pub colour: RGBColor,
}

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Decades; values ≤ 0 are left out.
    Log10,
}

/// One chart.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x-axis description, with units.
    pub x_label: String,
    /// y-axis description, with units.
    pub y_label: String,
    /// The data.
    pub curves: Vec<Curve>,
    /// The detected transitions.
    pub markers: Vec<Marker>,
    /// Draw the line y = 0.
    pub zero_line: bool,
    /// x mapping.
    pub x_scale: Scale,
    /// y mapping.
    pub y_scale: Scale,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
}

/// A figure: written as `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name without extension.
    pub stem: String,
    /// Panels, stacked top to bottom.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// Pixel size (width, height): one [`PANEL_HEIGHT_PX`] per panel up to two, then 450 px each.
    pub fn size_px(&self) -> (u32, u32) {
        let n = self.panels.len().max(1) as u32;
        let height = if n == 1 {
            PANEL_HEIGHT_PX
        } else {
            (450 * n).max(PANEL_HEIGHT_PX)
        };
        (WIDTH_PX, height)
    }

    /// Writes the PNG and the SVG into `dir`, returning their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
        super::font::ensure_registered()?;
        let size = self.size_px();
        let png = dir.join(format!("{}.png", self.stem));
        let svg = dir.join(format!("{}.svg", self.stem));
        let draw_error = |path: &Path, message: String| FigureError::Draw {
            path: path.to_path_buf(),
            message,
        };
        {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            self.draw(&root).map_err(|m| draw_error(&png, m))?;
            root.present()
                .map_err(|e| draw_error(&png, e.to_string()))?;
        }
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            self.draw(&root).map_err(|m| draw_error(&svg, m))?;
            root.present()
                .map_err(|e| draw_error(&svg, e.to_string()))?;
        }
        Ok(vec![png, svg])
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// The (lo, hi) of the values, widened by 4 % (or by a unit-ish amount when flat).
fn padded_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.04 * span
    } else if lo != 0.0 {
        0.1 * lo.abs()
    } else {
        1.0
    };
    Some((lo - pad, hi + pad))
}

/// Superscript digits for decade labels (`10⁻³`).
fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// Tick label of a log₁₀ axis position.
fn decade_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        format!("10{}", superscript(v.round() as i64))
    } else {
        // Between decades: two significant digits, plainly where that is short.
        let x = 10f64.powf(*v);
        if (1e-3..1e4).contains(&x) {
            let digits = (1 - x.log10().floor() as i32).max(0) as usize;
            format!("{x:.digits$}")
        } else {
            format!("{x:.1e}")
        }
    }
}

/// Tick label of a linear axis spanning `span`: short, no float noise (a tick within 1e-9 of
/// the span from zero is zero).
fn linear_label(v: &f64, span: f64) -> String {
    let a = v.abs();
    if a <= 1e-9 * span.abs() {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_string()
        } else {
            s.to_string()
        }
    }
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (width, _) = area.dim_in_pixel();
    let (plot_area, legend_area) = area.split_horizontally(width.saturating_sub(LEGEND_WIDTH_PX));

    let map = |scale: Scale, v: f64| match scale {
        Scale::Linear => Some(v),
        Scale::Log10 => (v > 0.0).then(|| v.log10()),
    };
    let curves: Vec<Vec<Vec<(f64, f64)>>> = panel
        .curves
        .iter()
        .map(|c| {
            c.segments
                .iter()
                .map(|s| {
                    s.iter()
                        .filter_map(|&(x, y)| {
                            Some((map(panel.x_scale, x)?, map(panel.y_scale, y)?))
                        })
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect()
                })
                .collect()
        })
        .collect();
    let all_points = || curves.iter().flatten().flatten();
    let x_range = padded_range(
        all_points()
            .map(|p| p.0)
            .chain(panel.markers.iter().filter_map(|m| map(panel.x_scale, m.x))),
    )
    .unwrap_or((0.0, 1.0));
    let y_range = match panel.y_range {
        Some((lo, hi)) => (lo, hi),
        None => padded_range(
            all_points()
                .map(|p| p.1)
                .chain(panel.zero_line.then_some(0.0)),
        )
        .unwrap_or((0.0, 1.0)),
    };

    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&panel.title, (FAMILY, TITLE_PX))
        .margin(16)
        .x_label_area_size(80)
        .y_label_area_size(115)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
    let (log_x, log_y) = (panel.x_scale == Scale::Log10, panel.y_scale == Scale::Log10);
    let x_label = |v: &f64| linear_label(v, x_range.1 - x_range.0);
    let y_label = |v: &f64| linear_label(v, y_range.1 - y_range.0);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style((FAMILY, AXIS_PX))
        .label_style((FAMILY, TEXT_PX))
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(if log_x { &decade_label } else { &x_label })
        .y_label_formatter(if log_y { &decade_label } else { &y_label })
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    if panel.zero_line && y_range.0 < 0.0 && y_range.1 > 0.0 {
        chart.draw_series(LineSeries::new(
            vec![(x_range.0, 0.0), (x_range.1, 0.0)],
            BLACK.stroke_width(1),
        ))?;
    }

    for (curve, segments) in panel.curves.iter().zip(&curves) {
        let style = curve.colour.stroke_width(3);
        for seg in segments {
            // NOTE: a stage held at one point of this plane (a triaxial stage at constant φ and p
            // on p–φ) would be an invisible zero-length line: draw it as a dot.
            let one_point = seg.iter().all(|p| *p == seg[0]);
            if one_point {
                chart.draw_series(std::iter::once(Circle::new(seg[0], 6, style.filled())))?;
            } else if curve.dashed {
                chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 14, 8, style))?;
            } else {
                // One path per pair of points: a 3 px polyline through a noisy signal (a
                // percolation index jumping between 0.2 and 1 from record to record) gets miter
                // joins that spike far outside the panel; separate segments have no joins.
                chart.draw_series(
                    seg.windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                )?;
            }
        }
    }

    for (i, m) in panel.markers.iter().enumerate() {
        let Some(mx) = map(panel.x_scale, m.x) else {
            continue;
        };
        let style = m.colour.stroke_width(2);
        chart.draw_series(DashedLineSeries::new(
            vec![(mx, y_range.0), (mx, y_range.1)],
            10,
            6,
            style,
        ))?;
        // NOTE: tags are stacked one row each below the top so that transitions at nearly the
        // same x (they cluster at φ_c) stay readable; the legend gives the numbers.
        let font = (FAMILY, TEXT_PX).into_font().color(&m.colour);
        let (w, h) = chart
            .plotting_area()
            .estimate_text_size(&m.tag, &font)
            .unwrap_or((0, 0));
        let top = 6 + LEGEND_ROW_PX * i as i32;
        // A light backing keeps the tag readable where it crosses the neighbouring lines.
        let tag = EmptyElement::at((mx, y_range.1))
            + Rectangle::new(
                [(4, top - 2), (8 + w as i32, top + h as i32 + 3)],
                WHITE.mix(0.85).filled(),
            )
            + Text::new(m.tag.clone(), (6, top), font);
        chart.plotting_area().draw(&tag)?;
    }

    draw_legend(panel, &legend_area)
}

fn draw_legend<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (_, height) = area.dim_in_pixel();
    let rows = (height as i32 - 60) / LEGEND_ROW_PX;
    let text = (FAMILY, TEXT_PX).into_font().color(&BLACK);
    let mut y = 50;
    let entries: Vec<(RGBColor, bool, &str)> = panel
        .curves
        .iter()
        .filter(|c| !c.is_empty())
        .map(|c| (c.colour, c.dashed, c.label.as_str()))
        .chain(
            panel
                .markers
                .iter()
                .map(|m| (m.colour, true, m.label.as_str())),
        )
        .collect();
    for (n, (colour, dashed, label)) in entries.iter().enumerate() {
        if n as i32 == rows - 1 && entries.len() as i32 > rows {
            area.draw(&Text::new(
                format!("… {} more", entries.len() - n),
                (8, y),
                text.clone(),
            ))?;
            break;
        }
        let yc = y + (TEXT_PX / LINE_PER_EM) as i32 / 2 + 2;
        let style = colour.stroke_width(3);
        if *dashed {
            area.draw(&PathElement::new(vec![(8, yc), (20, yc)], style))?;
            area.draw(&PathElement::new(vec![(28, yc), (40, yc)], style))?;
        } else {
            area.draw(&PathElement::new(vec![(8, yc), (40, yc)], style))?;
        }
        for line in wrap_to_width(
            label,
            |t| area.estimate_text_size(t, &text).map_or(0, |(w, _)| w),
            LEGEND_WIDTH_PX - 60,
        ) {
            area.draw(&Text::new(line, (50, y), text.clone()))?;
            y += LEGEND_ROW_PX;
        }
    }
    Ok(())
}

/// Splits `label` into lines no wider than `max_px` (as `width_px` measures them), breaking
/// only after a comma or before a parenthesis so that `φ = 0.6395` stays whole; a unit wider
/// than `max_px` stays whole.
fn wrap_to_width(label: &str, width_px: impl Fn(&str) -> u32, max_px: u32) -> Vec<String> {
    let mut units: Vec<String> = Vec::new();
    for part in label.split_inclusive(", ") {
        let mut rest = part.trim_end();
        while let Some(i) = rest.match_indices(" (").map(|(i, _)| i).find(|&i| i > 0) {
            units.push(rest[..i].to_string());
            rest = &rest[i + 1..];
        }
        units.push(rest.to_string());
    }
    let mut lines: Vec<String> = Vec::new();
    let mut current = String::new();
    for unit in units {
        let candidate = if current.is_empty() {
            unit.clone()
        } else {
            format!("{current} {unit}")
        };
        if width_px(&candidate) <= max_px || current.is_empty() {
            current = candidate;
        } else {
            lines.push(std::mem::replace(&mut current, format!("  {unit}")));
        }
    }
    lines.push(current);
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decade_labels_use_superscripts() {
        assert_eq!(decade_label(&-3.0), "10⁻³");
        assert_eq!(decade_label(&2.0), "10²");
        assert_eq!(decade_label(&-0.5), "0.32");
        assert_eq!(decade_label(&1.5), "32");
        assert_eq!(decade_label(&0.5), "3.2");
        assert_eq!(decade_label(&5.5), "3.2e5");
    }

    #[test]
    fn linear_labels_have_no_float_noise() {
        assert_eq!(linear_label(&0.30000000000000004, 1.0), "0.3");
        assert_eq!(linear_label(&-0.0, 1.0), "0");
        assert_eq!(linear_label(&-5.6e-17, 0.6), "0");
        assert_eq!(linear_label(&0.64, 1.0), "0.64");
        assert_eq!(linear_label(&2.5e-5, 1e-4), "2.5e-5");
    }

    #[test]
    fn long_legend_labels_wrap_at_spaces() {
        let width = |t: &str| 10 * t.chars().count() as u32;
        assert_eq!(
            wrap_to_width("stress, stage 1: N = 3.2500 (ambiguous)", width, 280),
            vec!["stress, stage 1: N = 3.2500", "  (ambiguous)"]
        );
        assert_eq!(
            wrap_to_width("percolation_k1, stage 0: φ = 0.6395", width, 280),
            vec!["percolation_k1,", "  stage 0: φ = 0.6395"]
        );
        assert_eq!(
            wrap_to_width("x, stage 0: compress", width, 280),
            vec!["x, stage 0: compress"]
        );
        assert_eq!(wrap_to_width("short", width, 280), vec!["short"]);
        // Odd labels never panic: empty, blank parts, a multi-byte first character.
        assert_eq!(wrap_to_width("", width, 280), vec![""]);
        assert_eq!(wrap_to_width("x,  ", width, 280), vec!["x, "]);
        assert_eq!(wrap_to_width("φ (a)", width, 280), vec!["φ (a)"]);
    }

    #[test]
    fn padded_range_fits_and_pads() {
        assert_eq!(
            padded_range([1.0, 3.0, f64::NAN].into_iter()),
            Some((0.92, 3.08))
        );
        assert_eq!(padded_range([0.0].into_iter()), Some((-1.0, 1.0)));
        assert_eq!(padded_range(std::iter::empty()), None);
    }
}
