//! `vehicles from-epa`, `vehicles search --epa` and `validate --epa`: the EPA Test Car List as
//! a catalogue of vehicles with fuel models fitted on their own certification tests.

use std::io::Write as _;
use std::process::ExitCode;

use crate::cli::{FromEpaArgs, ValidateArgs};
use crate::epa::EpaList;
use crate::error::Error;
use crate::validate::{epa, epa_report, epa_vehicle};
use crate::vehicle::Vehicle;

/// `vehicles from-epa FILE --vehicle-id ID [--config N] [--out X.toml]`.
pub fn from_epa(args: &FromEpaArgs) -> anyhow::Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    let list = EpaList::read(&args.file)?;
    let tv = list.find(&args.vehicle_id, args.config.as_deref())?;
    let electric = args.electric_from.as_deref().map(Vehicle::resolve).transpose()?;
    let (vehicle, fit) = epa::fitted_vehicle(tv, electric.as_ref(), crate::cycle::DEFAULT_STEP_S)?;
    let text = epa_vehicle::vehicle_toml(tv, &vehicle, &fit, args.electric_from.as_deref())?;
    if fit.status != "ok" {
        eprintln!("warning: {} fit_status {}: {}", vehicle.name, fit.status, crate::text::escape_controls(&fit.reason));
    }
    match &args.out {
        Some(path) => {
            crate::output::write_atomic(path, text.as_bytes())?;
            writeln!(out, "{}", path.display())?;
        }
        None => write!(out, "{text}")?,
    }
    Ok(ExitCode::SUCCESS)
}

/// `vehicles search TEXT --epa FILE`: one line per matching test vehicle.
pub fn search(text: &str, file: &std::path::Path) -> anyhow::Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    let list = EpaList::read(file)?;
    let found = list.search(text);
    if found.is_empty() {
        return Err(Error::input(
            file.display().to_string(),
            "search",
            format!("\"{text}\": expected words of a year, make, model or id in the list"),
        )
        .into());
    }
    writeln!(
        out,
        "{:<18} {:>6} {:<13} {:<11} {:>6}  {:<40} tests",
        "vehicle-id", "config", "powertrain", "fuel", "hp", "vehicle"
    )?;
    for tv in found {
        let r = tv.first();
        let tests: Vec<&str> = tv
            .rows
            .iter()
            .map(|r| match r.procedure {
                crate::epa::Procedure::Ftp => "FTP",
                crate::epa::Procedure::Hwfet => "HWFET",
                crate::epa::Procedure::Us06 => "US06",
                crate::epa::Procedure::CdUdds => "CD-UDDS",
                crate::epa::Procedure::CdHighway => "CD-HWY",
                crate::epa::Procedure::Other => "other",
            })
            .collect();
        writeln!(
            out,
            "{:<18} {:>6} {:<13} {:<11} {:>6}  {:<40} {}",
            tv.id,
            tv.config,
            tv.powertrain().as_str(),
            tv.fuel().as_str(),
            r.rated_hp,
            crate::text::escape_controls(&tv.label()),
            tests.join(",")
        )?;
    }
    writeln!(out)?;
    writeln!(out, "`routes2report vehicles from-epa {} --vehicle-id ID [--config N] --out car.toml`", file.display())?;
    Ok(ExitCode::SUCCESS)
}

/// `validate --epa FILE [--make M] [--model M]`: every (matching) vehicle fitted and checked.
pub fn validate(args: &ValidateArgs) -> anyhow::Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    let Some(file) = &args.epa else { return Err(Error::input("validate", "--epa", "an EPA Test Car List").into()) };
    let list = EpaList::read(file)?;
    let contains = |hay: &str, needle: &Option<String>| {
        needle.as_ref().is_none_or(|n| hay.to_lowercase().contains(&n.trim().to_lowercase()))
    };
    let chosen: Vec<&crate::epa::TestVehicle> = list
        .vehicles
        .iter()
        .filter(|v| contains(&v.first().make, &args.make) && contains(&v.first().model, &args.model))
        .collect();
    if chosen.is_empty() {
        return Err(
            Error::input(file.display().to_string(), "--make/--model", "at least one vehicle matching them").into()
        );
    }
    let results = epa::check_all(&chosen, args.step_s);
    let filter = [args.make.as_deref(), args.model.as_deref()].iter().flatten().cloned().collect::<Vec<_>>().join(" ");
    let csv = epa_report::csv(&results)?;
    let name = file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let html = epa_report::html(&results, &name, env!("CARGO_PKG_VERSION"), &filter)?;
    super::validate::write_output(&args.out, &[("epa-validation.csv", &csv), ("index.html", html.as_bytes())])?;
    writeln!(
        out,
        "{:<28} {:<10} {:<9} {:<9} {:>5} {:>9} {:>9} {:>9}",
        "group", "fit set", "hold-out", "form", "n", "median|e|", "p90|e|", "median e"
    )?;
    for d in epa_report::distributions(&results) {
        writeln!(
            out,
            "{:<28} {:<10} {:<9} {:<9} {:>5} {:>8.2}% {:>8.2}% {:>+8.2}%",
            d.group.as_str().split(" (").next().unwrap_or(""),
            d.set.as_str(),
            d.test.as_str(),
            d.form.as_str(),
            d.n,
            d.median_abs_pct,
            d.p90_abs_pct,
            d.median_pct
        )?;
    }
    writeln!(out, "{}", args.out.join("epa-validation.csv").display())?;
    writeln!(out, "{}", args.out.join("index.html").display())?;
    Ok(ExitCode::SUCCESS)
}
