//! SVG charts for the report, drawn with plotters' SVG backend into strings
//! (`SVGBackend::with_string`): no fonts are loaded, text is SVG `<text>` that the browser sets
//! in its own sans-serif face, and the SVG goes inline into the page.
//!
//! Long series are decimated for drawing only, with largest-triangle-three-buckets
//! ([`lttb`]); every number in the tables comes from the full data. Legends are not drawn into
//! the SVG: each chart returns its series labels and colours and the template writes the
//! legend as (escaped) HTML.
//!
//! Hover values without a script or network: every line chart carries an invisible overlay
//! (`<g class="hover">`) with one `<title>` per series (a wide transparent stroke along the
//! line: name and range) and one per group of decimated points (a transparent column: the x
//! range and every series' values in it). The browser shows a `<title>` as a tooltip; print
//! hides the overlay. Series labels are user text (vehicle names): they enter the SVG only
//! XML-escaped ([`xml_escape`]).

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;

use crate::units::EARTH_RADIUS_M;

/// Default chart size in px (the page scales SVGs down to its width).
pub const WIDTH_PX: u32 = 900;
pub const HEIGHT_PX: u32 = 300;
/// Points kept per plotted series after decimation: about two per horizontal pixel pair,
/// more than the eye resolves at [`WIDTH_PX`].
pub const DEFAULT_MAX_POINTS: usize = 450;

/// Colour-blind-friendly palette (Okabe-Ito plus neutrals), as RGB.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),   // blue
    (213, 94, 0),    // vermillion
    (0, 158, 115),   // bluish green
    (204, 121, 167), // reddish purple
    (230, 159, 0),   // orange
    (86, 180, 233),  // sky blue
    (120, 120, 120), // grey
    (240, 228, 66),  // yellow
];

/// Palette colour `idx` (wraps around).
pub fn palette(idx: usize) -> (u8, u8, u8) {
    PALETTE[idx % PALETTE.len()]
}

/// CSS hex colour of an RGB triple.
pub fn css_color(rgb: (u8, u8, u8)) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb.0, rgb.1, rgb.2)
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub rgb: (u8, u8, u8),
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
    pub stroke_px: u32,
}

impl Series {
    pub fn new(label: impl Into<String>, rgb: (u8, u8, u8), points: Vec<(f64, f64)>) -> Series {
        Series { label: label.into(), rgb, points, dashed: false, stroke_px: 2 }
    }

    /// Builds a series from two columns, `xs[k] * x_scale` against `ys[k] * y_scale`.
    /// Columns longer than [`ENVELOPE_POINTS`] (a days-long drive's speed or a long route's
    /// grade) are reduced to their min/max envelope over buckets while the series is built, so
    /// a chart never holds a copy of a column it draws a thousand points of.
    pub fn from_columns(
        label: impl Into<String>,
        rgb: (u8, u8, u8),
        xs: &[f64],
        x_scale: f64,
        ys: &[f64],
        y_scale: f64,
    ) -> Series {
        let n = xs.len().min(ys.len());
        let points = if n > ENVELOPE_POINTS {
            let (ex, ey) = min_max_envelope(&xs[..n], &ys[..n], ENVELOPE_POINTS / 2);
            ex.iter().zip(&ey).map(|(&x, &y)| (x * x_scale, y * y_scale)).collect()
        } else {
            xs.iter().zip(ys).map(|(&x, &y)| (x * x_scale, y * y_scale)).collect()
        };
        Series::new(label, rgb, points)
    }

    pub fn dashed(mut self) -> Series {
        self.dashed = true;
        self
    }

    pub fn stroke(mut self, px: u32) -> Series {
        self.stroke_px = px;
        self
    }
}

/// A labelled point drawn as a ring (e.g. the speed of minimum consumption).
#[derive(Debug, Clone)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub rgb: (u8, u8, u8),
}

/// A line chart: axes with units, any number of series, optional markers.
#[derive(Debug, Clone)]
pub struct LineChart {
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub markers: Vec<Marker>,
    pub size_px: (u32, u32),
    /// Fixed y range; `None` fits the data (with a margin).
    pub y_range: Option<(f64, f64)>,
    /// Points per series after decimation.
    pub max_points: usize,
    /// Draw a horizontal line at y = 0 when it is inside the range.
    pub zero_line: bool,
}

impl LineChart {
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> LineChart {
        LineChart {
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            markers: Vec::new(),
            size_px: (WIDTH_PX, HEIGHT_PX),
            y_range: None,
            max_points: DEFAULT_MAX_POINTS,
            zero_line: false,
        }
    }

    pub fn with_series(mut self, series: Series) -> LineChart {
        self.series.push(series);
        self
    }
}

/// Legend entry handed to the template.
#[derive(Debug, Clone, Serialize)]
pub struct LegendEntry {
    pub label: String,
    pub color: String,
    pub dashed: bool,
}

