//! `compare`: the AVM and the look-up-table model on the same drive (thesis chapter 6), one
//! table with both results, their difference and the catalogue value where one is known.

use std::process::ExitCode;

use serde::Serialize;

use crate::cli::{CompareArgs, OutputFormat};
use crate::model::{Mode, ModelKind, RunResult, SimOptions};

use super::simulate::{prepare_run, run_model};

/// A published consumption figure of a vehicle on a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CatalogueValue {
    pub km_per_kwh: f64,
    pub kwh_per_100km: f64,
    /// Where the number comes from.
    pub source: &'static str,
}

/// Catalogue values the thesis quotes (Table 11, "measured value"): Leaf JC08 8.06 km/kWh,
/// NEDC 15 kWh/100 km. A cycle matches when its name contains the cycle key (the JC08 trace is
/// passed by path, e.g. `..._jc08_time_speed_kmh.csv`).
const CATALOGUE: &[(&str, &str, CatalogueValue)] = &[
    (
        "leaf-ze0",
        "jc08",
        CatalogueValue {
            km_per_kwh: 8.06,
            kwh_per_100km: 100.0 / 8.06,
            source: "Nissan catalogue, JC08 (thesis Table 11)",
        },
    ),
    (
        "leaf-ze0",
        "nedc",
        CatalogueValue {
            km_per_kwh: 100.0 / 15.0,
            kwh_per_100km: 15.0,
            source: "Nissan catalogue, NEDC (thesis Table 11)",
        },
    ),
];

/// The catalogue value for a vehicle on a cycle, if one is known.
pub fn catalogue_value(vehicle: &str, cycle: &str) -> Option<CatalogueValue> {
    let cycle = cycle.to_ascii_lowercase();
    CATALOGUE.iter().find(|(v, c, _)| *v == vehicle && cycle.contains(c)).map(|(_, _, value)| *value)
}

/// Relative difference of `value` against `reference`, %.
fn pct(value: f64, reference: f64) -> f64 {
    (value - reference) / reference * 100.0
}

#[derive(Debug, Serialize)]
struct Differences {
    km_per_kwh: f64,
    kwh_per_100km: f64,
    battery_kwh: f64,
}

#[derive(Debug, Serialize)]
struct CatalogueComparison {
    #[serde(flatten)]
    value: CatalogueValue,
    /// Deviation of the model's km/kWh from the catalogue's, %.
    avm_deviation_pct: f64,
    ltm_deviation_pct: f64,
}

/// The JSON of `compare --format json`.
#[derive(Debug, Serialize)]
struct Comparison {
    vehicle: String,
    cycle: String,
    scenario: String,
    avm: RunResult,
    ltm: RunResult,
    /// (LTM - AVM) / AVM, %.
    ltm_vs_avm_pct: Differences,
    catalogue: Option<CatalogueComparison>,
}

