//! The main job, `routes2report <INPUT>...`: for each input, run every vehicle x mode on each
//! speed profile with the AVM (traces kept), render the report and write
//! `<out>/<name>/index.html` with `results.csv`, `results.parquet` and `run.json` beside it,
//! then print the page's path on stdout.
//!
//! Defaults (issue 5): both built-in vehicles (Leaf first, as in thesis Table 12), all four
//! modes for a vehicle with an engine and electric for one without, Profile 1 (`--profile
//! all` runs p1..p4), the scenario by drive kind (real-drive auxiliary loads for routes and
//! measured drives, test-cycle loads for standard cycles), the grid mix from `--grid`, else the
//! drive's region (Austrian for the NEDC as in the thesis, else Japanese).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use rayon::prelude::*;

use crate::cli::ReportArgs;
use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::ingest::{self, Input, InputKind, MeasuredDrive};
use crate::model::{DEFAULT_STEP_S, Mode, SimOptions, avm, ltm};
use crate::profile::{self, DEFAULT_SEED, ProfileSpec};
use crate::report::{self, DriveRuns, ReportInput, Run, SourceFile};
use crate::route::{ClassSource, Route, RouteOptions, region_of};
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
    /// Profile presets or files to run on routes.
    pub profiles: Vec<String>,
    pub grid: Option<Grid>,
    pub seed: Option<u64>,
    pub step_s: f64,
    pub warnings: Vec<String>,
}

