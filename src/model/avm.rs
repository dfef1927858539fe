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
//! force limited by the engine power, engine off while braking in hybrid modes, recuperation
//! and engine charging limited by one battery charging power, the drive ends when the battery is
//! empty and no engine can take over.

use crate::cycle::{Cycle, UniformGrade};
use crate::error::{Error, Result};
use crate::model::{
    ChartRecorder, Decimator, EnergyBreakdown, Mode, ModelKind, RunResult, SimOptions, StepRecord, Trace,
};
pub use crate::model::{NoRecord, Recorder};
use crate::scenario::{DriverGains, HybridStrategy, Scenario};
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
    /// Engine charging limit through the EM, W (section 3.2.4): the battery's maximum charging
    /// power unless a separate engine limit is given (not the thesis's reading).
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

/// Per-run constants of the power split (section 3.2.4) and of Eqs. 9-10, derived once.
#[derive(Debug, Clone, Copy)]
struct SplitRules {
    strategy: HybridStrategy,
    /// Small plus big consumers, W (Table 2).
    aux_w: f64,
    /// Time-dependent battery term of Eq. 10 with every consumer fed electrically, W.
    electric_fixed_w: f64,
    /// The same with the small consumers fed by the running engine (hybrid modes), W.
    engine_on_fixed_w: f64,
    /// Battery base load in ICE mode (off unless `battery_base_load_in_ice_mode`), W.
    ice_fixed_w: f64,
    /// ṁ_0 at standstill in ICE mode (no start/stop unless switched off), kg/s.
    ice_idle_fuel_kg_per_s: f64,
    /// Recuperation limit: the EM's power and the battery's maximum charging power, W.
    recuperation_limit_w: f64,
    /// Engine charging limit: the EM's power and the same battery limit (or the separate
    /// engine limit of [`Vehicle::max_engine_charging_power_kw`]), W.
    engine_charging_limit_w: f64,
    /// The engine charges only below this SoC (the ceiling of section 5.4.3 or the held SoC).
    charge_to_soc: f64,
}

impl SplitRules {
    fn new(p: &Prepared, scenario: &Scenario) -> SplitRules {
        let aux_w = p.small_aux_w + p.big_aux_w;
        let ice_base = if scenario.battery_base_load_in_ice_mode { p.battery_base_w } else { 0.0 };
        SplitRules {
            strategy: scenario.hybrid,
            aux_w,
            electric_fixed_w: (p.battery_base_w + aux_w) * p.inv_eta,
            engine_on_fixed_w: (p.battery_base_w + p.big_aux_w) * p.inv_eta,
            ice_fixed_w: ice_base * p.inv_eta,
            ice_idle_fuel_kg_per_s: if scenario.ice_idles_at_standstill { p.idle_fuel_kg_per_s } else { 0.0 },
            recuperation_limit_w: p.max_recuperation_power_w.min(p.motor_power_w),
            engine_charging_limit_w: p.max_engine_charging_power_w.min(p.motor_power_w),
            charge_to_soc: scenario.hybrid.charge_to_soc(scenario.initial_soc_pct / 100.0),
        }
    }
}

/// The part of the power split that changes during a run: the active mode (the automatic
/// switch to hybrid, section 3.2.4) and the SoC the threshold refers to.
#[derive(Debug, Clone, Copy)]
struct SplitState {
    active: Mode,
    power_limit_w: f64,
    threshold_soc: f64,
    /// SoC below which the run switches to hybrid; −∞ when the rule is off or done.
    auto_switch_soc: f64,
}

impl SplitState {
    fn new(p: &Prepared, scenario: &Scenario, mode: Mode) -> SplitState {
        let auto_switch_soc = match scenario.auto_hybrid_below_soc_pct {
            // The scenario carries the rule: real-drive conditions switch it on, test-cycle
            // conditions off (section 3.2.4); the drive's kind only picks the default scenario.
            Some(pct) if p.has_engine && matches!(mode, Mode::Electric | Mode::Plugin) => pct / 100.0,
            _ => f64::NEG_INFINITY,
        };
        SplitState {
            active: mode,
            power_limit_w: p.power_limit_w(mode),
            threshold_soc: scenario.hybrid.threshold_soc(scenario.initial_soc_pct / 100.0),
            auto_switch_soc,
        }
    }

