//! Scenario settings: auxiliary loads, grid mix, initial SoC, driver gains and the power-split
//! strategy parameters the thesis describes in words but does not quantify.
//!
//! Two presets follow thesis section 4.1.2 and thesis-tables.md: `test-cycle` (small consumers
//! 350 W, big consumers off, no automatic switch to hybrid) for standardised cycles, and
//! `real-drive` (750 W small consumers plus 1000 W air conditioning, automatic switch to hybrid
//! below 10 % SoC) for routes and measured drives.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, toml_error};
use crate::input_file::read_input_text;

/// Electricity generation mix for the CO2 of battery energy: the thesis's named factors
/// (Table 1, on battery energy), a country of the grid-factor table ([`crate::grid_factors`],
/// Ember data, on the energy drawn from the grid), or a factor of the user's
/// (`--grid-kg-per-kwh`, on grid energy). Serialised as its `--grid` text (`japan`, `de`, `0.35`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Grid {
    /// 0.506 kg CO2-eq/kWh (Table 1, thesis basis).
    Japan,
    /// 0.219 kg CO2-eq/kWh (Table 1, thesis basis).
    Austria,
    /// A row of the country table: only [`Grid::country`] (and so the parser) makes one, from
    /// a code the table has, so a grid's factor is never unknown.
    Country(CountryGrid),
    /// A user's factor, in g CO2-eq per MWh (an integer, so grids stay comparable and hashable).
    Custom { g_per_mwh: u32 },
}

/// A row of the grid-factor table, as a grid. The field is private: an unknown code is refused
/// where it is parsed (exit 2 naming it and the known codes), never carried as a missing factor.
#[derive(Debug, Clone, Copy)]
pub struct CountryGrid(&'static crate::grid_factors::GridFactor);

impl CountryGrid {
    /// The table's lower-case ISO code.
    pub fn code(self) -> &'static str {
        self.0.code
    }
}

impl PartialEq for CountryGrid {
    fn eq(&self, other: &Self) -> bool {
        self.0.code == other.0.code
    }
}

impl Eq for CountryGrid {}

impl std::hash::Hash for CountryGrid {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.code.hash(state);
    }
}

impl PartialOrd for CountryGrid {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for CountryGrid {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.code.cmp(other.0.code)
    }
}

impl Grid {
    pub const ALL: [Grid; 2] = [Grid::Japan, Grid::Austria];

    /// A user's factor in kg CO2-eq per kWh (0 to 2 kg/kWh).
    pub fn custom(kg_per_kwh: f64) -> Result<Grid> {
        if !(kg_per_kwh.is_finite() && (0.0..=2.0).contains(&kg_per_kwh)) {
            return Err(Error::input(
                "--grid-kg-per-kwh",
                kg_per_kwh.to_string(),
                "a grid factor from 0 to 2 kg CO2-eq per kWh",
            ));
        }
        Ok(Grid::Custom { g_per_mwh: (kg_per_kwh * 1e6).round() as u32 })
    }

    /// The grid of a country code or name, when the table has it (Ember's row; the thesis's
    /// factors are the named grids `japan` and `austria`).
    pub fn country(code: &str) -> Option<Grid> {
        crate::grid_factors::by_code(code).map(|row| Grid::Country(CountryGrid(row)))
    }

    /// The factor with its source and year.
    pub fn factor(self) -> crate::grid_factors::GridFactor {
        use crate::grid_factors::{GridFactor, THESIS_AUSTRIA, THESIS_JAPAN};
        match self {
            Grid::Japan => THESIS_JAPAN,
            Grid::Austria => THESIS_AUSTRIA,
            Grid::Country(row) => *row.0,
            Grid::Custom { g_per_mwh } => GridFactor {
                code: "custom",
                country: "given",
                kg_per_kwh: g_per_mwh as f64 * 1e-6,
                year: 0,
                source: "--grid-kg-per-kwh",
                per_grid_kwh: true,
            },
        }
    }

    /// CO2 of electrical energy, kg CO2-eq per kWh (thesis Table 1; the country table; the
    /// user's figure).
    pub fn co2_kg_per_kwh(self) -> f64 {
        self.factor().kg_per_kwh
    }