impl Plan {
    /// Resolves vehicles and modes and checks the flags (exit 2 on anything wrong).
    pub fn from_args(args: &ReportArgs) -> Result<Plan> {
        let names: Vec<String> = if args.vehicles.is_empty() {
            DEFAULT_VEHICLES.iter().map(|s| s.to_string()).collect()
        } else {
            args.vehicles.clone()
        };
        let mut vehicles = Vec::new();
        for name in &names {
            let vehicle = Vehicle::resolve(name)?;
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
                if vehicle.has_engine() { Mode::ALL.to_vec() } else { vec![Mode::Electric] }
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
        let profiles = if args.profile.eq_ignore_ascii_case("all") {
            ["p1", "p2", "p3", "p4"].iter().map(|s| s.to_string()).collect()
        } else {
            vec![args.profile.clone()]
        };
        let grid = args.grid.as_deref().map(str::parse).transpose()?;
        Ok(Plan { vehicles, modes, profiles, grid, seed: args.seed, step_s: DEFAULT_STEP_S, warnings })
    }
}

/// One input turned into drives, before simulation.
#[derive(Debug, Clone)]
pub struct LoadedInput {
    pub title: String,
    /// Folder name before sanitising (the file stem).
    pub stem: String,
    pub source: Option<SourceFile>,
    /// (label, column, profile, cycle) per drive.
    pub drives: Vec<(String, String, Option<String>, Cycle)>,
    pub route: Option<report::RouteView>,
    /// Grid mix of the input's region, when known.
    pub region_grid: Option<Grid>,
    pub notes: Vec<String>,
    pub provenance: Vec<(String, String)>,
    /// Inputs shown verbatim in the provenance (title, text).
    pub documents: Vec<(String, String)>,
    pub warnings: Vec<String>,
}

impl LoadedInput {
    /// One empty [`DriveRuns`] per drive, in drive order, for the runs to be filed into.
    pub fn empty_drive_runs(&self) -> Vec<DriveRuns> {
        self.drives
            .iter()
            .map(|(label, column, profile, cycle)| DriveRuns {
                label: label.clone(),
                column: column.clone(),
                profile: profile.clone(),
                cycle: cycle.clone(),
                runs: Vec::new(),
            })
            .collect()
    }
}

/// Reads one input: a GPX route (one synthetic drive per profile, thesis section 3.2.1), a
/// measured drive (CSV/XLSX with its own speed trace), or a cycle name / `time_s,speed_kmh`
/// CSV.
pub fn load_input(path: &Path, plan: &Plan) -> Result<LoadedInput> {
    match InputKind::of(path) {
        Some(InputKind::Gpx) => load_route(path, plan),
        Some(InputKind::Spreadsheet) => load_measured(path),
        Some(InputKind::Csv) if path.is_file() && !super::simulate::is_plain_cycle_csv(path)? => load_measured(path),
        _ => load_cycle(path),
    }
}

/// Table labels of a profile: "Profile 1" / "SDP1" (the thesis's synthetic drive profiles)
/// for the presets, the spec's name otherwise.
fn profile_labels(name: &str) -> (String, String) {
    let lower = name.to_ascii_lowercase();
    let (base, random) = match lower.strip_suffix("-random") {
        Some(base) => (base.to_string(), true),
        None => (lower.clone(), false),
    };
    match base.strip_prefix('p').and_then(|n| n.parse::<u8>().ok()) {
        Some(n) if random => (format!("Profile {n} (random stops)"), format!("SDP{n}r")),
        Some(n) => (format!("Profile {n}"), format!("SDP{n}")),
        None => (name.to_string(), name.to_string()),
    }
}

fn load_route(path: &Path, plan: &Plan) -> Result<LoadedInput> {
    let route = Route::load(path)?;
    route_input(&route, path, plan)
}

/// The drives of a route already read (one per profile, stops from `plan.seed`): lets a
/// portfolio read a route once and build its profiles for each seed.
pub fn route_input(route: &Route, path: &Path, plan: &Plan) -> Result<LoadedInput> {
    let source = SourceFile::read(path)?;
    let seed = plan.seed.unwrap_or(DEFAULT_SEED);
    let mut drives = Vec::new();
    let mut provenance = vec![
        ("GPX reader".to_string(), route.reader.clone()),
        (
            "Street classes".to_string(),
            match &route.class_source {
                ClassSource::Sidecar(file) => format!("sidecar {file}"),
                ClassSource::GpxType => "GPX <type> tags".to_string(),
                ClassSource::Default => {
                    format!("none given: default class {:?} everywhere", crate::route::DEFAULT_CLASS)
                }
            },
        ),
        (
            "Class lengths".to_string(),
            route.class_lengths().iter().map(|(n, m)| format!("{n} {m:.0} m")).collect::<Vec<_>>().join(", "),
        ),
        (
            "Elevation".to_string(),
            if route.has_elevation {
                let o = RouteOptions::default();
                format!(
                    "cleaned: spikes beyond {} m from the median of a ±{} m window rejected, resampled every {} m, \
                     moving average over {} m; ascent {:.1} m, descent {:.1} m",
                    o.spike_threshold_m,
                    o.spike_window_m,
                    o.grid_step_m,
                    o.smoothing_window_m,
                    route.totals.ascent_m,
                    route.totals.descent_m
                )
            } else {
                "none in the file: flat road".to_string()
            },
        ),
    ];
    let mut warnings = route.warnings.clone();
    let ranges: Vec<String> =
        route.classes.iter().map(|r| format!("{:>8.0} m - {:>8.0} m  {}", r.start_m, r.end_m, r.class)).collect();
    let mut documents = vec![("Street classes by distance".to_string(), ranges.join("\n"))];
    for arg in &plan.profiles {
        let spec = ProfileSpec::resolve(arg)?;
        if let Ok(text) = toml::to_string(&spec) {
            documents.push((format!("Profile {} (TOML)", spec.name), text));
        }
        let built = profile::build(&route, &spec, seed)?;
        let (label, column) = profile_labels(&spec.name);
        let classes: Vec<String> = spec
            .classes
            .iter()
            .map(|c| match c.stop_spacing_m {
                Some(spacing) => {
                    format!("{} {} km/h, stop every {spacing} m for {} s", c.name, c.speed_kmh, c.stop_duration_s)
                }
                None => format!("{} {} km/h, no stops", c.name, c.speed_kmh),
            })
            .collect();
        provenance.push((
            format!("Profile {column}"),
            format!(
                "{} ({}): {}; stops {:?} ({} stops, {:.0} s), {}, seed {}",
                spec.name,
                if spec.description.is_empty() { "profile" } else { spec.description.as_str() },
                classes.join("; "),
                spec.stops,
                built.stops.len(),
                built.stop_time_s(),
                spec.ramps.describe(),
                built.seed
            ),
        ));
        warnings.extend(built.cycle.warnings.iter().cloned());
        drives.push((label, column, Some(arg.to_ascii_lowercase()), built.cycle));
    }
    let view = route_view(&route);
    let mut notes = Vec::new();
    if let Some(note) = &route.note {
        notes.push(note.clone());
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(LoadedInput {
        title: if route.name.trim().is_empty() { stem.clone() } else { route.name.clone() },
        stem,
        source: Some(source),
        drives,
        route: Some(view),
        region_grid: route.region,
        notes,
        provenance,
        documents,
        warnings,
    })
}

/// The report's view of a route: track points with their street class, and the cleaned
/// height profile with its grade on the route stage's uniform grid.
pub fn route_view(route: &Route) -> report::RouteView {
    let mut class_names: Vec<String> = Vec::new();
    for range in &route.classes {
        if !class_names.contains(&range.class) {
            class_names.push(range.class.clone());
        }
    }
    let street_class = route
        .distance_m
        .iter()
        .map(|&d| {
            let range = route.classes.iter().find(|r| d >= r.start_m && d < r.end_m).or(route.classes.last());
            range.and_then(|r| class_names.iter().position(|n| *n == r.class)).unwrap_or(0)
        })
        .collect();
    report::RouteView {
        lat_deg: route.lat_deg.clone(),
        lon_deg: route.lon_deg.clone(),
        street_class,
        class_names,
        profile_distance_m: route.grade.distance_m.clone(),
        elevation_m: route.elevation_clean_m.clone(),
        grade: route.grade.grade.clone(),
        length_m: route.length_m(),
    }
}

fn load_measured(path: &Path) -> Result<LoadedInput> {
    let Input::Drive(drive) = ingest::load_input(path)? else {
        return Err(Error::input_file(path, "", "a measured drive"));
    };
    let region_grid = match (&drive.lat_deg, &drive.lon_deg) {
        (Some(lat), Some(lon)) => {
            lat.iter().zip(lon).find(|(a, b)| a.is_finite() && b.is_finite()).and_then(|(a, b)| region_of(*a, *b))
        }
        _ => None,
    };
    let drive_source = drive.source.clone();
    let drive_name = drive.name.clone();
    // The map view first (thinned), then the drive's columns move into the cycle.
    let positions = measured_positions(&drive);
    let cycle = crate::route::measured_cycle_owned(drive, &RouteOptions::default())?;
    let view = positions.map(|p| measured_view(p, &cycle));
    let source = SourceFile::read(path)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let provenance = vec![
        ("Drive source".to_string(), format!("measured drive {drive_source}")),
        ("Speed profile".to_string(), "the drive's own speed trace, resampled to the step".to_string()),
        (
            "Grade".to_string(),
            if cycle.grade.is_some() {
                "from the drive's elevation over travelled distance".into()
            } else {
                "flat (no elevation)".to_string()
            },
        ),
    ];
    Ok(LoadedInput {
        title: if drive_name.trim().is_empty() { stem.clone() } else { drive_name },
        stem,
        source: Some(source),
        warnings: cycle.warnings.clone(),
        drives: vec![("Measured drive".to_string(), "RWD".to_string(), None, cycle)],
        route: view,
        region_grid,
        notes: Vec::new(),
        provenance,
        documents: Vec::new(),
    })
}

/// The drive's positions for the map, thinned to what it draws, and its first elevation.
fn measured_positions(drive: &MeasuredDrive) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    const MAP_POINTS: usize = 20_000;
    let (lat, lon) = (drive.lat_deg.as_ref()?, drive.lon_deg.as_ref()?);
    // The map draws at most a few thousand pixels: keep every n-th position (and the last), so
    // a days-long drive's view stays small.
    let valid = lat.iter().zip(lon).filter(|(a, b)| a.is_finite() && b.is_finite()).count();
    let stride = valid.div_ceil(MAP_POINTS).max(1);
    let (mut lat_deg, mut lon_deg): (Vec<f64>, Vec<f64>) = lat
        .iter()
        .zip(lon)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .enumerate()
        .filter(|(k, _)| k % stride == 0)
        .map(|(_, (a, b))| (*a, *b))
        .unzip();
    if let Some((a, b)) = lat.iter().zip(lon).rev().find(|(a, b)| a.is_finite() && b.is_finite())
        && stride > 1
        && lat_deg.last() != Some(a)
    {
        lat_deg.push(*a);
        lon_deg.push(*b);
    }
    if lat_deg.len() < 2 {
        return None;
    }
    let h0 = drive.elevation_m.as_ref().and_then(|e| e.iter().copied().find(|h| h.is_finite())).unwrap_or(0.0);
    Some((lat_deg, lon_deg, h0))
}

/// A measured drive with coordinates drawn like a route: its positions (one class, "measured
/// drive") and the height recovered from the cleaned grade, h(s) = h0 + ∫ sin α ds, starting
/// at the first recorded elevation.
fn measured_view((lat_deg, lon_deg, h0): (Vec<f64>, Vec<f64>, f64), cycle: &Cycle) -> report::RouteView {
    let distance = cycle.key_data().distance_m;
    let (profile_distance_m, grade) = match &cycle.grade {
        Some(g) => (g.distance_m.clone(), g.grade.clone()),
        None => (vec![0.0, distance], vec![0.0, 0.0]),
    };
    let mut elevation_m = Vec::with_capacity(grade.len());
    let mut h = h0;
    for k in 0..grade.len() {
        if k > 0 {
            h += 0.5 * (grade[k] + grade[k - 1]) * (profile_distance_m[k] - profile_distance_m[k - 1]);
        }
        elevation_m.push(h);
    }
    let n = lat_deg.len();
    report::RouteView {
        lat_deg,
        lon_deg,
        street_class: vec![0; n],
        class_names: vec!["measured drive".to_string()],
        profile_distance_m,
        elevation_m,
        grade,
        length_m: distance,
    }
}

fn load_cycle(path: &Path) -> Result<LoadedInput> {
    let arg = path.to_string_lossy();
    if path.is_dir() {
        return Err(Error::input_file(
            path,
            "",
            "a file (this is a folder): a .gpx route, a measured drive (.csv, .xlsx) or a cycle",
        ));
    }
    if path.is_file() && InputKind::of(path).is_none() {
        return Err(Error::input_file(
            path,
            "",
            "a .gpx route, a measured drive (.csv, .xlsx, .xls, .ods) or a time_s,speed_kmh .csv cycle",
        ));
    }
    let cycle = Cycle::resolve(&arg).map_err(|err| match err {
        Error::Input { ref source_name, .. } if source_name == "--cycle" => Error::input_file(
            path,
            "",
            format!(
                "an existing file (a .gpx route, a measured drive .csv/.xlsx, a time_s,speed_kmh .csv) or a built-in cycle ({})",
                Cycle::built_in_names().join(", ")
            ),
        ),
        other => other,
    })?;
    let source = if path.is_file() { Some(SourceFile::read(path)?) } else { None };
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| cycle.name.clone());
    let region_grid = match cycle.name.to_ascii_lowercase().as_str() {
        "nedc" => Some(Grid::Austria),
        "jc08" => Some(Grid::Japan),
        _ => None,
    };
    let provenance = vec![
        ("Drive source".to_string(), cycle.source.clone()),
        ("Speed profile".to_string(), "the cycle's own speed trace (profiles apply to routes only)".to_string()),
    ];
    let warnings = cycle.warnings.clone();
    Ok(LoadedInput {
        title: cycle.name.clone(),
        stem,
        source,
        drives: vec![(cycle.name.to_uppercase(), cycle.name.to_uppercase(), None, cycle)],
        route: None,
        region_grid,
        notes: Vec::new(),
        provenance,
        documents: Vec::new(),
        warnings,
    })
}

