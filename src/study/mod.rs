//! Parameter studies: the thesis's Tables 12-23 and Figs. 3-4 and 17-29 as data run by one
//! engine.
//!
//! A study is a [`StudyDef`]: tables whose every cell is a [`RunSpec`] (vehicle, mode, drive and
//! the parameter changes against the base run), a cell format ([`Part`]s), optional percentage
//! rows and an average column, and figures that read the tables. [`run_studies`] collects the
//! runs of any number of studies, removes duplicates, resolves every drive once through one
//! [`DriveSource`], runs everything in parallel (rayon, no per-step traces) and hands back
//! [`StudyOutcome`]s that [`render`] turns into tables, CSV and HTML pages.
//!
//! Run conditions follow thesis-tables.md: the base scenario comes from the drive kind
//! (standardised cycle: 350 W small consumers, no automatic switch to hybrid; real and synthetic
//! drives: 750 W + 1000 W air conditioning, switch to hybrid below 10 % SoC), the grid from the
//! drive ([`DriveId::grid`]), the initial SoC is 100 %.
//!
//! Synthetic drives: without a seed, SDP1-4 are the presets p1-p4 as the thesis defines them
//! (stops at fixed spacing). A seed switches to random stops (the route stage's
//! `stops = "random"`). Monte Carlo: with `samples > 1` every cell on a synthetic drive runs
//! once per seed (`seed, seed + 1, ...`, default first seed 1) and reports the median and the
//! 5th and 95th percentile ([`Spread`](crate::stats::Spread)).

pub mod defs;
pub mod figures;
pub mod render;

use crate::stats::Spread;
use std::collections::HashMap;
use std::sync::Arc;

use rayon::prelude::*;

use crate::cycle::{Cycle, DriveKind};
use crate::error::{Error, Result};
use crate::model::NoRecord;
use crate::model::avm::{self, Prepared, PreparedDrive};
use crate::model::{Mode, ModelKind, RunResult, SimOptions, Trace, ltm};
use crate::scenario::{Grid, Scenario};
use crate::units::kmh_to_mps;
use crate::vehicle::Vehicle;

/// The drives the thesis's studies use (section 4.3), plus constant-speed drives for the
/// consumption-over-speed curves (Figs. 3, 4, 23).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DriveId {
    /// JC08 (Table 7): `--cycle`, a `jc08.csv` on the cycle search path, or the ANL dyno trace.
    Jc08,
    /// NEDC (Table 8), built in.
    Nedc,
    /// The real-world drive (the thesis's Vienna drive, "RWD" in its tables): `--measured FILE`.
    RealWorldDrive,
    /// Synthetic Nagoya drive with speed profile 1..4 (Tables 9-10).
    Sdp(u8),
    /// Constant speed, km/h (steady state; the speed study).
    ConstantKmh(u32),
}

impl DriveId {
    /// Label as the thesis's tables write it.
    pub fn label(self) -> String {
        match self {
            DriveId::Jc08 => "JC08".into(),
            DriveId::Nedc => "NEDC".into(),
            DriveId::RealWorldDrive => "RWD".into(),
            DriveId::Sdp(p) => format!("SDP{p}"),
            DriveId::ConstantKmh(v) => format!("{v} km/h constant"),
        }
    }

    /// Grid mix of the drive (thesis-tables.md): Japanese for JC08 and the Nagoya drive,
    /// Austrian for NEDC and the (Vienna) real-world drive.
    pub fn grid(self) -> Grid {
        match self {
            DriveId::Jc08 | DriveId::Sdp(_) | DriveId::ConstantKmh(_) => Grid::Japan,
            DriveId::Nedc | DriveId::RealWorldDrive => Grid::Austria,
        }
    }

    /// Synthetic drives are the ones random stops (Monte Carlo seeds) apply to.
    pub fn is_synthetic(self) -> bool {
        matches!(self, DriveId::Sdp(_))
    }
}

/// The study vehicles (thesis section 4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleId {
    X5,
    Leaf,
}

impl VehicleId {
    pub fn built_in_name(self) -> &'static str {
        match self {
            VehicleId::X5 => "x5-40e",
            VehicleId::Leaf => "leaf-ze0",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            VehicleId::X5 => "BMW X5 40e",
            VehicleId::Leaf => "Nissan Leaf",
        }
    }
}

