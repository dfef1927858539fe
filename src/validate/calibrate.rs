//! Explicit calibration of the AVM's electrical path on a subset of the measured tests.
//!
//! The AVM's battery power in electric mode (thesis Eq. 10) is
//! `P_Bat = (P_Bat,0 + P_aux)/η + P_EM/η − P_rec·η`. The vehicle's motion does not depend on
//! η or the loads, so one AVM run per test gives the traction power P_EM(t) and the recuperated
//! power P_rec(t), and the battery power for any electrical parameters follows from them. The
//! calibration extends Eq. 10 in the AVM's spirit (averaged values, no maps) by two terms that
//! default to the thesis's form:
//!
//! `P_Bat = P_0 + P_EM/η_t − P_rec·η_r + q·(P_EM² + P_rec²)`
//!
//! with P_0 = P_td/η_t the standstill battery power (P_td = P_Bat,0 + P_aux), η_t the traction
//! and η_r the recuperation efficiency (Grunditz, cited in thesis section 4.1.3: 82-90 % and
//! 80-88 %; the thesis uses one η_ep = 85 % for both) and q a loss growing with the square of the
//! power (battery and inverter resistance: I²R = P²R/U²). Three methods ([`FitMethod`]), one
//! parameter set for all tests, fitted on the fit tests only, never per test:
//!
//! - `series` (default): least squares of the measured battery power time series, averaged over
//!   [`WINDOW_S`] windows (tens of thousands of samples for a UDDS, each fit test weighted by
//!   its duration so that every test counts the same), over all four parameters within their
//!   bounds. The equation is linear in (P_0, 1/η_t, η_r, q), so the bounded problem is solved
//!   exactly by trying every set of parameters held at a bound (81 small linear systems).
//!   Works with a single fit test: the time series separates the terms that two totals cannot.
//! - `energy`: the former method, least squares of the fit tests' relative energy errors over
//!   η_ep = η_t = η_r and P_td (q = 0); needs at least two fit tests.
//! - `idle`: P_td from the measured standstill battery power, then η_ep alone (q = 0).
//!
//! Every parameter has a range; a parameter that ends on a bound is reported as such with the
//! physical reason (road-load work against measured energy, see [`super::plausibility`]).
//!
//! The result is applied as a calibrated vehicle (η_ep = η_t, recuperation_efficiency = η_r,
//! quadratic_loss_w_per_kw2 = q, battery_base_load_w = P_td) with the scenario's auxiliary
//! loads set to 0 W, since the dyno data cannot tell the battery management's base load from
//! the 12-V consumers. The recuperation limit, masses and road load stay as given.

use super::least_squares::NormalEquations;
use std::fmt;
use std::str::FromStr;

use crate::model::RunResult;
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

use super::d3::D3Test;
use super::plausibility::Plausibility;
use crate::error::Error;

/// How the calibration is fitted (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitMethod {
    /// Least squares of the battery power time series over P_0, η_t, η_r and q.
    #[default]
    Series,
    /// Least squares of the fit tests' energies over η and P_td.
    Energy,
    /// P_td from the measured standstill power, then η by least squares.
    Idle,
}

impl FitMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            FitMethod::Series => "series",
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
            "series" => Ok(FitMethod::Series),
            "energy" => Ok(FitMethod::Energy),
            "idle" => Ok(FitMethod::Idle),
            _ => Err(Error::input("--fit-method", text, "one of: series, energy, idle")),
        }
    }
}

/// Length of the windows the power time series is averaged over, s. Long enough that the PI
/// driver's lag behind the measured speed (a few tenths of a second) does not count as a power
/// error, short enough to keep every acceleration and braking event apart.
pub const WINDOW_S: f64 = 1.0;

/// One window of a test: mean measured and model powers, W (q term: W²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Window {
    /// Position from the cycle's start, in windows.
    pub index: usize,
    pub dt_s: f64,
    pub measured_w: f64,
    pub motor_w: f64,
    pub recuperated_w: f64,
    pub square_w2: f64,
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
    /// ∫(P_EM² + P_rec²) dt, W² s.
    pub square_w2s: f64,
    /// Measured standstill energy and time, J and s.
    pub idle_j: f64,
    pub idle_s: f64,
    /// Time-dependent load of the run the components came from, W (for checks).
    pub run_fixed_w: f64,
    pub run_eta: f64,
    /// The power time series in windows (with the vehicle's recuperation limit).
    pub windows: Vec<Window>,
    /// Per AVM step: window index, traction power P_EM and wheel braking power, W (to redo the
    /// windows for another recuperation limit: braking does not depend on the electrical path).
    pub steps: Vec<(usize, f64, f64)>,
    /// Step length, s.
    pub step_s: f64,
    /// Recuperation limit of the run, W.
    pub run_rec_limit_w: f64,
    /// Checks of the test before fitting (for the reasons of a fit at a bound).
    pub plausibility: Plausibility,
}

