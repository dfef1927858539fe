//! The two chart kinds the report module does not draw: grouped bars and a colour map of a
//! parameter grid. Same look as [`crate::report::charts`] (palette, axis font, HTML legend so
//! that no label enters the SVG markup); text inside the SVG is numbers only.

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::report::charts::{Chart, HEIGHT_PX, LegendEntry, WIDTH_PX, css_color, palette};

const AXIS_FONT: (&str, u32) = ("sans-serif", 13);
const AXIS_RGB: RGBColor = RGBColor(90, 96, 104);

fn figure_error(err: impl std::fmt::Debug) -> Error {
    Error::Model(format!("drawing a figure failed: {err:?}"))
}

fn rgb(c: (u8, u8, u8)) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn range_with_zero(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = if hi > lo { (hi - lo) * 0.06 } else { 1.0 };
    (lo - if lo < 0.0 { pad } else { 0.0 }, hi + pad)
}

/// Grouped bars: one group per entry of `groups` (labelled under the axis by index: the legend
/// names the series, the caption the groups), one bar per series; missing values are skipped.
pub fn bar_chart(y_label: &str, groups: &[String], series: &[(String, Vec<Option<f64>>)]) -> Result<Chart> {
    let (y0, y1) = range_with_zero(series.iter().flat_map(|s| s.1.iter().flatten().copied()));
    let n = groups.len().max(1);
    let width = 0.8 / series.len().max(1) as f64;
    let mut svg = String::new();
    let group_names = groups.to_vec();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, HEIGHT_PX + 60)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = ChartBuilder::on(&root)
            .margin_top(12)
            .margin_right(22)
            .margin_left(6)
            .x_label_area_size(34)
            .y_label_area_size(68)
            .build_cartesian_2d(0.0..n as f64, y0..y1)
            .map_err(figure_error)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(2 * n + 1)
            .x_label_formatter(&|x| {
                // Group names sit at the group centres (k + 0.5); drive labels are ours, not user text.
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 {
                    group_names.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .label_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .axis_desc_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .draw()
            .map_err(figure_error)?;
        for (k, (_, values)) in series.iter().enumerate() {
            let c = rgb(palette(k));
            let bars: Vec<Rectangle<(f64, f64)>> = values
                .iter()
                .enumerate()
                .filter_map(|(g, v)| {
                    let v = (*v)?;
                    let left = g as f64 + 0.1 + k as f64 * width;
                    Some(Rectangle::new([(left, 0.0), (left + width * 0.92, v)], c.filled()))
                })
                .collect();
            chart.draw_series(bars).map_err(figure_error)?;
        }
        root.present().map_err(figure_error)?;
    }
    let legend = series
        .iter()
        .enumerate()
        .map(|(k, (label, _))| LegendEntry { label: label.clone(), color: css_color(palette(k)), dashed: false })
        .collect();
    Ok(Chart { svg, legend, points_drawn: series.iter().map(|s| s.1.len()).sum() })
}

/// Diverging colour for `value` in [-scale, scale]: blue (negative), white, red (positive).
pub fn diverging(value: f64, scale: f64) -> (u8, u8, u8) {
    let t = if scale > 0.0 { (value / scale).clamp(-1.0, 1.0) } else { 0.0 };
    let fade = |full: u8| (255.0 - (255.0 - full as f64) * t.abs()).round() as u8;
    if t >= 0.0 { (fade(178), fade(24), fade(43)) } else { (fade(33), fade(102), fade(172)) }
}

/// Colour map of `values[row][col]` (% change) over `xs` (columns) and `ys` (rows); the legend
/// gives the colour scale.
pub fn colour_map(x_label: &str, y_label: &str, xs: &[f64], ys: &[f64], values: &[Vec<Option<f64>>]) -> Result<Chart> {
    let step = |v: &[f64]| if v.len() > 1 { (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64 } else { 1.0 };
    let (dx, dy) = (step(xs), step(ys));
    let (x0, x1) = (xs.first().copied().unwrap_or(0.0) - dx / 2.0, xs.last().copied().unwrap_or(1.0) + dx / 2.0);
    let (y0, y1) = (ys.first().copied().unwrap_or(0.0) - dy / 2.0, ys.last().copied().unwrap_or(1.0) + dy / 2.0);
    let scale = values.iter().flatten().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut svg = String::new();
    let drawn;
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, 460)).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = ChartBuilder::on(&root)
            .margin_top(12)
            .margin_right(22)
            .margin_left(6)
            .x_label_area_size(44)
            .y_label_area_size(68)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(figure_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .axis_desc_style(AXIS_FONT.into_font().color(&AXIS_RGB))
            .draw()
            .map_err(figure_error)?;
        let mut cells = Vec::new();
        for (r, row) in values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                if let (Some(v), Some(&x), Some(&y)) = (v, xs.get(c), ys.get(r)) {
                    cells.push(Rectangle::new(
                        [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                        rgb(diverging(*v, scale)).filled(),
                    ));
                }
            }
        }
        drawn = cells.len();
        chart.draw_series(cells).map_err(figure_error)?;
        root.present().map_err(figure_error)?;
    }
    let legend = [1.0, 0.5, 0.0, -0.5, -1.0]
        .iter()
        .map(|f| LegendEntry {
            label: format!("{:+.2} %", f * scale),
            color: css_color(diverging(f * scale, scale)),
            dashed: false,
        })
        .collect();
    Ok(Chart { svg, legend, points_drawn: drawn })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_and_maps_are_svg_with_html_legends() {
        let chart = bar_chart("%", &["JC08".into(), "NEDC".into()], &[("a<b".into(), vec![Some(-3.0), None])]).unwrap();
        assert!(chart.svg.starts_with("<svg") && chart.svg.contains("<rect") && chart.svg.contains("NEDC"));
        assert!(!chart.svg.contains("a<b") && chart.legend[0].label == "a<b", "labels go to the HTML legend");
        let chart =
            colour_map("x", "y", &[1.0, 2.0], &[1.0, 2.0], &[vec![Some(-1.0), Some(0.0)], vec![Some(0.5), None]])
                .unwrap();
        assert_eq!(chart.points_drawn, 3);
        assert_eq!(chart.legend[0].label, "+1.00 %");
    }

    #[test]
    fn diverging_scale_is_white_at_zero() {
        assert_eq!(diverging(0.0, 1.0), (255, 255, 255));
        assert_eq!(diverging(1.0, 1.0), (178, 24, 43));
        assert_eq!(diverging(-5.0, 1.0), (33, 102, 172));
    }
}
