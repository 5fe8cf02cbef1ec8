//! Drawing: a figure is a stack of panels, each a 2-D line chart with its legend in a strip
//! below it (two columns across the full width), drawn the same way onto a PNG (1200 px wide,
//! text ≥ 18 px) and an SVG. Transitions are numbered tags in a strip above the data, tied to
//! their lines by a short leader and listed by number in the legend. This file knows plotters and
//! pixels; it knows nothing of which physical quantity a curve is.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::FAMILY;
use super::FigureError;

/// Width of every figure (px).
pub const WIDTH_PX: u32 = 1200;
/// Height of a one-panel figure's chart (px), without its legend strip; with a legend of up to
/// three rows the figure is 1200 × 900.
pub const PANEL_HEIGHT_PX: u32 = 900;
/// Chart height of each panel of a figure with more than one panel (px).
const STACKED_CHART_PX: u32 = 450;
/// Columns of the legend strip.
const LEGEND_COLUMNS: u32 = 2;
/// Left margin of the legend strip (px).
const LEGEND_LEFT_PX: u32 = 24;
/// Room above and below the legend rows (px).
const LEGEND_PAD_PX: u32 = 12;
/// Height of the strip above the data that holds the transition tags (px).
const TAG_STRIP_PX: u32 = 34;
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

/// A detected transition: a dashed vertical line at `x`, numbered above the data (numbers
/// ascending with x) and listed by number in the legend.
#[derive(Clone, Debug)]
pub struct Marker {
    /// The detector's name.
    pub detector: String,
    /// Legend text (detector, stage, value).
    pub label: String,
    /// Position on the x axis.
    pub x: f64,
    /// Line colour.
    pub colour: RGBColor,
}

/// A point on a curve worth naming (a transition on a stress path): a filled dot with a
/// numbered tag, listed in the legend.
#[derive(Clone, Debug)]
pub struct Point {
    /// Legend text.
    pub label: String,
    /// Position (x, y) in axis units.
    pub at: (f64, f64),
    /// Dot colour.
    pub colour: RGBColor,
}

/// How an axis maps values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Decades; values ≤ 0 are left out.
    Log10,
}

/// How a legend entry's swatch is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Swatch {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// A filled dot.
    Dot,
    /// A numbered transition tag.
    Tag(String),
}

/// One legend entry: a swatch in a colour and its text.
#[derive(Clone, Debug)]
pub struct LegendEntry {
    /// Swatch colour.
    pub colour: RGBColor,
    /// Swatch kind.
    pub swatch: Swatch,
    /// Text.
    pub label: String,
}

/// One chart.
#[derive(Clone, Debug, Default)]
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
    /// Named points on the curves.
    pub points: Vec<Point>,
    /// Draw the line y = 0.
    pub zero_line: bool,
    /// x mapping.
    pub x_scale: Scale,
    /// y mapping.
    pub y_scale: Scale,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// The curve part of the legend when it is grouped (one entry per colour and one per line
    /// style, instead of one per curve); `None` lists every curve.
    pub legend: Option<Vec<LegendEntry>>,
}

impl Panel {
    /// The markers in order of x, numbered from 1 in that order (their tags).
    fn numbered_markers(&self) -> Vec<(String, &Marker)> {
        let mut ms: Vec<&Marker> = self.markers.iter().collect();
        ms.sort_by(|a, b| a.x.total_cmp(&b.x));
        ms.into_iter()
            .enumerate()
            .map(|(i, m)| ((i + 1).to_string(), m))
            .collect()
    }

    /// Every legend entry: curves (or the grouped entries), points, numbered transitions.
    pub fn legend_entries(&self) -> Vec<LegendEntry> {
        let curves = self.legend.clone().unwrap_or_else(|| {
            self.curves
                .iter()
                .filter(|c| !c.is_empty())
                .map(|c| LegendEntry {
                    colour: c.colour,
                    swatch: if c.dashed {
                        Swatch::Dashed
                    } else {
                        Swatch::Line
                    },
                    label: c.label.clone(),
                })
                .collect()
        });
        let points = self.points.iter().map(|p| LegendEntry {
            colour: p.colour,
            swatch: Swatch::Dot,
            label: p.label.clone(),
        });
        let markers = self
            .numbered_markers()
            .into_iter()
            .map(|(tag, m)| LegendEntry {
                colour: m.colour,
                swatch: Swatch::Tag(tag),
                label: m.label.clone(),
            });
        curves.into_iter().chain(points).chain(markers).collect()
    }
}

/// A figure: written as `<stem>.png` and `<stem>.svg`.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name without extension.
    pub stem: String,
    /// Panels, stacked top to bottom.
    pub panels: Vec<Panel>,
}

/// The legend text's font.
fn legend_font() -> FontDesc<'static> {
    (FAMILY, TEXT_PX).into_font()
}

/// Width of the text of one legend column (px).
fn legend_text_px() -> u32 {
    (WIDTH_PX - 2 * LEGEND_LEFT_PX) / LEGEND_COLUMNS - 60
}

