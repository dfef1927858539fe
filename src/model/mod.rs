//! The energy models behind one interface: both take a [`Cycle`], a [`Vehicle`] and a
//! [`Scenario`] and return a [`RunResult`] (and, when asked, a per-step [`Trace`]).
//!
//! - [`avm`]: the thesis's averaged value model (sections 3.1-3.2).
//! - [`ltm`]: the simplified look-up-table EV model it is compared with (sections 3.3, 6).

pub mod avm;
pub mod ltm;

use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::scenario::Grid;

use crate::cycle::DEFAULT_STEP_S;

/// Power-split mode (thesis section 3.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Everything from the combustion engine, no start/stop.
    Ice,
    /// Everything from the battery.
    Electric,
    /// Charge-sustaining hybrid: speed threshold moves with SoC both ways.
    Hybrid,
    /// Plug-in hybrid: threshold at least 10 m/s, only raised when SoC exceeds its start value.
    Plugin,
}

impl Mode {
    pub const ALL: [Mode; 4] = [Mode::Electric, Mode::Plugin, Mode::Hybrid, Mode::Ice];

    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Ice => "ice",
            Mode::Electric => "electric",
            Mode::Hybrid => "hybrid",
            Mode::Plugin => "plugin",
        }
    }

    /// Label as the thesis's tables write it.
    pub fn thesis_label(self) -> &'static str {
        match self {
            Mode::Ice => "ICE",
            Mode::Electric => "All electric",
            Mode::Hybrid => "Hybrid",
            Mode::Plugin => "Plug-in hybrid",
        }
    }

    /// True when the mode needs a combustion engine.
    pub fn needs_engine(self) -> bool {
        !matches!(self, Mode::Electric)
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Mode {
    type Err = Error;
    fn from_str(text: &str) -> Result<Self> {
        match text.to_ascii_lowercase().as_str() {
            "ice" => Ok(Mode::Ice),
            "electric" | "ev" => Ok(Mode::Electric),
            "hybrid" => Ok(Mode::Hybrid),
            "plugin" | "plug-in" => Ok(Mode::Plugin),
            _ => {
                let names = ["ice", "electric", "hybrid", "plugin"];
                let hint = crate::suggest::did_you_mean(text, &names);
                Err(Error::input("--mode", text, format!("{hint}one of: ice, electric, hybrid, plugin")))
            }
        }
    }
}

/// Which model to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Avm,
    Ltm,
}

impl ModelKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ModelKind::Avm => "avm",
            ModelKind::Ltm => "ltm",
        }
    }
}

impl FromStr for ModelKind {
    type Err = Error;
    fn from_str(text: &str) -> Result<Self> {
        match text.to_ascii_lowercase().as_str() {
            "avm" => Ok(ModelKind::Avm),
            "ltm" => Ok(ModelKind::Ltm),
            _ => Err(Error::input("--model", text, "one of: avm, ltm")),
        }
    }
}

/// How to run a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Fixed step, s.
    pub dt_s: f64,
    /// Keep a per-step trace (reports need it, sweeps do not).
    pub keep_trace: bool,
    /// Keep every n-th step in the trace (1 = all).
    pub trace_every: usize,
    /// `Some(n)`: the trace is for charts only: the recorder keeps, for each of `n` buckets of
    /// consecutive steps, each signal's minimum and maximum in the order they occurred (about
    /// 2n samples whatever the drive's length, see [`ChartRecorder`]); `trace_every` is then
    /// ignored. `None`: every `trace_every`-th step as computed (`--trace FILE.csv`).
    pub chart_buckets: Option<usize>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions { dt_s: DEFAULT_STEP_S, keep_trace: false, trace_every: 1, chart_buckets: None }
    }
}

/// Buckets of a chart trace: the page's charts are 900 px wide and draw at most 450 points
/// per series, so 1,000 min/max pairs keep every peak a chart can show.
pub const CHART_BUCKETS: usize = 1000;

impl SimOptions {
    /// Options for a run whose trace only feeds charts (reports, portfolio pages): memory per
    /// run is bounded by [`CHART_BUCKETS`], not by the drive's length.
    pub fn for_charts(dt_s: f64) -> SimOptions {
        SimOptions { dt_s, keep_trace: true, trace_every: 1, chart_buckets: Some(CHART_BUCKETS) }
    }
}

