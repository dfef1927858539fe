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
    ChartRecorder, Decimator, EnergyBreakdown, Mode, ModelKind, RunResult, SimOptions, SocCorrection, StepRecord, Trace,
};
use crate::model::{NoRecord, Recorder};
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
    /// Rise of b_e per W of engine power, 1/W (0 unless the vehicle file gives
    /// `fuel_consumption_rise_at_rated_power`; the thesis's Eq. 9 has none).
    pub sfc_rise_per_w: f64,
    /// Fuel saved per J of wheel braking in ice mode, kg/J (b_e x `ice_mode_recuperation_share`;
    /// 0 unless a from-epa hybrid file gives it). The braking power it is earned on is limited
    /// by the electric machine's power, and it is spent against the fuel of later steps, never
    /// below zero ([`CreditStore`]).
    pub ice_recuperation_credit_kg_per_j: f64,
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
            sfc_rise_per_w: if vehicle.engine_power_kw > 0.0 {
                vehicle.fuel_consumption_rise_at_rated_power / (vehicle.engine_power_kw * 1e3)
            } else {
                0.0
            },
            ice_recuperation_credit_kg_per_j: g_per_kwh_to_kg_per_j(vehicle.specific_fuel_consumption_g_per_kwh)
                * vehicle.ice_mode_recuperation_share,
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
    /// SoC at the automatic switch to hybrid (fraction): the charge-sustaining part starts there.
    pub switched_at_soc: Option<f64>,
    /// The `ice`-mode recuperation credit earned but not spent by the end, kg of fuel.
    pub credit_left_kg: f64,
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
    result.correct_for_soc(vehicle, scenario, &soc_correction(vehicle, mode, totals));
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

/// Battery energy a run drew in charge-sustaining operation, J (negative: stored). The hybrid
/// mode holds the SoC (section 3.2.4), so its whole net change is corrected; after the automatic
/// switch to hybrid, the change since the switch; a plug-in run that ended above its start
/// (its engine charged the battery) is corrected for that charge. A plug-in's depletion is the
/// external energy it was charged with, counted as electricity as the thesis counts it, and
/// electric and ICE runs have nothing to correct.
pub fn charge_sustaining_drawn_j(vehicle: &Vehicle, mode: Mode, totals: &Totals) -> f64 {
    match (mode, totals.switched_at_soc) {
        (Mode::Hybrid, _) => totals.battery_j,
        (_, Some(soc)) => (soc - totals.soc_end) * kwh_to_j(vehicle.battery_capacity_kwh),
        (Mode::Plugin, None) => totals.battery_j.min(0.0),
        _ => 0.0,
    }
}

/// Fuel per joule of battery energy at the margin, kg/J: the engine makes a battery joule from
/// 1/η_ep joules of output (Eq. 10) at b_e (Eq. 9; with the optional rise of b_e, its
/// derivative b_e (1 + 2 k P / P_rated) at the engine's minimum power, where the
/// minimum-power rule of section 3.2.4 charges).
pub fn marginal_fuel_kg_per_battery_j(vehicle: &Vehicle) -> f64 {
    if !vehicle.has_engine() {
        return 0.0;
    }
    let rise = if vehicle.engine_power_kw > 0.0 {
        2.0 * vehicle.fuel_consumption_rise_at_rated_power * vehicle.engine_min_power_kw / vehicle.engine_power_kw
    } else {
        0.0
    };
    g_per_kwh_to_kg_per_j(vehicle.specific_fuel_consumption_g_per_kwh) * (1.0 + rise) / vehicle.electric_path_efficiency
}

/// The charge-sustaining correction of a finished run, from its totals (nothing per step).
pub fn soc_correction(vehicle: &Vehicle, mode: Mode, totals: &Totals) -> SocCorrection {
    SocCorrection {
        drawn_j: charge_sustaining_drawn_j(vehicle, mode, totals),
        fuel_kg_per_j: marginal_fuel_kg_per_battery_j(vehicle),
        credit_left_kg: totals.credit_left_kg,
    }
}

/// The `ice`-mode recuperation credit of a fitted hybrid (`ice_mode_recuperation_share`): fuel
/// earned on braking, with the braking power limited by the electric machine's (generator)
/// power, stored and spent against the fuel of the same and later steps, so that no step's
/// fuel rate is negative; what is left at the end is the stored energy the SoC correction
/// takes off ([`Totals::credit_left_kg`]).
#[derive(Debug, Clone, Copy, Default)]
struct CreditStore {
    kg: f64,
}

impl CreditStore {
    /// The step's fuel rate after the credit (kg/s, >= 0), given its rate without it.
    #[inline(always)]
    fn spend(&mut self, p: &Prepared, gross_kg_per_s: f64, braking_w: f64, dt: f64) -> f64 {
        self.kg += p.ice_recuperation_credit_kg_per_j * braking_w.min(p.motor_power_w) * dt;
        let spent = (self.kg / dt).min(gross_kg_per_s.max(0.0));
        self.kg -= spent * dt;
        gross_kg_per_s - spent
    }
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
    /// The optional rise of b_e with the engine's power and the ICE-mode recuperation credit
    /// (`braking_w`: the wheel's braking power, stored in `credit`) are 0 for the thesis
    /// vehicles (fitted vehicles from the EPA list, `vehicles from-epa`).
    #[inline(always)]
    fn fuel_rate_kg_per_s(
        &self,
        p: &Prepared,
        rules: &SplitRules,
        active: Mode,
        braking_w: f64,
        credit: &mut CreditStore,
        dt: f64,
    ) -> f64 {
        let power_fuel = p.sfc_kg_per_j * self.engine_w * (1.0 + p.sfc_rise_per_w * self.engine_w);
        if !self.engine_running {
            0.0
        } else if active == Mode::Ice {
            credit.spend(p, rules.ice_idle_fuel_kg_per_s + power_fuel, braking_w, dt)
        } else {
            p.idle_fuel_kg_per_s + power_fuel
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
    let mut credit = CreditStore::default();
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
            fuel_rate_kg_per_s: flows.fuel_rate_kg_per_s(p, &rules, state.active, motion.braking_w(), &mut credit, dt),
            soc,
            battery_energy_j: 0.0,
            fuel_energy_j: 0.0,
        };
        totals.add_step(p, &step, &motion, &flows, dt);
        if totals.fell_behind.is_none() && totals.target_integral_m - distance > super::FELL_BEHIND_M {
            totals.fell_behind = Some((k as f64 * dt, distance));
        }
        step.battery_energy_j = totals.battery_j;
        step.fuel_energy_j = totals.fuel_kg * p.fuel_energy_j_per_kg;
        recorder.record(&step);

        distance += motion.mean_speed_mps * dt;
        speed = motion.next_speed_mps;
        soc = next_soc;
        k += 1;
        if state.switch_below(p, soc) {
            totals.switched_at_s = Some(k as f64 * dt);
            totals.switched_at_soc = Some(soc);
        }
    }
    totals.distance_m = distance;
    totals.duration_s = k as f64 * dt;
    totals.soc_end = soc;
    totals.credit_left_kg = credit.kg;
    totals.final_kinetic_j = 0.5 * p.mass_inertia_kg * speed * speed;
    totals
}

#[cfg(test)]
mod tests;
