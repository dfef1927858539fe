//! `simulate`: one vehicle, one mode, one drive; a table or the JSON contract on stdout.

use std::process::ExitCode;

use crate::cli::{LtmArgs, OutputFormat, RunArgs, SimulateArgs};
use crate::cycle::Cycle;
use crate::drive::{self, DriveOptions, ProfileChoice};
use crate::error::{Error, Result};
use crate::model::{Mode, ModelKind, RunResult, SimOptions, avm, ltm};
use crate::overrides::RunOverrides;
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

/// The drive options of `--cycle` (profile, seed, columns, join distance).
pub fn drive_options(args: &RunArgs) -> Result<DriveOptions> {
    args.columns.drive_options(ProfileChoice::parse(args.profile.as_deref()), args.seed)
}

/// Resolves `--cycle` through the drive layer: drive number `--drive` (from 1) of the file,
/// its first profile.
pub fn resolve_drive(args: &RunArgs) -> Result<Cycle> {
    Ok(resolve_drive_with_region(args)?.0)
}

/// [`resolve_drive`] with the grid of the drive's country, when known.
pub fn resolve_drive_with_region(args: &RunArgs) -> Result<(Cycle, Option<crate::scenario::Grid>)> {
    if args.drive == 0 {
        return Err(Error::input("--drive", "0", "a drive number from 1"));
    }
    let options = drive_options(args)?;
    let (mut loaded, index) =
        drive::load_one(std::path::Path::new(&args.cycle), &options, args.drive - 1).map_err(|err| match err {
            // A name that is neither a file nor a cycle: say it about the flag.
            Error::Input { source_name, location, expected } if source_name == args.cycle && location.is_empty() => {
                Error::input("--cycle", &args.cycle, expected)
            }
            other => other,
        })?;
    // Moved out, not copied (a days-long drive is hundreds of MB).
    let mut cycle = loaded.drives.swap_remove(index).trace.into_cycle();
    for warning in &loaded.warnings {
        if !cycle.warnings.contains(warning) {
            cycle.warnings.push(warning.clone());
        }
    }
    Ok((cycle, loaded.region_grid))
}

/// Applies the LTM flags: map files, inverter losses, auxiliary loads. Map files given on the
/// command line need a vehicle with an `[ltm]` section.
pub fn apply_ltm_overrides(vehicle: &mut Vehicle, scenario: &mut Scenario, args: &LtmArgs) -> Result<()> {
    if args.ltm_aux {
        scenario.ltm_aux_loads = true;
    }
    let wants_drivetrain = args.no_inverter_losses
        || args.motor_map.is_some()
        || args.motor_map_generating.is_some()
        || args.inverter_map.is_some()
        || args.inverter_map_generating.is_some();
    if !wants_drivetrain {
        return Ok(());
    }
    let name = vehicle.name.clone();
    let Some(drivetrain) = vehicle.ltm.as_mut() else {
        return Err(Error::input(format!("vehicle {name}"), "ltm", "an [ltm] section for the LTM options"));
    };
    if args.no_inverter_losses {
        drivetrain.inverter_losses = false;
    }
    let maps = &mut drivetrain.maps;
    for (flag, slot) in [
        (&args.motor_map, &mut maps.motor_motoring_csv),
        (&args.motor_map_generating, &mut maps.motor_generating_csv),
        (&args.inverter_map, &mut maps.inverter_motoring_csv),
        (&args.inverter_map_generating, &mut maps.inverter_generating_csv),
    ] {
        if let Some(path) = flag {
            *slot = Some(path.clone());
        }
    }
    if maps.motor_motoring_csv.is_none() && maps.motor_generating_csv.is_some() {
        return Err(Error::input("--motor-map-generating", "", "also a --motor-map (motoring) map"));
    }
    if maps.inverter_motoring_csv.is_none() && maps.inverter_generating_csv.is_some() {
        return Err(Error::input("--inverter-map-generating", "", "also an --inverter-map (motoring) map"));
    }
    Ok(())
}

/// Runs the model `kind`.
pub fn run_model(
    kind: ModelKind,
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &Cycle,
    options: &SimOptions,
) -> Result<(RunResult, Option<crate::model::Trace>)> {
    match kind {
        ModelKind::Avm => avm::simulate(vehicle, scenario, mode, cycle, options),
        ModelKind::Ltm => ltm::simulate(vehicle, scenario, mode, cycle, options),
    }
}

/// The scenario for a drive: the flag's preset or file, else by drive kind; then the run flags
/// (the same [`RunOverrides`] the main job applies).
pub fn scenario_for(overrides: &RunOverrides, cycle: &Cycle) -> Result<Scenario> {
    let mut scenario = match overrides.base_scenario()? {
        Some(s) => s,
        None if drive::default_real_drive(cycle) => Scenario::real_drive(),
        None => Scenario::test_cycle(),
    };
    overrides.apply_to_scenario(&mut scenario)?;
    Ok(scenario)
}

/// What `simulate` and `compare` both need: the vehicle with the parameter flags applied, the
/// drive (its warnings printed) and the scenario.
pub fn prepare_run(vehicle_arg: &str, args: &RunArgs) -> anyhow::Result<(Vehicle, Cycle, Scenario)> {
    if !(args.step_s.is_finite() && args.step_s > 0.0 && args.step_s <= 1.0) {
        return Err(Error::input("--step-s", args.step_s.to_string(), "a step in (0, 1] s").into());
    }
    let overrides = args.flags.overrides()?;
    let mut vehicle = Vehicle::resolve(vehicle_arg)?;
    overrides.apply_to_vehicle(&mut vehicle)?;
    let (cycle, region) = resolve_drive_with_region(args)?;
    super::print_warnings(&cycle.warnings);
    let mut scenario = scenario_for(&overrides, &cycle)?;
    // A file without a grid flag: the drive's country (as the main job does); cycles by name
    // keep the scenario's grid.
    if !overrides.sets_grid()
        && overrides.scenario.is_none()
        && drive::default_real_drive(&cycle)
        && let Some(grid) = region
    {
        scenario.grid = grid;
    }
    apply_ltm_overrides(&mut vehicle, &mut scenario, &args.ltm)?;
    Ok((vehicle, cycle, scenario))
}

