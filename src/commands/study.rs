//! `study NAME`: one of the thesis's parameter studies (or `all`) as tables, CSV and HTML pages.

use std::process::ExitCode;

use crate::cli::StudyArgs;
use crate::cycle::{Cycle, DriveKind};
use crate::error::{Error, Result};
use crate::study::{self, Availability, DriveId, DriveSource, StudyOptions, defs, render};

/// Most seeds per synthetic-drive cell.
pub const MAX_SAMPLES: usize = 10_000;

/// Resolves NAME to the study definitions to run.
pub fn studies_for(name: &str) -> Result<Vec<study::StudyDef>> {
    if name == "all" {
        return Ok(defs::all());
    }
    defs::by_name(name)
        .map(|def| vec![def])
        .ok_or_else(|| Error::input("study", name, format!("one of: {}, all", defs::NAMES.join(", "))))
}

/// Runs `study`.
pub fn run(args: &StudyArgs) -> anyhow::Result<ExitCode> {
    let defs = studies_for(&args.name)?;
    if args.samples == 0 || args.samples > MAX_SAMPLES {
        return Err(Error::input(
            "--samples",
            args.samples.to_string(),
            format!("a number of samples from 1 to {MAX_SAMPLES}"),
        )
        .into());
    }
    if let Some(path) = &args.measured
        && !path.is_file()
    {
        return Err(Error::input_file(path, "", "an existing time_s,speed_kmh CSV file (--measured)").into());
    }
    let drives = CliDrives {
        jc08: args.cycle.clone(),
        measured: args.measured.clone(),
        route: args.route.clone().unwrap_or_else(|| DEFAULT_ROUTE.to_string()),
        route_given: args.route.is_some(),
        columns: args.columns.columns()?,
        osm: args.columns.osm.clone(),
        class_speeds: match &args.columns.class_speed {
            Some(text) => crate::drive::parse_class_speeds(text)?,
            None => Default::default(),
        },
    };
    let options = StudyOptions { samples: args.samples, seed: args.seed, co2_per_drive: args.co2_per_drive };
    let outcomes = study::run_studies(defs, &drives, &options)?;
    let with_index = args.name == "all";
    for outcome in &outcomes {
        let rendered = render::render_study(outcome, with_index)?;
        render::write_study(outcome, &rendered, &args.out)?;
        if !with_index {
            for table in &rendered.tables {
                println!("{}", table.to_text());
            }
        }
        println!("wrote {}", args.out.join(format!("{}.html", outcome.def.name)).display());
    }
    if with_index {
        let path = args.out.join("index.html");
        crate::output::write_atomic(&path, render::index_html(&outcomes)?.as_bytes())?;
        println!("wrote {}", path.display());
    }
    // A built-in drive that could not be found is an error that names it (the rest of the
    // study is written); the thesis's Vienna drive (RWD) is never built in, so its gap is
    // stated on the page and is not an error.
    let mut missing: Vec<String> = Vec::new();
    for outcome in &outcomes {
        for drive in outcome.drives.iter().filter(|d| !d.available && d.id != DriveId::RealWorldDrive) {
            let line = format!("{}: {}", drive.id.label(), drive.source);
            if !missing.contains(&line) {
                missing.push(line);
            }
        }
    }
    if !missing.is_empty() {
        for line in &missing {
            eprintln!("routes2report: study {}: drive not found: {line}", args.name);
        }
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The synthetic Nagoya drive (thesis section 4.3.4): the file when the working folder has it,
/// else the copy embedded in the binary (`drive::NAGOYA_GPX`).
pub const DEFAULT_ROUTE: &str = "routes/nagoya.gpx";

/// Relative path of the JC08 stand-in (Argonne's measured JC08 dyno run of a 2013 Leaf), tried
/// relative to the working directory when neither `--cycle` nor a `jc08` cycle on the search
/// path is given.
pub const JC08_STAND_IN: &str = "../shared/reference/measured/anl_d3/2013_nissan_leaf/61403100_jc08_time_speed_kmh.csv";

/// Drives from the command line: `--cycle` (JC08), `--measured` (RWD), `--route` (SDP1-4).
#[derive(Debug, Clone)]
pub struct CliDrives {
    pub jc08: Option<String>,
    pub measured: Option<std::path::PathBuf>,
    pub route: String,
    /// Whether `--route` was given (else a missing `routes/nagoya.gpx` is the embedded copy).
    pub route_given: bool,
    /// Column names of `--measured` (the drive flags).
    pub columns: crate::ingest::DriveColumns,
    /// `--osm`: the map the route's drives are matched to (classes for SDP1-4).
    pub osm: Option<std::path::PathBuf>,
    /// `--class-speed`: the user's class speeds on every profile.
    pub class_speeds: std::collections::BTreeMap<String, f64>,
}

impl CliDrives {
    /// The drive-layer options of a study drive (one profile; the column flags).
    fn drive_options(&self, profile: Option<&str>, seed: Option<u64>) -> crate::drive::DriveOptions {
        crate::drive::DriveOptions {
            profiles: match profile {
                Some(p) => crate::drive::ProfileChoice::Named(vec![p.to_string()]),
                None => crate::drive::ProfileChoice::Auto,
            },
            seed,
            columns: self.columns.clone(),
            osm: self.osm.clone(),
            class_speeds: self.class_speeds.clone(),
            ..crate::drive::DriveOptions::default()
        }
    }
}

impl DriveSource for CliDrives {
    fn resolve(&self, drive: DriveId, seed: Option<u64>) -> Result<Availability> {
        match drive {
            DriveId::Nedc => Ok(Availability::Available(Cycle::nedc())),
            DriveId::Jc08 => {
                if let Some(arg) = &self.jc08 {
                    return Cycle::resolve(arg).map(Availability::Available);
                }
                if let Ok(mut cycle) = Cycle::resolve("jc08") {
                    cycle.source = format!("jc08 on the cycle search path ({})", cycle.source);
                    return Ok(Availability::Available(cycle));
                }
                if let Some(stand_in) = find_reference(JC08_STAND_IN) {
                    let mut cycle = Cycle::from_csv_path(&stand_in, DriveKind::StandardCycle)?;
                    cycle.name = "jc08".into();
                    cycle.source = format!(
                        "stand-in: Argonne D3 measured JC08 dyno run of a 2013 Nissan Leaf ({}), not the official schedule",
                        stand_in.display()
                    );
                    return Ok(Availability::Available(cycle));
                }
                Ok(Availability::Missing(format!(
                    "no JC08 trace: the stand-in {JC08_STAND_IN} was not found (working folder, {REFERENCE_ENV}, or \
                     beside the executable); pass --cycle FILE.csv"
                )))
            }
            DriveId::RealWorldDrive => match &self.measured {
                Some(path) => {
                    let arg = path.to_string_lossy();
                    let mut cycle = crate::drive::first_cycle(&arg, &self.drive_options(None, None))?;
                    if cycle.kind == DriveKind::SyntheticRoute {
                        return Err(Error::input(
                            "--measured",
                            arg,
                            "a measured drive (CSV or spreadsheet), not a route",
                        ));
                    }
                    cycle.kind = DriveKind::MeasuredDrive;
                    cycle.source =
                        format!("measured drive {} (the thesis's Vienna drive is not available)", cycle.source);
                    Ok(Availability::Available(cycle))
                }
                None => Ok(Availability::Missing("the Vienna drive is not available: pass --measured FILE".into())),
            },
            DriveId::Sdp(profile) => {
                // Without --route: the file in the working folder, else the embedded copy.
                let route = if self.route_given || std::path::Path::new(&self.route).is_file() {
                    self.route.clone()
                } else {
                    "nagoya".to_string()
                };
                let preset = format!("p{profile}");
                let mut cycle = match seed {
                    None => crate::drive::first_cycle(&route, &self.drive_options(Some(&preset), None))?,
                    Some(seed) => random_stop_drive(std::path::Path::new(&route), &preset, seed)?,
                };
                if cycle.kind != DriveKind::SyntheticRoute {
                    return Err(Error::input("--route", &self.route, "a GPX route for the synthetic drive"));
                }
                cycle.source = match seed {
                    None => format!("{} with profile {preset} (thesis Table 9, stops at fixed spacing)", cycle.source),
                    Some(_) => format!(
                        "{} with profile {preset}, random stops (Poisson spacing with the class means, seeded)",
                        cycle.source
                    ),
                };
                Ok(Availability::Available(cycle))
            }
            DriveId::ConstantKmh(kmh) => Ok(Availability::Available(study::constant_speed_cycle(kmh)?)),
        }
    }
}

/// The synthetic drive of `preset` on `route` with random stops drawn from `seed` (the route
/// stage's `stops = "random"`: Poisson positions and uniform durations with the preset's
/// class means).
pub fn random_stop_drive(route: &std::path::Path, preset: &str, seed: u64) -> Result<Cycle> {
    let mut spec = crate::profile::ProfileSpec::resolve(preset)?;
    spec.stops = crate::profile::StopMode::Random;
    let options = crate::drive::DriveOptions {
        profiles: crate::drive::ProfileChoice::Named(Vec::new()),
        ..crate::drive::DriveOptions::default()
    };
    let loaded = crate::drive::load(route, &options)?;
    let route = loaded.routes.first().ok_or_else(|| Error::input_file(route, "", "a GPX route"))?;
    Ok(crate::profile::build(route, &spec, seed)?.cycle)
}

/// Environment variable naming the folder of the public reference data (`reference/` of the
/// shared data: cycles, measured drives), for drives such as the JC08 stand-in.
pub const REFERENCE_ENV: &str = "ROUTES2REPORT_REFERENCE";

/// Finds a reference file given relative to the repository (`../shared/reference/...`)
/// independent of the working folder: as given, under `$ROUTES2REPORT_REFERENCE` (the part
/// after `reference/`), or beside any ancestor folder of the executable (a build in
/// `target/release/` of a checkout next to `shared/`).
pub fn find_reference(relative: &str) -> Option<std::path::PathBuf> {
    let direct = std::path::PathBuf::from(relative);
    if direct.is_file() {
        return Some(direct);
    }
    let tail = relative.split_once("reference/").map(|(_, t)| t).unwrap_or(relative);
    if let Some(dir) = std::env::var_os(REFERENCE_ENV) {
        let candidate = std::path::Path::new(&dir).join(tail);
        if candidate.is_file() {
            return Some(candidate);
        }
    }
    let exe = std::env::current_exe().ok()?;
    let trimmed = relative.trim_start_matches("../");
    exe.ancestors().skip(1).find_map(|dir| [dir.join(relative), dir.join(trimmed)].into_iter().find(|c| c.is_file()))
}
