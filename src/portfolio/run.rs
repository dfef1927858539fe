//! Executes a plan: route units in parallel (rayon), each unit's runs in order, fault isolated.
//!
//! A unit is one route with all its runs. Its outcome is a list of rows (failed runs carry their
//! error) and its report. Per-step traces exist only inside [`run_unit`] while the route's report
//! is rendered, so memory is bounded by the number of worker threads, not by the portfolio size.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use sha2::{Digest, Sha256};

use super::cache::{Cache, RouteMeta, link_tree, report_key, run_key};
use super::manifest::hex;
use super::plan::{Plan, RouteUnit, RunSpec};
use super::results::Row;
use super::route_report::{self, RouteReportInput, RouteRun};
use crate::cycle::Cycle;
use crate::model::{RunResult, SimOptions, Trace, avm};
use crate::scenario::Scenario;

/// What came out of one route.
pub struct UnitOutcome {
    pub rows: Vec<Row>,
    pub route: RouteMeta,
    /// Runs taken from the previous output.
    pub reused: usize,
}

/// Counts of a whole run, for the log and the index.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunStats {
    pub runs: usize,
    pub reused: usize,
    pub failed: usize,
    pub reports_reused: usize,
}

/// Inputs shared by all units.
struct Context<'a> {
    plan: &'a Plan,
    cache: &'a Cache,
    /// The output folder being built.
    out: &'a Path,
    force: bool,
    scenario_keys: Vec<String>,
    /// The resolved vehicle's TOML, or its load error.
    vehicle_keys: Vec<std::result::Result<String, String>>,
}

/// Progress on stderr: a bar on a terminal, a plain line per route otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    done_units: AtomicUsize,
    units: usize,
}