/// CO2 for both grid mixes, kg CO2-eq.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Co2Kg {
    pub japan: f64,
    pub austria: f64,
    /// Battery energy, kWh, and fuel CO2, kg: CO2 on any other grid (not serialised).
    #[serde(skip)]
    pub battery_kwh: f64,
    #[serde(skip)]
    pub fuel_co2_kg: f64,
    /// Wall-to-battery efficiency: a data grid's factor applies to battery kWh / this.
    #[serde(skip)]
    pub charging_efficiency: f64,
}

impl Co2Kg {
    /// Well-to-wheel CO2 (thesis section 3.2.7, Table 1): battery kWh x grid factor plus fuel
    /// kg x the fuel's kg-based factor.
    pub fn from_energy(battery_kwh: f64, fuel_kg: f64, fuel_co2_kg_per_kg: f64) -> Co2Kg {
        let fuel = fuel_kg * fuel_co2_kg_per_kg;
        Co2Kg {
            japan: battery_kwh * Grid::Japan.co2_kg_per_kwh() + fuel,
            austria: battery_kwh * Grid::Austria.co2_kg_per_kwh() + fuel,
            battery_kwh,
            fuel_co2_kg: fuel,
            charging_efficiency: crate::scenario::DEFAULT_CHARGING_EFFICIENCY,
        }
    }

    /// The electricity the grid factor applies to, kWh: the battery's net energy on the
    /// thesis's basis (Japan, Austria), the energy drawn from the grid (battery kWh / charging
    /// efficiency) on a data grid or a user's factor.
    pub fn electricity_kwh(&self, grid: Grid) -> f64 {
        if grid.per_grid_kwh() { self.battery_kwh / self.charging_efficiency } else { self.battery_kwh }
    }

    /// CO2 on `grid`: the electricity ([`Co2Kg::electricity_kwh`]) x the grid's factor + fuel
    /// kg x the fuel's factor.
    pub fn for_grid(&self, grid: Grid) -> f64 {
        match grid {
            Grid::Japan => self.japan,
            Grid::Austria => self.austria,
            other => self.electricity_kwh(other) * other.co2_kg_per_kwh() + self.fuel_co2_kg,
        }
    }
}

/// Energy breakdown of a run, kWh (positive numbers unless stated).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EnergyBreakdown {
    /// Positive traction energy at the wheel.
    pub wheel_traction_kwh: f64,
    /// Braking energy at the wheel (all of it: recuperated plus friction brakes).
    pub wheel_braking_kwh: f64,
    /// Braking energy taken by the generator (motor side, before η).
    pub recuperated_kwh: f64,
    /// Braking energy lost in the friction brakes.
    pub friction_brake_kwh: f64,
    /// Engine output (traction, small consumers fed by the engine, charging).
    pub engine_kwh: f64,
    /// Motor traction output (incl. boost).
    pub motor_kwh: f64,
    /// Engine output used to charge the battery (hybrid modes).
    pub engine_charging_kwh: f64,
    /// Auxiliary consumers (small + big), wherever they were fed from.
    pub aux_kwh: f64,
    /// Battery base load.
    pub battery_base_kwh: f64,
    /// Energy against drag and rolling resistance.
    pub road_load_kwh: f64,
    /// Net energy against gravity (negative downhill on balance).
    pub grade_kwh: f64,
}

