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

use crate::vehicle::drivetrain::{Drivetrain, RAD_PER_S_PER_RPM};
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

/// Per-run constants of the LTM loop, derived once.
#[derive(Debug, Clone, Copy)]
struct LoopConstants {
    dt: f64,
    inv_dt: f64,
    eta_gear: f64,
    inv_eta_gear: f64,
    /// Wheel force per N m of motor torque, motoring (× η_gear) and generating (÷ η_gear).
    force_per_nm_motoring: f64,
    force_per_nm_generating: f64,
    inv_friction_force: f64,
    inv_capacity: f64,
    /// Steps of the feed-forward's preview window (at least one).
    preview_steps: usize,
}

impl LoopConstants {
    fn new(p: &PreparedLtm, scenario: &Scenario, dt: f64) -> LoopConstants {
        let eta_gear = p.gear_efficiency;
        LoopConstants {
            dt,
            inv_dt: 1.0 / dt,
            eta_gear,
            inv_eta_gear: 1.0 / eta_gear,
            force_per_nm_motoring: p.ratio_per_radius * eta_gear,
            force_per_nm_generating: p.ratio_per_radius / eta_gear,
            inv_friction_force: 1.0 / p.base.friction_force_n,
            inv_capacity: 1.0 / p.battery_capacity_j,
            preview_steps: ((scenario.ltm_feed_forward_window_s / dt).round() as usize).max(1),
        }
    }
}

/// The LTM's two-degree-of-freedom driver (section 3.3): a feed-forward from the target speed
/// plus the PI feedback of Eq. 1.
#[derive(Debug, Clone, Copy)]
struct LtmDriver {
    kp: f64,
    ki: f64,
    anti_windup: bool,
    integral_m: f64,
}

impl LtmDriver {
    /// Feed-forward (section 3.3): inertia and resistances at the target speed, as a share of
    /// the available drive force (or, when negative, of the friction-limited brake force). The
    /// inertia term takes the target's mean slope over the preview window ahead
    /// ([`Scenario::ltm_feed_forward_window_s`]); a standing target asks for nothing (the
    /// brakes hold the car).
    #[inline(always)]
    fn feed_forward_share(
        p: &PreparedLtm,
        c: &LoopConstants,
        target: &[f64],
        k: usize,
        sin_alpha: f64,
        drive_force_max: f64,
    ) -> f64 {
        let b = &p.base;
        let (target_now, target_next) = (target[k], target[k + 1]);
        if target_now <= 0.0 && target_next <= 0.0 {
            return 0.0;
        }
        let ahead = (k + c.preview_steps).min(target.len() - 1);
        let slope = (target[ahead] - target_now) * c.inv_dt / (ahead - k) as f64;
        let feed_forward_n = b.mass_inertia_kg * slope + b.resistance_n(target_now, sin_alpha);
        if feed_forward_n >= 0.0 {
            if drive_force_max > 0.0 { feed_forward_n / drive_force_max } else { 1.0 }
        } else {
            feed_forward_n * c.inv_friction_force
        }
    }

    /// PI feedback, Eq. 1, added to the feed-forward share, with the AVM's anti-windup rule;
    /// limited to [-1, 1].
    #[inline(always)]
    fn output(&mut self, share_ff: f64, error_mps: f64, dt: f64) -> f64 {
        let raw = share_ff + self.kp * error_mps + self.ki * self.integral_m;
        let u = raw.clamp(-1.0, 1.0);
        if !self.anti_windup || raw == u || (raw > u && error_mps < 0.0) || (raw < u && error_mps > 0.0) {
            self.integral_m += dt * error_mps;
        }
        u
    }
}

/// One step of the vehicle's motion (Eq. 4) with the wheel force split between the motor and
/// the friction brakes.
#[derive(Debug, Clone, Copy)]
struct LtmMotion {
    /// Total wheel force, N.
    force_n: f64,
    resistance_n: f64,
    next_speed_mps: f64,
    mean_speed_mps: f64,
    /// The motor's share of the wheel force, N (negative while generating).
    motor_force_n: f64,
}