/// One parameter change against the base run (vehicle field or scenario field).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    MassKg(f64),
    /// η_ep as a fraction (Eq. 10).
    ElectricPathEfficiency(f64),
    /// b_e,spec, g/kWh (Eq. 9).
    SfcGPerKwh(f64),
    /// P_rec,max, kW.
    MaxRecuperationKw(f64),
    SmallConsumersW(f64),
    AirConditioningW(f64),
    BigConsumersW(f64),
    InitialSocPct(f64),
    /// PI driver gains (Eq. 1).
    DriverP(f64),
    DriverI(f64),
    /// LTM only: draw the auxiliary loads and the battery base load (the thesis's LTM has none).
    LtmAuxLoads(bool),
}

impl Change {
    fn apply(self, vehicle: &mut Vehicle, scenario: &mut Scenario) {
        match self {
            Change::MassKg(v) => vehicle.mass_kg = v,
            Change::ElectricPathEfficiency(v) => vehicle.electric_path_efficiency = v,
            Change::SfcGPerKwh(v) => vehicle.specific_fuel_consumption_g_per_kwh = v,
            Change::MaxRecuperationKw(v) => vehicle.max_recuperation_power_kw = v,
            Change::SmallConsumersW(v) => scenario.small_consumers_w = v,
            Change::AirConditioningW(v) => scenario.air_conditioning_w = v,
            Change::BigConsumersW(v) => scenario.big_consumers_w = v,
            Change::InitialSocPct(v) => scenario.initial_soc_pct = v,
            Change::DriverP(v) => scenario.driver.p = v,
            Change::DriverI(v) => scenario.driver.i = v,
            Change::LtmAuxLoads(on) => scenario.ltm_aux_loads = on,
        }
    }
}

/// How one cell's run differs from the base: vehicle, mode, drive, flat road, changes.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// AVM (all studies) or LTM (the EV comparison).
    pub model: ModelKind,
    pub vehicle: VehicleId,
    pub mode: Mode,
    pub drive: DriveId,
    /// Drop the drive's height profile (Table 21's flat road).
    pub flat: bool,
    pub changes: Vec<Change>,
}

impl RunSpec {
    pub fn new(vehicle: VehicleId, mode: Mode, drive: DriveId) -> RunSpec {
        RunSpec { model: ModelKind::Avm, vehicle, mode, drive, flat: false, changes: Vec::new() }
    }

    /// The same run with the look-up-table model.
    pub fn ltm(mut self) -> RunSpec {
        self.model = ModelKind::Ltm;
        self
    }

    /// The same run with one more change.
    pub fn with(mut self, change: Change) -> RunSpec {
        self.changes.push(change);
        self
    }

    /// The same run on a flat road.
    pub fn flat(mut self) -> RunSpec {
        self.flat = true;
        self
    }

    /// The vehicle and scenario of this run for a drive of `kind` (conditions of
    /// thesis-tables.md, then the changes).
    pub fn build(&self, base: &Vehicle, kind: DriveKind) -> Result<(Vehicle, Scenario)> {
        let mut vehicle = base.clone();
        let mut scenario = if kind.is_real_drive() { Scenario::real_drive() } else { Scenario::test_cycle() };
        scenario.grid = self.drive.grid();
        scenario.initial_soc_pct = 100.0;
        for change in &self.changes {
            change.apply(&mut vehicle, &mut scenario);
        }
        vehicle.validate("study")?;
        scenario.validate("study")?;
        Ok((vehicle, scenario))
    }
}

/// What a cell shows of its run(s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Metric {
    /// Energy consumption rate, kWh/100 km (battery + fuel energy over distance).
    EcRate,
    /// CO2 with the drive's grid (kg/100 km or kg per drive, [`StudyOptions::co2_per_drive`]).
    Co2,
    /// CO2 with a given grid.
    Co2At(Grid),
    /// CO2 in the thesis's convention (fuel litres x 3.908) with the drive's grid.
    Co2Thesis,
    /// CO2 in the thesis's convention with a given grid.
    Co2ThesisAt(Grid),
    /// Relative control error (Eq. 11), %.
    ControlErrorPct,
    /// Drive efficiency (Figs. 22, 24), %.
    DriveEfficiencyPct,
    /// Average speed, km/h.
    AvgSpeedKmh,
    /// Mean power drawn from the sources (time-related consumption), kW.
    SourcePowerKw,
}

