//! `index.html`: failures first, then the baseline changes, the rules that skipped
//! combinations, the portfolio plots and the table of all runs (sortable by a small inline
//! script; without scripts it stays in plan order). Self-contained: no network, no fonts.

use serde::Serialize;

use super::baseline::Comparison;
use super::cache::Meta;
use super::plots::{Series, palette_css, strip_chart};
use super::results::{CO2_SELECTED_KG, DISTANCE_KM, KWH_PER_100KM, L_PER_100KM, Row, SOC_END_PCT, Status};
use crate::error::{Error, Result};
use crate::report::charts::{Chart, LegendEntry};

/// The page's template, on the report's stylesheet and macros (registered in
/// `report::html::TEMPLATES`).
const TEMPLATE_NAME: &str = "portfolio_index.html.j2";

#[derive(Serialize)]
struct FailureView<'a> {
    run_id: &'a str,
    status: &'a str,
    error: &'a str,
}

#[derive(Serialize)]
struct ReportFailureView<'a> {
    route: &'a str,
    error: &'a str,
}

#[derive(Serialize)]
struct RowView<'a> {
    run: u32,
    route: &'a str,
    report: &'a str,
    profile: &'a str,
    seed: String,
    scenario: &'a str,
    vehicle: &'a str,
    mode: &'a str,
    status: &'a str,
    grid: &'a str,
    /// (sort value, shown text) for distance, kWh/100 km, l/100 km, CO2, SoC end.
    cells: Vec<(String, String)>,
}

#[derive(Serialize)]
struct ChangeView<'a> {
    run_id: &'a str,
    report: &'a str,
    metric: &'a str,
    before: String,
    after: String,
    change: String,
    before_v: String,
    after_v: String,
    change_v: String,
}

#[derive(Serialize)]
struct BaselineView<'a> {
    baseline: &'a str,
    threshold_pct: f64,
    compared: usize,
    added: usize,
    removed: usize,
    changes: Vec<ChangeView<'a>>,
}

/// A number for a table cell with the given decimals; empty when missing.
fn cell(value: Option<f64>, decimals: usize) -> (String, String) {
    match value {
        Some(v) if v.is_finite() => (format!("{v}"), format!("{v:.decimals$}")),
        _ => (String::new(), String::new()),
    }
}

/// One series per vehicle and mode over the routes (in first-seen order), for a value of a
/// row.
fn series_of(rows: &[Row], routes: &[String], value_of: impl Fn(&Row) -> Option<f64>) -> Vec<Series> {
    let mut series: Vec<Series> = Vec::new();
    for row in rows {
        let Some(value) = value_of(row).filter(|v| v.is_finite() && row.status() == Status::Ok) else {
            continue;
        };
        let Some(c) = routes.iter().position(|r| r == row.route()) else {
            continue;
        };
        let label = format!("{} {}", row.vehicle(), row.mode());
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push((c, value)),
            None => series.push(Series { label, points: vec![(c, value)] }),
        }
    }
    series
}

/// Well-to-wheel CO2 per km of a run (selected grid), g/km: comparable across route lengths.
fn co2_g_per_km(row: &Row) -> Option<f64> {
    match (row.value(CO2_SELECTED_KG), row.value(DISTANCE_KM)) {
        (Some(co2), Some(km)) if km > 0.0 => Some(co2 / km * 1000.0),
        _ => None,
    }
}

/// Renders the page.
pub fn render(meta: &Meta, rows: &[Row], reused: Option<usize>, baseline: Option<&Comparison>) -> Result<String> {
    let mut routes: Vec<String> = meta.routes.iter().map(|r| r.id.clone()).collect();
    routes.sort();
    let chart = |unit: &str, series: Vec<Series>| -> Result<Chart> {
        let legend = series
            .iter()
            .enumerate()
            .map(|(k, s)| LegendEntry { label: s.label.clone(), color: palette_css(k), dashed: false })
            .collect();
        let points_drawn = series.iter().map(|s| s.points.len()).sum();
        Ok(Chart { svg: strip_chart(unit, &routes, &series)?, legend, points_drawn })
    };
    let consumption = chart("kWh/100 km", series_of(rows, &routes, |r| r.value(KWH_PER_100KM)))?;
    let co2 = chart("g CO2-eq/km", series_of(rows, &routes, co2_g_per_km))?;
    let failures: Vec<FailureView> = rows
        .iter()
        .filter(|r| r.status() != Status::Ok)
        .map(|r| FailureView { run_id: r.run_id(), status: r.status().as_str(), error: r.error() })
        .collect();
    let report_failures: Vec<ReportFailureView> = meta
        .routes
        .iter()
        .filter(|r| !r.report_error.is_empty())
        .map(|r| ReportFailureView { route: &r.id, error: &r.report_error })
        .collect();
    let row_views: Vec<RowView> = rows
        .iter()
        .map(|r| RowView {
            run: r.run,
            route: r.route(),
            report: r.report(),
            profile: if r.profile().is_empty() { "-" } else { r.profile() },
            seed: r.seed.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            scenario: r.scenario(),
            vehicle: r.vehicle(),
            mode: r.mode(),
            status: r.status().as_str(),
            grid: r.grid(),
            cells: vec![
                cell(r.value(DISTANCE_KM), 2),
                cell(r.value(KWH_PER_100KM), 2),
                cell(r.value(L_PER_100KM), 2),
                cell(r.value(CO2_SELECTED_KG), 3),
                cell(co2_g_per_km(r), 1),
                cell(r.value(SOC_END_PCT), 1),
            ],
        })
        .collect();
    let baseline_view = baseline.map(|b| BaselineView {
        baseline: &b.baseline,
        threshold_pct: b.threshold_pct,
        compared: b.compared,
        added: b.added,
        removed: b.removed,
        changes: b
            .changes
            .iter()
            .map(|c| ChangeView {
                run_id: &c.run_id,
                report: &c.report,
                metric: c.metric,
                before: format!("{:.3}", c.before),
                after: format!("{:.3}", c.after),
                change: if c.change_pct.is_finite() { format!("{:+.2}", c.change_pct) } else { "from 0".into() },
                before_v: format!("{}", c.before),
                after_v: format!("{}", c.after),
                change_v: if c.change_pct.is_finite() { format!("{}", c.change_pct) } else { "1e308".into() },
            })
            .collect(),
    });
    let ok = rows.iter().filter(|r| r.status() == Status::Ok).count();
    let env = crate::report::html::environment().map_err(|err| Error::Model(format!("index template: {err:#}")))?;
    let template = env.get_template(TEMPLATE_NAME).map_err(|err| Error::Model(format!("index template: {err}")))?;
    template
        .render(minijinja::context! {
            manifest => &meta.manifest,
            manifest_sha256 => &meta.manifest_sha256,
            tool_version => &meta.tool_version,
            shard => meta.shard.map(|[i, n]| format!("{i}/{n}")),
            runs => rows.len(),
            ok => ok,
            not_ok => rows.len() - ok,
            reused => reused,
            routes => &routes,
            failures => failures,
            report_failures => report_failures,
            baseline => baseline_view,
            skipped => &meta.skipped,
            consumption => consumption,
            co2 => co2,
            rows => row_views,
        })
        .map_err(|err| Error::Model(format!("index.html: {err}")))
}