/// The scenario for a loaded input: by drive kind, with the grid of the flag or the region.
pub fn scenario_for(loaded: &LoadedInput, plan: &Plan) -> Scenario {
    let real = loaded.drives.iter().any(|d| d.3.kind.is_real_drive());
    let mut scenario = if real { Scenario::real_drive() } else { Scenario::test_cycle() };
    scenario.grid = plan.grid.or(loaded.region_grid).unwrap_or(Grid::Japan);
    scenario
}

/// Runs every drive x vehicle x mode (in parallel) with traces.
/// The drives move out of `loaded` into the returned runs (no copy of a long drive).
pub fn simulate_all(loaded: &mut LoadedInput, plan: &Plan, scenario: &Scenario) -> Result<Vec<DriveRuns>> {
    let options = SimOptions::for_charts(plan.step_s);
    let jobs: Vec<(usize, &Vehicle, Mode)> = (0..loaded.drives.len())
        .flat_map(|d| {
            plan.vehicles.iter().zip(&plan.modes).flat_map(move |(v, modes)| modes.iter().map(move |&m| (d, v, m)))
        })
        .collect();
    let results: Vec<Result<(usize, Run)>> = jobs
        .par_iter()
        .map(|&(d, vehicle, mode)| {
            let (result, trace) = avm::simulate(vehicle, scenario, mode, &loaded.drives[d].3, &options)?;
            let trace =
                trace.ok_or_else(|| Error::Model("the AVM returned no trace although one was requested".into()))?;
            Ok((d, Run { result, trace }))
        })
        .collect();
    let mut drives: Vec<DriveRuns> = std::mem::take(&mut loaded.drives)
        .into_iter()
        .map(|(label, column, profile, cycle)| DriveRuns { label, column, profile, cycle, runs: Vec::new() })
        .collect();
    for item in results {
        let (d, run) = item?;
        drives[d].runs.push(run);
    }
    Ok(drives)
}