impl FitInput {
    /// From a test, its AVM run and trace (with the vehicle and scenario of that run).
    pub fn new(
        test: &D3Test,
        result: &RunResult,
        trace: &crate::model::Trace,
        cycle_start_s: f64,
        vehicle: &Vehicle,
        scenario: &Scenario,
        plausibility: Plausibility,
    ) -> FitInput {
        let (idle_w, idle_s) = super::idle_power_w(test).unwrap_or((0.0, 0.0));
        let kwh = crate::units::J_PER_KWH;
        let dt = if trace.time_s.len() > 1 { trace.time_s[1] - trace.time_s[0] } else { 0.1 };
        let square_w2s: f64 =
            trace.motor_power_w.iter().zip(&trace.recuperation_power_w).map(|(m, r)| (m * m + r * r) * dt).sum();
        FitInput {
            id: test.id.clone(),
            cycle: test.cycle.clone(),
            measured_j: test.dc_energy_j(),
            duration_s: result.duration_s,
            motor_j: result.energy.motor_kwh * kwh,
            recuperated_j: result.energy.recuperated_kwh * kwh,
            square_w2s,
            idle_j: idle_w * idle_s,
            idle_s,
            run_fixed_w: vehicle.battery_base_load_w + scenario.aux_total_w(),
            run_eta: vehicle.electric_path_efficiency,
            windows: windows(test, trace, cycle_start_s, WINDOW_S),
            steps: steps(test, trace, cycle_start_s, WINDOW_S),
            step_s: dt,
            run_rec_limit_w: vehicle.max_recuperation_power_kw * 1e3,
            plausibility,
        }
    }

    /// The same input with recuperation limited to `limit_w` instead of the run's limit.
    pub fn with_recuperation_limit(&self, limit_w: f64) -> FitInput {
        let mut out = self.clone();
        if self.steps.is_empty() {
            return out;
        }
        let dt = self.step_s;
        let mut motor = vec![0.0; self.windows_len()];
        let mut rec = vec![0.0; motor.len()];
        let mut square = vec![0.0; motor.len()];
        let (mut rec_j, mut square_w2s) = (0.0, 0.0);
        for &(w, m, braking) in &self.steps {
            let r = braking.min(limit_w);
            motor[w] += m * dt;
            rec[w] += r * dt;
            square[w] += (m * m + r * r) * dt;
            rec_j += r * dt;
            square_w2s += (m * m + r * r) * dt;
        }
        out.recuperated_j = rec_j;
        out.square_w2s = square_w2s;
        out.run_rec_limit_w = limit_w;
        for w in out.windows.iter_mut() {
            w.motor_w = motor[w.index] / w.dt_s;
            w.recuperated_w = rec[w.index] / w.dt_s;
            w.square_w2 = square[w.index] / w.dt_s;
        }
        out
    }

    fn windows_len(&self) -> usize {
        self.windows.last().map(|w| w.index + 1).unwrap_or(0).max(self.steps.iter().map(|s| s.0 + 1).max().unwrap_or(0))
    }

    /// AVM battery energy for the parameters, J (the extended Eq. 10 integrated; exact while
    /// the SoC stays inside (0, 1)).
    pub fn battery_j(&self, p: &Params) -> f64 {
        self.duration_s * p.standstill_w + self.motor_j / p.eta_traction - self.recuperated_j * p.eta_recuperation
            + p.quadratic_per_w() * self.square_w2s
    }

    /// Root mean square of the window power residuals for the parameters, W.
    pub fn power_rms_w(&self, p: &Params) -> f64 {
        let (mut sum, mut time) = (0.0, 0.0);
        for w in &self.windows {
            let model = p.standstill_w + w.motor_w / p.eta_traction - w.recuperated_w * p.eta_recuperation
                + p.quadratic_per_w() * w.square_w2;
            sum += (w.measured_w - model).powi(2) * w.dt_s;
            time += w.dt_s;
        }
        if time > 0.0 { (sum / time).sqrt() } else { f64::NAN }
    }
}

/// The test's measured power and the AVM trace's powers averaged over windows of `window_s`
/// from the cycle's start. The trace holds one value per step (constant over the step); the
/// measured power is integrated by trapezoids between the test's samples.
pub fn windows(test: &D3Test, trace: &crate::model::Trace, cycle_start_s: f64, window_s: f64) -> Vec<Window> {
    let index = |t: f64| ((t - cycle_start_s) / window_s + 1e-9).floor().max(0.0) as usize;
    let end = test.time_s.last().copied().unwrap_or(cycle_start_s);
    let n = index(end) + 1;
    let mut acc = vec![[0.0f64; 5]; n];
    let power = test.battery_power_w();
    for k in 1..test.time_s.len() {
        let dt = test.time_s[k] - test.time_s[k - 1];
        let w = &mut acc[index(test.time_s[k - 1]).min(n - 1)];
        w[0] += dt;
        w[1] += 0.5 * (power[k] + power[k - 1]) * dt;
    }
    let dt = if trace.time_s.len() > 1 { trace.time_s[1] - trace.time_s[0] } else { 0.1 };
    for k in 0..trace.time_s.len() {
        let w = &mut acc[index(trace.time_s[k] + cycle_start_s).min(n - 1)];
        let (m, r) = (trace.motor_power_w[k], trace.recuperation_power_w[k]);
        w[2] += m * dt;
        w[3] += r * dt;
        w[4] += (m * m + r * r) * dt;
    }
    acc.into_iter()
        .enumerate()
        .filter(|(_, w)| w[0] > 0.0)
        .map(|(index, w)| Window {
            index,
            dt_s: w[0],
            measured_w: w[1] / w[0],
            motor_w: w[2] / w[0],
            recuperated_w: w[3] / w[0],
            square_w2: w[4] / w[0],
        })
        .collect()
}