    /// Whether the factor applies to the energy drawn from the grid (charging losses count):
    /// true for the data rows and a user's factor, false for the thesis's (battery energy).
    pub fn per_grid_kwh(self) -> bool {
        self.factor().per_grid_kwh
    }

    pub fn as_str(self) -> &'static str {
        self.factor().code
    }

    /// Words for the page: the mix, its factor and where the factor comes from.
    pub fn describe(self) -> String {
        let f = self.factor();
        match self {
            Grid::Custom { .. } => format!("{:.3} kg CO2-eq/kWh (given with --grid-kg-per-kwh)", f.kg_per_kwh),
            Grid::Japan | Grid::Austria => format!("{}: {:.3} kg CO2-eq/kWh ({})", f.country, f.kg_per_kwh, f.source),
            _ => format!(
                "{} ({}): {:.3} kg CO2-eq/kWh ({}{})",
                f.country,
                f.code.to_uppercase(),
                f.kg_per_kwh,
                f.source,
                if f.year > 0 { format!(", {}", f.year) } else { String::new() }
            ),
        }
    }
}

impl fmt::Display for Grid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Grid::Custom { .. } => write!(f, "{}", self.co2_kg_per_kwh()),
            _ => f.write_str(self.as_str()),
        }
    }
}

impl Serialize for Grid {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Grid {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Grid, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for Grid {
    type Err = Error;
    fn from_str(text: &str) -> Result<Self> {
        let lower = text.trim().to_ascii_lowercase();
        match lower.as_str() {
            "japan" | "thesis-japan" => return Ok(Grid::Japan),
            "austria" | "thesis-austria" => return Ok(Grid::Austria),
            _ => {}
        }
        if let Some(grid) = Grid::country(&lower) {
            return Ok(grid);
        }
        if let Ok(kg) = lower.trim_end_matches("kg/kwh").trim().parse::<f64>() {
            return Grid::custom(kg);
        }
        Err(Error::input(
            "--grid",
            text,
            format!(
                "a factor in kg/kWh or one of the grids (`routes2report grids` lists them with their factors): {}",
                crate::grid_factors::valid_codes()
            ),
        ))
    }
}

/// The grid of the flags: `--grid-kg-per-kwh` wins over `--grid`; `None` when neither is given.
pub fn grid_from_flags(grid: Option<&str>, kg_per_kwh: Option<f64>) -> Result<Option<Grid>> {
    match (kg_per_kwh, grid) {
        (Some(kg), _) => Grid::custom(kg).map(Some),
        (None, Some(text)) => text.parse().map(Some),
        (None, None) => Ok(None),
    }
}

/// Rule for the speed above which the engine takes over in hybrid and plug-in mode
/// (thesis section 3.2.4). The thesis says the threshold "depends on the SoC": "if the battery
/// is lower than the initial SoC, the velocity threshold is lowered", "if the SoC exceeds the
/// initial SoC ... this threshold is lifted" (hybrid), and for plug-in it "is minimum at
/// 10 m/s" with a controller that lifts it "if the SoC raises above the initial SoC but doesn't
/// lower it". Our reading: a proportional rule
/// `v_th = base + gain * (SoC - SoC_ref)`, clamped to `[min, max]`, where plug-in mode uses only
/// the positive part of the SoC deviation and a minimum of `plugin_min_speed_mps`, and SoC_ref
/// is the initial SoC ([`ThresholdReference::Initial`], the thesis's reading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HybridStrategy {
    /// Threshold at SoC = SoC_ref in hybrid mode, m/s.
    pub hybrid_base_speed_mps: f64,
    /// Lowest threshold in hybrid mode, m/s.
    pub hybrid_min_speed_mps: f64,
    /// Plug-in mode's minimum (and base) threshold, m/s (thesis section 3.2.4: 10 m/s).
    pub plugin_min_speed_mps: f64,
    /// Highest threshold in either mode, m/s.
    pub max_speed_mps: f64,
    /// Threshold change per percentage point of SoC below the reference (hybrid mode: "lowered,
    /// to save electrical energy"), m/s per %. Default 1: the hybrid's base threshold (10 m/s) over the 10 points between a full battery and the 90 %
    /// charging ceiling (section 3.2.4, Section 5.4.3), the band the thesis keeps free for
    /// recuperation and in which only the threshold manages the SoC (the engine may not charge
    /// there): from SoC0 = 100 % the threshold reaches 0 (the engine takes every traction
    /// demand) where the engine's charging takes over, and the SoC is free to drift within the
    /// band (the thesis's real-world drive lost about 2 points, section 5.1). The drift is
    /// reported through the SoC-corrected fuel, not held by a stiffer controller
    /// (ARCHITECTURE.md, issue 30; `examples/hybrid_cells.rs`, `examples/hybrid_gain.rs`).
    pub gain_mps_per_pct: f64,
    /// Threshold change per percentage point of SoC above the reference (both modes: "lifted
    /// to save fuel", the plug-in's controller "like in the hybrid mode"), m/s per %. Default
    /// 20: the smallest gain of {0.5, 1, 2, 3, 5, 10, 20} with which hybrid mode ends every
    /// judged drive within ±3 points of its start from SoC0 30-90 % (the drift there is the
    /// engine's charging, upwards; `examples/hybrid_gain.rs`, ARCHITECTURE.md). It never acts
    /// from SoC0 = 100 %.
    #[serde(default = "default_lift_gain_mps_per_pct")]
    pub lift_gain_mps_per_pct: f64,
    /// Charging ceiling: the engine does not charge the battery above this SoC, % (thesis
    /// Section 5.4.3: 90 %, to keep capacity free for recuperation). Recuperation is not
    /// affected, and the threshold does not refer to it (addendum to section 5.1).
    #[serde(default = "default_charge_ceiling_soc_pct")]
    pub charge_ceiling_soc_pct: f64,
    /// The SoC the threshold is referred to (section 3.2.4). Default: the initial SoC, as the
    /// thesis says; `held` is the earlier reading min(SoC0, ceiling).
    #[serde(default)]
    pub threshold_reference: ThresholdReference,
    /// The engine charges (minimum-power rule of section 3.2.4) only while the SoC is below the
    /// SoC the mode holds (start SoC, at most the ceiling), not all the way up to the ceiling.
    /// Not the thesis's reading (default `false`): section 3.2.4 lets the SoC rise "due to too
    /// much recharging from the ICE" and answers it with the lifted threshold, and section
    /// 5.4.3 stops the engine's charging only at the ceiling. `true` is the earlier reading of
    /// "keep a constant SoC" (charging above the held SoC only to spend it again costs
    /// 1/η_ep² per joule in the AVM).
    #[serde(default)]
    pub charge_only_below_hold: bool,
}

/// What the hybrid and plug-in threshold's SoC deviation is measured from (section 3.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThresholdReference {
    /// The initial SoC (section 3.2.4: "lower than the initial SoC", "exceeds the initial
    /// SoC"); with SoC0 = 100 % the plug-in threshold stays at 10 m/s while the SoC falls.
    #[default]
    Initial,
    /// min(SoC0, charging ceiling): lifts the threshold by gain x 10 points from SoC0 = 100 %
    /// (not the thesis's reading, kept to show its effect; ARCHITECTURE.md).
    Held,
}

