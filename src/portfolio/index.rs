//! `index.html`: a summary that stays bounded whatever the number of runs (issue 25: 100,000
//! runs gave a 116 MB page with one row per run). Failures first (the first
//! [`LIST_LIMIT`], with the count), then the baseline changes (the largest [`LIST_LIMIT`]), the
//! rules that skipped combinations, the portfolio plots (at most [`PLOT_POINTS`] points per
//! route and series: quantiles of the runs) and one row per route x scenario x vehicle x mode
//! with the spread over profiles and seeds (sortable by a small inline script). Every run stays
//! in `results.parquet` / `results.csv`; the page says how to query them. Self-contained: no
//! network, no fonts.

use serde::Serialize;

use super::baseline::Comparison;
use super::cache::Meta;
use super::plots::{Series, palette_css, strip_chart};
use crate::error::{Error, Result};
use crate::report::charts::{Chart, LegendEntry};
use crate::results::{
    BATTERY_KWH_PER_100KM, CO2_SELECTED_KG, DISTANCE_KM, KWH_PER_100KM, L_PER_100KM, Row, SOC_END_PCT, Status,
};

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

/// Failures and baseline changes listed on the page at most (the rest: in the results files).
pub const LIST_LIMIT: usize = 200;
/// Points per route and series in the portfolio plots at most.
pub const PLOT_POINTS: usize = 21;

/// One route x scenario x vehicle x mode: the spread of its runs over profiles and seeds.
#[derive(Serialize)]
struct GroupView<'a> {
    route: &'a str,
    report: &'a str,
    scenario: &'a str,
    vehicle: &'a str,
    mode: &'a str,
    grid: &'a str,
    runs: usize,
    /// Profiles x seeds, in words ("p1, p2 x 250 seeds").
    spread_over: String,
    not_ok: usize,
    /// (sort value = median, shown text "median [p5 – p95]") for kWh/100 km, battery kWh/100 km,
    /// l/100 km, g CO2/km, SoC end.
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

/// A spread cell: (median for sorting, "median [p5 – p95]" or the single value); empty when no
/// run has the value.
fn spread_cell(values: &[f64]) -> (String, String) {
    let values: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if values.is_empty() {
        return (String::new(), String::new());
    }
    let s = crate::stats::Spread::of(&values);
    let f = crate::report::verdict::sig3;
    if values.len() == 1 || (s.p95 - s.p5).abs() < 1e-12 {
        (format!("{}", s.median), f(s.median))
    } else {
        (format!("{}", s.median), format!("{} [{} – {}]", f(s.median), f(s.p5), f(s.p95)))
    }
}

/// The groups of the summary table, in first-seen (plan) order.
fn groups<'a>(rows: &'a [Row], report_of: &dyn Fn(&str) -> &'a str) -> Vec<GroupView<'a>> {
    let mut index: std::collections::HashMap<(&str, &str, &str, &str), usize> = std::collections::HashMap::new();
    let mut members: Vec<Vec<&Row>> = Vec::new();
    for r in rows {
        let key = (r.route(), r.scenario(), r.vehicle(), r.mode());
        let k = *index.entry(key).or_insert_with(|| {
            members.push(Vec::new());
            members.len() - 1
        });
        members[k].push(r);
    }
    members
        .iter()
        .map(|m| {
            let first = m[0];
            let ok: Vec<&&Row> = m.iter().filter(|r| r.status() == Status::Ok).collect();
            let of = |idx: usize| -> Vec<f64> { ok.iter().filter_map(|r| r.value(idx)).collect() };
            let mut profiles: Vec<&str> =
                m.iter().map(|r| if r.profile().is_empty() { "-" } else { r.profile() }).collect();
            profiles.sort_unstable();
            profiles.dedup();
            let mut seeds: Vec<u64> = m.iter().filter_map(|r| r.seed).collect();
            seeds.sort_unstable();
            seeds.dedup();
            let spread_over = match seeds.len() {
                0 | 1 => profiles.join(", "),
                n => format!("{} x {n} seeds", profiles.join(", ")),
            };
            GroupView {
                route: first.route(),
                report: report_of(first.route()),
                scenario: first.scenario(),
                vehicle: first.vehicle(),
                mode: first.mode(),
                grid: first.grid(),
                runs: m.len(),
                spread_over,
                not_ok: m.len() - ok.len(),
                cells: vec![
                    spread_cell(&of(KWH_PER_100KM)),
                    spread_cell(&of(BATTERY_KWH_PER_100KM)),
                    spread_cell(&of(L_PER_100KM)),
                    spread_cell(&ok.iter().filter_map(|r| co2_g_per_km(r)).collect::<Vec<f64>>()),
                    spread_cell(&of(SOC_END_PCT)),
                ],
            }
        })
        .collect()
}

