//! The one call from the portfolio to the per-route report (`src/report/`).
//!
//! The portfolio hands over everything it ran for one route: the route as read once per seed
//! (`commands::report::load_input`: drives per profile, route view, provenance), and each
//! computed run with its result and per-step trace. The report module draws and writes the
//! pages; traces are moved in and dropped when this call returns.
//!
//! A report shows one scenario, so a route gets one page per scenario:
//! `routes/<route>/index.html` when there is one, else `routes/<route>/<nn>-<scenario>/index.html`.
//! With several seeds the page summarises instead of hoarding: its drives (one per profile)
//! carry the runs of the representative seed with chart traces (the seed whose results lie
//! closest to the median), and a table shows every seed's spread (median, 5th-95th
//! percentile per vehicle x mode). Only those representative runs are traced (re-run with a
//! chart recorder when the first pass ran untraced), so memory does not grow with the seeds.

use std::path::Path;

use crate::drive::LoadedInput;
use crate::error::Error;
use crate::job::{Plan as ReportPlan, choices, command_line};
use crate::model::{Mode, RunResult, SimOptions, Trace, avm};
use crate::report::{self, ReportInput, Run, SeedSpread};
use crate::results::Row;
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

/// Version of the report's inputs contract; part of the report's cache key.
pub const REPORT_VERSION: &str = "route-report-2";

/// One run that produced a result.
pub struct ComputedRun<'a> {
    /// Index into the route's rows.
    pub row: usize,
    /// Index of the scenario in the manifest: the page the run belongs to.
    pub scenario_index: usize,
    pub seed: Option<u64>,
    /// Index into the route's drives (the profile).
    pub drive: usize,
    pub vehicle: &'a Vehicle,
    /// Index of the vehicle in the manifest (runs of one vehicle share it).
    pub vehicle_index: usize,
    pub scenario: Scenario,
    pub result: RunResult,
    /// The chart trace when the first pass recorded one (single-seed routes).
    pub trace: Option<Trace>,
}

/// Whether the first pass should record chart traces: only when every run is drawn, i.e.
/// the route runs with one seed (with several, only the representative seed is traced later).
pub fn trace_in_first_pass(seeds: &[Option<u64>]) -> bool {
    seeds.windows(2).all(|w| w[0] == w[1])
}

/// Everything the portfolio ran for one route.
pub struct RouteReportInput<'a> {
    /// All rows of the route, failed ones included, in plan order.
    pub rows: &'a [Row],
    /// The route as read with the first seed (route view, provenance).
    pub first: Option<(Option<u64>, &'a LoadedInput)>,
    /// Reads the route's drives with another seed (the representative seeds the page draws).
    pub reload: &'a dyn Fn(Option<u64>) -> std::result::Result<LoadedInput, String>,
    pub runs: Vec<ComputedRun<'a>>,
    pub scenario_names: Vec<&'a str>,
    /// The manifest's profile arguments (GPX routes).
    pub profiles: &'a [String],
    pub step_s: f64,
}

use crate::output::now_rfc3339;

/// Renders the route's report pages under `dir`. Returns, for each of `input.rows`, the page
/// that shows it, relative to `dir` (empty when none does, e.g. a failed run).
pub fn render(input: RouteReportInput<'_>, dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut groups: Vec<usize> = Vec::new();
    for run in &input.runs {
        if !groups.contains(&run.scenario_index) {
            groups.push(run.scenario_index);
        }
    }
    let mut pages = vec![String::new(); input.rows.len()];
    let mut runs: Vec<Option<ComputedRun>> = input.runs.into_iter().map(Some).collect();
    for (g, &scenario_idx) in groups.iter().enumerate() {
        let members: Vec<ComputedRun> = runs
            .iter_mut()
            .filter(|r| r.as_ref().is_some_and(|r| r.scenario_index == scenario_idx))
            .filter_map(Option::take)
            .collect();
        let (folder_parent, name, page_prefix) = if groups.len() == 1 {
            let parent = dir.parent().unwrap_or(Path::new("."));
            let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            (parent.to_path_buf(), name, String::new())
        } else {
            let name = report::write::sanitize_name(&format!("{:02}-{}", g + 1, input.scenario_names[scenario_idx]));
            (dir.to_path_buf(), name.clone(), format!("{name}/"))
        };
        for run in &members {
            pages[run.row] = format!("{page_prefix}index.html");
        }
        let first = input.first.ok_or_else(|| Error::Model("route read missing (a bug)".into()))?;
        let mut report_input =
            page_input(first, input.reload, members, input.profiles, input.step_s, groups.len() == 1)?;
        report_input.folder_name = name.clone();
        let rendered = report::render(&report_input)?;
        drop(report_input);
        rendered.write(&folder_parent, &name)?;
    }
    Ok(pages)
}

