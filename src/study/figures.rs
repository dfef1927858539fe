//! Small inline-SVG charts for the study pages (plotters SVG backend, text as SVG `<text>`):
//! lines and points, grouped bars, a colour map. Labels are escaped by the backend.

use plotters::prelude::*;

use crate::error::{Error, Result};

/// Chart size, px.
const SIZE: (u32, u32) = (760, 420);

fn figure_error(err: impl std::fmt::Display) -> Error {
    Error::Model(format!("drawing a figure: {err}"))
}

/// One labelled series of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

fn range_of(values: impl Iterator<Item = f64>, include_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { (hi - lo) * 0.06 } else { lo.abs().max(1.0) * 0.05 };
    (lo - pad, hi + pad)
}

fn colour(k: usize) -> RGBColor {
    const COLOURS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    COLOURS[k % COLOURS.len()]
}

/// Lines with markers (or markers only when `lines` is false), one per series.
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series], lines: bool) -> Result<String> {
    let all = || series.iter().flat_map(|s| s.points.iter().copied());
    let (x0, x1) = range_of(all().map(|p| p.0), false);
    let (y0, y1) = range_of(all().map(|p| p.1), false);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(figure_error)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(figure_error)?;
        for (k, s) in series.iter().enumerate() {
            let c = colour(k);
            let points: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            if lines {
                chart.draw_series(LineSeries::new(points.clone(), c.stroke_width(2))).map_err(figure_error)?;
            }
            chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(figure_error)?
                .label(s.label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 14, y + 4)], c.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(figure_error)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// Grouped bars: one group per entry of `groups`, one bar per series (missing values skipped).
pub fn bar_chart(title: &str, y_label: &str, groups: &[String], series: &[(String, Vec<Option<f64>>)]) -> Result<String> {
    let (y0, y1) = range_of(series.iter().flat_map(|s| s.1.iter().flatten().copied()), true);
    let n = groups.len().max(1) as f64;
    let width = 0.8 / series.len().max(1) as f64;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(20)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..n, y0..y1)
            .map_err(figure_error)?;
        chart.configure_mesh().disable_x_mesh().x_labels(0).y_desc(y_label).draw().map_err(figure_error)?;
        for (k, (label, values)) in series.iter().enumerate() {
            let c = colour(k);
            let bars: Vec<Rectangle<(f64, f64)>> = values
                .iter()
                .enumerate()
                .filter_map(|(g, v)| {
                    let v = (*v)?;
                    let left = g as f64 + 0.1 + k as f64 * width;
                    Some(Rectangle::new([(left, 0.0), (left + width * 0.92, v)], c.filled()))
                })
                .collect();
            chart
                .draw_series(bars)
                .map_err(figure_error)?
                .label(label.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 14, y + 4)], c.filled()));
        }
        let label_y = y0 + (y1 - y0) * 0.02;
        chart
            .draw_series(groups.iter().enumerate().map(|(g, name)| {
                Text::new(name.clone(), (g as f64 + 0.12, label_y), ("sans-serif", 13).into_font().color(&BLACK))
            }))
            .map_err(figure_error)?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(figure_error)?;
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

/// Diverging colour for `value` in [-scale, scale]: blue (negative), white, red (positive).
fn diverging(value: f64, scale: f64) -> RGBColor {
    let t = if scale > 0.0 { (value / scale).clamp(-1.0, 1.0) } else { 0.0 };
    let fade = |full: u8, t: f64| (255.0 - (255.0 - full as f64) * t.abs()).round() as u8;
    if t >= 0.0 {
        RGBColor(fade(178, t), fade(24, t), fade(43, t))
    } else {
        RGBColor(fade(33, t), fade(102, t), fade(172, t))
    }
}

/// Colour map of `values[row][col]` over `xs` (columns) and `ys` (rows), with a colour bar.
pub fn colour_map(title: &str, x_label: &str, y_label: &str, xs: &[f64], ys: &[f64], values: &[Vec<Option<f64>>]) -> Result<String> {
    let step = |v: &[f64]| if v.len() > 1 { (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64 } else { 1.0 };
    let (dx, dy) = (step(xs), step(ys));
    let (x0, x1) = (xs.first().copied().unwrap_or(0.0) - dx / 2.0, xs.last().copied().unwrap_or(1.0) + dx / 2.0);
    let (y0, y1) = (ys.first().copied().unwrap_or(0.0) - dy / 2.0, ys.last().copied().unwrap_or(1.0) + dy / 2.0);
    let scale = values.iter().flatten().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(figure_error)?;
        let (plot, bar) = root.split_horizontally(SIZE.0 - 110);
        let mut chart = ChartBuilder::on(&plot)
            .caption(title, ("sans-serif", 15))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(figure_error)?;
        chart.configure_mesh().disable_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(figure_error)?;
        let mut cells = Vec::new();
        for (r, row) in values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                if let (Some(v), Some(&x), Some(&y)) = (v, xs.get(c), ys.get(r)) {
                    cells.push(Rectangle::new(
                        [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                        diverging(*v, scale).filled(),
                    ));
                }
            }
        }
        chart.draw_series(cells).map_err(figure_error)?;
        // Colour bar: 20 steps from -scale to +scale with labels at the ends and the middle.
        let levels = 20;
        let (top, height) = (50i32, (SIZE.1 as i32) - 110);
        for k in 0..levels {
            let value = scale - 2.0 * scale * (k as f64 + 0.5) / levels as f64;
            let y = top + height * k / levels;
            bar.draw(&Rectangle::new([(20, y), (44, y + height / levels + 1)], diverging(value, scale).filled()))
                .map_err(figure_error)?;
        }
        let style = ("sans-serif", 13).into_font().color(&BLACK);
        for (frac, value) in [(0.0, scale), (0.5, 0.0), (1.0, -scale)] {
            let y = top + (height as f64 * frac) as i32;
            bar.draw(&Text::new(format!("{value:+.2} %"), (48, y - 6), style.clone())).map_err(figure_error)?;
        }
        root.present().map_err(figure_error)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_are_svg_and_escape_labels() {
        let series = vec![Series { label: "a<b".into(), points: vec![(1.0, 2.0), (2.0, 3.0)] }];
        let svg = line_chart("t & u", "x", "y", &series, true).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("a&lt;b") && svg.contains("t &amp; u"));
        let svg = bar_chart("bars", "%", &["JC08".into()], &[("s".into(), vec![Some(-3.0)])]).unwrap();
        assert!(svg.contains("<rect"));
        let svg = colour_map("map", "x", "y", &[1.0, 2.0], &[1.0, 2.0], &[vec![Some(-1.0), Some(0.0)], vec![Some(0.5), None]]).unwrap();
        assert!(svg.contains("+1.00 %"));
    }

    #[test]
    fn diverging_scale_is_white_at_zero() {
        assert_eq!(diverging(0.0, 1.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(1.0, 1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-5.0, 1.0), RGBColor(33, 102, 172));
    }
}
