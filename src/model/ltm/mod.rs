//! The look-up-table EV model (LTM), a simplified version of the Nagoya model the thesis compares
//! its AVM with (thesis sections 3.3 and 6).
//!
//! One fixed-step loop (0.1 s, as the AVM):
//! 1. Driver, two degrees of freedom (section 3.3): a feed-forward share from the target trace
//!    (inertia m λ a_target plus the resistances of Eqs. 6-8 at the target speed, as a share of
//!    the torque available at the current motor speed) plus the AVM's PI feedback on the speed
//!    error (Eq. 1), which also carries braking. The sum is limited to [-1, 1].
//! 2. Positive shares scale the N-T curve's torque at the current motor speed; negative shares
//!    scale the tyre-friction brake force m g f_f (Eq. 2; our reading: the thesis does not say
//!    what a negative share multiplies).
//! 3. Equation of motion as the AVM (Eqs. 4-8, same road load and inertia factor), so the two
//!    models differ only in the drivetrain.
//! 4. Braking: the generator takes what the N-T curve and the regeneration limit allow, the
//!    friction brakes the rest; regeneration is dropped when it would not charge the battery (its
//!    losses exceed the recovered power) or the battery is full.
//! 5. Motor losses from bilinear look-up tables over (speed, torque) for motoring and
//!    generating, gear losses, inverter losses (loss model or map); battery DC power = motor
//!    electrical power + inverter losses, plus auxiliary loads only when the scenario asks for
//!    them (`ltm_aux_loads`: the thesis's LTM has none).
//!
//! The maps are stored as LOSS tables (W) over (rpm, N m), converted once from efficiency
//! maps: interpolating losses stays physical near zero torque, where interpolated efficiencies
//! would drop towards 0. With zero shaft torque the inverter does not switch and no electrical
//! power flows (the motor's no-load drag is left in the road load). The thesis's LTM also has a
//! d/q current model, a three-phase machine block and a magic-formula tyre; this one has neither
//! (no slip).

pub mod maps;

use serde::Serialize;

use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::model::avm::{Prepared, PreparedDrive};
use crate::model::{
    ChartRecorder, Decimator, EnergyBreakdown, Mode, ModelKind, NoRecord, Recorder, RunResult, SimOptions, StepRecord,
    Trace,
};
use crate::scenario::Scenario;
use crate::units::{j_to_kwh, kwh_to_j};
use crate::vehicle::Vehicle;

pub use crate::vehicle::drivetrain::{Drivetrain, InverterLossModel, MapFiles, MotorLossModel, RAD_PER_S_PER_RPM};
use maps::{Axis, EfficiencyMap, Grid2};

/// Speed nodes of the generated motor maps (0 to the maximum speed).
pub const GENERATED_SPEED_NODES: usize = 27;
/// Torque nodes of the generated motor maps (0 to the maximum torque).
pub const GENERATED_TORQUE_NODES: usize = 29;
/// Resolution of the search for the best point when calibrating the loss model.
const CALIBRATION_POINTS: usize = 160;

/// Extra figures of an LTM run (in `RunResult.ltm`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LtmDetails {
    /// Where the motor maps came from ("generated from the loss model ..." or the CSV paths).
    pub motor_maps: String,
    /// Where the inverter losses came from (loss model, CSV map, or "off").
    pub inverter: String,
    /// Scale applied to the loss-model coefficients by the peak-efficiency calibration.
    pub loss_model_scale: Option<f64>,
    pub aux_loads_included: bool,
    /// Battery energy of motoring steps (motor + inverter + gear share), kWh.
    pub motoring_dc_kwh: f64,
    /// Battery energy recovered by regeneration, kWh (positive).
    pub regenerated_dc_kwh: f64,
    pub motor_loss_kwh: f64,
    pub inverter_loss_kwh: f64,
    pub gear_loss_kwh: f64,
    /// Map look-ups outside a map's axes (clamped to its edge).
    pub map_clamps: u64,
    /// Cells of the CSV maps that read 0 (outside the envelope) and were filled from their row.
    pub filled_map_cells: usize,
    /// Largest motoring and generating torque used, N m.
    pub max_motor_torque_nm: f64,
    pub max_generator_torque_nm: f64,
}

/// Inverter losses in the loop (built once per run, so the size difference does not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum InverterLoss {
    /// `standby + linear × |T| + quadratic × T²`, W (the loss model with I = a |T|).
    Model {
        standby_w: f64,
        linear_w_per_nm: f64,
        quadratic_w_per_nm2: f64,
    },
    /// Loss tables over (rpm, N m), W.
    Map {
        motoring: Grid2,
        generating: Grid2,
    },
    Off,
}

/// SI coefficients and loss tables of one vehicle x scenario, built once per run.
#[derive(Debug, Clone)]
pub struct PreparedLtm {
    /// Road load, mass and friction limit: the AVM's, so both models see the same vehicle.
    pub base: Prepared,
    /// Gear ratio / wheel radius, 1/m (motor rad/s per m/s of vehicle speed).
    pub ratio_per_radius: f64,
    pub rpm_per_mps: f64,
    pub gear_efficiency: f64,
    pub max_torque_nm: f64,
    pub max_power_w: f64,
    pub max_speed_rad_per_s: f64,
    /// Motor torque at which the tyres would slip, N m (never exceeded).
    pub grip_torque_nm: f64,
    pub regen_max_power_w: f64,
    /// Motor loss tables, W over (rpm, |T| N m).
    pub motor_motoring: Grid2,
    pub motor_generating: Grid2,
    pub inverter: InverterLoss,
    /// DC loads on the battery (aux + battery base load) when the scenario includes them, W.
    pub aux_w: f64,
    pub battery_capacity_j: f64,
    pub details: LtmDetails,
}