/// Per AVM step: the window it falls in, its traction power and its wheel braking power, W.
pub fn steps(test: &D3Test, trace: &crate::model::Trace, cycle_start_s: f64, window_s: f64) -> Vec<(usize, f64, f64)> {
    let end = test.time_s.last().copied().unwrap_or(cycle_start_s);
    let last = ((end - cycle_start_s) / window_s + 1e-9).floor().max(0.0) as usize;
    (0..trace.time_s.len())
        .map(|k| {
            let w = ((trace.time_s[k] / window_s) + 1e-9).floor().max(0.0) as usize;
            (w.min(last), trace.motor_power_w[k], (-trace.wheel_power_w[k]).max(0.0))
        })
        .collect()
}

/// The four electrical parameters of the extended Eq. 10.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Standstill battery power P_0 = P_td/η_t, W.
    pub standstill_w: f64,
    pub eta_traction: f64,
    pub eta_recuperation: f64,
    /// q, W of loss per kW² of power.
    pub quadratic_w_per_kw2: f64,
}

impl Params {
    /// q in 1/W.
    pub fn quadratic_per_w(&self) -> f64 {
        self.quadratic_w_per_kw2 * 1e-6
    }
}

/// Which end of its range a parameter stopped at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    Lower,
    Upper,
}

impl Bound {
    pub fn as_str(self) -> &'static str {
        match self {
            Bound::Lower => "lower",
            Bound::Upper => "upper",
        }
    }
}

/// One fitted (or fixed) parameter with its range.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedParameter {
    /// Key in the CSV and messages (`eta_traction`).
    pub key: &'static str,
    /// Name on the page.
    pub label: &'static str,
    pub unit: &'static str,
    pub value: f64,
    pub lower: f64,
    pub upper: f64,
    /// False when the method holds the parameter (tied to another or fixed).
    pub fitted: bool,
    pub at_bound: Option<Bound>,
    /// Physical reason when at a bound.
    pub reason: Option<String>,
    /// True for the lower bound 0 of an optional loss term: the fit switched the term off,
    /// which leaves the thesis's own Eq. 10 and does not make the calibration doubtful.
    pub term_off: bool,
}

/// The fit's residual on one fit test.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual {
    pub id: String,
    pub cycle: String,
    pub measured_wh: f64,
    pub fitted_wh: f64,
    pub error_pct: f64,
    /// RMS of the window power residuals, W.
    pub power_rms_w: f64,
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
    /// Fitted traction efficiency η_t (= η_ep of the calibrated vehicle).
    pub electric_path_efficiency: f64,
    /// Fitted recuperation efficiency η_r.
    pub recuperation_efficiency: f64,
    /// Fitted loss growing with the square of the power, W per kW².
    pub quadratic_loss_w_per_kw2: f64,
    /// Fitted time-dependent load P_td (P_Bat,0 + P_aux), W.
    pub time_dependent_load_w: f64,
    /// Recuperation limit, kW (fitted by the series method, else the vehicle's).
    pub recuperation_limit_kw: f64,
    /// Root mean square of the fit tests' relative energy errors at the optimum, %.
    pub fit_rms_error_pct: f64,
    /// Every parameter with its range and bound status.
    pub parameters: Vec<FittedParameter>,
    /// Residuals per fit test.
    pub residuals: Vec<Residual>,
}

impl Calibration {
    /// The parameters that ended on a bound (an optional term switched off does not count).
    pub fn at_bound(&self) -> Vec<&FittedParameter> {
        self.parameters.iter().filter(|p| p.fitted && p.at_bound.is_some() && !p.term_off).collect()
    }

