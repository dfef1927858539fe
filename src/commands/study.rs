//! `study NAME`: one of the thesis's parameter studies (or `all`) as tables, CSV and HTML pages.

use std::process::ExitCode;

use crate::cli::StudyArgs;
use crate::error::{Error, Result};
use crate::study::{self, CliDrives, DriveId, StudyOptions, defs, render};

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
        for drive in outcome.drives.iter().filter(|d| !d.available && d.id != DriveId::Rwd) {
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