impl PreparedLtm {
    /// Converts the parameters, generates or loads the maps (bad CSV maps are input errors).
    pub fn new(vehicle: &Vehicle, scenario: &Scenario, drivetrain: &Drivetrain) -> Result<PreparedLtm> {
        let base = Prepared::new(vehicle, scenario);
        let d = drivetrain;
        let ratio_per_radius = d.gear_ratio / d.wheel_dynamic_radius_m;
        let mut filled = 0;
        let mut scale = None;
        let (motor_motoring, motor_generating, motor_maps) = match &d.maps.motor_motoring_csv {
            None => {
                let (grid, s) = generated_motor_losses(d);
                scale = s;
                let label = match d.motor_loss.peak_efficiency {
                    Some(peak) => {
                        format!("generated from the loss model, calibrated to {:.1} % peak efficiency", peak * 100.0)
                    }
                    None => "generated from the loss model (uncalibrated coefficients)".to_string(),
                };
                (grid.clone(), grid, label)
            }
            Some(path) => {
                let motoring = EfficiencyMap::from_csv_file(path)?;
                let generating = match &d.maps.motor_generating_csv {
                    Some(path) => EfficiencyMap::from_csv_file(path)?,
                    None => motoring.clone(),
                };
                filled += motoring.filled_cells + generating.filled_cells;
                let label = format!("{} (motoring), {} (generating)", motoring.source, generating.source);
                (motoring_losses(&motoring.grid), generating_losses(&generating.grid), label)
            }
        };
        let (inverter, inverter_label) = if !d.inverter_losses {
            (InverterLoss::Off, "off".to_string())
        } else if let Some(path) = &d.maps.inverter_motoring_csv {
            let motoring = EfficiencyMap::from_csv_file(path)?;
            let generating = match &d.maps.inverter_generating_csv {
                Some(path) => EfficiencyMap::from_csv_file(path)?,
                None => motoring.clone(),
            };
            filled += motoring.filled_cells + generating.filled_cells;
            let label = format!("{} (motoring), {} (generating)", motoring.source, generating.source);
            let motoring = motoring.grid.map(|rpm, torque, eta| {
                let ac_w = rpm * RAD_PER_S_PER_RPM * torque + motor_motoring.at(rpm, torque).0;
                ac_w * (1.0 / eta - 1.0)
            });
            let generating = generating.grid.map(|rpm, torque, eta| {
                let ac_w = rpm * RAD_PER_S_PER_RPM * torque - motor_generating.at(rpm, torque).0;
                ac_w.max(0.0) * (1.0 - eta)
            });
            (InverterLoss::Map { motoring, generating }, label)
        } else {
            let i = &d.inverter;
            (
                InverterLoss::Model {
                    standby_w: i.standby_w,
                    linear_w_per_nm: i.linear_w_per_a * i.phase_current_a_per_nm,
                    quadratic_w_per_nm2: i.resistance_ohm * i.phase_current_a_per_nm * i.phase_current_a_per_nm,
                },
                "loss model (standby + current + current squared)".to_string(),
            )
        };
        let aux_w = if scenario.ltm_aux_loads { scenario.aux_total_w() + vehicle.battery_base_load_w } else { 0.0 };
        Ok(PreparedLtm {
            ratio_per_radius,
            rpm_per_mps: ratio_per_radius / RAD_PER_S_PER_RPM,
            gear_efficiency: d.gear_efficiency,
            max_torque_nm: d.motor_max_torque_nm,
            max_power_w: d.motor_max_power_kw * 1e3,
            max_speed_rad_per_s: d.max_speed_rad_per_s(),
            grip_torque_nm: base.friction_force_n / (ratio_per_radius * d.gear_efficiency),
            regen_max_power_w: d.regen_max_power_kw * 1e3,
            motor_motoring,
            motor_generating,
            inverter,
            aux_w,
            battery_capacity_j: kwh_to_j(vehicle.battery_capacity_kwh),
            details: LtmDetails {
                motor_maps,
                inverter: inverter_label,
                loss_model_scale: scale,
                aux_loads_included: scenario.ltm_aux_loads,
                motoring_dc_kwh: 0.0,
                regenerated_dc_kwh: 0.0,
                motor_loss_kwh: 0.0,
                inverter_loss_kwh: 0.0,
                gear_loss_kwh: 0.0,
                map_clamps: 0,
                filled_map_cells: filled,
                max_motor_torque_nm: 0.0,
                max_generator_torque_nm: 0.0,
            },
            base,
        })
    }

    /// Available motor torque at motor speed `omega` rad/s: the N-T curve (constant torque, then
    /// constant power, none above the maximum speed), never more than the tyres can carry.
    #[inline(always)]
    pub fn available_torque_nm(&self, omega_rad_per_s: f64) -> f64 {
        if omega_rad_per_s > self.max_speed_rad_per_s {
            return 0.0;
        }
        let power_limited = self.max_power_w / omega_rad_per_s;
        self.max_torque_nm.min(power_limited).min(self.grip_torque_nm)
    }

    /// Inverter loss at (rpm, signed torque), W, and whether a map look-up was clamped.
    #[inline(always)]
    pub fn inverter_loss_w(&self, rpm: f64, torque_nm: f64) -> (f64, bool) {
        match &self.inverter {
            InverterLoss::Model { standby_w, linear_w_per_nm, quadratic_w_per_nm2 } => {
                let t = torque_nm.abs();
                (standby_w + t * (linear_w_per_nm + t * quadratic_w_per_nm2), false)
            }
            InverterLoss::Map { motoring, generating } => {
                if torque_nm >= 0.0 {
                    motoring.at(rpm, torque_nm)
                } else {
                    generating.at(rpm, -torque_nm)
                }
            }
            InverterLoss::Off => (0.0, false),
        }
    }

    /// Electrical power at the battery terminals for a motor operating point, W (positive =
    /// discharging), with the motor and inverter losses and the number of clamped look-ups.
    /// Zero torque: the inverter does not switch, nothing flows.
    #[inline(always)]
    pub fn dc_power_w(&self, rpm: f64, torque_nm: f64, shaft_power_w: f64) -> (f64, f64, f64, u64) {
        if torque_nm == 0.0 {
            return (0.0, 0.0, 0.0, 0);
        }
        let (motor_loss, c1) = if torque_nm > 0.0 {
            self.motor_motoring.at(rpm, torque_nm)
        } else {
            self.motor_generating.at(rpm, -torque_nm)
        };
        let (inverter_loss, c2) = self.inverter_loss_w(rpm, torque_nm);
        (shaft_power_w + motor_loss + inverter_loss, motor_loss, inverter_loss, c1 as u64 + c2 as u64)
    }
}

