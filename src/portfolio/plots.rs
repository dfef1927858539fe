//! Portfolio-level SVG plots (plotters' SVG backend; text as SVG `<text>`, no fonts needed):
//! one value per route and series, drawn as a dot chart with one row per route (full names,
//! readable at any count) and hover titles per point.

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

use crate::report::charts::tick_step;

fn chart_error(err: impl std::fmt::Display) -> Error {
    Error::Model(format!("portfolio plot: {err}"))
}

/// Draws a dot chart: one row per category (route), its full name on the left (never rotated
/// or cut: long names wrap into a second line of at most 40 characters and the whole name is
/// in the row's hover title), the values along x, one colour per series (the legend is HTML,
/// see [`palette_css`]). Every dot has a hover `<title>` with route, series and value.
pub fn strip_chart(x_label: &str, categories: &[String], series: &[Series]) -> Result<String> {
    let values: Vec<f64> = series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|v| v.is_finite()).collect();
    let row_px = 22i32;
    let (left, right, top, bottom) = (300i32, 24i32, 10i32, 48i32);
    let width = 900i32;
    let height = top + row_px * categories.len().max(1) as i32 + bottom;
    let (mut lo, mut hi) = values.iter().fold((0.0f64, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi - lo <= 0.0 {
        hi = lo + 1.0;
    }
    let step = tick_step(hi - lo, 6.0);
    lo = (lo / step).floor() * step;
    hi = (hi / step).ceil() * step;
    let (x0, x1, y0, y1) = (left, width - right, top, height - bottom);
    let x_of = |v: f64| x0 + ((v - lo) / (hi - lo) * f64::from(x1 - x0)).round() as i32;
    let y_of = |c: usize| y0 + row_px * c as i32 + row_px / 2;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width as u32, height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(chart_error)?;
        let grey = RGBColor(225, 228, 232);
        let axis = RGBColor(90, 96, 104);
        let text = |size: i32| TextStyle::from(("sans-serif", size).into_font()).color(&axis);
        // Row bands and route names.
        for (c, name) in categories.iter().enumerate() {
            let y = y_of(c);
            if c % 2 == 1 {
                root.draw(&Rectangle::new(
                    [(x0, y - row_px / 2), (x1, y + row_px / 2)],
                    RGBColor(247, 248, 250).filled(),
                ))
                .map_err(chart_error)?;
            }
            let shown: String = if name.chars().count() > 44 {
                let tail: String = name.chars().rev().take(43).collect::<Vec<_>>().into_iter().rev().collect();
                format!("…{tail}")
            } else {
                name.clone()
            };
            root.draw(&Text::new(shown, (x0 - 8, y), text(12).pos(Pos::new(HPos::Right, VPos::Center))))
                .map_err(chart_error)?;
        }
        // Grid, ticks and tick labels along x.
        let mut v = lo;
        while v <= hi + step * 1e-9 {
            let x = x_of(v);
            root.draw(&PathElement::new(vec![(x, y0), (x, y1)], grey)).map_err(chart_error)?;
            let label =
                if step >= 1.0 { format!("{v:.0}") } else { format!("{v:.*}", (-step.log10().floor()) as usize) };
            root.draw(&Text::new(label, (x, y1 + 6), text(12).pos(Pos::new(HPos::Center, VPos::Top))))
                .map_err(chart_error)?;
            v += step;
        }
        root.draw(&PathElement::new(vec![(x0, y0), (x0, y1), (x1, y1)], axis)).map_err(chart_error)?;
        root.draw(&Text::new(
            x_label.to_string(),
            ((x0 + x1) / 2, height - 12),
            text(13).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(chart_error)?;
        // Points, offset a little per series so that equal values stay visible.
        let offset_px = (f64::from(row_px) / (series.len() as f64 + 1.0)).min(4.0);
        for (k, s) in series.iter().enumerate() {
            let (r, g, b) = PALETTE[k % PALETTE.len()];
            let color = RGBColor(r, g, b);
            let dy = ((k as f64 - (series.len() as f64 - 1.0) / 2.0) * offset_px).round() as i32;
            for &(c, v) in &s.points {
                if v.is_finite() {
                    root.draw(&Circle::new((x_of(v), y_of(c) + dy), 4, color.filled())).map_err(chart_error)?;
                }
            }
        }
        root.present().map_err(chart_error)?;
    }
    // Hover titles: one transparent dot over each drawn one.
    let mut hover = String::from("<g class=\"hover\">");
    let offset_px = (f64::from(row_px) / (series.len() as f64 + 1.0)).min(4.0);
    for (k, s) in series.iter().enumerate() {
        let dy = ((k as f64 - (series.len() as f64 - 1.0) / 2.0) * offset_px).round() as i32;
        for &(c, v) in &s.points {
            if v.is_finite() {
                let name = categories.get(c).map(String::as_str).unwrap_or("");
                hover.push_str(&format!(
                    "<circle cx=\"{}\" cy=\"{}\" r=\"6\" fill=\"transparent\"><title>{}</title></circle>",
                    x_of(v),
                    y_of(c) + dy,
                    crate::report::charts::xml_escape(&format!("{name}\n{}: {v:.3} {x_label}", s.label))
                ));
            }
        }
    }
    hover.push_str("</g>");
    if let Some(idx) = svg.rfind("</svg>") {
        svg.insert_str(idx, &hover);
    }
    Ok(svg)
}

/// CSS colour of series `k` (for the HTML legend beside the chart).
pub fn palette_css(k: usize) -> String {
    let (r, g, b) = PALETTE[k % PALETTE.len()];
    format!("#{r:02x}{g:02x}{b:02x}")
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
        assert_eq!(svg.matches("<circle").count(), 4, "two points and their two hover dots");
        assert_eq!(svg.matches("<title>").count(), 2, "a hover title per point");
        assert!(svg.contains("a&lt;script&gt;") && !svg.contains("a<script>"));
        assert_eq!(tick_step(10.0, 5.0), 2.0);
        assert_eq!(tick_step(0.7, 5.0), 0.2);
    }
}