fn default_charge_ceiling_soc_pct() -> f64 {
    90.0
}

fn default_lift_gain_mps_per_pct() -> f64 {
    20.0
}

impl Default for HybridStrategy {
    fn default() -> Self {
        HybridStrategy {
            hybrid_base_speed_mps: 10.0,
            hybrid_min_speed_mps: 0.0,
            plugin_min_speed_mps: 10.0,
            max_speed_mps: 40.0,
            gain_mps_per_pct: 1.0,
            lift_gain_mps_per_pct: default_lift_gain_mps_per_pct(),
            charge_ceiling_soc_pct: default_charge_ceiling_soc_pct(),
            threshold_reference: ThresholdReference::Initial,
            charge_only_below_hold: false,
        }
    }
}

impl HybridStrategy {
    /// The SoC the threshold refers to, fraction, for an initial SoC (fraction).
    pub fn threshold_soc(&self, initial_soc: f64) -> f64 {
        match self.threshold_reference {
            ThresholdReference::Initial => initial_soc,
            ThresholdReference::Held => initial_soc.min(self.charge_ceiling_soc_pct / 100.0),
        }
    }

    /// The SoC up to which the engine charges, fraction: the ceiling, or with
    /// `charge_only_below_hold` the held SoC min(SoC0, ceiling).
    pub fn charge_to_soc(&self, initial_soc: f64) -> f64 {
        let ceiling = self.charge_ceiling_soc_pct / 100.0;
        if self.charge_only_below_hold { initial_soc.min(ceiling) } else { ceiling }
    }