/// A drawn chart: SVG markup (generated here, safe to inline) and its legend.
#[derive(Debug, Clone, Serialize)]
pub struct Chart {
    pub svg: String,
    pub legend: Vec<LegendEntry>,
    /// Points actually drawn (after decimation), for tests and the page-size budget.
    pub points_drawn: usize,
}

/// Longest series kept as it is by [`Series::from_columns`]: far more than any chart draws
/// (charts keep at most a few hundred points after LTTB), few enough to cost nothing.
pub const ENVELOPE_POINTS: usize = 8_000;

/// The min/max envelope of `y` over `x` in `buckets` buckets of consecutive samples: each
/// bucket gives its first and last x with its minimum and maximum in the order they occur, so
/// every peak survives (at most 2 x `buckets` points; shorter inputs are copied as they are).
/// Non-finite samples are skipped.
pub fn min_max_envelope(x: &[f64], y: &[f64], buckets: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len().min(y.len());
    let size = n.div_ceil(buckets.max(1));
    if size <= 2 {
        return (x[..n].to_vec(), y[..n].to_vec());
    }
    let (mut xs, mut ys) = (Vec::with_capacity(2 * buckets + 2), Vec::with_capacity(2 * buckets + 2));
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        for k in start..end {
            if !(y[k].is_finite() && x[k].is_finite()) {
                continue;
            }
            if lo.is_none_or(|l| y[k] < y[l]) {
                lo = Some(k);
            }
            if hi.is_none_or(|h| y[k] > y[h]) {
                hi = Some(k);
            }
        }
        let (Some(lo), Some(hi)) = (lo, hi) else { continue };
        let (first, second) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        xs.extend([x[start], x[end - 1]]);
        ys.extend([y[first], y[second]]);
    }
    (xs, ys)
}

/// Largest-triangle-three-buckets decimation (Steinarsson 2013): keeps the first and last
/// point and, from each of `threshold - 2` equal buckets, the point spanning the largest
/// triangle with the previously kept point and the next bucket's mean. Non-finite points are
/// dropped first. Returns the input unchanged when it is already short enough.
pub fn lttb(points: &[(f64, f64)], threshold: usize) -> Vec<(f64, f64)> {
    let is_finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    // Copied only when something must be dropped.
    let finite: std::borrow::Cow<'_, [(f64, f64)]> = if points.iter().all(is_finite) {
        std::borrow::Cow::Borrowed(points)
    } else {
        std::borrow::Cow::Owned(points.iter().copied().filter(is_finite).collect())
    };
    let n = finite.len();
    if threshold >= n || threshold < 3 {
        return finite.into_owned();
    }
    let mut out = Vec::with_capacity(threshold);
    out.push(finite[0]);
    let bucket = (n - 2) as f64 / (threshold - 2) as f64;
    let mut kept = 0usize;
    for b in 0..threshold - 2 {
        let start = (b as f64 * bucket) as usize + 1;
        let end = (((b + 1) as f64 * bucket) as usize + 1).min(n - 1);
        let next_start = end;
        let next_end = (((b + 2) as f64 * bucket) as usize + 1).min(n);
        let (mut ax, mut ay) = (0.0, 0.0);
        let span = (next_end - next_start).max(1);
        for p in &finite[next_start..next_end.max(next_start + 1).min(n)] {
            ax += p.0;
            ay += p.1;
        }
        ax /= span as f64;
        ay /= span as f64;
        let (px, py) = finite[kept];
        let mut best = start;
        let mut best_area = -1.0;
        for (idx, p) in finite.iter().enumerate().take(end.max(start + 1)).skip(start) {
            let area = ((px - ax) * (p.1 - py) - (px - p.0) * (ay - py)).abs();
            if area > best_area {
                best_area = area;
                best = idx;
            }
        }
        out.push(finite[best]);
        kept = best;
    }
    out.push(finite[n - 1]);
    out
}