impl LtmMotion {
    /// Equation of motion (explicit Euler) and the motor/brake split: the motor drives within
    /// the N-T curve (also at the step's mean speed), generates within the regeneration power
    /// and the N-T curve, and the friction brakes take the rest; a vehicle that stops does not
    /// roll back (the brakes hold it, the motor is off).
    #[inline(always)]
    fn step(p: &PreparedLtm, c: &LoopConstants, u: f64, speed: f64, sin_alpha: f64, drive_force_max: f64) -> LtmMotion {
        let b = &p.base;
        let mut force_n = if u >= 0.0 { u * drive_force_max } else { u * b.friction_force_n };
        let resistance_n = b.resistance_n(speed, sin_alpha);
        let mut next_speed_mps = speed + (force_n - resistance_n) * b.inv_mass_inertia_per_kg * c.dt;
        let mut stopping = false;
        if next_speed_mps <= 0.0 {
            // The vehicle stops (or stands) and does not roll back: the force that stops it exactly.
            next_speed_mps = 0.0;
            force_n = resistance_n - b.mass_inertia_kg * speed * c.inv_dt;
            stopping = true;
        }
        let mut mean_speed_mps = 0.5 * (speed + next_speed_mps);
        let motor_force_n = if stopping && force_n >= 0.0 {
            0.0
        } else if force_n >= 0.0 {
            let mut motor = force_n.min(drive_force_max);
            // The N-T curve also holds at the step's mean speed (constant-power region).
            let limit = p.available_torque_nm(mean_speed_mps * p.ratio_per_radius) * c.force_per_nm_motoring;
            if motor > limit {
                force_n -= motor - limit;
                motor = limit;
                next_speed_mps = (speed + (force_n - resistance_n) * b.inv_mass_inertia_per_kg * c.dt).max(0.0);
                mean_speed_mps = 0.5 * (speed + next_speed_mps);
            }
            motor
        } else {
            let regen_cap = if speed > 0.0 {
                (p.regen_max_power_w / speed)
                    .min(p.available_torque_nm(speed * p.ratio_per_radius) * c.force_per_nm_generating)
            } else {
                0.0
            };
            force_n.max(-regen_cap)
        };
        LtmMotion { force_n, resistance_n, next_speed_mps, mean_speed_mps, motor_force_n }
    }
}

/// The motor's operating point and its electrical side for one step.
#[derive(Debug, Clone, Copy, Default)]
struct Electrical {
    rpm: f64,
    torque_nm: f64,
    shaft_w: f64,
    dc_w: f64,
    motor_loss_w: f64,
    inverter_loss_w: f64,
    recuperation_w: f64,
    clamps: u64,
}

impl Electrical {
    /// Torque and shaft power from the motor force through the gear, DC power from the loss
    /// maps; regeneration only when it charges and the battery can take it (otherwise the
    /// friction brakes take the whole braking force and `motion.motor_force_n` becomes 0).
    #[inline(always)]
    fn of(p: &PreparedLtm, c: &LoopConstants, motion: &mut LtmMotion, soc: f64) -> Electrical {
        let rpm = motion.mean_speed_mps * p.rpm_per_mps;
        let wheel_motor_w = motion.motor_force_n * motion.mean_speed_mps;
        let (torque_nm, shaft_w) = if motion.motor_force_n >= 0.0 {
            (motion.motor_force_n / c.force_per_nm_motoring, wheel_motor_w * c.inv_eta_gear)
        } else {
            (motion.motor_force_n / c.force_per_nm_generating, wheel_motor_w * c.eta_gear)
        };
        let (dc_w, motor_loss_w, inverter_loss_w, clamps) = p.dc_power_w(rpm, torque_nm, shaft_w);
        let mut e =
            Electrical { rpm, torque_nm, shaft_w, dc_w, motor_loss_w, inverter_loss_w, recuperation_w: 0.0, clamps };
        if torque_nm < 0.0 {
            let full = soc - (dc_w + p.aux_w) * c.dt * c.inv_capacity > 1.0;
            if dc_w >= 0.0 || full {
                motion.motor_force_n = 0.0;
                e = Electrical { rpm, clamps, ..Electrical::default() };
            } else {
                e.recuperation_w = -wheel_motor_w;
            }
        }
        e
    }
}