    /// Automatic switch to hybrid below 10 % SoC on real drives (section 3.2.4); the hybrid
    /// mode then refers its threshold to the switching SoC. True when it switched now.
    #[inline]
    fn switch_below(&mut self, p: &Prepared, soc: f64) -> bool {
        if soc >= self.auto_switch_soc {
            return false;
        }
        self.active = Mode::Hybrid;
        self.power_limit_w = p.power_limit_w(Mode::Hybrid);
        self.threshold_soc = self.auto_switch_soc;
        self.auto_switch_soc = f64::NEG_INFINITY;
        true
    }
}

/// The PI driver of Eq. 1 with its integrator state.
#[derive(Debug, Clone, Copy)]
struct Driver {
    gains: DriverGains,
    integral_m: f64,
}

impl Driver {
    /// u = P e + I Ts Σ e (forward-Euler integrator, Eq. 1), limited to [-1, 1]; with
    /// anti-windup the integrator stops while saturated and the error pushes further.
    #[inline(always)]
    fn output(&mut self, error_mps: f64, dt: f64) -> f64 {
        let raw = self.gains.p * error_mps + self.gains.i * self.integral_m;
        let u = raw.clamp(-1.0, 1.0);
        if !self.gains.anti_windup || raw == u || (raw > u && error_mps < 0.0) || (raw < u && error_mps > 0.0) {
            self.integral_m += dt * error_mps;
        }
        u
    }
}

/// One step of the vehicle's motion (Eqs. 2-8).
#[derive(Debug, Clone, Copy)]
struct Motion {
    force_n: f64,
    resistance_n: f64,
    next_speed_mps: f64,
    mean_speed_mps: f64,
    /// F_D v̄: with the mean speed, Σ F v̄ dt equals ΔE_kin + Σ R v̄ dt exactly.
    wheel_power_w: f64,
}

impl Motion {
    /// Maximum drive force (Eq. 2 friction, Eq. 3 power at speed), equation of motion (Eq. 4,
    /// explicit Euler). A vehicle that stops does not roll backwards: the force stops it.
    #[inline(always)]
    fn step(p: &Prepared, u: f64, speed: f64, sin_alpha: f64, power_limit_w: f64, dt: f64) -> Motion {
        let max_force = if u > 0.0 && p.friction_force_n * speed > power_limit_w {
            power_limit_w / speed
        } else {
            p.friction_force_n
        };
        let mut force_n = u * max_force;
        let resistance_n = p.resistance_n(speed, sin_alpha);
        let mut next_speed_mps = speed + (force_n - resistance_n) * p.inv_mass_inertia_per_kg * dt;
        if next_speed_mps < 0.0 {
            next_speed_mps = 0.0;
            force_n = resistance_n - p.mass_inertia_kg * speed / dt;
        }
        let mean_speed_mps = 0.5 * (speed + next_speed_mps);
        Motion { force_n, resistance_n, next_speed_mps, mean_speed_mps, wheel_power_w: force_n * mean_speed_mps }
    }

    #[inline(always)]
    fn traction_w(&self) -> f64 {
        self.wheel_power_w.max(0.0)
    }

    #[inline(always)]
    fn braking_w(&self) -> f64 {
        (-self.wheel_power_w).max(0.0)
    }
}

/// Power flows of one step (section 3.2.4, Eq. 10's terms), W.
#[derive(Debug, Clone, Copy, Default)]
struct Flows {
    engine_w: f64,
    motor_w: f64,
    recuperation_w: f64,
    /// Engine power charging the battery through the EM (minimum-power rule).
    charging_w: f64,
    /// P_Bat of Eq. 10 (positive = drawn).
    battery_w: f64,
    /// The time-dependent part of `battery_w`.
    fixed_battery_w: f64,
    engine_running: bool,
}

impl Flows {
    /// Everything from the battery (electric mode, and the hybrid modes with the engine off):
    /// traction through the EM, recuperation up to its limit, Eq. 10.
    #[inline(always)]
    fn electric(p: &Prepared, rules: &SplitRules, traction_w: f64, braking_w: f64) -> Flows {
        let recuperation_w = braking_w.min(rules.recuperation_limit_w);
        Flows {
            motor_w: traction_w,
            recuperation_w,
            fixed_battery_w: rules.electric_fixed_w,
            battery_w: rules.electric_fixed_w + traction_w * p.inv_eta - recuperation_w * p.eta,
            ..Flows::default()
        }
    }

