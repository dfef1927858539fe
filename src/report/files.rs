//! The machine-readable files beside the page: `results.csv`, `results.parquet`, `run.json`.

use serde::Serialize;

use super::tables::{route_of, run_id};
use super::{DriveRuns, ReportInput, SourceFile};
use crate::cycle::KeyData;
use crate::model::{Mode, RunResult};
use crate::scenario::{Grid, Scenario};
use crate::vehicle::Vehicle;

/// `results.csv` and `results.parquet`: one row per drive x vehicle x mode (and model), in
/// the one results schema the portfolio writes too ([`crate::results`],
/// docs/results-schema.md): `route` is the input as given, with its path and SHA-256,
/// `report` this folder's page, control error in %.
pub(super) fn results_frame(input: &ReportInput) -> anyhow::Result<(Vec<u8>, Vec<u8>)> {
    use crate::results::{self, Row};
    let mut records: Vec<(&DriveRuns, &RunResult, &str)> = Vec::new();
    for drive in &input.drives {
        for run in &drive.runs {
            records.push((drive, &run.result, ""));
        }
    }
    if let Some(cmp) = &input.ltm
        && let Some(drive) = input.drives.iter().find(|d| d.column == cmp.drive)
    {
        records.push((drive, &cmp.ltm.result, ""));
        if let Some(with_aux) = &cmp.ltm_with_aux {
            records.push((drive, with_aux, "auxiliary loads"));
        }
    }
    let (route, path, sha) = route_of(input);
    let rows: Vec<Row> = records
        .iter()
        .enumerate()
        .map(|(k, (drive, r, variant))| {
            let profile = drive.profile.as_deref().unwrap_or("");
            let seed = if drive.profile.is_some() { input.seed } else { None };
            let run_id = run_id(input, drive, r, variant);
            let mut row =
                Row::new(k as u32, run_id, route, sha, profile, seed, &r.scenario, &r.vehicle, r.mode.as_str(), "")
                    .with_source_path(path)
                    .on_drive(&drive.column)
                    .with_speed_source(drive.speed_source.as_str())
                    .with_result(r);
            row.set_report("index.html");
            row
        })
        .collect();
    let mut frame = results::to_frame(&rows)?;
    Ok((results::csv_bytes(&mut frame)?, results::parquet_bytes(&mut frame)?))
}

#[derive(Serialize)]
struct RunJsonDrive<'a> {
    label: &'a str,
    column: &'a str,
    profile: Option<&'a str>,
    cycle: &'a str,
    cycle_source: &'a str,
    key_data: KeyData,
}

#[derive(Serialize)]
struct RunJson<'a> {
    tool: &'static str,
    version: &'static str,
    generated_at: &'a str,
    command_line: &'a str,
    title: &'a str,
    input: Option<&'a SourceFile>,
    profile: &'a str,
    seed: Option<u64>,
    step_s: f64,
    grid: Grid,
    /// The selected grid's factor, source and year, and the charging efficiency used with it.
    grid_factor: crate::grid_factors::GridFactor,
    charging_efficiency: f64,
    scenario: &'a Scenario,
    vehicles: &'a [Vehicle],
    modes: Vec<(String, Vec<Mode>)>,
    drives: Vec<RunJsonDrive<'a>>,
    choices: &'a [String],
    results: Vec<&'a RunResult>,
    /// Where each result's energy goes (same order as `results`; parts sum to `total_kwh`).
    energy_flows: Vec<crate::results::EnergyFlow>,
    /// The verdict, machine-readable: per criterion the winning run id, the runs compared and
    /// the runs left out with their reason (issue 29).
    verdict: Option<super::verdict::VerdictRecord>,
}

/// `run.json`: the inputs needed to reproduce the run (full vehicle and scenario parameters,
/// profile, seed, step, input hash) and the results.
pub(super) fn run_json(input: &ReportInput) -> anyhow::Result<Vec<u8>> {
    let modes = input
        .vehicles
        .iter()
        .map(|v| {
            let mut modes: Vec<Mode> = Vec::new();
            for run in input.drives.iter().flat_map(|d| &d.runs) {
                if run.result.vehicle == v.name && !modes.contains(&run.result.mode) {
                    modes.push(run.result.mode);
                }
            }
            (v.name.clone(), modes)
        })
        .collect();
    let mut results: Vec<&RunResult> = input.drives.iter().flat_map(|d| d.runs.iter().map(|r| &r.result)).collect();
    if let Some(cmp) = &input.ltm {
        results.push(&cmp.ltm.result);
        results.extend(cmp.ltm_with_aux.as_ref());
    }
    let doc = RunJson {
        tool: "routes2report",
        version: env!("CARGO_PKG_VERSION"),
        generated_at: &input.generated_at,
        command_line: &input.command_line,
        title: &input.title,
        input: input.source.as_ref(),
        profile: &input.profile_arg,
        seed: input.seed,
        step_s: input.step_s,
        grid: input.scenario.grid,
        grid_factor: input.scenario.grid.factor(),
        charging_efficiency: input.scenario.charging_efficiency,
        scenario: &input.scenario,
        vehicles: &input.vehicles,
        modes,
        drives: input
            .drives
            .iter()
            .map(|d| RunJsonDrive {
                label: &d.label,
                column: &d.column,
                profile: d.profile.as_deref(),
                cycle: &d.cycle.name,
                cycle_source: &d.cycle.source,
                key_data: d.cycle.key_data(),
            })
            .collect(),
        choices: &input.choices,
        energy_flows: results.iter().map(|r| crate::results::EnergyFlow::of(r)).collect(),
        results,
        verdict: super::verdict::verdict(input, input.prices).map(|v| v.record),
    };
    let mut bytes = serde_json::to_vec_pretty(&doc)?;
    bytes.push(b'\n');
    Ok(bytes)
}