/// Motor loss table generated from the loss model on a uniform grid, and the calibration scale.
pub fn generated_motor_losses(d: &Drivetrain) -> (Grid2, Option<f64>) {
    let model = d.motor_loss;
    let omega_max = d.max_speed_rad_per_s();
    let torque_max = d.motor_max_torque_nm;
    let scale = model.peak_efficiency.map(|peak| {
        // Best ratio loss / output inside the envelope; the scale moves the peak to `peak`.
        let mut best = f64::INFINITY;
        for a in 1..=CALIBRATION_POINTS {
            let omega = omega_max * a as f64 / CALIBRATION_POINTS as f64;
            let limit = d.max_torque_nm(omega);
            for b in 1..=CALIBRATION_POINTS {
                let torque = limit * b as f64 / CALIBRATION_POINTS as f64;
                let ratio = model.shape_w(omega / omega_max, torque / torque_max) / (omega * torque);
                best = best.min(ratio);
            }
        }
        (1.0 / peak - 1.0) / best
    });
    let s = scale.unwrap_or(1.0);
    let speed = Axis::linspace(0.0, d.motor_max_speed_rpm, GENERATED_SPEED_NODES);
    let torque = Axis::linspace(0.0, torque_max, GENERATED_TORQUE_NODES);
    let max_rpm = d.motor_max_speed_rpm;
    let grid = Grid2::from_fn(speed, torque, |rpm, t| s * model.shape_w(rpm / max_rpm, t / torque_max));
    (grid, scale)
}

/// Efficiency map (motoring: mechanical out / electrical in) -> loss table, W.
pub fn motoring_losses(efficiency: &Grid2) -> Grid2 {
    efficiency.map(|rpm, torque, eta| rpm * RAD_PER_S_PER_RPM * torque * (1.0 / eta - 1.0))
}

/// Efficiency map (generating: electrical out / mechanical in) -> loss table, W.
pub fn generating_losses(efficiency: &Grid2) -> Grid2 {
    efficiency.map(|rpm, torque, eta| rpm * RAD_PER_S_PER_RPM * torque * (1.0 - eta))
}

/// Efficiency (motoring) of a loss table at a node: ωT / (ωT + loss).
pub fn efficiency_from_loss(rpm: f64, torque_nm: f64, loss_w: f64) -> f64 {
    let p = rpm * RAD_PER_S_PER_RPM * torque_nm;
    p / (p + loss_w)
}

/// One step's signals, for the recorder.
#[derive(Debug, Clone, Copy, Default)]
pub struct LtmStep {
    pub time_s: f64,
    pub target_speed_mps: f64,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub grade: f64,
    pub controller_output: f64,
    /// Total wheel force (motor + friction brakes), N.
    pub drive_force_n: f64,
    pub wheel_power_w: f64,
    /// Motor shaft power, W (negative while generating).
    pub motor_power_w: f64,
    /// Wheel braking power taken by the generator, W.
    pub recuperation_power_w: f64,
    pub aux_power_w: f64,
    pub battery_power_w: f64,
    pub soc: f64,
    pub battery_energy_j: f64,
    pub motor_speed_rpm: f64,
    pub motor_torque_nm: f64,
}

/// Keeps every `every`-th step in a [`Trace`] with the operating-point columns.
pub struct LtmTraceRecorder {
    pub trace: Trace,
    decimator: Decimator,
}

impl LtmTraceRecorder {
    pub fn new(capacity: usize, every: usize) -> Self {
        let decimator = Decimator::new(every);
        let n = decimator.capacity(capacity);
        let mut trace = Trace::with_capacity(n);
        trace.motor_speed_rpm.reserve(n);
        trace.motor_torque_nm.reserve(n);
        LtmTraceRecorder { trace, decimator }
    }
}

impl Recorder<LtmStep> for LtmTraceRecorder {
    fn record(&mut self, s: &LtmStep) {
        if !self.decimator.keep() {
            return;
        }
        self.trace.push(&s.as_step_record());
        self.trace.motor_speed_rpm.push(s.motor_speed_rpm);
        self.trace.motor_torque_nm.push(s.motor_torque_nm);
    }
}

impl LtmStep {
    /// The step in the AVM's record layout (the EV has no engine, no engine charging and no
    /// fuel: those columns are zero).
    #[inline]
    /// The step as the AVM records it (the LTM's own columns left out).
    pub fn as_step_record(&self) -> StepRecord {
        let s = self;
        StepRecord {
            time_s: s.time_s,
            target_speed_mps: s.target_speed_mps,
            speed_mps: s.speed_mps,
            distance_m: s.distance_m,
            grade: s.grade,
            controller_output: s.controller_output,
            drive_force_n: s.drive_force_n,
            wheel_power_w: s.wheel_power_w,
            motor_power_w: s.motor_power_w,
            recuperation_power_w: s.recuperation_power_w,
            aux_power_w: s.aux_power_w,
            battery_power_w: s.battery_power_w,
            soc: s.soc,
            battery_energy_j: s.battery_energy_j,
            ..StepRecord::default()
        }
    }
}

/// The chart trace of an LTM run, operating points kept as real pairs (see [`ChartRecorder`]).
pub struct LtmChartRecorder(pub ChartRecorder);

impl Recorder<LtmStep> for LtmChartRecorder {
    #[inline]
    fn record(&mut self, s: &LtmStep) {
        self.0.step(&s.as_step_record(), Some((s.motor_speed_rpm, s.motor_torque_nm)));
    }
}

/// Raw sums of one LTM run (SI).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LtmTotals {
    pub distance_m: f64,
    pub duration_s: f64,
    pub battery_j: f64,
    pub soc_end: f64,
    pub error_integral_m: f64,
    pub target_integral_m: f64,
    pub completed: bool,
    /// Time and distance where the car first fell [`super::FELL_BEHIND_M`] behind the target.
    pub fell_behind: Option<(f64, f64)>,
    /// Positive wheel work of the motor, J.
    pub wheel_traction_j: f64,
    /// Braking work at the wheel (generator + friction brakes), J.
    pub wheel_braking_j: f64,
    /// Braking work at the wheel taken by the generator, J.
    pub recuperated_j: f64,
    /// Work of the friction brakes (positive when braking), J.
    pub friction_j: f64,
    /// Motor shaft output while motoring, J.
    pub motor_shaft_j: f64,
    pub motoring_dc_j: f64,
    /// Battery energy recovered, J (positive).
    pub regenerated_dc_j: f64,
    pub motor_loss_j: f64,
    pub inverter_loss_j: f64,
    pub gear_loss_j: f64,
    pub aux_j: f64,
    pub road_load_j: f64,
    pub grade_j: f64,
    pub initial_kinetic_j: f64,
    pub final_kinetic_j: f64,
    pub map_clamps: u64,
    pub max_motor_torque_nm: f64,
    pub max_generator_torque_nm: f64,
}