/// The seed drawn per drive of a Monte Carlo page ([`SeedSpread::representative`]), each
/// drive's cycle (its stops) rebuilt from that seed for the page.
fn draw_representatives(
    first_seed: Option<u64>,
    first: &LoadedInput,
    reload: &dyn Fn(Option<u64>) -> std::result::Result<LoadedInput, String>,
    members: &[ComputedRun<'_>],
    drives: &mut [crate::report::DriveRuns],
) -> anyhow::Result<Vec<Option<u64>>> {
    let mut representative: Vec<Option<u64>> = vec![first_seed; drives.len()];
    for (d, slot) in representative.iter_mut().enumerate() {
        let candidates: Vec<(u64, &RunResult)> =
            members.iter().filter(|r| r.drive == d).map(|r| (r.seed.unwrap_or(0), &r.result)).collect();
        if let Some(seed) = SeedSpread::representative(&candidates) {
            *slot = members.iter().find(|r| r.drive == d && r.seed.unwrap_or(0) == seed).and_then(|r| r.seed);
        }
    }
    let mut other_seeds: Vec<(Option<u64>, LoadedInput)> = Vec::new();
    for (d, seed) in representative.iter().enumerate() {
        if *seed != first_seed && !other_seeds.iter().any(|(s, _)| s == seed) {
            let loaded = reload(*seed).map_err(Error::Model)?;
            other_seeds.push((*seed, loaded));
        }
        let loaded = if *seed == first_seed {
            first
        } else {
            other_seeds.iter().find(|(s, _)| s == seed).map(|(_, l)| l).unwrap_or(first)
        };
        if let Some(drive) = loaded.drives.get(d) {
            drives[d].cycle = drive.cycle().clone();
            drives[d].label = format!("{} (seed {})", drives[d].label, seed.map(|s| s.to_string()).unwrap_or_default());
        }
    }
    Ok(representative)
}

/// The page's vehicles with their modes (in run order), the warnings of runs that did not do
/// what was asked (drawn runs by name, the other seeds' counted), and every seed's results for
/// the spread (`multi_seed`).
fn vehicles_and_warnings(
    members: &[ComputedRun<'_>],
    representative: &[Option<u64>],
    drives: &[crate::report::DriveRuns],
    multi_seed: bool,
) -> (Vec<(usize, Vehicle, Vec<Mode>)>, Vec<String>, SeedSpread) {
    let mut vehicles: Vec<(usize, Vehicle, Vec<Mode>)> = Vec::new();
    let mut warnings = Vec::new();
    let mut spread = SeedSpread::default();
    let mut not_drawn_empty = 0usize;
    for run in members {
        match vehicles.iter_mut().find(|(idx, _, _)| *idx == run.vehicle_index) {
            Some((_, _, modes)) if !modes.contains(&run.result.mode) => modes.push(run.result.mode),
            Some(_) => {}
            None => vehicles.push((run.vehicle_index, run.vehicle.clone(), vec![run.result.mode])),
        }
        let drawn = representative.get(run.drive) == Some(&run.seed);
        if !run.result.completed {
            if drawn {
                warnings.push(format!(
                    "{} {} on {}: {}",
                    run.result.vehicle,
                    run.result.mode,
                    drives[run.drive].label,
                    run.result.shortfall_text()
                ));
            } else {
                not_drawn_empty += 1;
            }
        }
        if multi_seed {
            spread.runs.push((drives[run.drive].column.clone(), run.seed.unwrap_or(0), run.result.clone()));
        }
    }
    if not_drawn_empty > 0 {
        warnings.push(format!("{not_drawn_empty} runs of other seeds did not complete (see the spread over seeds)"));
    }
    (vehicles, warnings, spread)
}

/// The report input of one scenario's page: the representative seed's runs per drive (traced),
/// every seed's results as the spread.
fn page_input(
    first: (Option<u64>, &LoadedInput),
    reload: &dyn Fn(Option<u64>) -> std::result::Result<LoadedInput, String>,
    members: Vec<ComputedRun<'_>>,
    profiles: &[String],
    step_s: f64,
    only_page: bool,
) -> anyhow::Result<ReportInput> {
    let scenario = members[0].scenario.clone();
    let mut seeds: Vec<Option<u64>> = members.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let (first_seed, first) = first;
    let mut drives = crate::report::DriveRuns::empty_for(first);
    let representative = if seeds.len() > 1 {
        draw_representatives(first_seed, first, reload, &members, &mut drives)?
    } else {
        vec![first_seed; drives.len()]
    };
    let (vehicles, run_warnings, mut spread) =
        vehicles_and_warnings(&members, &representative, &drives, seeds.len() > 1);
    let mut warnings = first.warnings.clone();
    warnings.extend(run_warnings);
    for run in members {
        if representative.get(run.drive) != Some(&run.seed) {
            continue;
        }
        let trace = match run.trace {
            Some(trace) => trace,
            None => {
                let cycle = &drives[run.drive].cycle;
                let options = SimOptions::for_charts(step_s);
                let (_, trace) = avm::simulate(run.vehicle, &run.scenario, run.result.mode, cycle, &options)?;
                trace.ok_or_else(|| Error::Model("the AVM returned no trace although one was requested".into()))?
            }
        };
        drives[run.drive].runs.push(Run { result: run.result, trace });
    }
    if seeds.len() > 1 {
        spread.representatives = drives
            .iter()
            .zip(&representative)
            .filter(|(d, _)| !d.runs.is_empty())
            .filter_map(|(d, seed)| Some((d.column.clone(), (*seed)?)))
            .collect();
    }
    drives.retain(|d| !d.runs.is_empty());
    let seed = if seeds.len() == 1 { seeds[0] } else { None };
    let plan = ReportPlan {
        vehicles: vehicles.iter().map(|(_, v, _)| v.clone()).collect(),
        modes: vehicles.iter().map(|(_, _, m)| m.clone()).collect(),
        drive: crate::drive::DriveOptions {
            profiles: crate::drive::ProfileChoice::Named(profiles.to_vec()),
            seed,
            ..crate::drive::DriveOptions::default()
        },
        scenario: None,
        grid: Some(scenario.grid),
        overrides: crate::overrides::RunOverrides::default(),
        scenario_file: false,
        step_s,
        warnings: Vec::new(),
    };
    let mut provenance = first.provenance.clone();
    provenance.push(("Portfolio scenario".to_string(), scenario.name.clone()));
    let title = if only_page { first.title.clone() } else { format!("{} ({})", first.title, scenario.name) };
    Ok(ReportInput {
        title,
        folder_name: String::new(),
        source: first.source.clone(),
        command_line: command_line(),
        generated_at: now_rfc3339(),
        route: first.route.clone(),
        drives,
        choices: choices(&plan, &scenario),
        scenario,
        vehicles: plan.vehicles.clone(),
        profile_arg: if first.route.is_some() { profiles.join(",") } else { String::new() },
        seed,
        step_s,
        notes: first.notes.clone(),
        warnings,
        provenance,
        documents: first.documents.clone(),
        ltm: None,
        seed_spread: (seeds.len() > 1).then_some(spread),
        grid_reason: crate::job::grid_reason(first, &plan),
        prices: Default::default(),
    })
}
