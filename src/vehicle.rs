//! Vehicles as data: every parameter of the thesis's Tables 2-6 as a named field with its unit.
//!
//! The same struct is the TOML file format (`vehicles show NAME` prints it, `--vehicle FILE.toml`
//! reads it back) and the model input; models convert to SI once in their `prepare` step.
//! Built-ins are embedded TOML files in `src/vehicles/`, so the shipped data and the user's
//! editable copy can never drift apart.

pub mod drivetrain;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::input_file::read_input_text;

/// Optional coast-down road load `F = f0 + f1 v + f2 v²` (N, v in m/s), as EPA and Argonne
/// publish it. When present it replaces the drag and rolling terms of thesis Eqs. 6-7 (grade
/// and inertia stay as in Eqs. 4-5 and 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadLoad {
    /// Constant term, N.
    pub f0_n: f64,
    /// Linear term, N per m/s.
    pub f1_n_per_mps: f64,
    /// Quadratic term, N per (m/s)².
    pub f2_n_per_mps2: f64,
}

/// Coast-down data as EPA and the ANL D3 test summary sheets publish it: test weight in lb and
/// the dyno target coefficients `F = A + B v + C v²` with F in lbf and v in mph. Converted once
/// to SI with 1 lb = 0.45359237 kg, 1 lbf = 4.4482216152605 N, 1 mph = 0.44704 m/s (all exact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoastdownUs {
    pub test_weight_lb: f64,
    pub a_lbf: f64,
    pub b_lbf_per_mph: f64,
    pub c_lbf_per_mph2: f64,
}

/// kg per lb (exact).
pub const KG_PER_LB: f64 = 0.45359237;
/// N per lbf (exact: 1 lb x standard gravity 9.80665 m/s²).
pub const N_PER_LBF: f64 = 4.4482216152605;

impl CoastdownUs {
    /// Test mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.test_weight_lb * KG_PER_LB
    }

    /// The road load in SI: f0 = A, f1 = B / (m/s per mph), f2 = C / (m/s per mph)², in N.
    pub fn road_load(&self) -> RoadLoad {
        let mph = crate::units::MPS_PER_MPH;
        RoadLoad {
            f0_n: self.a_lbf * N_PER_LBF,
            f1_n_per_mps: self.b_lbf_per_mph * N_PER_LBF / mph,
            f2_n_per_mps2: self.c_lbf_per_mph2 * N_PER_LBF / (mph * mph),
        }
    }

    /// Checks the numbers; errors name the flag.
    pub fn validate(&self, source: &str) -> Result<()> {
        if !(self.test_weight_lb.is_finite() && self.test_weight_lb > 0.0) {
            return Err(Error::input(
                source,
                "--test-weight-lb",
                format!("{}: expected a weight > 0 lb", self.test_weight_lb),
            ));
        }
        for (flag, value) in [
            ("--a-lbf", self.a_lbf),
            ("--b-lbf-per-mph", self.b_lbf_per_mph),
            ("--c-lbf-per-mph2", self.c_lbf_per_mph2),
        ] {
            if !value.is_finite() {
                return Err(Error::input(source, flag, format!("{value}: expected a finite number")));
            }
        }
        // Plausibility bounds (src/limits.rs) on the converted values: 1e308 lb or a negative C
        // would give a vehicle whose runs are NaN or inf.
        crate::limits::VEHICLE_MASS_KG.check(self.mass_kg(), source, "--test-weight-lb (as kg)")?;
        let r = self.road_load();
        let flags = ["--a-lbf (as N)", "--b-lbf-per-mph (as N/(m/s))", "--c-lbf-per-mph2 (as N/(m/s)^2)"];
        crate::limits::check_road_load(r.f0_n, r.f1_n_per_mps, r.f2_n_per_mps2, flags, source)
    }

    /// The base vehicle with this test mass and road load, as TOML with the conversion stated.
    pub fn vehicle_toml(&self, base: &Vehicle, name: &str) -> Result<String> {
        let mut vehicle = base.clone();
        vehicle.name = name.to_string();
        vehicle.mass_kg = self.mass_kg();
        vehicle.road_load = Some(self.road_load());
        vehicle.description = format!(
            "{} with test weight {} lb and coast-down targets A {} lbf, B {} lbf/mph, C {} lbf/mph² (routes2report vehicles from-coastdown)",
            base.name, self.test_weight_lb, self.a_lbf, self.b_lbf_per_mph, self.c_lbf_per_mph2
        );
        vehicle.validate(name)?;
        let r = self.road_load();
        let header = format!(
            "# Written by `routes2report vehicles from-coastdown` from coast-down data in US units:\n\
             # test weight {w} lb x 0.45359237 kg/lb = {m:.1} kg (mass_kg)\n\
             # A {a} lbf x 4.4482216 N/lbf = {f0:.4} N (road_load.f0_n)\n\
             # B {b} lbf/mph x 4.4482216 / 0.44704 = {f1:.5} N/(m/s) (road_load.f1_n_per_mps)\n\
             # C {c} lbf/mph² x 4.4482216 / 0.44704² = {f2:.6} N/(m/s)² (road_load.f2_n_per_mps2)\n\
             # Every other parameter comes from {base}; check them for the car at hand.\n",
            w = self.test_weight_lb,
            m = self.mass_kg(),
            a = self.a_lbf,
            f0 = r.f0_n,
            b = self.b_lbf_per_mph,
            f1 = r.f1_n_per_mps,
            c = self.c_lbf_per_mph2,
            f2 = r.f2_n_per_mps2,
            base = base.name,
        );
        Ok(format!("{header}{}", vehicle.to_toml()))
    }
}

