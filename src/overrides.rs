//! The run flags of every command that runs the model, as one value: which scenario (preset or
//! file) and what changes on top of it and on the vehicle. The main job, `simulate`, `compare`
//! and `profile` parse their flags into one [`RunOverrides`] and apply it the same way, so a
//! flag means the same on every command and the page can say which were given.

use serde::Serialize;

use crate::error::{Error, Result};
use crate::scenario::{Grid, Scenario};
use crate::vehicle::Vehicle;

/// Scenario choice and the parameter overrides of the command line. `None` leaves the preset's
/// or the vehicle file's value.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RunOverrides {
    /// Scenario preset (test-cycle, real-drive) or TOML file; `None`: the drive layer's rule.
    pub scenario: Option<String>,
    /// Initial state of charge, % (thesis Table 1).
    pub soc0_pct: Option<f64>,
    /// Small auxiliary consumers, W (Table 2).
    pub aux_w: Option<f64>,
    /// Air conditioning, W (Table 2).
    pub ac_w: Option<f64>,
    /// Other big consumers, W (Table 2).
    pub big_w: Option<f64>,
    /// Grid mix name (japan, austria, a country code).
    pub grid: Option<String>,
    /// Grid CO2 factor, kg CO2-eq per kWh (wins over `grid`).
    pub grid_kg_per_kwh: Option<f64>,
    /// Electric-path efficiency η_ep (Eq. 6), fraction.
    pub eta_ep: Option<f64>,
    /// Specific fuel consumption b_e (Eq. 10), g/kWh.
    pub be_g_per_kwh: Option<f64>,
    /// Battery's maximum charging (recuperation) power, kW (Table 5).
    pub rec_max_kw: Option<f64>,
    /// Vehicle mass, kg (Table 3).
    pub mass_kg: Option<f64>,
    /// PI driver gains (Eq. 1).
    pub p_gain: Option<f64>,
    pub i_gain: Option<f64>,
    /// Wall-to-battery efficiency for the CO2 of data grids (scenario `charging_efficiency`).
    pub charging_efficiency: Option<f64>,
    /// Price of a kWh drawn from the grid and of a litre of fuel (any currency), for the
    /// report's cost ranking; not a model input.
    pub price_kwh: Option<f64>,
    pub price_l: Option<f64>,
}

impl RunOverrides {
    /// The scenario preset or file named by `scenario`, if any.
    pub fn base_scenario(&self) -> Result<Option<Scenario>> {
        self.scenario.as_deref().map(Scenario::resolve).transpose()
    }

    /// The grid chosen by `--grid` / `--grid-kg-per-kwh`, if any.
    pub fn grid(&self) -> Result<Option<Grid>> {
        crate::scenario::grid_from_flags(self.grid.as_deref(), self.grid_kg_per_kwh)
    }

    /// Applies the scenario flags (loads, SoC0, grid, driver gains) to `scenario` and checks it.
    pub fn apply_to_scenario(&self, scenario: &mut Scenario) -> Result<()> {
        set_if_given(&mut scenario.small_consumers_w, self.aux_w);
        set_if_given(&mut scenario.air_conditioning_w, self.ac_w);
        set_if_given(&mut scenario.big_consumers_w, self.big_w);
        set_if_given(&mut scenario.initial_soc_pct, self.soc0_pct);
        set_if_given(&mut scenario.driver.p, self.p_gain);
        set_if_given(&mut scenario.driver.i, self.i_gain);
        set_if_given(&mut scenario.charging_efficiency, self.charging_efficiency);
        if let Some(grid) = self.grid()? {
            scenario.grid = grid;
        }
        scenario.validate("command line")
    }