/// Runs `simulate`.
pub fn run(sim: &SimulateArgs) -> anyhow::Result<ExitCode> {
    let model: ModelKind = sim.model.parse()?;
    let mode: Mode = sim.mode.parse()?;
    let args = &sim.run;
    let (vehicle, cycle, scenario) = prepare_run(&sim.vehicle, args)?;
    let result = match &sim.trace {
        None => {
            let options = SimOptions { dt_s: args.step_s, ..SimOptions::default() };
            run_model(model, &vehicle, &scenario, mode, &cycle, &options)?.0
        }
        // The trace is written while the run goes (nothing per step is held), into a temporary
        // file that replaces `path` only when the run and the writing both succeed.
        Some(path) => crate::output::write_atomic_with(path, |file| {
            let out = std::io::BufWriter::with_capacity(1 << 16, file);
            let dt_s = args.step_s;
            let written = |err| crate::error::Error::output(path, err);
            match model {
                ModelKind::Avm => {
                    let mut writer = crate::results::trace_csv::TraceCsvWriter::new(out, false);
                    let result = avm::simulate_recorded(&vehicle, &scenario, mode, &cycle, dt_s, &mut writer)?;
                    writer.finish().map_err(written)?;
                    Ok(result)
                }
                ModelKind::Ltm => {
                    let mut writer = crate::results::trace_csv::TraceCsvWriter::new(out, true);
                    let result = ltm::simulate_recorded(&vehicle, &scenario, mode, &cycle, dt_s, &mut writer)?;
                    writer.finish().map_err(written)?;
                    Ok(result)
                }
            }
        })?,
    };
    match args.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&result)?),
        OutputFormat::Table => print!("{}", result_table(&result)),
    }
    if !result.completed {
        eprintln!("warning: {}", result.shortfall_text());
    }
    Ok(ExitCode::SUCCESS)
}

/// A readable two-column table of a result.
pub fn result_table(r: &RunResult) -> String {
    let rows: Vec<(&str, String)> = vec![
        ("model", r.model.as_str().to_string()),
        ("vehicle", crate::text::terminal(&r.vehicle).into_owned()),
        ("mode", r.mode.to_string()),
        ("cycle", crate::text::terminal(&r.cycle).into_owned()),
        ("scenario", r.scenario.clone()),
        ("completed", r.completed.to_string()),
        ("distance", format!("{:.3} km", r.distance_km)),
        ("duration", format!("{:.1} s", r.duration_s)),
        ("battery energy", format!("{:.3} kWh", r.battery_kwh)),
        ("fuel", format!("{:.3} l ({:.3} kg, {:.3} kWh)", r.fuel_l, r.fuel_kg, r.fuel_energy_kwh)),
        ("energy", format!("{:.3} kWh", r.energy_kwh)),
        ("EC rate", format!("{:.2} kWh/100 km", r.kwh_per_100km)),
        ("", format!("{:.3} km/kWh", r.km_per_kwh)),
        ("fuel rate", format!("{:.2} l/100 km", r.l_per_100km)),
        ("CO2", format!("{:.3} kg on grid {} ({:.1} g/km)", r.co2_selected_kg, r.grid, r.co2_g_per_km)),
        ("CO2 (japan)", format!("{:.3} kg", r.co2_kg.japan)),
        ("CO2 (austria)", format!("{:.3} kg", r.co2_kg.austria)),
        ("SoC", format!("{:.1} % -> {:.1} %", r.soc_start_pct, r.soc_end_pct)),
        ("control error", format!("{:.3} %", r.relative_control_error * 100.0)),
    ];
    let mut out = String::new();
    for (k, (label, value)) in rows.into_iter().enumerate() {
        // Output boundary: a number that is not defined for this run (NaN, inf) is said in words.
        let value =
            if k >= 6 && (value.contains("NaN") || value.contains("inf")) { "not defined".into() } else { value };
        out.push_str(&format!("{label:<16} {value}\n"));
    }
    if let Some(t) = r.switched_to_hybrid_at_s {
        out.push_str(&format!("{:<16} {t:.1} s\n", "hybrid from"));
    }
    if let Some(d) = &r.ltm {
        let rows = [
            ("motor maps", d.motor_maps.clone()),
            ("inverter", d.inverter.clone()),
            ("aux loads", if d.aux_loads_included { "included" } else { "none" }.to_string()),
            (
                "losses",
                format!(
                    "motor {:.3} kWh, inverter {:.3} kWh, gear {:.3} kWh",
                    d.motor_loss_kwh, d.inverter_loss_kwh, d.gear_loss_kwh
                ),
            ),
            (
                "regenerated",
                format!("{:.3} kWh (friction brakes {:.3} kWh)", d.regenerated_dc_kwh, r.energy.friction_brake_kwh),
            ),
            ("map clamps", d.map_clamps.to_string()),
        ];
        for (label, value) in rows {
            out.push_str(&format!("{label:<16} {value}\n"));
        }
    }
    out
}
