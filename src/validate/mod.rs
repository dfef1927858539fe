//! Validation against measured battery energy: Argonne D3 chassis-dynamometer tests.
//!
//! For each D3 test (see [`d3`]) the measured dyno speed becomes the cycle, the models run on
//! it, and their battery energy is compared with the measured DC energy ∫V·I dt:
//!
//! - AVM, uncalibrated: the vehicle as given (default `leaf-2013-d3`) under the thesis's
//!   test-cycle conditions (`Scenario::test_cycle()`: 350 W small consumers, Table 2) with the
//!   vehicle's Table 3/6 efficiency and base load. Nothing is fitted.
//! - AVM, calibrated: the electric-path efficiency η_ep and the time-dependent load, fitted on a
//!   subset of the tests (default UDDS and HWFET, see [`calibrate`]) and reported on all tests,
//!   the others being hold-out tests. One parameter set for all tests, never per test.
//! - LTM: the look-up-table model with the vehicle's `[ltm]` drivetrain data, uncalibrated, with
//!   the same time-dependent loads as the uncalibrated AVM as DC loads by default
//!   ([`ValidationOptions::ltm_aux_loads`]: the measured energy includes the car's own loads, so
//!   leaving them out would compare unlike things; the thesis's LTM has none, `--ltm-aux off`).
//!   Vehicles without `[ltm]` data get "not available".
//! - FASTSim: read from a CSV written by `bench/fastsim_validation.py` when given.
//!
//! All Wh/km figures divide by the measured dyno distance of the test, so every error is an
//! energy error for the same drive (the AVM's own driven distance differs from it by its
//! control error, reported as `avm_distance_km`).
//!
//! Initial SoC: the test file's SOC at t = 0 where it has one, else [`FALLBACK_SOC_PCT`], so
//! that a full battery never refuses recuperation (a dyno test does not start at 100 %).

pub mod calibrate;
pub mod d3;
pub mod least_squares;
pub mod manifest;
pub mod plausibility;
pub mod report;

use std::path::{Path, PathBuf};

use crate::cycle::{Cycle, DriveKind};
use crate::error::{Error, Result};
use crate::model::{Mode, RunResult, SimOptions, avm, ltm};
use crate::scenario::Scenario;
use crate::vehicle::Vehicle;

pub use calibrate::{Calibration, FitMethod};
pub use d3::D3Test;
pub use manifest::SelectedTest;
pub use plausibility::Plausibility;

/// Initial SoC when a test file has no SOC column, %.
pub const FALLBACK_SOC_PCT: f64 = 80.0;

/// Default cycles the calibration is fitted on.
pub const DEFAULT_FIT_CYCLES: [&str; 2] = ["UDDS", "HWFET"];

/// How to run a validation.
#[derive(Debug, Clone)]
pub struct ValidationOptions {
    /// Uncalibrated vehicle.
    pub vehicle: Vehicle,
    /// Scenario of the uncalibrated run (the thesis's test-cycle conditions by default).
    pub scenario: Scenario,
    /// Cycle labels (as detected from the file names) the calibration is fitted on.
    pub fit_cycles: Vec<String>,
    /// Whether the LTM draws the scenario's auxiliary loads and the base load (as DC loads).
    pub ltm_aux_loads: bool,
    /// How the calibration is fitted.
    pub fit_method: calibrate::FitMethod,
    /// FASTSim results (test id -> battery Wh), if a results file was given.
    pub fastsim: Option<FastsimResults>,
    /// Simulation step, s.
    pub dt_s: f64,
}

/// One model's figure for one test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFigure {
    /// Battery energy, Wh.
    pub wh: f64,
    /// Per km of the measured dyno distance, Wh/km.
    pub wh_per_km: f64,
    /// (model - measured) / measured, %.
    pub error_pct: f64,
}

impl ModelFigure {
    pub fn new(wh: f64, measured_wh: f64, distance_km: f64) -> ModelFigure {
        ModelFigure { wh, wh_per_km: wh / distance_km, error_pct: (wh - measured_wh) / measured_wh * 100.0 }
    }
}

/// Whether a test was used to fit the calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Fit,
    Holdout,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Fit => "fit",
            Role::Holdout => "holdout",
        }
    }
}

