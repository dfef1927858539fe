//! Explicit calibration of the AVM's electrical path on a subset of the measured tests.
//!
//! The AVM's battery power in electric mode (thesis Eq. 10) is
//! `P_Bat = (P_Bat,0 + P_aux)/η + P_EM/η − P_rec·η`. The vehicle's motion does not depend on
//! η or the loads, so one AVM run per test gives the duration T, the traction energy
//! E_EM = ∫P_EM dt and the recuperated energy E_rec = ∫P_rec dt, and the battery energy for
//! any (η, P_td = P_Bat,0 + P_aux) follows in closed form:
//!
//! `E_Bat(η, P_td) = T·P_td/η + E_EM/η − E_rec·η`.
//!
//! Two parameters, η_ep and the time-dependent load P_td, one set for all tests, fitted only on
//! the fit tests, by one of two methods ([`FitMethod`]):
//! - `energy` (default): least squares of the fit tests' relative energy errors over both
//!   parameters (η scanned over [0.5, 1] in steps of 1e-4, P_td solved in closed form for each
//!   η, limited to [0, 5000] W). Needs at least two fit tests. The fitted P_td then also holds
//!   the drivetrain's no-load losses while driving (which a constant η cannot represent), so the
//!   calibrated standstill power P_td/η is above the measured one.
//! - `idle`: P_td from the measured standstill battery power P_idle of the fit tests (at
//!   standstill Eq. 10 reduces to P_Bat = P_td/η, so P_td = η·P_idle), then η alone by least
//!   squares with `E_Bat(η) = T·P_idle + E_EM/η − E_rec·η`.
//!
//! The result is applied as a calibrated vehicle (η_ep, battery_base_load_w = P_td) with the
//! scenario's auxiliary loads set to 0 W, since the dyno data cannot tell the battery
//! management's base load from the 12-V consumers. The recuperation limit, masses and road
//! load stay as given.

use std::fmt;
use std::str::FromStr;

use crate::model::RunResult;
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

use super::d3::D3Test;
use crate::error::Error;

/// How the calibration is fitted (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitMethod {
    /// Least squares of the fit tests' energies over η and P_td.
    #[default]
    Energy,
    /// P_td from the measured standstill power, then η by least squares.
    Idle,
}

impl FitMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            FitMethod::Energy => "energy",
            FitMethod::Idle => "idle",
        }
    }
}

impl fmt::Display for FitMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for FitMethod {
    type Err = Error;
    fn from_str(text: &str) -> Result<Self, Error> {
        match text.to_ascii_lowercase().as_str() {
            "energy" => Ok(FitMethod::Energy),
            "idle" => Ok(FitMethod::Idle),
            _ => Err(Error::input("--fit-method", text, "one of: energy, idle")),
        }
    }
}

/// What the fit needs from one test.
#[derive(Debug, Clone, PartialEq)]
pub struct FitInput {
    pub id: String,
    pub cycle: String,
    /// Measured DC energy, J.
    pub measured_j: f64,
    /// AVM duration T, s.
    pub duration_s: f64,
    /// AVM traction energy at the wheel ∫P_EM dt, J.
    pub motor_j: f64,
    /// AVM recuperated energy ∫P_rec dt (before η), J.
    pub recuperated_j: f64,
    /// Measured standstill energy and time, J and s.
    pub idle_j: f64,
    pub idle_s: f64,
    /// Time-dependent load of the run the components came from, W (for checks).
    pub run_fixed_w: f64,
    pub run_eta: f64,
}

impl FitInput {
    pub fn new(test: &D3Test, result: &RunResult, vehicle: &Vehicle, scenario: &Scenario) -> FitInput {
        let kwh = crate::units::J_PER_KWH;
        let (idle_w, idle_s) = super::idle_power_w(test).unwrap_or((0.0, 0.0));
        FitInput {
            id: test.id.clone(),
            cycle: test.cycle.clone(),
            measured_j: test.dc_energy_j(),
            duration_s: result.duration_s,
            motor_j: result.energy.motor_kwh * kwh,
            recuperated_j: result.energy.recuperated_kwh * kwh,
            idle_j: idle_w * idle_s,
            idle_s,
            run_fixed_w: vehicle.battery_base_load_w + scenario.aux_total_w(),
            run_eta: vehicle.electric_path_efficiency,
        }
    }