/// A vehicle for the AVM (and, with its drivetrain data, for the LTM).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Short name used on the command line (`x5-40e`).
    pub name: String,
    /// Human-readable description for reports.
    #[serde(default)]
    pub description: String,
    /// Driving mass m incl. driver and fuel, kg (Tables 5-6).
    pub mass_kg: f64,
    /// Approximated cross-sectional area A, m² (Tables 5-6, Eq. 6).
    pub frontal_area_m2: f64,
    /// Drag coefficient c_d, dimensionless (Tables 5-6, Eq. 6).
    pub drag_coefficient: f64,
    /// Rolling resistance coefficient f_r, dimensionless (Table 4: 9.25 kg/t = 0.00925, Eq. 7).
    pub rolling_resistance_coefficient: f64,
    /// Road/wheel maximum friction coefficient f_f (Table 4: 1.1, Eq. 2).
    pub friction_coefficient: f64,
    /// Inertia mass factor λ (Table 4: 1.0648, Eq. 4).
    pub inertia_factor: f64,
    /// System power P_max of the hybrid powertrain, kW (Table 5, Eq. 3).
    pub system_power_kw: f64,
    /// Electric motor power P_EM, kW (Tables 5-6; the Eq. 3 limit in electric mode).
    pub motor_power_kw: f64,
    /// Combustion engine power P_ICE, kW (Table 5); 0 for a battery electric vehicle.
    pub engine_power_kw: f64,
    /// Combustion engine minimum power P_min, kW (Table 5: max torque x 1000 rev/min).
    pub engine_min_power_kw: f64,
    /// Net battery capacity C_Bat, kWh (Tables 5-6).
    pub battery_capacity_kwh: f64,
    /// Maximum charging power of the battery P_rec,max, kW (Tables 5-6): limits recuperation
    /// and the engine's charging alike (section 3.2.4).
    pub max_recuperation_power_kw: f64,
    /// A separate limit for the engine's charging through the EM, kW (minimum-power rule,
    /// section 3.2.4). Not the thesis's reading: "the maximum charging power of the battery"
    /// (Table 5: 20 kW) is one limit for every flow into the battery, recuperation and engine
    /// charging alike (addendum to section 5.1), so the recuperation study's 0 kW (section
    /// 5.4.7) charges nothing. Absent (the default): the battery's `max_recuperation_power_kw`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_engine_charging_power_kw: Option<f64>,
    /// Efficiency of the whole electrical path η_ep (Table 3: 85 %), fraction.
    pub electric_path_efficiency: f64,
    /// Best-point specific fuel consumption b_e,spec, g/kWh (Table 3: 200 g/kWh, Eq. 9).
    pub specific_fuel_consumption_g_per_kwh: f64,
    /// Neutral-gear fuel consumption V̇_0, l/h (Table 3: 0.5 l/h, Eq. 9's ṁ_0).
    pub engine_idle_fuel_l_per_h: f64,
    /// Battery basic consumption P_Bat,0, W. Thesis ambiguity: section 4.1.3 says the load
    /// "was assumed to be 250 W", Table 3 lists 300 W. Built-ins use the text's 250 W (see
    /// ARCHITECTURE.md); set 300 here for the table's reading.
    pub battery_base_load_w: f64,
    /// Fuel density, kg/l (section 4.1.1: 0.74).
    pub fuel_density_kg_per_l: f64,
    /// Fuel energy density, kWh/l (section 4.1.1: 9.2).
    pub fuel_energy_density_kwh_per_l: f64,
    /// Well-to-wheel CO2 of the fuel, kg CO2-eq per kg (Table 1: 3.908).
    pub fuel_co2_kg_per_kg: f64,
    /// Recuperation efficiency η_r, fraction: battery energy per unit of braking power the
    /// generator takes. Absent: η_ep, as thesis Eq. 10 (one η for both directions). Written by
    /// `validate` calibrations (Grunditz, cited in thesis section 4.1.3: 80-88 %).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recuperation_efficiency: Option<f64>,
    /// Electrical loss growing with the square of the power (battery and inverter resistance,
    /// I²R = P²R/U²), W per kW² of traction or recuperation power. 0 (the thesis's Eq. 10) unless
    /// a `validate` calibration fitted it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub quadratic_loss_w_per_kw2: f64,
    /// Rise of the specific fuel consumption with the engine's power (Willans-line curvature:
    /// higher engine speeds and enrichment at high load), as a fraction of b_e at the rated
    /// power `engine_power_kw`: fuel = ṁ_0 + b_e (1 + k P/P_rated) P. 0 (the thesis's Eq. 9)
    /// unless `vehicles from-epa` wrote it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub fuel_consumption_rise_at_rated_power: f64,
    /// `ice` mode as the equivalent of a hybrid's charge-sustaining tests: the share of the
    /// wheel's braking energy that comes back as engine work (fuel saved = b_e x share x
    /// braking energy, counted while braking). 0 (the thesis's ice mode) unless `vehicles
    /// from-epa` fitted a hybrid or plug-in.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ice_mode_recuperation_share: f64,
    /// What the powertrain is (conventional, hybrid, plug-in, electric), when a file says so:
    /// the main job then runs only the modes it has (a conventional car only `ice`). Absent:
    /// every mode the engine allows, as for the thesis vehicles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub powertrain: Option<Powertrain>,
    /// Coast-down road load; when given it replaces c_d, A and f_r in the resistance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road_load: Option<RoadLoad>,
    /// Drivetrain data for the look-up-table model (`--model ltm`); the AVM ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ltm: Option<drivetrain::Drivetrain>,
}