/// Battery power and cumulative battery energy of one source (measured or a model) at the
/// test's samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sampled {
    pub power_w: Vec<f64>,
    pub energy_wh: Vec<f64>,
}

/// One line of the plots (the chart decimates for drawing).
#[derive(Debug, Clone, PartialEq)]
pub struct PlotLine {
    pub label: &'static str,
    pub power_w: Vec<f64>,
    pub energy_wh: Vec<f64>,
}

/// Power and energy over time for the plots (measured first), at the test's samples.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PowerSeries {
    pub time_s: Vec<f64>,
    pub lines: Vec<PlotLine>,
}

impl PowerSeries {
    /// Keeps the lines that have a value per sample (a model that did not run has none).
    pub fn new(time_s: &[f64], lines: Vec<(&'static str, Sampled)>) -> PowerSeries {
        PowerSeries {
            time_s: time_s.to_vec(),
            lines: lines
                .into_iter()
                .filter(|(_, sampled)| sampled.power_w.len() == time_s.len())
                .map(|(label, sampled)| PlotLine { label, power_w: sampled.power_w, energy_wh: sampled.energy_wh })
                .collect(),
        }
    }
}

/// Running trapezoid integral of `y` over `x`, starting at 0.
pub fn cumulative_trapezoid(x: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    let mut sum = 0.0;
    for k in 0..x.len() {
        if k > 0 {
            sum += 0.5 * (y[k] + y[k - 1]) * (x[k] - x[k - 1]);
        }
        out.push(sum);
    }
    out
}

/// The measured battery power and energy of a test.
pub fn measured_sampled(test: &D3Test) -> Sampled {
    let power_w = test.battery_power_w();
    let energy_wh = cumulative_trapezoid(&test.time_s, &power_w).into_iter().map(|j| j / 3600.0).collect();
    Sampled { power_w, energy_wh }
}

/// Energies of one phase of a test (a contiguous run of samples with one `Phase_#`), Wh.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseFigure {
    pub phase: u32,
    pub start_s: f64,
    pub end_s: f64,
    pub distance_km: f64,
    pub measured_wh: f64,
    pub avm: ModelFigure,
    pub avm_calibrated: Option<ModelFigure>,
    pub ltm: Option<ModelFigure>,
}

/// The contiguous runs of one phase number: (phase, first sample, last sample).
pub fn phase_runs(phase: &[u32]) -> Vec<(u32, usize, usize)> {
    let mut runs: Vec<(u32, usize, usize)> = Vec::new();
    for (k, &p) in phase.iter().enumerate() {
        match runs.last_mut() {
            Some(last) if last.0 == p => last.2 = k,
            _ => runs.push((p, k, k)),
        }
    }
    runs
}

/// Per-phase figures from the cumulative energies at the test's samples: a run from sample a
/// to b holds the intervals ending at a+1..=b and the one ending at a (except for the first run),
/// so the phases add up to the whole test.
fn phase_figures(test: &D3Test, measured: &Sampled, avm: &Sampled, cal: &Sampled, ltm: &Sampled) -> Vec<PhaseFigure> {
    if test.phase.is_empty() {
        return Vec::new();
    }
    let distance_m = cumulative_trapezoid(&test.time_s, &test.speed_mps);
    let between = |series: &[f64], start: usize, end: usize| series[end] - series[start];
    phase_runs(&test.phase)
        .into_iter()
        .map(|(phase, a, b)| {
            let start = a.saturating_sub(1);
            let km = between(&distance_m, start, b) / 1000.0;
            let measured_wh = between(&measured.energy_wh, start, b);
            let figure = |s: &Sampled| {
                (s.energy_wh.len() == test.time_s.len())
                    .then(|| ModelFigure::new(between(&s.energy_wh, start, b), measured_wh, km.max(1e-9)))
            };
            PhaseFigure {
                phase,
                start_s: test.time_s[start],
                end_s: test.time_s[b],
                distance_km: km,
                measured_wh,
                avm: figure(avm).unwrap_or(ModelFigure { wh: f64::NAN, wh_per_km: f64::NAN, error_pct: f64::NAN }),
                avm_calibrated: figure(cal),
                ltm: figure(ltm),
            }
        })
        .collect()
}