    /// Velocity threshold of section 3.2.4, m/s, for the SoC's deviation from the reference
    /// in percentage points: hybrid lowered below and lifted above it, plug-in lifted only and
    /// never below `plugin_min_speed_mps`.
    #[inline]
    pub fn threshold_mps(&self, plugin: bool, deviation_pct: f64) -> f64 {
        if plugin {
            (self.plugin_min_speed_mps + self.lift_gain_mps_per_pct * deviation_pct.max(0.0)).min(self.max_speed_mps)
        } else {
            let gain = if deviation_pct > 0.0 { self.lift_gain_mps_per_pct } else { self.gain_mps_per_pct };
            (self.hybrid_base_speed_mps + gain * deviation_pct).clamp(self.hybrid_min_speed_mps, self.max_speed_mps)
        }
    }
}

/// PI driver gains (thesis Eq. 1). Error in m/s, output a share of the maximum drive force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverGains {
    /// Proportional gain P, 1 per m/s.
    pub p: f64,
    /// Integral gain I, 1 per m (thesis Table 22 varies P in {1, 1.5}, I in {0, 0.097334, 1}).
    pub i: f64,
    /// Stop integrating while the output is saturated and the error pushes further into it.
    /// The thesis's Simulink block is silent on anti-windup; on by default.
    pub anti_windup: bool,
}

impl Default for DriverGains {
    fn default() -> Self {
        DriverGains { p: 1.0, i: 0.097334, anti_windup: true }
    }
}

/// Everything about a run that is neither vehicle nor drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Preset name this scenario started from (for reports).
    #[serde(default)]
    pub name: String,
    /// Small consumers (light, radio, power steering, brake assistant), W (Table 2: 750 W on
    /// real drives, 350 W on test cycles).
    pub small_consumers_w: f64,
    /// Air conditioning, W (Table 2: 4 stages from 0 to 3000 W).
    pub air_conditioning_w: f64,
    /// Other big consumers (seat heating, defroster), W (Table 2: 4 stages from 0 to 1500 W).
    pub big_consumers_w: f64,
    /// Grid mix for the "selected" CO2 figure; both are always reported.
    pub grid: Grid,
    /// Initial state of charge, % of net capacity.
    pub initial_soc_pct: f64,
    /// Switch to hybrid mode automatically when the SoC falls below this (real drives only),
    /// % (thesis section 3.2.4: 10 %). `None` switches the rule off.
    pub auto_hybrid_below_soc_pct: Option<f64>,
    /// PI driver gains.
    pub driver: DriverGains,
    /// Hybrid and plug-in threshold rule.
    pub hybrid: HybridStrategy,
    /// Air density, kg/m³ (Table 4).
    pub air_density_kg_per_m3: f64,
    /// Whether the engine idles (burns ṁ_0) at standstill in ICE mode. The thesis says ICE mode
    /// has no start/stop function, so it does by default.
    pub ice_idles_at_standstill: bool,
    /// Whether the battery base load P_Bat,0 is drawn in ICE mode (battery unused). Off by
    /// default: in ICE mode "the EM doesn't use any energy".
    pub battery_base_load_in_ice_mode: bool,
    /// Whether the look-up-table model draws the auxiliary loads and the battery base load from
    /// the battery (as DC loads). Off by default: the thesis's LTM has none (section 3.3), which
    /// is one reason it reads lower than the AVM; on makes the comparison like for like.
    #[serde(default)]
    pub ltm_aux_loads: bool,
    /// Charger and battery efficiency from the wall to the battery's DC energy (fraction): the
    /// CO2 of a data grid counts the energy drawn from the grid, battery kWh / this. 0.86 is
    /// FASTSim's wall-to-battery default; the thesis's factors apply to battery energy as in
    /// the thesis.
    #[serde(default = "default_charging_efficiency")]
    pub charging_efficiency: f64,
    /// Preview of the look-up-table model's feed-forward, s: the feed-forward's acceleration
    /// term takes the target's mean slope over this window ahead, m λ (v(t + w) − v(t)) / w,
    /// instead of the slope of one step. One step (0.1 s) is the plain derivative, which
    /// turns a measured trace's 10 Hz speed noise into alternating drive and brake torque
    /// (10 Hz Argonne JC08: 4 % more energy than its 1 Hz block means); a dynamometer driver
    /// follows the trace a second ahead within a ±2 km/h band, not its noise (ARCHITECTURE.md,
    /// `examples/ltm_jitter.rs`). Section 3.3 names the feed-forward but not its filter.
    #[serde(default = "default_ltm_feed_forward_window_s")]
    pub ltm_feed_forward_window_s: f64,
}