impl Progress {
    fn new(runs: usize, units: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(runs as u64);
            let style = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs [{elapsed_precise}] {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        Progress { bar, done_units: AtomicUsize::new(0), units }
    }

    fn unit_done(&self, unit: &RouteUnit, outcome: &UnitOutcome) {
        let done = self.done_units.fetch_add(1, Ordering::Relaxed) + 1;
        let failed = outcome.rows.iter().filter(|r| r.status() != super::results::Status::Ok).count();
        match &self.bar {
            Some(bar) => {
                bar.inc(unit.runs.len() as u64);
                bar.set_message(unit.route.id.clone());
            }
            None => eprintln!(
                "portfolio: [{done}/{}] {}: {} runs, {} reused, {} failed{}",
                self.units,
                unit.route.id,
                unit.runs.len(),
                outcome.reused,
                failed,
                if outcome.route.report_error.is_empty() { String::new() } else { ", report failed".to_string() }
            ),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs every unit of the plan, writing reports under `out/routes/`; rows in plan order.
pub fn execute(plan: &Plan, cache: &Cache, out: &Path, force: bool) -> (Vec<Row>, Vec<RouteMeta>, RunStats) {
    let ctx = Context {
        plan,
        cache,
        out,
        force,
        scenario_keys: plan.manifest.scenarios.iter().map(|s| s.key_text()).collect(),
        vehicle_keys: plan.vehicles.iter().map(|v| v.vehicle.as_ref().map(|v| v.to_toml()).map_err(|e| e.clone())).collect(),
    };
    let progress = Progress::new(plan.shard_runs(), plan.units.len());
    let outcomes: Vec<UnitOutcome> = plan
        .units
        .par_iter()
        .map(|unit| {
            let outcome = catch_unwind(AssertUnwindSafe(|| run_unit(&ctx, unit))).unwrap_or_else(|_| {
                let rows = labels(&ctx, unit, &Err("cannot read".into()))
                    .into_iter()
                    .map(|r| r.failed("internal error while running this route (a bug: please report it)"))
                    .collect();
                UnitOutcome { rows, route: route_meta(unit, "", "", "internal error"), reused: 0 }
            });
            progress.unit_done(unit, &outcome);
            outcome
        })
        .collect();
    progress.finish();
    let mut stats = RunStats::default();
    let mut rows = Vec::with_capacity(plan.shard_runs());
    let mut routes = Vec::with_capacity(outcomes.len());
    for outcome in outcomes {
        stats.runs += outcome.rows.len();
        stats.reused += outcome.reused;
        stats.failed += outcome.rows.iter().filter(|r| r.status() != super::results::Status::Ok).count();
        if outcome.reused == outcome.rows.len() && !outcome.route.report.is_empty() {
            stats.reports_reused += 1;
        }
        rows.extend(outcome.rows);
        routes.push(outcome.route);
    }
    (rows, routes, stats)
}

fn route_meta(unit: &RouteUnit, report: &str, key: &str, error: &str) -> RouteMeta {
    RouteMeta {
        id: unit.route.id.clone(),
        folder: unit.folder.clone(),
        report: report.to_string(),
        report_key: key.to_string(),
        report_error: error.to_string(),
    }
}

/// The labelled rows of a unit (status failed until filled), with their run keys.
fn labels(ctx: &Context<'_>, unit: &RouteUnit, route_sha: &std::result::Result<String, String>) -> Vec<Row> {
    let plan = ctx.plan;
    unit.runs
        .iter()
        .map(|run| {
            let key = match (route_sha, &ctx.vehicle_keys[run.vehicle]) {
                (Ok(sha), Ok(vehicle_key)) => run_key(
                    plan.manifest.step_s,
                    sha,
                    run.profile.as_deref().map(|p| plan.profile_key(p)).unwrap_or("-"),
                    run.seed,
                    &ctx.scenario_keys[run.scenario],
                    vehicle_key,
                    run.mode,
                ),
                _ => String::new(),
            };
            Row::new(
                run.index as u32,
                plan.run_id(unit, run),
                &unit.route.id,
                route_sha.as_deref().unwrap_or(""),
                &run.profile.as_deref().map(Plan::profile_label).unwrap_or_else(|| "-".into()),
                run.seed,
                &plan.manifest.scenarios[run.scenario].name,
                &plan.vehicles[run.vehicle].label,
                run.mode.as_str(),
                &key,
            )
        })
        .collect()
}

/// One computed run, kept until the report is rendered.
struct Computed {
    row: usize,
    scenario: Scenario,
    drive: usize,
    result: RunResult,
    trace: Option<Trace>,
}

/// Runs (or reuses) all runs of one route and renders its report.
fn run_unit(ctx: &Context<'_>, unit: &RouteUnit) -> UnitOutcome {
    let plan = ctx.plan;
    let route_sha = route_hash(unit);
    let mut rows = labels(ctx, unit, &route_sha);
    let keys: Vec<&str> = rows.iter().map(|r| r.run_key()).collect();
    let reports = plan.manifest.reports;
    let rkey = if reports { report_key(route_report::REPORT_VERSION, &keys) } else { String::new() };
    let cached: Vec<Option<&Row>> = rows.iter().map(|r| if ctx.force { None } else { ctx.cache.row(r.run_key()) }).collect();
    let all_cached = cached.iter().all(Option::is_some);

    // Everything unchanged: take the rows and (hard-link) the previous report.
    if all_cached && !ctx.force {
        let previous_report = if reports {
            ctx.cache.report(&unit.folder, &rkey).filter(|meta| {
                let relative = Path::new("routes").join(&meta.folder);
                link_tree(&ctx.cache.dir.join(&relative), &ctx.out.join(&relative)).is_ok()
            })
        } else {
            None
        };
        if !reports || previous_report.is_some() {
            let report = previous_report.map(|m| m.report.clone()).unwrap_or_default();
            // The cached rows keep their report links (the pages were linked over above).
            let rows: Vec<Row> = rows
                .iter()
                .zip(&cached)
                .map(|(labels, cached)| {
                    let mut row = cached.map(|c| c.reused_as(labels)).unwrap_or_else(|| labels.clone());
                    if !reports {
                        row.set_report("");
                    }
                    row
                })
                .collect();
            let reused = rows.len();
            return UnitOutcome { rows, route: route_meta(unit, &report, &rkey, ""), reused };
        }
    }

    // Compute what is needed: everything when the report must be rendered (it needs the
    // results, and traces if it asks for them), else only what is not cached.
    let keep_trace = reports && route_report::NEEDS_TRACES;
    let options = SimOptions { dt_s: plan.manifest.step_s, keep_trace, trace_every: 1 };
    let mut drives: Vec<((Option<String>, Option<u64>), std::result::Result<Cycle, String>)> = Vec::new();
    let mut computed: Vec<Computed> = Vec::new();
    let mut reused = 0usize;
    let route_arg = unit.route.path.to_string_lossy().into_owned();
    for (k, run) in unit.runs.iter().enumerate() {
        if let (false, Some(cached)) = (reports, cached[k]) {
            rows[k] = cached.reused_as(&rows[k]);
            rows[k].set_report("");
            reused += 1;
            continue;
        }
        if let Err(err) = &route_sha {
            rows[k] = rows[k].clone().failed(err);
            continue;
        }
        let vehicle = match &plan.vehicles[run.vehicle].vehicle {
            Ok(v) => v,
            Err(err) => {
                rows[k] = rows[k].clone().failed(err);
                continue;
            }
        };
        let drive = drive_index(&mut drives, &route_arg, run);
        let cycle = match &drives[drive].1 {
            Ok(cycle) => cycle,
            Err(err) => {
                rows[k] = rows[k].clone().failed(err);
                continue;
            }
        };
        let scenario = plan.manifest.scenarios[run.scenario].resolve(cycle.kind.is_real_drive());
        match avm::simulate(vehicle, &scenario, run.mode, cycle, &options) {
            Ok((result, trace)) => {
                rows[k] = rows[k].clone().with_result(&result);
                computed.push(Computed { row: k, scenario, drive, result, trace });
            }
            Err(err) => rows[k] = rows[k].clone().failed(&err.to_string()),
        }
    }

    let mut route = route_meta(unit, "", &rkey, "");
    // A route none of whose runs produced a result has nothing to report: its errors are on the
    // index's failure list.
    if reports && !computed.is_empty() {
        let folder = ctx.out.join("routes").join(&unit.folder);
        let input = RouteReportInput {
            route_id: &unit.route.id,
            route_path: &unit.route.path,
            rows: &rows,
            runs: computed
                .iter()
                .filter_map(|c| {
                    let vehicle = plan.vehicles[unit.runs[c.row].vehicle].vehicle.as_ref().ok()?;
                    let drive = drives[c.drive].1.as_ref().ok()?;
                    Some(RouteRun {
                        row: &rows[c.row],
                        vehicle,
                        scenario: &c.scenario,
                        drive,
                        result: &c.result,
                        trace: c.trace.as_ref(),
                    })
                })
                .collect(),
        };
        let rendered = route_report::render(&input, &folder);
        drop(input);
        match rendered {
            Ok(pages) => {
                for (row, page) in rows.iter_mut().zip(&pages) {
                    if !page.is_empty() {
                        row.set_report(&format!("routes/{}/{page}", unit.folder));
                    }
                }
                route.report = rows.iter().map(|r| r.report()).find(|r| !r.is_empty()).unwrap_or("").to_string();
            }
            Err(err) => {
                route.report_error = err.to_string();
                let _ = std::fs::remove_dir_all(&folder);
            }
        }
    }
    // Traces and drives end here.
    drop(computed);
    drop(drives);
    UnitOutcome { rows, route, reused }
}

/// SHA-256 of the route file, and for a GPX route also of its street-class sidecar
/// `<stem>.toml` when there is one (the drive depends on both).
fn route_hash(unit: &RouteUnit) -> std::result::Result<String, String> {
    let bytes = std::fs::read(&unit.route.path).map_err(|err| format!("{}: cannot read file ({err})", unit.route.id))?;
    let mut hasher = Sha256::new();
    hasher.update(&bytes);
    if unit.gpx {
        let sidecar = unit.route.path.with_extension("toml");
        if let Ok(side) = std::fs::read(&sidecar) {
            hasher.update(b"\nsidecar\n");
            hasher.update(&side);
        }
    }
    Ok(hex(&hasher.finalize()))
}

/// Index of the drive of `run` in `drives`, resolving it on first use.
fn drive_index(
    drives: &mut Vec<((Option<String>, Option<u64>), std::result::Result<Cycle, String>)>,
    route_arg: &str,
    run: &RunSpec,
) -> usize {
    let wanted = (run.profile.clone(), run.seed);
    if let Some(idx) = drives.iter().position(|(key, _)| *key == wanted) {
        return idx;
    }
    let profile = run.profile.as_deref().unwrap_or("p1");
    let drive = crate::commands::simulate::resolve_drive(route_arg, profile, run.seed).map_err(|err| err.to_string());
    drives.push((wanted, drive));
    drives.len() - 1
}

/// Group rows by route id (in order), for the index.
pub fn rows_by_route(rows: &[Row]) -> HashMap<&str, Vec<&Row>> {
    let mut map: HashMap<&str, Vec<&Row>> = HashMap::new();
    for row in rows {
        map.entry(row.route()).or_default().push(row);
    }
    map
}
