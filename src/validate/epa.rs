//! The fuel model of an EPA test vehicle, fitted on its own certification tests, and its check
//! across a whole list (`validate --epa`).
//!
//! The AVM in `ice` mode under test-cycle conditions (the conditions `simulate --cycle NAME`
//! uses) burns, over a drive, `m0 T + b_e Σ P (1 + k P / P_rated) dt`: thesis Eq. 9 with the
//! engine power P (traction plus the 350 W small consumers) and, when k > 0, a specific
//! consumption that rises with the engine's power. The engine's power series does not depend on
//! the fuel parameters, so one run per test phase gives the features T, Σ P dt and Σ P² dt,
//! and the fit is linear least squares in m0 and b_e on the relative error of each fit test's
//! l/100 km (each test weighted alike), m0 bounded at 0.
//!
//! Forms ([`Form`]):
//! - `thesis`: k = 0, every FTP bag fitted alike (bag 1's cold start included, as Eq. 9 knows
//!   no cold engine);
//! - `extended`: the cold start of FTP bag 1 gets its own term (the extra fuel of bag 1 over
//!   the same 505 s driven hot, bag 3: a fuel mass per cold start, fitted on bag 1 only, so the
//!   warm parameters come from the warm bags), and k = [`RISE_AT_RATED_POWER`], one constant
//!   for every car (a per-car k from three warm tests scatters from -4 to +10 over the list).
//!
//! Fit sets ([`FitSet`]): `ftp` (the FTP bags alone; HWFET and US06 are hold-out tests) and
//! `ftp+hwfet` (what `vehicles from-epa` writes; US06 is the hold-out test). Never per cycle.

use rayon::prelude::*;

use crate::cycle::{Cycle, DriveKind};
use crate::epa::{Procedure, TestFuel, TestVehicle};
use crate::error::{Error, Result};
use crate::model::{Mode, Recorder, StepRecord, avm};
use crate::scenario::Scenario;
use crate::vehicle::{Powertrain, Vehicle};

/// The rise of b_e at the rated power of the `extended` form: chosen on the list as the value
/// with which the warm-phase analogue of an unseen, more dynamic cycle comes out unbiased
/// (fitted on FTP bag 2 and HWFET, predicting the faster bag 3: median error −0.8 % with
/// k = 0, −0.2 % with 0.5, +0.4 % with 1.0, 2011 gasoline cars of the 2013 and 2016 lists).
pub const RISE_AT_RATED_POWER: f64 = 0.5;

/// The share of the wheel's braking energy an `extended` hybrid or plug-in gets back as engine
/// work in `ice` mode (its charge-sustaining tests recuperate; `ice` mode cannot). Chosen on the
/// lists' hybrids as the share with which the FTP bags predict their HWFET without bias in a
/// kinematic estimate (median error −14 % with 0, −4 % with 0.3, −0.2 % with 0.4, +3 % with
/// 0.5; 134 hybrids), so for hybrids the HWFET is no independent hold-out, US06 is. In the
/// AVM: HWFET from the FTP bags, 157 hybrids and plug-ins of both lists, p90 |error| 36-39 %
/// without it, 26-27 % with it.
pub const HYBRID_RECUPERATION_SHARE: f64 = 0.4;

/// Litres per US gallon (exact) and metres per mile (exact).
pub const L_PER_GALLON: f64 = 3.785411784;
pub const M_PER_MILE: f64 = 1609.344;

/// l/100 km from miles per gallon.
pub fn l_per_100km(mpg: f64) -> f64 {
    100.0 * L_PER_GALLON * 1000.0 / M_PER_MILE / mpg
}

/// A test the list reports, as this tool compares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TestKind {
    Bag1,
    Bag2,
    Bag3,
    Bag4,
    Hwfet,
    Us06,
}

impl TestKind {
    pub const ALL: [TestKind; 6] =
        [TestKind::Bag1, TestKind::Bag2, TestKind::Bag3, TestKind::Bag4, TestKind::Hwfet, TestKind::Us06];