impl Metric {
    /// Name and unit for column headers and axes.
    pub fn label(self, options: &StudyOptions) -> String {
        let co2_unit = if options.co2_per_drive { "kg" } else { "kg/100 km" };
        match self {
            Metric::EcRate => "EC rate, kWh/100 km".into(),
            Metric::Co2 => format!("CO2, {co2_unit}"),
            Metric::Co2At(grid) => format!("CO2 ({grid} mix), {co2_unit}"),
            Metric::Co2Thesis => format!("CO2 in the thesis's convention, {co2_unit}"),
            Metric::Co2ThesisAt(grid) => format!("CO2 ({grid} mix, thesis's convention), {co2_unit}"),
            Metric::ControlErrorPct => "relative control error, %".into(),
            Metric::DriveEfficiencyPct => "drive efficiency, %".into(),
            Metric::AvgSpeedKmh => "average speed, km/h".into(),
            Metric::SourcePowerKw => "mean source power, kW".into(),
        }
    }

    /// The metric's value for one run.
    pub fn value(self, run: &RunOut, options: &StudyOptions) -> f64 {
        let r = &run.result;
        let co2 = |kg: f64| {
            if options.co2_per_drive {
                kg
            } else if r.distance_km > 0.0 {
                kg / r.distance_km * 100.0
            } else {
                f64::NAN
            }
        };
        match self {
            Metric::EcRate => r.kwh_per_100km,
            Metric::Co2 => co2(r.co2_kg.for_grid(run.grid)),
            Metric::Co2At(grid) => co2(r.co2_kg.for_grid(grid)),
            Metric::Co2Thesis => co2(run.thesis_co2_kg(run.grid)),
            Metric::Co2ThesisAt(grid) => co2(run.thesis_co2_kg(grid)),
            Metric::ControlErrorPct => r.relative_control_error * 100.0,
            Metric::DriveEfficiencyPct => run.drive_efficiency() * 100.0,
            Metric::AvgSpeedKmh => {
                if r.duration_s > 0.0 {
                    r.distance_km / r.duration_s * 3600.0
                } else {
                    0.0
                }
            }
            Metric::SourcePowerKw => {
                if r.duration_s > 0.0 {
                    r.energy_kwh / r.duration_s * 3600.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// One piece of a cell's text; parts are joined with " / " ("EC rate / CO2").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// The metric with this many decimals.
    Value(Metric, usize),
    /// Percentage change of the metric against the cell (row, col) of the same table.
    ChangeVs { metric: Metric, row: usize, col: usize },
    /// The metric in parentheses after the other parts (consecutive ones share them): the
    /// thesis's CO2 convention beside the correct figure.
    Paren(Metric, usize),
}

/// A row or column heading; `value` is the numeric parameter for figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub value: f64,
}

impl Axis {
    pub fn new(label: impl Into<String>, value: f64) -> Axis {
        Axis { label: label.into(), value }
    }
}

/// A percentage row: (row - base) / base for every value part, column by column.
#[derive(Debug, Clone, PartialEq)]
pub struct PctRow {
    pub label: String,
    pub base: usize,
    pub row: usize,
}

/// A table: rows x columns of runs plus the cell format.
#[derive(Debug, Clone, PartialEq)]
pub struct TableDef {
    /// File-safe identifier (`table15-hybrid`).
    pub id: String,
    pub title: String,
    /// Heading of the row-label column.
    pub corner: String,
    pub rows: Vec<Axis>,
    pub cols: Vec<Axis>,
    /// `cells[row][col]`.
    pub cells: Vec<Vec<RunSpec>>,
    pub format: Vec<Part>,
    pub pct_rows: Vec<PctRow>,
    /// Append the thesis's "average" column (mean over the available drives).
    pub average_column: bool,
    /// False for grids that only feed a figure (the 25 x 25 efficiency maps).
    pub shown: bool,
    pub note: Option<String>,
}

impl TableDef {
    /// A table with the cells from `cell(row, col)`.
    pub fn grid(
        id: impl Into<String>,
        title: impl Into<String>,
        corner: impl Into<String>,
        rows: Vec<Axis>,
        cols: Vec<Axis>,
        format: Vec<Part>,
        cell: impl Fn(usize, usize) -> RunSpec,
    ) -> TableDef {
        let cells = (0..rows.len()).map(|r| (0..cols.len()).map(|c| cell(r, c)).collect()).collect();
        TableDef {
            id: id.into(),
            title: title.into(),
            corner: corner.into(),
            rows,
            cols,
            cells,
            format,
            pct_rows: Vec::new(),
            average_column: false,
            shown: true,
            note: None,
        }
    }

    pub fn with_pct_row(mut self, label: impl Into<String>, base: usize, row: usize) -> TableDef {
        self.pct_rows.push(PctRow { label: label.into(), base, row });
        self
    }

    pub fn with_average(mut self) -> TableDef {
        self.average_column = true;
        self
    }

    pub fn hidden(mut self) -> TableDef {
        self.shown = false;
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> TableDef {
        self.note = Some(note.into());
        self
    }
}

/// A figure drawn from a table's results.
#[derive(Debug, Clone, PartialEq)]
pub enum FigureDef {
    /// Colour map of the % change of `metric` against the cell `reference` (rows = y, cols = x).
    ColourMap {
        table: usize,
        metric: Metric,
        reference: (usize, usize),
        title: String,
        x_label: String,
        y_label: String,
    },
    /// One line per row over the numeric column values; `saving`: plot the % saving against
    /// the first column instead of the metric.
    Lines { table: usize, metric: Metric, title: String, x_label: String, saving: bool },
    /// One line per column over the numeric row values.
    LinesOverRows { table: usize, metric: Metric, title: String, x_label: String },
    /// Saving of every row against `reference_row` in %, bars grouped by column.
    SavingBars { table: usize, metrics: Vec<Metric>, reference_row: usize, title: String },
    /// Points (x metric, y metric), one series per column, joined in order of x.
    Scatter { table: usize, x: Metric, y: Metric, title: String },
    /// Per-step signals of a few cells' runs over a time window (one traced AVM run per cell;
    /// the sweep runs keep no traces). Series: every cell x every signal.
    Traces {
        /// `(table, row, col)` of each cell.
        cells: Vec<(usize, usize, usize)>,
        signals: Vec<TraceSignal>,
        /// Time window, s.
        window_s: (f64, f64),
        title: String,
        y_label: String,
    },
}

/// A per-step signal for [`FigureDef::Traces`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceSignal {
    TargetSpeedKmh,
    SpeedKmh,
    /// Target minus actual speed, km/h (the PI driver's input, Eq. 1).
    SpeedErrorKmh,
    /// PI output in [-1, 1] (Eq. 1).
    ControllerOutput,
    /// Drive force x speed, kW (negative while braking).
    WheelPowerKw,
    /// Braking power the generator takes, as a negative kW value (capped by the limit).
    RecuperationKw,
}

impl TraceSignal {
    pub fn label(self) -> &'static str {
        match self {
            TraceSignal::TargetSpeedKmh => "target speed",
            TraceSignal::SpeedKmh => "actual speed",
            TraceSignal::SpeedErrorKmh => "speed error",
            TraceSignal::ControllerOutput => "controller output",
            TraceSignal::WheelPowerKw => "driving power",
            TraceSignal::RecuperationKw => "recuperated power",
        }
    }

    /// The signal at step `k` of a trace.
    pub fn at(self, trace: &Trace, k: usize) -> f64 {
        match self {
            TraceSignal::TargetSpeedKmh => trace.target_speed_mps[k] * 3.6,
            TraceSignal::SpeedKmh => trace.speed_mps[k] * 3.6,
            TraceSignal::SpeedErrorKmh => (trace.target_speed_mps[k] - trace.speed_mps[k]) * 3.6,
            TraceSignal::ControllerOutput => trace.controller_output[k],
            TraceSignal::WheelPowerKw => trace.wheel_power_w[k] / 1e3,
            TraceSignal::RecuperationKw => -trace.recuperation_power_w[k] / 1e3,
        }
    }
}

/// A study: what it compares, its conditions, its tables and figures.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyDef {
    /// CLI name (`efficiency`).
    pub name: &'static str,
    pub title: String,
    /// Which thesis tables and figures it reproduces.
    pub thesis: String,
    /// Run conditions in words (the engine adds the drives and their conditions).
    pub conditions: Vec<String>,
    pub tables: Vec<TableDef>,
    pub figures: Vec<FigureDef>,
}

/// Engine options shared by all studies of one invocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyOptions {
    /// Runs per synthetic-drive cell (Monte Carlo over random stops); 1 = the drive as given.
    pub samples: usize,
    /// Seed for random stops (`None` with one sample: the thesis's fixed stops); with
    /// `samples > 1` the seeds are `seed .. seed + samples` (first seed 1 by default).
    pub seed: Option<u64>,
    /// Report CO2 per drive (kg) instead of per 100 km. The thesis writes "kg" next to an EC
    /// rate in kWh/100 km; we read it as a rate by default (comparable across drives).
    pub co2_per_drive: bool,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions { samples: 1, seed: None, co2_per_drive: false }
    }
}