/// Result of one run, the fields of `simulate --format json` (spec/PRODUCT.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResult {
    pub model: ModelKind,
    pub vehicle: String,
    pub mode: Mode,
    pub cycle: String,
    pub scenario: String,
    pub distance_km: f64,
    pub duration_s: f64,
    /// Net energy drawn from the battery (negative when the drive charged it).
    pub battery_kwh: f64,
    pub fuel_kg: f64,
    pub fuel_l: f64,
    /// Chemical energy of the fuel, kWh (fuel l x 9.2 kWh/l).
    pub fuel_energy_kwh: f64,
    /// Battery plus fuel energy.
    pub energy_kwh: f64,
    pub kwh_per_100km: f64,
    /// Net battery energy per distance, kWh/100 km (electricity only).
    pub battery_kwh_per_100km: f64,
    pub l_per_100km: f64,
    pub km_per_kwh: f64,
    pub co2_kg: Co2Kg,
    /// Grid mix of the scenario, and CO2 with it.
    pub grid: Grid,
    /// The grid's factor, its source and year.
    pub grid_factor: crate::grid_factors::GridFactor,
    /// Wall-to-battery efficiency of the scenario (used on data grids).
    pub charging_efficiency: f64,
    /// The electricity the factor applies to, kWh ([`Co2Kg::electricity_kwh`]).
    pub grid_kwh: f64,
    pub co2_selected_kg: f64,
    /// CO2 on the scenario's grid per distance, g CO2-eq/km.
    pub co2_g_per_km: f64,
    /// Battery energy the charge-sustaining correction converts to fuel, kWh (positive: the
    /// run drew it; [`RunResult::correct_for_soc`]). 0 for runs without a battery change to
    /// correct (ICE, electric, a plug-in that depleted its battery).
    pub soc_correction_kwh: f64,
    /// Fuel per kWh of battery energy the correction uses: the run's marginal fuel b_e / η_ep
    /// (Eq. 9 at the engine's charging point, Eq. 10's path efficiency), l/kWh.
    pub soc_correction_l_per_kwh: f64,
    /// Fuel corrected for the battery's net change in charge-sustaining operation (SAE J1711's
    /// energy balance): `fuel_l + soc_correction_kwh x soc_correction_l_per_kwh`, l; equal to
    /// `fuel_l` for runs without a battery change to correct.
    pub fuel_l_soc_corrected: f64,
    /// `fuel_l_soc_corrected` per distance, l/100 km.
    pub l_per_100km_soc_corrected: f64,
    /// Corrected fuel energy plus the battery energy left uncorrected (a plug-in's depletion),
    /// kWh/100 km.
    pub kwh_per_100km_soc_corrected: f64,
    /// CO2 on the scenario's grid with the corrected fuel, kg CO2-eq, and per distance, g/km.
    pub co2_selected_kg_soc_corrected: f64,
    pub co2_g_per_km_soc_corrected: f64,
    pub soc_start_pct: f64,
    pub soc_end_pct: f64,
    /// Thesis Eq. 11: ∫|v_target - v| dt / ∫|v_target| dt.
    pub relative_control_error: f64,
    /// False when the run did not do what was asked: the battery ran empty and the drive was
    /// cut short, the car fell behind the target ([`check_followed`]), or an electric run
    /// burned fuel after the automatic switch to hybrid; [`RunResult::shortfall`] says which.
    pub completed: bool,
    /// Why the run is not complete, with where (`None` when it is).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortfall: Option<String>,
    /// Time at which the automatic switch to hybrid happened, if it did.
    pub switched_to_hybrid_at_s: Option<f64>,
    pub energy: EnergyBreakdown,
    /// LTM only: losses, map provenance and look-up statistics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ltm: Option<ltm::LtmDetails>,
}

impl RunResult {
    /// Why the run is not complete, in words (the battery-empty text when nothing else says).
    pub fn shortfall_text(&self) -> String {
        self.shortfall.clone().unwrap_or_else(|| {
            format!(
                "battery empty after {:.2} km ({:.0} s): the drive was cut short",
                self.distance_km, self.duration_s
            )
        })
    }

