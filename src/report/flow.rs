//! "Where the energy goes" (issue 25): per drive, a table whose parts close to each run's
//! total energy (battery net + fuel chemical energy) and a stacked-bar chart of the same
//! parts. The parts are [`crate::results::EnergyFlow`] (the results' `flow_*` columns); the
//! page splits the road load into rolling resistance (the constant road-load term c0 times
//! the distance, exact) and air drag (the rest), and the auxiliary energy by group in
//! proportion to the scenario's constant loads.

use serde::Serialize;

use super::charts::{Chart, LegendEntry, css_color, xml_escape};
use super::tables::{Row, Table, run_label};
use super::{DriveRuns, ReportInput};
use crate::model::RunResult;
use crate::results::EnergyFlow;

/// The energy flow of one drive.
#[derive(Debug, Serialize)]
pub struct FlowSection {
    pub id: String,
    pub label: String,
    pub table: Table,
    pub chart: Chart,
}

/// One page row of the flow: label and energy, kWh.
#[derive(Debug, Clone, PartialEq)]
pub struct PagePart {
    pub label: String,
    pub kwh: f64,
}

const COLORS: [(u8, u8, u8); 11] = [
    (0, 114, 178),
    (86, 180, 233),
    (117, 112, 179),
    (153, 153, 153),
    (213, 94, 0),
    (230, 159, 0),
    (240, 200, 90),
    (204, 121, 167),
    (120, 120, 60),
    (166, 86, 40),
    (0, 158, 115),
];

/// The page's parts of one run (they sum to the run's total energy).
pub fn page_parts(input: &ReportInput, r: &RunResult) -> Vec<PagePart> {
    let flow = EnergyFlow::of(r);
    let s = &input.scenario;
    let c0_n = input
        .vehicles
        .iter()
        .find(|v| v.name == r.vehicle)
        .map(|v| crate::model::avm::Prepared::new(v, s).road_c0_n)
        .unwrap_or(f64::NAN);
    let mut out = Vec::new();
    for part in &flow.parts {
        match part.column {
            "flow_road_load_kwh" if c0_n.is_finite() => {
                let rolling = crate::units::j_to_kwh(c0_n * r.distance_km * 1000.0);
                out.push(PagePart { label: "Rolling resistance".into(), kwh: rolling });
                out.push(PagePart { label: "Air drag".into(), kwh: part.kwh - rolling });
            }
            "flow_aux_kwh" => {
                let total_w = s.aux_total_w();
                for (label, w) in [
                    ("Small consumers", s.small_consumers_w),
                    ("Air conditioning", s.air_conditioning_w),
                    ("Other big consumers", s.big_consumers_w),
                ] {
                    if w > 0.0 && total_w > 0.0 {
                        out.push(PagePart { label: label.into(), kwh: part.kwh * w / total_w });
                    }
                }
            }
            _ => out.push(PagePart { label: part.label.into(), kwh: part.kwh }),
        }
    }
    out
}

/// Rounds `values` to `unit` steps so that the rounded values add up to the rounded total
/// (largest remainder): the table closes exactly as printed.
pub fn rounded_to_total(values: &[f64], unit: f64) -> Vec<f64> {
    let total: f64 = values.iter().sum();
    let target = (total / unit).round() as i64;
    let mut floors: Vec<i64> = values.iter().map(|v| (v / unit).floor() as i64).collect();
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| {
        let ra = values[a] / unit - floors[a] as f64;
        let rb = values[b] / unit - floors[b] as f64;
        rb.total_cmp(&ra)
    });
    let mut missing = target - floors.iter().sum::<i64>();
    for &k in order.iter().cycle().take(values.len() * 2) {
        if missing <= 0 {
            break;
        }
        floors[k] += 1;
        missing -= 1;
    }
    floors.into_iter().map(|f| f as f64 * unit).collect()
}

/// The flow of every drive.
pub fn flow_sections(input: &ReportInput) -> Vec<FlowSection> {
    input
        .drives
        .iter()
        .enumerate()
        .filter(|(_, d)| !d.runs.is_empty())
        .map(|(k, d)| flow_section(input, k, d))
        .collect()
}

fn flow_section(input: &ReportInput, idx: usize, drive: &DriveRuns) -> FlowSection {
    let runs: Vec<(&RunResult, Vec<PagePart>)> =
        drive.runs.iter().map(|run| (&run.result, page_parts(input, &run.result))).collect();
    // Part labels in first-seen order over the runs (a run without fuel has no engine line).
    let mut labels: Vec<String> = Vec::new();
    for (_, parts) in &runs {
        for p in parts {
            if !labels.contains(&p.label) {
                labels.push(p.label.clone());
            }
        }
    }
    let unit = 0.001;
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for (_, parts) in &runs {
        let values: Vec<f64> =
            labels.iter().map(|l| parts.iter().find(|p| &p.label == l).map(|p| p.kwh).unwrap_or(0.0)).collect();
        columns.push(rounded_to_total(&values, unit));
    }
    let mut rows: Vec<Row> = labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            let mut cells = vec![label.clone()];
            cells.extend(columns.iter().map(|c| format!("{:.3}", c[i])));
            Row { cells, derived: false }
        })
        .collect();
    let mut total = vec!["Total energy (battery + fuel)".to_string()];
    total.extend(runs.iter().map(|(r, _)| format!("{:.3}", (r.energy_kwh / unit).round() * unit)));
    rows.push(Row { cells: total, derived: true });
    let mut recuperated = vec!["Braking energy recuperated (inside the parts)".to_string()];
    recuperated.extend(runs.iter().map(|(r, _)| {
        let f = EnergyFlow::of(r);
        if f.braking_kwh > 0.0 {
            format!("{:.3} ({:.0} %)", f.recuperated_kwh, f.recuperated_kwh / f.braking_kwh * 100.0)
        } else {
            "–".into()
        }
    }));
    rows.push(Row { cells: recuperated, derived: true });
    let mut header = vec!["Part, kWh".to_string()];
    header.extend(runs.iter().map(|(r, _)| run_label(r)));
    let table = Table {
        id: format!("flow-{}", idx + 1),
        caption: format!("Where the energy goes — {} (kWh; the parts add up to the total)", drive.label),
        header,
        rows,
        label_columns: 1,
        notes: vec![
            "Rolling resistance is the constant road-load term times the distance; air drag the rest of the road load. \
             Auxiliary groups share the auxiliary energy in proportion to their constant loads. Drivetrain and battery \
             losses are the total minus the other parts (motor, power electronics and battery efficiency of Eq. 10, \
             on traction, recuperation, engine charging and electric consumers). Negative parts give energy back \
             (a net descent)."
                .into(),
        ],
    };
    let bars: Vec<(String, Vec<f64>)> =
        runs.iter().zip(&columns).map(|((r, _), c)| (run_label(r), c.clone())).collect();
    FlowSection {
        id: format!("flow-drive-{}", idx + 1),
        label: drive.label.clone(),
        table,
        chart: flow_chart(&labels, &bars),
    }
}

