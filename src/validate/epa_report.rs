//! `validate --epa` output: `epa-validation.csv` (one row per vehicle x form x fit set x
//! test) and `index.html` (the error distributions over the list, conventional and hybrid
//! apart, with histograms), rendered from `templates/epa_validation.html.j2` (auto-escaped).

use minijinja::context;

use crate::epa::TestFuel;
use crate::error::{Error, Result};
use crate::stats::percentile;
use crate::validate::epa::{FitSet, Form, Role, TestKind, VehicleResult};
use crate::vehicle::Powertrain;

const TEMPLATE: &str = include_str!("../../templates/epa_validation.html.j2");

/// CSV columns.
pub const COLUMNS: [&str; 21] = [
    "vehicle_id",
    "config",
    "model_year",
    "make",
    "model",
    "powertrain",
    "fuel",
    "form",
    "fit_set",
    "test",
    "role",
    "measured_l_per_100km",
    "simulated_l_per_100km",
    "error_pct",
    "idle_fuel_l_per_h",
    "sfc_g_per_kwh",
    "rise_at_rated_power",
    "ice_recuperation_share",
    "cold_start_g",
    "fit_status",
    "reason",
];

fn num(value: f64, decimals: usize) -> String {
    if value.is_finite() { format!("{value:.decimals$}") } else { String::new() }
}

/// The CSV: a vehicle that could not be fitted has one row per form and set with its reason.
/// Every cell goes through the csv crate's writer (quoting) after `text::escape_controls`, so a
/// make or model from the list with a line feed, ESC or NUL stays one escaped cell.
pub fn csv(results: &[VehicleResult]) -> Result<Vec<u8>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| Error::Model(format!("writing the validation CSV: {e}"));
    writer.write_record(COLUMNS).map_err(fail)?;
    for v in results {
        for fit in &v.fits {
            let head = [
                v.id.clone(),
                v.config.clone(),
                v.year.clone(),
                v.make.clone(),
                v.model.clone(),
                v.powertrain.as_str().to_string(),
                v.fuel.as_str().to_string(),
                fit.form.as_str().to_string(),
                fit.set.as_str().to_string(),
            ];
            let params = [
                num(fit.idle_fuel_l_per_h, 4),
                num(fit.sfc_g_per_kwh, 2),
                num(fit.rise_at_rated_power, 2),
                num(fit.recuperation_share, 2),
                num(fit.cold_start_g, 2),
                fit.status.to_string(),
                fit.reason.clone(),
            ];
            if fit.predictions.is_empty() {
                let row = head.iter().cloned().chain(["", "", "", "", ""].map(String::from)).chain(params.clone());
                writer.write_record(row.map(|c| crate::text::escape_controls(&c).into_owned())).map_err(fail)?;
            }
            for p in &fit.predictions {
                let test = [
                    p.kind.as_str().to_string(),
                    p.role.as_str().to_string(),
                    num(p.measured_l_per_100km, 4),
                    num(p.simulated_l_per_100km, 4),
                    num(p.error_pct, 3),
                ];
                let row = head.iter().cloned().chain(test).chain(params.clone());
                writer.write_record(row.map(|c| crate::text::escape_controls(&c).into_owned())).map_err(fail)?;
            }
        }
    }
    writer.into_inner().map_err(|e| Error::Model(format!("writing the validation CSV: {e}")))
}

/// The groups the distributions are given for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    ConventionalGasoline,
    ConventionalDiesel,
    Hybrid,
}

impl Group {
    pub const ALL: [Group; 3] = [Group::ConventionalGasoline, Group::ConventionalDiesel, Group::Hybrid];
    pub fn as_str(self) -> &'static str {
        match self {
            Group::ConventionalGasoline => "conventional gasoline",
            Group::ConventionalDiesel => "conventional diesel",
            Group::Hybrid => "hybrid and plug-in (charge-sustaining tests)",
        }
    }
    fn of(v: &VehicleResult) -> Option<Group> {
        match (v.powertrain, v.fuel) {
            (Powertrain::Conventional, TestFuel::Gasoline) => Some(Group::ConventionalGasoline),
            (Powertrain::Conventional, TestFuel::Diesel) => Some(Group::ConventionalDiesel),
            (Powertrain::Hybrid | Powertrain::PlugIn, TestFuel::Gasoline | TestFuel::Diesel) => Some(Group::Hybrid),
            _ => None,
        }
    }
}

/// The distribution of one hold-out test's errors over a group.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    pub group: Group,
    pub form: Form,
    pub set: FitSet,
    pub test: TestKind,
    pub n: usize,
    /// Median and 90th percentile of |error|, median of the signed error, %.
    pub median_abs_pct: f64,
    pub p90_abs_pct: f64,
    pub median_pct: f64,
    /// Counts of signed errors in 2 % bins from -20 % to +20 %, with the two open ends.
    pub histogram: Vec<(String, usize)>,
}