/// Tick label text: as few decimals as the tick spacing needs (`step` is the approximate
/// spacing; 2 km ticks read "2", 0.5 ticks "0.5").
fn tick_label(value: f64, step: f64) -> String {
    let decimals = if step.is_finite() && step > 0.0 { (-step.log10()).ceil().clamp(0.0, 4.0) as usize } else { 1 };
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text.trim_start_matches('-').to_string()
    } else {
        text
    }
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// Widens a degenerate range and adds a margin.
fn padded(lo: f64, hi: f64, margin: f64) -> (f64, f64) {
    if hi - lo < 1e-9 {
        let pad = if lo.abs() > 1e-9 { lo.abs() * 0.1 } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = (hi - lo) * margin;
    (lo - pad, hi + pad)
}

fn draw_err<E: std::fmt::Debug>(err: E) -> anyhow::Error {
    anyhow!("drawing a chart failed: {err:?}")
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

const AXIS_FONT: (&str, u32) = ("sans-serif", 13);
const GRID_RGB: RGBColor = RGBColor(225, 228, 232);
const AXIS_RGB: RGBColor = RGBColor(90, 96, 104);

/// Escapes text for SVG/XML content and attributes.
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A value with about three significant digits ("0.0432", "12.3", "1520").
fn sig3(value: f64) -> String {
    if !value.is_finite() {
        return "-".into();
    }
    if value == 0.0 {
        return "0".into();
    }
    let magnitude = value.abs().log10().floor() as i32;
    let decimals = (2 - magnitude).clamp(0, 6) as usize;
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text[1..].to_string()
    } else {
        text
    }
}

/// "speed in km/h" -> ("speed", "km/h"); a label without " in " has no unit.
fn split_axis_label(label: &str) -> (&str, &str) {
    match label.rsplit_once(" in ") {
        Some((name, unit)) => (name, unit),
        None => (label, ""),
    }
}

/// "39.8–45.0 km/h" or "42.1 km/h".
fn value_range(lo: f64, hi: f64, unit: &str) -> String {
    let (a, b) = (sig3(lo), sig3(hi));
    let sep = if unit.is_empty() { "" } else { " " };
    if a == b { format!("{a}{sep}{unit}") } else { format!("{a}–{b}{sep}{unit}") }
}

/// Columns of hover values per chart (about one per 28 px of a 900 px chart: fine enough to
/// read a value off, coarse enough to keep a page with a hundred charts small).
pub const HOVER_GROUPS: usize = 30;

/// The hover overlay of a line chart: `pixels[s]` are series `s`'s decimated points in pixel
/// coordinates (same order as `data[s]`); `plot` is the plotting area in pixels
/// (left, top, right, bottom).
fn hover_overlay(
    spec: &LineChart,
    data: &[Vec<(f64, f64)>],
    pixels: &[Vec<(i32, i32)>],
    x_range: (f64, f64),
    plot: (i32, i32, i32, i32),
) -> String {
    use std::fmt::Write as _;
    let (x_name, x_unit) = split_axis_label(&spec.x_label);
    let (_, y_unit) = split_axis_label(&spec.y_label);
    let mut out = String::from("<g class=\"hover\">");
    let (left, top, right, bottom) = plot;
    let groups = HOVER_GROUPS.max(1);
    let width = (right - left).max(1) as f64;
    let (x0, x1) = x_range;
    for g in 0..groups {
        let a = x0 + (x1 - x0) * g as f64 / groups as f64;
        let b = x0 + (x1 - x0) * (g + 1) as f64 / groups as f64;
        let mut lines = vec![format!("{x_name}: {}", value_range(a, b, x_unit))];
        for (series, points) in spec.series.iter().zip(data) {
            let inside = points.iter().filter(|p| p.0 >= a && (p.0 < b || g + 1 == groups && p.0 <= b));
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in inside {
                lo = lo.min(p.1);
                hi = hi.max(p.1);
            }
            if lo <= hi {
                lines.push(format!("{}: {}", series.label, value_range(lo, hi, y_unit)));
            }
        }
        if lines.len() == 1 {
            continue;
        }
        let px0 = left as f64 + width * g as f64 / groups as f64;
        let px1 = left as f64 + width * (g + 1) as f64 / groups as f64;
        let _ = write!(
            out,
            "<rect x=\"{:.0}\" y=\"{top}\" width=\"{:.0}\" height=\"{}\"><title>{}</title></rect>",
            px0.floor(),
            px1.ceil() - px0.floor(),
            (bottom - top).max(1),
            xml_escape(&lines.join("\n"))
        );
    }
    for ((series, points), px) in spec.series.iter().zip(data).zip(pixels) {
        if px.len() < 2 {
            continue;
        }
        let (lo, hi) = bounds(points.iter().map(|p| p.1)).unwrap_or((0.0, 0.0));
        // The hit line only needs to follow the drawn line to within its 9 px width.
        let mut kept: Vec<(i32, i32)> = Vec::with_capacity(px.len());
        for (k, &p) in px.iter().enumerate() {
            let far = kept.last().is_none_or(|q: &(i32, i32)| (p.0 - q.0).abs().max((p.1 - q.1).abs()) >= 6);
            if far || k + 1 == px.len() {
                kept.push(p);
            }
        }
        let coords: Vec<String> = kept.iter().map(|(x, y)| format!("{x},{y}")).collect();
        let _ = write!(
            out,
            "<polyline points=\"{}\"><title>{}: {}</title></polyline>",
            coords.join(" "),
            xml_escape(&series.label),
            value_range(lo, hi, y_unit)
        );
    }
    out.push_str("</g>");
    out
}

/// Puts `overlay` just before the closing `</svg>`.
fn insert_before_end(svg: &mut String, overlay: &str) {
    match svg.rfind("</svg>") {
        Some(idx) => svg.insert_str(idx, overlay),
        None => svg.push_str(overlay),
    }
}

/// Draws a line chart.
pub fn line_chart(spec: &LineChart) -> Result<Chart> {
    let decimated: Vec<Vec<(f64, f64)>> = spec.series.iter().map(|s| lttb(&s.points, spec.max_points)).collect();
    let all_x = decimated.iter().flatten().map(|p| p.0);
    let (x0, x1) = bounds(all_x).unwrap_or((0.0, 1.0));
    let (x0, x1) = if x1 - x0 < 1e-9 { (x0, x0 + 1.0) } else { (x0, x1) };
    let (y0, y1) = match spec.y_range {
        Some(range) => range,
        None => {
            let ys = decimated.iter().flatten().map(|p| p.1).chain(spec.markers.iter().map(|m| m.y));
            let (lo, hi) = bounds(ys).unwrap_or((0.0, 1.0));
            padded(lo, hi, 0.06)
        }
    };
    let mut svg = String::new();
    let pixels: Vec<Vec<(i32, i32)>>;
    let plot_px: (i32, i32, i32, i32);
    {
        let root = SVGBackend::with_string(&mut svg, spec.size_px).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (xs, ys) = (x1 - x0, y1 - y0);
        // Short charts get fewer y ticks, so that the labels stay apart when a phone's style
        // sheet enlarges them.
        let y_ticks = if spec.size_px.1 <= 260 { 4 } else { 6 };
        let mut chart = ChartBuilder::on(&root)
            .margin_top(12)
            .margin_right(22)
            .margin_left(6)
            .margin_bottom(4)
            // Room for the tick labels and the axis titles apart, also at a phone's enlarged
            // chart text (style sheet, max-width 700px).
            .x_label_area_size(54)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(spec.x_label.as_str())
            .y_desc(spec.y_label.as_str())
            .label_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .axis_desc_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .x_labels(10)
            .y_labels(y_ticks)
            .x_label_formatter(&|v| tick_label(*v, xs / 10.0))
            .y_label_formatter(&|v| tick_label(*v, ys / y_ticks as f64))
            .bold_line_style(GRID_RGB.stroke_width(1))
            .light_line_style(TRANSPARENT)
            .axis_style(AXIS_RGB.stroke_width(1))
            .draw()
            .map_err(draw_err)?;
        if spec.zero_line && y0 < 0.0 && y1 > 0.0 {
            chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], AXIS_RGB.stroke_width(1))).map_err(draw_err)?;
        }
        for (series, points) in spec.series.iter().zip(&decimated) {
            let style = rgb(series.rgb).stroke_width(series.stroke_px);
            if series.dashed {
                chart.draw_series(DashedLineSeries::new(points.iter().copied(), 7, 5, style)).map_err(draw_err)?;
            } else {
                chart.draw_series(LineSeries::new(points.iter().copied(), style)).map_err(draw_err)?;
            }
        }
        for marker in &spec.markers {
            let color = rgb(marker.rgb);
            chart
                .draw_series(std::iter::once(Circle::new((marker.x, marker.y), 6, color.stroke_width(2))))
                .map_err(draw_err)?;
            chart
                .draw_series(std::iter::once(Circle::new((marker.x, marker.y), 2, color.filled())))
                .map_err(draw_err)?;
        }
        pixels = decimated.iter().map(|pts| pts.iter().map(|p| chart.backend_coord(p)).collect()).collect();
        let (a, b) = (chart.backend_coord(&(x0, y1)), chart.backend_coord(&(x1, y0)));
        plot_px = (a.0, a.1, b.0, b.1);
        root.present().map_err(draw_err)?;
    }
    insert_before_end(&mut svg, &hover_overlay(spec, &decimated, &pixels, (x0, x1), plot_px));
    Ok(Chart { svg, legend: legend_of(&spec.series), points_drawn: decimated.iter().map(Vec::len).sum() })
}