/// Runs the LTM: the same interface as [`crate::model::avm::simulate`]. Only the electric mode
/// exists (the LTM models a battery electric drivetrain); the vehicle needs an `[ltm]` section.
pub fn simulate(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &Cycle,
    options: &SimOptions,
) -> Result<(RunResult, Option<Trace>)> {
    if mode != Mode::Electric {
        return Err(Error::input(
            "--mode",
            mode.as_str(),
            "electric (the LTM models a battery electric drivetrain only)",
        ));
    }
    crate::model::check_cycle(cycle, options.dt_s)?; // step count and grade grid before allocating
    let drive = PreparedDrive::new(cycle, options.dt_s);
    simulate_prepared(vehicle, scenario, &drive, options)
}

/// [`simulate`] with every step handed to `recorder` (`simulate --trace` writes the trace
/// CSV while the run goes).
pub fn simulate_recorded<R: Recorder<LtmStep>>(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &Cycle,
    dt_s: f64,
    recorder: &mut R,
) -> Result<RunResult> {
    if mode != Mode::Electric {
        return Err(Error::input(
            "--mode",
            mode.as_str(),
            "electric (the LTM models a battery electric drivetrain only)",
        ));
    }
    let Some(drivetrain) = &vehicle.ltm else {
        return Err(Error::input(
            format!("vehicle {}", vehicle.name),
            "ltm",
            "an [ltm] section with the drivetrain data for --model ltm (see `vehicles show leaf-ze0`)",
        ));
    };
    let prepared = PreparedLtm::new(vehicle, scenario, drivetrain)?;
    crate::model::check_cycle(cycle, dt_s)?;
    let drive = PreparedDrive::new(cycle, dt_s);
    let totals = run(&prepared, scenario, &drive, recorder);
    Ok(result_from_totals(vehicle, scenario, &prepared, &drive.name, &totals))
}

/// [`simulate`] (electric mode) on a drive already prepared for all the runs on it.
pub fn simulate_prepared(
    vehicle: &Vehicle,
    scenario: &Scenario,
    drive: &PreparedDrive,
    options: &SimOptions,
) -> Result<(RunResult, Option<Trace>)> {
    let Some(drivetrain) = &vehicle.ltm else {
        return Err(Error::input(
            format!("vehicle {}", vehicle.name),
            "ltm",
            "an [ltm] section with the drivetrain data for --model ltm (see `vehicles show leaf-ze0`)",
        ));
    };
    if (drive.dt_s - options.dt_s).abs() > 1e-12 {
        return Err(Error::Model(format!(
            "drive prepared at a {} s step, run asked for {} s",
            drive.dt_s, options.dt_s
        )));
    }
    let prepared = PreparedLtm::new(vehicle, scenario, drivetrain)?;
    let (totals, trace) = if let (true, Some(buckets)) = (options.keep_trace, options.chart_buckets) {
        let mut recorder = LtmChartRecorder(ChartRecorder::new(drive.target_mps.len(), buckets, true));
        let totals = run(&prepared, scenario, drive, &mut recorder);
        (totals, Some(recorder.0.finish()))
    } else if options.keep_trace {
        let mut recorder = LtmTraceRecorder::new(drive.target_mps.len(), options.trace_every);
        let totals = run(&prepared, scenario, drive, &mut recorder);
        (totals, Some(recorder.trace))
    } else {
        (run(&prepared, scenario, drive, &mut NoRecord), None)
    };
    Ok((result_from_totals(vehicle, scenario, &prepared, &drive.name, &totals), trace))
}

/// Turns raw sums into the reported figures (same fields as the AVM, plus `ltm`).
pub fn result_from_totals(
    vehicle: &Vehicle,
    scenario: &Scenario,
    p: &PreparedLtm,
    cycle: &str,
    t: &LtmTotals,
) -> RunResult {
    let mut result = RunResult::from_totals(
        ModelKind::Ltm,
        vehicle,
        Mode::Electric,
        cycle,
        scenario,
        t.distance_m,
        t.duration_s,
        t.battery_j,
        0.0,
    );
    result.soc_end_pct = t.soc_end * 100.0;
    result.relative_control_error =
        if t.target_integral_m > 0.0 { t.error_integral_m / t.target_integral_m } else { 0.0 };
    result.completed = t.completed;
    super::check_followed(&mut result, !t.completed, t.target_integral_m, t.fell_behind);
    result.energy = EnergyBreakdown {
        wheel_traction_kwh: j_to_kwh(t.wheel_traction_j),
        wheel_braking_kwh: j_to_kwh(t.wheel_braking_j),
        recuperated_kwh: j_to_kwh(t.recuperated_j),
        friction_brake_kwh: j_to_kwh(t.friction_j),
        engine_kwh: 0.0,
        motor_kwh: j_to_kwh(t.motor_shaft_j),
        engine_charging_kwh: 0.0,
        aux_kwh: j_to_kwh(t.aux_j),
        battery_base_kwh: 0.0,
        road_load_kwh: j_to_kwh(t.road_load_j),
        grade_kwh: j_to_kwh(t.grade_j),
    };
    let mut details = p.details.clone();
    details.motoring_dc_kwh = j_to_kwh(t.motoring_dc_j);
    details.regenerated_dc_kwh = j_to_kwh(t.regenerated_dc_j);
    details.motor_loss_kwh = j_to_kwh(t.motor_loss_j);
    details.inverter_loss_kwh = j_to_kwh(t.inverter_loss_j);
    details.gear_loss_kwh = j_to_kwh(t.gear_loss_j);
    details.map_clamps = t.map_clamps;
    details.max_motor_torque_nm = t.max_motor_torque_nm;
    details.max_generator_torque_nm = t.max_generator_torque_nm;
    result.ltm = Some(details);
    result
}

