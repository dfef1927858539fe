//! The main job as a library: the validated plan (vehicles x modes, drive options, scenario,
//! grid), every run of an input's drives with traces, the LTM comparison and the report input.
//! `commands::report` is the thin command around it; `portfolio` reuses the same pieces.

use std::path::Path;

use rayon::prelude::*;

use crate::cycle::DEFAULT_STEP_S;
use crate::drive::{self, DriveOptions, LoadedInput};
use crate::error::{Error, Result};
use crate::model::{Mode, SimOptions, avm, ltm};
use crate::output::now_rfc3339;
use crate::overrides::RunOverrides;
use crate::profile::DEFAULT_SEED;
use crate::report::{self, DriveRuns, ReportInput, Run};
use crate::scenario::{Grid, Scenario};
use crate::vehicle::Vehicle;

/// Built-in vehicles in report order when `--vehicle` is not given.
pub const DEFAULT_VEHICLES: [&str; 2] = ["leaf-ze0", "x5-40e"];

/// Validated arguments shared by all inputs.
#[derive(Debug, Clone)]
pub struct Plan {
    pub vehicles: Vec<Vehicle>,
    /// Modes per vehicle, in the order of `vehicles`.
    pub modes: Vec<Vec<Mode>>,
    /// How inputs become drives (profiles, seed, columns, join distance).
    pub drive: DriveOptions,
    /// `--scenario`: the preset or file every drive runs under (default: the drive layer's rule).
    pub scenario: Option<Scenario>,
    pub grid: Option<Grid>,
    /// The run flags as given (applied to every drive's scenario; listed on the page).
    pub overrides: RunOverrides,
    /// Whether `--scenario` named a file (its grid then wins over the drive's country).
    pub scenario_file: bool,
    pub step_s: f64,
    pub warnings: Vec<String>,
}

/// What the main job is asked to run, before it is checked: vehicle and mode names, how inputs
/// become drives, and the run flags (the command line's `ReportArgs` in library terms).
#[derive(Debug, Clone, Default)]
pub struct PlanRequest {
    pub vehicles: Vec<String>,
    pub modes: Vec<String>,
    pub drive: DriveOptions,
    pub overrides: RunOverrides,
}

impl Plan {
    /// Resolves vehicles and modes and checks the flags (exit 2 on anything wrong); the vehicle
    /// flags of `overrides` are applied to every vehicle here, the scenario flags per input in
    /// [`scenario_for`].
    pub fn new(args: &PlanRequest) -> Result<Plan> {
        let names: Vec<String> = if args.vehicles.is_empty() {
            DEFAULT_VEHICLES.iter().map(|s| s.to_string()).collect()
        } else {
            args.vehicles.clone()
        };
        let mut vehicles = Vec::new();
        for name in &names {
            let mut vehicle = Vehicle::resolve(name)?;
            args.overrides.apply_to_vehicle(&mut vehicle)?;
            if vehicles.iter().any(|v: &Vehicle| v.name == vehicle.name) {
                return Err(Error::input(
                    "--vehicle",
                    name,
                    format!("each vehicle once ({} given twice)", vehicle.name),
                ));
            }
            vehicles.push(vehicle);
        }
        let mut requested: Vec<Mode> = Vec::new();
        for text in &args.modes {
            let mode: Mode = text.parse()?;
            if !requested.contains(&mode) {
                requested.push(mode);
            }
        }
        let mut warnings = Vec::new();
        let mut modes = Vec::new();
        for vehicle in &vehicles {
            let chosen: Vec<Mode> = if requested.is_empty() {
                use crate::vehicle::Powertrain;
                match vehicle.powertrain {
                    Some(Powertrain::Conventional) => vec![Mode::Ice],
                    Some(Powertrain::Hybrid) => vec![Mode::Hybrid, Mode::Ice],
                    Some(Powertrain::Electric) => vec![Mode::Electric],
                    _ if vehicle.has_engine() => Mode::ALL.to_vec(),
                    _ => vec![Mode::Electric],
                }
            } else {
                let ok: Vec<Mode> =
                    requested.iter().copied().filter(|&m| avm::check_mode(vehicle, m).is_ok()).collect();
                if ok.len() < requested.len() {
                    warnings.push(format!("{}: no combustion engine, runs only in electric mode", vehicle.name));
                }
                ok
            };
            modes.push(chosen);
        }
        if modes.iter().all(Vec::is_empty) {
            return Err(Error::input("--mode", args.modes.join(","), "a mode at least one of the vehicles can drive"));
        }
        let scenario = args.overrides.base_scenario()?;
        let grid = args.overrides.grid()?;
        // The scenario flags are checked once here (on the preset they would apply to), so a bad
        // `--soc0` is refused before any input is read.
        let mut check = scenario.clone().unwrap_or_else(Scenario::real_drive);
        args.overrides.apply_to_scenario(&mut check)?;
        Ok(Plan {
            vehicles,
            modes,
            drive: args.drive.clone(),
            scenario,
            grid,
            overrides: args.overrides.clone(),
            scenario_file: args.overrides.scenario.as_deref().is_some_and(|s| Path::new(s).is_file()),
            step_s: DEFAULT_STEP_S,
            warnings,
        })
    }
}