    /// `ok` or `at_bound`.
    pub fn status(&self) -> &'static str {
        if self.at_bound().is_empty() { "ok" } else { "at_bound" }
    }

    /// `key=value@bound` of each parameter at a bound, `;`-separated (empty when none).
    pub fn bound_summary(&self) -> String {
        self.at_bound()
            .iter()
            .map(|p| format!("{}={}@{}", p.key, fmt_value(p.value), p.at_bound.map(Bound::as_str).unwrap_or("")))
            .collect::<Vec<_>>()
            .join(";")
    }

    /// The parameters as the model's.
    pub fn params(&self) -> Params {
        Params {
            standstill_w: self.time_dependent_load_w / self.electric_path_efficiency,
            eta_traction: self.electric_path_efficiency,
            eta_recuperation: self.recuperation_efficiency,
            quadratic_w_per_kw2: self.quadratic_loss_w_per_kw2,
        }
    }

    /// The calibrated vehicle and scenario: fitted electrical parameters, auxiliaries off.
    pub fn apply(&self, vehicle: &Vehicle, scenario: &Scenario) -> (Vehicle, Scenario) {
        let mut vehicle = vehicle.clone();
        vehicle.name = format!("{}-calibrated", vehicle.name);
        vehicle.description = format!(
            "{} with the electrical path fitted on {} (routes2report validate, method {})",
            vehicle.description,
            self.fit_tests.join(", "),
            self.method
        );
        vehicle.electric_path_efficiency = self.electric_path_efficiency;
        vehicle.battery_base_load_w = self.time_dependent_load_w;
        if self.method == FitMethod::Series {
            vehicle.recuperation_efficiency = Some(self.recuperation_efficiency);
            vehicle.quadratic_loss_w_per_kw2 = self.quadratic_loss_w_per_kw2;
            vehicle.max_recuperation_power_kw = self.recuperation_limit_kw;
        }
        let mut scenario = scenario.clone();
        scenario.name = format!("{}-calibrated", scenario.name);
        scenario.small_consumers_w = 0.0;
        scenario.air_conditioning_w = 0.0;
        scenario.big_consumers_w = 0.0;
        (vehicle, scenario)
    }
}