/// FASTSim's charger-plus-battery efficiency, wall to battery.
pub const DEFAULT_CHARGING_EFFICIENCY: f64 = 0.86;

fn default_charging_efficiency() -> f64 {
    DEFAULT_CHARGING_EFFICIENCY
}

/// The LTM feed-forward's preview window, s (see [`Scenario::ltm_feed_forward_window_s`]).
pub const LTM_FEED_FORWARD_WINDOW_S: f64 = 1.0;

fn default_ltm_feed_forward_window_s() -> f64 {
    LTM_FEED_FORWARD_WINDOW_S
}

/// The auxiliary loads at their top stages (thesis Table 2): small consumers, air conditioning,
/// other big consumers, W. The speed study's and the steady-state curves' "full auxiliary power".
pub const FULL_AUX_LOADS_W: (f64, f64, f64) = (750.0, 3000.0, 1500.0);
/// The sum of [`FULL_AUX_LOADS_W`], W.
pub const FULL_AUX_W: f64 = FULL_AUX_LOADS_W.0 + FULL_AUX_LOADS_W.1 + FULL_AUX_LOADS_W.2;

impl Scenario {
    /// Standardised test cycle conditions (Table 2, thesis-tables.md).
    pub fn test_cycle() -> Scenario {
        Scenario {
            name: "test-cycle".into(),
            small_consumers_w: 350.0,
            air_conditioning_w: 0.0,
            big_consumers_w: 0.0,
            grid: Grid::Japan,
            initial_soc_pct: 100.0,
            auto_hybrid_below_soc_pct: None,
            driver: DriverGains::default(),
            hybrid: HybridStrategy::default(),
            air_density_kg_per_m3: crate::units::AIR_DENSITY_KG_PER_M3,
            ice_idles_at_standstill: true,
            battery_base_load_in_ice_mode: false,
            ltm_aux_loads: false,
            charging_efficiency: DEFAULT_CHARGING_EFFICIENCY,
            ltm_feed_forward_window_s: LTM_FEED_FORWARD_WINDOW_S,
        }
    }

    /// Real-drive conditions: 750 W small consumers plus 1000 W air conditioning, automatic
    /// switch to hybrid below 10 % SoC (thesis-tables.md).
    pub fn real_drive() -> Scenario {
        Scenario {
            name: "real-drive".into(),
            small_consumers_w: 750.0,
            air_conditioning_w: 1000.0,
            auto_hybrid_below_soc_pct: Some(10.0),
            ..Scenario::test_cycle()
        }
    }

    /// Resolves a scenario argument: a preset name or a TOML file.
    pub fn resolve(arg: &str) -> Result<Scenario> {
        match arg {
            "test-cycle" => Ok(Scenario::test_cycle()),
            "real-drive" => Ok(Scenario::real_drive()),
            _ => {
                let path = Path::new(arg);
                if path.exists() || path.extension().is_some_and(|ext| ext == "toml") {
                    Scenario::from_file(path)
                } else {
                    Err(Error::input("--scenario", arg, "one of: test-cycle, real-drive, or a .toml file"))
                }
            }
        }
    }

    /// Reads and validates a scenario TOML file.
    pub fn from_file(path: &Path) -> Result<Scenario> {
        let text = read_input_text(path)?;
        let source = path.display().to_string();
        let scenario: Scenario = toml::from_str(&text).map_err(|err| toml_error(&source, &text, &err))?;
        scenario.validate(&source)?;
        Ok(scenario)
    }

    pub fn to_toml(&self) -> String {
        // Plain data always serialises.
        toml::to_string(self).expect("scenario serialises to TOML")
    }

    /// Total auxiliary power, W.
    pub fn aux_total_w(&self) -> f64 {
        self.small_consumers_w + self.air_conditioning_w + self.big_consumers_w
    }