/// The scenario for a loaded input: `--scenario`, else the drive layer's rule (files are
/// real drives, named cycles test cycles); the grid of the flag, else of a scenario file,
/// else of the region, else the default; then the run flags (loads, SoC0, gains).
pub fn scenario_for(loaded: &LoadedInput, plan: &Plan) -> Result<Scenario> {
    let real = loaded.drives.iter().any(|d| drive::default_real_drive(d.cycle()));
    let mut scenario = match &plan.scenario {
        Some(s) => s.clone(),
        None if real => Scenario::real_drive(),
        None => Scenario::test_cycle(),
    };
    // A scenario file states its grid: it wins over the drive's country (a preset does not).
    let region = if plan.scenario_file { None } else { loaded.region_grid };
    let grid = plan.grid.or(region).unwrap_or(scenario.grid);
    plan.overrides.apply_to_scenario(&mut scenario)?;
    scenario.grid = grid;
    Ok(scenario)
}

/// Why the scenario's grid mix is the one used, for the page.
pub fn grid_reason(loaded: &LoadedInput, plan: &Plan) -> String {
    if plan.grid.is_some() {
        return "chosen with --grid / --grid-kg-per-kwh".to_string();
    }
    if plan.scenario_file {
        return "the grid of the --scenario file".to_string();
    }
    let start = loaded.route.as_ref().and_then(|r| Some((*r.lat_deg.first()?, *r.lon_deg.first()?)));
    match (loaded.region_grid, start) {
        // A grid the start's country does not give came from the route's sidecar (`region`).
        (Some(grid), Some((lat, lon))) if crate::route::region_of(lat, lon) != Some(grid) => {
            "the region of the route's sidecar file (`region`)".to_string()
        }
        (Some(_), Some((lat, lon))) => format!(
            "the country of the drive's start at {lat:.3}° N, {lon:.3}° E (OpenStreetMap boundaries, © OpenStreetMap contributors)"
        ),
        (Some(_), None) => "the grid the thesis uses with this cycle".to_string(),
        (None, Some((lat, lon))) => format!(
            "{}: the {} default; pass --grid-kg-per-kwh or --grid",
            match crate::grid_factors::country_code_at(lat, lon) {
                Some(code) => format!(
                    "the drive starts in {} ({lat:.3}° N, {lon:.3}° E, OpenStreetMap boundaries), which the grid table has no factor for",
                    code.to_ascii_uppercase()
                ),
                None => format!(
                    "the drive's start ({lat:.3}° N, {lon:.3}° E) lies outside every country (OpenStreetMap boundaries)"
                ),
            },
            if plan.scenario.is_some() { "scenario's" } else { "thesis's" }
        ),
        (None, None) => format!(
            "the drive has no coordinates to find its country: the {} default; pass --grid-kg-per-kwh or --grid",
            if plan.scenario.is_some() { "scenario's" } else { "thesis's" }
        ),
    }
}

