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

/// Simulation time step used by the thesis, s (section 3.1).
pub const DEFAULT_STEP_S: f64 = 0.1;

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
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions { dt_s: DEFAULT_STEP_S, keep_trace: false, trace_every: 1 }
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
        }
    }

    /// CO2 on `grid`: battery kWh x the grid's factor + fuel kg x the fuel's factor.
    pub fn for_grid(&self, grid: Grid) -> f64 {
        match grid {
            Grid::Japan => self.japan,
            Grid::Austria => self.austria,
            other => self.battery_kwh * other.co2_kg_per_kwh() + self.fuel_co2_kg,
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
    pub l_per_100km: f64,
    pub km_per_kwh: f64,
    pub co2_kg: Co2Kg,
    /// Grid mix of the scenario, and CO2 with it.
    pub grid: Grid,
    pub co2_selected_kg: f64,
    /// CO2 on the scenario's grid per distance, g CO2-eq/km.
    pub co2_g_per_km: f64,
    pub soc_start_pct: f64,
    pub soc_end_pct: f64,
    /// Thesis Eq. 11: ∫|v_target - v| dt / ∫|v_target| dt.
    pub relative_control_error: f64,
    /// False when the battery ran empty and the drive was cut short.
    pub completed: bool,
    /// Time at which the automatic switch to hybrid happened, if it did.
    pub switched_to_hybrid_at_s: Option<f64>,
    pub energy: EnergyBreakdown,
    /// LTM only: losses, map provenance and look-up statistics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ltm: Option<ltm::LtmDetails>,
}

impl RunResult {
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
        let co2_kg = Co2Kg::from_energy(battery_kwh, fuel_kg, vehicle.fuel_co2_kg_per_kg);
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
            l_per_100km: per_100km(fuel_l),
            km_per_kwh: if energy_kwh > 0.0 { distance_km / energy_kwh } else { f64::NAN },
            co2_selected_kg: co2_kg.for_grid(scenario.grid),
            co2_g_per_km: if distance_km > 0.0 {
                co2_kg.for_grid(scenario.grid) * 1000.0 / distance_km
            } else {
                f64::NAN
            },
            co2_kg,
            grid: scenario.grid,
            soc_start_pct: scenario.initial_soc_pct,
            soc_end_pct: scenario.initial_soc_pct,
            relative_control_error: 0.0,
            completed: true,
            switched_to_hybrid_at_s: None,
            energy: EnergyBreakdown::default(),
            ltm: None,
        }
    }
}

/// Per-step signals of a run, struct of arrays (SI units, names carry them).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Trace {
    pub time_s: Vec<f64>,
    pub target_speed_mps: Vec<f64>,
    pub speed_mps: Vec<f64>,
    pub distance_m: Vec<f64>,
    /// sin(α).
    pub grade: Vec<f64>,
    /// PI output in [-1, 1].
    pub controller_output: Vec<f64>,
    pub drive_force_n: Vec<f64>,
    /// Drive force x speed (negative while braking).
    pub wheel_power_w: Vec<f64>,
    pub engine_power_w: Vec<f64>,
    pub motor_power_w: Vec<f64>,
    /// Braking power taken by the generator.
    pub recuperation_power_w: Vec<f64>,
    /// Engine power used for charging.
    pub charging_power_w: Vec<f64>,
    pub aux_power_w: Vec<f64>,
    /// Battery power, Eq. 10 (positive = discharging).
    pub battery_power_w: Vec<f64>,
    pub fuel_rate_kg_per_s: Vec<f64>,
    /// State of charge, 0..1.
    pub soc: Vec<f64>,
    /// Cumulative battery energy, J.
    pub battery_energy_j: Vec<f64>,
    /// Cumulative fuel chemical energy, J.
    pub fuel_energy_j: Vec<f64>,
    /// LTM operating point: motor speed, rpm (empty for the AVM).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub motor_speed_rpm: Vec<f64>,
    /// LTM operating point: motor torque, N m, negative while generating (empty for the AVM).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub motor_torque_nm: Vec<f64>,
}

/// One step's signals, handed to the recorder.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepRecord {
    pub time_s: f64,
    pub target_speed_mps: f64,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub grade: f64,
    pub controller_output: f64,
    pub drive_force_n: f64,
    pub wheel_power_w: f64,
    pub engine_power_w: f64,
    pub motor_power_w: f64,
    pub recuperation_power_w: f64,
    pub charging_power_w: f64,
    pub aux_power_w: f64,
    pub battery_power_w: f64,
    pub fuel_rate_kg_per_s: f64,
    pub soc: f64,
    pub battery_energy_j: f64,
    pub fuel_energy_j: f64,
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
        self.time_s.push(s.time_s);
        self.target_speed_mps.push(s.target_speed_mps);
        self.speed_mps.push(s.speed_mps);
        self.distance_m.push(s.distance_m);
        self.grade.push(s.grade);
        self.controller_output.push(s.controller_output);
        self.drive_force_n.push(s.drive_force_n);
        self.wheel_power_w.push(s.wheel_power_w);
        self.engine_power_w.push(s.engine_power_w);
        self.motor_power_w.push(s.motor_power_w);
        self.recuperation_power_w.push(s.recuperation_power_w);
        self.charging_power_w.push(s.charging_power_w);
        self.aux_power_w.push(s.aux_power_w);
        self.battery_power_w.push(s.battery_power_w);
        self.fuel_rate_kg_per_s.push(s.fuel_rate_kg_per_s);
        self.soc.push(s.soc);
        self.battery_energy_j.push(s.battery_energy_j);
        self.fuel_energy_j.push(s.fuel_energy_j);
    }

    /// An empty trace with room for `n` samples.
    pub fn with_capacity(n: usize) -> Trace {
        let v = || Vec::with_capacity(n);
        Trace {
            time_s: v(),
            target_speed_mps: v(),
            speed_mps: v(),
            distance_m: v(),
            grade: v(),
            controller_output: v(),
            drive_force_n: v(),
            wheel_power_w: v(),
            engine_power_w: v(),
            motor_power_w: v(),
            recuperation_power_w: v(),
            charging_power_w: v(),
            aux_power_w: v(),
            battery_power_w: v(),
            fuel_rate_kg_per_s: v(),
            soc: v(),
            battery_energy_j: v(),
            fuel_energy_j: v(),
            motor_speed_rpm: Vec::new(),
            motor_torque_nm: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}