    pub fn as_str(self) -> &'static str {
        match self {
            TestKind::Bag1 => "ftp-bag1",
            TestKind::Bag2 => "ftp-bag2",
            TestKind::Bag3 => "ftp-bag3",
            TestKind::Bag4 => "ftp-bag4",
            TestKind::Hwfet => "hwfet",
            TestKind::Us06 => "us06",
        }
    }

    /// The driven piece of schedule: bags 1 and 3 are UDDS 0-505 s, bags 2 and 4 505-1369 s.
    fn phase(self) -> usize {
        match self {
            TestKind::Bag1 | TestKind::Bag3 => 0,
            TestKind::Bag2 | TestKind::Bag4 => 1,
            TestKind::Hwfet => 2,
            TestKind::Us06 => 3,
        }
    }
}

/// A measured test: mean l/100 km over the list's repeats, with their lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    pub kind: TestKind,
    pub l_per_100km: f64,
    pub lines: Vec<u64>,
}

/// The vehicle's measured fuel tests in its test fuel (FTP bags, HWFET, US06).
pub fn measured_tests(tv: &TestVehicle) -> Vec<Measured> {
    let fuel = tv.fuel();
    let mut out: Vec<(TestKind, Vec<f64>, Vec<u64>)> = Vec::new();
    let mut add = |kind: TestKind, mpg: f64, line: u64| match out.iter_mut().find(|(k, _, _)| *k == kind) {
        Some((_, values, lines)) => {
            values.push(l_per_100km(mpg));
            lines.push(line);
        }
        None => out.push((kind, vec![l_per_100km(mpg)], vec![line])),
    };
    for row in tv.rows.iter().filter(|r| r.fuel == fuel && r.fe_unit.eq_ignore_ascii_case("mpg")) {
        match row.procedure {
            Procedure::Ftp => {
                let kinds = [TestKind::Bag1, TestKind::Bag2, TestKind::Bag3, TestKind::Bag4];
                for (kind, bag) in kinds.into_iter().zip(row.bags) {
                    if let Some(mpg) = bag {
                        add(kind, mpg, row.line);
                    }
                }
            }
            Procedure::Hwfet => row.fe.into_iter().for_each(|mpg| add(TestKind::Hwfet, mpg, row.line)),
            Procedure::Us06 => row.fe.into_iter().for_each(|mpg| add(TestKind::Us06, mpg, row.line)),
            _ => {}
        }
    }
    let mut tests: Vec<Measured> = out
        .into_iter()
        .map(|(kind, values, lines)| Measured {
            kind,
            l_per_100km: values.iter().sum::<f64>() / values.len() as f64,
            lines,
        })
        .collect();
    tests.sort_by_key(|m| m.kind);
    tests
}

/// The simulated phases: UDDS 0-505 s, UDDS 505-1369 s, HWFET, US06.
pub fn phase_cycles() -> [Cycle; 4] {
    let udds = Cycle::built_in("udds").expect("built-in UDDS");
    let piece = |name: &str, from: usize, to: usize| {
        let t0 = udds.time_s[from];
        let time: Vec<f64> = udds.time_s[from..=to].iter().map(|t| t - t0).collect();
        Cycle::new(name, "built-in UDDS", DriveKind::StandardCycle, time, udds.speed_mps[from..=to].to_vec())
            .expect("UDDS pieces are valid")
    };
    let bag_end = udds.time_s.iter().position(|&t| t >= 505.0).unwrap_or(udds.time_s.len() / 3);
    [
        piece("udds-0-505s", 0, bag_end),
        piece("udds-505s-end", bag_end, udds.time_s.len() - 1),
        Cycle::built_in("hwfet").expect("built-in HWFET"),
        Cycle::built_in("us06").expect("built-in US06"),
    ]
}

/// What the fuel of a run depends on: engine-running time, Σ P dt and Σ P² dt, distance.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Features {
    pub time_s: f64,
    pub engine_j: f64,
    pub engine_sq_j_w: f64,
    /// Σ max(0, −P_wheel) dt: the wheel's braking energy, J.
    pub braking_j: f64,
    pub distance_m: f64,
}

struct FeatureRecorder {
    dt_s: f64,
    features: Features,
}

impl Recorder<StepRecord> for FeatureRecorder {
    #[inline]
    fn record(&mut self, step: &StepRecord) {
        // `ice` mode under test-cycle conditions: the engine runs (and idles) every step.
        let p = step.engine_power_w;
        self.features.time_s += self.dt_s;
        self.features.engine_j += p * self.dt_s;
        self.features.engine_sq_j_w += p * p * self.dt_s;
        self.features.braking_j += (-step.wheel_power_w).max(0.0) * self.dt_s;
    }
}