/// Runs every drive x vehicle x mode (in parallel) with chart traces (recorded while the run
/// goes, bounded whatever the drive's length). The drives move out of `loaded` into the
/// returned runs first (no copy of a long drive; a synthetic profile's per-sample distance
/// and class columns are freed, only its cycle is simulated), and each drive is resampled
/// and gridded once for all its runs (its step series is held once, not once per parallel
/// run).
pub fn simulate_all(loaded: &mut LoadedInput, plan: &Plan, scenario: &Scenario) -> Result<Vec<DriveRuns>> {
    let options = SimOptions::for_charts(plan.step_s);
    let mut drives = take_drive_runs(loaded);
    let prepared: Vec<avm::PreparedDrive> = drives
        .iter()
        .map(|drive| {
            crate::model::check_cycle(&drive.cycle, options.dt_s)?;
            Ok(avm::PreparedDrive::new(&drive.cycle, options.dt_s))
        })
        .collect::<Result<_>>()?;
    let jobs: Vec<(usize, &Vehicle, Mode)> = (0..drives.len())
        .flat_map(|d| {
            plan.vehicles.iter().zip(&plan.modes).flat_map(move |(v, modes)| modes.iter().map(move |&m| (d, v, m)))
        })
        .collect();
    let results: Vec<Result<(usize, Run)>> = jobs
        .par_iter()
        .map(|&(d, vehicle, mode)| {
            let (result, trace) = avm::simulate_prepared(vehicle, scenario, mode, &prepared[d], &options)?;
            let trace =
                trace.ok_or_else(|| Error::Model("the AVM returned no trace although one was requested".into()))?;
            Ok((d, Run { result, trace }))
        })
        .collect();
    drop(prepared);
    for item in results {
        let (d, run) = item?;
        drives[d].runs.push(run);
    }
    Ok(drives)
}