/// Everything reported for one test.
#[derive(Debug, Clone)]
pub struct TestResult {
    pub id: String,
    pub cycle: String,
    pub source: String,
    pub columns: d3::D3Columns,
    pub warnings: Vec<String>,
    pub role: Role,
    pub duration_s: f64,
    pub distance_km: f64,
    pub initial_soc_pct: f64,
    pub measured_wh: f64,
    pub measured_wh_per_km: f64,
    /// Mean measured battery power at standstill, W.
    pub measured_idle_w: Option<f64>,
    pub avm: ModelFigure,
    pub avm_run: RunResult,
    pub avm_calibrated: Option<ModelFigure>,
    pub ltm: Option<ModelFigure>,
    pub fastsim: Option<ModelFigure>,
    pub power: PowerSeries,
    /// Checks before fitting.
    pub plausibility: Plausibility,
    /// Per-phase energies (empty without a phase column).
    pub phases: Vec<PhaseFigure>,
}

/// A whole validation run.
#[derive(Debug, Clone)]
pub struct Validation {
    pub vehicle: Vehicle,
    pub scenario: Scenario,
    pub calibration: std::result::Result<Calibration, String>,
    pub tests: Vec<TestResult>,
    pub fastsim_source: Option<FastsimResults>,
    pub dt_s: f64,
    pub ltm_aux_loads: bool,
}

/// Mean absolute error over the tests that have a figure, %, and how many there were.
pub fn mean_abs_error(figures: impl Iterator<Item = Option<ModelFigure>>) -> Option<(f64, usize)> {
    let errors: Vec<f64> = figures.flatten().map(|f| f.error_pct.abs()).collect();
    (!errors.is_empty()).then(|| (errors.iter().sum::<f64>() / errors.len() as f64, errors.len()))
}

/// The D3 test files of a folder (`*_test_data.txt`, case-insensitive), sorted by name.
pub fn d3_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .map_err(|err| Error::input_file(dir, "", format!("a readable folder of D3 test files ({err})")))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| {
            path.is_file()
                && path
                    .file_name()
                    .is_some_and(|name| name.to_string_lossy().to_ascii_lowercase().ends_with("_test_data.txt"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::input_file(dir, "", "a folder with D3 test files named <id>_<cycle>_test_data.txt"));
    }
    Ok(files)
}

/// The measured dyno speed as a cycle (a standard cycle: test-cycle conditions).
pub fn cycle_of(test: &D3Test) -> Result<Cycle> {
    let name = format!("{}-{}", test.cycle.to_ascii_lowercase(), test.id);
    Cycle::new(name, test.source.clone(), DriveKind::StandardCycle, test.time_s.clone(), test.speed_mps.clone())
}

/// Mean measured battery power over standstill intervals (both ends below 0.1 km/h), W, with
/// the standstill time, s. `None` when the test never stands still.
pub fn idle_power_w(test: &D3Test) -> Option<(f64, f64)> {
    let idle_mps = crate::units::kmh_to_mps(crate::cycle::IDLE_SPEED_KMH);
    let mut energy_j = 0.0;
    let mut time_s = 0.0;
    for k in 1..test.time_s.len() {
        if test.speed_mps[k] < idle_mps && test.speed_mps[k - 1] < idle_mps {
            let dt = test.time_s[k] - test.time_s[k - 1];
            energy_j +=
                0.5 * (test.voltage_v[k] * test.current_a[k] + test.voltage_v[k - 1] * test.current_a[k - 1]) * dt;
            time_s += dt;
        }
    }
    (time_s > 0.0).then(|| (energy_j / time_s, time_s))
}

/// A model trace's battery power and cumulative energy on the test's own time base.
pub fn sampled_from_trace(trace: &crate::model::Trace, cycle: &Cycle, test: &D3Test) -> Sampled {
    // The trace starts at t = 0 of the resampled cycle; its energy is the sum up to the end of
    // each step, so the step's end time carries it.
    let t0 = cycle.time_s[0];
    let dt = if trace.time_s.len() > 1 { trace.time_s[1] - trace.time_s[0] } else { 0.0 };
    let times: Vec<f64> = trace.time_s.iter().map(|t| t + t0).collect();
    let ends: Vec<f64> = times.iter().map(|t| t + dt).collect();
    let at = |xs: &[f64], ys: &[f64], t: f64| crate::cycle::interpolate_clamped(xs, ys, t);
    Sampled {
        power_w: test.time_s.iter().map(|&t| at(&times, &trace.battery_power_w, t)).collect(),
        energy_wh: test
            .time_s
            .iter()
            .map(|&t| if t <= t0 { 0.0 } else { at(&ends, &trace.battery_energy_j, t) / 3600.0 })
            .collect(),
    }
}

