//! The one call from the portfolio to the per-route report (`src/report/`).
//!
//! The portfolio hands over everything it ran for one route: the route as read once per seed
//! (`drive::load`: drives per profile, route view, provenance), and each
//! computed run with its result and per-step trace. The report module draws and writes the
//! pages; traces are moved in and dropped when this call returns.
//!
//! A report shows one scenario and one seed (its drives are the route's profiles), so a route
//! gets one page per scenario x seed: `routes/<route>/index.html` when there is one, else
//! `routes/<route>/<nn>-<scenario>[-seed-<n>]/index.html`.

use std::path::Path;

use super::results::Row;
use crate::drive::LoadedInput;
use crate::error::Error;
use crate::job::{Plan as ReportPlan, choices, command_line};
use crate::model::{Mode, RunResult, Trace};
use crate::report::{self, ReportInput, Run};
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

/// Whether the report needs per-step traces (the runs are then done with `keep_trace`).
pub const NEEDS_TRACES: bool = true;

/// Version of the report's inputs contract; part of the report's cache key.
pub const REPORT_VERSION: &str = "route-report-1";

/// One run that produced a result.
pub struct ComputedRun {
    /// Index into the route's rows.
    pub row: usize,
    /// (scenario index, seed): the page the run belongs to.
    pub group: (usize, Option<u64>),
    /// Index into the route's drives (the profile).
    pub drive: usize,
    pub vehicle: Vehicle,
    /// Index of the vehicle in the manifest (runs of one vehicle share it).
    pub vehicle_index: usize,
    pub scenario: Scenario,
    pub result: RunResult,
    pub trace: Option<Trace>,
}

/// Everything the portfolio ran for one route.
pub struct RouteReportInput<'a> {
    /// All rows of the route, failed ones included, in plan order.
    pub rows: &'a [Row],
    /// The route as read for each seed.
    pub loaded: Vec<(Option<u64>, &'a LoadedInput)>,
    pub runs: Vec<ComputedRun>,
    pub scenario_names: Vec<&'a str>,
    /// The manifest's profile arguments (GPX routes).
    pub profiles: &'a [String],
    pub step_s: f64,
}

fn now_rfc3339() -> String {
    let now = time::OffsetDateTime::now_utc();
    let now = now.replace_nanosecond(0).unwrap_or(now);
    now.format(&time::format_description::well_known::Rfc3339).unwrap_or_else(|_| now.unix_timestamp().to_string())
}

/// Renders the route's report pages under `dir`. Returns, for each of `input.rows`, the page
/// that shows it, relative to `dir` (empty when none does, e.g. a failed run).
pub fn render(input: RouteReportInput<'_>, dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut groups: Vec<(usize, Option<u64>)> = Vec::new();
    for run in &input.runs {
        if !groups.contains(&run.group) {
            groups.push(run.group);
        }
    }
    let mut pages = vec![String::new(); input.rows.len()];
    let mut runs: Vec<Option<ComputedRun>> = input.runs.into_iter().map(Some).collect();
    for (g, group) in groups.iter().enumerate() {
        let (scenario_idx, seed) = *group;
        let Some((_, loaded)) = input.loaded.iter().find(|(s, _)| *s == seed) else {
            return Err(Error::Model(format!("route read with seed {seed:?} missing (a bug)")).into());
        };
        let members: Vec<ComputedRun> = runs
            .iter_mut()
            .filter(|r| r.as_ref().is_some_and(|r| r.group == *group))
            .filter_map(Option::take)
            .collect();
        let (folder_parent, name, page_prefix) = if groups.len() == 1 {
            let parent = dir.parent().unwrap_or(Path::new("."));
            let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            (parent.to_path_buf(), name, String::new())
        } else {
            let label = match seed {
                Some(seed) => format!("{}-seed-{seed}", input.scenario_names[scenario_idx]),
                None => input.scenario_names[scenario_idx].to_string(),
            };
            let name = report::write::sanitize_name(&format!("{:02}-{label}", g + 1));
            (dir.to_path_buf(), name.clone(), format!("{name}/"))
        };
        let scenario = members[0].scenario.clone();
        let mut vehicles: Vec<(usize, Vehicle, Vec<Mode>)> = Vec::new();
        let mut warnings = loaded.warnings.clone();
        for run in &members {
            match vehicles.iter_mut().find(|(idx, _, _)| *idx == run.vehicle_index) {
                Some((_, _, modes)) if !modes.contains(&run.result.mode) => modes.push(run.result.mode),
                Some(_) => {}
                None => vehicles.push((run.vehicle_index, run.vehicle.clone(), vec![run.result.mode])),
            }
            if !run.result.completed {
                warnings.push(format!(
                    "{} {} on {}: battery empty after {:.2} km, the drive was cut short",
                    run.result.vehicle, run.result.mode, loaded.drives[run.drive].label, run.result.distance_km
                ));
            }
        }
        let mut drives = loaded.empty_drive_runs();
        for run in members {
            pages[run.row] = format!("{page_prefix}index.html");
            let trace = run.trace.ok_or_else(|| Error::Model("a run without its trace (a bug)".into()))?;
            drives[run.drive].runs.push(Run { result: run.result, trace });
        }
        drives.retain(|d| !d.runs.is_empty());
        let plan = ReportPlan {
            vehicles: vehicles.iter().map(|(_, v, _)| v.clone()).collect(),
            modes: vehicles.iter().map(|(_, _, m)| m.clone()).collect(),
            drive: crate::drive::DriveOptions {
                profiles: crate::drive::ProfileChoice::Named(input.profiles.to_vec()),
                seed,
                ..crate::drive::DriveOptions::default()
            },
            scenario: None,
            grid: Some(scenario.grid),
            step_s: input.step_s,
            warnings: Vec::new(),
        };
        let mut provenance = loaded.provenance.clone();
        provenance.push(("Portfolio scenario".to_string(), scenario.name.clone()));
        let title = if groups.len() == 1 {
            loaded.title.clone()
        } else {
            match seed {
                Some(seed) => format!("{} ({}, seed {seed})", loaded.title, scenario.name),
                None => format!("{} ({})", loaded.title, scenario.name),
            }
        };
        let report_input = ReportInput {
            title,
            folder_name: name.clone(),
            source: loaded.source.clone(),
            command_line: command_line(),
            generated_at: now_rfc3339(),
            route: loaded.route.clone(),
            drives,
            choices: choices(&plan, &scenario),
            scenario,
            vehicles: plan.vehicles.clone(),
            profile_arg: if loaded.route.is_some() { input.profiles.join(",") } else { String::new() },
            seed,
            step_s: input.step_s,
            notes: loaded.notes.clone(),
            warnings,
            provenance,
            documents: loaded.documents.clone(),
            ltm: None,
            grid_reason: String::new(),
        };
        let rendered = report::render(&report_input)?;
        drop(report_input);
        rendered.write(&folder_parent, &name)?;
    }
    Ok(pages)
}
