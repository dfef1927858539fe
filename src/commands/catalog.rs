//! `cycles`, `vehicles`, `vehicles show NAME`, `scenario NAME`: what is built in.

use std::process::ExitCode;

use crate::cycle::Cycle;
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

/// Lists the built-in cycles with key data (thesis Tables 7-8 layout).
/// `grids`: every `--grid` code with its factor, year and source (the thesis's named factors
/// first, then the country rows).
pub fn grids() -> anyhow::Result<ExitCode> {
    use crate::grid_factors::{THESIS_AUSTRIA, THESIS_JAPAN, factors};
    println!("{:<8} {:<34} {:>10} {:>6}  basis", "code", "country", "g/kWh", "year");
    for f in [THESIS_JAPAN, THESIS_AUSTRIA].iter().chain(factors()) {
        println!(
            "{:<8} {:<34} {:>10.1} {:>6}  {}",
            f.code,
            f.country,
            f.kg_per_kwh * 1000.0,
            if f.year > 0 { f.year.to_string() } else { "-".into() },
            if f.per_grid_kwh { "per kWh from the grid (battery kWh / charging efficiency)" } else { "per battery kWh (thesis)" }
        );
    }
    println!("source of the country rows: {}", crate::grid_factors::EMBER);
    Ok(ExitCode::SUCCESS)
}

pub fn cycles() -> anyhow::Result<ExitCode> {
    println!(
        "{:<8} {:>10} {:>12} {:>14} {:>14} {:>8}  source",
        "name", "duration_s", "distance_km", "max_speed_kmh", "avg_speed_kmh", "idle_%"
    );
    let mut cycles: Vec<Cycle> = Cycle::built_in_names().iter().filter_map(|name| Cycle::built_in(name)).collect();
    // Cycles dropped into the search path, by name (a file that does not parse is reported).
    for dir in Cycle::search_path() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut paths: Vec<_> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        paths.sort();
        for path in paths {
            match Cycle::from_csv_path(&path, crate::cycle::DriveKind::StandardCycle) {
                Ok(cycle) if !cycles.iter().any(|c| c.name == cycle.name) => cycles.push(cycle),
                Ok(_) => {}
                Err(err) => eprintln!("warning: {err}"),
            }
        }
    }
    for cycle in cycles {
        let key = cycle.key_data();
        println!(
            "{:<8} {:>10.0} {:>12.3} {:>14.1} {:>14.1} {:>8.1}  {}",
            cycle.name,
            key.duration_s,
            key.distance_m / 1000.0,
            key.max_speed_kmh,
            key.avg_speed_kmh,
            key.idle_share * 100.0,
            cycle.source
        );
    }
    let dirs: Vec<String> = Cycle::search_path().iter().map(|d| d.display().to_string()).collect();
    println!();
    println!("More cycles: any time_s,speed_kmh CSV by path, or <name>.csv in: {}", dirs.join(", "));
    println!("(ROUTES2REPORT_CYCLES adds folders, separated like PATH)");
    Ok(ExitCode::SUCCESS)
}

/// Lists the built-in vehicles.
pub fn vehicles() -> anyhow::Result<ExitCode> {
    println!(
        "{:<13} {:>8} {:>9} {:>10} {:>11}  description",
        "name", "mass_kg", "motor_kw", "engine_kw", "battery_kwh"
    );
    for vehicle in Vehicle::built_ins() {
        println!(
            "{:<13} {:>8.0} {:>9.0} {:>10.0} {:>11.1}  {}",
            vehicle.name,
            vehicle.mass_kg,
            vehicle.motor_power_kw,
            vehicle.engine_power_kw,
            vehicle.battery_capacity_kwh,
            vehicle.description
        );
    }
    println!();
    println!("`routes2report vehicles show NAME > my.toml`, edit, then pass --vehicle my.toml");
    Ok(ExitCode::SUCCESS)
}

/// Prints one vehicle as editable TOML.
pub fn vehicle_show(name: &str) -> anyhow::Result<ExitCode> {
    let vehicle = Vehicle::resolve(name)?;
    match Vehicle::built_in_toml(name) {
        Some(text) => print!("{text}"),
        None => print!("{}", vehicle.to_toml()),
    }
    Ok(ExitCode::SUCCESS)
}

/// `vehicles from-coastdown`: the base vehicle with the test mass and road load converted from
/// the sheet's US units; prints or writes the SI TOML with the conversion in its header.
pub fn vehicle_from_coastdown(args: &crate::cli::FromCoastdownArgs) -> anyhow::Result<ExitCode> {
    let coast = crate::vehicle::CoastdownUs {
        test_weight_lb: args.test_weight_lb,
        a_lbf: args.a_lbf,
        b_lbf_per_mph: args.b_lbf_per_mph,
        c_lbf_per_mph2: args.c_lbf_per_mph2,
    };
    coast.validate("vehicles from-coastdown")?;
    let base = Vehicle::resolve(&args.base)?;
    let name = args.name.clone().unwrap_or_else(|| format!("{}-coastdown", base.name));
    let text = coast.vehicle_toml(&base, &name)?;
    match &args.out {
        Some(path) => {
            crate::output::write_atomic(path, text.as_bytes())?;
            println!("{}", path.display());
        }
        None => print!("{text}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints a scenario preset as editable TOML.
pub fn scenario_show(name: &str) -> anyhow::Result<ExitCode> {
    let scenario = Scenario::resolve(name)?;
    print!("{}", scenario.to_toml());
    Ok(ExitCode::SUCCESS)
}