fn legend_of(series: &[Series]) -> Vec<LegendEntry> {
    series.iter().map(|s| LegendEntry { label: s.label.clone(), color: css_color(s.rgb), dashed: s.dashed }).collect()
}

/// One stretch of the track in one street class, projected to metres (x east, y north).
#[derive(Debug, Clone)]
pub struct TrackPart {
    pub class_idx: usize,
    pub points_m: Vec<(f64, f64)>,
}

/// Keeps points at least `min_step` apart (plus the last), a cheap decimation for polylines
/// drawn at a known scale.
pub fn thin_polyline(points: &[(f64, f64)], min_step: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len().min(4096));
    for (idx, &p) in points.iter().enumerate() {
        let keep = match out.last() {
            None => true,
            Some(&q) => idx + 1 == points.len() || (p.0 - q.0).hypot(p.1 - q.1) >= min_step,
        };
        if keep {
            out.push(p);
        }
    }
    out
}

/// Latitude/longitude grid step in degrees: the round value giving about `lines` lines over
/// `span_deg`.
fn grid_step_deg(span_deg: f64, lines: f64) -> f64 {
    const STEPS: [f64; 16] =
        [0.0001, 0.0002, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0];
    let target = span_deg / lines.max(1.0);
    STEPS.iter().copied().find(|&s| s >= target).unwrap_or(10.0)
}