    /// Applies the vehicle flags (η_ep, b_e, charging power, mass) to `vehicle` and checks it.
    pub fn apply_to_vehicle(&self, vehicle: &mut Vehicle) -> Result<()> {
        set_if_given(&mut vehicle.electric_path_efficiency, self.eta_ep);
        set_if_given(&mut vehicle.specific_fuel_consumption_g_per_kwh, self.be_g_per_kwh);
        set_if_given(&mut vehicle.max_recuperation_power_kw, self.rec_max_kw);
        set_if_given(&mut vehicle.mass_kg, self.mass_kg);
        vehicle.validate("command line")
    }

    /// Whether a grid flag was given (it then wins over the drive's country).
    pub fn sets_grid(&self) -> bool {
        self.grid.is_some() || self.grid_kg_per_kwh.is_some()
    }

    /// The flags as given, for the page and `run.json` (`--soc0 50`, `--aux-w 300`); empty when
    /// none was given.
    pub fn flags(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut text = |flag: &str, value: Option<String>| {
            if let Some(v) = value {
                out.push(format!("{flag} {v}"));
            }
        };
        text("--scenario", self.scenario.clone());
        text("--grid", self.grid.clone());
        for (flag, value) in self.numeric_flags() {
            text(flag, value.map(crate::error::number_text));
        }
        out
    }

    /// The numeric flags with their values, in the order the page lists them.
    fn numeric_flags(&self) -> [(&'static str, Option<f64>); 14] {
        [
            ("--soc0", self.soc0_pct),
            ("--aux-w", self.aux_w),
            ("--ac-w", self.ac_w),
            ("--big-w", self.big_w),
            ("--grid-kg-per-kwh", self.grid_kg_per_kwh),
            ("--eta-ep", self.eta_ep),
            ("--be", self.be_g_per_kwh),
            ("--rec-max-kw", self.rec_max_kw),
            ("--mass-kg", self.mass_kg),
            ("--p-gain", self.p_gain),
            ("--i-gain", self.i_gain),
            ("--charging-efficiency", self.charging_efficiency),
            ("--price-kwh", self.price_kwh),
            ("--price-l", self.price_l),
        ]
    }

    /// Refuses a flag value that is not a finite number, naming the flag (the scenario and
    /// vehicle checks then bound the ranges).
    pub fn check_finite(&self) -> Result<()> {
        for (flag, value) in self.numeric_flags() {
            if let Some(v) = value
                && !v.is_finite()
            {
                return Err(Error::input(flag, crate::error::number_text(v), "a finite number"));
            }
        }
        for (flag, value) in [("--price-kwh", self.price_kwh), ("--price-l", self.price_l)] {
            if let Some(v) = value
                && !(0.0..=1e6).contains(&v)
            {
                return Err(Error::input(flag, crate::error::number_text(v), "a price from 0 to 1e6 per unit"));
            }
        }
        Ok(())
    }
}

/// Writes a given flag's value into the parameter it overrides.
fn set_if_given(slot: &mut f64, value: Option<f64>) {
    if let Some(v) = value {
        *slot = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_apply_to_scenario_and_vehicle_and_are_listed() {
        let overrides =
            RunOverrides { soc0_pct: Some(50.0), aux_w: Some(300.0), mass_kg: Some(2000.0), ..Default::default() };
        let mut scenario = Scenario::real_drive();
        overrides.apply_to_scenario(&mut scenario).unwrap();
        assert_eq!((scenario.initial_soc_pct, scenario.small_consumers_w), (50.0, 300.0));
        let mut vehicle = Vehicle::resolve("x5-40e").unwrap();
        overrides.apply_to_vehicle(&mut vehicle).unwrap();
        assert_eq!(vehicle.mass_kg, 2000.0);
        assert_eq!(overrides.flags(), vec!["--soc0 50", "--aux-w 300", "--mass-kg 2000"]);
        assert!(RunOverrides::default().flags().is_empty());
        let bad = RunOverrides { soc0_pct: Some(f64::NAN), ..Default::default() };
        assert!(bad.check_finite().unwrap_err().to_string().contains("--soc0"));
    }
}
