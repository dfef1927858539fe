//! Executes a plan: route units in parallel (rayon), each unit's runs in order, fault isolated.
//!
//! A unit is one route with all its runs. Its outcome is a list of rows (failed runs carry their
//! error) and its report. Chart traces (bounded per run) exist only inside [`run_unit`] while the route's report
//! is rendered, so memory is bounded by the number of worker threads, not by the portfolio size.

use std::io::IsTerminal;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::cache::{Cache, RouteMeta, link_tree, report_key, run_key};
use super::plan::{Plan, RouteUnit};
use super::results::Row;
use super::route_report::{self, ComputedRun, RouteReportInput};
use crate::drive::LoadedInput;
use crate::model::{SimOptions, avm};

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
        vehicle_keys: plan
            .vehicles
            .iter()
            .map(|v| v.vehicle.as_ref().map(|v| v.to_toml()).map_err(|e| e.clone()))
            .collect(),
    };
    let progress = Progress::new(plan.shard_runs(), plan.units.len());
    // One long-lived job per worker thread, each taking the next route from a shared counter.
    // Not a `par_iter` over routes: a worker that blocks inside a route (polars and the report
    // wait on their own parallel work) would steal further routes onto its stack, each holding
    // its traces, and memory would grow with the portfolio. This way at most one route per
    // worker is in flight.
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<UnitOutcome>>> = plan.units.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().max(1);
    rayon::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|_| {
                loop {
                    let idx = next.fetch_add(1, Ordering::Relaxed);
                    let Some(unit) = plan.units.get(idx) else {
                        break;
                    };
                    let outcome = catch_unwind(AssertUnwindSafe(|| run_unit(&ctx, unit))).unwrap_or_else(|_| {
                        failed_unit(&ctx, unit, "internal error while running this route (a bug: please report it)")
                    });
                    progress.unit_done(unit, &outcome);
                    if let Ok(mut slot) = slots[idx].lock() {
                        *slot = Some(outcome);
                    }
                }
            });
        }
    });
    let outcomes: Vec<UnitOutcome> = slots
        .into_iter()
        .zip(&plan.units)
        .map(|(slot, unit)| {
            slot.into_inner().ok().flatten().unwrap_or_else(|| {
                failed_unit(&ctx, unit, "internal error: the route was not run (a bug: please report it)")
            })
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

/// Every run of a unit failed with `message` (a caught panic: fault isolation holds for bugs).
fn failed_unit(ctx: &Context<'_>, unit: &RouteUnit, message: &str) -> UnitOutcome {
    let rows = labels(ctx, unit, &Err(String::new())).into_iter().map(|r| r.failed(message)).collect();
    UnitOutcome { rows, route: route_meta(unit, "", "", ""), reused: 0 }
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
                // The file name is part of the key: a cycle's name (and so its region) comes from it.
                (Ok(sha), Ok(vehicle_key)) => run_key(
                    plan.manifest.step_s,
                    &format!("{sha} {}", unit.route.id),
                    &profile_key(plan, run),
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
            // Relative to the manifest (the route's id), not as the manifest path was spelled on the
            // command line: shards started from other folders merge to identical bytes.
            .with_source_path(&unit.route.id)
            .on_drive(&if unit.drives > 1 { format!("D{}", run.part + 1) } else { String::new() })
        })
        .collect()
}

/// The profile part of a run key: the profile's key, and the drive of a multi-drive file
/// (a one-drive file's keys are what they were before files had several drives).
fn profile_key(plan: &Plan, run: &super::plan::RunSpec) -> String {
    let key = run.profile.as_deref().map(|p| plan.profile_key(p)).unwrap_or("-");
    if run.part == 0 { key.to_string() } else { format!("{key} drive {}", run.part + 1) }
}

/// Runs (or reuses) all runs of one route and renders its report.
fn run_unit(ctx: &Context<'_>, unit: &RouteUnit) -> UnitOutcome {
    let plan = ctx.plan;
    let route_sha = route_hash(unit);
    let mut rows = labels(ctx, unit, &route_sha);
    let keys: Vec<&str> = rows.iter().map(|r| r.run_key()).collect();
    let reports = plan.manifest.reports;
    let rkey = if reports { report_key(route_report::REPORT_VERSION, &keys) } else { String::new() };
    let cached: Vec<Option<&Row>> =
        rows.iter().map(|r| if ctx.force { None } else { ctx.cache.row(r.run_key()) }).collect();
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
    // results), else only what is not cached. The route is
    // read once per seed: one drive per profile (a measured drive or cycle has one).
    // Traces only for charts, and in this pass only when every run is drawn (one seed); with
    // several seeds the page draws the representative seed, traced when it is rendered.
    let seeds: Vec<Option<u64>> = unit.runs.iter().map(|r| r.seed).collect();
    let options = if reports && route_report::trace_in_first_pass(&seeds) {
        SimOptions::for_charts(plan.manifest.step_s)
    } else {
        SimOptions { dt_s: plan.manifest.step_s, ..SimOptions::default() }
    };
    // Seed by seed: the route is read once (GPX), each seed's profiles are built, its runs
    // done, and its drives dropped again, except the first seed's (the page's route view and
    // provenance); the page rebuilds the representative seeds' drives it draws. Memory stays
    // at one seed's drives whatever the number of seeds.
    let mut source = RouteSource::new(plan, unit);
    let mut first_loaded: Option<(Option<u64>, LoadedInput)> = None;
    let mut computed: Vec<ComputedRun> = Vec::new();
    let mut reused = 0usize;
    let mut seeds_in_order: Vec<Option<u64>> = Vec::new();
    for run in &unit.runs {
        if !seeds_in_order.contains(&run.seed) {
            seeds_in_order.push(run.seed);
        }
    }
    for seed in seeds_in_order {
        let mut this_seed: Option<std::result::Result<LoadedInput, String>> = None;
        for (k, run) in unit.runs.iter().enumerate().filter(|(_, r)| r.seed == seed) {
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
            let input = match this_seed.get_or_insert_with(|| source.load(seed)) {
                Ok(input) => &*input,
                Err(err) => {
                    rows[k] = rows[k].clone().failed(err);
                    continue;
                }
            };
            // The drive of the run's profile on the run's drive of the file (others have one drive).
            let drive = match &run.profile {
                Some(p) => input.drives.iter().position(|d| {
                    d.part == run.part && d.profile.as_deref() == Some(p.to_ascii_lowercase().as_str())
                }),
                None => Some(0),
            };
            let Some(cycle) = drive.and_then(|drive| input.drives.get(drive)).map(|d| d.cycle()) else {
                rows[k] =
                    rows[k].clone().failed("internal error: drive missing for the profile (a bug: please report it)");
                continue;
            };
            let scenario = plan.manifest.scenarios[run.scenario].resolve(cycle.kind.is_real_drive(), input.region_grid);
            match avm::simulate(vehicle, &scenario, run.mode, cycle, &options) {
                Ok((result, trace)) => {
                    rows[k] = rows[k].clone().with_result(&result);
                    computed.push(ComputedRun {
                        row: k,
                        scenario_index: run.scenario,
                        seed: run.seed,
                        drive: drive.unwrap_or(0),
                        vehicle,
                        vehicle_index: run.vehicle,
                        scenario,
                        result,
                        trace,
                    });
                }
                Err(err) => rows[k] = rows[k].clone().failed(&plan.portable(&err.to_string())),
            }
        }
        if first_loaded.is_none()
            && let Some(Ok(input)) = this_seed
        {
            first_loaded = Some((seed, input));
        }
    }

    let mut route = route_meta(unit, "", &rkey, "");
    // A route none of whose runs produced a result has nothing to report: its errors are on the
    // index's failure list.
    if reports && !computed.is_empty() {
        let folder = ctx.out.join("routes").join(&unit.folder);
        let reload = |seed: Option<u64>| source.load_again(seed);
        let input = RouteReportInput {
            rows: &rows,
            first: first_loaded.as_ref().map(|(seed, l)| (*seed, l)),
            reload: &reload,
            runs: computed,
            scenario_names: plan.manifest.scenarios.iter().map(|s| s.name.as_str()).collect(),
            profiles: &plan.manifest.profiles,
            step_s: plan.manifest.step_s,
        };
        // Traces are moved into the report and end with this call.
        match route_report::render(input, &folder) {
            Ok(pages) => {
                for (row, page) in rows.iter_mut().zip(&pages) {
                    if !page.is_empty() {
                        row.set_report(&format!("routes/{}/{page}", unit.folder));
                    }
                }
                route.report = rows.iter().map(|r| r.report()).find(|r| !r.is_empty()).unwrap_or("").to_string();
            }
            Err(err) => {
                route.report_error = format!("{err:#}").replace('\n', " ");
                let _ = std::fs::remove_dir_all(&folder);
            }
        }
    }
    UnitOutcome { rows, route, reused }
}

/// SHA-256 of the route file (and its sidecar): [`super::plan::route_content_hash`], which
/// reads through the bounded input reader (regular files only, at most the stated size).
fn route_hash(unit: &RouteUnit) -> std::result::Result<String, String> {
    super::plan::route_content_hash(&unit.route)
}

/// A route's drives per seed, through the drive layer: each seed's drives are built when
/// asked for and dropped again by the caller, so memory stays at one seed's drives.
struct RouteSource<'a> {
    plan: &'a Plan,
    unit: &'a RouteUnit,
}

impl<'a> RouteSource<'a> {
    fn new(plan: &'a Plan, unit: &'a RouteUnit) -> RouteSource<'a> {
        RouteSource { plan, unit }
    }

    fn drive_options(&self, seed: Option<u64>) -> crate::drive::DriveOptions {
        crate::drive::DriveOptions {
            profiles: crate::drive::ProfileChoice::Named(if self.unit.gpx {
                self.plan.manifest.profiles.clone()
            } else {
                Vec::new()
            }),
            seed,
            columns: self.unit.route.columns.clone(),
            ..crate::drive::DriveOptions::default()
        }
    }

    /// The route's drives with `seed`.
    fn load(&mut self, seed: Option<u64>) -> std::result::Result<LoadedInput, String> {
        self.load_again(seed)
    }

    /// The same, for the page (which only reads).
    fn load_again(&self, seed: Option<u64>) -> std::result::Result<LoadedInput, String> {
        crate::drive::load(&self.unit.route.path, &self.drive_options(seed))
            .map_err(|err| self.plan.portable(&err.to_string()))
    }
}