    /// The engine drives and feeds the small consumers; the EM boosts above the engine's power,
    /// and below the engine's minimum power the EM charges the surplus (section 3.2.4), within
    /// the battery's charging limit and only below `charge_to_soc`, never past it in one step.
    #[inline(always)]
    fn engine_on(p: &Prepared, rules: &SplitRules, traction_w: f64, soc: f64, dt: f64) -> Flows {
        let demand_w = traction_w + p.small_aux_w;
        let (engine_w, motor_w, charging_w) = if demand_w > p.engine_power_w {
            (p.engine_power_w, demand_w - p.engine_power_w, 0.0)
        } else if demand_w < p.engine_min_power_w && soc < rules.charge_to_soc {
            let to_limit_soc_w = (rules.charge_to_soc - soc) * p.battery_capacity_j / dt * p.inv_eta;
            let charging_w = (p.engine_min_power_w - demand_w).min(rules.engine_charging_limit_w).min(to_limit_soc_w);
            (demand_w + charging_w, 0.0, charging_w)
        } else {
            (demand_w, 0.0, 0.0)
        };
        Flows {
            engine_w,
            motor_w,
            charging_w,
            fixed_battery_w: rules.engine_on_fixed_w,
            battery_w: rules.engine_on_fixed_w + motor_w * p.inv_eta - charging_w * p.eta,
            engine_running: true,
            recuperation_w: 0.0,
        }
    }

    /// The power split of section 3.2.4 for the active mode.
    #[inline(always)]
    fn split(p: &Prepared, rules: &SplitRules, state: &SplitState, motion: &Motion, soc: f64, dt: f64) -> Flows {
        let (traction_w, braking_w) = (motion.traction_w(), motion.braking_w());
        match state.active {
            Mode::Electric => Flows::electric(p, rules, traction_w, braking_w),
            // All traction and all auxiliaries from the engine (Eq. 9); no start/stop.
            Mode::Ice => Flows {
                engine_w: traction_w + rules.aux_w,
                fixed_battery_w: rules.ice_fixed_w,
                battery_w: rules.ice_fixed_w,
                engine_running: true,
                ..Flows::default()
            },
            Mode::Hybrid | Mode::Plugin => {
                let deviation_pct = (soc - state.threshold_soc) * 100.0;
                let threshold = rules.strategy.threshold_mps(state.active == Mode::Plugin, deviation_pct);
                let engine_on = traction_w > 0.0 && (motion.mean_speed_mps > threshold || traction_w > p.motor_power_w);
                if engine_on {
                    Flows::engine_on(p, rules, traction_w, soc, dt)
                } else {
                    Flows::electric(p, rules, traction_w, braking_w)
                }
            }
        }
    }

    /// Calibration terms (validate; both 0 by default, leaving Eq. 10 as it is): a recuperation
    /// efficiency apart from η_ep and a loss growing with the square of the power.
    #[inline(always)]
    fn add_calibration_terms(&mut self, p: &Prepared) {
        self.battery_w += self.recuperation_w * p.recuperation_eta_offset
            + p.quadratic_loss_per_w * (self.motor_w * self.motor_w + self.recuperation_w * self.recuperation_w);
    }

    /// SoC after the step (Eq. 10 integrated); a full battery takes no more charge (the
    /// brakes take the rest of the recuperation, the engine stops charging).
    #[inline(always)]
    fn next_soc(&mut self, p: &Prepared, soc: f64, dt: f64) -> f64 {
        let next_soc = soc - self.battery_w * dt * p.inv_battery_capacity_per_j;
        if next_soc <= 1.0 || self.battery_w >= 0.0 {
            return next_soc;
        }
        let excess_w = (next_soc - 1.0) * p.battery_capacity_j / dt;
        self.battery_w += excess_w;
        let mech_excess_w = excess_w * p.inv_eta;
        if self.recuperation_w > 0.0 {
            self.recuperation_w = (self.recuperation_w - mech_excess_w).max(0.0);
        } else {
            self.charging_w = (self.charging_w - mech_excess_w).max(0.0);
            self.engine_w -= mech_excess_w.min(self.engine_w);
        }
        1.0
    }

    /// Fuel mass flow, Eq. 9: ṁ_0 + b_e (P_aux + P_charge + F_D v), with P_aux and P_charge the
    /// part of the engine output that is not traction, kg/s.
    #[inline(always)]
    fn fuel_rate_kg_per_s(&self, p: &Prepared, rules: &SplitRules, active: Mode) -> f64 {
        if !self.engine_running {
            0.0
        } else if active == Mode::Ice {
            rules.ice_idle_fuel_kg_per_s + p.sfc_kg_per_j * self.engine_w
        } else {
            p.idle_fuel_kg_per_s + p.sfc_kg_per_j * self.engine_w
        }
    }
}

