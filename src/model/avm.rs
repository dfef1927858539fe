//! The averaged value model (AVM) of the thesis, sections 3.1-3.2.
//!
//! One fixed-step loop (0.1 s): PI driver (Eq. 1) -> maximum drive force (Eqs. 2-3) ->
//! equation of motion with drag, rolling and grade resistance (Eqs. 4-8) -> power split
//! (section 3.2.4) -> fuel mass flow (Eq. 9) and battery power (Eq. 10) -> SoC, energy and
//! well-to-wheel CO2 (section 3.2.7, Table 1) and the relative control error (Eq. 11).
//!
//! The loop works on a flat [`Prepared`] struct of SI coefficients and preallocated inputs; it
//! allocates nothing per step and builds no error values. Traces are recorded through a
//! generic [`Recorder`], so a run without a trace compiles to the bare arithmetic.
//!
//! Choices where the thesis is silent are parameters of [`Scenario`] and are listed in
//! ARCHITECTURE.md: braking force limited by tyre friction only (not by Eq. 3), ICE-mode drive
//! force limited by the engine power, engine off while braking in hybrid modes, ICE charging
//! limited like recuperation by the maximum charging power, the drive ends when the battery is
//! empty and no engine can take over.

use crate::cycle::{Cycle, UniformGrade};
use crate::error::{Error, Result};
use crate::model::{
    ChartRecorder, Decimator, EnergyBreakdown, Mode, ModelKind, RunResult, SimOptions, StepRecord, Trace,
};
pub use crate::model::{NoRecord, Recorder};
use crate::scenario::Scenario;
use crate::units::{GRAVITY_MPS2, g_per_kwh_to_kg_per_j, j_to_kwh, kwh_to_j, l_per_h_to_kg_per_s};
use crate::vehicle::Vehicle;

/// Distance step of the grade lookup grid, m.
pub const GRADE_STEP_M: f64 = 1.0;

/// SI coefficients of one vehicle x scenario, computed once per run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    /// m λ, kg (Eq. 4).
    pub mass_inertia_kg: f64,
    pub inv_mass_inertia_per_kg: f64,
    /// m g, N (Eq. 8 without sin α).
    pub weight_n: f64,
    /// Friction limit m g f_f, N (Eq. 2).
    pub friction_force_n: f64,
    /// Road load c0 + c1 v + c2 v²: rolling (Eq. 7) and drag (Eq. 6), or coast-down coefficients.
    pub road_c0_n: f64,
    pub road_c1_n_per_mps: f64,
    pub road_c2_n_per_mps2: f64,
    pub system_power_w: f64,
    pub motor_power_w: f64,
    pub engine_power_w: f64,
    pub engine_min_power_w: f64,
    pub max_recuperation_power_w: f64,
    /// Engine charging limit through the EM, W (section 3.2.4).
    pub max_engine_charging_power_w: f64,
    /// η_ep and 1/η_ep (Eq. 10).
    pub eta: f64,
    pub inv_eta: f64,
    pub battery_capacity_j: f64,
    pub inv_battery_capacity_per_j: f64,
    /// b_e,spec, kg/J (Eq. 9).
    pub sfc_kg_per_j: f64,
    /// ṁ_0, kg/s (Eq. 9).
    pub idle_fuel_kg_per_s: f64,
    /// P_Bat,0, W (Eq. 10).
    pub battery_base_w: f64,
    /// η_ep − η_r: the recuperation efficiency's difference from η_ep (0 unless calibrated).
    pub recuperation_eta_offset: f64,
    /// Loss growing with the square of the traction or recuperation power, 1/W (0 unless
    /// calibrated; `validate`'s extension of Eq. 10).
    pub quadratic_loss_per_w: f64,
    /// Small consumers, W (Table 2).
    pub small_aux_w: f64,
    /// Air conditioning plus big consumers, W (Table 2).
    pub big_aux_w: f64,
    pub fuel_energy_j_per_kg: f64,
    pub has_engine: bool,
}

impl Prepared {
    /// Converts the user-unit parameters to SI once.
    pub fn new(vehicle: &Vehicle, scenario: &Scenario) -> Prepared {
        let mass = vehicle.mass_kg;
        let mass_inertia = mass * vehicle.inertia_factor;
        let (c0, c1, c2) = match vehicle.road_load {
            Some(road) => (road.f0_n, road.f1_n_per_mps, road.f2_n_per_mps2),
            None => (
                mass * GRAVITY_MPS2 * vehicle.rolling_resistance_coefficient,
                0.0,
                0.5 * scenario.air_density_kg_per_m3 * vehicle.drag_coefficient * vehicle.frontal_area_m2,
            ),
        };
        let battery_j = kwh_to_j(vehicle.battery_capacity_kwh);
        Prepared {
            mass_inertia_kg: mass_inertia,
            inv_mass_inertia_per_kg: 1.0 / mass_inertia,
            weight_n: mass * GRAVITY_MPS2,
            friction_force_n: mass * GRAVITY_MPS2 * vehicle.friction_coefficient,
            road_c0_n: c0,
            road_c1_n_per_mps: c1,
            road_c2_n_per_mps2: c2,
            system_power_w: vehicle.system_power_kw * 1e3,
            motor_power_w: vehicle.motor_power_kw * 1e3,
            engine_power_w: vehicle.engine_power_kw * 1e3,
            engine_min_power_w: vehicle.engine_min_power_kw * 1e3,
            max_recuperation_power_w: vehicle.max_recuperation_power_kw * 1e3,
            max_engine_charging_power_w: vehicle
                .max_engine_charging_power_kw
                .unwrap_or(vehicle.max_recuperation_power_kw)
                * 1e3,
            eta: vehicle.electric_path_efficiency,
            inv_eta: 1.0 / vehicle.electric_path_efficiency,
            battery_capacity_j: battery_j,
            inv_battery_capacity_per_j: 1.0 / battery_j,
            sfc_kg_per_j: g_per_kwh_to_kg_per_j(vehicle.specific_fuel_consumption_g_per_kwh),
            idle_fuel_kg_per_s: l_per_h_to_kg_per_s(vehicle.engine_idle_fuel_l_per_h, vehicle.fuel_density_kg_per_l),
            battery_base_w: vehicle.battery_base_load_w,
            recuperation_eta_offset: vehicle
                .recuperation_efficiency
                .map_or(0.0, |eta_rec| vehicle.electric_path_efficiency - eta_rec),
            quadratic_loss_per_w: vehicle.quadratic_loss_w_per_kw2 * 1e-6,
            small_aux_w: scenario.small_consumers_w,
            big_aux_w: scenario.air_conditioning_w + scenario.big_consumers_w,
            fuel_energy_j_per_kg: kwh_to_j(vehicle.fuel_energy_density_kwh_per_l / vehicle.fuel_density_kg_per_l),
            has_engine: vehicle.has_engine(),
        }
    }