    /// AVM battery energy for efficiency `eta` and time-dependent load `fixed_w`, J (Eq. 10
    /// integrated; exact while the SoC stays inside (0, 1)).
    pub fn battery_j(&self, eta: f64, fixed_w: f64) -> f64 {
        (self.duration_s * fixed_w + self.motor_j) / eta - self.recuperated_j * eta
    }
}

/// The fitted parameters and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub method: FitMethod,
    /// Cycle labels fitted on.
    pub fit_cycles: Vec<String>,
    /// `id (cycle)` of each fit test.
    pub fit_tests: Vec<String>,
    /// Pooled mean measured standstill battery power of the fit tests, W, and the time, s.
    pub idle_power_w: f64,
    pub idle_time_s: f64,
    /// Fitted electric-path efficiency η_ep.
    pub electric_path_efficiency: f64,
    /// Fitted time-dependent load P_td (P_Bat,0 + P_aux), W.
    pub time_dependent_load_w: f64,
    /// Root mean square of the fit tests' relative errors at the optimum, %.
    pub fit_rms_error_pct: f64,
}

impl Calibration {
    /// The calibrated vehicle and scenario: η_ep and the base load fitted, auxiliaries off.
    pub fn apply(&self, vehicle: &Vehicle, scenario: &Scenario) -> (Vehicle, Scenario) {
        let mut vehicle = vehicle.clone();
        vehicle.name = format!("{}-calibrated", vehicle.name);
        vehicle.description = format!(
            "{} with η_ep and base load fitted on {} (routes2report validate)",
            vehicle.description,
            self.fit_tests.join(", ")
        );
        vehicle.electric_path_efficiency = self.electric_path_efficiency;
        vehicle.battery_base_load_w = self.time_dependent_load_w;
        let mut scenario = scenario.clone();
        scenario.name = format!("{}-calibrated", scenario.name);
        scenario.small_consumers_w = 0.0;
        scenario.air_conditioning_w = 0.0;
        scenario.big_consumers_w = 0.0;
        (vehicle, scenario)
    }
}

/// Lowest and highest η scanned, and the step.
const ETA_MIN: f64 = 0.5;
const ETA_MAX: f64 = 1.0;
const ETA_STEP: f64 = 1e-4;
/// Highest time-dependent load the energy method may fit, W.
pub const MAX_LOAD_W: f64 = 5000.0;

