//! Vehicles as data: every parameter of the thesis's Tables 2-6 as a named field with its unit.
//!
//! The same struct is the TOML file format (`vehicles show NAME` prints it, `--vehicle FILE.toml`
//! reads it back) and the model input; models convert to SI once in their `prepare` step.
//! Built-ins are embedded TOML files in `src/vehicles/`, so the shipped data and the user's
//! editable copy can never drift apart.

pub mod drivetrain;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, read_input_text};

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
    /// Maximum recuperation (battery charging) power P_rec,max, kW (Tables 5-6).
    pub max_recuperation_power_kw: f64,
    /// Largest power the engine may charge the battery with through the EM, kW (minimum-power
    /// rule, section 3.2.4). The thesis gives the battery's maximum charging power (Table 5:
    /// 20 kW) for recuperation; it is kept as a field of its own so that the recuperation
    /// study (section 5.4.7) and `--rec-max-kw` vary recuperation only. Absent: the same as
    /// `max_recuperation_power_kw`.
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
    /// Coast-down road load; when given it replaces c_d, A and f_r in the resistance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road_load: Option<RoadLoad>,
    /// Drivetrain data for the look-up-table model (`--model ltm`); the AVM ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ltm: Option<drivetrain::Drivetrain>,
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
            format!("a built-in vehicle ({}) or a .toml file", Self::built_in_names().join(", ")),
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
        let vehicle: Vehicle = toml::from_str(text).map_err(|err| toml_error(source, text, &err))?;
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
        if !(self.electric_path_efficiency > 0.0 && self.electric_path_efficiency <= 1.0) {
            return Err(Error::input(
                source,
                "electric_path_efficiency",
                format!("electric_path_efficiency = {}: expected a fraction in (0, 1]", self.electric_path_efficiency),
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
        if let Some(road_load) = &self.road_load {
            for (field, value) in [
                ("road_load.f0_n", road_load.f0_n),
                ("road_load.f1_n_per_mps", road_load.f1_n_per_mps),
                ("road_load.f2_n_per_mps2", road_load.f2_n_per_mps2),
            ] {
                if !value.is_finite() {
                    return Err(Error::input(source, field, format!("{field} = {value}: expected a finite number")));
                }
            }
        }
        Ok(())
    }
}

/// Turns a TOML/serde error into a one-line input error with the line number.
pub fn toml_error(source: &str, text: &str, err: &toml::de::Error) -> Error {
    let location = match err.span() {
        Some(span) => format!("line {}", text[..span.start.min(text.len())].matches('\n').count() + 1),
        None => String::new(),
    };
    let message = err.message().replace('\n', " ");
    Error::input(source, location, message.trim().to_string())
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
    fn unknown_name_lists_valid_ones() {
        let err = Vehicle::resolve("tesla").unwrap_err().to_string();
        assert!(err.contains("x5-40e") && err.contains("leaf-ze0"), "{err}");
    }
}