/// Degrees as map-grid text with as many decimals as the step needs: "35.150° N", "136.93° E".
fn degree_label(value: f64, step: f64, positive: char, negative: char) -> String {
    let decimals = (-step.log10()).ceil().clamp(0.0, 4.0) as usize;
    let hemisphere = if value < 0.0 { negative } else { positive };
    format!("{:.decimals$}° {hemisphere}", value.abs())
}

/// The route drawn like a map: equal aspect (1 m east = 1 m north on screen), coloured by
/// street class, start (green disc) and finish (chequered flag square) marked, with a scale
/// bar and a north arrow. With `origin_deg` (the latitude and longitude the points were
/// projected around, see [`project_m`]) a labelled latitude/longitude grid is drawn under the
/// track. When start and finish are closer than the markers' size (a loop), the finish marker
/// is set off to the side with a leader line to the true point, so both stay visible.
pub fn route_map(
    parts: &[TrackPart],
    class_colors: &[(u8, u8, u8)],
    size_px: (u32, u32),
    origin_deg: Option<(f64, f64)>,
) -> Result<Chart> {
    let (w, h) = (size_px.0 as f64, size_px.1 as f64);
    let all = || parts.iter().flat_map(|p| p.points_m.iter());
    let (x0, x1) = bounds(all().map(|p| p.0)).unwrap_or((0.0, 1.0));
    let (y0, y1) = bounds(all().map(|p| p.1)).unwrap_or((0.0, 1.0));
    let margin_px = 28.0;
    let span_x = (x1 - x0).max(1.0);
    let span_y = (y1 - y0).max(1.0);
    let scale = ((w - 2.0 * margin_px) / span_x).min((h - 2.0 * margin_px) / span_y);
    let cx = 0.5 * (x0 + x1);
    let cy = 0.5 * (y0 + y1);
    let to_px = |p: (f64, f64)| -> (i32, i32) {
        ((w * 0.5 + (p.0 - cx) * scale).round() as i32, (h * 0.5 - (p.1 - cy) * scale).round() as i32)
    };
    let mut svg = String::new();
    let mut drawn = 0;
    {
        let root: DrawingArea<SVGBackend, Shift> = SVGBackend::with_string(&mut svg, size_px).into_drawing_area();
        root.fill(&RGBColor(248, 249, 251)).map_err(draw_err)?;
        if let Some(origin) = origin_deg {
            draw_graticule(&root, origin, MapFrame { w, h, scale, cx, cy })?;
        }
        for part in parts {
            let px: Vec<(i32, i32)> = part.points_m.iter().map(|&p| to_px(p)).collect();
            let px = thin_px(&px);
            drawn += px.len();
            let color = rgb(class_colors.get(part.class_idx).copied().unwrap_or(PALETTE[6]));
            root.draw(&PathElement::new(px, color.stroke_width(4))).map_err(draw_err)?;
        }
        let first = parts.iter().find_map(|p| p.points_m.first().copied());
        let last = parts.iter().rev().find_map(|p| p.points_m.last().copied());
        if let (Some(start), Some(finish)) = (first, last) {
            draw_start_finish(&root, to_px(start), to_px(finish), w as i32)?;
        }
        draw_scale_and_north(&root, w, h, scale)?;
        root.present().map_err(draw_err)?;
    }
    Ok(Chart { svg, legend: Vec::new(), points_drawn: drawn })
}

/// The map's pixel frame: size, metres per pixel and the centre of the drawn metres.
#[derive(Debug, Clone, Copy)]
struct MapFrame {
    w: f64,
    h: f64,
    scale: f64,
    cx: f64,
    cy: f64,
}