/// Stacked horizontal bars, one per run: positive parts from zero to the right, negative
/// parts to the left; every segment has a hover title with its value and share.
pub fn flow_chart(labels: &[String], bars: &[(String, Vec<f64>)]) -> Chart {
    // The run's name sits above its bar (full width: it stays readable when a phone scales the
    // chart down and the page enlarges the chart text).
    let (width, label_w, label_h, bar_h, gap, top, bottom) = (900.0, 20.0, 26.0, 22.0, 10.0, 8.0, 40.0);
    let height = top + bottom + bars.len() as f64 * (label_h + bar_h + gap);
    let max_pos = bars.iter().map(|b| b.1.iter().filter(|v| **v > 0.0).sum::<f64>()).fold(0.0, f64::max);
    let max_neg = bars.iter().map(|b| -b.1.iter().filter(|v| **v < 0.0).sum::<f64>()).fold(0.0, f64::max);
    let span = (max_pos + max_neg).max(1e-9);
    let plot_w = width - label_w - 20.0;
    let x_of = |kwh: f64| label_w + (kwh + max_neg) / span * plot_w;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {width} {height}\" width=\"{width}\" height=\"{height}\" \
         role=\"img\" aria-label=\"energy flow, stacked bars\" font-family=\"system-ui, sans-serif\" font-size=\"13\">"
    );
    svg.push_str(&format!("<rect width=\"{width}\" height=\"{height}\" fill=\"#fff\"/>"));
    // Axis ticks.
    let step = crate::report::charts::tick_step(span, 6.0);
    let mut tick = -(max_neg / step).floor() * step;
    let axis_y = height - bottom + 4.0;
    while tick <= max_pos + 1e-9 {
        let x = x_of(tick);
        svg.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"{top}\" x2=\"{x:.1}\" y2=\"{axis_y:.1}\" stroke=\"#e3e7ec\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#5b6570\">{}</text>",
            axis_y + 16.0,
            trim_number(tick)
        ));
        tick += step;
    }
    svg.push_str(&format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#5b6570\">energy in kWh</text>",
        label_w + plot_w / 2.0,
        height - 4.0
    ));
    for (k, (label, values)) in bars.iter().enumerate() {
        let y0 = top + k as f64 * (label_h + bar_h + gap);
        let y = y0 + label_h;
        let total: f64 = values.iter().sum();
        svg.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#1d232b\">{} · {:.3} kWh</text>",
            label_w,
            y0 + label_h - 7.0,
            xml_escape(label),
            total
        ));
        let (mut pos, mut neg) = (0.0, 0.0);
        for (i, &v) in values.iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            let (a, b) = if v > 0.0 {
                pos += v;
                (pos - v, pos)
            } else {
                neg += v;
                (neg, neg - v)
            };
            let (xa, xb) = (x_of(a), x_of(b));
            svg.push_str(&format!(
                "<rect x=\"{xa:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{bar_h}\" fill=\"{}\"><title>{}: {:.3} kWh ({:.1} % of {:.3} kWh)</title></rect>",
                (xb - xa).max(0.0),
                css_color(COLORS[i % COLORS.len()]),
                xml_escape(&labels[i]),
                v,
                v / total * 100.0,
                total
            ));
        }
    }
    let zero = x_of(0.0);
    svg.push_str(&format!(
        "<line x1=\"{zero:.1}\" y1=\"{top}\" x2=\"{zero:.1}\" y2=\"{axis_y:.1}\" stroke=\"#1d232b\"/></svg>"
    ));
    let legend = labels
        .iter()
        .enumerate()
        .map(|(i, l)| LegendEntry { label: l.clone(), color: css_color(COLORS[i % COLORS.len()]), dashed: false })
        .collect();
    Chart { svg, legend, points_drawn: bars.len() * labels.len() }
}

fn trim_number(v: f64) -> String {
    let text = format!("{v:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".into() } else { text.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_keeps_the_total() {
        let values = [1.2344, 0.3336, 0.0004, 2.0004, -0.1113];
        let rounded = rounded_to_total(&values, 0.001);
        let total: f64 = values.iter().sum();
        let sum: f64 = rounded.iter().sum();
        assert!((sum - (total / 0.001).round() * 0.001).abs() < 1e-9, "{rounded:?}");
        for (a, b) in values.iter().zip(&rounded) {
            assert!((a - b).abs() < 0.001 + 1e-12);
        }
    }
}
