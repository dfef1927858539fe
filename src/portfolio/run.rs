//! Executes a plan: route units in parallel (rayon), each unit's runs in order, fault isolated.
//!
//! A unit is one route with all its runs. Its outcome is a list of rows (failed runs carry their
//! error) and its report. Chart traces (bounded per run) exist only inside [`run_unit`] while the route's report
//! is rendered, so memory is bounded by the number of worker threads, not by the portfolio size.

use std::io::IsTerminal;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::cache::{Cache, RouteMeta, report_key};
use super::pages::{self, CopyError};
use super::plan::{Plan, RouteUnit};
use super::route_report::{self, ComputedRun, RouteReportInput};
use crate::drive::LoadedInput;
use crate::error::Error;
use crate::model::{SimOptions, avm};
use crate::results::Row;

/// What came out of one route.
pub struct UnitOutcome {
    pub rows: Vec<Row>,
    pub route: RouteMeta,
    /// Runs taken from the previous output.
    pub reused: usize,
    /// The route's pages could not be written (disk full, read-only, permission): the whole
    /// run publishes nothing (exit 3).
    pub write_error: Option<Error>,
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
    /// Set by the first write failure: the other workers stop taking routes.
    abort: AtomicBool,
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
        let failed = outcome.rows.iter().filter(|r| r.status() != crate::results::Status::Ok).count();
        match &self.bar {
            Some(bar) => {
                bar.inc(unit.runs.len() as u64);
                bar.set_message(crate::text::terminal(&unit.route.id).into_owned());
            }
            None => eprintln!(
                "portfolio: [{done}/{}] {}: {} runs, {} reused, {} failed{}",
                self.units,
                crate::text::terminal(&unit.route.id),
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

/// What a whole run gives: rows in plan order, the routes' metadata, the counts.
pub type Executed = (Vec<Row>, Vec<RouteMeta>, RunStats);

/// Runs every unit of the plan, writing reports under `out/routes/`; rows in plan order. A
/// route whose pages cannot be written stops the run: the error (exit 3) is returned and the
/// caller publishes nothing.
pub fn execute(plan: &Plan, cache: &Cache, out: &Path, force: bool) -> crate::error::Result<Executed> {
    let ctx = Context { plan, cache, out, force, abort: AtomicBool::new(false) };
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
                    if ctx.abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let idx = next.fetch_add(1, Ordering::Relaxed);
                    let Some(unit) = plan.units.get(idx) else {
                        break;
                    };
                    let outcome = catch_unwind(AssertUnwindSafe(|| run_unit(&ctx, unit))).unwrap_or_else(|_| {
                        failed_unit(&ctx, unit, "internal error while running this route (a bug: please report it)")
                    });
                    if outcome.write_error.is_some() {
                        ctx.abort.store(true, Ordering::Relaxed);
                    }
                    progress.unit_done(unit, &outcome);
                    if let Ok(mut slot) = slots[idx].lock() {
                        *slot = Some(outcome);
                    }
                }
            });
        }
    });
    if ctx.abort.load(Ordering::Relaxed) {
        progress.finish();
        let mut done: Vec<UnitOutcome> = slots.into_iter().filter_map(|s| s.into_inner().ok().flatten()).collect();
        return Err(slots_error(&mut done).unwrap_or_else(|| Error::Model("the run stopped (a bug)".into())));
    }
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
        stats.failed += outcome.rows.iter().filter(|r| r.status() != crate::results::Status::Ok).count();
        if outcome.reused == outcome.rows.len() && !outcome.route.report.is_empty() {
            stats.reports_reused += 1;
        }
        rows.extend(outcome.rows);
        routes.push(outcome.route);
    }
    Ok((rows, routes, stats))
}

/// The first write failure of the outcomes, if any.
fn slots_error(outcomes: &mut [UnitOutcome]) -> Option<Error> {
    outcomes.iter_mut().find_map(|o| o.write_error.take())
}

/// Whether a report failure is a failed write (an [`Error::Output`] or an I/O error anywhere in
/// its chain) rather than a route the page could not be drawn for.
fn is_write_failure(err: &anyhow::Error) -> bool {
    err.chain().any(|cause| {
        matches!(cause.downcast_ref::<Error>(), Some(Error::Output { .. })) || cause.is::<std::io::Error>()
    })
}