/// Runs the vehicle in `ice` mode on each phase and collects its features.
pub fn phase_features(vehicle: &Vehicle, phases: &[Cycle], dt_s: f64) -> Result<Vec<Features>> {
    let scenario = Scenario::test_cycle();
    phases
        .iter()
        .map(|cycle| {
            let mut recorder = FeatureRecorder { dt_s, features: Features::default() };
            let result = avm::simulate_recorded(vehicle, &scenario, Mode::Ice, cycle, dt_s, &mut recorder)?;
            Ok(Features { distance_m: result.distance_km * 1e3, ..recorder.features })
        })
        .collect()
}

/// The model form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    Thesis,
    Extended,
}

impl Form {
    pub fn as_str(self) -> &'static str {
        match self {
            Form::Thesis => "thesis",
            Form::Extended => "extended",
        }
    }
    fn recuperation_share(self, vehicle: &Vehicle) -> f64 {
        let hybrid = vehicle.powertrain.is_some_and(|p| matches!(p, Powertrain::Hybrid | Powertrain::PlugIn));
        if self == Form::Extended && hybrid { HYBRID_RECUPERATION_SHARE } else { 0.0 }
    }
    fn rise(self) -> f64 {
        match self {
            Form::Thesis => 0.0,
            Form::Extended => RISE_AT_RATED_POWER,
        }
    }
}

/// The tests a fit uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitSet {
    Ftp,
    FtpHwfet,
}

impl FitSet {
    pub fn as_str(self) -> &'static str {
        match self {
            FitSet::Ftp => "ftp",
            FitSet::FtpHwfet => "ftp+hwfet",
        }
    }
    fn uses(self, kind: TestKind) -> bool {
        match kind {
            TestKind::Bag1 | TestKind::Bag2 | TestKind::Bag3 | TestKind::Bag4 => true,
            TestKind::Hwfet => self == FitSet::FtpHwfet,
            TestKind::Us06 => false,
        }
    }
}

/// The role of a test in a fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Fit,
    /// FTP bag 1 in the extended form: it sets the cold-start fuel alone (its residual is 0).
    ColdStart,
    Holdout,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Fit => "fit",
            Role::ColdStart => "cold-start",
            Role::Holdout => "holdout",
        }
    }
}

/// A measured test against the fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub kind: TestKind,
    pub role: Role,
    pub measured_l_per_100km: f64,
    pub simulated_l_per_100km: f64,
    pub error_pct: f64,
    pub lines: Vec<u64>,
}

/// A fitted fuel model (or why there is none).
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    pub form: Form,
    pub set: FitSet,
    /// `ok`, `at_bound` or `not_fitted`.
    pub status: &'static str,
    /// Why (at a bound, not fitted, hybrid caveats).
    pub reason: String,
    pub idle_fuel_l_per_h: f64,
    pub sfc_g_per_kwh: f64,
    pub rise_at_rated_power: f64,
    /// `ice_mode_recuperation_share` (hybrids and plug-ins in the extended form).
    pub recuperation_share: f64,
    /// Extra fuel of a cold start (FTP bag 1 over bag 3's phase driven warm), g.
    pub cold_start_g: f64,
    pub predictions: Vec<Prediction>,
}

impl Fit {
    fn not_fitted(form: Form, set: FitSet, reason: impl Into<String>) -> Fit {
        Fit {
            form,
            set,
            status: "not_fitted",
            reason: reason.into(),
            idle_fuel_l_per_h: f64::NAN,
            sfc_g_per_kwh: f64::NAN,
            rise_at_rated_power: form.rise(),
            recuperation_share: 0.0,
            cold_start_g: f64::NAN,
            predictions: Vec::new(),
        }
    }

    /// The vehicle with this fit's fuel parameters.
    pub fn apply(&self, vehicle: &Vehicle) -> Vehicle {
        let mut v = vehicle.clone();
        v.engine_idle_fuel_l_per_h = self.idle_fuel_l_per_h;
        v.specific_fuel_consumption_g_per_kwh = self.sfc_g_per_kwh;
        v.fuel_consumption_rise_at_rated_power = self.rise_at_rated_power;
        v.ice_mode_recuperation_share = self.recuperation_share;
        v
    }
}