/// The ambiguity choices behind a run, in words, with the values used.
pub fn choices(plan: &Plan, scenario: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    for v in &plan.vehicles {
        out.push(format!(
            "{}: battery base load P_Bat,0 = {} W (thesis section 4.1.3 says 250 W, Table 3 lists 300 W; field battery_base_load_w)",
            v.name, v.battery_base_load_w
        ));
    }
    let h = &scenario.hybrid;
    out.push(format!(
        "Hybrid and plug-in engine threshold (section 3.2.4 gives the rule in words): v_th = base + gain x (SoC - SoC_ref), \
         hybrid base {} m/s (min {} m/s), plug-in minimum {} m/s raised only above the start SoC, max {} m/s, gain {} m/s per %",
        h.hybrid_base_speed_mps, h.hybrid_min_speed_mps, h.plugin_min_speed_mps, h.max_speed_mps, h.gain_mps_per_pct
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
         while braking in the hybrid modes; engine charging limited like recuperation; the drive ends when the battery \
         is empty and no engine takes over"
            .to_string(),
    );
    out.push(format!(
        "Consumption over constant speed from the AVM's steady state on a flat road; auxiliary levels 350 W (test cycle), \
         the run's {} W and {} W (all Table 2 consumers at their top stage)",
        scenario.aux_total_w(),
        report::steady::FULL_AUX_W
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

fn now_rfc3339() -> String {
    let now = time::OffsetDateTime::now_utc();
    let now = now.replace_nanosecond(0).unwrap_or(now);
    now.format(&time::format_description::well_known::Rfc3339).unwrap_or_else(|_| now.unix_timestamp().to_string())
}

/// Builds, renders and writes the report of one input; returns the report folder.
pub fn report_one(path: &Path, plan: &Plan, out_dir: &Path, folder_name: &str) -> anyhow::Result<PathBuf> {
    let input = build_input(path, plan, folder_name)?;
    super::print_warnings(&input.warnings);
    let rendered = report::render(&input)?;
    Ok(rendered.write(out_dir, folder_name)?)
}

/// Reads one input and runs every model on it: everything the report shows, nothing written.
pub fn build_input(path: &Path, plan: &Plan, folder_name: &str) -> Result<ReportInput> {
    let mut loaded = load_input(path, plan)?;
    let scenario = scenario_for(&loaded, plan);
    let synthetic = loaded.drives.iter().any(|d| d.2.is_some());
    let drives = simulate_all(&mut loaded, plan, &scenario)?;
    let mut warnings = plan.warnings.clone();
    warnings.extend(loaded.warnings.iter().cloned());
    for drive in &drives {
        for run in &drive.runs {
            if !run.result.completed {
                warnings.push(format!(
                    "{} {} on {}: battery empty after {:.2} km, the drive was cut short",
                    run.result.vehicle, run.result.mode, drive.label, run.result.distance_km
                ));
            }
        }
    }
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
        profile_arg: if synthetic {
            plan.profiles.join(",")
        } else {
            "not used (the drive has its own speed trace)".to_string()
        },
        // The seed the profile stage used (its default when none was given); random stops
        // depend on it, fixed ones do not.
        seed: synthetic.then(|| plan.seed.unwrap_or(DEFAULT_SEED)),
        step_s: plan.step_s,
        notes: loaded.notes.clone(),
        warnings,
        provenance: loaded.provenance.clone(),
        choices: choices(plan, &scenario),
        documents: loaded.documents.clone(),
        ltm: None,
        seed_spread: None,
    };
    let mut input = input;
    input.ltm = ltm_comparison(plan, &scenario, &input.drives)?;
    Ok(input)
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
    let (result, trace) = ltm::simulate(vehicle, &thesis_scenario, Mode::Electric, &drive.cycle, &options)?;
    let trace = trace.ok_or_else(|| Error::Model("the LTM returned no trace although one was requested".into()))?;
    let mut aux_scenario = scenario.clone();
    aux_scenario.ltm_aux_loads = true;
    let (mut with_aux, _) = ltm::simulate(
        vehicle,
        &aux_scenario,
        Mode::Electric,
        &drive.cycle,
        &SimOptions { keep_trace: false, ..options },
    )?;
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
                    let inside = torque <= drivetrain.max_torque_nm(rpm * ltm::RAD_PER_S_PER_RPM) + 1e-9;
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

/// Runs the main job over all inputs. With one input its error is returned (exit 2 for bad
/// input, 1 otherwise); with several, every failure is printed, the others are written, and
/// the exit code is the worst one.
pub fn run(args: &ReportArgs) -> anyhow::Result<ExitCode> {
    let plan = Plan::from_args(args)?;
    let mut used: HashSet<String> = HashSet::new();
    let mut worst: u8 = 0;
    for path in &args.inputs {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let base = crate::report::write::sanitize_name(&stem);
        let mut name = base.clone();
        let mut idx = 2;
        while !used.insert(name.clone()) {
            name = format!("{base}-{idx}");
            idx += 1;
        }
        match report_one(path, &plan, &args.out, &name) {
            Ok(folder) => println!("{}", folder.join("index.html").display()),
            Err(err) if args.inputs.len() == 1 => return Err(err),
            Err(err) => {
                let code = err.chain().find_map(|c| c.downcast_ref::<Error>()).map(Error::exit_code).unwrap_or(1);
                worst = worst.max(code);
                crate::cli::print_error(&err);
            }
        }
    }
    Ok(if worst == 0 { ExitCode::SUCCESS } else { ExitCode::from(worst) })
}
