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

pub mod drivetrain;
pub mod maps;

use serde::Serialize;

use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::model::avm::{Prepared, PreparedDrive};
use crate::model::{EnergyBreakdown, ModelKind, Mode, RunResult, SimOptions, Trace};
use crate::scenario::Scenario;
use crate::units::{j_to_kwh, kwh_to_j};
use crate::vehicle::Vehicle;

pub use drivetrain::{Drivetrain, InverterLossModel, MapFiles, MotorLossModel, RAD_PER_S_PER_RPM};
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

/// Inverter losses in the loop.
#[derive(Debug, Clone, PartialEq)]
pub enum InverterLoss {
    /// `standby + linear × |T| + quadratic × T²`, W (the loss model with I = a |T|).
    Model { standby_w: f64, linear_w_per_nm: f64, quadratic_w_per_nm2: f64 },
    /// Loss tables over (rpm, N m), W.
    Map { motoring: Grid2, generating: Grid2 },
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
                    Some(peak) => format!("generated from the loss model, calibrated to {:.1} % peak efficiency", peak * 100.0),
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

/// Receives every step; [`NoTrace`] costs nothing.
pub trait StepSink {
    fn record(&mut self, step: &LtmStep);
}

pub struct NoTrace;

impl StepSink for NoTrace {
    #[inline(always)]
    fn record(&mut self, _step: &LtmStep) {}
}

/// Keeps every `every`-th step in a [`Trace`] with the operating-point columns.
pub struct LtmTraceRecorder {
    pub trace: Trace,
    every: usize,
    count: usize,
}

impl LtmTraceRecorder {
    pub fn new(capacity: usize, every: usize) -> Self {
        let every = every.max(1);
        let n = capacity / every + 2;
        let mut trace = Trace::with_capacity(n);
        trace.motor_speed_rpm.reserve(n);
        trace.motor_torque_nm.reserve(n);
        LtmTraceRecorder { trace, every, count: 0 }
    }
}

impl StepSink for LtmTraceRecorder {
    fn record(&mut self, s: &LtmStep) {
        let keep = self.count % self.every == 0;
        self.count += 1;
        if !keep {
            return;
        }
        let t = &mut self.trace;
        t.time_s.push(s.time_s);
        t.target_speed_mps.push(s.target_speed_mps);
        t.speed_mps.push(s.speed_mps);
        t.distance_m.push(s.distance_m);
        t.grade.push(s.grade);
        t.controller_output.push(s.controller_output);
        t.drive_force_n.push(s.drive_force_n);
        t.wheel_power_w.push(s.wheel_power_w);
        t.engine_power_w.push(0.0);
        t.motor_power_w.push(s.motor_power_w);
        t.recuperation_power_w.push(s.recuperation_power_w);
        t.charging_power_w.push(0.0);
        t.aux_power_w.push(s.aux_power_w);
        t.battery_power_w.push(s.battery_power_w);
        t.fuel_rate_kg_per_s.push(0.0);
        t.soc.push(s.soc);
        t.battery_energy_j.push(s.battery_energy_j);
        t.fuel_energy_j.push(0.0);
        t.motor_speed_rpm.push(s.motor_speed_rpm);
        t.motor_torque_nm.push(s.motor_torque_nm);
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
        return Err(Error::input("--mode", mode.as_str(), "electric (the LTM models a battery electric drivetrain only)"));
    }
    let Some(drivetrain) = &vehicle.ltm else {
        return Err(Error::input(
            format!("vehicle {}", vehicle.name),
            "ltm",
            "an [ltm] section with the drivetrain data for --model ltm (see `vehicles show leaf-ze0`)",
        ));
    };
    let prepared = PreparedLtm::new(vehicle, scenario, drivetrain)?;
    let drive = PreparedDrive::new(cycle, options.dt_s);
    let (totals, trace) = if options.keep_trace {
        let mut recorder = LtmTraceRecorder::new(drive.target_mps.len(), options.trace_every);
        let totals = run(&prepared, scenario, &drive, &mut recorder);
        (totals, Some(recorder.trace))
    } else {
        (run(&prepared, scenario, &drive, &mut NoTrace), None)
    };
    Ok((result_from_totals(vehicle, scenario, &prepared, &cycle.name, &totals), trace))
}

/// Turns raw sums into the reported figures (same fields as the AVM, plus `ltm`).
pub fn result_from_totals(vehicle: &Vehicle, scenario: &Scenario, p: &PreparedLtm, cycle: &str, t: &LtmTotals) -> RunResult {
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
    result.relative_control_error = if t.target_integral_m > 0.0 { t.error_integral_m / t.target_integral_m } else { 0.0 };
    result.completed = t.completed;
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
pub fn run<S: StepSink>(p: &PreparedLtm, scenario: &Scenario, drive: &PreparedDrive, sink: &mut S) -> LtmTotals {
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
        let feed_forward_n = b.mass_inertia_kg * (target_next - target_now) * inv_dt + b.resistance_n(target_now, sin_alpha);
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
        if next_speed < 0.0 {
            // The vehicle stops and does not roll back: the force that stops it exactly.
            next_speed = 0.0;
            force = resistance - b.mass_inertia_kg * speed * inv_dt;
        }
        let mut mean_speed = 0.5 * (speed + next_speed);

        // Split the wheel force between motor and friction brakes.
        let mut motor_force;
        if force >= 0.0 {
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