/// The ambiguity choices behind a run, in words, with the values used.
pub fn choices(plan: &Plan, scenario: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    let flags = plan.overrides.flags();
    if !flags.is_empty() {
        out.push(format!(
            "Run flags: {} (initial SoC {} %, small auxiliary consumers {} W, air conditioning {} W, other big consumers {} W)",
            flags.join(" "),
            scenario.initial_soc_pct,
            scenario.small_consumers_w,
            scenario.air_conditioning_w,
            scenario.big_consumers_w
        ));
    }
    for v in &plan.vehicles {
        out.push(format!(
            "{}: battery base load P_Bat,0 = {} W (thesis section 4.1.3 says 250 W, Table 3 lists 300 W; field battery_base_load_w)",
            v.name, v.battery_base_load_w
        ));
    }
    let h = &scenario.hybrid;
    let vehicle_has_engine_limit = plan.vehicles.iter().any(|v| v.max_engine_charging_power_kw.is_some());
    out.push(format!(
        "Hybrid and plug-in engine threshold (section 3.2.4 gives the rule in words): v_th = base + gain x (SoC - SoC_ref), \
         hybrid base {} m/s (min {} m/s), plug-in minimum {} m/s raised only above the start SoC, max {} m/s, gain {} m/s per % \
         below the start SoC (hybrid), {} m/s per % above it",
        h.hybrid_base_speed_mps,
        h.hybrid_min_speed_mps,
        h.plugin_min_speed_mps,
        h.max_speed_mps,
        h.gain_mps_per_pct,
        h.lift_gain_mps_per_pct
    ));
    out.push(format!(
        "PI driver (Eq. 1): P = {}, I = {}, anti-windup {} (the thesis's block is silent on it)",
        scenario.driver.p,
        scenario.driver.i,
        if scenario.driver.anti_windup { "on" } else { "off" }
    ));
    out.push(format!(
        "ICE mode: engine idles at standstill (no start/stop) = {}; battery base load drawn in ICE mode = {}",
        scenario.ice_idles_at_standstill, scenario.battery_base_load_in_ice_mode
    ));
    out.push(match scenario.auto_hybrid_below_soc_pct {
        Some(pct) => format!("Automatic switch to hybrid below {pct} % SoC (real drives, vehicles with an engine)"),
        None => "Automatic switch to hybrid: off (standardised cycle conditions)".to_string(),
    });
    out.push(
        "AVM: braking force limited by tyre friction only; ICE-mode drive force limited by the engine power; engine off \
         while braking in the hybrid modes; the drive ends when the battery is empty and no engine takes over"
            .to_string(),
    );
    out.push(format!(
        "Hybrid and plug-in SoC (sections 3.2.4, 5.4.3): the threshold is referred to the {} SoC; the engine never \
         charges above {} % SoC{}; recuperation and engine charging limited by the EM's power and {}",
        match h.threshold_reference {
            crate::scenario::ThresholdReference::Initial => "initial",
            crate::scenario::ThresholdReference::Held => "held (start, at most the ceiling)",
        },
        h.charge_ceiling_soc_pct,
        if h.charge_only_below_hold { " and only below the held start SoC" } else { "" },
        if vehicle_has_engine_limit { "their own limits" } else { "one limit, the battery's maximum charging power" }
    ));
    out.push(format!(
        "Consumption over constant speed from the AVM's steady state on a flat road; auxiliary levels 350 W (test cycle), \
         the run's {} W and {} W (all Table 2 consumers at their top stage)",
        scenario.aux_total_w(),
        crate::scenario::FULL_AUX_W
    ));
    out.push(format!(
        "Drawing only: each run's signals recorded while it runs as the minimum and maximum of each of {} equal \
         stretches (every extreme kept, positions exact to one stretch), then decimated with \
         largest-triangle-three-buckets to at most {} points; tables use the full {} s data",
        crate::model::CHART_BUCKETS,
        report::charts::DEFAULT_MAX_POINTS,
        plan.step_s
    ));
    out
}