/// At most `n` values standing for `values`: evenly spaced order statistics (all when fewer).
fn quantile_points(mut values: Vec<f64>, n: usize) -> Vec<f64> {
    if values.len() <= n {
        return values;
    }
    values.sort_by(f64::total_cmp);
    (0..n).map(|k| values[k * (values.len() - 1) / (n - 1)]).collect()
}

/// One series per vehicle and mode over the routes (in first-seen order), for a value of a
/// row; at most [`PLOT_POINTS`] points per route and series (quantiles of its runs).
fn series_of(rows: &[Row], routes: &[String], value_of: impl Fn(&Row) -> Option<f64>) -> Vec<Series> {
    let all = all_points_of(rows, routes, value_of);
    all.into_iter()
        .map(|s| {
            let mut by_route: std::collections::BTreeMap<usize, Vec<f64>> = std::collections::BTreeMap::new();
            for (c, v) in s.points {
                by_route.entry(c).or_default().push(v);
            }
            let points = by_route
                .into_iter()
                .flat_map(|(c, values)| quantile_points(values, PLOT_POINTS).into_iter().map(move |v| (c, v)))
                .collect();
            Series { label: s.label, points }
        })
        .collect()
}

fn all_points_of(rows: &[Row], routes: &[String], value_of: impl Fn(&Row) -> Option<f64>) -> Vec<Series> {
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
    // Electricity and fuel on axes of their own (issue 25: one kWh axis put an engine's fuel
    // energy at 104 beside battery-electric cars at 20).
    let consumption = chart(
        "battery kWh/100 km",
        series_of(rows, &routes, |r| r.value(BATTERY_KWH_PER_100KM).filter(|v| v.abs() > 1e-9)),
    )?;
    let fuel = chart("fuel l/100 km", series_of(rows, &routes, |r| r.value(L_PER_100KM).filter(|v| *v > 1e-9)))?;
    let co2 = chart("g CO2-eq/km", series_of(rows, &routes, co2_g_per_km))?;
    let failed_runs = rows.iter().filter(|r| r.status() != Status::Ok).count();
    let failures: Vec<FailureView> = rows
        .iter()
        .filter(|r| r.status() != Status::Ok)
        .take(LIST_LIMIT)
        .map(|r| FailureView { run_id: r.run_id(), status: r.status().as_str(), error: r.error() })
        .collect();
    let report_failures: Vec<ReportFailureView> = meta
        .routes
        .iter()
        .filter(|r| !r.report_error.is_empty())
        .map(|r| ReportFailureView { route: &r.id, error: &r.report_error })
        .collect();
    let first_reports: std::collections::HashMap<&str, &str> = {
        let mut map = std::collections::HashMap::new();
        for r in rows {
            if !r.report().is_empty() {
                map.entry(r.route()).or_insert(r.report());
            }
        }
        map
    };
    let group_views = groups(rows, &|route| first_reports.get(route).copied().unwrap_or(""));
    let baseline_view = baseline.map(|b| BaselineView {
        baseline: &b.baseline,
        threshold_pct: b.threshold_pct,
        compared: b.compared,
        added: b.added,
        removed: b.removed,
        changes: {
            let mut largest: Vec<&super::baseline::Change> = b.changes.iter().collect();
            largest.sort_by(|x, y| y.change_pct.abs().total_cmp(&x.change_pct.abs()));
            largest.truncate(LIST_LIMIT);
            largest
        }
        .into_iter()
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
            failed_runs => failed_runs,
            list_limit => LIST_LIMIT,
            changes_total => baseline.map(|b| b.changes.len()).unwrap_or(0),
            report_failures => report_failures,
            baseline => baseline_view,
            skipped => &meta.skipped,
            consumption => consumption,
            fuel => fuel,
            co2 => co2,
            groups => group_views,
        })
        .map_err(|err| Error::Model(format!("index.html: {err}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mode, ModelKind, RunResult};
    use crate::portfolio::cache::RouteMeta;

    /// Issue 25: 100,000 runs (20 routes x 4 profiles x 250 seeds x 5 vehicle/modes) gave a
    /// 116 MB page; the summary stays bounded by the groups, not the runs.
    #[test]
    fn index_of_100000_runs_stays_small() {
        let scenario = crate::scenario::Scenario::real_drive();
        let leaf = crate::vehicle::Vehicle::resolve("leaf-ze0").unwrap();
        let x5 = crate::vehicle::Vehicle::resolve("x5-40e").unwrap();
        let options: Vec<(&crate::vehicle::Vehicle, Mode)> = vec![
            (&leaf, Mode::Electric),
            (&x5, Mode::Ice),
            (&x5, Mode::Electric),
            (&x5, Mode::Hybrid),
            (&x5, Mode::Plugin),
        ];
        let mut rows = Vec::new();
        let mut routes = Vec::new();
        let size_of = |n_seeds: u64, rows: &mut Vec<Row>, routes: &mut Vec<RouteMeta>| -> (usize, usize) {
            rows.clear();
            routes.clear();
            for route in 0..20 {
                let id = format!("routes/r{route:02}.gpx");
                routes.push(RouteMeta {
                    id: id.clone(),
                    folder: format!("r{route:02}"),
                    report: format!("routes/r{route:02}/index.html"),
                    report_key: String::new(),
                    report_error: String::new(),
                });
                for profile in ["p1-random", "p2-random", "p3-random", "p4-random"] {
                    for seed in 0..n_seeds {
                        for (v, mode) in &options {
                            let k = rows.len() as u32;
                            let wobble = 1.0 + (seed as f64 * 0.37).sin() * 0.05;
                            let r = RunResult::from_totals(
                                ModelKind::Avm,
                                v,
                                *mode,
                                "c",
                                &scenario,
                                10_000.0,
                                900.0,
                                6.0e6 * wobble,
                                if *mode == Mode::Electric { 0.0 } else { 0.5 * wobble },
                            );
                            let row = Row::new(
                                k,
                                format!("{id} | {profile} | {seed} | real-drive | {} | {}", v.name, mode.as_str()),
                                &id,
                                "abc",
                                profile,
                                Some(seed),
                                "real-drive",
                                &v.name,
                                mode.as_str(),
                                "key",
                            );
                            let mut row = if k % 997 == 0 { row.failed("made up") } else { row.with_result(&r) };
                            row.set_report(&format!("routes/r{route:02}/index.html"));
                            rows.push(row);
                        }
                    }
                }
            }
            let meta = Meta {
                tool_version: "test".into(),
                manifest: "portfolio.toml".into(),
                manifest_sha256: "0".into(),
                shard: None,
                total_runs: rows.len(),
                skipped: Vec::new(),
                change_threshold_pct: 1.0,
                routes: routes.clone(),
                input_identity: String::new(),
                manifest_from_output: None,
            };
            (rows.len(), render(&meta, rows, None, None).unwrap().len())
        };
        let (small_runs, small) = size_of(50, &mut rows, &mut routes);
        let (big_runs, big) = size_of(250, &mut rows, &mut routes);
        assert_eq!(big_runs, 100_000);
        eprintln!("index.html: {small} bytes at {small_runs} runs, {big} bytes at {big_runs} runs");
        assert!(big < 1_500_000, "{big} bytes at 100,000 runs");
        // From 20,000 to 100,000 runs the page grows by less than a byte per run: failures and
        // changes are capped, the groups and the plots' points do not grow with the seeds.
        let per_run = (big as f64 - small as f64) / (big_runs - small_runs) as f64;
        assert!(per_run < 1.0, "{per_run} bytes per run");
    }
}