/// Runs `compare`.
pub fn run(compare: &CompareArgs) -> anyhow::Result<ExitCode> {
    let args = &compare.run;
    let (vehicle, cycle, scenario) = prepare_run(&compare.vehicle, args)?;
    let options = SimOptions { dt_s: args.step_s, ..SimOptions::default() };
    let (avm, _) = run_model(ModelKind::Avm, &vehicle, &scenario, Mode::Electric, &cycle, &options)?;
    let (ltm, _) = run_model(ModelKind::Ltm, &vehicle, &scenario, Mode::Electric, &cycle, &options)?;
    let catalogue = catalogue_value(&vehicle.name, &cycle.name).map(|value| CatalogueComparison {
        value,
        avm_deviation_pct: pct(avm.km_per_kwh, value.km_per_kwh),
        ltm_deviation_pct: pct(ltm.km_per_kwh, value.km_per_kwh),
    });
    let comparison = Comparison {
        vehicle: vehicle.name.clone(),
        cycle: cycle.name.clone(),
        scenario: scenario.name.clone(),
        ltm_vs_avm_pct: Differences {
            km_per_kwh: pct(ltm.km_per_kwh, avm.km_per_kwh),
            kwh_per_100km: pct(ltm.kwh_per_100km, avm.kwh_per_100km),
            battery_kwh: pct(ltm.battery_kwh, avm.battery_kwh),
        },
        avm,
        ltm,
        catalogue,
    };
    match args.format {
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&comparison)?),
        OutputFormat::Table => print!("{}", table(&comparison)),
    }
    for result in [&comparison.avm, &comparison.ltm] {
        if !result.completed {
            eprintln!("warning: {}: {}", result.model.as_str(), result.shortfall_text());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn table(c: &Comparison) -> String {
    let mut out = String::new();
    let details = c.ltm.ltm.as_ref();
    let name = |text: &str| crate::text::terminal(text).into_owned();
    out.push_str(&format!("AVM vs LTM: {} on {} (scenario {})\n", name(&c.vehicle), name(&c.cycle), name(&c.scenario)));
    if let Some(d) = details {
        out.push_str(&format!(
            "LTM: motor maps {}; inverter {}; auxiliary loads {}\n",
            d.motor_maps,
            d.inverter,
            if d.aux_loads_included { "included" } else { "none (as the thesis's LTM)" }
        ));
    }
    out.push_str(&format!(
        "\n{:<18} {:>10} {:>10} {:>12} {:>10} {:>12} {:>12}\n",
        "", "AVM", "LTM", "LTM vs AVM", "catalogue", "AVM vs cat.", "LTM vs cat."
    ));
    let cat = c.catalogue.as_ref();
    let row = |label: &str, avm: f64, ltm: f64, catalogue: Option<f64>, decimals: usize| {
        let (cat_text, avm_dev, ltm_dev) = match catalogue {
            Some(value) => (
                format!("{value:.decimals$}"),
                format!("{:+.1} %", pct(avm, value)),
                format!("{:+.1} %", pct(ltm, value)),
            ),
            None => ("-".to_string(), "-".to_string(), "-".to_string()),
        };
        format!(
            "{label:<18} {avm:>10.decimals$} {ltm:>10.decimals$} {:>12} {cat_text:>10} {avm_dev:>12} {ltm_dev:>12}\n",
            format!("{:+.1} %", pct(ltm, avm))
        )
    };
    out.push_str(&row("km/kWh", c.avm.km_per_kwh, c.ltm.km_per_kwh, cat.map(|v| v.value.km_per_kwh), 3));
    out.push_str(&row("kWh/100 km", c.avm.kwh_per_100km, c.ltm.kwh_per_100km, cat.map(|v| v.value.kwh_per_100km), 2));
    out.push_str(&row("battery kWh", c.avm.battery_kwh, c.ltm.battery_kwh, None, 3));
    out.push_str(&row("distance km", c.avm.distance_km, c.ltm.distance_km, None, 3));
    out.push_str(&row(
        "control error %",
        c.avm.relative_control_error * 100.0,
        c.ltm.relative_control_error * 100.0,
        None,
        3,
    ));
    if let Some(cat) = cat {
        out.push_str(&format!("\ncatalogue: {}\n", cat.value.source));
    }
    if let Some(d) = details {
        out.push_str(&format!(
            "LTM losses: motor {:.3} kWh, inverter {:.3} kWh, gear {:.3} kWh; regenerated {:.3} kWh; friction brakes {:.3} kWh; map clamps {}\n",
            d.motor_loss_kwh,
            d.inverter_loss_kwh,
            d.gear_loss_kwh,
            d.regenerated_dc_kwh,
            c.ltm.energy.friction_brake_kwh,
            d.map_clamps
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalogue_matches_by_cycle_name() {
        assert_eq!(catalogue_value("leaf-ze0", "61403100_jc08_time_speed_kmh").unwrap().km_per_kwh, 8.06);
        assert_eq!(catalogue_value("leaf-ze0", "NEDC").unwrap().kwh_per_100km, 15.0);
        assert!(catalogue_value("leaf-ze0", "udds").is_none());
        assert!(catalogue_value("x5-40e", "nedc").is_none());
    }
}