impl Totals {
    /// Adds one step's energies (J), fuel (kg) and control-error integrals (m).
    #[inline(always)]
    fn add_step(&mut self, p: &Prepared, step: &StepRecord, motion: &Motion, flows: &Flows, dt: f64) {
        let grade_force_n = p.weight_n * step.grade;
        self.battery_j += flows.battery_w * dt;
        self.fuel_kg += step.fuel_rate_kg_per_s * dt;
        self.wheel_traction_j += motion.traction_w() * dt;
        self.wheel_braking_j += motion.braking_w() * dt;
        self.recuperated_j += flows.recuperation_w * dt;
        self.engine_j += flows.engine_w * dt;
        self.motor_j += flows.motor_w * dt;
        self.engine_charging_j += flows.charging_w * dt;
        self.aux_j += step.aux_power_w * dt;
        self.battery_base_j += if flows.fixed_battery_w > 0.0 { p.battery_base_w * dt } else { 0.0 };
        self.road_load_j += (motion.resistance_n - grade_force_n) * motion.mean_speed_mps * dt;
        self.grade_j += grade_force_n * motion.mean_speed_mps * dt;
        self.error_integral_m += (step.target_speed_mps - step.speed_mps).abs() * dt;
        self.target_integral_m += step.target_speed_mps.abs() * dt;
    }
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
    let rules = SplitRules::new(p, scenario);
    let mut state = SplitState::new(p, scenario, mode);
    let mut driver = Driver { gains: scenario.driver, integral_m: 0.0 };
    let mut speed = target.first().copied().unwrap_or(0.0);
    let mut soc = scenario.initial_soc_pct / 100.0;
    let mut totals =
        Totals { completed: true, initial_kinetic_j: 0.5 * p.mass_inertia_kg * speed * speed, ..Totals::default() };
    let mut distance = 0.0;
    let steps = target.len().saturating_sub(1);
    let mut k = 0;
    while k < steps {
        let target_now = target[k];
        let u = driver.output(target_now - speed, dt);
        let sin_alpha = drive.grade.at(distance);
        let motion = Motion::step(p, u, speed, sin_alpha, state.power_limit_w, dt);
        let mut flows = Flows::split(p, &rules, &state, &motion, soc, dt);
        flows.add_calibration_terms(p);
        let next_soc = flows.next_soc(p, soc, dt);
        if next_soc < 0.0 {
            // Battery empty: the drive ends here (the engine, if any, was not asked to take over).
            totals.completed = false;
            break;
        }
        let mut step = StepRecord {
            time_s: k as f64 * dt,
            target_speed_mps: target_now,
            speed_mps: speed,
            distance_m: distance,
            grade: sin_alpha,
            controller_output: u,
            drive_force_n: motion.force_n,
            wheel_power_w: motion.wheel_power_w,
            engine_power_w: flows.engine_w,
            motor_power_w: flows.motor_w,
            recuperation_power_w: flows.recuperation_w,
            charging_power_w: flows.charging_w,
            aux_power_w: rules.aux_w,
            battery_power_w: flows.battery_w,
            fuel_rate_kg_per_s: flows.fuel_rate_kg_per_s(p, &rules, state.active),
            soc,
            battery_energy_j: 0.0,
            fuel_energy_j: 0.0,
        };
        totals.add_step(p, &step, &motion, &flows, dt);
        step.battery_energy_j = totals.battery_j;
        step.fuel_energy_j = totals.fuel_kg * p.fuel_energy_j_per_kg;
        recorder.record(&step);

        distance += motion.mean_speed_mps * dt;
        speed = motion.next_speed_mps;
        soc = next_soc;
        k += 1;
        if state.switch_below(p, soc) {
            totals.switched_at_s = Some(k as f64 * dt);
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
        // After 600 s the PI loop has settled (slow pole I/P, about 10 s): an identity to round-off.
        assert!((trace.speed_mps[last] - v).abs() < 1e-6, "speed {}", trace.speed_mps[last]);
        let rel = (trace.battery_power_w[last] - expected_w).abs() / expected_w;
        assert!(rel < 1e-6, "battery {} W vs {} W", trace.battery_power_w[last], expected_w);

        // ICE mode: Eq. 9 at steady state.
        let vehicle = x5();
        let (_, trace) = traced(&vehicle, &scenario, Mode::Ice, &cycle);
        let p = Prepared::new(&vehicle, &scenario);
        let expected_kg_s =
            p.idle_fuel_kg_per_s + p.sfc_kg_per_j * (scenario.aux_total_w() + p.resistance_n(v, 0.0) * v);
        let rel = (trace.fuel_rate_kg_per_s[last] - expected_kg_s).abs() / expected_kg_s;
        assert!(rel < 1e-6, "fuel {} vs {}", trace.fuel_rate_kg_per_s[last], expected_kg_s);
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
        let strategy = scenario.hybrid;
        let (result, trace) = traced(&vehicle, &scenario, Mode::Hybrid, &constant_cycle(80.0, 600.0));
        // 80 km/h needs about 15 kW: above the threshold the engine drives at its 30 kW minimum
        // power and charges the battery with the difference (section 3.2.4), within the
        // battery's charging limit and below the ceiling.
        let ceiling = strategy.charge_ceiling_soc_pct / 100.0;
        let mut charged_steps = 0;
        for k in 0..trace.len() {
            if trace.charging_power_w[k] > 0.0 {
                charged_steps += 1;
                assert!(trace.soc[k] < ceiling);
                let at_min = (trace.engine_power_w[k] - vehicle.engine_min_power_kw * 1e3).abs() < 1e-6;
                let at_limit = (trace.charging_power_w[k] - vehicle.max_recuperation_power_kw * 1e3).abs() < 1e-6;
                assert!(at_min || at_limit, "step {k}: engine {} W", trace.engine_power_w[k]);
            }
        }
        assert!(charged_steps > 0);
        assert!(result.energy.engine_charging_kwh > 0.0);
        // The charging lifts the SoC until the lifted threshold reaches the cruise speed:
        // v = base + gain (SoC − SoC0), so SoC_end = SoC0 + (v − base) / gain; the engine and
        // the battery then take turns within one step's SoC change of it.
        let v = kmh_to_mps(80.0);
        let equilibrium_pct = 50.0 + (v - strategy.hybrid_base_speed_mps) / strategy.gain_mps_per_pct;
        assert!((result.soc_end_pct - equilibrium_pct).abs() < 0.01, "{} vs {equilibrium_pct}", result.soc_end_pct);
        assert!(result.fuel_kg > 0.0);
    }

    #[test]
    fn plugin_threshold_stays_at_its_minimum_from_a_full_battery() {
        // Section 3.2.4 refers the threshold to the initial SoC: from SoC0 = 100 % the SoC never
        // exceeds it, so the plug-in threshold stays at 10 m/s and the battery drives every
        // step below it (done-when of issue 22).
        let vehicle = x5();
        let scenario = Scenario::test_cycle();
        assert_eq!(scenario.initial_soc_pct, 100.0);
        let (result, trace) = traced(&vehicle, &scenario, Mode::Plugin, &Cycle::nedc());
        let threshold = scenario.hybrid.plugin_min_speed_mps;
        let mut electric_steps = 0;
        for k in 0..trace.len() - 1 {
            let mean_speed = 0.5 * (trace.speed_mps[k] + trace.speed_mps[k + 1]);
            let traction = trace.wheel_power_w[k] > 0.0;
            if traction && mean_speed < threshold - 1e-9 && trace.wheel_power_w[k] < vehicle.motor_power_kw * 1e3 {
                electric_steps += 1;
                assert_eq!(trace.engine_power_w[k], 0.0, "step {k}: engine on below 10 m/s");
                assert!(trace.motor_power_w[k] > 0.0 && trace.battery_power_w[k] > 0.0, "step {k}");
            }
            if traction && mean_speed > threshold + 1e-9 {
                assert!(trace.engine_power_w[k] > 0.0, "step {k}: engine off above 10 m/s");
            }
        }
        assert!(electric_steps > 1000, "{electric_steps}");
        // The held-SoC reading (min(SoC0, 90 %)) lifts the threshold by 20 m/s at the start and
        // drives far more on the battery.
        let mut held = scenario.clone();
        held.hybrid.threshold_reference = crate::scenario::ThresholdReference::Held;
        let held = run_with(&vehicle, &held, Mode::Plugin, &Cycle::nedc());
        assert!(held.battery_kwh > result.battery_kwh + 0.2, "{} vs {}", held.battery_kwh, result.battery_kwh);
    }

    #[test]
    fn automatic_switch_to_hybrid_under_real_drive_conditions_only() {
        let vehicle = x5();
        let cycle = Cycle::nedc();
        let real = Scenario { initial_soc_pct: 11.0, ..Scenario::real_drive() };
        let (result, _) = simulate(&vehicle, &real, Mode::Electric, &cycle, &SimOptions::default()).unwrap();
        assert!(result.completed);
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

    /// Total energy (battery + fuel), kWh: the thesis's EC rate's numerator.
    fn total_kwh(r: &RunResult) -> f64 {
        r.energy_kwh
    }

    #[test]
    fn electrified_modes_need_less_energy_than_ice_on_cycles() {
        // What the thesis's model promises (section 3.2.4, Fig. 17): the hybrid modes recover
        // braking energy and drive slowly on the battery, so on the standard cycles they need
        // less total energy (battery + fuel) than ICE mode, from any start SoC and under both
        // load presets. The JC08 stand-in and the synthetic profiles P1-P4 are checked in tests/.
        // HWFET, a highway cycle with one stop, is the exception: from a SoC below 90 % the
        // minimum-power rule cycles energy through the battery (1 − η² of every joule lost) and
        // the electrified modes need up to 4.1 % more (ARCHITECTURE.md).
        let vehicle = x5();
        for name in ["nedc", "wltc3b", "udds", "us06", "hwfet"] {
            let cycle = Cycle::built_in(name).unwrap();
            for base in [Scenario::test_cycle(), Scenario::real_drive()] {
                for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..base.clone() };
                    let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
                    for mode in [Mode::Plugin, Mode::Hybrid] {
                        let r = run_with(&vehicle, &scenario, mode, &cycle);
                        let ratio = total_kwh(&r) / total_kwh(&ice);
                        let what = format!("{name} {} SoC0 {soc0}: {mode} {ratio:.4} of ICE", scenario.name);
                        if name == "hwfet" {
                            assert!(ratio < 1.05, "{what}");
                        } else {
                            assert!(ratio < 0.95, "{what}");
                        }
                    }
                }
            }
        }
    }