/// Latitude and longitude lines with their labels, from the local projection around `origin`.
fn draw_graticule(root: &DrawingArea<SVGBackend, Shift>, (lat0, lon0): (f64, f64), frame: MapFrame) -> Result<()> {
    let MapFrame { w, h, scale, cx, cy } = frame;
    // Inverse of the local projection: pixel -> metres -> degrees.
    let m_per_deg_lat = EARTH_RADIUS_M.to_radians();
    let m_per_deg_lon = m_per_deg_lat * lat0.to_radians().cos().max(1e-6);
    let lat_of_py = |py: f64| lat0 + (cy - (py - h * 0.5) / scale) / m_per_deg_lat;
    let lon_of_px = |px: f64| lon0 + (cx + (px - w * 0.5) / scale) / m_per_deg_lon;
    let (lat_lo, lat_hi) = (lat_of_py(h), lat_of_py(0.0));
    let (lon_lo, lon_hi) = (lon_of_px(0.0), lon_of_px(w));
    let grid_style = RGBColor(214, 219, 226).stroke_width(1);
    let label_font = ("sans-serif", 12).into_font().color(&RGBColor(110, 118, 128));
    let step = grid_step_deg(lat_hi - lat_lo, 5.0);
    let mut lat = (lat_lo / step).ceil() * step;
    while lat < lat_hi {
        let py = (h * 0.5 - ((lat - lat0) * m_per_deg_lat - cy) * scale).round() as i32;
        root.draw(&PathElement::new(vec![(0, py), (w as i32, py)], grid_style)).map_err(draw_err)?;
        // Labels clear of the longitude labels (top) and the scale bar (bottom).
        if py > 30 && py < h as i32 - 40 {
            root.draw(&Text::new(degree_label(lat, step, 'N', 'S'), (4, py - 14), label_font.clone()))
                .map_err(draw_err)?;
        }
        lat += step;
    }
    let step = grid_step_deg(lon_hi - lon_lo, 6.0);
    let mut lon = (lon_lo / step).ceil() * step;
    while lon < lon_hi {
        let px = (w * 0.5 + ((lon - lon0) * m_per_deg_lon - cx) * scale).round() as i32;
        root.draw(&PathElement::new(vec![(px, 0), (px, h as i32)], grid_style)).map_err(draw_err)?;
        // Labels clear of the north arrow (top right).
        if px < w as i32 - 110 {
            root.draw(&Text::new(degree_label(lon, step, 'E', 'W'), (px + 3, 3), label_font.clone()))
                .map_err(draw_err)?;
        }
        lon += step;
    }
    Ok(())
}

/// The start (a green disc) and finish (a chequered flag, set off with a leader on a loop)
/// marks with their labels, inside a map `width_px` wide.
fn draw_start_finish(
    root: &DrawingArea<SVGBackend, Shift>,
    s: (i32, i32),
    f_true: (i32, i32),
    width_px: i32,
) -> Result<()> {
    // A loop: set the finish flag off to the lower right, with a leader line.
    let close = (s.0 - f_true.0).abs().max((s.1 - f_true.1).abs()) < 26;
    let f = if close { (f_true.0 + 34, f_true.1 + 30) } else { f_true };
    if close {
        root.draw(&PathElement::new(vec![f_true, f], BLACK.stroke_width(1))).map_err(draw_err)?;
    }
    // Finish: a chequered 3 x 3 flag square with a black border.
    let cell = 6;
    for row in 0..3 {
        for col in 0..3 {
            let color = if (row + col) % 2 == 0 { BLACK } else { WHITE };
            let (x, y) = (f.0 - 9 + col * cell, f.1 - 9 + row * cell);
            root.draw(&Rectangle::new([(x, y), (x + cell, y + cell)], color.filled())).map_err(draw_err)?;
        }
    }
    root.draw(&Rectangle::new([(f.0 - 10, f.1 - 10), (f.0 + 10, f.1 + 10)], BLACK.stroke_width(2)))
        .map_err(draw_err)?;
    // Start: a green disc with a white ring.
    root.draw(&Circle::new(s, 9, RGBColor(20, 140, 60).filled())).map_err(draw_err)?;
    root.draw(&Circle::new(s, 4, WHITE.filled())).map_err(draw_err)?;
    let font = ("sans-serif", 14).into_font().color(&BLACK);
    // Labels beside the marks, on the side that keeps them inside the map (about 8 px
    // per character at 14 px).
    let start_x = if s.0 - 56 < 4 { s.0 + 14 } else { s.0 - 56 };
    let finish_x = if f.0 + 14 + 50 > width_px - 4 { f.0 - 14 - 50 } else { f.0 + 14 };
    root.draw(&Text::new("start", (start_x, s.1 - 26), font.clone())).map_err(draw_err)?;
    root.draw(&Text::new("finish", (finish_x, f.1 + 2), font)).map_err(draw_err)?;
    Ok(())
}

/// The scale bar (a round length near a fifth of the width) and the north arrow.
fn draw_scale_and_north(root: &DrawingArea<SVGBackend, Shift>, w: f64, h: f64, scale: f64) -> Result<()> {
    // Scale bar: a round length near a fifth of the width.
    let target_m = (w / 5.0) / scale;
    let bar_m = nice_length(target_m);
    let bar_px = (bar_m * scale).round() as i32;
    let (bx, by) = (16, h as i32 - 18);
    root.draw(&PathElement::new(
        vec![(bx, by - 5), (bx, by), (bx + bar_px, by), (bx + bar_px, by - 5)],
        BLACK.stroke_width(2),
    ))
    .map_err(draw_err)?;
    let label = if bar_m >= 1000.0 { format!("{} km", bar_m / 1000.0) } else { format!("{bar_m} m") };
    root.draw(&Text::new(label, (bx + bar_px + 6, by - 12), ("sans-serif", 13).into_font().color(&BLACK)))
        .map_err(draw_err)?;
    // North arrow.
    let (nx, ny) = (w as i32 - 24, 18);
    root.draw(&PathElement::new(vec![(nx, ny + 26), (nx, ny)], BLACK.stroke_width(2))).map_err(draw_err)?;
    root.draw(&Polygon::new(vec![(nx - 5, ny + 8), (nx, ny - 2), (nx + 5, ny + 8)], BLACK.filled()))
        .map_err(draw_err)?;
    root.draw(&Text::new("N", (nx - 18, ny + 4), ("sans-serif", 13).into_font().color(&BLACK))).map_err(draw_err)?;
    Ok(())
}

