//! Portfolio-level SVG plots (plotters' SVG backend; text as SVG `<text>`, no fonts needed):
//! one value per route and series, drawn as a strip chart with the routes along x.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{Error, Result};

/// A series: a label and (category index, value) points.
pub struct Series {
    pub label: String,
    pub points: Vec<(usize, f64)>,
}

/// Colour-blind-safe palette (Okabe-Ito), cycled.
const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (240, 228, 66),
    (0, 0, 0),
];

/// Round tick step for a span (1, 2 or 5 times a power of ten), about `n` ticks.
fn tick_step(span: f64, n: f64) -> f64 {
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

fn chart_error(err: impl std::fmt::Display) -> Error {
    Error::Model(format!("portfolio plot: {err}"))
}

/// Draws a strip chart: categories (routes) along x, values along y, one colour per series.
pub fn strip_chart(y_label: &str, categories: &[String], series: &[Series]) -> Result<String> {
    let values: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|v| v.is_finite()).collect();
    let (left, right, top, bottom) = (70i32, 20i32, 20 + 18 * series.len().div_ceil(3) as i32, 150i32);
    let column_px = 18i32;
    let width = (left + right + column_px * categories.len().max(1) as i32).clamp(560, 6000);
    let height = top + 260 + bottom;
    let (mut lo, mut hi) = values.iter().fold((0.0f64, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi - lo <= 0.0 {
        hi = lo + 1.0;
    }
    let step = tick_step(hi - lo, 5.0);
    lo = (lo / step).floor() * step;
    hi = (hi / step).ceil() * step;
    let (x0, x1, y0, y1) = (left, width - right, top, height - bottom);
    let y_of = |v: f64| y1 - ((v - lo) / (hi - lo) * f64::from(y1 - y0)).round() as i32;
    let slot = f64::from(x1 - x0) / categories.len().max(1) as f64;
    let x_of = |c: usize| x0 + (slot * (c as f64 + 0.5)).round() as i32;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width as u32, height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(chart_error)?;
        let grey = RGBColor(200, 200, 200);
        let text = |size: i32| TextStyle::from(("sans-serif", size).into_font()).color(&BLACK);
        // Grid, ticks and tick labels.
        let mut v = lo;
        while v <= hi + step * 1e-9 {
            let y = y_of(v);
            root.draw(&PathElement::new(vec![(x0, y), (x1, y)], grey)).map_err(chart_error)?;
            let label =
                if step >= 1.0 { format!("{v:.0}") } else { format!("{v:.*}", (-step.log10().floor()) as usize) };
            root.draw(&Text::new(label, (x0 - 6, y), text(11).pos(Pos::new(HPos::Right, VPos::Center))))
                .map_err(chart_error)?;
            v += step;
        }
        root.draw(&PathElement::new(vec![(x0, y0), (x0, y1), (x1, y1)], BLACK)).map_err(chart_error)?;
        root.draw(&Text::new(
            y_label.to_string(),
            (16, (y0 + y1) / 2),
            text(12).pos(Pos::new(HPos::Center, VPos::Center)).transform(FontTransform::Rotate270),
        ))
        .map_err(chart_error)?;
        // Route labels, rotated.
        for (c, name) in categories.iter().enumerate() {
            let short: String = name.chars().take(24).collect();
            root.draw(&Text::new(
                short,
                (x_of(c), y1 + 6),
                text(10).pos(Pos::new(HPos::Right, VPos::Center)).transform(FontTransform::Rotate270),
            ))
            .map_err(chart_error)?;
        }
        // Points, offset a little per series so that equal values stay visible.
        let offset_px = (slot / (series.len() as f64 + 1.0)).min(6.0);
        for (k, s) in series.iter().enumerate() {
            let (r, g, b) = PALETTE[k % PALETTE.len()];
            let color = RGBColor(r, g, b);
            let dx = ((k as f64 - (series.len() as f64 - 1.0) / 2.0) * offset_px).round() as i32;
            for &(c, v) in &s.points {
                if v.is_finite() {
                    root.draw(&Circle::new((x_of(c) + dx, y_of(v)), 3, color.filled())).map_err(chart_error)?;
                }
            }
            // Legend: three entries per line above the plot.
            let (lx, ly) = (x0 + 200 * (k as i32 % 3), 12 + 18 * (k as i32 / 3));
            root.draw(&Circle::new((lx + 5, ly), 4, color.filled())).map_err(chart_error)?;
            root.draw(&Text::new(s.label.clone(), (lx + 14, ly), text(12).pos(Pos::new(HPos::Left, VPos::Center))))
                .map_err(chart_error)?;
        }
        root.present().map_err(chart_error)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_draws_points_and_escapes_labels() {
        let svg = strip_chart(
            "kWh/100 km",
            &["a<script>".to_string(), "b".to_string()],
            &[Series { label: "leaf-ze0 electric".into(), points: vec![(0, 12.0), (1, 14.5)] }],
        )
        .unwrap();
        assert!(svg.starts_with("<svg"), "{svg}");
        assert_eq!(svg.matches("<circle").count(), 3, "two points and a legend dot");
        assert!(svg.contains("a&lt;script&gt;") && !svg.contains("a<script>"));
        assert_eq!(tick_step(10.0, 5.0), 2.0);
        assert_eq!(tick_step(0.7, 5.0), 0.2);
    }
}