impl StudyOptions {
    /// The seeds a drive is run with.
    pub fn seeds_for(&self, drive: DriveId) -> Vec<Option<u64>> {
        if drive.is_synthetic() && self.samples > 1 {
            let first = self.seed.unwrap_or(1);
            (0..self.samples as u64).map(|k| Some(first.wrapping_add(k))).collect()
        } else if drive.is_synthetic() {
            vec![self.seed]
        } else {
            vec![None]
        }
    }
}

/// A drive, or why it is not there.
#[derive(Debug, Clone)]
pub enum Availability {
    Available(Cycle),
    /// Not available, with the reason shown in the table.
    Missing(String),
}

/// Where drives come from: the one resolver the engine asks (command line: `commands::study::CliDrives`).
pub trait DriveSource: Sync {
    /// Resolves a drive for a seed (`None` = the drive as defined, no random stops). Bad user
    /// input (a malformed `--measured` file) is an error; a drive that is simply not there is
    /// [`Availability::Missing`].
    fn resolve(&self, drive: DriveId, seed: Option<u64>) -> Result<Availability>;
}

/// Duration of the constant-speed drives, s.
pub const CONSTANT_SPEED_DURATION_S: f64 = 300.0;

/// A constant-speed drive (starts at speed, so it measures the steady state).
pub fn constant_speed_cycle(speed_kmh: u32) -> Result<Cycle> {
    let n = CONSTANT_SPEED_DURATION_S as usize + 1;
    let time_s = (0..n).map(|k| k as f64).collect();
    let speed = vec![kmh_to_mps(speed_kmh as f64); n];
    Cycle::new(format!("constant-{speed_kmh}kmh"), "built-in constant speed", DriveKind::StandardCycle, time_s, speed)
}