/// The fixed-step loop. Allocation-free; `sink` sees every step.
pub fn run<S: Recorder<LtmStep>>(
    p: &PreparedLtm,
    scenario: &Scenario,
    drive: &PreparedDrive,
    sink: &mut S,
) -> LtmTotals {
    let b = &p.base;
    let dt = drive.dt_s;
    let inv_dt = 1.0 / dt;
    let target = drive.target_mps.as_slice();
    let grade = &drive.grade;
    let kp = scenario.driver.p;
    let ki = scenario.driver.i;
    let anti_windup = scenario.driver.anti_windup;
    let eta_gear = p.gear_efficiency;
    let inv_eta_gear = 1.0 / eta_gear;
    // Wheel force per N m of motor torque, motoring and generating.
    let force_per_nm_motoring = p.ratio_per_radius * eta_gear;
    let force_per_nm_generating = p.ratio_per_radius * inv_eta_gear;
    let inv_friction_force = 1.0 / b.friction_force_n;
    let inv_capacity = 1.0 / p.battery_capacity_j;

    let mut speed = target.first().copied().unwrap_or(0.0);
    let mut integral = 0.0;
    let mut soc = scenario.initial_soc_pct / 100.0;
    let mut distance = 0.0;
    let mut totals = LtmTotals {
        completed: true,
        initial_kinetic_j: 0.5 * b.mass_inertia_kg * speed * speed,
        ..LtmTotals::default()
    };
    let steps = target.len().saturating_sub(1);
    let mut k = 0;
    while k < steps {
        let target_now = target[k];
        let target_next = target[k + 1];
        let sin_alpha = grade.at(distance);
        let omega = speed * p.ratio_per_radius;
        let drive_force_max = p.available_torque_nm(omega) * force_per_nm_motoring;

        // Feed-forward (section 3.3): inertia and resistances at the target speed, as a share of
        // the available drive force (or, when negative, of the friction-limited brake force).
        // A standing target asks for nothing (the brakes hold the car).
        let feed_forward_n = if target_now > 0.0 || target_next > 0.0 {
            b.mass_inertia_kg * (target_next - target_now) * inv_dt + b.resistance_n(target_now, sin_alpha)
        } else {
            0.0
        };
        let share_ff = if feed_forward_n >= 0.0 {
            if drive_force_max > 0.0 { feed_forward_n / drive_force_max } else { 1.0 }
        } else {
            feed_forward_n * inv_friction_force
        };
        // PI feedback, Eq. 1, with the AVM's anti-windup rule.
        let error = target_now - speed;
        let raw = share_ff + kp * error + ki * integral;
        let u = raw.clamp(-1.0, 1.0);
        if !anti_windup || raw == u || (raw > u && error < 0.0) || (raw < u && error > 0.0) {
            integral += dt * error;
        }
        let mut force = if u >= 0.0 { u * drive_force_max } else { u * b.friction_force_n };
        let resistance = b.resistance_n(speed, sin_alpha);
        let mut next_speed = speed + (force - resistance) * b.inv_mass_inertia_per_kg * dt;
        let mut stopping = false;
        if next_speed <= 0.0 {
            // The vehicle stops (or stands) and does not roll back: the force that stops it exactly.
            next_speed = 0.0;
            force = resistance - b.mass_inertia_kg * speed * inv_dt;
            stopping = true;
        }
        let mut mean_speed = 0.5 * (speed + next_speed);

        // Split the wheel force between motor and friction brakes.
        let mut motor_force;
        if stopping && force >= 0.0 {
            // The brakes hold the stopping or standing vehicle; the motor is off.
            motor_force = 0.0;
        } else if force >= 0.0 {
            motor_force = force.min(drive_force_max);
            // The N-T curve also holds at the step's mean speed (constant-power region).
            let limit = p.available_torque_nm(mean_speed * p.ratio_per_radius) * force_per_nm_motoring;
            if motor_force > limit {
                force -= motor_force - limit;
                motor_force = limit;
                next_speed = (speed + (force - resistance) * b.inv_mass_inertia_per_kg * dt).max(0.0);
                mean_speed = 0.5 * (speed + next_speed);
            }
        } else {
            let regen_cap = if speed > 0.0 {
                (p.regen_max_power_w / speed).min(p.available_torque_nm(omega) * force_per_nm_generating)
            } else {
                0.0
            };
            motor_force = force.max(-regen_cap);
        }
        let rpm = mean_speed * p.rpm_per_mps;
        let wheel_motor_w = motor_force * mean_speed;
        let (mut torque, mut shaft_w) = if motor_force >= 0.0 {
            (motor_force / force_per_nm_motoring, wheel_motor_w * inv_eta_gear)
        } else {
            (motor_force / force_per_nm_generating, wheel_motor_w * eta_gear)
        };
        let (mut dc_w, mut motor_loss, mut inverter_loss, clamps) = p.dc_power_w(rpm, torque, shaft_w);
        totals.map_clamps += clamps;
        let mut recuperation_w = 0.0;
        if torque < 0.0 {
            // Regeneration only when it charges and the battery can take it.
            let full = soc - (dc_w + p.aux_w) * dt * inv_capacity > 1.0;
            if dc_w >= 0.0 || full {
                motor_force = 0.0;
                torque = 0.0;
                shaft_w = 0.0;
                dc_w = 0.0;
                motor_loss = 0.0;
                inverter_loss = 0.0;
            } else {
                recuperation_w = -wheel_motor_w;
            }
        }
        let friction_force = force - motor_force;
        let wheel_motor_w = motor_force * mean_speed;
        let battery_w = dc_w + p.aux_w;
        let next_soc = soc - battery_w * dt * inv_capacity;
        if next_soc < 0.0 {
            totals.completed = false;
            break;
        }

        // Bookkeeping.
        let wheel_w = force * mean_speed;
        totals.battery_j += battery_w * dt;
        totals.aux_j += p.aux_w * dt;
        totals.wheel_traction_j += wheel_motor_w.max(0.0) * dt;
        totals.wheel_braking_j += (-wheel_w).max(0.0) * dt;
        totals.recuperated_j += recuperation_w * dt;
        totals.friction_j -= friction_force * mean_speed * dt;
        totals.motor_shaft_j += shaft_w.max(0.0) * dt;
        if torque > 0.0 {
            totals.motoring_dc_j += dc_w * dt;
            totals.max_motor_torque_nm = totals.max_motor_torque_nm.max(torque);
        } else if torque < 0.0 {
            totals.regenerated_dc_j -= dc_w * dt;
            totals.max_generator_torque_nm = totals.max_generator_torque_nm.max(-torque);
        }
        totals.motor_loss_j += motor_loss * dt;
        totals.inverter_loss_j += inverter_loss * dt;
        totals.gear_loss_j += (shaft_w - wheel_motor_w).abs() * dt;
        totals.road_load_j += (resistance - b.weight_n * sin_alpha) * mean_speed * dt;
        totals.grade_j += b.weight_n * sin_alpha * mean_speed * dt;
        totals.error_integral_m += error.abs() * dt;
        totals.target_integral_m += target_now.abs() * dt;
        if totals.fell_behind.is_none() && totals.target_integral_m - distance > super::FELL_BEHIND_M {
            totals.fell_behind = Some((k as f64 * dt, distance));
        }

        sink.record(&LtmStep {
            time_s: k as f64 * dt,
            target_speed_mps: target_now,
            speed_mps: speed,
            distance_m: distance,
            grade: sin_alpha,
            controller_output: u,
            drive_force_n: force,
            wheel_power_w: wheel_w,
            motor_power_w: shaft_w,
            recuperation_power_w: recuperation_w,
            aux_power_w: p.aux_w,
            battery_power_w: battery_w,
            soc,
            battery_energy_j: totals.battery_j,
            motor_speed_rpm: rpm,
            motor_torque_nm: torque,
        });

        distance += mean_speed * dt;
        speed = next_speed;
        soc = next_soc;
        k += 1;
    }
    totals.distance_m = distance;
    totals.duration_s = k as f64 * dt;
    totals.soc_end = soc;
    totals.final_kinetic_j = 0.5 * b.mass_inertia_kg * speed * speed;
    totals
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::{DriveKind, GradeProfile};
    use crate::units::kmh_to_mps;

    fn leaf() -> Vehicle {
        Vehicle::resolve("leaf-ze0").unwrap()
    }

    fn constant_cycle(speed_kmh: f64, duration_s: f64) -> Cycle {
        let n = duration_s as usize + 1;
        let time_s: Vec<f64> = (0..n).map(|k| k as f64).collect();
        Cycle::new("const", "test", DriveKind::StandardCycle, time_s, vec![kmh_to_mps(speed_kmh); n]).unwrap()
    }

    /// Full-power launch to 150 km/h, hold, hard stop: the N-T curve and the regeneration limit bind.
    fn launch_cycle() -> Cycle {
        let time_s = vec![0.0, 1.0, 2.0, 40.0, 60.0, 66.0, 80.0];
        let speed = [0.0, 0.0, 150.0, 150.0, 100.0, 0.0, 0.0].map(kmh_to_mps).to_vec();
        Cycle::new("launch", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
    }

    fn traced(vehicle: &Vehicle, scenario: &Scenario, cycle: &Cycle) -> (RunResult, Trace) {
        let options = SimOptions { keep_trace: true, ..SimOptions::default() };
        let (result, trace) = simulate(vehicle, scenario, Mode::Electric, cycle, &options).unwrap();
        (result, trace.unwrap())
    }

    fn prepared(vehicle: &Vehicle, scenario: &Scenario) -> PreparedLtm {
        PreparedLtm::new(vehicle, scenario, vehicle.ltm.as_ref().unwrap()).unwrap()
    }

    #[test]
    fn n_t_limit_is_never_exceeded() {
        let vehicle = leaf();
        let scenario = Scenario { initial_soc_pct: 60.0, ..Scenario::test_cycle() };
        let d = vehicle.ltm.as_ref().unwrap();
        for cycle in [launch_cycle(), Cycle::nedc()] {
            let (result, trace) = traced(&vehicle, &scenario, &cycle);
            let mut at_limit = 0;
            for k in 0..trace.len() {
                let omega = trace.motor_speed_rpm[k] * RAD_PER_S_PER_RPM;
                let limit = d.max_torque_nm(omega);
                let torque = trace.motor_torque_nm[k];
                assert!(
                    torque.abs() <= limit * (1.0 + 1e-12) + 1e-12,
                    "step {k}: {torque} N m > {limit} N m at {omega} rad/s"
                );
                assert!(torque * omega <= d.motor_max_power_kw * 1e3 * (1.0 + 1e-12));
                if torque >= 0.999 * limit {
                    at_limit += 1;
                }
            }
            if cycle.name == "launch" {
                assert!(at_limit > 100, "the launch should run on the N-T curve: {at_limit} steps");
                let details = result.ltm.unwrap();
                assert!((details.max_motor_torque_nm - d.motor_max_torque_nm).abs() < 1e-9);
            }
            assert!(trace.controller_output.iter().all(|u| (-1.0..=1.0).contains(u)));
            // Regeneration stays within its wheel-power limit.
            let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
            assert!(max_rec <= d.regen_max_power_kw * 1e3 * (1.0 + 1e-12), "{max_rec}");
        }
    }

    #[test]
    fn energy_bookkeeping_closes() {
        let vehicle = leaf();
        let mut scenario = Scenario { initial_soc_pct: 80.0, ..Scenario::real_drive() };
        scenario.ltm_aux_loads = true;
        let grade =
            GradeProfile { distance_m: vec![0.0, 3000.0, 6000.0, 11_000.0], grade: vec![0.0, 0.04, -0.05, 0.0] };
        for cycle in [Cycle::nedc().with_grade(grade), launch_cycle()] {
            let p = prepared(&vehicle, &scenario);
            let drive = PreparedDrive::new(&cycle, 0.1);
            let t = run(&p, &scenario, &drive, &mut NoRecord);
            assert!(t.completed);
            // Mechanics: net wheel work (motor + friction brakes) = Δ kinetic energy + road load + grade.
            let wheel_net = t.wheel_traction_j - t.recuperated_j - t.friction_j;
            let mech = t.final_kinetic_j - t.initial_kinetic_j + t.road_load_j + t.grade_j;
            assert!((wheel_net - mech).abs() < 1e-9 * t.wheel_traction_j, "{}: {wheel_net} vs {mech}", cycle.name);
            // Braking work is split between generator and friction brakes.
            assert!((t.wheel_braking_j - t.recuperated_j - t.friction_j).abs() < 1e-6 * t.wheel_braking_j);
            // Battery: motor wheel work + gear + motor + inverter losses + DC loads.
            let battery =
                t.wheel_traction_j - t.recuperated_j + t.gear_loss_j + t.motor_loss_j + t.inverter_loss_j + t.aux_j;
            assert!((t.battery_j - battery).abs() < 1e-9 * t.motoring_dc_j, "{} vs {battery}", t.battery_j);
            assert!((t.battery_j - (t.motoring_dc_j - t.regenerated_dc_j + t.aux_j)).abs() < 1e-9 * t.motoring_dc_j);
            assert!((t.aux_j - p.aux_w * t.duration_s).abs() < 1e-6 * t.aux_j);
            assert!(t.regenerated_dc_j > 0.0 && t.motor_loss_j > 0.0 && t.inverter_loss_j > 0.0 && t.gear_loss_j > 0.0);
            // SoC follows the battery energy.
            let soc = scenario.initial_soc_pct / 100.0 - t.battery_j / p.battery_capacity_j;
            assert!((t.soc_end - soc).abs() < 1e-9);
        }
    }

    #[test]
    fn constant_speed_equals_the_hand_calculation_from_the_map() {
        let vehicle = leaf();
        let scenario = Scenario::test_cycle();
        let d = vehicle.ltm.as_ref().unwrap();
        let p = prepared(&vehicle, &scenario);
        for speed_kmh in [30.0, 50.0, 100.0] {
            let cycle = constant_cycle(speed_kmh, 600.0);
            let (result, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
            let v = kmh_to_mps(speed_kmh);
            // By hand: road load -> wheel torque -> motor torque and speed -> map losses.
            let force = p.base.resistance_n(v, 0.0);
            let torque = force * d.wheel_dynamic_radius_m / (d.gear_ratio * d.gear_efficiency);
            let rpm = v / d.wheel_dynamic_radius_m * d.gear_ratio * 60.0 / (2.0 * std::f64::consts::PI);
            let (motor_loss, clamped) = p.motor_motoring.at(rpm, torque);
            assert!(!clamped);
            let i = &d.inverter;
            let current = torque * i.phase_current_a_per_nm;
            let inverter_loss = i.standby_w + i.linear_w_per_a * current + i.resistance_ohm * current * current;
            let dc_w = force * v / d.gear_efficiency + motor_loss + inverter_loss;
            let expected_kwh = j_to_kwh(dc_w * 600.0);
            assert!(
                (result.battery_kwh - expected_kwh).abs() < 1e-9 * expected_kwh,
                "{speed_kmh} km/h: {} vs {expected_kwh}",
                result.battery_kwh
            );
            assert!((result.distance_km - v * 0.6).abs() < 1e-9);
            assert_eq!(result.relative_control_error, 0.0);
            // The map reproduces the loss model it was generated from to within the interpolation error.
            let s = result.ltm.as_ref().unwrap().loss_model_scale.unwrap();
            let model_loss = s * d.motor_loss.shape_w(rpm / d.motor_max_speed_rpm, torque / d.motor_max_torque_nm);
            assert!((motor_loss - model_loss).abs() < 0.02 * model_loss, "{motor_loss} vs {model_loss}");
        }
    }

    #[test]
    fn generated_map_peaks_at_the_calibrated_efficiency() {
        let vehicle = leaf();
        let d = vehicle.ltm.as_ref().unwrap();
        let (grid, scale) = generated_motor_losses(d);
        assert!(scale.unwrap() > 0.0);
        let mut best: f64 = 0.0;
        for (i, &rpm) in grid.speed.nodes().iter().enumerate() {
            for (j, &torque) in grid.torque.nodes().iter().enumerate() {
                if rpm > 0.0 && torque > 0.0 && torque <= d.max_torque_nm(rpm * RAD_PER_S_PER_RPM) {
                    best = best.max(efficiency_from_loss(rpm, torque, grid.node(i, j)));
                }
            }
        }
        let peak = d.motor_loss.peak_efficiency.unwrap();
        assert!(best <= peak + 1e-9 && best > peak - 0.005, "best node {best} vs calibrated peak {peak}");
    }

    #[test]
    fn feed_forward_driver_follows_nedc_closer_than_the_avm() {
        let vehicle = leaf();
        let scenario = Scenario::test_cycle();
        let cycle = Cycle::nedc();
        let (ltm, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        let (avm, _) =
            crate::model::avm::simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        eprintln!(
            "relative control error NEDC: LTM {:.5} %, AVM {:.5} %",
            ltm.relative_control_error * 100.0,
            avm.relative_control_error * 100.0
        );
        assert!(ltm.relative_control_error < avm.relative_control_error);
        assert!((ltm.distance_km - avm.distance_km).abs() < 0.05);
        // Without the feed-forward share (PI only) the same loop lags like the AVM.
        assert!(avm.relative_control_error > 1e-3);
    }

    #[test]
    fn switches_change_the_result_the_right_way() {
        let vehicle = leaf();
        let scenario = Scenario::test_cycle();
        let cycle = Cycle::nedc();
        let base = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
        let mut no_inverter = vehicle.clone();
        no_inverter.ltm.as_mut().unwrap().inverter_losses = false;
        let without = simulate(&no_inverter, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
        assert!(without.km_per_kwh > base.km_per_kwh);
        assert_eq!(without.ltm.as_ref().unwrap().inverter_loss_kwh, 0.0);
        let with_aux = Scenario { ltm_aux_loads: true, ..scenario.clone() };
        let aux = simulate(&vehicle, &with_aux, Mode::Electric, &cycle, &SimOptions::default()).unwrap().0;
        let expected_aux_kwh = j_to_kwh((with_aux.aux_total_w() + vehicle.battery_base_load_w) * aux.duration_s);
        assert!((aux.battery_kwh - base.battery_kwh - expected_aux_kwh).abs() < 1e-9);
        assert_eq!(base.model, ModelKind::Ltm);
        assert_eq!(base.fuel_kg, 0.0);
    }

    #[test]
    fn drivetrain_round_trips_through_toml_and_is_validated() {
        let vehicle = leaf();
        let again = Vehicle::from_toml_str(&vehicle.to_toml(), "round-trip").unwrap();
        assert_eq!(vehicle, again);
        let text =
            Vehicle::built_in_toml("leaf-ze0").unwrap().replace("gear_efficiency = 0.97", "gear_efficiency = 1.5");
        let err = Vehicle::from_toml_str(&text, "bad.toml").unwrap_err().to_string();
        assert!(err.contains("bad.toml") && err.contains("ltm.gear_efficiency"), "{err}");
        let text = Vehicle::built_in_toml("leaf-ze0")
            .unwrap()
            .replace("constant_w = 100.0", "constant_w = 100.0\nspare_w = 1.0");
        let err = Vehicle::from_toml_str(&text, "typo.toml").unwrap_err().to_string();
        assert!(err.contains("typo.toml") && err.contains("line") && err.contains("spare_w"), "{err}");
    }

    #[test]
    fn standstill_draws_nothing_without_aux() {
        let vehicle = leaf();
        let (result, _) = simulate(
            &vehicle,
            &Scenario::test_cycle(),
            Mode::Electric,
            &constant_cycle(0.0, 100.0),
            &SimOptions::default(),
        )
        .unwrap();
        assert_eq!(result.battery_kwh, 0.0);
        assert!(result.km_per_kwh.is_nan());
    }

    #[test]
    fn wrong_mode_or_missing_drivetrain_is_an_input_error() {
        let vehicle = leaf();
        let err = simulate(&vehicle, &Scenario::test_cycle(), Mode::Hybrid, &Cycle::nedc(), &SimOptions::default())
            .unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("electric"), "{err}");
        let x5 = Vehicle::resolve("x5-40e").unwrap();
        let err =
            simulate(&x5, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("[ltm]"), "{err}");
    }

    #[test]
    fn full_battery_takes_no_regeneration() {
        let vehicle = leaf();
        let scenario = Scenario::test_cycle();
        let grade = GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![-0.06, -0.06] };
        let cycle = constant_cycle(50.0, 600.0).with_grade(grade);
        let (result, trace) = traced(&vehicle, &scenario, &cycle);
        assert!(trace.soc.iter().all(|&s| (0.0..=1.0).contains(&s)));
        assert!(result.energy.friction_brake_kwh > 0.0);
        let half = Scenario { initial_soc_pct: 50.0, ..scenario };
        let (charged, _) = traced(&vehicle, &half, &cycle);
        assert!(charged.battery_kwh < 0.0 && charged.soc_end_pct > 50.0);
    }

    /// The digitised Leaf maps of the shared reference data load through the CSV path; their
    /// efficiencies are compared with the generated default at the maps' own nodes inside the
    /// N-T envelope.
    #[test]
    #[ignore = "needs ../shared/reference"]
    fn reference_leaf_maps_load_and_compare_with_the_generated_default() {
        let folder =
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/vehicles/nissan_leaf_maps"));
        assert!(folder.exists(), "reference maps {} not found: this test needs them", folder.display());
        let vehicle = leaf();
        let d = vehicle.ltm.as_ref().unwrap();
        let (generated, _) = generated_motor_losses(d);
        let motor = EfficiencyMap::from_csv_file(&folder.join("leaf_motor_efficiency_motoring.csv")).unwrap();
        let regen = EfficiencyMap::from_csv_file(&folder.join("leaf_motor_efficiency_regen.csv")).unwrap();
        let inverter = EfficiencyMap::from_csv_file(&folder.join("leaf_inverter_efficiency_motoring.csv")).unwrap();
        assert_eq!((motor.grid.speed.len(), motor.grid.torque.len()), (15, 15));
        assert!(
            motor.filled_cells > 50 && inverter.filled_cells > 50,
            "the maps mark the outside of the envelope with 0"
        );
        let inside = |rpm: f64, torque: f64| torque <= d.max_torque_nm(rpm * RAD_PER_S_PER_RPM);
        let (mut sum, mut sum_abs, mut n) = (0.0, 0.0, 0);
        let (mut interior_sum, mut interior_n) = (0.0, 0);
        for (i, &rpm) in motor.grid.speed.nodes().iter().enumerate() {
            for (j, &torque) in motor.grid.torque.nodes().iter().enumerate() {
                if inside(rpm, torque) {
                    let ours = efficiency_from_loss(rpm, torque, generated.at(rpm, torque).0);
                    let diff = ours - motor.grid.node(i, j);
                    sum += diff;
                    sum_abs += diff.abs();
                    n += 1;
                    // Without the lowest speed row and torque column (flat, implausible values).
                    if i > 0 && j > 0 {
                        interior_sum += diff;
                        interior_n += 1;
                    }
                    // The "regenerative" map is the motoring map minus 15 points (NOTES.md).
                    assert!((motor.grid.node(i, j) - regen.grid.node(i, j) - 0.15).abs() < 1e-9);
                }
            }
        }
        let (mean, mean_abs) = (sum / n as f64 * 100.0, sum_abs / n as f64 * 100.0);
        eprintln!(
            "motor map: generated minus reference over {n} nodes: mean {mean:+.2} points, mean |diff| {mean_abs:.2} points; without the lowest speed row and torque column ({interior_n} nodes): mean {:+.2} points",
            interior_sum / interior_n as f64 * 100.0
        );
        assert!(n > 100 && mean_abs < 10.0, "mean |diff| {mean_abs}");

        // Inverter: the loss model's efficiency (AC out / DC in) at the reference map's nodes.
        let p = prepared(&vehicle, &Scenario::test_cycle());
        let (mut sum, mut sum_abs, mut n) = (0.0, 0.0, 0);
        for (i, &rpm) in inverter.grid.speed.nodes().iter().enumerate() {
            for (j, &torque) in inverter.grid.torque.nodes().iter().enumerate() {
                if inside(rpm, torque) {
                    let ac = rpm * RAD_PER_S_PER_RPM * torque + generated.at(rpm, torque).0;
                    let ours = ac / (ac + p.inverter_loss_w(rpm, torque).0);
                    let diff = ours - inverter.grid.node(i, j);
                    sum += diff;
                    sum_abs += diff.abs();
                    n += 1;
                }
            }
        }
        let (mean, mean_abs) = (sum / n as f64 * 100.0, sum_abs / n as f64 * 100.0);
        eprintln!(
            "inverter map: loss model minus reference over {n} nodes: mean {mean:+.2} points, mean |diff| {mean_abs:.2} points"
        );
        assert!(n > 100 && mean_abs < 10.0, "mean |diff| {mean_abs}");

        // The whole model runs on the reference maps.
        let mut with_maps = vehicle.clone();
        with_maps.ltm.as_mut().unwrap().maps = MapFiles {
            motor_motoring_csv: Some(folder.join("leaf_motor_efficiency_motoring.csv")),
            motor_generating_csv: Some(folder.join("leaf_motor_efficiency_regen.csv")),
            inverter_motoring_csv: Some(folder.join("leaf_inverter_efficiency_motoring.csv")),
            inverter_generating_csv: Some(folder.join("leaf_inverter_efficiency_regen.csv")),
        };
        let (result, _) =
            simulate(&with_maps, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default())
                .unwrap();
        let details = result.ltm.as_ref().unwrap();
        eprintln!(
            "NEDC with the reference maps: {:.3} km/kWh, {} clamped look-ups",
            result.km_per_kwh, details.map_clamps
        );
        assert!(details.map_clamps > 0, "the reference maps start at 203 rpm and 4.4 N m");
        assert!(result.km_per_kwh > 5.0 && result.km_per_kwh < 12.0);
    }
}