/// The kind of powertrain a vehicle file declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Powertrain {
    /// Combustion engine only: `ice` mode.
    Conventional,
    /// Charge-sustaining hybrid: `ice` and `hybrid` modes.
    Hybrid,
    /// Plug-in hybrid: every mode.
    PlugIn,
    /// Battery electric: `electric` mode.
    Electric,
}

impl Powertrain {
    /// The name used in files and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Powertrain::Conventional => "conventional",
            Powertrain::Hybrid => "hybrid",
            Powertrain::PlugIn => "plug-in",
            Powertrain::Electric => "electric",
        }
    }
}

const BUILT_IN_TOML: &[(&str, &str)] = &[
    ("x5-40e", include_str!("vehicles/x5-40e.toml")),
    ("leaf-ze0", include_str!("vehicles/leaf-ze0.toml")),
    ("leaf-2013-d3", include_str!("vehicles/leaf-2013-d3.toml")),
];

impl Vehicle {
    /// Names of the built-in vehicles.
    pub fn built_in_names() -> Vec<&'static str> {
        BUILT_IN_TOML.iter().map(|(name, _)| *name).collect()
    }

    /// All built-in vehicles, parsed.
    pub fn built_ins() -> Vec<Vehicle> {
        BUILT_IN_TOML
            .iter()
            // The embedded files are checked by a unit test; a parse failure here is a build bug.
            .map(|(name, text)| Self::from_toml_str(text, name).expect("built-in vehicle TOML is valid"))
            .collect()
    }

    /// The TOML text of a built-in vehicle.
    pub fn built_in_toml(name: &str) -> Option<&'static str> {
        BUILT_IN_TOML.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
    }

    /// Resolves a `--vehicle` argument: a built-in name or a path to a TOML file.
    pub fn resolve(arg: &str) -> Result<Vehicle> {
        if let Some(text) = Self::built_in_toml(arg) {
            return Self::from_toml_str(text, arg);
        }
        let path = Path::new(arg);
        if path.extension().is_some_and(|ext| ext == "toml") || path.exists() {
            return Self::from_file(path);
        }
        Err(Error::input(
            "--vehicle",
            arg,
            format!(
                "{}a built-in vehicle ({}) or a .toml file",
                crate::suggest::did_you_mean(
                    path.file_name().and_then(|n| n.to_str()).unwrap_or(arg),
                    &Self::built_in_names()
                ),
                Self::built_in_names().join(", ")
            ),
        ))
    }

    /// Reads and validates a vehicle TOML file.
    pub fn from_file(path: &Path) -> Result<Vehicle> {
        let text = read_input_text(path)?;
        let mut vehicle = Self::from_toml_str(&text, &path.display().to_string())?;
        if let (Some(ltm), Some(folder)) = (&mut vehicle.ltm, path.parent()) {
            // Map paths in the file are relative to the file.
            ltm.maps.resolve_relative_to(folder);
        }
        Ok(vehicle)
    }

    /// Parses and validates vehicle TOML; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Vehicle> {
        let vehicle: Vehicle = toml::from_str(text).map_err(|err| crate::error::toml_error(source, text, &err))?;
        vehicle.validate(source)?;
        Ok(vehicle)
    }

    /// Prints the vehicle as TOML a user can edit and pass back with `--vehicle FILE.toml`.
    pub fn to_toml(&self) -> String {
        // Serialising plain data to TOML cannot fail.
        toml::to_string(self).expect("vehicle serialises to TOML")
    }

    /// True when the vehicle has a combustion engine (hybrid and ICE modes are possible).
    pub fn has_engine(&self) -> bool {
        self.engine_power_kw > 0.0
    }

    /// Checks ranges and cross-field consistency; errors name the field.
    pub fn validate(&self, source: &str) -> Result<()> {
        let positive = [
            ("mass_kg", self.mass_kg),
            ("frontal_area_m2", self.frontal_area_m2),
            ("drag_coefficient", self.drag_coefficient),
            ("friction_coefficient", self.friction_coefficient),
            ("system_power_kw", self.system_power_kw),
            ("motor_power_kw", self.motor_power_kw),
            ("battery_capacity_kwh", self.battery_capacity_kwh),
            ("specific_fuel_consumption_g_per_kwh", self.specific_fuel_consumption_g_per_kwh),
            ("fuel_density_kg_per_l", self.fuel_density_kg_per_l),
            ("fuel_energy_density_kwh_per_l", self.fuel_energy_density_kwh_per_l),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::input(source, field, format!("{field} = {value}: expected a number > 0")));
            }
        }
        let non_negative = [
            ("rolling_resistance_coefficient", self.rolling_resistance_coefficient),
            ("engine_power_kw", self.engine_power_kw),
            ("engine_min_power_kw", self.engine_min_power_kw),
            ("max_recuperation_power_kw", self.max_recuperation_power_kw),
            ("engine_idle_fuel_l_per_h", self.engine_idle_fuel_l_per_h),
            ("battery_base_load_w", self.battery_base_load_w),
            ("fuel_co2_kg_per_kg", self.fuel_co2_kg_per_kg),
            ("max_engine_charging_power_kw", self.max_engine_charging_power_kw.unwrap_or(0.0)),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::input(source, field, format!("{field} = {value}: expected a number >= 0")));
            }
        }
        if !(self.inertia_factor.is_finite() && self.inertia_factor >= 1.0) {
            return Err(Error::input(
                source,
                "inertia_factor",
                format!("inertia_factor = {}: expected a number >= 1", self.inertia_factor),
            ));
        }
        self.validate_efficiencies(source)?;
        let rise = self.fuel_consumption_rise_at_rated_power;
        if !(rise.is_finite() && rise >= 0.0) || (rise > 0.0 && self.engine_power_kw <= 0.0) {
            return Err(Error::input(
                source,
                "fuel_consumption_rise_at_rated_power",
                format!(
                    "fuel_consumption_rise_at_rated_power = {rise}: expected a number >= 0 (and an engine_power_kw > 0)"
                ),
            ));
        }
        let share = self.ice_mode_recuperation_share;
        if !(0.0..=1.0).contains(&share) {
            return Err(Error::input(
                source,
                "ice_mode_recuperation_share",
                format!("ice_mode_recuperation_share = {share}: expected a fraction in [0, 1]"),
            ));
        }
        if self.engine_min_power_kw > self.engine_power_kw {
            return Err(Error::input(
                source,
                "engine_min_power_kw",
                format!(
                    "engine_min_power_kw = {} exceeds engine_power_kw = {}: expected at most the engine power",
                    self.engine_min_power_kw, self.engine_power_kw
                ),
            ));
        }
        if let Some(ltm) = &self.ltm {
            ltm.validate(source)?;
        }
        crate::limits::VEHICLE_MASS_KG.check(self.mass_kg, source, "mass_kg")?;
        if let Some(r) = &self.road_load {
            let fields = ["road_load.f0_n", "road_load.f1_n_per_mps", "road_load.f2_n_per_mps2"];
            crate::limits::check_road_load(r.f0_n, r.f1_n_per_mps, r.f2_n_per_mps2, fields, source)?;
        }
        Ok(())
    }
}