    /// Driving resistance at speed `v` (m/s) on grade `sin_alpha`: drag + rolling + grade,
    /// N (Eqs. 6-8, or the coast-down polynomial plus Eq. 8).
    #[inline(always)]
    pub fn resistance_n(&self, speed_mps: f64, sin_alpha: f64) -> f64 {
        self.road_c0_n
            + speed_mps * (self.road_c1_n_per_mps + self.road_c2_n_per_mps2 * speed_mps)
            + self.weight_n * sin_alpha
    }

    /// Power limit of Eq. 3 for a mode, W: motor power in electric mode, engine power in ICE
    /// mode (our reading: the EM is not used there), system power in the hybrid modes.
    pub fn power_limit_w(&self, mode: Mode) -> f64 {
        match mode {
            Mode::Electric => self.motor_power_w,
            Mode::Ice => self.engine_power_w,
            Mode::Hybrid | Mode::Plugin => self.system_power_w,
        }
    }
}

/// Keeps every `every`-th step in a [`Trace`].
pub struct TraceRecorder {
    pub trace: Trace,
    decimator: Decimator,
}

impl TraceRecorder {
    pub fn new(capacity: usize, every: usize) -> Self {
        let decimator = Decimator::new(every);
        TraceRecorder { trace: Trace::with_capacity(decimator.capacity(capacity)), decimator }
    }
}

impl Recorder<StepRecord> for TraceRecorder {
    #[inline]
    fn record(&mut self, step: &StepRecord) {
        if self.decimator.keep() {
            self.trace.push(step);
        }
    }
}

/// A drive ready for the loop: target speed on the uniform step and grade on a uniform grid.
#[derive(Debug, Clone)]
pub struct PreparedDrive {
    pub name: String,
    pub dt_s: f64,
    pub target_mps: Vec<f64>,
    pub grade: UniformGrade,
    pub real_drive: bool,
}

impl PreparedDrive {
    /// Resamples a cycle to the step (thesis section 3.2.1) and grids its grade.
    pub fn new(cycle: &Cycle, dt_s: f64) -> PreparedDrive {
        PreparedDrive {
            name: cycle.name.clone(),
            dt_s,
            target_mps: cycle.resample(dt_s),
            grade: cycle.grade.as_ref().map(|g| g.uniform(GRADE_STEP_M)).unwrap_or_else(UniformGrade::flat),
            real_drive: cycle.kind.is_real_drive(),
        }
    }
}

/// Raw sums of one run (SI), before per-distance figures are derived.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Totals {
    pub distance_m: f64,
    pub duration_s: f64,
    pub battery_j: f64,
    pub fuel_kg: f64,
    pub soc_end: f64,
    pub error_integral_m: f64,
    pub target_integral_m: f64,
    pub completed: bool,
    /// Time and distance where the car first fell [`super::FELL_BEHIND_M`] behind the target.
    pub fell_behind: Option<(f64, f64)>,
    pub switched_at_s: Option<f64>,
    pub wheel_traction_j: f64,
    pub wheel_braking_j: f64,
    pub recuperated_j: f64,
    pub engine_j: f64,
    pub motor_j: f64,
    pub engine_charging_j: f64,
    pub aux_j: f64,
    pub battery_base_j: f64,
    pub road_load_j: f64,
    pub grade_j: f64,
    /// Kinetic energy at the end incl. rotating masses (m λ v²/2), J.
    pub final_kinetic_j: f64,
    pub initial_kinetic_j: f64,
}

/// Runs the AVM and returns the result and, when `options.keep_trace`, the trace.
pub fn simulate(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &Cycle,
    options: &SimOptions,
) -> Result<(RunResult, Option<Trace>)> {
    check_mode(vehicle, mode)?;
    crate::model::check_cycle(cycle, options.dt_s)?; // step count and grade grid before allocating
    let drive = PreparedDrive::new(cycle, options.dt_s);
    simulate_prepared(vehicle, scenario, mode, &drive, options)
}

/// [`simulate`] with every step handed to `recorder` (`simulate --trace` writes the trace
/// CSV while the run goes).
pub fn simulate_recorded<R: Recorder<StepRecord>>(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &Cycle,
    dt_s: f64,
    recorder: &mut R,
) -> Result<RunResult> {
    check_mode(vehicle, mode)?;
    crate::model::check_cycle(cycle, dt_s)?;
    let drive = PreparedDrive::new(cycle, dt_s);
    let prepared = Prepared::new(vehicle, scenario);
    let totals = run(&prepared, scenario, mode, &drive, recorder);
    Ok(result_from_totals(vehicle, scenario, mode, &drive.name, &totals))
}

