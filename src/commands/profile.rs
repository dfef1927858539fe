//! `profile`: a GPX route's synthetic speed profile (or a measured drive's trace) as CSV,
//! with the key data (thesis Table 10 layout) on stdout.

use std::path::Path;
use std::process::ExitCode;

use crate::cli::ProfileArgs;
use crate::cycle::{Cycle, KeyData};
use crate::error::{Error, Result};
use crate::ingest::{self, DriveColumns, Input, SpeedUnit, TimeUnit};
use crate::profile::{self, DEFAULT_SEED, ProfileSpec, SyntheticProfile};
use crate::route::{Route, RouteOptions};

/// Measured-drive column flags -> [`DriveColumns`].
pub fn drive_columns(args: &ProfileArgs) -> Result<DriveColumns> {
    let mut columns =
        DriveColumns { time: args.time_col.clone(), speed: args.speed_col.clone(), ..DriveColumns::default() };
    if let Some(unit) = &args.time_unit {
        columns.time_unit =
            Some(TimeUnit::parse(unit).ok_or_else(|| Error::input("--time-unit", unit, "one of: s, ms, timestamp"))?);
    }
    if let Some(unit) = &args.speed_unit {
        columns.speed_unit =
            Some(SpeedUnit::parse(unit).ok_or_else(|| Error::input("--speed-unit", unit, "one of: kmh, mps, mph"))?);
    }
    Ok(columns)
}

/// Loads a GPX route with its sidecar and builds the profile `profile_arg` on it.
pub fn synthetic_profile(path: &Path, profile_arg: &str, seed: Option<u64>) -> Result<(Route, SyntheticProfile)> {
    let spec = ProfileSpec::resolve(profile_arg)?;
    let route = Route::load(path)?;
    let built = profile::build(&route, &spec, seed.unwrap_or(DEFAULT_SEED))?;
    Ok((route, built))
}

/// Key data as printed by `profile` (one `name: value` line each).
pub fn key_data_text(key: &KeyData) -> String {
    format!(
        "duration: {:.0} s\ndistance: {:.0} m\nmax speed: {:.1} km/h\naverage speed: {:.1} km/h\nidle share: {:.1} %\n",
        key.duration_s,
        key.distance_m,
        key.max_speed_kmh,
        key.avg_speed_kmh,
        key.idle_share * 100.0
    )
}

/// Runs `profile`.
pub fn run(args: &ProfileArgs) -> anyhow::Result<ExitCode> {
    match ingest::InputKind::of(&args.route) {
        Some(ingest::InputKind::Gpx) => {
            let (route, built) = synthetic_profile(&args.route, &args.profile, args.seed)?;
            super::print_warnings(&route.warnings);
            crate::output::write_atomic(&args.out, &built.to_csv())?;
            println!("route: {} ({}; read by {})", route.name, route.source, route.reader);
            if let Some(note) = &route.note {
                println!("note: {note}");
            }
            println!(
                "length: {:.0} m, largest height difference: {:.1} m, ascent {:.1} m, descent {:.1} m",
                route.totals.length_m, route.totals.height_difference_m, route.totals.ascent_m, route.totals.descent_m
            );
            let classes: Vec<String> = route.class_lengths().iter().map(|(n, m)| format!("{n} {:.0} m", m)).collect();
            println!("street classes: {}", classes.join(", "));
            let stops = match built.spec.stops {
                profile::StopMode::Fixed => "fixed spacing".to_string(),
                profile::StopMode::Random => format!("random, seed {}", built.seed),
            };
            let ramps = built.spec.ramps.describe();
            println!("profile: {} (stops at {stops}; {ramps})", built.spec.name);
            println!("stops: {} ({:.0} s)", built.stops.len(), built.stop_time_s());
            print!("{}", key_data_text(&built.key_data));
        }
        Some(ingest::InputKind::Csv | ingest::InputKind::Spreadsheet) => {
            let Input::Drive(drive) = ingest::load_input_with(&args.route, &drive_columns(args)?)? else {
                return Err(Error::input_file(&args.route, "", "a measured drive").into());
            };
            let cycle = crate::route::measured_cycle(&drive, &RouteOptions::default())?;
            super::print_warnings(&cycle.warnings);
            crate::output::write_atomic(&args.out, &measured_csv(&cycle))?;
            println!("measured drive: {} ({})", cycle.name, cycle.source);
            print!("{}", key_data_text(&cycle.key_data()));
        }
        None => {
            return Err(Error::input_file(&args.route, "", "a .gpx route or a measured drive (.csv, .xlsx)").into());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A measured drive's trace in the `profile` CSV layout (street class empty).
fn measured_csv(cycle: &Cycle) -> Vec<u8> {
    use std::fmt::Write;
    let mut out = String::from("time_s,speed_kmh,distance_m,grade,street_class\n");
    let mut distance = 0.0;
    for k in 0..cycle.time_s.len() {
        if k > 0 {
            distance += 0.5 * (cycle.speed_mps[k] + cycle.speed_mps[k - 1]) * (cycle.time_s[k] - cycle.time_s[k - 1]);
        }
        let grade = cycle.grade.as_ref().map(|g| g.at(distance)).unwrap_or(0.0);
        let _ = writeln!(out, "{:.3},{:.3},{:.2},{:.6},", cycle.time_s[k], cycle.speed_mps[k] * 3.6, distance, grade);
    }
    out.into_bytes()
}