/// The error of a page that could not be written, named by its path relative to the output
/// (`routes/<route>/index.html`; the command puts the output folder in front) with the cause
/// (`File too large`, `No space left on device`), not the temporary folder's path.
fn write_error(err: &anyhow::Error, folder: &str) -> Error {
    let mut path = Path::new("routes").join(folder);
    let mut cause = format!("{err:#}").replace('\n', " ");
    for link in err.chain() {
        if let Some(Error::Output { path: file, message }) = link.downcast_ref::<Error>() {
            path.extend(Path::new(file).file_name());
            cause = message.split("; the previous").next().unwrap_or(message).to_string();
            break;
        }
        if let Some(io) = link.downcast_ref::<std::io::Error>() {
            cause = format!("cannot write ({io})");
            break;
        }
    }
    Error::output(&path, format!("{cause}: nothing was published, the previous output is kept"))
}

/// Every run of a unit failed with `message` (a caught panic: fault isolation holds for bugs).
fn failed_unit(ctx: &Context<'_>, unit: &RouteUnit, message: &str) -> UnitOutcome {
    let rows = labels(ctx, unit, &Err(String::new())).into_iter().map(|r| r.failed(message)).collect();
    UnitOutcome { rows, route: route_meta(unit, "", "", ""), reused: 0, write_error: None }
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

/// The labelled rows of a unit (status failed until filled), with their run keys
/// ([`Plan::run_keys`]).
fn labels(ctx: &Context<'_>, unit: &RouteUnit, route_sha: &std::result::Result<String, String>) -> Vec<Row> {
    let plan = ctx.plan;
    unit.runs
        .iter()
        .zip(plan.run_keys(unit, route_sha))
        .map(|(run, key)| {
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

/// Runs (or reuses) all runs of one route and renders its report.
fn run_unit(ctx: &Context<'_>, unit: &RouteUnit) -> UnitOutcome {
    let plan = ctx.plan;
    let route_sha = route_hash(unit);
    let rows = labels(ctx, unit, &route_sha);
    let keys: Vec<&str> = rows.iter().map(|r| r.run_key()).collect();
    let reports = plan.manifest.reports;
    let rkey = if reports { report_key(route_report::REPORT_VERSION, &keys) } else { String::new() };
    let cached: Vec<Option<&Row>> =
        rows.iter().map(|r| if ctx.force { None } else { ctx.cache.row(r.run_key()) }).collect();
    if cached.iter().all(Option::is_some) && !ctx.force {
        match reuse(ctx, unit, &rows, &cached, &rkey) {
            Ok(Some(outcome)) => return outcome,
            Ok(None) => {}
            Err(err) => {
                return UnitOutcome { rows, route: route_meta(unit, "", &rkey, ""), reused: 0, write_error: Some(err) };
            }
        }
    }
    let source = RouteSource::new(plan, unit);
    let mut done = compute(ctx, unit, &source, rows, &cached, &route_sha);
    let mut route = route_meta(unit, "", &rkey, "");
    let mut write_error = None;
    // A route none of whose runs produced a result has nothing to report: its errors are on the
    // index's failure list.
    if reports && !done.computed.is_empty() {
        if let Err(err) = render_report(ctx, unit, &source, &mut done, &mut route) {
            write_error = Some(err);
        }
    }
    UnitOutcome { rows: done.rows, route, reused: done.reused, write_error }
}

/// Everything unchanged: the cached rows and a copy of the previous report, when its folder
/// still holds exactly the files it recorded (a deleted or edited page is recomputed).
/// `Ok(None)`: recompute; `Err`: the copy could not be written.
fn reuse(
    ctx: &Context<'_>,
    unit: &RouteUnit,
    rows: &[Row],
    cached: &[Option<&Row>],
    rkey: &str,
) -> crate::error::Result<Option<UnitOutcome>> {
    let reports = ctx.plan.manifest.reports;
    let mut report = String::new();
    if reports {
        let Some(meta) = ctx.cache.report(&unit.folder, rkey) else {
            return Ok(None);
        };
        let prefix = format!("routes/{}/", unit.folder);
        let mut pages: Vec<&str> = cached.iter().flatten().filter_map(|r| r.report().strip_prefix(&prefix)).collect();
        pages.extend(meta.report.strip_prefix(&prefix));
        let from = pages::route_dir(&ctx.cache.dir, &unit.folder);
        match pages::copy_verified(&from, &pages::route_dir(ctx.out, &unit.folder), &pages) {
            Ok(_) => {}
            Err(CopyError::Invalid(_)) => return Ok(None),
            Err(CopyError::Write(err)) => return Err(err),
        }
        report = meta.report.clone();
    }
    // The cached rows keep their report links (the pages were copied over above).
    let rows: Vec<Row> = rows
        .iter()
        .zip(cached)
        .map(|(labels, cached)| {
            let mut row = cached.map(|c| c.reused_as(labels)).unwrap_or_else(|| labels.clone());
            if !reports {
                row.set_report("");
            }
            row
        })
        .collect();
    let reused = rows.len();
    Ok(Some(UnitOutcome { rows, route: route_meta(unit, &report, rkey, ""), reused, write_error: None }))
}

/// The runs of a route, computed (or, without reports, partly reused).
struct Computed<'a> {
    rows: Vec<Row>,
    computed: Vec<ComputedRun<'a>>,
    first_loaded: Option<(Option<u64>, LoadedInput)>,
    reused: usize,
}

/// Computes what is needed: everything when the report must be rendered (it needs the
/// results), else only what is not cached. Seed by seed: the route is read once (GPX), each
/// seed's profiles are built, its runs done, and its drives dropped again, except the first
/// seed's (the page's route view and provenance); the page rebuilds the representative seeds'
/// drives it draws. Memory stays at one seed's drives whatever the number of seeds. Traces only
/// for charts, and in this pass only when every run is drawn (one seed).
fn compute<'a>(
    ctx: &Context<'a>,
    unit: &'a RouteUnit,
    source: &RouteSource<'a>,
    mut rows: Vec<Row>,
    cached: &[Option<&Row>],
    route_sha: &std::result::Result<String, String>,
) -> Computed<'a> {
    let plan = ctx.plan;
    let reports = plan.manifest.reports;
    let seeds: Vec<Option<u64>> = unit.runs.iter().map(|r| r.seed).collect();
    let options = if reports && route_report::trace_in_first_pass(&seeds) {
        SimOptions::for_charts(plan.manifest.step_s)
    } else {
        SimOptions { dt_s: plan.manifest.step_s, ..SimOptions::default() }
    };
    let mut done = Computed { rows: Vec::new(), computed: Vec::new(), first_loaded: None, reused: 0 };
    let mut seeds_in_order: Vec<Option<u64>> = Vec::new();
    for seed in seeds {
        if !seeds_in_order.contains(&seed) {
            seeds_in_order.push(seed);
        }
    }
    for seed in seeds_in_order {
        let mut this_seed: Option<std::result::Result<LoadedInput, String>> = None;
        for (k, run) in unit.runs.iter().enumerate().filter(|(_, r)| r.seed == seed) {
            if let (false, Some(cached)) = (reports, cached[k]) {
                rows[k] = cached.reused_as(&rows[k]);
                rows[k].set_report("");
                done.reused += 1;
                continue;
            }
            let failed = |rows: &mut Vec<Row>, err: &str| rows[k] = rows[k].clone().failed(err);
            if let Err(err) = route_sha {
                failed(&mut rows, err);
                continue;
            }
            let vehicle = match &plan.vehicles[run.vehicle].vehicle {
                Ok(v) => v,
                Err(err) => {
                    failed(&mut rows, err);
                    continue;
                }
            };
            let input = match this_seed.get_or_insert_with(|| source.load(seed)) {
                Ok(input) => &*input,
                Err(err) => {
                    failed(&mut rows, err);
                    continue;
                }
            };
            match run_one(plan, run, k, vehicle, input, &options) {
                Ok(computed) => {
                    let source = input.drives.get(computed.drive).map(|d| d.speed_source().as_str()).unwrap_or("");
                    rows[k] = rows[k].clone().with_speed_source(source).with_result(&computed.result);
                    done.computed.push(computed);
                }
                Err(err) => failed(&mut rows, &err),
            }
        }
        if done.first_loaded.is_none()
            && let Some(Ok(input)) = this_seed
        {
            done.first_loaded = Some((seed, input));
        }
    }
    done.rows = rows;
    done
}

/// One run on its drive (GPX: the run's profile on the run's drive of the file; others have
/// one drive).
fn run_one<'a>(
    plan: &Plan,
    run: &super::plan::RunSpec,
    row: usize,
    vehicle: &'a crate::vehicle::Vehicle,
    input: &LoadedInput,
    options: &SimOptions,
) -> std::result::Result<ComputedRun<'a>, String> {
    // The drive of the run's profile on the run's drive of the file (others have one drive).
    let drive = match &run.profile {
        Some(p) => input
            .drives
            .iter()
            .position(|d| d.part == run.part && d.profile.as_deref() == Some(p.to_ascii_lowercase().as_str())),
        None => Some(0),
    };
    let Some((drive, cycle)) = drive.and_then(|k| input.drives.get(k).map(|d| (k, d.cycle()))) else {
        return Err("internal error: drive missing for the profile (a bug: please report it)".to_string());
    };
    let scenario = plan.manifest.scenarios[run.scenario].resolve(cycle.kind.is_real_drive(), input.region_grid);
    let (result, trace) =
        avm::simulate(vehicle, &scenario, run.mode, cycle, options).map_err(|err| plan.portable(&err.to_string()))?;
    Ok(ComputedRun {
        row,
        scenario_index: run.scenario,
        seed: run.seed,
        drive,
        vehicle,
        vehicle_index: run.vehicle,
        scenario,
        result,
        trace,
    })
}