impl LtmTotals {
    /// Adds one step's energies (J) and control-error integrals (m).
    #[inline(always)]
    fn add_step(
        &mut self,
        p: &PreparedLtm,
        m: &LtmMotion,
        e: &Electrical,
        sin_alpha: f64,
        error_mps: f64,
        target_mps: f64,
        dt: f64,
    ) {
        let b = &p.base;
        let wheel_w = m.force_n * m.mean_speed_mps;
        let wheel_motor_w = m.motor_force_n * m.mean_speed_mps;
        let friction_force_n = m.force_n - m.motor_force_n;
        self.map_clamps += e.clamps;
        self.battery_j += (e.dc_w + p.aux_w) * dt;
        self.aux_j += p.aux_w * dt;
        self.wheel_traction_j += wheel_motor_w.max(0.0) * dt;
        self.wheel_braking_j += (-wheel_w).max(0.0) * dt;
        self.recuperated_j += e.recuperation_w * dt;
        self.friction_j -= friction_force_n * m.mean_speed_mps * dt;
        self.motor_shaft_j += e.shaft_w.max(0.0) * dt;
        if e.torque_nm > 0.0 {
            self.motoring_dc_j += e.dc_w * dt;
            self.max_motor_torque_nm = self.max_motor_torque_nm.max(e.torque_nm);
        } else if e.torque_nm < 0.0 {
            self.regenerated_dc_j -= e.dc_w * dt;
            self.max_generator_torque_nm = self.max_generator_torque_nm.max(-e.torque_nm);
        }
        self.motor_loss_j += e.motor_loss_w * dt;
        self.inverter_loss_j += e.inverter_loss_w * dt;
        self.gear_loss_j += (e.shaft_w - wheel_motor_w).abs() * dt;
        self.road_load_j += (m.resistance_n - b.weight_n * sin_alpha) * m.mean_speed_mps * dt;
        self.grade_j += b.weight_n * sin_alpha * m.mean_speed_mps * dt;
        self.error_integral_m += error_mps.abs() * dt;
        self.target_integral_m += target_mps.abs() * dt;
    }
}

/// The fixed-step loop: driver (feed-forward + PI), motion and motor/brake split, motor and
/// inverter maps, battery. Allocation-free; `sink` sees every step.
pub fn run<S: Recorder<LtmStep>>(
    p: &PreparedLtm,
    scenario: &Scenario,
    drive: &PreparedDrive,
    sink: &mut S,
) -> LtmTotals {
    let b = &p.base;
    let c = LoopConstants::new(p, scenario, drive.dt_s);
    let target = drive.target_mps.as_slice();
    let mut driver = LtmDriver {
        kp: scenario.driver.p,
        ki: scenario.driver.i,
        anti_windup: scenario.driver.anti_windup,
        integral_m: 0.0,
    };
    let mut speed = target.first().copied().unwrap_or(0.0);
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
        let sin_alpha = drive.grade.at(distance);
        let drive_force_max = p.available_torque_nm(speed * p.ratio_per_radius) * c.force_per_nm_motoring;
        let share_ff = LtmDriver::feed_forward_share(p, &c, target, k, sin_alpha, drive_force_max);
        let error = target[k] - speed;
        let u = driver.output(share_ff, error, c.dt);
        let mut motion = LtmMotion::step(p, &c, u, speed, sin_alpha, drive_force_max);
        let e = Electrical::of(p, &c, &mut motion, soc);
        let battery_w = e.dc_w + p.aux_w;
        let next_soc = soc - battery_w * c.dt * c.inv_capacity;
        if next_soc < 0.0 {
            totals.completed = false;
            break;
        }
        totals.add_step(p, &motion, &e, sin_alpha, error, target[k], c.dt);
        if totals.fell_behind.is_none() && totals.target_integral_m - distance > super::FELL_BEHIND_M {
            totals.fell_behind = Some((k as f64 * c.dt, distance));
        }
        sink.record(&LtmStep {
            time_s: k as f64 * c.dt,
            target_speed_mps: target[k],
            speed_mps: speed,
            distance_m: distance,
            grade: sin_alpha,
            controller_output: u,
            drive_force_n: motion.force_n,
            wheel_power_w: motion.force_n * motion.mean_speed_mps,
            motor_power_w: e.shaft_w,
            recuperation_power_w: e.recuperation_w,
            aux_power_w: p.aux_w,
            battery_power_w: battery_w,
            soc,
            battery_energy_j: totals.battery_j,
            motor_speed_rpm: e.rpm,
            motor_torque_nm: e.torque_nm,
        });
        distance += motion.mean_speed_mps * c.dt;
        speed = motion.next_speed_mps;
        soc = next_soc;
        k += 1;
    }
    totals.distance_m = distance;
    totals.duration_s = k as f64 * c.dt;
    totals.soc_end = soc;
    totals.final_kinetic_j = 0.5 * b.mass_inertia_kg * speed * speed;
    totals
}

#[cfg(test)]
mod tests;