/// One legend entry and its text wrapped to the column.
type LaidOut = (LegendEntry, Vec<String>);

/// The legend's entries laid out in columns, filled top to bottom, left to right.
fn legend_columns(panel: &Panel) -> Vec<Vec<LaidOut>> {
    let font = legend_font();
    let width = |t: &str| font.box_size(t).map_or(0, |(w, _)| w);
    let wrapped: Vec<LaidOut> = panel
        .legend_entries()
        .into_iter()
        .map(|e| {
            let lines = wrap_to_width(&e.label, width, legend_text_px());
            (e, lines)
        })
        .collect();
    let total: usize = wrapped.iter().map(|(_, l)| l.len()).sum();
    let per_column = total.div_ceil(LEGEND_COLUMNS as usize);
    let mut columns = vec![Vec::new()];
    let mut lines_in_column = 0;
    for entry in wrapped {
        if lines_in_column >= per_column && columns.len() < LEGEND_COLUMNS as usize {
            columns.push(Vec::new());
            lines_in_column = 0;
        }
        lines_in_column += entry.1.len();
        columns.last_mut().expect("never empty").push(entry);
    }
    columns
}

/// Height of a panel's legend strip (px): its longest column.
fn legend_height_px(panel: &Panel) -> u32 {
    let rows = legend_columns(panel)
        .iter()
        .map(|c| c.iter().map(|(_, l)| l.len()).sum::<usize>())
        .max()
        .unwrap_or(0) as u32;
    if rows == 0 {
        0
    } else {
        rows * LEGEND_ROW_PX as u32 + 2 * LEGEND_PAD_PX
    }
}

/// Chart height of a one-panel figure: a legend of three rows fills it to 1200 × 900.
const SINGLE_CHART_PX: u32 = PANEL_HEIGHT_PX - 3 * LEGEND_ROW_PX as u32 - 2 * LEGEND_PAD_PX;

impl Figure {
    /// The height of each panel (px): its chart, then its legend strip.
    fn panel_heights(&self) -> Vec<u32> {
        let chart = if self.panels.len() > 1 {
            STACKED_CHART_PX
        } else {
            SINGLE_CHART_PX
        };
        self.panels
            .iter()
            .map(|p| chart + legend_height_px(p))
            .collect()
    }