    /// Range checks; errors name the field.
    pub fn validate(&self, source: &str) -> Result<()> {
        if !(self.charging_efficiency.is_finite() && self.charging_efficiency > 0.3 && self.charging_efficiency <= 1.0)
        {
            return Err(Error::input(
                source,
                "charging_efficiency",
                format!("charging_efficiency = {}: expected a fraction above 0.3 up to 1", self.charging_efficiency),
            ));
        }
        for (field, value, max) in [
            ("small_consumers_w", self.small_consumers_w, 10_000.0),
            ("air_conditioning_w", self.air_conditioning_w, 10_000.0),
            ("big_consumers_w", self.big_consumers_w, 10_000.0),
        ] {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                return Err(Error::input(source, field, format!("{field} = {value}: expected 0 to {max} W")));
            }
        }
        if !(self.initial_soc_pct.is_finite() && (0.0..=100.0).contains(&self.initial_soc_pct)) {
            return Err(Error::input(
                source,
                "initial_soc_pct",
                format!("initial_soc_pct = {}: expected 0 to 100", self.initial_soc_pct),
            ));
        }
        if let Some(pct) = self.auto_hybrid_below_soc_pct
            && !(pct.is_finite() && (0.0..=100.0).contains(&pct))
        {
            return Err(Error::input(
                source,
                "auto_hybrid_below_soc_pct",
                format!("auto_hybrid_below_soc_pct = {pct}: expected 0 to 100"),
            ));
        }
        crate::limits::DRIVER_P_GAIN.check(self.driver.p, source, "driver.p (--p-gain)")?;
        crate::limits::DRIVER_I_GAIN.check(self.driver.i, source, "driver.i (--i-gain)")?;
        if !(self.air_density_kg_per_m3.is_finite() && self.air_density_kg_per_m3 > 0.0) {
            return Err(Error::input(source, "air_density_kg_per_m3", "expected a number > 0"));
        }
        if !(self.ltm_feed_forward_window_s.is_finite() && (0.0..=10.0).contains(&self.ltm_feed_forward_window_s)) {
            return Err(Error::input(
                source,
                "ltm_feed_forward_window_s",
                format!("ltm_feed_forward_window_s = {}: expected 0 to 10 s", self.ltm_feed_forward_window_s),
            ));
        }
        let h = &self.hybrid;
        if !(h.hybrid_min_speed_mps <= h.hybrid_base_speed_mps
            && h.plugin_min_speed_mps <= h.max_speed_mps
            && h.hybrid_base_speed_mps <= h.max_speed_mps
            && h.gain_mps_per_pct.is_finite()
            && h.gain_mps_per_pct >= 0.0
            && h.lift_gain_mps_per_pct.is_finite()
            && h.lift_gain_mps_per_pct >= 0.0
            && (0.0..=100.0).contains(&h.charge_ceiling_soc_pct))
        {
            return Err(Error::input(
                source,
                "hybrid",
                "expected hybrid_min_speed_mps <= hybrid_base_speed_mps <= max_speed_mps, plugin_min_speed_mps <= max_speed_mps, gain_mps_per_pct and lift_gain_mps_per_pct >= 0 and charge_ceiling_soc_pct 0 to 100",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_follow_table_2() {
        assert_eq!(Scenario::test_cycle().aux_total_w(), 350.0);
        assert_eq!(Scenario::real_drive().aux_total_w(), 1750.0);
        assert_eq!(Scenario::real_drive().auto_hybrid_below_soc_pct, Some(10.0));
        assert_eq!(Scenario::test_cycle().auto_hybrid_below_soc_pct, None);
    }

    #[test]
    fn toml_round_trip_and_validation() {
        let scenario = Scenario::real_drive();
        let again: Scenario = toml::from_str(&scenario.to_toml()).unwrap();
        assert_eq!(scenario, again);
        let mut bad = scenario;
        bad.initial_soc_pct = 120.0;
        assert!(bad.validate("x").unwrap_err().to_string().contains("initial_soc_pct"));
    }

    #[test]
    fn grid_factors_from_table_1() {
        assert_eq!(Grid::Japan.co2_kg_per_kwh(), 0.506);
        assert_eq!(Grid::Austria.co2_kg_per_kwh(), 0.219);
        assert!("mars".parse::<Grid>().is_err());
    }
}