    /// On a steady cruise (no stops, no braking) the hybrid modes have nothing to recover: they
    /// draw the battery base load and the big consumers from the battery, and at 80 km/h (about
    /// 15 kW) the engine runs at its 30 kW minimum power and charges the difference, which the
    /// battery spends again when the lifted threshold turns the engine off: every joule cycled
    /// costs 1 − η² of it, and the AVM's constant b_e gives the better operating point no
    /// credit. Measured (real-drive loads, SoC0 50 %): plug-in and hybrid +14 % against ICE
    /// (ARCHITECTURE.md). With the SoC held exactly (`charge_only_below_hold`, not the thesis's
    /// reading) only the auxiliaries' detour is left, analytically
    /// b_e ((P_base + P_big) / η² − P_big) more fuel.
    #[test]
    fn steady_cruise_pays_the_battery_detour_of_the_auxiliaries() {
        let vehicle = x5();
        let mut scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::real_drive() };
        let cycle = constant_cycle(80.0, 900.0);
        let ice = run_with(&vehicle, &scenario, Mode::Ice, &cycle);
        for mode in [Mode::Plugin, Mode::Hybrid] {
            let r = run_with(&vehicle, &scenario, mode, &cycle);
            let extra = total_kwh(&r) / total_kwh(&ice) - 1.0;
            assert!(extra > 0.12 && extra < 0.16, "{mode}: {:+.2} % against ICE", 100.0 * extra);
        }
        // Above the engine's minimum power (about 125 km/h) nothing is cycled and the engine
        // cannot charge: the battery feeds its base load and the big consumers (1/η = 1.18 J
        // per joule instead of 2.49 J of fuel through b_e) and its SoC falls, so the total is
        // within a few percent of ICE mode (measured −0.95 %), bought with the battery's charge.
        let fast = constant_cycle(130.0, 900.0);
        let ice_fast = run_with(&vehicle, &scenario, Mode::Ice, &fast);
        for mode in [Mode::Plugin, Mode::Hybrid] {
            let r = run_with(&vehicle, &scenario, mode, &fast);
            let extra = total_kwh(&r) / total_kwh(&ice_fast) - 1.0;
            assert!(extra.abs() < 0.03, "{mode} 130 km/h: {:+.2} %", 100.0 * extra);
            assert!(r.soc_end_pct < 50.0 - 1.0, "{mode} 130 km/h: SoC {}", r.soc_end_pct);
        }