/// Model l/100 km of a phase with m0 (kg/s) and b_e (kg/J): (m0 T + b_e X) / (ρ D).
fn predicted(f: &Features, x: f64, m0: f64, be: f64, density: f64) -> f64 {
    (m0 * f.time_s + be * x) / density / (f.distance_m / 1e3) * 100.0
}

/// Fits one form on one set of a vehicle's measured tests.
pub fn fit(vehicle: &Vehicle, measured: &[Measured], features: &[Features], form: Form, set: FitSet) -> Fit {
    let rise_per_w = form.rise() / (vehicle.engine_power_kw * 1e3);
    let density = vehicle.fuel_density_kg_per_l;
    let share = form.recuperation_share(vehicle);
    let x = |f: &Features| f.engine_j + rise_per_w * f.engine_sq_j_w - share * f.braking_j;
    let cold_apart = form == Form::Extended;
    let warm: Vec<&Measured> =
        measured.iter().filter(|m| set.uses(m.kind) && !(cold_apart && m.kind == TestKind::Bag1)).collect();
    let has = |k: TestKind| measured.iter().any(|m| m.kind == k);
    if !(has(TestKind::Bag1) && has(TestKind::Bag2) && has(TestKind::Bag3)) {
        return Fit::not_fitted(form, set, "no FTP test with bags 1-3 in the vehicle's test fuel");
    }
    if set == FitSet::FtpHwfet && !has(TestKind::Hwfet) {
        return Fit::not_fitted(form, set, "no HWFET test in the vehicle's test fuel");
    }
    // Rows of the relative-error least squares: [T, X] / (ρ D y/100) . [m0, be] = 1 (per km).
    let rows: Vec<[f64; 2]> = warm
        .iter()
        .map(|m| {
            let f = &features[m.kind.phase()];
            let scale = density * f.distance_m / 1e3 * m.l_per_100km / 100.0;
            [f.time_s / scale, x(f) / scale]
        })
        .collect();
    let (mut m0, mut be, mut reason) = solve_nonnegative_idle(&rows);
    let mut status = if reason.is_empty() { "ok" } else { "at_bound" };
    if !(be.is_finite() && be > 0.0) {
        return Fit::not_fitted(form, set, "the tests give no positive specific consumption");
    }
    let mut cold_g = 0.0;
    if cold_apart && let Some(bag1) = measured.iter().find(|m| m.kind == TestKind::Bag1) {
        let f = &features[0];
        let extra_kg = (bag1.l_per_100km - predicted(f, x(f), m0, be, density)) / 100.0 * f.distance_m / 1e3 * density;
        if extra_kg < 0.0 {
            status = "at_bound";
            reason =
                join(&reason, "cold-start fuel at its bound 0 (bag 1 used less than the warm model of bag 3's phase)");
        }
        cold_g = extra_kg.max(0.0) * 1e3;
    }
    if vehicle.powertrain.is_some_and(|p| matches!(p, Powertrain::Hybrid | Powertrain::PlugIn)) {
        reason = join(
            &reason,
            "hybrid: an ice-mode equivalent of the charge-sustaining tests (the engine's parameters include recuperation and engine-off)",
        );
    }
    if share > 0.0 {
        reason = join(
            &reason,
            &format!("{share} of the braking energy credited as engine work (ice_mode_recuperation_share)"),
        );
    }
    let predictions = measured
        .iter()
        .map(|m| {
            let f = &features[m.kind.phase()];
            let mut sim = predicted(f, x(f), m0, be, density);
            let role = if m.kind == TestKind::Bag1 && cold_apart {
                sim += cold_g / 1e3 / density / (f.distance_m / 1e3) * 100.0;
                Role::ColdStart
            } else if set.uses(m.kind) {
                Role::Fit
            } else {
                Role::Holdout
            };
            Prediction {
                kind: m.kind,
                role,
                measured_l_per_100km: m.l_per_100km,
                simulated_l_per_100km: sim,
                error_pct: (sim / m.l_per_100km - 1.0) * 100.0,
                lines: m.lines.clone(),
            }
        })
        .collect();
    m0 = m0.max(0.0);
    be = be.max(0.0);
    Fit {
        form,
        set,
        status,
        reason,
        idle_fuel_l_per_h: m0 / density * 3600.0,
        sfc_g_per_kwh: be * 3.6e9,
        rise_at_rated_power: form.rise(),
        recuperation_share: share,
        cold_start_g: if cold_apart { cold_g } else { 0.0 },
        predictions,
    }
}