/// Colour ramp for efficiencies from `lo` (dark blue) to `hi` (yellow), five stops.
pub fn ramp(value: f64, lo: f64, hi: f64) -> (u8, u8, u8) {
    const STOPS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
    let t = if hi > lo { ((value - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.5 };
    let x = t * (STOPS.len() - 1) as f64;
    let idx = (x as usize).min(STOPS.len() - 2);
    let f = x - idx as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[idx], STOPS[idx + 1]);
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Motor efficiency map as coloured cells with the operating points drawn over it (LTM
/// section). The legend lists the colour ramp in five efficiency bands.
pub fn efficiency_map(grid: &crate::report::EfficiencyGrid, points: &[(f64, f64)]) -> Result<Chart> {
    let (s0, s1) = bounds(grid.speed_rpm.iter().copied()).unwrap_or((0.0, 1.0));
    let (t0, t1) = bounds(grid.torque_nm.iter().copied()).unwrap_or((0.0, 1.0));
    let values = grid.efficiency.iter().flatten().copied();
    let (lo, hi) = bounds(values).unwrap_or((0.0, 1.0));
    let mut svg = String::new();
    // Operating points: thinned to one per occupied pixel-sized cell.
    let mut seen = std::collections::HashSet::new();
    let thinned: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .filter(|p| {
            seen.insert((
                ((p.0 - s0) / (s1 - s0).max(1e-9) * 160.0) as i64,
                ((p.1 - t0) / (t1 - t0).max(1e-9) * 80.0) as i64,
            ))
        })
        .collect();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(68)
            .build_cartesian_2d(s0..s1, t0..t1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("motor speed in rpm")
            .y_desc("torque in N m")
            .label_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .axis_desc_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .x_label_formatter(&|v| tick_label(*v, (s1 - s0) / 10.0))
            .y_label_formatter(&|v| tick_label(*v, (t1 - t0) / 10.0))
            .disable_mesh()
            .draw()
            .map_err(draw_err)?;
        let edges = |centres: &[f64], idx: usize| -> (f64, f64) {
            let lo = if idx == 0 { centres[0] } else { 0.5 * (centres[idx - 1] + centres[idx]) };
            let hi = if idx + 1 == centres.len() { centres[idx] } else { 0.5 * (centres[idx] + centres[idx + 1]) };
            (lo, hi)
        };
        for (ti, row) in grid.efficiency.iter().enumerate().take(grid.torque_nm.len()) {
            let (ty0, ty1) = edges(&grid.torque_nm, ti);
            for (si, &eff) in row.iter().enumerate().take(grid.speed_rpm.len()) {
                if !eff.is_finite() {
                    continue;
                }
                let (sx0, sx1) = edges(&grid.speed_rpm, si);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(sx0, ty0), (sx1, ty1)],
                        rgb(ramp(eff, lo, hi)).filled(),
                    )))
                    .map_err(draw_err)?;
            }
        }
        chart
            .draw_series(thinned.iter().map(|&p| Circle::new(p, 2, RGBColor(255, 255, 255).stroke_width(1))))
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    let legend = (0..5)
        .map(|k| {
            let v = lo + (hi - lo) * k as f64 / 4.0;
            LegendEntry { label: format!("η = {:.0} %", v * 100.0), color: css_color(ramp(v, lo, hi)), dashed: false }
        })
        .chain(std::iter::once(LegendEntry {
            label: "operating points (white rings)".into(),
            color: "#c0c4ca".into(),
            dashed: false,
        }))
        .collect();
    Ok(Chart { svg, legend, points_drawn: thinned.len() })
}

/// Drops pixel points that repeat the previous one (keeps the last).
fn thin_px(points: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let mut out: Vec<(i32, i32)> = Vec::with_capacity(points.len().min(4096));
    for (idx, &p) in points.iter().enumerate() {
        if out.last() != Some(&p) || idx + 1 == points.len() && out.len() < 2 {
            out.push(p);
        }
    }
    out
}

/// Round tick step for a span (1, 2 or 5 times a power of ten), about `n` ticks (the
/// energy-flow bars and the portfolio plots).
pub fn tick_step(span: f64, n: f64) -> f64 {
    let raw = (span / n).max(f64::MIN_POSITIVE);
    let power = 10f64.powf(raw.log10().floor());
    let m = raw / power;
    let nice = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * power
}