    /// Fills the derived figures (per distance, CO2) from the raw sums.
    #[allow(clippy::too_many_arguments)]
    pub fn from_totals(
        model: ModelKind,
        vehicle: &crate::vehicle::Vehicle,
        mode: Mode,
        cycle: &str,
        scenario: &crate::scenario::Scenario,
        distance_m: f64,
        duration_s: f64,
        battery_j: f64,
        fuel_kg: f64,
    ) -> RunResult {
        let distance_km = distance_m / 1000.0;
        let battery_kwh = crate::units::j_to_kwh(battery_j);
        let fuel_l = fuel_kg / vehicle.fuel_density_kg_per_l;
        let fuel_energy_kwh = fuel_l * vehicle.fuel_energy_density_kwh_per_l;
        let energy_kwh = battery_kwh + fuel_energy_kwh;
        let per_100km = |value: f64| if distance_km > 0.0 { value / distance_km * 100.0 } else { f64::NAN };
        let co2_kg = Co2Kg {
            charging_efficiency: scenario.charging_efficiency,
            ..Co2Kg::from_energy(battery_kwh, fuel_kg, vehicle.fuel_co2_kg_per_kg)
        };
        RunResult {
            model,
            vehicle: vehicle.name.clone(),
            mode,
            cycle: cycle.to_string(),
            scenario: scenario.name.clone(),
            distance_km,
            duration_s,
            battery_kwh,
            fuel_kg,
            fuel_l,
            fuel_energy_kwh,
            energy_kwh,
            kwh_per_100km: per_100km(energy_kwh),
            battery_kwh_per_100km: per_100km(battery_kwh),
            l_per_100km: per_100km(fuel_l),
            km_per_kwh: if energy_kwh > 0.0 { distance_km / energy_kwh } else { f64::NAN },
            co2_selected_kg: co2_kg.for_grid(scenario.grid),
            co2_g_per_km: if distance_km > 0.0 {
                co2_kg.for_grid(scenario.grid) * 1000.0 / distance_km
            } else {
                f64::NAN
            },
            grid_kwh: co2_kg.electricity_kwh(scenario.grid),
            soc_correction_kwh: 0.0,
            soc_correction_l_per_kwh: 0.0,
            fuel_l_soc_corrected: fuel_l,
            l_per_100km_soc_corrected: per_100km(fuel_l),
            kwh_per_100km_soc_corrected: per_100km(energy_kwh),
            co2_selected_kg_soc_corrected: co2_kg.for_grid(scenario.grid),
            co2_g_per_km_soc_corrected: if distance_km > 0.0 {
                co2_kg.for_grid(scenario.grid) * 1000.0 / distance_km
            } else {
                f64::NAN
            },
            co2_kg,
            grid: scenario.grid,
            grid_factor: scenario.grid.factor(),
            charging_efficiency: scenario.charging_efficiency,
            soc_start_pct: scenario.initial_soc_pct,
            soc_end_pct: scenario.initial_soc_pct,
            relative_control_error: 0.0,
            completed: true,
            shortfall: None,
            switched_to_hybrid_at_s: None,
            energy: EnergyBreakdown::default(),
            ltm: None,
        }
    }
}

/// The charge-sustaining correction of a run (SAE J1711's net-energy-change correction in its
/// energy form, as the EPA applies it to hybrids' charge-sustaining tests): the battery energy
/// the run drew in charge-sustaining operation, and the fuel that puts it back.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SocCorrection {
    /// Battery energy drawn in charge-sustaining operation, J (negative: stored).
    pub drawn_j: f64,
    /// Marginal fuel per joule of battery energy, kg/J.
    pub fuel_kg_per_j: f64,
    /// Fuel the run still owes or is owed that is not battery energy, kg (the `ice`-mode
    /// recuperation credit left unspent at the end: subtracted).
    pub credit_left_kg: f64,
}

impl RunResult {
    /// Fills the `*_soc_corrected` figures: fuel + drawn x marginal fuel − unspent credit; the
    /// battery energy not converted stays electricity (on the grid factor), the rest is fuel.
    /// A run whose battery ends where it started is unchanged.
    pub fn correct_for_soc(
        &mut self,
        vehicle: &crate::vehicle::Vehicle,
        scenario: &crate::scenario::Scenario,
        c: &SocCorrection,
    ) {
        let fuel_kg = self.fuel_kg + c.drawn_j * c.fuel_kg_per_j - c.credit_left_kg;
        let drawn_kwh = crate::units::j_to_kwh(c.drawn_j);
        let electricity_kwh = self.battery_kwh - drawn_kwh;
        let fuel_l = fuel_kg / vehicle.fuel_density_kg_per_l;
        let energy_kwh = electricity_kwh + fuel_l * vehicle.fuel_energy_density_kwh_per_l;
        let co2 = Co2Kg {
            charging_efficiency: scenario.charging_efficiency,
            ..Co2Kg::from_energy(electricity_kwh, fuel_kg, vehicle.fuel_co2_kg_per_kg)
        }
        .for_grid(scenario.grid);
        let per_100km = |value: f64| if self.distance_km > 0.0 { value / self.distance_km * 100.0 } else { f64::NAN };
        self.soc_correction_kwh = drawn_kwh;
        self.soc_correction_l_per_kwh = c.fuel_kg_per_j * crate::units::kwh_to_j(1.0) / vehicle.fuel_density_kg_per_l;
        self.fuel_l_soc_corrected = fuel_l;
        self.l_per_100km_soc_corrected = per_100km(fuel_l);
        self.kwh_per_100km_soc_corrected = per_100km(energy_kwh);
        self.co2_selected_kg_soc_corrected = co2;
        self.co2_g_per_km_soc_corrected = per_100km(co2) * 10.0;
    }
}

/// A car this far behind the target's travelled distance no longer follows it, m (a stall on
/// a grade the car cannot climb, a power limit far below the demand); where it first happens
/// is kept for the message.
pub const FELL_BEHIND_M: f64 = 200.0;