fn join(a: &str, b: &str) -> String {
    if a.is_empty() { b.to_string() } else { format!("{a}; {b}") }
}

/// Least squares of rows . [m0, be] = 1 with m0 >= 0: the unconstrained solution, else m0 = 0
/// and be alone (with the reason).
fn solve_nonnegative_idle(rows: &[[f64; 2]]) -> (f64, f64, String) {
    let (mut s00, mut s01, mut s11, mut y0, mut y1) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in rows {
        s00 += r[0] * r[0];
        s01 += r[0] * r[1];
        s11 += r[1] * r[1];
        y0 += r[0];
        y1 += r[1];
    }
    let det = s00 * s11 - s01 * s01;
    if rows.len() >= 2 && det.abs() > 1e-12 * s00 * s11 {
        let m0 = (y0 * s11 - y1 * s01) / det;
        let be = (s00 * y1 - s01 * y0) / det;
        if m0 >= 0.0 {
            return (m0, be, String::new());
        }
    }
    (
        0.0,
        y1 / s11,
        "idle fuel at its bound 0 (the warm tests need no time-dependent fuel: an engine that stops, or b_e carries it)"
            .to_string(),
    )
}

/// One test vehicle's result over both forms and both fit sets.
#[derive(Debug, Clone)]
pub struct VehicleResult {
    pub id: String,
    pub config: String,
    pub label: String,
    pub make: String,
    pub model: String,
    pub year: String,
    pub powertrain: Powertrain,
    pub fuel: TestFuel,
    pub fits: Vec<Fit>,
}

/// Fits a test vehicle in every form and set (not fitted: the reason, for every pair).
pub fn check_vehicle(tv: &TestVehicle, phases: &[Cycle], dt_s: f64) -> VehicleResult {
    let r = tv.first();
    let fuel = tv.fuel();
    let powertrain = tv.powertrain();
    let pairs = [
        (Form::Thesis, FitSet::Ftp),
        (Form::Extended, FitSet::Ftp),
        (Form::Thesis, FitSet::FtpHwfet),
        (Form::Extended, FitSet::FtpHwfet),
    ];
    let fits = match prepare(tv, phases, dt_s) {
        Ok((vehicle, measured, features)) => {
            pairs.iter().map(|&(form, set)| fit(&vehicle, &measured, &features, form, set)).collect()
        }
        Err(reason) => pairs.iter().map(|&(form, set)| Fit::not_fitted(form, set, reason.clone())).collect(),
    };
    VehicleResult {
        id: tv.id.clone(),
        config: tv.config.clone(),
        label: tv.label(),
        make: r.make.clone(),
        model: r.model.clone(),
        year: r.model_year.clone(),
        powertrain,
        fuel,
        fits,
    }
}

type Prepared = (Vehicle, Vec<Measured>, Vec<Features>);

/// The base vehicle, its measured tests and phase features, or why it cannot be fitted.
fn prepare(tv: &TestVehicle, phases: &[Cycle], dt_s: f64) -> std::result::Result<Prepared, String> {
    match tv.fuel() {
        TestFuel::Gasoline | TestFuel::Diesel => {}
        TestFuel::Electricity => {
            return Err(
                "electric: the list's charge-depleting rows give an FE in \"MPG\" with no stated energy basis (wall or battery), no fuel to fit"
                    .into(),
            );
        }
        TestFuel::Other => return Err("test fuel not modelled (E85, CNG, LPG, hydrogen)".into()),
    }
    let vehicle = crate::epa::base_vehicle(tv, None).map_err(|e| e.to_string())?;
    let features = phase_features(&vehicle, phases, dt_s).map_err(|e| e.to_string())?;
    Ok((vehicle, measured_tests(tv), features))
}

/// Every vehicle of `vehicles` checked, in parallel, in their order.
pub fn check_all(vehicles: &[&TestVehicle], dt_s: f64) -> Vec<VehicleResult> {
    let phases = phase_cycles();
    vehicles.par_iter().map(|tv| check_vehicle(tv, &phases, dt_s)).collect()
}