/// 1, 2 or 5 times a power of ten, at most `length`.
fn nice_length(length: f64) -> f64 {
    if !(length.is_finite() && length > 0.0) {
        return 1.0;
    }
    let magnitude = 10f64.powf(length.log10().floor());
    let mantissa = length / magnitude;
    let nice = if mantissa >= 5.0 {
        5.0
    } else if mantissa >= 2.0 {
        2.0
    } else {
        1.0
    };
    nice * magnitude
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lttb_keeps_ends_and_peaks() {
        let points: Vec<(f64, f64)> =
            (0..10_000).map(|k| (k as f64, if k == 5_000 { 100.0 } else { (k % 7) as f64 })).collect();
        let out = lttb(&points, 200);
        assert_eq!(out.len(), 200);
        assert_eq!(out[0], points[0]);
        assert_eq!(*out.last().unwrap(), points[9_999]);
        assert!(out.contains(&(5_000.0, 100.0)), "the spike must survive decimation");
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0), "x stays increasing");
        let short = lttb(&points[..50], 200);
        assert_eq!(short.len(), 50);
        let with_nan = [(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)];
        assert_eq!(lttb(&with_nan, 10).len(), 2);
    }

    #[test]
    fn line_chart_is_svg_with_decimated_series() {
        let xs: Vec<f64> = (0..20_000).map(|k| k as f64 * 0.1).collect();
        let ys: Vec<f64> = xs.iter().map(|x| x.sin()).collect();
        let chart = line_chart(&LineChart::new("time in s", "value").with_series(Series::from_columns(
            "a <b>",
            palette(0),
            &xs,
            1.0,
            &ys,
            1.0,
        )))
        .unwrap();
        assert!(chart.svg.starts_with("<svg"), "{}", &chart.svg[..60]);
        assert!(chart.svg.trim_end().ends_with("</svg>"));
        assert_eq!(chart.points_drawn, DEFAULT_MAX_POINTS);
        assert!(chart.svg.len() < 40_000, "{}", chart.svg.len());
        assert_eq!(chart.legend[0].label, "a <b>");
        assert!(!chart.svg.contains("a <b>"), "labels stay out of the SVG");
    }

    #[test]
    fn map_is_equal_aspect() {
        // A 2 km x 1 km rectangle must be drawn twice as wide as high.
        let part = TrackPart {
            class_idx: 0,
            points_m: vec![(0.0, 0.0), (2000.0, 0.0), (2000.0, 1000.0), (0.0, 1000.0), (0.0, 0.0)],
        };
        let chart = route_map(&[part], &[palette(0)], (600, 600), None).unwrap();
        // Find the drawn path's pixel extent.
        let start = chart.svg.find("points=\"").unwrap() + 8;
        let end = start + chart.svg[start..].find('"').unwrap();
        let pts: Vec<(f64, f64)> = chart.svg[start..end]
            .split_whitespace()
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        let (xl, xh) = bounds(pts.iter().map(|p| p.0)).unwrap();
        let (yl, yh) = bounds(pts.iter().map(|p| p.1)).unwrap();
        let ratio = (xh - xl) / (yh - yl);
        assert!((ratio - 2.0).abs() < 0.02, "{ratio}");
    }

    #[test]
    fn projection_and_helpers() {
        let (x, y) = crate::route::view::project_m(35.0, 137.001, 35.0, 137.0);
        assert!((x - 91.2).abs() < 0.5 && y.abs() < 1e-9, "{x}");
        assert_eq!(nice_length(3700.0), 2000.0);
        assert_eq!(nice_length(0.6), 0.5);
        assert_eq!(tick_label(-0.0001, 0.1), "0.0");
        assert_eq!(tick_label(2.0, 1.02), "2");
        assert_eq!(tick_label(0.5, 0.35), "0.5");
        assert_eq!(thin_polyline(&[(0.0, 0.0), (0.1, 0.0), (5.0, 0.0), (5.1, 0.0)], 1.0).len(), 3);
    }

    #[test]
    fn long_columns_become_an_envelope_that_keeps_every_peak() {
        let n = 1_000_000;
        let xs: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let mut ys: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
        ys[123_457] = 7.5;
        ys[876_543] = -4.25;
        ys[5] = f64::NAN;
        let series = Series::from_columns("v", (0, 0, 0), &xs, 1.0, &ys, 2.0);
        assert!(series.points.len() <= ENVELOPE_POINTS, "{}", series.points.len());
        let max = series.points.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = series.points.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!((max, min), (15.0, -8.5));
        assert!(series.points.iter().all(|p| p.0.is_finite() && p.1.is_finite()));
        assert_eq!(series.points.last().unwrap().0, xs[n - 1]);
        let short = Series::from_columns("v", (0, 0, 0), &xs[..100], 1.0, &ys[..100], 1.0);
        assert_eq!(short.points.len(), 100);
    }
}