fn fmt_value(v: f64) -> String {
    let text = format!("{v:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    text.to_string()
}

/// Ranges of the parameters: physical limits, not plausible values (a fit that needs more is
/// reported, not hidden).
pub const ETA_MIN: f64 = 0.5;
pub const ETA_MAX: f64 = 1.0;
const ETA_STEP: f64 = 1e-4;
/// Highest time-dependent load / standstill power a fit may find, W.
pub const MAX_LOAD_W: f64 = 5000.0;
/// Highest quadratic loss, W per kW² (5 W/kW² is a 25 % loss at 50 kW).
pub const MAX_QUADRATIC_W_PER_KW2: f64 = 5.0;

/// Sums of the fit tests' checks, for the reasons.
struct Balance {
    km: f64,
    wheel_traction_j: f64,
    measured_traction_j: f64,
    recuperable_j: f64,
    measured_recuperation_j: f64,
    standstill_w: Option<f64>,
}

impl Balance {
    fn of(inputs: &[FitInput]) -> Balance {
        let sum = |f: fn(&Plausibility) -> f64| inputs.iter().map(|i| f(&i.plausibility)).sum::<f64>();
        let idle_s: f64 = inputs.iter().map(|i| i.idle_s).sum();
        Balance {
            km: sum(|p| p.distance_km).max(1e-9),
            wheel_traction_j: sum(|p| p.wheel_traction_j),
            measured_traction_j: sum(|p| p.measured_traction_j),
            recuperable_j: sum(|p| p.recuperable_j),
            measured_recuperation_j: sum(|p| p.measured_recuperation_j),
            standstill_w: (idle_s > 0.0).then(|| inputs.iter().map(|i| i.idle_j).sum::<f64>() / idle_s),
        }
    }

    fn wh_km(&self, j: f64) -> String {
        format!("{:.1} Wh/km", j / 3600.0 / self.km)
    }

    fn share(a: f64, b: f64) -> String {
        if b.abs() > 0.0 { format!("{:.0} %", 100.0 * a / b) } else { "-".into() }
    }

    /// The physical reason for `key` ending at `bound`.
    fn reason(&self, key: &str, bound: Bound) -> String {
        let traction = format!(
            "the wheel work to drive the fit traces with the vehicle's road load and mass is {} against {} measured battery traction energy ({})",
            self.wh_km(self.wheel_traction_j),
            self.wh_km(self.measured_traction_j),
            Self::share(self.wheel_traction_j, self.measured_traction_j)
        );
        let recuperation = format!(
            "the measured recuperated energy is {} against {} of braking work within the recuperation limit ({})",
            self.wh_km(self.measured_recuperation_j),
            self.wh_km(self.recuperable_j),
            Self::share(self.measured_recuperation_j, self.recuperable_j)
        );
        let standstill = self.standstill_w.map(|w| format!("{w:.0} W")).unwrap_or_else(|| "not measured".into());
        match (key, bound) {
            ("eta_traction" | "eta_ep", Bound::Upper) => format!(
                "no drivetrain losses are left to fit: {traction}; the road-load coefficients or the test mass overstate the car, or the battery channels read low"
            ),
            ("eta_traction" | "eta_ep", Bound::Lower) => format!(
                "the drivetrain would lose more than half of the battery's energy: {traction}; the road load or the test mass look too low, or the battery channels read high"
            ),
            ("eta_recuperation", Bound::Upper) => format!(
                "the battery takes in at least as much as the model can brake electrically: {recuperation}; the recuperation limit or the braking work look too low"
            ),
            ("eta_recuperation", Bound::Lower) => {
                if self.recuperable_j <= 0.0 {
                    "the fit traces hold no braking within the recuperation limit: η_r cannot be fitted".to_string()
                } else {
                    format!(
                        "the car recuperates less than half of what the model lets it: {recuperation}; friction brakes or a lower recuperation limit than the vehicle file's"
                    )
                }
            }
            ("standstill_w" | "load_w", Bound::Lower) => format!(
                "the fit wants a negative time-dependent load (measured standstill power {standstill}): the other terms already overstate the energy"
            ),
            ("standstill_w" | "load_w", Bound::Upper) => format!(
                "the fit wants more than {MAX_LOAD_W} W of time-dependent load (measured standstill power {standstill}): the losses while driving are not those of the model"
            ),
            ("quadratic_w_per_kw2", Bound::Lower) => {
                "the data show no loss growing with the square of the power (a negative one would fit better): the term is off".to_string()
            }
            ("recuperation_limit_kw", Bound::Lower) => format!(
                "the car recuperates at most about {MIN_REC_LIMIT_KW} kW: {recuperation}"
            ),
            ("recuperation_limit_kw", Bound::Upper) => format!(
                "the battery takes in braking power up to the motor's power: {recuperation}"
            ),
            ("quadratic_w_per_kw2", Bound::Upper) => format!(
                "the losses grow faster with power than {MAX_QUADRATIC_W_PER_KW2} W/kW² allows: {traction}"
            ),
            _ => String::new(),
        }
    }
}

/// Fits the calibration on `inputs` (the fit tests only). Errors are reasons for the report.
/// `max_rec_limit_w` is the highest recuperation limit the series method may fit (the motor's
/// power).
pub fn fit(
    inputs: &[FitInput],
    fit_cycles: &[String],
    method: FitMethod,
    max_rec_limit_w: f64,
) -> std::result::Result<Calibration, String> {
    if inputs.is_empty() {
        return Err("no fit tests".into());
    }
    let idle_j: f64 = inputs.iter().map(|i| i.idle_j).sum();
    let idle_s: f64 = inputs.iter().map(|i| i.idle_s).sum();
    let idle_w = if idle_s > 0.0 { idle_j / idle_s } else { f64::NAN };
    let balance = Balance::of(inputs);
    let run_limit_w = inputs[0].run_rec_limit_w;
    let (params, limit_w, parameters) = match method {
        FitMethod::Series => fit_series(inputs, max_rec_limit_w)?,
        FitMethod::Energy | FitMethod::Idle => {
            let (params, parameters) = fit_totals(inputs, method, idle_w, idle_s)?;
            (params, run_limit_w, parameters)
        }
    };
    let adjusted: Vec<FitInput> = if limit_w != run_limit_w {
        inputs.iter().map(|i| i.with_recuperation_limit(limit_w)).collect()
    } else {
        inputs.to_vec()
    };
    let inputs = adjusted.as_slice();
    let parameters = parameters
        .into_iter()
        .map(|mut p| {
            if p.fitted
                && let Some(bound) = p.at_bound
            {
                p.reason = Some(balance.reason(p.key, bound));
                p.term_off = p.key == "quadratic_w_per_kw2" && bound == Bound::Lower;
            }
            p
        })
        .collect();
    let residuals: Vec<Residual> = inputs
        .iter()
        .map(|i| {
            let fitted = i.battery_j(&params);
            Residual {
                id: i.id.clone(),
                cycle: i.cycle.clone(),
                measured_wh: i.measured_j / 3600.0,
                fitted_wh: fitted / 3600.0,
                error_pct: (fitted - i.measured_j) / i.measured_j * 100.0,
                power_rms_w: i.power_rms_w(&params),
            }
        })
        .collect();
    let rms = (residuals.iter().map(|r| r.error_pct.powi(2)).sum::<f64>() / residuals.len() as f64).sqrt();
    if !rms.is_finite() {
        return Err("the fit did not converge (non-finite energies)".into());
    }
    Ok(Calibration {
        method,
        fit_cycles: fit_cycles.to_vec(),
        fit_tests: inputs.iter().map(|i| format!("{} ({})", i.id, i.cycle)).collect(),
        idle_power_w: idle_w,
        idle_time_s: idle_s,
        electric_path_efficiency: params.eta_traction,
        recuperation_efficiency: params.eta_recuperation,
        quadratic_loss_w_per_kw2: params.quadratic_w_per_kw2,
        time_dependent_load_w: params.standstill_w * params.eta_traction,
        recuperation_limit_kw: limit_w * 1e-3,
        fit_rms_error_pct: rms,
        parameters,
        residuals,
    })
}

/// Where `value` sits in `[lower, upper]` (within a relative tolerance).
fn bound_of(value: f64, lower: f64, upper: f64) -> Option<Bound> {
    let tol = 1e-9 * (upper - lower).abs().max(1.0);
    if value <= lower + tol {
        Some(Bound::Lower)
    } else if value >= upper - tol {
        Some(Bound::Upper)
    } else {
        None
    }
}

fn parameter(
    key: &'static str,
    label: &'static str,
    unit: &'static str,
    value: f64,
    range: (f64, f64),
    fitted: bool,
) -> FittedParameter {
    FittedParameter {
        key,
        label,
        unit,
        value,
        lower: range.0,
        upper: range.1,
        fitted,
        at_bound: if fitted { bound_of(value, range.0, range.1) } else { None },
        reason: None,
        term_off: false,
    }
}

/// The `series` method: bounded linear least squares in c = (P_0, 1/η_t, η_r, q) of
/// `P_meas ≈ c0 + c1 P_EM − c2 P_rec + c3 (P_EM² + P_rec²)` over the windows of all fit tests.
/// The recuperation limit is scanned in 1 kW steps from [`MIN_REC_LIMIT_KW`] to the motor
/// power (braking power does not depend on the electrical path, so each limit only re-sums the
/// windows); the limit with the smallest objective wins.
fn fit_series(
    inputs: &[FitInput],
    max_rec_limit_w: f64,
) -> std::result::Result<(Params, f64, Vec<FittedParameter>), String> {
    let lowest = MIN_REC_LIMIT_KW * 1e3;
    let highest = max_rec_limit_w.max(lowest);
    if inputs.iter().all(|i| i.steps.is_empty()) {
        // No per-step braking power (inputs made without a model run): the limit stays as given.
        let (c, _) = bounded_least_squares(inputs).ok_or_else(|| "the series fit found no solution".to_string())?;
        let params = params_of(&c);
        let limit = inputs[0].run_rec_limit_w;
        let mut parameters = series_parameters(&params);
        parameters.push(parameter(
            "recuperation_limit_kw",
            "recuperation limit P_rec,max",
            "kW",
            limit * 1e-3,
            (MIN_REC_LIMIT_KW, highest * 1e-3),
            false,
        ));
        return Ok((params, limit, parameters));
    }
    let steps = ((highest - lowest) / 1e3).floor() as usize;
    let mut best: Option<([f64; 4], f64, f64)> = None;
    for k in 0..=steps {
        let limit = if k == steps { highest } else { lowest + k as f64 * 1e3 };
        let adjusted: Vec<FitInput> = inputs.iter().map(|i| i.with_recuperation_limit(limit)).collect();
        if let Some((c, value)) = bounded_least_squares(&adjusted)
            && best.as_ref().is_none_or(|(_, v, _)| value < *v)
        {
            best = Some((c, value, limit));
        }
    }
    let (c, _, limit) = best.ok_or_else(|| "the series fit found no solution".to_string())?;
    let params = params_of(&c);
    let mut parameters = series_parameters(&params);
    parameters.push(parameter(
        "recuperation_limit_kw",
        "recuperation limit P_rec,max",
        "kW",
        limit * 1e-3,
        (MIN_REC_LIMIT_KW, highest * 1e-3),
        true,
    ));
    Ok((params, limit, parameters))
}

/// The parameters from the scaled unknowns (P_0 in kW, 1/η_t, η_r, q in kW/kW²).
fn params_of(c: &[f64; 4]) -> Params {
    Params {
        standstill_w: c[0] * 1e3,
        eta_traction: 1.0 / c[1],
        eta_recuperation: c[2],
        quadratic_w_per_kw2: c[3] * 1e3,
    }
}

/// Lowest recuperation limit the series fit tries, kW.
pub const MIN_REC_LIMIT_KW: f64 = 5.0;
/// Weight of the fit tests' relative energy errors against the power residuals (kW², per test):
/// a 1 % energy error costs as much as a 0.32 kW RMS power residual, so the totals are met
/// closely and the time series decides how they split into the terms.
pub const TOTAL_WEIGHT: f64 = 1000.0;

/// Bounded linear least squares over one set of windows; the solution and the objective.
fn bounded_least_squares(inputs: &[FitInput]) -> Option<([f64; 4], f64)> {
    // Normal equations, each test weighted by 1 / its duration (equal weight per test);
    // columns scaled to kW so that they are well conditioned.
    let mut eq = NormalEquations::<4>::default();
    for input in inputs {
        // The test's energy total as one more row, relative to the measured energy.
        if input.measured_j.abs() > 0.0 && TOTAL_WEIGHT > 0.0 {
            let m = input.measured_j;
            let x =
                [input.duration_s * 1e3 / m, input.motor_j / m, -input.recuperated_j / m, input.square_w2s * 1e-3 / m];
            eq.add(TOTAL_WEIGHT, &x, 1.0);
        }
        let total: f64 = input.windows.iter().map(|w| w.dt_s).sum();
        if total <= 0.0 {
            continue;
        }
        for w in &input.windows {
            let x = [1.0, w.motor_w * 1e-3, -w.recuperated_w * 1e-3, w.square_w2 * 1e-6];
            eq.add(w.dt_s / total, &x, w.measured_w * 1e-3);
        }
    }
    // Bounds in the scaled unknowns: P_0 in kW, 1/η_t, η_r, and q in kW/kW² (its column is
    // W² x 1e-6 = kW², so q x P_kW² gives kW).
    let lower = [0.0, 1.0 / ETA_MAX, ETA_MIN, 0.0];
    let upper = [MAX_LOAD_W * 1e-3, 1.0 / ETA_MIN, ETA_MAX, MAX_QUADRATIC_W_PER_KW2 * 1e-3];
    eq.minimise(&lower, &upper)
}

fn series_parameters(params: &Params) -> Vec<FittedParameter> {
    vec![
        parameter(
            "standstill_w",
            "standstill battery power P_0 = P_td/η_t",
            "W",
            params.standstill_w,
            (0.0, MAX_LOAD_W),
            true,
        ),
        parameter("eta_traction", "traction efficiency η_t (η_ep)", "", params.eta_traction, (ETA_MIN, ETA_MAX), true),
        parameter(
            "eta_recuperation",
            "recuperation efficiency η_r",
            "",
            params.eta_recuperation,
            (ETA_MIN, ETA_MAX),
            true,
        ),
        parameter(
            "quadratic_w_per_kw2",
            "loss growing with the square of the power q",
            "W/kW²",
            params.quadratic_w_per_kw2,
            (0.0, MAX_QUADRATIC_W_PER_KW2),
            true,
        ),
    ]
}

/// The `energy` and `idle` methods: one η for traction and recuperation, no quadratic term.
fn fit_totals(
    inputs: &[FitInput],
    method: FitMethod,
    idle_w: f64,
    idle_s: f64,
) -> std::result::Result<(Params, Vec<FittedParameter>), String> {
    match method {
        FitMethod::Idle if idle_s <= 0.0 => {
            return Err(
                "the fit tests never stand still: the idle method cannot measure the time-dependent load".into()
            );
        }
        FitMethod::Energy if inputs.len() < 2 => {
            return Err(format!(
                "the energy method fits two parameters and needs at least two fit tests, found {} (use --fit-method series or idle)",
                inputs.len()
            ));
        }
        _ => {}
    }
    // The load for a given η, per method.
    let load_for = |eta: f64| -> f64 {
        match method {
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
            _ => eta * idle_w,
        }
    };
    let params_for = |eta: f64| Params {
        standstill_w: load_for(eta) / eta,
        eta_traction: eta,
        eta_recuperation: eta,
        quadratic_w_per_kw2: 0.0,
    };
    let objective = |eta: f64| -> f64 {
        let p = params_for(eta);
        inputs.iter().map(|i| ((i.battery_j(&p) - i.measured_j) / i.measured_j).powi(2)).sum::<f64>()
    };
    let steps = ((ETA_MAX - ETA_MIN) / ETA_STEP).round() as usize;
    let (best_eta, best_value) = (0..=steps)
        .map(|k| ETA_MIN + k as f64 * ETA_STEP)
        .map(|eta| (eta, objective(eta)))
        .fold((ETA_MAX, f64::INFINITY), |best, cur| if cur.1 < best.1 { cur } else { best });
    if !best_value.is_finite() {
        return Err("the fit did not converge (non-finite energies)".into());
    }
    let params = params_for(best_eta);
    let load = load_for(best_eta);
    let parameters = vec![
        parameter(
            "eta_ep",
            "electric-path efficiency η_ep (traction and recuperation)",
            "",
            best_eta,
            (ETA_MIN, ETA_MAX),
            true,
        ),
        parameter(
            "load_w",
            "time-dependent load P_td = P_Bat,0 + P_aux",
            "W",
            load,
            (0.0, MAX_LOAD_W),
            method == FitMethod::Energy,
        ),
    ];
    Ok((params, parameters))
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
            square_w2s: 0.0,
            idle_j: 200.0 * 100.0,
            idle_s: 100.0,
            run_fixed_w: 0.0,
            run_eta: 0.85,
            windows: Vec::new(),
            steps: Vec::new(),
            step_s: 0.1,
            run_rec_limit_w: 20e3,
            plausibility: Plausibility { distance_km: 1.0, ..Plausibility::default() },
        }
    }

    fn single(eta: f64, load_w: f64) -> Params {
        Params { standstill_w: load_w / eta, eta_traction: eta, eta_recuperation: eta, quadratic_w_per_kw2: 0.0 }
    }

    #[test]
    fn recovers_a_known_efficiency() {
        // Data made with η = 0.9 and P_idle = 200 W (P_td = 180 W).
        let make = |t: f64, m: f64, r: f64| {
            let mut i = input(0.0, t, m, r);
            i.measured_j = i.battery_j(&single(0.9, 180.0));
            i
        };
        let inputs = vec![make(1000.0, 4e6, 1e6), make(800.0, 6e6, 0.5e6)];
        for method in [FitMethod::Idle, FitMethod::Energy] {
            let cal = fit(&inputs, &["A".into()], method, 20e3).unwrap();
            assert!((cal.electric_path_efficiency - 0.9).abs() < 2e-4, "{method}: {}", cal.electric_path_efficiency);
            assert!((cal.time_dependent_load_w - 180.0).abs() < 0.5, "{method}: {}", cal.time_dependent_load_w);
            assert!(cal.fit_rms_error_pct < 0.01, "{method}");
            assert_eq!(cal.status(), "ok", "{method}: {:?}", cal.parameters);
        }
    }

    #[test]
    fn energy_method_finds_a_load_the_idle_power_does_not_show() {
        // Made with η = 0.9 and P_td = 500 W while the standstill power says 200 W.
        let make = |t: f64, m: f64, r: f64| {
            let mut i = input(0.0, t, m, r);
            i.measured_j = i.battery_j(&single(0.9, 500.0));
            i
        };
        let inputs = vec![make(1000.0, 4e6, 1e6), make(800.0, 6e6, 0.5e6)];
        let cal = fit(&inputs, &[], FitMethod::Energy, 20e3).unwrap();
        assert!((cal.electric_path_efficiency - 0.9).abs() < 2e-4, "{}", cal.electric_path_efficiency);
        assert!((cal.time_dependent_load_w - 500.0).abs() < 0.5, "{}", cal.time_dependent_load_w);
        let idle = fit(&inputs, &[], FitMethod::Idle, 20e3).unwrap();
        assert!(idle.fit_rms_error_pct > 0.1, "{}", idle.fit_rms_error_pct);
        assert!(fit(&inputs[..1], &[], FitMethod::Energy, 20e3).unwrap_err().contains("two fit tests"));
    }

    #[test]
    fn an_efficiency_above_one_stops_at_the_bound_with_a_reason() {
        // Measured energy below the traction work: the fit wants η > 1.
        let make = |t: f64, m: f64, r: f64| {
            let mut i = input(0.0, t, m, r);
            i.measured_j = i.battery_j(&single(1.2, 100.0));
            i.plausibility.wheel_traction_j = m;
            i.plausibility.measured_traction_j = 0.8 * m;
            i
        };
        let inputs = vec![make(1000.0, 4e6, 1e6), make(800.0, 6e6, 0.5e6)];
        let cal = fit(&inputs, &[], FitMethod::Energy, 20e3).unwrap();
        assert_eq!(cal.status(), "at_bound");
        let at = cal.at_bound();
        assert_eq!(at[0].key, "eta_ep");
        assert_eq!(at[0].at_bound, Some(Bound::Upper));
        let reason = at[0].reason.as_deref().unwrap();
        assert!(reason.contains("wheel work") && reason.contains("125 %"), "{reason}");
        assert!(cal.bound_summary().starts_with("eta_ep=1@upper"), "{}", cal.bound_summary());
    }

    #[test]
    fn series_fit_recovers_four_parameters_from_one_test() {
        // Windows of a made-up drive with P_0 = 400 W, η_t 0.88, η_r 0.84, q 0.8 W/kW².
        let truth =
            Params { standstill_w: 400.0, eta_traction: 0.88, eta_recuperation: 0.84, quadratic_w_per_kw2: 0.8 };
        let mut i = input(0.0, 0.0, 0.0, 0.0);
        for k in 0..3000 {
            let phase = k as f64 * 0.013;
            let m = (30_000.0 * phase.sin()).max(0.0) * (1.0 + 0.5 * (3.1 * phase).cos());
            let r = (-18_000.0 * phase.sin()).max(0.0);
            let w =
                Window { index: k, dt_s: 1.0, measured_w: 0.0, motor_w: m, recuperated_w: r, square_w2: m * m + r * r };
            let measured = truth.standstill_w + m / truth.eta_traction - r * truth.eta_recuperation
                + truth.quadratic_per_w() * w.square_w2;
            i.windows.push(Window { measured_w: measured, ..w });
            i.duration_s += 1.0;
            i.motor_j += m;
            i.recuperated_j += r;
            i.square_w2s += w.square_w2;
        }
        i.measured_j = i.battery_j(&truth);
        let cal = fit(&[i], &[], FitMethod::Series, 20e3).unwrap();
        let p = cal.params();
        assert!((p.standstill_w - 400.0).abs() < 1e-3, "{p:?}");
        assert!((p.eta_traction - 0.88).abs() < 1e-8, "{p:?}");
        assert!((p.eta_recuperation - 0.84).abs() < 1e-8, "{p:?}");
        assert!((p.quadratic_w_per_kw2 - 0.8).abs() < 1e-6, "{p:?}");
        assert_eq!(cal.status(), "ok");
        assert!(cal.residuals[0].error_pct.abs() < 1e-9 && cal.residuals[0].power_rms_w < 1e-6);
    }

    #[test]
    fn no_standstill_is_an_explained_failure() {
        let mut i = input(1e6, 100.0, 1e6, 0.0);
        i.idle_s = 0.0;
        assert!(fit(&[i], &[], FitMethod::Idle, 20e3).unwrap_err().contains("stand still"));
    }
}