/// The command line as typed, quoted where needed, for the report header.
pub fn command_line() -> String {
    std::env::args()
        .enumerate()
        .map(|(idx, arg)| {
            let arg = if idx == 0 {
                Path::new(&arg).file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or(arg)
            } else {
                arg
            };
            if !arg.is_empty() && arg.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)) {
                arg
            } else {
                format!("'{}'", arg.replace('\'', r"'\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Moves the drives of `input` out into empty [`DriveRuns`] (no copy of a long drive's
/// trace); the input keeps its other fields.
pub fn take_drive_runs(input: &mut LoadedInput) -> Vec<DriveRuns> {
    std::mem::take(&mut input.drives)
        .into_iter()
        .map(|d| {
            let (speed_source, speed_note) = (d.speed_source(), d.speed_note());
            let speed_limit_kmh = match &d.trace {
                crate::drive::Trace::Synthetic(built) => built.speed_limit_kmh.clone(),
                crate::drive::Trace::Plain(_) => Vec::new(),
            };
            DriveRuns {
                label: d.label,
                column: d.column,
                profile: d.profile,
                part: d.part,
                cycle: d.trace.into_cycle(),
                runs: Vec::new(),
                speed_source,
                speed_limit_kmh,
                speed_note,
            }
        })
        .collect()
}

/// Reads one input and runs every model on it: everything the report shows, nothing written.
pub fn build_input(path: &Path, plan: &Plan, folder_name: &str) -> Result<ReportInput> {
    let mut loaded = drive::load(path, &plan.drive)?;
    let scenario = scenario_for(&loaded, plan)?;
    let grid_reason = grid_reason(&loaded, plan);
    let uses_profiles = loaded.uses_profiles();
    let profile_arg = if loaded.drives.iter().any(|d| d.profile.is_some()) {
        loaded.drives.iter().filter_map(|d| d.profile.clone()).collect::<Vec<_>>().join(",")
    } else {
        "not used (the drive has its own speed trace)".to_string()
    };
    // The runs need only the drives: the routes' per-point columns (a 2-million-point track:
    // about 100 MB) are freed first.
    drop(std::mem::take(&mut loaded.routes));
    let drives = simulate_all(&mut loaded, plan, &scenario)?;
    let mut warnings = plan.warnings.clone();
    warnings.extend(loaded.warnings.iter().cloned());
    for drive in &drives {
        for run in &drive.runs {
            if !run.result.completed {
                warnings.push(format!(
                    "{} {} on {}: {}",
                    run.result.vehicle,
                    run.result.mode,
                    drive.label,
                    run.result.shortfall_text()
                ));
            }
        }
    }
    let mut notes = loaded.notes.clone();
    notes.extend(trip_totals(&drives));
    let input = ReportInput {
        title: loaded.title.clone(),
        folder_name: folder_name.to_string(),
        source: loaded.source.clone(),
        command_line: command_line(),
        generated_at: now_rfc3339(),
        route: loaded.route.take(),
        drives,
        scenario: scenario.clone(),
        vehicles: plan
            .vehicles
            .iter()
            .zip(&plan.modes)
            .filter(|(_, modes)| !modes.is_empty())
            .map(|(v, _)| v.clone())
            .collect(),
        profile_arg,
        // The seed the profile stage used (its default when none was given); random stops
        // depend on it, fixed ones do not.
        seed: uses_profiles.then(|| plan.drive.seed.unwrap_or(DEFAULT_SEED)),
        step_s: plan.step_s,
        notes,
        warnings,
        provenance: loaded.provenance.clone(),
        choices: choices(plan, &scenario),
        documents: loaded.documents.clone(),
        ltm: None,
        seed_spread: None,
        grid_reason,
        prices: report::Prices { per_kwh: plan.overrides.price_kwh, per_l: plan.overrides.price_l },
    };
    let mut input = input;
    input.ltm = ltm_comparison(plan, &scenario, &input.drives)?;
    Ok(input)
}

/// The trip total of a file of several drives (issue 21): per profile, vehicle and mode the
/// sum over the drives of distance, driving time, energy, fuel and CO2 (each drive starts
/// with the scenario's SoC: the sums are of the drives as run). Nothing for one drive.
pub fn trip_totals(drives: &[DriveRuns]) -> Vec<String> {
    let parts = drives.iter().map(|d| d.part + 1).max().unwrap_or(1);
    if parts < 2 {
        return Vec::new();
    }
    // (profile, vehicle, mode) in first-seen order, with its sums.
    let mut totals: Vec<((String, String, Mode), [f64; 6], usize)> = Vec::new();
    for drive in drives {
        let profile = drive.profile.clone().unwrap_or_else(|| "-".into());
        for run in &drive.runs {
            let r = &run.result;
            let key = (profile.clone(), r.vehicle.clone(), r.mode);
            let at = match totals.iter().position(|(k, ..)| *k == key) {
                Some(at) => at,
                None => {
                    totals.push((key, [0.0; 6], 0));
                    totals.len() - 1
                }
            };
            let (_, sums, count) = &mut totals[at];
            for (sum, value) in sums.iter_mut().zip([
                r.distance_km,
                r.duration_s,
                r.battery_kwh,
                r.fuel_l,
                r.energy_kwh,
                r.co2_selected_kg,
            ]) {
                *sum += value;
            }
            *count += 1;
        }
    }
    totals
        .into_iter()
        .map(|((profile, vehicle, mode), [km, s, kwh, fuel, energy, co2], count)| {
            format!(
                "Trip total ({count} of {parts} drives, profile {profile}, {vehicle} {mode}): {km:.2} km in {:.2} h, \
                 battery {kwh:.2} kWh, fuel {fuel:.2} l, energy {energy:.2} kWh ({:.1} kWh/100 km), CO2 {co2:.2} kg",
                s / 3600.0,
                if km > 0.0 { energy / km * 100.0 } else { f64::NAN }
            )
        })
        .collect()
}

/// AVM vs LTM (thesis chapter 6) for the first vehicle that has LTM drivetrain data and ran
/// in electric mode, on the first drive: the LTM as the thesis has it (no auxiliary loads),
/// the LTM with the scenario's auxiliary loads (the like-for-like row), and the motor map.
pub fn ltm_comparison(plan: &Plan, scenario: &Scenario, drives: &[DriveRuns]) -> Result<Option<report::LtmComparison>> {
    let Some(drive) = drives.first() else {
        return Ok(None);
    };
    let Some((vehicle, drivetrain, avm_run)) = plan.vehicles.iter().find_map(|v| {
        let drivetrain = v.ltm.as_ref()?;
        let run = drive.runs.iter().find(|r| r.result.vehicle == v.name && r.result.mode == Mode::Electric)?;
        Some((v, drivetrain, run))
    }) else {
        return Ok(None);
    };
    let options = SimOptions::for_charts(plan.step_s);
    let mut thesis_scenario = scenario.clone();
    thesis_scenario.ltm_aux_loads = false;
    crate::model::check_cycle(&drive.cycle, options.dt_s)?;
    let prepared_drive = crate::model::avm::PreparedDrive::new(&drive.cycle, options.dt_s);
    let (result, trace) = ltm::simulate_prepared(vehicle, &thesis_scenario, &prepared_drive, &options)?;
    let trace = trace.ok_or_else(|| Error::Model("the LTM returned no trace although one was requested".into()))?;
    let mut aux_scenario = scenario.clone();
    aux_scenario.ltm_aux_loads = true;
    let (mut with_aux, _) =
        ltm::simulate_prepared(vehicle, &aux_scenario, &prepared_drive, &SimOptions { keep_trace: false, ..options })?;
    drop(prepared_drive);
    with_aux.scenario = format!("{}+ltm-aux-loads", with_aux.scenario);
    let prepared = ltm::PreparedLtm::new(vehicle, &thesis_scenario, drivetrain)?;
    let map = &prepared.motor_motoring;
    let speed_rpm = map.speed.nodes().to_vec();
    let torque_nm = map.torque.nodes().to_vec();
    let efficiency = torque_nm
        .iter()
        .enumerate()
        .map(|(j, &torque)| {
            speed_rpm
                .iter()
                .enumerate()
                .map(|(i, &rpm)| {
                    let inside =
                        torque <= drivetrain.max_torque_nm(rpm * crate::vehicle::drivetrain::RAD_PER_S_PER_RPM) + 1e-9;
                    if rpm > 0.0 && torque > 0.0 && inside {
                        ltm::efficiency_from_loss(rpm, torque, map.node(i, j))
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        })
        .collect();
    let details = result.ltm.as_ref();
    let mut notes = vec![
        "LTM row: no auxiliary loads, as the thesis's LTM; the \"LTM + auxiliary loads\" row adds the scenario's consumers \
         and battery base load for a like-for-like comparison with the AVM."
            .to_string(),
    ];
    if let Some(d) = details {
        notes.push(format!("Motor maps: {}; inverter: {}.", d.motor_maps, d.inverter));
    }
    Ok(Some(report::LtmComparison {
        drive: drive.column.clone(),
        avm: avm_run.clone(),
        ltm: Run { result, trace },
        ltm_with_aux: Some(with_aux),
        efficiency_map: Some(report::EfficiencyGrid { speed_rpm, torque_nm, efficiency }),
        notes,
    }))
}