    /// Pixel size (width, height): 1200 wide; each panel's chart (900 px with its legend for
    /// one panel with a short legend, 450 px each when stacked) plus its legend's rows.
    pub fn size_px(&self) -> (u32, u32) {
        let height: u32 = self.panel_heights().iter().sum();
        (WIDTH_PX, height.max(PANEL_HEIGHT_PX))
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
        let mut rest = root.clone();
        for (panel, height) in self.panels.iter().zip(self.panel_heights()) {
            let (area, below) = rest.split_vertically(height);
            let (chart, legend) = area.split_vertically(height - legend_height_px(panel));
            draw_panel(panel, &chart).map_err(|e| e.to_string())?;
            draw_legend(panel, &legend).map_err(|e| e.to_string())?;
            rest = below;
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

/// Maps a value onto an axis of `scale`; `None` where a log axis cannot show it.
fn map(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        Scale::Linear => Some(v),
        Scale::Log10 => (v > 0.0).then(|| v.log10()),
    }
}

/// The panel's curves mapped onto its axes.
fn mapped_curves(panel: &Panel) -> Vec<Vec<Vec<(f64, f64)>>> {
    panel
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
        .collect()
}

/// The data ranges (x, y) of a panel: curves, points and markers, padded.
fn panel_ranges(panel: &Panel, curves: &[Vec<Vec<(f64, f64)>>]) -> ((f64, f64), (f64, f64)) {
    let all_points = || {
        curves.iter().flatten().flatten().copied().chain(
            panel
                .points
                .iter()
                .filter_map(|p| Some((map(panel.x_scale, p.at.0)?, map(panel.y_scale, p.at.1)?))),
        )
    };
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
    (x_range, y_range)
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let curves = mapped_curves(panel);
    let (x_range, y_range) = panel_ranges(panel, &curves);
    let tag_strip = if panel.markers.is_empty() {
        0
    } else {
        TAG_STRIP_PX
    };
    // The title is drawn by hand so that the tag strip lies between it and the data.
    let title_font = (FAMILY, TITLE_PX).into_font().color(&BLACK);
    let (title_w, _) = (FAMILY, TITLE_PX)
        .into_font()
        .box_size(&panel.title)
        .unwrap_or((0, 0));
    let (area_w, _) = area.dim_in_pixel();
    area.draw(&Text::new(
        panel.title.clone(),
        ((area_w as i32 - title_w as i32) / 2, 12),
        title_font,
    ))?;
    let mut chart = ChartBuilder::on(area)
        .margin(16)
        .margin_top(12 + TITLE_PX as u32 + 12 + tag_strip)
        .margin_right(32)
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
        draw_curve(&mut chart, curve, segments)?;
    }
    draw_markers(panel, &mut chart, y_range, area)?;
    for p in &panel.points {
        let (Some(x), Some(y)) = (map(panel.x_scale, p.at.0), map(panel.y_scale, p.at.1)) else {
            continue;
        };
        chart.draw_series([
            Circle::new((x, y), 9, WHITE.filled()),
            Circle::new((x, y), 7, p.colour.filled()),
        ])?;
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn draw_curve<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    curve: &Curve,
    segments: &[Vec<(f64, f64)>],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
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
    Ok(())
}

/// The transitions: dashed vertical lines across the data, and their numbers in the strip above
/// it, pushed apart left to right so that a cluster (they gather near φ_c) stays readable, each
/// tied to its line by a thin leader.
fn draw_markers<DB: DrawingBackend>(
    panel: &Panel,
    chart: &mut Chart<'_, DB>,
    y_range: (f64, f64),
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let base = area.get_base_pixel();
    let top = chart.plotting_area().get_pixel_range().1.start - base.1;
    let mut next_free = i32::MIN;
    for (tag, m) in panel.numbered_markers() {
        let Some(mx) = map(panel.x_scale, m.x) else {
            continue;
        };
        chart.draw_series(DashedLineSeries::new(
            vec![(mx, y_range.0), (mx, y_range.1)],
            10,
            6,
            m.colour.stroke_width(2),
        ))?;
        let line_x = chart.backend_coord(&(mx, y_range.1)).0 - base.0;
        let font = (FAMILY, TEXT_PX).into_font().color(&m.colour);
        let (w, _) = legend_font().box_size(&tag).unwrap_or((12, 0));
        let left = (line_x - w as i32 / 2).max(next_free);
        next_free = left + w as i32 + 10;
        let text_top = top - TAG_STRIP_PX as i32 + 2;
        area.draw(&Text::new(tag, (left, text_top), font))?;
        area.draw(&PathElement::new(
            vec![(left + w as i32 / 2, top - 6), (line_x, top)],
            m.colour.stroke_width(1),
        ))?;
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let column_px = ((WIDTH_PX - 2 * LEGEND_LEFT_PX) / LEGEND_COLUMNS) as i32;
    for (c, column) in legend_columns(panel).iter().enumerate() {
        let x0 = LEGEND_LEFT_PX as i32 + c as i32 * column_px;
        let mut y = LEGEND_PAD_PX as i32;
        for (entry, lines) in column {
            draw_swatch(area, entry, x0, y)?;
            for line in lines {
                area.draw(&Text::new(
                    line.clone(),
                    (x0 + 50, y),
                    legend_font().color(&BLACK),
                ))?;
                y += LEGEND_ROW_PX;
            }
        }
    }
    Ok(())
}

fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entry: &LegendEntry,
    x0: i32,
    y: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let yc = y + (TEXT_PX / LINE_PER_EM) as i32 / 2 + 2;
    let style = entry.colour.stroke_width(3);
    match &entry.swatch {
        Swatch::Line => area.draw(&PathElement::new(vec![(x0, yc), (x0 + 32, yc)], style)),
        Swatch::Dashed => {
            area.draw(&PathElement::new(vec![(x0, yc), (x0 + 12, yc)], style))?;
            area.draw(&PathElement::new(vec![(x0 + 20, yc), (x0 + 32, yc)], style))
        }
        Swatch::Dot => area.draw(&Circle::new((x0 + 16, yc), 7, style.filled())),
        Swatch::Tag(tag) => area.draw(&Text::new(
            tag.clone(),
            (x0 + 4, y),
            legend_font().color(&entry.colour),
        )),
    }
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
    fn a_long_legend_keeps_every_entry_and_makes_the_figure_taller() {
        super::super::font::ensure_registered().unwrap();
        let marker = |i: usize| Marker {
            detector: format!("percolation_k1p5_fragile_{i}"),
            label: format!("percolation_k1p5_fragile_{i}, stage 2: φ = 0.6{i:03} (ambiguous)"),
            x: 0.6 + 1e-4 * i as f64,
            colour: BLACK,
        };
        let panel = Panel {
            markers: (0..20).map(marker).collect(),
            ..Panel::default()
        };
        let laid_out: Vec<LaidOut> = legend_columns(&panel).into_iter().flatten().collect();
        assert_eq!(laid_out.len(), 20, "no entry left out");
        // Numbered in order of x, 1 to 20.
        assert_eq!(laid_out[19].0.swatch, Swatch::Tag("20".to_string()));
        assert_eq!(legend_columns(&panel).len(), 2);
        let short = Figure {
            stem: "a".into(),
            panels: vec![Panel::default()],
        };
        let long = Figure {
            stem: "b".into(),
            panels: vec![panel],
        };
        assert_eq!(short.size_px(), (1200, 900));
        assert!(long.size_px().1 > 900);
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