impl Vehicle {
    /// The drivetrain efficiencies are fractions, the quadratic loss term is not negative.
    fn validate_efficiencies(&self, source: &str) -> Result<()> {
        if !(self.electric_path_efficiency > 0.0 && self.electric_path_efficiency <= 1.0) {
            return Err(Error::input(
                source,
                "electric_path_efficiency",
                format!("electric_path_efficiency = {}: expected a fraction in (0, 1]", self.electric_path_efficiency),
            ));
        }
        if let Some(eta) = self.recuperation_efficiency
            && !(eta > 0.0 && eta <= 1.0)
        {
            return Err(Error::input(
                source,
                "recuperation_efficiency",
                format!("recuperation_efficiency = {eta}: expected a fraction in (0, 1]"),
            ));
        }
        if !(self.quadratic_loss_w_per_kw2.is_finite() && self.quadratic_loss_w_per_kw2 >= 0.0) {
            return Err(Error::input(
                source,
                "quadratic_loss_w_per_kw2",
                format!("quadratic_loss_w_per_kw2 = {}: expected a number >= 0", self.quadratic_loss_w_per_kw2),
            ));
        }
        Ok(())
    }
}

fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_ins_parse_and_match_thesis_tables() {
        let vehicles = Vehicle::built_ins();
        assert_eq!(vehicles.len(), 3);
        let x5 = Vehicle::resolve("x5-40e").unwrap();
        assert_eq!(x5.mass_kg, 2377.0);
        assert_eq!(x5.system_power_kw, 253.0);
        assert!(x5.has_engine());
        let leaf = Vehicle::resolve("leaf-ze0").unwrap();
        assert_eq!(leaf.battery_capacity_kwh, 22.0);
        assert!(!leaf.has_engine());
    }

    #[test]
    fn toml_round_trip() {
        let x5 = Vehicle::resolve("x5-40e").unwrap();
        let again = Vehicle::from_toml_str(&x5.to_toml(), "round-trip").unwrap();
        assert_eq!(x5, again);
    }

    #[test]
    fn bad_field_is_named() {
        let text = Vehicle::built_in_toml("leaf-ze0").unwrap().replace("mass_kg = 1590.0", "mass_kg = -3.0");
        let err = Vehicle::from_toml_str(&text, "bad.toml").unwrap_err().to_string();
        assert!(err.contains("bad.toml") && err.contains("mass_kg"), "{err}");
        let text = Vehicle::built_in_toml("leaf-ze0").unwrap().replace("mass_kg", "mass_kilo");
        let err = Vehicle::from_toml_str(&text, "typo.toml").unwrap_err().to_string();
        assert!(err.contains("typo.toml") && err.contains("line"), "{err}");
    }

    #[test]
    fn coastdown_in_us_units_converts_to_the_d3_leaf() {
        // The 2013 Leaf's ANL D3 sheet: 3302 lb, A 31.91 lbf, B 0.11159 lbf/mph, C 0.017757 lbf/mph²;
        // the built-in leaf-2013-d3 holds the SI values transcribed beside them.
        let coast =
            CoastdownUs { test_weight_lb: 3302.0, a_lbf: 31.91, b_lbf_per_mph: 0.11159, c_lbf_per_mph2: 0.017757 };
        let d3 = Vehicle::resolve("leaf-2013-d3").unwrap();
        let r = coast.road_load();
        let want = d3.road_load.unwrap();
        assert!((coast.mass_kg() - d3.mass_kg).abs() < 0.05, "{}", coast.mass_kg());
        assert!((r.f0_n - want.f0_n).abs() < 0.005, "{r:?}");
        assert!((r.f1_n_per_mps - want.f1_n_per_mps).abs() < 5e-5, "{r:?}");
        assert!((r.f2_n_per_mps2 - want.f2_n_per_mps2).abs() < 5e-6, "{r:?}");
        let text = coast.vehicle_toml(&d3, "leaf-us").unwrap();
        let back = Vehicle::from_toml_str(&text, "generated").unwrap();
        assert_eq!(back.name, "leaf-us");
        assert_eq!(back.road_load, Some(r));
        assert!(text.contains("3302 lb"));
        let bad = CoastdownUs { test_weight_lb: -1.0, ..coast };
        assert!(bad.validate("x").unwrap_err().to_string().contains("--test-weight-lb"));
    }

    #[test]
    fn unknown_name_lists_valid_ones() {
        let err = Vehicle::resolve("tesla").unwrap_err().to_string();
        assert!(err.contains("x5-40e") && err.contains("leaf-ze0"), "{err}");
    }
}
