//! Command implementations behind the CLI: each turns validated arguments into library calls
//! and prints results on stdout (diagnostics go to stderr).

mod catalog;
mod compare;
mod epa;
pub mod portfolio;
pub mod profile;
pub mod report;
pub mod simulate;
pub mod study;
mod validate;

use std::process::ExitCode;

use crate::cli::{Cli, Command, VehiclesAction};
use crate::error::Error;

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Some(Command::Simulate(args)) => simulate::run(&args),
        Some(Command::Profile(args)) => profile::run(&args),
        Some(Command::Compare(args)) => compare::run(&args),
        Some(Command::Cycles) => catalog::cycles(),
        Some(Command::Grids) => catalog::grids(),
        Some(Command::Vehicles { action: None }) => catalog::vehicles(),
        Some(Command::Vehicles { action: Some(VehiclesAction::Show { name }) }) => catalog::vehicle_show(&name),
        Some(Command::Vehicles { action: Some(VehiclesAction::FromCoastdown(args)) }) => {
            catalog::vehicle_from_coastdown(&args)
        }
        Some(Command::Vehicles { action: Some(VehiclesAction::FromEpa(args)) }) => epa::from_epa(&args),
        Some(Command::Vehicles { action: Some(VehiclesAction::Search { text, epa: file }) }) => epa::search(&text, &file),
        Some(Command::Validate(args)) if args.epa.is_some() => epa::validate(&args),
        Some(Command::Study(args)) => study::run(&args),
        Some(Command::Portfolio(args)) => portfolio::run(&args),
        Some(Command::Merge(args)) => portfolio::merge(&args),
        Some(Command::Scenario { name }) => catalog::scenario_show(&name),
        Some(Command::Validate(args)) => validate::run(&args),
        Some(Command::Completions { shell }) => {
            crate::cli::write_completions(shell, &mut std::io::stdout().lock())?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Man { out: None }) => {
            crate::cli::write_man(&mut std::io::stdout().lock())?;
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Man { out: Some(dir) }) => {
            let pages = crate::cli::write_man_pages(&dir).map_err(|err| Error::output(&dir, err))?;
            for page in pages {
                println!("{}", page.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        None => {
            if cli.report.inputs.is_empty() {
                use clap::CommandFactory as _;
                let subcommands: Vec<String> =
                    crate::cli::Cli::command().get_subcommands().map(|s| s.get_name().to_string()).collect();
                return Err(Error::input(
                    "INPUT",
                    "missing",
                    format!(
                        "a GPX route or measured drive, or a subcommand ({}); see routes2report --help",
                        subcommands.join(", ")
                    ),
                )
                .into());
            }
            report::run(&cli.report)
        }
    }
}

/// Prints warnings collected while reading inputs, one line each, on stderr; a warning that
/// several stages or profiles raised alike is printed once.
pub fn print_warnings(warnings: &[String]) {
    for warning in crate::text::unique_lines(warnings) {
        // Escaped and bounded like every message (a warning may quote input, e.g. a GPX <type>).
        eprintln!("warning: {}", crate::text::bounded(&warning, crate::text::MAX_MESSAGE_BYTES));
    }
}