/// Fits the calibration on `inputs` (the fit tests only). Errors are reasons for the report.
pub fn fit(inputs: &[FitInput], fit_cycles: &[String], method: FitMethod) -> std::result::Result<Calibration, String> {
    let idle_j: f64 = inputs.iter().map(|i| i.idle_j).sum();
    let idle_s: f64 = inputs.iter().map(|i| i.idle_s).sum();
    let idle_w = if idle_s > 0.0 { idle_j / idle_s } else { f64::NAN };
    // The load for a given η, per method.
    let load_for = |eta: f64| -> f64 {
        match method {
            FitMethod::Idle => eta * idle_w,
            FitMethod::Energy => {
                // r_i = (a_i + b_i P) / M_i is linear in P: the least-squares P in closed form.
                let (mut num, mut den) = (0.0, 0.0);
                for i in inputs {
                    let a = (i.motor_j / eta - i.recuperated_j * eta - i.measured_j) / i.measured_j;
                    let b = i.duration_s / eta / i.measured_j;
                    num += a * b;
                    den += b * b;
                }
                if den > 0.0 { (-num / den).clamp(0.0, MAX_LOAD_W) } else { 0.0 }
            }
        }
    };
    match method {
        FitMethod::Idle if idle_s <= 0.0 => {
            return Err(
                "the fit tests never stand still: the idle method cannot measure the time-dependent load".into()
            );
        }
        FitMethod::Energy if inputs.len() < 2 => {
            return Err(format!(
                "the energy method fits two parameters and needs at least two fit tests, found {} (use --fit-method idle)",
                inputs.len()
            ));
        }
        _ => {}
    }
    let objective = |eta: f64| -> f64 {
        let load = load_for(eta);
        inputs
            .iter()
            .map(|i| {
                let residual = (i.battery_j(eta, load) - i.measured_j) / i.measured_j;
                residual * residual
            })
            .sum::<f64>()
    };
    let steps = ((ETA_MAX - ETA_MIN) / ETA_STEP).round() as usize;
    let (best_eta, best_value) = (0..=steps)
        .map(|k| ETA_MIN + k as f64 * ETA_STEP)
        .map(|eta| (eta, objective(eta)))
        .fold((ETA_MAX, f64::INFINITY), |best, cur| if cur.1 < best.1 { cur } else { best });
    if !best_value.is_finite() {
        return Err("the fit did not converge (non-finite energies)".into());
    }
    Ok(Calibration {
        method,
        fit_cycles: fit_cycles.to_vec(),
        fit_tests: inputs.iter().map(|i| format!("{} ({})", i.id, i.cycle)).collect(),
        idle_power_w: idle_w,
        idle_time_s: idle_s,
        electric_path_efficiency: best_eta,
        time_dependent_load_w: load_for(best_eta),
        fit_rms_error_pct: (best_value / inputs.len() as f64).sqrt() * 100.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(measured_j: f64, duration_s: f64, motor_j: f64, recuperated_j: f64) -> FitInput {
        FitInput {
            id: "t".into(),
            cycle: "X".into(),
            measured_j,
            duration_s,
            motor_j,
            recuperated_j,
            idle_j: 200.0 * 100.0,
            idle_s: 100.0,
            run_fixed_w: 0.0,
            run_eta: 0.85,
        }
    }

    #[test]
    fn recovers_a_known_efficiency() {
        // Data made with η = 0.9 and P_idle = 200 W (P_td = 180 W).
        let make = |t: f64, m: f64, r: f64| {
            let mut i = input(0.0, t, m, r);
            i.measured_j = i.battery_j(0.9, 180.0);
            i
        };
        let inputs = vec![make(1000.0, 4e6, 1e6), make(800.0, 6e6, 0.5e6)];
        for method in [FitMethod::Idle, FitMethod::Energy] {
            let cal = fit(&inputs, &["A".into()], method).unwrap();
            assert!((cal.electric_path_efficiency - 0.9).abs() < 2e-4, "{method}: {}", cal.electric_path_efficiency);
            assert!((cal.time_dependent_load_w - 180.0).abs() < 0.5, "{method}: {}", cal.time_dependent_load_w);
            assert!(cal.fit_rms_error_pct < 0.01, "{method}");
        }
    }

    #[test]
    fn energy_method_finds_a_load_the_idle_power_does_not_show() {
        // Made with η = 0.9 and P_td = 500 W while the standstill power says 200 W.
        let make = |t: f64, m: f64, r: f64| {
            let mut i = input(0.0, t, m, r);
            i.measured_j = i.battery_j(0.9, 500.0);
            i
        };
        let inputs = vec![make(1000.0, 4e6, 1e6), make(800.0, 6e6, 0.5e6)];
        let cal = fit(&inputs, &[], FitMethod::Energy).unwrap();
        assert!((cal.electric_path_efficiency - 0.9).abs() < 2e-4, "{}", cal.electric_path_efficiency);
        assert!((cal.time_dependent_load_w - 500.0).abs() < 0.5, "{}", cal.time_dependent_load_w);
        let idle = fit(&inputs, &[], FitMethod::Idle).unwrap();
        assert!(idle.fit_rms_error_pct > 0.1, "{}", idle.fit_rms_error_pct);
        assert!(fit(&inputs[..1], &[], FitMethod::Energy).unwrap_err().contains("two fit tests"));
    }

    #[test]
    fn no_standstill_is_an_explained_failure() {
        let mut i = input(1e6, 100.0, 1e6, 0.0);
        i.idle_s = 0.0;
        assert!(fit(&[i], &[], FitMethod::Idle).unwrap_err().contains("stand still"));
    }
}