/// Hold-out errors over the list: HWFET with the `ftp` fit, US06 with both fits (when the list
/// has US06 rows), per group and form; empty groups left out.
pub fn distributions(results: &[VehicleResult]) -> Vec<Distribution> {
    let mut out = Vec::new();
    let cases = [(FitSet::Ftp, TestKind::Hwfet), (FitSet::Ftp, TestKind::Us06), (FitSet::FtpHwfet, TestKind::Us06)];
    for group in Group::ALL {
        for (set, test) in cases {
            for form in [Form::Thesis, Form::Extended] {
                let errors: Vec<f64> = results
                    .iter()
                    .filter(|v| Group::of(v) == Some(group))
                    .flat_map(|v| v.fits.iter().filter(|f| f.form == form && f.set == set && f.status != "not_fitted"))
                    .flat_map(|f| f.predictions.iter().filter(|p| p.kind == test && p.role == Role::Holdout))
                    .map(|p| p.error_pct)
                    .filter(|e| e.is_finite())
                    .collect();
                if errors.is_empty() {
                    continue;
                }
                out.push(distribution(group, form, set, test, &errors));
            }
        }
    }
    out
}

fn distribution(group: Group, form: Form, set: FitSet, test: TestKind, errors: &[f64]) -> Distribution {
    let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let mut signed = errors.to_vec();
    signed.sort_by(f64::total_cmp);
    let mut histogram = vec![("< -20".to_string(), 0)];
    for k in -10..10 {
        histogram.push((format!("{} to {}", 2 * k, 2 * k + 2), 0));
    }
    histogram.push(("> +20".to_string(), 0));
    for &e in errors {
        let slot = if e < -20.0 {
            0
        } else if e >= 20.0 {
            21
        } else {
            ((e + 20.0) / 2.0).floor() as usize + 1
        };
        histogram[slot.min(21)].1 += 1;
    }
    Distribution {
        group,
        form,
        set,
        test,
        n: errors.len(),
        median_abs_pct: percentile(&abs, 0.5),
        p90_abs_pct: percentile(&abs, 0.9),
        median_pct: percentile(&signed, 0.5),
        histogram,
    }
}

/// Counts of fit statuses per form and set.
fn status_counts(results: &[VehicleResult]) -> Vec<minijinja::Value> {
    let mut out = Vec::new();
    for set in [FitSet::Ftp, FitSet::FtpHwfet] {
        for form in [Form::Thesis, Form::Extended] {
            let fits: Vec<_> =
                results.iter().flat_map(|v| v.fits.iter().filter(|f| f.form == form && f.set == set)).collect();
            let count = |s: &str| fits.iter().filter(|f| f.status == s).count();
            out.push(context! {
                form => form.as_str(), set => set.as_str(),
                ok => count("ok"), at_bound => count("at_bound"), not_fitted => count("not_fitted"),
            });
        }
    }
    out
}

/// The page.
pub fn html(results: &[VehicleResult], source: &str, tool_version: &str, filter: &str) -> Result<String> {
    let dists: Vec<minijinja::Value> = distributions(results)
        .iter()
        .map(|d| {
            let max = d.histogram.iter().map(|(_, c)| *c).max().unwrap_or(1).max(1);
            context! {
                group => d.group.as_str(), form => d.form.as_str(), set => d.set.as_str(), test => d.test.as_str(),
                n => d.n, median_abs => num(d.median_abs_pct, 2), p90_abs => num(d.p90_abs_pct, 2),
                median => num(d.median_pct, 2),
                bins => d.histogram.iter().map(|(label, c)| context! {
                    label => label, count => c, width => (*c as f64 / max as f64 * 100.0).round() as i64,
                }).collect::<Vec<_>>(),
            }
        })
        .collect();
    let mut env = minijinja::Environment::new();
    env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
    env.set_formatter(crate::report::html::page_formatter);
    env.add_template("epa_validation.html.j2", TEMPLATE).map_err(|e| Error::Model(format!("template: {e}")))?;
    let template = env.get_template("epa_validation.html.j2").map_err(|e| Error::Model(format!("template: {e}")))?;
    template
        .render(context! {
            source => source, version => tool_version, filter => filter, vehicles => results.len(),
            distributions => dists, statuses => status_counts(results),
            rise => crate::validate::epa::RISE_AT_RATED_POWER,
            share => crate::validate::epa::HYBRID_RECUPERATION_SHARE,
        })
        .map_err(|e| Error::Model(format!("rendering the EPA validation page: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_bins_and_percentiles() {
        let errors = [-25.0, -1.0, 0.5, 1.5, 3.0, 19.9, 30.0];
        let d = distribution(Group::ConventionalGasoline, Form::Extended, FitSet::Ftp, TestKind::Hwfet, &errors);
        assert_eq!(d.n, 7);
        assert_eq!(d.histogram[0].1, 1);
        assert_eq!(d.histogram[21].1, 1);
        assert_eq!(d.histogram.iter().map(|(_, c)| c).sum::<usize>(), 7);
        assert_eq!(d.median_abs_pct, 3.0);
        assert_eq!(d.median_pct, 1.5);
    }
}