/// Renders the route's pages and records their hashes (`SHA256SUMS`). A page that cannot be
/// drawn is the route's report error (exit 1); a page that cannot be written is returned
/// (exit 3, nothing is published).
fn render_report(
    ctx: &Context<'_>,
    unit: &RouteUnit,
    source: &RouteSource<'_>,
    done: &mut Computed<'_>,
    route: &mut RouteMeta,
) -> crate::error::Result<()> {
    let plan = ctx.plan;
    let folder = pages::route_dir(ctx.out, &unit.folder);
    let reload = |seed: Option<u64>| source.load_again(seed);
    let input = RouteReportInput {
        rows: &done.rows,
        first: done.first_loaded.as_ref().map(|(seed, l)| (*seed, l)),
        reload: &reload,
        runs: std::mem::take(&mut done.computed),
        scenario_names: plan.manifest.scenarios.iter().map(|s| s.name.as_str()).collect(),
        profiles: &plan.manifest.profiles,
        step_s: plan.manifest.step_s,
    };
    // Traces are moved into the report and end with this call.
    match route_report::render(input, &folder) {
        Ok(page_list) => {
            for (row, page) in done.rows.iter_mut().zip(&page_list) {
                if !page.is_empty() {
                    row.set_report(&format!("routes/{}/{page}", unit.folder));
                }
            }
            route.report = done.rows.iter().map(|r| r.report()).find(|r| !r.is_empty()).unwrap_or("").to_string();
            pages::record(&folder)
        }
        Err(err) if is_write_failure(&err) => {
            let _ = std::fs::remove_dir_all(&folder);
            Err(write_error(&err, &unit.folder))
        }
        Err(err) => {
            route.report_error = format!("{err:#}").replace('\n', " ");
            let _ = std::fs::remove_dir_all(&folder);
            Ok(())
        }
    }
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

    /// The route's drives with `seed`.
    fn load(&self, seed: Option<u64>) -> std::result::Result<LoadedInput, String> {
        self.load_again(seed)
    }

    /// The same, for the page (which only reads).
    fn load_again(&self, seed: Option<u64>) -> std::result::Result<LoadedInput, String> {
        crate::drive::load(&self.unit.route.path, &self.plan.drive_options(self.unit, seed))
            .map_err(|err| self.plan.portable(&err.to_string()))
    }
}