/// [`simulate`] on a drive already prepared (resampled and gridded once for all the runs on
/// it: a days-long drive's step series is then held once, not once per run).
pub fn simulate_prepared(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    drive: &PreparedDrive,
    options: &SimOptions,
) -> Result<(RunResult, Option<Trace>)> {
    check_mode(vehicle, mode)?;
    if (drive.dt_s - options.dt_s).abs() > 1e-12 {
        return Err(Error::Model(format!(
            "drive prepared at a {} s step, run asked for {} s",
            drive.dt_s, options.dt_s
        )));
    }
    let prepared = Prepared::new(vehicle, scenario);
    let (totals, trace) = if let (true, Some(buckets)) = (options.keep_trace, options.chart_buckets) {
        let mut recorder = ChartRecorder::new(drive.target_mps.len(), buckets, false);
        let totals = run(&prepared, scenario, mode, drive, &mut recorder);
        (totals, Some(recorder.finish()))
    } else if options.keep_trace {
        let mut recorder = TraceRecorder::new(drive.target_mps.len(), options.trace_every);
        let totals = run(&prepared, scenario, mode, drive, &mut recorder);
        (totals, Some(recorder.trace))
    } else {
        (run(&prepared, scenario, mode, drive, &mut NoRecord), None)
    };
    Ok((result_from_totals(vehicle, scenario, mode, &drive.name, &totals), trace))
}

/// Refuses modes the vehicle cannot drive (ICE and hybrid modes need an engine).
pub fn check_mode(vehicle: &Vehicle, mode: Mode) -> Result<()> {
    if mode.needs_engine() && !vehicle.has_engine() {
        return Err(Error::input(
            "--mode",
            mode.as_str(),
            format!("vehicle {} has no combustion engine: expected mode electric", vehicle.name),
        ));
    }
    Ok(())
}

/// Turns raw sums into the reported figures.
pub fn result_from_totals(
    vehicle: &Vehicle,
    scenario: &Scenario,
    mode: Mode,
    cycle: &str,
    totals: &Totals,
) -> RunResult {
    let mut result = RunResult::from_totals(
        ModelKind::Avm,
        vehicle,
        mode,
        cycle,
        scenario,
        totals.distance_m,
        totals.duration_s,
        totals.battery_j,
        totals.fuel_kg,
    );
    result.soc_end_pct = totals.soc_end * 100.0;
    result.relative_control_error =
        if totals.target_integral_m > 0.0 { totals.error_integral_m / totals.target_integral_m } else { 0.0 };
    result.completed = totals.completed;
    result.switched_to_hybrid_at_s = totals.switched_at_s;
    super::check_followed(&mut result, !totals.completed, totals.target_integral_m, totals.fell_behind);
    result.energy = EnergyBreakdown {
        wheel_traction_kwh: j_to_kwh(totals.wheel_traction_j),
        wheel_braking_kwh: j_to_kwh(totals.wheel_braking_j),
        recuperated_kwh: j_to_kwh(totals.recuperated_j),
        friction_brake_kwh: j_to_kwh(totals.wheel_braking_j - totals.recuperated_j),
        engine_kwh: j_to_kwh(totals.engine_j),
        motor_kwh: j_to_kwh(totals.motor_j),
        engine_charging_kwh: j_to_kwh(totals.engine_charging_j),
        aux_kwh: j_to_kwh(totals.aux_j),
        battery_base_kwh: j_to_kwh(totals.battery_base_j),
        road_load_kwh: j_to_kwh(totals.road_load_j),
        grade_kwh: j_to_kwh(totals.grade_j),
    };
    result
}