/// A run that drove less than the target's distance by more than this share did not do what
/// was asked (a normal run's control error is below 0.1 %).
pub const MAX_SHORTFALL: f64 = 0.02;

/// Marks a finished run incomplete when it did not do what was asked (issue 21): the battery
/// ran empty (`battery_empty`), the car drove less than the target by more than
/// [`MAX_SHORTFALL`] (`fell_behind`: time and distance where it first lagged by
/// [`FELL_BEHIND_M`]), or an electric run burned fuel.
pub fn check_followed(result: &mut RunResult, battery_empty: bool, target_m: f64, fell_behind: Option<(f64, f64)>) {
    let driven_m = result.distance_km * 1000.0;
    let reason = if battery_empty {
        Some(format!(
            "battery empty after {:.2} km ({:.0} s): the drive was cut short",
            result.distance_km, result.duration_s
        ))
    } else if target_m > 0.0 && driven_m < (1.0 - MAX_SHORTFALL) * target_m {
        let (t, at) = fell_behind.unwrap_or((result.duration_s, driven_m));
        Some(format!(
            "the car fell behind the target from {t:.0} s ({:.2} km) on and drove {:.2} of {:.2} km: \
             it could not follow (too little power or grip for the grade or the demand)",
            at / 1000.0,
            result.distance_km,
            target_m / 1000.0
        ))
    } else if result.mode == Mode::Electric && result.fuel_kg > 0.0 {
        Some(format!(
            "electric mode asked, but the engine took over{} and burned {:.2} l of fuel",
            result
                .switched_to_hybrid_at_s
                .map(|t| format!(" at {t:.0} s (battery below the switch SoC)"))
                .unwrap_or_default(),
            result.fuel_l
        ))
    } else {
        None
    };
    if let Some(reason) = reason {
        result.completed = false;
        result.shortfall = Some(reason);
    }
}

