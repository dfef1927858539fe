//! `profile`: one drive of an input as CSV (a GPX route's synthetic or recorded speed, a
//! measured drive's trace), with the key data (thesis Table 10 layout) on stdout.

use std::process::ExitCode;

use crate::cli::ProfileArgs;
use crate::cycle::{Cycle, KeyData};
use crate::drive::{self, DriveOptions, ProfileChoice, Trace};
use crate::error::{Error, Result};
use crate::profile::{self, SyntheticProfile};
use crate::route::Route;
use crate::text::terminal;

/// The drive options of `profile` (one profile: the default's or the flag's).
pub fn drive_options(args: &ProfileArgs) -> Result<DriveOptions> {
    let profiles = match ProfileChoice::parse(args.profile.as_deref()) {
        ProfileChoice::All => {
            return Err(Error::input("--profile", "all", "one profile (recorded, p1..p4, pN-random or a TOML file)"));
        }
        choice => choice,
    };
    args.columns.drive_options(profiles, args.seed)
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
    if args.drive == 0 {
        return Err(Error::input("--drive", "0", "a drive number from 1").into());
    }
    let options = drive_options(args)?;
    let loaded = drive::load(&args.route, &options)?;
    // Drives in order: per GPX drive (part group), one per profile; `--drive N` picks the group.
    let groups = loaded.drives.iter().map(|d| d.part).max().map(|m| m + 1).unwrap_or(0);
    if args.drive > groups {
        return Err(Error::input(
            "--drive",
            args.drive.to_string(),
            format!("a drive number from 1 to {groups} ({} has {groups})", args.route.display()),
        )
        .into());
    }
    let Some(chosen) = loaded.drives.iter().find(|d| d.part == args.drive - 1) else {
        return Err(Error::input_file(&args.route, "", "at least one drive").into());
    };
    super::print_warnings(&loaded.warnings);
    if groups > 1 {
        println!(
            "drives in the file: {groups} (writing drive {}: {}; --drive N picks another)",
            args.drive,
            terminal(&chosen.label)
        );
    }
    match &chosen.trace {
        Trace::Synthetic(built) => {
            let route = &loaded.routes[chosen.part];
            let gpx = match args.format.as_deref() {
                Some(f) => f == "gpx",
                None => args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("gpx")),
            };
            let bytes = if gpx { built.to_gpx(route)? } else { built.to_csv() };
            crate::output::write_atomic(&args.out, &bytes)?;
            print_route(route);
            print_synthetic(built);
        }
        Trace::Plain(cycle) => {
            if args.format.as_deref() == Some("gpx") {
                return Err(Error::input(
                    "--format",
                    "gpx",
                    "a synthetic profile (p1..p4, map, router): a recorded or measured drive is already its own track",
                )
                .into());
            }
            crate::output::write_atomic(&args.out, &trace_csv(cycle))?;
            if let Some(route) = loaded.routes.get(chosen.part) {
                print_route(route);
                println!("profile: recorded (the track's own timing)");
            } else {
                println!("measured drive: {} ({})", terminal(&cycle.name), terminal(&cycle.source));
            }
            print!("{}", key_data_text(&cycle.key_data()));
        }
    }
    for note in &loaded.notes {
        println!("note: {}", terminal(note));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_route(route: &Route) {
    println!(
        "route: {} ({}; read by {})",
        terminal(&route.name),
        terminal(&route.source),
        terminal(&route.reader.to_string())
    );
    println!(
        "length: {:.0} m, largest height difference: {:.1} m, ascent {:.1} m, descent {:.1} m",
        route.totals.length_m, route.totals.height_difference_m, route.totals.ascent_m, route.totals.descent_m
    );
    let classes: Vec<String> = route.class_lengths().iter().map(|(n, m)| format!("{n} {:.0} m", m)).collect();
    println!("street classes: {}", terminal(&classes.join(", ")));
}

fn print_synthetic(built: &SyntheticProfile) {
    let stops = match built.spec.stops {
        profile::StopMode::Fixed => "fixed spacing".to_string(),
        profile::StopMode::Random => format!("random, seed {}", built.seed),
    };
    let ramps = built.spec.ramps.describe();
    println!("profile: {} (stops at {stops}; {})", terminal(&built.spec.name), terminal(&ramps));
    println!("stops: {} ({:.0} s)", built.stops.len(), built.stop_time_s());
    print!("{}", key_data_text(&built.key_data));
}

/// A trace in the `profile` CSV layout (street class empty).
fn trace_csv(cycle: &Cycle) -> Vec<u8> {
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