mod run;
pub use run::{Cell, CellRef, DriveInfo, Points, RunOut, StudyOutcome, run_studies};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_only_multiply_synthetic_drives() {
        let options = StudyOptions { samples: 3, seed: Some(7), ..StudyOptions::default() };
        assert_eq!(options.seeds_for(DriveId::Sdp(1)), vec![Some(7), Some(8), Some(9)]);
        assert_eq!(options.seeds_for(DriveId::Nedc), vec![None]);
        let single = StudyOptions::default();
        assert_eq!(single.seeds_for(DriveId::Sdp(2)), vec![None]);
    }

    #[test]
    fn thesis_convention_applies_the_kg_factor_to_litres() {
        let vehicle = Vehicle::resolve("x5-40e").unwrap();
        let (result, _) =
            avm::simulate(&vehicle, &Scenario::test_cycle(), Mode::Ice, &Cycle::nedc(), &SimOptions::default())
                .unwrap();
        let run = RunOut { result: result.clone(), seed: None, grid: Grid::Austria, fuel_co2_kg_per_kg: 3.908 };
        let ratio = run.thesis_co2_kg(Grid::Austria) / result.co2_kg.austria;
        // ICE mode: no battery energy, so the ratio is 1 / density (0.74 kg/l): about 35 % high.
        assert!((ratio - 1.0 / 0.74).abs() < 1e-9, "{ratio}");
        assert!(run.drive_efficiency() > 0.0 && run.drive_efficiency() < 0.5);
        // CO2 per 100 km by default, per drive with the option.
        let per_100km = Metric::Co2.value(&run, &StudyOptions::default());
        let per_drive = Metric::Co2.value(&run, &StudyOptions { co2_per_drive: true, ..StudyOptions::default() });
        assert!((per_drive - result.co2_kg.austria).abs() < 1e-12);
        assert!((per_100km - per_drive / result.distance_km * 100.0).abs() < 1e-9);
    }
}