/// One LTM run of a test (electric mode), sampled like [`run_avm`].
fn run_ltm(
    vehicle: &Vehicle,
    scenario: &Scenario,
    cycle: &Cycle,
    test: &D3Test,
    dt_s: f64,
    aux: bool,
) -> Result<(RunResult, Sampled)> {
    let options = SimOptions { dt_s, keep_trace: true, trace_every: 1, chart_buckets: None };
    let mut scenario = scenario.clone();
    scenario.ltm_aux_loads = aux;
    let (result, trace) = ltm::simulate(vehicle, &scenario, Mode::Electric, cycle, &options)?;
    let trace = trace.ok_or_else(|| Error::Model("the LTM returned no trace".into()))?;
    let sampled = sampled_from_trace(&trace, cycle, test);
    Ok((result, sampled))
}

/// One AVM run of a test: the result and its battery power and energy at the dyno's samples.
fn run_avm(
    vehicle: &Vehicle,
    scenario: &Scenario,
    cycle: &Cycle,
    test: &D3Test,
    dt_s: f64,
) -> Result<(RunResult, Sampled, crate::model::Trace)> {
    let options = SimOptions { dt_s, keep_trace: true, trace_every: 1, chart_buckets: None };
    let (result, trace) = avm::simulate(vehicle, scenario, Mode::Electric, cycle, &options)?;
    let trace = trace.ok_or_else(|| Error::Model("the AVM returned no trace".into()))?;
    let sampled = sampled_from_trace(&trace, cycle, test);
    Ok((result, sampled, trace))
}

/// A test run with the thesis defaults, before the calibration.
struct PreparedTest {
    test: D3Test,
    cycle: Cycle,
    scenario: Scenario,
    result: RunResult,
    sampled: Sampled,
    role: Role,
    plausibility: Plausibility,
    fit_input: Option<calibrate::FitInput>,
}

/// Runs the validation over already-read tests. A test's role comes from the manifest when it
/// says one, else from `fit_cycles`.
pub fn validate(tests: Vec<SelectedTest>, options: &ValidationOptions) -> Result<Validation> {
    let fit_cycles: Vec<String> = options.fit_cycles.iter().map(|c| d3::cycle_label(c)).collect();
    let mut prepared = Vec::with_capacity(tests.len());
    for selected in tests {
        prepared.push(prepare_test(selected, options, &fit_cycles)?);
    }
    let fit_inputs: Vec<calibrate::FitInput> = prepared.iter_mut().filter_map(|p| p.fit_input.take()).collect();
    let calibration = if fit_inputs.is_empty() {
        Err(format!(
            "no fit test (cycles {} or role = \"fit\" in the manifest): nothing to calibrate on",
            fit_cycles.join(", ")
        ))
    } else {
        calibrate::fit(&fit_inputs, &fit_cycles, options.fit_method, options.vehicle.motor_power_kw * 1e3)
    };
    let results = prepared.into_iter().map(|p| test_result(p, options, &calibration)).collect::<Result<Vec<_>>>()?;
    Ok(Validation {
        vehicle: options.vehicle.clone(),
        scenario: options.scenario.clone(),
        calibration,
        tests: results,
        fastsim_source: options.fastsim.clone(),
        dt_s: options.dt_s,
        ltm_aux_loads: options.ltm_aux_loads,
    })
}