/// The one list of trace signals (issue 20): the recorded per-step signals and the two derived
/// ones, each a column of [`Trace`]. [`StepRecord`], [`Trace`], the column order, the chart
/// recorder's buckets and the trace CSV's header (`results::trace_csv`) are all generated from
/// this list, so a new signal is one line here.
macro_rules! trace_signals {
    (
        recorded { $( $(#[$rdoc:meta])* $rec:ident, )* }
        derived { $( $(#[$ddoc:meta])* $der:ident = |$s:ident| $expr:expr, )* }
    ) => {
        /// One step's signals, handed to the recorder.
        #[derive(Debug, Clone, Copy, Default)]
        pub struct StepRecord {
            $( $(#[$rdoc])* pub $rec: f64, )*
        }

        /// Per-step signals of a run, struct of arrays (SI units, names carry them).
        #[derive(Debug, Clone, PartialEq, Default, Serialize)]
        pub struct Trace {
            $( $(#[$rdoc])* pub $rec: Vec<f64>, )*
            $( $(#[$ddoc])* pub $der: Vec<f64>, )*
            /// LTM operating point: motor speed, rpm (empty for the AVM).
            #[serde(skip_serializing_if = "Vec::is_empty")]
            pub motor_speed_rpm: Vec<f64>,
            /// LTM operating point: motor torque, N m, negative while generating (empty for the AVM).
            #[serde(skip_serializing_if = "Vec::is_empty")]
            pub motor_torque_nm: Vec<f64>,
        }

        /// Number of recorded signals.
        pub const RECORDED: usize = [ $( stringify!($rec), )* ].len();
        /// Names of the recorded signals, in order (the trace CSV's columns).
        pub const RECORDED_SIGNALS: [&str; RECORDED] = [ $( stringify!($rec), )* ];
        /// Number of per-step columns of a [`Trace`] (recorded and derived, without the LTM's
        /// operating points).
        const SIGNALS: usize = RECORDED + [ $( stringify!($der), )* ].len();

        /// One step's values in [`Trace::columns`] order: the recorded signals, then the derived.
        #[inline(always)]
        pub(crate) fn signals(s: &StepRecord) -> [f64; SIGNALS] {
            [ $( s.$rec, )* $( { let $s = s; $expr }, )* ]
        }

        /// One step's recorded values in [`RECORDED_SIGNALS`] order.
        #[inline(always)]
        pub fn recorded_values(s: &StepRecord) -> [f64; RECORDED] {
            [ $( s.$rec, )* ]
        }

        impl Trace {
            /// The per-step columns in [`signals`] order.
            fn columns_mut(&mut self) -> [&mut Vec<f64>; SIGNALS] {
                [ $( &mut self.$rec, )* $( &mut self.$der, )* ]
            }

            /// The per-step columns in [`signals`] order.
            fn columns(&self) -> [&Vec<f64>; SIGNALS] {
                [ $( &self.$rec, )* $( &self.$der, )* ]
            }

            /// The recorded columns in [`RECORDED_SIGNALS`] order.
            pub fn recorded_columns(&self) -> [&Vec<f64>; RECORDED] {
                [ $( &self.$rec, )* ]
            }

            /// An empty trace with room for `n` samples.
            pub fn with_capacity(n: usize) -> Trace {
                Trace {
                    $( $rec: Vec::with_capacity(n), )*
                    $( $der: Vec::with_capacity(n), )*
                    motor_speed_rpm: Vec::new(),
                    motor_torque_nm: Vec::new(),
                }
            }
        }
    };
}

trace_signals! {
    recorded {
        time_s,
        target_speed_mps,
        speed_mps,
        distance_m,
        /// sin(α).
        grade,
        /// PI output in [-1, 1].
        controller_output,
        drive_force_n,
        /// Drive force x speed (negative while braking).
        wheel_power_w,
        engine_power_w,
        motor_power_w,
        /// Braking power taken by the generator.
        recuperation_power_w,
        /// Engine power used for charging.
        charging_power_w,
        aux_power_w,
        /// Battery power, Eq. 10 (positive = discharging).
        battery_power_w,
        fuel_rate_kg_per_s,
        /// State of charge, 0..1.
        soc,
        /// Cumulative battery energy, J.
        battery_energy_j,
        /// Cumulative fuel chemical energy, J.
        fuel_energy_j,
    }
    derived {
        /// Battery plus fuel energy, J (derived; its own column so that a chart trace keeps its
        /// own extremes rather than a sum of two separately decimated columns).
        total_energy_j = |s| s.battery_energy_j + s.fuel_energy_j,
        /// Target minus actual speed, m/s (derived, kept for the same reason).
        speed_error_mps = |s| s.target_speed_mps - s.speed_mps,
    }
}

/// Receives every step of a model's loop; [`NoRecord`] makes an untraced loop free of any
/// recording cost (both models are generic over it).
pub trait Recorder<S> {
    fn record(&mut self, step: &S);
}

/// A recorder that keeps nothing.
pub struct NoRecord;

impl<S> Recorder<S> for NoRecord {
    #[inline(always)]
    fn record(&mut self, _step: &S) {}
}

/// Keeps every n-th of a sequence of steps (the trace's decimation, like FASTSim's
/// `save_interval`).
#[derive(Debug, Clone, Copy)]
pub struct Decimator {
    every: usize,
    count: usize,
}

impl Decimator {
    pub fn new(every: usize) -> Self {
        Decimator { every: every.max(1), count: 0 }
    }

    /// Room needed for `steps` steps.
    pub fn capacity(&self, steps: usize) -> usize {
        steps / self.every + 2
    }

    /// True for the steps to keep (the first, then every n-th).
    #[inline]
    pub fn keep(&mut self) -> bool {
        let keep = self.count % self.every == 0;
        self.count += 1;
        keep
    }
}

impl Trace {
    /// Appends one step's signals (the operating-point columns are the LTM's to fill).
    pub fn push(&mut self, s: &StepRecord) {
        for (column, value) in self.columns_mut().into_iter().zip(signals(s)) {
            column.push(value);
        }
    }

    /// Approximate heap size, bytes (for the scale benchmarks and tests).
    pub fn heap_bytes(&self) -> usize {
        let columns: usize = self.columns().iter().map(|c| c.capacity()).sum();
        (columns + self.motor_speed_rpm.capacity() + self.motor_torque_nm.capacity()) * std::mem::size_of::<f64>()
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}

/// Records a trace for charts while the run goes, in memory bounded by the bucket count.
///
/// The steps are cut into buckets of equal length (known up front from the drive's length).
/// For each bucket and each signal the recorder keeps the minimum and the maximum with their
/// step, and emits two samples per bucket: each signal's two extremes in the order they
/// occurred, at the bucket's first and last time (min/max, "M4"-style, aggregation). A line
/// through them covers exactly the band the full-resolution line covers within the bucket,
/// so a chart drawn from it shows every peak; positions are exact to one bucket (under a
/// pixel with [`CHART_BUCKETS`]). Drives short enough to fit are kept step by step.
///
/// The LTM's operating points (motor speed, torque) are kept as real pairs: the pair at each
/// bucket's lowest and highest torque, so the efficiency-map scatter shows only points the
/// motor actually ran at.
pub struct ChartRecorder {
    trace: Trace,
    bucket_steps: usize,
    in_bucket: usize,
    lo: [f64; SIGNALS],
    hi: [f64; SIGNALS],
    lo_at: [u32; SIGNALS],
    hi_at: [u32; SIGNALS],
    operating_points: bool,
    /// (rpm, torque) at the bucket's lowest and highest torque, and the step of each.
    pair_lo: (f64, f64, u32),
    pair_hi: (f64, f64, u32),
}

impl ChartRecorder {
    /// A recorder for a run of `steps` steps kept in `buckets` buckets; `operating_points`
    /// keeps the LTM's motor speed and torque columns too.
    pub fn new(steps: usize, buckets: usize, operating_points: bool) -> ChartRecorder {
        let buckets = buckets.max(1);
        // Two samples per bucket: buckets of two steps or fewer are no saving, keep every step.
        let bucket_steps = steps.div_ceil(buckets).max(1);
        let bucket_steps = if bucket_steps <= 2 { 1 } else { bucket_steps };
        let rows = if bucket_steps == 1 { steps } else { 2 * steps.div_ceil(bucket_steps) };
        let mut trace = Trace::with_capacity(rows);
        if operating_points {
            trace.motor_speed_rpm.reserve_exact(rows);
            trace.motor_torque_nm.reserve_exact(rows);
        }
        ChartRecorder {
            trace,
            bucket_steps,
            in_bucket: 0,
            lo: [0.0; SIGNALS],
            hi: [0.0; SIGNALS],
            lo_at: [0; SIGNALS],
            hi_at: [0; SIGNALS],
            operating_points,
            pair_lo: (0.0, 0.0, 0),
            pair_hi: (0.0, 0.0, 0),
        }
    }

    /// Steps per bucket (1 = every step kept).
    pub fn bucket_steps(&self) -> usize {
        self.bucket_steps
    }

    /// Records one step; `operating_point` is the LTM's (motor speed rpm, torque N m).
    #[inline]
    pub fn step(&mut self, s: &StepRecord, operating_point: Option<(f64, f64)>) {
        let values = signals(s);
        let k = self.in_bucket as u32;
        if self.in_bucket == 0 {
            self.lo = values;
            self.hi = values;
            self.lo_at = [0; SIGNALS];
            self.hi_at = [0; SIGNALS];
        } else {
            for i in 0..SIGNALS {
                let v = values[i];
                if v < self.lo[i] {
                    self.lo[i] = v;
                    self.lo_at[i] = k;
                }
                if v > self.hi[i] {
                    self.hi[i] = v;
                    self.hi_at[i] = k;
                }
            }
        }
        if let Some((rpm, torque)) = operating_point {
            if self.in_bucket == 0 || torque < self.pair_lo.1 {
                self.pair_lo = (rpm, torque, k);
            }
            if self.in_bucket == 0 || torque > self.pair_hi.1 {
                self.pair_hi = (rpm, torque, k);
            }
        }
        self.in_bucket += 1;
        if self.in_bucket == self.bucket_steps {
            self.flush();
        }
    }

    /// Emits the current bucket (one sample if it holds one step, else two).
    fn flush(&mut self) {
        if self.in_bucket == 0 {
            return;
        }
        let single = self.in_bucket == 1;
        let (lo, hi, lo_at, hi_at) = (self.lo, self.hi, self.lo_at, self.hi_at);
        for (i, column) in self.trace.columns_mut().into_iter().enumerate() {
            if single {
                column.push(lo[i]);
            } else if lo_at[i] <= hi_at[i] {
                column.push(lo[i]);
                column.push(hi[i]);
            } else {
                column.push(hi[i]);
                column.push(lo[i]);
            }
        }
        if self.operating_points {
            let (first, second) = if self.pair_lo.2 <= self.pair_hi.2 {
                (self.pair_lo, self.pair_hi)
            } else {
                (self.pair_hi, self.pair_lo)
            };
            self.trace.motor_speed_rpm.push(first.0);
            self.trace.motor_torque_nm.push(first.1);
            if !single {
                self.trace.motor_speed_rpm.push(second.0);
                self.trace.motor_torque_nm.push(second.1);
            }
        }
        self.in_bucket = 0;
    }

    /// The chart trace (the last, partial bucket included).
    pub fn finish(mut self) -> Trace {
        self.flush();
        self.trace
    }
}

impl Recorder<StepRecord> for ChartRecorder {
    #[inline]
    fn record(&mut self, step: &StepRecord) {
        self.step(step, None);
    }
}

/// The step count and the grade grid of simulating `cycle` at `dt_s`, checked before the
/// models allocate them.
pub fn check_cycle(cycle: &crate::cycle::Cycle, dt_s: f64) -> Result<()> {
    crate::limits::simulation_steps(cycle.duration_s(), dt_s, &cycle.source)?;
    if let Some(grade) = &cycle.grade {
        let end = grade.distance_m.last().copied().unwrap_or(0.0);
        crate::limits::check_grid(end, grade.lookup_step_m(avm::GRADE_STEP_M), &cycle.source)?;
    }
    Ok(())
}

#[cfg(test)]
mod chart_recorder_tests {
    use super::*;

    fn step(k: usize, power_w: f64) -> StepRecord {
        StepRecord { time_s: k as f64 * 0.1, speed_mps: 10.0, wheel_power_w: power_w, ..StepRecord::default() }
    }

    #[test]
    fn keeps_every_peak_in_bounded_memory() {
        let steps = 1_000_000;
        let mut rec = ChartRecorder::new(steps, 1000, false);
        let mut spikes = Vec::new();
        for k in 0..steps {
            // A single-step spike every 12,345 steps, and a slow wave.
            let spike = k % 12_345 == 7;
            let power = if spike { 90_000.0 + k as f64 * 1e-3 } else { 1000.0 * (k as f64 * 1e-4).sin() };
            if spike {
                spikes.push((k as f64 * 0.1, power));
            }
            rec.record(&step(k, power));
        }
        let trace = rec.finish();
        assert_eq!(trace.len(), 2000, "two samples per bucket");
        assert!(trace.heap_bytes() < 400_000, "{} bytes", trace.heap_bytes());
        // Every spike value is in the chart trace, within one bucket (1,000 steps) of its time.
        for (t, p) in spikes {
            let hit = (0..trace.len()).any(|i| trace.wheel_power_w[i] == p && (trace.time_s[i] - t).abs() <= 100.0);
            assert!(hit, "spike {p} W at {t} s lost");
        }
        // The band is exact: overall min and max equal the per-step ones.
        let max = trace.wheel_power_w.iter().copied().fold(f64::MIN, f64::max);
        assert!(max >= 90_000.0);
        let min = trace.wheel_power_w.iter().copied().fold(f64::MAX, f64::min);
        assert!((min + 1000.0).abs() < 1.0, "{min}");
        // Time stays ordered and spans the run.
        assert!(trace.time_s.windows(2).all(|w| w[1] >= w[0]));
        assert_eq!(trace.time_s[0], 0.0);
        assert!((trace.time_s[trace.len() - 1] - (steps - 1) as f64 * 0.1).abs() < 1e-6);
    }

    #[test]
    fn short_runs_are_kept_step_by_step() {
        let mut rec = ChartRecorder::new(1500, 1000, true);
        for k in 0..1500 {
            rec.step(&step(k, k as f64), Some((k as f64, -(k as f64))));
        }
        let trace = rec.finish();
        assert_eq!(trace.len(), 1500);
        assert_eq!(trace.motor_torque_nm.len(), 1500);
        assert_eq!(trace.wheel_power_w[1499], 1499.0);
        assert_eq!(trace.speed_error_mps[3], -10.0);
    }

    #[test]
    fn operating_points_are_real_pairs() {
        let steps = 10_000;
        let mut rec = ChartRecorder::new(steps, 100, true);
        for k in 0..steps {
            let torque = ((k * 37) % 101) as f64 - 50.0;
            rec.step(&step(k, 0.0), Some((2.0 * torque + 1000.0, torque)));
        }
        let trace = rec.finish();
        assert_eq!(trace.motor_speed_rpm.len(), trace.len());
        for (rpm, torque) in trace.motor_speed_rpm.iter().zip(&trace.motor_torque_nm) {
            assert_eq!(*rpm, 2.0 * torque + 1000.0, "a pair the motor never ran at");
        }
    }
}