/// The `ftp+hwfet` extended fit of one test vehicle as a vehicle (what `vehicles from-epa`
/// writes), with the fit; `electric` overrides the assumed battery and motor.
pub fn fitted_vehicle(tv: &TestVehicle, electric: Option<&Vehicle>, dt_s: f64) -> Result<(Vehicle, Fit)> {
    let source = &tv.first().source;
    let where_ = || format!("Test Vehicle ID {} configuration {}", tv.id, tv.config);
    match tv.fuel() {
        TestFuel::Gasoline | TestFuel::Diesel => {}
        other => {
            return Err(Error::input(
                source,
                where_(),
                format!(
                    "FTP or HWFET tests in gasoline or diesel (this vehicle's fuel tests are {}): only fuel models are fitted",
                    other.as_str()
                ),
            ));
        }
    }
    let base = crate::epa::base_vehicle(tv, electric)?;
    let features = phase_features(&base, &phase_cycles(), dt_s)?;
    let measured = measured_tests(tv);
    let fit = fit(&base, &measured, &features, Form::Extended, FitSet::FtpHwfet);
    if fit.status == "not_fitted" {
        return Err(Error::input(source, where_(), format!("tests a fuel model can be fitted on: {}", fit.reason)));
    }
    Ok((fit.apply(&base), fit))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::epa::TestRow;

    /// A made-up car whose "measurements" are the extended model's own output with known
    /// parameters: the fit must find them again.
    #[test]
    fn fit_recovers_known_parameters() {
        let mut ftp = TestRow::made_up("C1", "0", "Car", Procedure::Ftp, TestFuel::Gasoline);
        let mut hw = TestRow::made_up("C1", "0", "Car", Procedure::Hwfet, TestFuel::Gasoline);
        let tv0 = TestVehicle { id: "C1".into(), config: "0".into(), rows: vec![ftp.clone()] };
        let base = crate::epa::base_vehicle(&tv0, None).unwrap();
        let phases = phase_cycles();
        let features = phase_features(&base, &phases, 0.1).unwrap();
        let (m0, be, rise) = (1.2 * 0.74 / 3600.0, 240.0 / 3.6e9, RISE_AT_RATED_POWER / (base.engine_power_kw * 1e3));
        let l100 = |f: &Features, cold_kg: f64| {
            (m0 * f.time_s + be * (f.engine_j + rise * f.engine_sq_j_w) + cold_kg) / 0.74 / (f.distance_m / 1e3) * 100.0
        };
        let mpg = |l: f64| l_per_100km(1.0) / l;
        ftp.bags = [
            Some(mpg(l100(&features[0], 0.05))),
            Some(mpg(l100(&features[1], 0.0))),
            Some(mpg(l100(&features[0], 0.0))),
            None,
        ];
        hw.fe = Some(mpg(l100(&features[2], 0.0)));
        let tv = TestVehicle { id: "C1".into(), config: "0".into(), rows: vec![ftp, hw] };
        let (vehicle, fit) = fitted_vehicle(&tv, None, 0.1).unwrap();
        assert_eq!(fit.status, "ok", "{}", fit.reason);
        assert!((fit.idle_fuel_l_per_h - 1.2).abs() < 1e-6, "{}", fit.idle_fuel_l_per_h);
        assert!((fit.sfc_g_per_kwh - 240.0).abs() < 1e-6, "{}", fit.sfc_g_per_kwh);
        assert!((fit.cold_start_g - 50.0).abs() < 1e-6, "{}", fit.cold_start_g);
        assert!(fit.predictions.iter().all(|p| p.error_pct.abs() < 1e-6));
        assert_eq!(vehicle.fuel_consumption_rise_at_rated_power, RISE_AT_RATED_POWER);
        // The thesis form cannot tell the cold start apart: bag 1's extra fuel biases it.
        let measured = measured_tests(&tv);
        let thesis = fit_thesis_for_test(&base, &measured, &features);
        assert!(thesis.predictions.iter().any(|p| p.error_pct.abs() > 1.0));
    }

    fn fit_thesis_for_test(base: &Vehicle, measured: &[Measured], features: &[Features]) -> Fit {
        fit(base, measured, features, Form::Thesis, FitSet::Ftp)
    }

    #[test]
    fn mpg_converts_to_l_per_100km() {
        assert!((l_per_100km(235.214583) - 1.0).abs() < 1e-6);
    }
}