/// One test with the thesis defaults: its run, role, energy balance and (fit tests) what the
/// calibration needs.
fn prepare_test(selected: SelectedTest, options: &ValidationOptions, fit_cycles: &[String]) -> Result<PreparedTest> {
    let SelectedTest { test, role } = selected;
    let cycle = cycle_of(&test)?;
    let mut scenario = options.scenario.clone();
    scenario.initial_soc_pct = test.initial_soc_pct.unwrap_or(FALLBACK_SOC_PCT);
    let (result, sampled, trace) = run_avm(&options.vehicle, &scenario, &cycle, &test, options.dt_s)?;
    let role = role.unwrap_or(if fit_cycles.contains(&test.cycle) { Role::Fit } else { Role::Holdout });
    let plausibility = plausibility::check(&test, &options.vehicle, scenario.air_density_kg_per_m3);
    let fit_input = (role == Role::Fit).then(|| {
        calibrate::FitInput::new(
            &test,
            &result,
            &trace,
            cycle.time_s[0],
            &options.vehicle,
            &scenario,
            plausibility.clone(),
        )
    });
    Ok(PreparedTest { test, cycle, scenario, result, sampled, role, plausibility, fit_input })
}

/// A test's row: measured against the thesis defaults, the calibrated AVM, the LTM and FASTSim.
fn test_result(
    p: PreparedTest,
    options: &ValidationOptions,
    calibration: &std::result::Result<calibrate::Calibration, String>,
) -> Result<TestResult> {
    let distance_m = p.test.distance_m();
    let distance_km = distance_m / 1000.0;
    if distance_km <= 0.0 {
        return Err(Error::input(&p.test.source, "", "a test that drives (distance > 0)"));
    }
    let measured_wh = p.test.dc_energy_j() / 3600.0;
    let avm_wh = p.result.battery_kwh * 1000.0;
    let (avm_calibrated, calibrated_power) = match calibration {
        Ok(cal) => {
            let (vehicle, scenario) = cal.apply(&options.vehicle, &p.scenario);
            let (result, power, _) = run_avm(&vehicle, &scenario, &p.cycle, &p.test, options.dt_s)?;
            (Some(ModelFigure::new(result.battery_kwh * 1000.0, measured_wh, distance_km)), power)
        }
        Err(_) => (None, Sampled::default()),
    };
    let (ltm_figure, ltm_power) = if options.vehicle.ltm.is_some() {
        let (result, power) =
            run_ltm(&options.vehicle, &p.scenario, &p.cycle, &p.test, options.dt_s, options.ltm_aux_loads)?;
        (Some(ModelFigure::new(result.battery_kwh * 1000.0, measured_wh, distance_km)), power)
    } else {
        (None, Sampled::default())
    };
    let fastsim = options
        .fastsim
        .as_ref()
        .and_then(|f| f.wh_for(&p.test.id))
        .map(|wh| ModelFigure::new(wh, measured_wh, distance_km));
    let measured = measured_sampled(&p.test);
    let phases = phase_figures(&p.test, &measured, &p.sampled, &calibrated_power, &ltm_power);
    let power = PowerSeries::new(
        &p.test.time_s,
        vec![
            ("measured (V·I)", measured),
            ("AVM thesis defaults", p.sampled),
            ("AVM calibrated", calibrated_power),
            ("LTM", ltm_power),
        ],
    );
    Ok(TestResult {
        id: p.test.id.clone(),
        cycle: p.test.cycle.clone(),
        source: p.test.source.clone(),
        columns: p.test.columns.clone(),
        warnings: p.test.warnings.clone(),
        role: p.role,
        duration_s: p.cycle.duration_s(),
        distance_km,
        initial_soc_pct: p.scenario.initial_soc_pct,
        measured_wh,
        measured_wh_per_km: measured_wh / distance_km,
        measured_idle_w: idle_power_w(&p.test).map(|(w, _)| w),
        avm: ModelFigure::new(avm_wh, measured_wh, distance_km),
        avm_run: p.result,
        avm_calibrated,
        ltm: ltm_figure,
        fastsim,
        power,
        plausibility: p.plausibility,
        phases,
    })
}

/// FASTSim battery energy per test, read from the CSV that `bench/fastsim_validation.py`
/// writes: columns `test` (the D3 test id) and `fastsim_wh` (net battery energy, Wh); an
/// optional `fastsim_vehicle` names the FASTSim vehicle used.
#[derive(Debug, Clone, PartialEq)]
pub struct FastsimResults {
    pub source: String,
    pub vehicle: String,
    pub rows: Vec<(String, f64)>,
}

impl FastsimResults {
    pub fn wh_for(&self, test_id: &str) -> Option<f64> {
        self.rows.iter().find(|(id, _)| id == test_id).map(|(_, wh)| *wh)
    }