        scenario.hybrid.charge_only_below_hold = true;
        let p = Prepared::new(&vehicle, &scenario);
        let plugin = run_with(&vehicle, &scenario, Mode::Plugin, &cycle);
        let big_w = scenario.air_conditioning_w + scenario.big_consumers_w;
        let expected_kg =
            p.sfc_kg_per_j * ((vehicle.battery_base_load_w + big_w) / (p.eta * p.eta) - big_w) * plugin.duration_s;
        let extra_kg = plugin.fuel_kg - ice.fuel_kg;
        // The start (the PI driver reaching 80 km/h in both modes) is the only difference.
        assert!((extra_kg - expected_kg).abs() < 0.01 * expected_kg, "extra {extra_kg} kg vs {expected_kg} kg");
    }

    #[test]
    fn more_recuperation_power_never_costs_energy() {
        // Addendum to section 5.1: more recuperation power never raises the total energy
        // (battery + fuel). In electric mode the battery limit acts on recuperation only; in
        // the hybrid modes it also limits the engine's charging, so the engine's limit is held
        // at the X5's 20 kW here to vary recuperation alone (the one-limit effect on engine
        // charging is `one_battery_limit_also_limits_engine_charging`).
        let vehicle = x5();
        for cycle in [Cycle::nedc(), city_then_highway_cycle(), hard_braking_cycle()] {
            for mode in [Mode::Electric, Mode::Hybrid, Mode::Plugin] {
                for soc0 in [30.0, 60.0, 100.0] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::test_cycle() };
                    let mut previous: Option<RunResult> = None;
                    for limit_kw in [0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 10_000.0] {
                        let mut v = vehicle.clone();
                        v.max_recuperation_power_kw = limit_kw;
                        v.max_engine_charging_power_kw = Some(vehicle.max_recuperation_power_kw);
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

    /// The one battery limit (section 3.2.4, addendum) also limits what the engine charges;
    /// the AVM counts engine charging as a loss (2.5 J of fuel per joule, 0.85 J stored), so in
    /// the hybrid modes below the ceiling a higher limit can cost energy. Measured: NEDC,
    /// plug-in, SoC0 30 %: +13.7 % from 0 to 10 kW (ARCHITECTURE.md). Electric mode and runs
    /// that stay above the ceiling are monotonic.
    #[test]
    fn one_battery_limit_also_limits_engine_charging() {
        let vehicle = x5();
        let scenario = Scenario { initial_soc_pct: 30.0, ..Scenario::test_cycle() };
        let with = |kw: f64| {
            let mut v = vehicle.clone();
            v.max_recuperation_power_kw = kw;
            run_with(&v, &scenario, Mode::Plugin, &Cycle::nedc())
        };
        let (none, some) = (with(0.0), with(10.0));
        assert_eq!(none.energy.engine_charging_kwh, 0.0);
        assert!(some.energy.engine_charging_kwh > 0.0);
        let rise = some.energy_kwh / none.energy_kwh - 1.0;
        assert!(rise > 0.10 && rise < 0.17, "{:+.1} %", 100.0 * rise);
        // From a full battery under test-cycle loads the engine never charges on these cycles
        // (the SoC stays above 90 %): monotonic like electric mode.
        let full = Scenario { initial_soc_pct: 100.0, ..Scenario::test_cycle() };
        for mode in [Mode::Plugin, Mode::Hybrid] {
            let mut previous = f64::INFINITY;
            for kw in [0.0, 20.0, 40.0, 60.0, 80.0] {
                let mut v = vehicle.clone();
                v.max_recuperation_power_kw = kw;
                let r = run_with(&v, &full, mode, &Cycle::nedc());
                assert!(r.energy_kwh <= previous * (1.0 + 1e-9), "{mode} at {kw} kW");
                previous = r.energy_kwh;
            }
        }
    }

    #[test]
    fn zero_battery_charging_power_charges_nothing() {
        // The recuperation study's 0 kW (section 5.4.7) is the battery's limit: neither
        // recuperation nor the engine can charge (done-when of issue 22).
        let mut vehicle = x5();
        vehicle.max_recuperation_power_kw = 0.0;
        for mode in [Mode::Hybrid, Mode::Plugin] {
            for soc0 in [30.0, 50.0, 89.0] {
                let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::real_drive() };
                let (r, trace) = traced(&vehicle, &scenario, mode, &city_then_highway_cycle());
                assert_eq!(r.energy.engine_charging_kwh, 0.0, "{mode} SoC0 {soc0}");
                assert_eq!(r.energy.recuperated_kwh, 0.0, "{mode} SoC0 {soc0}");
                assert!(trace.battery_power_w.iter().all(|&w| w >= 0.0), "{mode} SoC0 {soc0}: the battery charged");
            }
        }
        // The separate engine limit (not the thesis's reading) lets the engine charge anyway.
        vehicle.max_engine_charging_power_kw = Some(20.0);
        let scenario = Scenario { initial_soc_pct: 50.0, ..Scenario::real_drive() };
        let r = run_with(&vehicle, &scenario, Mode::Hybrid, &city_then_highway_cycle());
        assert!(r.energy.engine_charging_kwh > 0.0);
    }

    #[test]
    fn no_engine_charging_above_the_ceiling() {
        let vehicle = x5();
        let ceiling = Scenario::test_cycle().hybrid.charge_ceiling_soc_pct / 100.0;
        let mut charged = 0;
        for mode in [Mode::Hybrid, Mode::Plugin] {
            for cycle in [Cycle::nedc(), city_then_highway_cycle(), constant_cycle(80.0, 1800.0)] {
                for soc0 in [85.0, 89.5, 100.0] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::real_drive() };
                    let (_, trace) = traced(&vehicle, &scenario, mode, &cycle);
                    for k in 0..trace.len() - 1 {
                        if trace.charging_power_w[k] > 0.0 {
                            charged += 1;
                            let what = format!("{mode} {} SoC0 {soc0} step {k}", cycle.name);
                            assert!(trace.soc[k] < ceiling, "{what}: charging at SoC {}", trace.soc[k]);
                            // The step's charge never carries the SoC past the ceiling.
                            assert!(trace.soc[k + 1] <= ceiling + 1e-12, "{what}: to SoC {}", trace.soc[k + 1]);
                        }
                    }
                }
            }
        }
        assert!(charged > 0, "the engine charged below the ceiling somewhere");
    }

    /// The threshold gain's criterion (ARCHITECTURE.md, `examples/hybrid_gain.rs`): the smallest
    /// gain of the candidate set with which hybrid mode ends every drive of the set within ±3
    /// points of its initial SoC (section 3.2.4), from SoC0 30-90 %. NEDC is the hardest case:
    /// its last deceleration from 120 km/h recuperates about 2 points after the threshold has
    /// done its work; the next smaller candidate (10 m/s per %) ends it 3.8 points above. From
    /// SoC0 = 100 % the engine cannot charge (ceiling 90 %): the SoC ends between the ceiling
    /// less the tolerance and the start.
    #[test]
    fn hybrid_mode_holds_the_start_soc() {
        let vehicle = x5();
        let default_gain = Scenario::test_cycle().hybrid.gain_mps_per_pct;
        for cycle in [Cycle::nedc(), city_then_highway_cycle(), constant_cycle(80.0, 900.0)] {
            for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
                for base in [Scenario::test_cycle(), Scenario::real_drive()] {
                    let scenario = Scenario { initial_soc_pct: soc0, ..base };
                    let r = run_with(&vehicle, &scenario, Mode::Hybrid, &cycle);
                    let what = format!("{} {} SoC0 {soc0}: ends at {}", cycle.name, scenario.name, r.soc_end_pct);
                    if soc0 < 100.0 {
                        assert!((r.soc_end_pct - soc0).abs() <= 3.0, "{what}");
                    } else {
                        let ceiling = scenario.hybrid.charge_ceiling_soc_pct;
                        assert!(r.soc_end_pct >= ceiling - 3.0 && r.soc_end_pct <= 100.0, "{what}");
                    }
                }
            }
        }
        let mut weaker = Scenario { initial_soc_pct: 50.0, ..Scenario::test_cycle() };
        weaker.hybrid.gain_mps_per_pct = 10.0;
        assert!(default_gain > 10.0);
        let r = run_with(&vehicle, &weaker, Mode::Hybrid, &Cycle::nedc());
        assert!((r.soc_end_pct - 50.0).abs() > 3.0, "gain 10 holds too: {}", r.soc_end_pct);
    }

    #[test]
    fn relative_control_error_is_small_on_nedc() {
        let (result, _) =
            simulate(&leaf(), &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
        // Eq. 11 measured 0.394 % (the thesis reports 0.27 % on JC08 for the AVM's driver); the
        // car covers the cycle's 11.022 km within 0.1 %.
        let e = result.relative_control_error;
        assert!(e > 0.0035 && e < 0.0045, "{e}");
        let cycle_km = Cycle::nedc().key_data().distance_m / 1e3;
        assert!((result.distance_km / cycle_km - 1.0).abs() < 0.001, "{} vs {cycle_km}", result.distance_km);
    }

    #[test]
    fn bev_refuses_engine_modes() {
        let err =
            simulate(&leaf(), &Scenario::test_cycle(), Mode::Ice, &Cycle::nedc(), &SimOptions::default()).unwrap_err();
        assert!(err.to_string().contains("electric"));
    }
}