/// The fixed-step loop. Allocation-free; `recorder` sees every step.
pub fn run<R: Recorder<StepRecord>>(
    p: &Prepared,
    scenario: &Scenario,
    mode: Mode,
    drive: &PreparedDrive,
    recorder: &mut R,
) -> Totals {
    let dt = drive.dt_s;
    let target = drive.target_mps.as_slice();
    let grade = &drive.grade;
    let kp = scenario.driver.p;
    let ki = scenario.driver.i;
    let anti_windup = scenario.driver.anti_windup;
    let strategy = scenario.hybrid;
    let soc_start = scenario.initial_soc_pct / 100.0;
    let mut auto_switch_soc = match scenario.auto_hybrid_below_soc_pct {
        // The scenario carries the rule: real-drive conditions switch it on, test-cycle
        // conditions off (section 3.2.4); the drive's kind only picks the default scenario.
        Some(pct) if p.has_engine && matches!(mode, Mode::Electric | Mode::Plugin) => pct / 100.0,
        _ => f64::NEG_INFINITY,
    };
    let ice_idle_fuel = if scenario.ice_idles_at_standstill { p.idle_fuel_kg_per_s } else { 0.0 };
    let ice_battery_base = if scenario.battery_base_load_in_ice_mode { p.battery_base_w } else { 0.0 };
    let aux_w = p.small_aux_w + p.big_aux_w;
    // Battery-side time-dependent term of Eq. 10 with everything fed electrically.
    let electric_fixed_w = (p.battery_base_w + aux_w) * p.inv_eta;
    // Same with the small consumers fed by the running engine (hybrid modes).
    let hybrid_engine_on_fixed_w = (p.battery_base_w + p.big_aux_w) * p.inv_eta;

    // Charging ceiling (Section 5.4.3): the engine never charges above it, and the hybrid
    // mode holds the start SoC but at most the ceiling (from SoC0 = 100 % it drives on the
    // battery until the SoC is below the ceiling).
    let charge_ceiling = strategy.charge_ceiling_soc_pct / 100.0;
    // Recuperation: limited by the EM's power and the battery's maximum charging power
    // (addendum to section 5.1); engine charging by the EM and its own limit.
    let recuperation_limit_w = p.max_recuperation_power_w.min(p.motor_power_w);
    let engine_charging_limit_w = p.max_engine_charging_power_w.min(p.motor_power_w);

    let mut active = mode;
    let mut power_limit_w = p.power_limit_w(active);
    let mut soc_ref = soc_start.min(charge_ceiling);
    let mut speed = target.first().copied().unwrap_or(0.0);
    let mut integral = 0.0;
    let mut soc = soc_start;
    let mut totals =
        Totals { completed: true, initial_kinetic_j: 0.5 * p.mass_inertia_kg * speed * speed, ..Totals::default() };
    let mut distance = 0.0;
    let steps = target.len().saturating_sub(1);
    let mut k = 0;
    while k < steps {
        let target_now = target[k];
        // PI driver, thesis Eq. 1: u = P e + I Ts Σ e (forward-Euler integrator), limited to [-1, 1].
        let error = target_now - speed;
        let raw = kp * error + ki * integral;
        let u = raw.clamp(-1.0, 1.0);
        if !anti_windup || raw == u || (raw > u && error < 0.0) || (raw < u && error > 0.0) {
            integral += dt * error;
        }
        let sin_alpha = grade.at(distance);
        // Maximum drive force, Eqs. 2-3: friction limit, power limit P_max / v at speed.
        let max_force = if u > 0.0 && p.friction_force_n * speed > power_limit_w {
            power_limit_w / speed
        } else {
            p.friction_force_n
        };
        let mut force = u * max_force;
        let resistance = p.resistance_n(speed, sin_alpha);
        // Equation of motion, Eq. 4 (explicit Euler).
        let mut next_speed = speed + (force - resistance) * p.inv_mass_inertia_per_kg * dt;
        if next_speed < 0.0 {
            // The vehicle stops; it does not roll backwards. The force is what stops it exactly.
            next_speed = 0.0;
            force = resistance - p.mass_inertia_kg * speed / dt;
        }
        let mean_speed = 0.5 * (speed + next_speed);
        // With the mean speed, Σ F v̄ dt equals ΔE_kin + Σ R v̄ dt exactly (energy closes).
        let wheel_power = force * mean_speed;
        let traction = wheel_power.max(0.0);
        let braking = (-wheel_power).max(0.0);

        // Power split, thesis section 3.2.4.
        let mut recuperation = 0.0;
        let mut charging = 0.0;
        let mut engine_power = 0.0;
        let mut motor_power = 0.0;
        let mut engine_running = false;
        let battery_power;
        let fixed_battery_w;
        match active {
            Mode::Electric => {
                motor_power = traction;
                recuperation = braking.min(recuperation_limit_w);
                fixed_battery_w = electric_fixed_w;
                battery_power = fixed_battery_w + motor_power * p.inv_eta - recuperation * p.eta;
            }
            Mode::Ice => {
                // All traction and all auxiliaries from the engine (Eq. 9); no start/stop.
                engine_power = traction + aux_w;
                fixed_battery_w = ice_battery_base * p.inv_eta;
                battery_power = fixed_battery_w;
                engine_running = true;
            }
            Mode::Hybrid | Mode::Plugin => {
                let deviation_pct = (soc - soc_ref) * 100.0;
                let threshold = if active == Mode::Hybrid {
                    (strategy.hybrid_base_speed_mps + strategy.gain_mps_per_pct * deviation_pct)
                        .clamp(strategy.hybrid_min_speed_mps, strategy.max_speed_mps)
                } else {
                    (strategy.plugin_min_speed_mps + strategy.gain_mps_per_pct * deviation_pct.max(0.0))
                        .min(strategy.max_speed_mps)
                };
                let engine_on = traction > 0.0 && (mean_speed > threshold || traction > p.motor_power_w);
                if engine_on {
                    // The engine drives and feeds the small consumers; the EM boosts above the
                    // engine's power and charges when the demand is below its minimum power.
                    let demand = traction + p.small_aux_w;
                    if demand > p.engine_power_w {
                        engine_power = p.engine_power_w;
                        motor_power = demand - p.engine_power_w;
                    } else {
                        let charge_to = if strategy.charge_only_below_hold { soc_ref } else { charge_ceiling };
                        if demand < p.engine_min_power_w && soc < charge_to {
                            // Minimum-power rule (section 3.2.4), stopped at the held SoC or the
                            // ceiling: never more than the step needs to reach it.
                            let to_ceiling_w = (charge_to - soc) * p.battery_capacity_j / dt * p.inv_eta;
                            charging = (p.engine_min_power_w - demand).min(engine_charging_limit_w).min(to_ceiling_w);
                        }
                        engine_power = demand + charging;
                    }
                    fixed_battery_w = hybrid_engine_on_fixed_w;
                    battery_power = fixed_battery_w + motor_power * p.inv_eta - charging * p.eta;
                    engine_running = true;
                } else {
                    motor_power = traction;
                    recuperation = braking.min(recuperation_limit_w);
                    fixed_battery_w = electric_fixed_w;
                    battery_power = fixed_battery_w + motor_power * p.inv_eta - recuperation * p.eta;
                }
            }
        }
        // Calibration terms (validate; both 0 by default, leaving Eq. 10 as it is): a recuperation
        // efficiency apart from η_ep and a loss growing with the square of the power.
        let battery_power = battery_power
            + recuperation * p.recuperation_eta_offset
            + p.quadratic_loss_per_w * (motor_power * motor_power + recuperation * recuperation);
        let mut battery_power = battery_power;
        // SoC, Eq. 10 integrated; a full battery takes no more charge (brakes take the rest).
        let mut next_soc = soc - battery_power * dt * p.inv_battery_capacity_per_j;
        if next_soc > 1.0 && battery_power < 0.0 {
            let excess_w = (next_soc - 1.0) * p.battery_capacity_j / dt;
            battery_power += excess_w;
            let mech_excess_w = excess_w * p.inv_eta;
            if recuperation > 0.0 {
                recuperation = (recuperation - mech_excess_w).max(0.0);
            } else {
                charging = (charging - mech_excess_w).max(0.0);
                engine_power -= mech_excess_w.min(engine_power);
            }
            next_soc = 1.0;
        }
        if next_soc < 0.0 {
            // Battery empty: the drive ends here (the engine, if any, was not asked to take over).
            totals.completed = false;
            break;
        }
        // Fuel mass flow, Eq. 9: ṁ_0 + b_e (P_aux + P_charge + F_D v), with P_aux and P_charge
        // the part of the engine output that is not traction.
        let fuel_rate = if !engine_running {
            0.0
        } else if active == Mode::Ice {
            ice_idle_fuel + p.sfc_kg_per_j * engine_power
        } else {
            p.idle_fuel_kg_per_s + p.sfc_kg_per_j * engine_power
        };

        // Bookkeeping.
        totals.battery_j += battery_power * dt;
        totals.fuel_kg += fuel_rate * dt;
        totals.wheel_traction_j += traction * dt;
        totals.wheel_braking_j += braking * dt;
        totals.recuperated_j += recuperation * dt;
        totals.engine_j += engine_power * dt;
        totals.motor_j += motor_power * dt;
        totals.engine_charging_j += charging * dt;
        totals.aux_j += aux_w * dt;
        totals.battery_base_j += if fixed_battery_w > 0.0 { p.battery_base_w * dt } else { 0.0 };
        totals.road_load_j += (resistance - p.weight_n * sin_alpha) * mean_speed * dt;
        totals.grade_j += p.weight_n * sin_alpha * mean_speed * dt;
        totals.error_integral_m += error.abs() * dt;
        totals.target_integral_m += target_now.abs() * dt;
        if totals.fell_behind.is_none() && totals.target_integral_m - distance > super::FELL_BEHIND_M {
            totals.fell_behind = Some((k as f64 * dt, distance));
        }

        let time_s = k as f64 * dt;
        recorder.record(&StepRecord {
            time_s,
            target_speed_mps: target_now,
            speed_mps: speed,
            distance_m: distance,
            grade: sin_alpha,
            controller_output: u,
            drive_force_n: force,
            wheel_power_w: wheel_power,
            engine_power_w: engine_power,
            motor_power_w: motor_power,
            recuperation_power_w: recuperation,
            charging_power_w: charging,
            aux_power_w: aux_w,
            battery_power_w: battery_power,
            fuel_rate_kg_per_s: fuel_rate,
            soc,
            battery_energy_j: totals.battery_j,
            fuel_energy_j: totals.fuel_kg * p.fuel_energy_j_per_kg,
        });

        distance += mean_speed * dt;
        speed = next_speed;
        soc = next_soc;
        k += 1;
        // Automatic switch to hybrid below 10 % SoC on real drives (section 3.2.4).
        if soc < auto_switch_soc {
            active = Mode::Hybrid;
            power_limit_w = p.power_limit_w(active);
            soc_ref = auto_switch_soc;
            totals.switched_at_s = Some(k as f64 * dt);
            auto_switch_soc = f64::NEG_INFINITY;
        }
    }
    totals.distance_m = distance;
    totals.duration_s = k as f64 * dt;
    totals.soc_end = soc;
    totals.final_kinetic_j = 0.5 * p.mass_inertia_kg * speed * speed;
    totals
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::{DriveKind, GradeProfile};
    use crate::units::kmh_to_mps;

    fn constant_cycle(speed_kmh: f64, duration_s: f64) -> Cycle {
        let n = duration_s as usize + 1;
        let time_s: Vec<f64> = (0..n).map(|k| k as f64).collect();
        Cycle::new("const", "test", DriveKind::StandardCycle, time_s, vec![kmh_to_mps(speed_kmh); n]).unwrap()
    }

    fn traced(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, cycle: &Cycle) -> (RunResult, Trace) {
        let options = SimOptions { keep_trace: true, ..SimOptions::default() };
        let (result, trace) = simulate(vehicle, scenario, mode, cycle, &options).unwrap();
        (result, trace.unwrap())
    }

    fn leaf() -> Vehicle {
        Vehicle::resolve("leaf-ze0").unwrap()
    }

    fn x5() -> Vehicle {
        Vehicle::resolve("x5-40e").unwrap()
    }

    #[test]
    fn constant_speed_steady_state_is_resistance_power_over_efficiency() {
        let vehicle = leaf();
        let scenario = Scenario::test_cycle();
        let cycle = constant_cycle(60.0, 600.0);
        let (_, trace) = traced(&vehicle, &scenario, Mode::Electric, &cycle);
        let p = Prepared::new(&vehicle, &scenario);
        let v = kmh_to_mps(60.0);
        let wheel_w = p.resistance_n(v, 0.0) * v;
        let expected_w =
            (vehicle.battery_base_load_w + scenario.aux_total_w() + wheel_w) / vehicle.electric_path_efficiency;
        let last = trace.len() - 1;
        assert!((trace.speed_mps[last] - v).abs() < 1e-3, "speed {}", trace.speed_mps[last]);
        let rel = (trace.battery_power_w[last] - expected_w).abs() / expected_w;
        assert!(rel < 1e-3, "battery {} W vs {} W", trace.battery_power_w[last], expected_w);

        // ICE mode: Eq. 9 at steady state.
        let vehicle = x5();
        let (_, trace) = traced(&vehicle, &scenario, Mode::Ice, &cycle);
        let p = Prepared::new(&vehicle, &scenario);
        let expected_kg_s =
            p.idle_fuel_kg_per_s + p.sfc_kg_per_j * (scenario.aux_total_w() + p.resistance_n(v, 0.0) * v);
        let rel = (trace.fuel_rate_kg_per_s[last] - expected_kg_s).abs() / expected_kg_s;
        assert!(rel < 1e-3, "fuel {} vs {}", trace.fuel_rate_kg_per_s[last], expected_kg_s);
    }

    #[test]
    fn standstill_consumes_only_time_dependent_terms() {
        let scenario = Scenario::real_drive();
        let cycle = constant_cycle(0.0, 300.0);
        let vehicle = leaf();
        let (result, _) = simulate(&vehicle, &scenario, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        let expected_j =
            (vehicle.battery_base_load_w + scenario.aux_total_w()) / vehicle.electric_path_efficiency * 300.0;
        assert!((kwh_to_j(result.battery_kwh) - expected_j).abs() < 1e-6 * expected_j);
        assert_eq!(result.distance_km, 0.0);
        assert_eq!(result.fuel_kg, 0.0);

        let vehicle = x5();
        let (result, _) = simulate(&vehicle, &scenario, Mode::Ice, &cycle, &SimOptions::default()).unwrap();
        let p = Prepared::new(&vehicle, &scenario);
        let expected_kg = (p.idle_fuel_kg_per_s + p.sfc_kg_per_j * scenario.aux_total_w()) * 300.0;
        assert!((result.fuel_kg - expected_kg).abs() < 1e-9, "{} vs {}", result.fuel_kg, expected_kg);
        assert_eq!(result.battery_kwh, 0.0);
    }

    fn hard_braking_cycle() -> Cycle {
        // 0 -> 100 km/h in 20 s, hold, then 100 -> 0 in 6 s (about 4.6 m/s²).
        let time_s = vec![0.0, 20.0, 60.0, 66.0, 80.0];
        let speed = [0.0, 100.0, 100.0, 0.0, 0.0].map(kmh_to_mps).to_vec();
        Cycle::new("brake", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
    }

    #[test]
    fn recuperation_never_exceeds_its_limit() {
        let vehicle = leaf();
        let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
        let (result, trace) = traced(&vehicle, &scenario, Mode::Electric, &hard_braking_cycle());
        let limit_w = vehicle.max_recuperation_power_kw * 1e3;
        let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
        assert!(max_rec <= limit_w + 1e-9, "{max_rec}");
        assert!((max_rec - limit_w).abs() < 1.0, "hard braking should reach the limit: {max_rec}");
        assert!(result.energy.friction_brake_kwh > 0.0);
        // Recuperation is also limited by the electric machine (addendum to section 5.1): with
        // both limits far above the braking power, nothing goes to the friction brakes.
        let mut machine_limited = vehicle.clone();
        machine_limited.max_recuperation_power_kw = 10_000.0;
        let (_, trace) = traced(&machine_limited, &scenario, Mode::Electric, &hard_braking_cycle());
        let max_rec = trace.recuperation_power_w.iter().cloned().fold(0.0, f64::max);
        assert!(max_rec <= vehicle.motor_power_kw * 1e3 + 1e-9, "{max_rec}");
        let mut unlimited = machine_limited.clone();
        unlimited.motor_power_kw = 10_000.0;
        let (result, _) =
            simulate(&unlimited, &scenario, Mode::Electric, &hard_braking_cycle(), &SimOptions::default()).unwrap();
        assert!(result.energy.friction_brake_kwh.abs() < 1e-12);
    }

    #[test]
    fn energy_bookkeeping_closes() {
        let vehicle = leaf();
        let scenario = Scenario::real_drive();
        let grade =
            GradeProfile { distance_m: vec![0.0, 3000.0, 6000.0, 11_000.0], grade: vec![0.0, 0.03, -0.03, 0.0] };
        let cycle = Cycle::nedc().with_grade(grade);
        let options = SimOptions::default();
        let drive = PreparedDrive::new(&cycle, options.dt_s);
        let p = Prepared::new(&vehicle, &scenario);
        let totals = run(&p, &scenario, Mode::Electric, &drive, &mut NoRecord);
        // Mechanics: wheel energy = Δ kinetic energy + road load + grade.
        let wheel_net = totals.wheel_traction_j - totals.wheel_braking_j;
        let mech = totals.final_kinetic_j - totals.initial_kinetic_j + totals.road_load_j + totals.grade_j;
        assert!((wheel_net - mech).abs() < 1e-9 * totals.wheel_traction_j, "{wheel_net} vs {mech}");
        // Battery, Eq. 10 summed: fixed terms and traction over η minus recuperation times η.
        let fixed = (totals.battery_base_j + totals.aux_j) / p.eta;
        let battery = fixed + totals.motor_j / p.eta - totals.recuperated_j * p.eta;
        assert!((totals.battery_j - battery).abs() < 1e-9 * totals.battery_j.abs());
        // The ICE mode's fuel energy sums Eq. 9's terms.
        let totals = run(&Prepared::new(&x5(), &scenario), &scenario, Mode::Ice, &drive, &mut NoRecord);
        let p = Prepared::new(&x5(), &scenario);
        let fuel = p.idle_fuel_kg_per_s * totals.duration_s + p.sfc_kg_per_j * totals.engine_j;
        assert!((totals.fuel_kg - fuel).abs() < 1e-9 * fuel);
    }

    #[test]
    fn soc_stays_within_bounds_and_empty_battery_ends_the_drive() {
        let mut vehicle = leaf();
        vehicle.battery_capacity_kwh = 0.5;
        let scenario = Scenario::test_cycle();
        let (result, _) =
            simulate(&vehicle, &scenario, Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
        assert!(!result.completed);
        assert!(result.soc_end_pct >= 0.0 && result.soc_end_pct < 5.0, "{}", result.soc_end_pct);
        assert!(result.distance_km > 0.5 && result.distance_km < 11.0);

        // A long descent with a full battery: SoC never exceeds 100 %.
        let grade = GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![-0.06, -0.06] };
        let cycle = constant_cycle(50.0, 1200.0).with_grade(grade);
        let (result, trace) = traced(&vehicle, &Scenario::test_cycle(), Mode::Electric, &cycle);
        assert!(trace.soc.iter().all(|&s| (0.0..=1.0).contains(&s)));
        assert!(result.soc_end_pct <= 100.0);
        assert!(result.energy.friction_brake_kwh > 0.0, "a full battery cannot take the descent's energy");
    }

    #[test]
    fn power_limits_hold() {
        let vehicle = x5();
        let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
        let wltc_like = hard_braking_cycle();
        for mode in Mode::ALL {
            let (_, trace) = traced(&vehicle, &scenario, mode, &wltc_like);
            let limit_w = Prepared::new(&vehicle, &scenario).power_limit_w(mode);
            for k in 0..trace.len() {
                let v = trace.speed_mps[k];
                if v > 1.0 && trace.drive_force_n[k] > 0.0 {
                    assert!(
                        trace.drive_force_n[k] * v <= limit_w * (1.0 + 1e-9),
                        "{mode}: {} W",
                        trace.drive_force_n[k] * v
                    );
                }
            }
            assert!(trace.engine_power_w.iter().all(|&pw| pw <= vehicle.engine_power_kw * 1e3 + 1e-6));
            assert!(trace.controller_output.iter().all(|u| (-1.0..=1.0).contains(u)));
        }
    }

    #[test]
    fn hybrid_engine_runs_at_least_at_minimum_power_and_charges() {
        let vehicle = x5();
        let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
        let (result, trace) = traced(&vehicle, &scenario, Mode::Hybrid, &constant_cycle(80.0, 300.0));
        // 80 km/h needs about 15 kW: above the 10 m/s threshold the engine drives, and while the
        // battery's base load has pulled the SoC below the 50 % it holds, the engine runs at its
        // 30 kW minimum power and charges with the difference (section 3.2.4).
        let mut charged_steps = 0;
        for k in 0..trace.len() {
            if trace.charging_power_w[k] > 0.0 {
                charged_steps += 1;
                assert!(trace.soc[k] < 0.5);
                let at_min = (trace.engine_power_w[k] - vehicle.engine_min_power_kw * 1e3).abs() < 1e-6;
                let at_limit = (trace.charging_power_w[k] - vehicle.max_recuperation_power_kw * 1e3).abs() < 1e-6;
                let to_hold = trace.soc[k] > 0.499;
                assert!(at_min || at_limit || to_hold, "step {k}: engine {} W", trace.engine_power_w[k]);
            }
        }
        assert!(charged_steps > 0);
        assert!(result.energy.engine_charging_kwh > 0.0);
        assert!((result.soc_end_pct - 50.0).abs() < 0.5, "{}", result.soc_end_pct);
        assert!(result.fuel_kg > 0.0);
    }

    #[test]
    fn automatic_switch_to_hybrid_under_real_drive_conditions_only() {
        let vehicle = x5();
        let cycle = Cycle::nedc();
        let real = Scenario { initial_soc_pct: 11.0, ..Scenario::real_drive() };
        let (result, _) = simulate(&vehicle, &real, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        // Electric mode was asked and fuel was burned: the run says so and is not ok (issue 21).
        assert!(!result.completed, "{:?}", result.shortfall);
        assert!(result.shortfall.as_deref().is_some_and(|s| s.contains("electric mode asked")), "{:?}", result.shortfall);
        assert!(result.switched_to_hybrid_at_s.is_some());
        assert!(result.fuel_kg > 0.0);
        let test = Scenario { initial_soc_pct: 11.0, ..Scenario::test_cycle() };
        let (result, _) = simulate(&vehicle, &test, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        assert!(result.switched_to_hybrid_at_s.is_none());
        assert!(!result.completed);
        // A battery electric vehicle never switches.
        let (result, _) = simulate(
            &leaf(),
            &Scenario { initial_soc_pct: 5.0, ..real },
            Mode::Electric,
            &cycle,
            &SimOptions::default(),
        )
        .unwrap();
        assert!(result.switched_to_hybrid_at_s.is_none());
    }

    #[test]
    fn a_car_that_cannot_follow_the_target_is_incomplete_with_where() {
        // 50 km/h up a 60 % grade: the Leaf's 80 kW carry it at about 30 km/h.
        let cycle = Cycle::new("steep", "test", DriveKind::MeasuredDrive, vec![0.0, 600.0], vec![13.9, 13.9])
            .unwrap()
            .with_grade(GradeProfile { distance_m: vec![0.0, 20_000.0], grade: vec![0.6, 0.6] });
        let (result, _) =
            simulate(&leaf(), &Scenario::real_drive(), Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        assert!(!result.completed);
        let why = result.shortfall.unwrap();
        assert!(why.contains("fell behind the target from") && why.contains("km"), "{why}");
        // The same drive on the flat is ok.
        let flat = Cycle::new("flat", "test", DriveKind::MeasuredDrive, vec![0.0, 600.0], vec![13.9, 13.9]).unwrap();
        let (result, _) = simulate(&leaf(), &Scenario::real_drive(), Mode::Electric, &flat, &SimOptions::default()).unwrap();
        assert!(result.completed && result.shortfall.is_none(), "{:?}", result.shortfall);
    }

    /// A city drive: 12 stop-and-go blocks to 50 km/h, then 10 minutes at 100 km/h.
    fn city_then_highway_cycle() -> Cycle {
        let mut time_s = vec![0.0];
        let mut speed = vec![0.0];
        let mut t = 0.0;
        for _ in 0..12 {
            for (dt, v) in [(10.0, 50.0), (40.0, 50.0), (8.0, 0.0), (20.0, 0.0)] {
                t += dt;
                time_s.push(t);
                speed.push(kmh_to_mps(v));
            }
        }
        for (dt, v) in [(20.0, 100.0), (600.0, 100.0), (15.0, 0.0), (10.0, 0.0)] {
            t += dt;
            time_s.push(t);
            speed.push(kmh_to_mps(v));
        }
        Cycle::new("city-highway", "test", DriveKind::StandardCycle, time_s, speed).unwrap()
    }

    fn run_with(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, cycle: &Cycle) -> RunResult {
        simulate(vehicle, scenario, mode, cycle, &SimOptions::default()).unwrap().0
    }

    #[test]
    fn plugin_never_uses_more_fuel_than_ice_mode() {
        let vehicle = x5();
        // Drives with stops and braking, from any start SoC; a steady cruise from a charged
        // battery (the plug-in's use: "the battery uses external energy, which has to be
        // charged in beforehand"). A steady cruise from a held low SoC is the one case where
        // the electrified modes pay: see `steady_cruise_with_held_soc_pays_the_battery_loads`.
        let cases = [
            (Cycle::nedc(), vec![20.0, 30.0, 50.0, 70.0, 90.0, 100.0]),
            (city_then_highway_cycle(), vec![20.0, 30.0, 50.0, 70.0, 90.0, 100.0]),
            (constant_cycle(80.0, 900.0), vec![100.0]),
            (constant_cycle(130.0, 600.0), vec![100.0]),
        ];
        for (cycle, socs) in cases {
            for base in [Scenario::test_cycle(), Scenario::real_drive()] {
                for &soc0 in &socs {
                    let scenario = Scenario { initial_soc_pct: soc0, ..base.clone() };
                    let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
                    let plugin = run_with(&vehicle, &scenario, Mode::Plugin, &cycle);
                    // 0.1 % for the integration: the two modes' speed traces differ by their
                    // power limits.
                    assert!(
                        plugin.fuel_kg <= ice.fuel_kg * 1.001,
                        "{} {} SoC0 {soc0}: plug-in {} kg > ICE {} kg",
                        cycle.name,
                        scenario.name,
                        plugin.fuel_kg,
                        ice.fuel_kg
                    );
                }
            }
        }
    }

    /// On a steady cruise with the SoC held (no stops, no braking), the hybrid modes draw the
    /// battery base load and the big consumers from the battery, and the engine charges them
    /// back at 1/η² per joule, while ICE mode feeds the big consumers directly and has no
    /// battery base load (ARCHITECTURE.md). Analytically the extra fuel rate is
    /// b_e ((P_base + P_big) / η² - P_big).
    #[test]
    fn steady_cruise_with_held_soc_pays_the_battery_loads() {
        let vehicle = x5();
        let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::real_drive() };
        let cycle = constant_cycle(80.0, 900.0);
        let p = Prepared::new(&vehicle, &scenario);
        let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
        let plugin = run_with(&vehicle, &scenario, Mode::Plugin, &cycle);
        let big_w = scenario.air_conditioning_w + scenario.big_consumers_w;
        let expected_kg =
            p.sfc_kg_per_j * ((vehicle.battery_base_load_w + big_w) / (p.eta * p.eta) - big_w) * plugin.duration_s;
        let extra_kg = plugin.fuel_kg - ice.fuel_kg;
        assert!((extra_kg - expected_kg).abs() < 0.05 * expected_kg, "extra {extra_kg} kg vs {expected_kg} kg");
    }

    #[test]
    fn more_recuperation_power_never_costs_energy() {
        let vehicle = x5();
        for cycle in [Cycle::nedc(), city_then_highway_cycle(), hard_braking_cycle()] {
            for mode in [Mode::Electric, Mode::Hybrid, Mode::Plugin] {
                for soc0 in [30.0, 60.0, 100.0] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::test_cycle() };
                    let mut previous: Option<RunResult> = None;
                    for limit_kw in [0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 10_000.0] {
                        let mut v = vehicle.clone();
                        v.max_recuperation_power_kw = limit_kw;
                        let r = run_with(&v, &scenario, mode, &cycle);
                        if let Some(prev) = &previous {
                            let what = format!("{} {mode} SoC0 {soc0} at {limit_kw} kW", cycle.name);
                            if prev.completed && r.completed {
                                assert!(
                                    r.energy_kwh <= prev.energy_kwh * (1.0 + 1e-9) + 1e-9,
                                    "{what}: {} kWh after {} kWh",
                                    r.energy_kwh,
                                    prev.energy_kwh
                                );
                            } else {
                                // An emptied battery: more recuperation drives at least as far.
                                assert!(r.completed || r.distance_km >= prev.distance_km - 1e-9, "{what}");
                            }
                        }
                        previous = Some(r);
                    }
                }
            }
        }
    }

    #[test]
    fn no_engine_charging_above_the_ceiling() {
        let vehicle = x5();
        let ceiling = Scenario::test_cycle().hybrid.charge_ceiling_soc_pct / 100.0;
        for mode in [Mode::Hybrid, Mode::Plugin] {
            for cycle in [Cycle::nedc(), city_then_highway_cycle(), constant_cycle(80.0, 1800.0)] {
                let scenario = Scenario { initial_soc_pct: 100.0, ..Scenario::real_drive() };
                let (result, trace) = traced(&vehicle, &scenario, mode, &cycle);
                for k in 0..trace.len() {
                    if trace.charging_power_w[k] > 0.0 {
                        assert!(trace.soc[k] < ceiling, "{mode} {}: charging at SoC {}", cycle.name, trace.soc[k]);
                    }
                }
                // The SoC never climbs back above the ceiling by engine charging.
                assert!(result.soc_end_pct <= 100.0);
            }
        }
    }

    /// The threshold gain's criterion (ARCHITECTURE.md, `examples/hybrid_gain.rs`): the smallest
    /// gain of the candidate set with which hybrid mode ends every drive within ±3 SoC points of
    /// the SoC to hold (the start SoC, at most the 90 % ceiling). NEDC from a full battery is
    /// the hardest case: the threshold must let the SoC run down to the ceiling; the next
    /// smaller candidate (1 m/s per %) ends it 3.1 points above.
    #[test]
    fn hybrid_mode_holds_the_start_soc() {
        let vehicle = x5();
        let default_gain = Scenario::test_cycle().hybrid.gain_mps_per_pct;
        for cycle in [Cycle::nedc(), city_then_highway_cycle(), constant_cycle(80.0, 900.0)] {
            for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
                // A steady 80 km/h cruise from a full battery stops draining it where the raised
                // threshold falls to 80 km/h (about 96 %): no drive of the criterion's set.
                if cycle.name == "const" && soc0 > 90.0 {
                    continue;
                }
                for base in [Scenario::test_cycle(), Scenario::real_drive()] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..base };
                    let hold = soc0.min(scenario.hybrid.charge_ceiling_soc_pct);
                    let r = run_with(&vehicle, &scenario, Mode::Hybrid, &cycle);
                    assert!(
                        (r.soc_end_pct - hold).abs() <= 3.0,
                        "{} SoC0 {soc0}: ends at {}",
                        cycle.name,
                        r.soc_end_pct
                    );
                }
            }
        }
        let mut weaker = Scenario { initial_soc_pct: 100.0, ..Scenario::test_cycle() };
        weaker.hybrid.gain_mps_per_pct = 1.0;
        assert!(default_gain > 1.0);
        let r = run_with(&vehicle, &weaker, Mode::Hybrid, &Cycle::nedc());
        assert!((r.soc_end_pct - 90.0).abs() > 3.0, "gain 1 holds too: {}", r.soc_end_pct);
    }

    #[test]
    fn relative_control_error_is_small_on_nedc() {
        let (result, _) =
            simulate(&leaf(), &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
        assert!(result.relative_control_error > 0.0 && result.relative_control_error < 0.01);
        assert!((result.distance_km - 11.01).abs() < 0.1);
    }

    #[test]
    fn bev_refuses_engine_modes() {
        let err =
            simulate(&leaf(), &Scenario::test_cycle(), Mode::Ice, &Cycle::nedc(), &SimOptions::default()).unwrap_err();
        assert!(err.to_string().contains("electric"));
    }
}