    /// Reads the results file; errors name the line and column.
    pub fn from_path(path: &Path) -> Result<FastsimResults> {
        let bytes = crate::input_file::read_input_file(path)?;
        Self::from_csv_bytes(&bytes, &path.display().to_string())
    }

    pub fn from_csv_bytes(bytes: &[u8], source: &str) -> Result<FastsimResults> {
        let (mut reader, headers) = crate::csv_input::reader_with_header(bytes, source)?;
        let [test_col, wh_col] = crate::csv_input::required_columns(&headers, source, ["test", "fastsim_wh"])?;
        let vehicle_col = crate::csv_input::column(&headers, "fastsim_vehicle");
        let mut rows = Vec::new();
        let mut vehicle = String::new();
        for record in reader.records() {
            let record = record.map_err(crate::csv_input::row_error(source))?;
            let line = record.position().map(|p| p.line()).unwrap_or(0);
            let text = record.get(wh_col).unwrap_or("");
            let wh: f64 = match text.parse::<f64>() {
                Ok(value) if value.is_finite() => value,
                _ => {
                    return Err(Error::input(
                        source,
                        format!("line {line}"),
                        format!("fastsim_wh = {text:?}: expected a finite number"),
                    ));
                }
            };
            if let Some(col) = vehicle_col
                && vehicle.is_empty()
            {
                vehicle = record.get(col).unwrap_or("").to_string();
            }
            rows.push((record.get(test_col).unwrap_or("").to_string(), wh));
        }
        Ok(FastsimResults { source: source.to_string(), vehicle, rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cumulative_integral_by_hand() {
        assert_eq!(cumulative_trapezoid(&[0.0, 1.0, 3.0], &[2.0, 4.0, 0.0]), vec![0.0, 3.0, 7.0]);
    }

    #[test]
    fn fastsim_csv_is_read_and_checked() {
        let ok =
            FastsimResults::from_csv_bytes(b"test,cycle,fastsim_wh,fastsim_vehicle\n1,UDDS,1200.5,Leaf\n", "f.csv")
                .unwrap();
        assert_eq!(ok.wh_for("1"), Some(1200.5));
        assert_eq!(ok.vehicle, "Leaf");
        let err = FastsimResults::from_csv_bytes(b"test,fastsim_wh\n1,abc\n", "f.csv").unwrap_err().to_string();
        assert!(err.contains("f.csv") && err.contains("line 2"), "{err}");
        let err = FastsimResults::from_csv_bytes(b"id,wh\n", "f.csv").unwrap_err().to_string();
        assert!(err.contains("line 1"), "{err}");
    }

    /// A made-up dyno test: 0 -> 15 m/s -> 0 and a stop, 10 Hz.
    fn synthetic_test() -> D3Test {
        let mut time_s = Vec::new();
        let mut speed_mps = Vec::new();
        for k in 0..=1200 {
            let t = k as f64 * 0.1;
            let v = if t < 20.0 {
                0.75 * t
            } else if t < 60.0 {
                15.0
            } else if t < 90.0 {
                15.0 - 0.5 * (t - 60.0)
            } else {
                0.0
            };
            time_s.push(t);
            speed_mps.push(v);
        }
        D3Test { initial_soc_pct: Some(80.0), ..D3Test::made_up(time_s, speed_mps, 380.0, 1.0) }
    }

    #[test]
    fn closed_form_matches_the_avm_and_apply_uses_it() {
        // The calibration's closed form must reproduce the AVM for other η and loads; the
        // calibrated vehicle and scenario must then give the predicted energy when simulated.
        let test = synthetic_test();
        let cycle = cycle_of(&test).unwrap();
        let vehicle = Vehicle::resolve("leaf-2013-d3").unwrap();
        let mut scenario = Scenario::test_cycle();
        scenario.initial_soc_pct = 80.0;
        let (result, sampled, trace) = run_avm(&vehicle, &scenario, &cycle, &test, 0.1).unwrap();
        // The plotted cumulative energy ends at the run's battery energy.
        let last = *sampled.energy_wh.last().unwrap();
        assert!((last - result.battery_kwh * 1000.0).abs() < 1e-6 * last.abs().max(1.0), "{last}");
        assert_eq!(sampled.energy_wh[0], 0.0);
        let plaus = plausibility::check(&test, &vehicle, scenario.air_density_kg_per_m3);
        let input = calibrate::FitInput::new(&test, &result, &trace, cycle.time_s[0], &vehicle, &scenario, plaus);
        let run = calibrate::Params {
            standstill_w: input.run_fixed_w / input.run_eta,
            eta_traction: input.run_eta,
            eta_recuperation: input.run_eta,
            quadratic_w_per_kw2: 0.0,
        };
        let own = input.battery_j(&run);
        assert!((own / (result.battery_kwh * 3.6e6) - 1.0).abs() < 1e-9, "{own}");
        // The windows hold the same energies as the totals.
        let window_motor: f64 = input.windows.iter().map(|w| w.motor_w * w.dt_s).sum();
        assert!((window_motor / input.motor_j - 1.0).abs() < 1e-9, "{window_motor} {}", input.motor_j);
        // The extended Eq. 10 (separate η_r, quadratic loss) in the AVM equals the closed form.
        let cal = Calibration {
            method: FitMethod::Series,
            fit_cycles: vec![],
            fit_tests: vec![],
            idle_power_w: 380.0,
            idle_time_s: 30.0,
            electric_path_efficiency: 0.91,
            recuperation_efficiency: 0.83,
            quadratic_loss_w_per_kw2: 1.5,
            time_dependent_load_w: 420.0,
            recuperation_limit_kw: vehicle.max_recuperation_power_kw,
            fit_rms_error_pct: 0.0,
            parameters: vec![],
            residuals: vec![],
        };
        let (cal_vehicle, cal_scenario) = cal.apply(&vehicle, &scenario);
        let (cal_result, _, _) = run_avm(&cal_vehicle, &cal_scenario, &cycle, &test, 0.1).unwrap();
        let predicted = input.battery_j(&cal.params());
        assert!((predicted / (cal_result.battery_kwh * 3.6e6) - 1.0).abs() < 1e-9, "{predicted}");
        // The standstill part of this test (30 s at 380 W measured).
        let (idle_w, idle_s) = idle_power_w(&test).unwrap();
        assert!((idle_w - 380.0).abs() < 1e-9 && (idle_s - 30.0).abs() < 0.05, "{idle_w} {idle_s}");
    }

    #[test]
    fn road_load_equals_drag_and_rolling_at_one_speed() {
        // Coast-down coefficients built from c_d, A, f_r (thesis Eqs. 6-7) must give the same
        // resistance as the vehicle without them: f0 = m g f_r, f1 = 0, f2 = ½ ρ c_d A.
        let plain = Vehicle::resolve("leaf-ze0").unwrap();
        let scenario = Scenario::test_cycle();
        let mut coast = plain.clone();
        coast.road_load = Some(crate::vehicle::RoadLoad {
            f0_n: plain.mass_kg * crate::units::GRAVITY_MPS2 * plain.rolling_resistance_coefficient,
            f1_n_per_mps: 0.0,
            f2_n_per_mps2: 0.5 * scenario.air_density_kg_per_m3 * plain.drag_coefficient * plain.frontal_area_m2,
        });
        let v = 80.0 / 3.6;
        let a = avm::Prepared::new(&plain, &scenario).resistance_n(v, 0.0);
        let b = avm::Prepared::new(&coast, &scenario).resistance_n(v, 0.0);
        // Hand calculation: 1590·9.81·0.00925 + ½·1.225·0.28·2.75·(22.22)² = 144.28 + 232.90 N.
        assert!((a - 377.18).abs() < 0.05, "{a}");
        assert!((a - b).abs() < 1e-9, "{a} {b}");
        // And the D3 Leaf's polynomial at the same speed: 141.94 + 1.1104 v + 0.39524 v².
        let d3 = Vehicle::resolve("leaf-2013-d3").unwrap();
        let c = avm::Prepared::new(&d3, &scenario).resistance_n(v, 0.0);
        assert!((c - (141.94 + 1.1104 * v + 0.39524 * v * v)).abs() < 1e-9, "{c}");
    }

    #[test]
    fn model_figure_error_sign() {
        let f = ModelFigure::new(110.0, 100.0, 2.0);
        assert!((f.error_pct - 10.0).abs() < 1e-12);
        assert!((f.wh_per_km - 55.0).abs() < 1e-12);
    }
}
