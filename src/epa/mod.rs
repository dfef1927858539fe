//! The US EPA Test Car List ("Data on Cars used for Testing Fuel Economy"): one row per
//! certification test of every US-certified car. `list.rs` reads it (columns by name, Latin-1
//! or UTF-8, every number checked); this module groups the rows into test vehicles (the
//! list's `Test Vehicle ID` and `Test Veh Configuration #`), finds them by text, and builds
//! the vehicle a test vehicle stands for (mass from the equivalent test weight, road load from
//! the target coefficients, engine power from the rated power, powertrain and fuel from the
//! data). The fuel model is fitted on the vehicle's own tests in `validate::epa` (it needs
//! the model, a layer above).

pub mod list;

use crate::error::{Error, Result};
use crate::vehicle::{CoastdownUs, Powertrain, Vehicle};

pub use list::{Procedure, TestFuel, TestRow, read_list};

/// kW per rated (mechanical) horsepower: 745.699872 W (exact from 550 ft lbf/s).
pub const KW_PER_HP: f64 = 0.745699872;

/// One test vehicle of the list with all of its tests.
#[derive(Debug, Clone)]
pub struct TestVehicle {
    pub id: String,
    pub config: String,
    pub rows: Vec<TestRow>,
}

/// A list read from a file: its test vehicles in file order.
#[derive(Debug, Clone)]
pub struct EpaList {
    pub source: String,
    pub vehicles: Vec<TestVehicle>,
}

impl EpaList {
    /// Groups rows by (vehicle id, configuration), keeping the order of first appearance.
    pub fn from_rows(source: &str, rows: Vec<TestRow>) -> EpaList {
        let mut index: std::collections::HashMap<(String, String), usize> = std::collections::HashMap::new();
        let mut vehicles: Vec<TestVehicle> = Vec::new();
        for row in rows {
            let key = (row.vehicle_id.clone(), row.config.clone());
            match index.get(&key) {
                Some(&i) => vehicles[i].rows.push(row),
                None => {
                    index.insert(key, vehicles.len());
                    vehicles.push(TestVehicle {
                        id: row.vehicle_id.clone(),
                        config: row.config.clone(),
                        rows: vec![row],
                    });
                }
            }
        }
        EpaList { source: source.to_string(), vehicles }
    }

    /// Reads and groups a list file.
    pub fn read(path: &std::path::Path) -> Result<EpaList> {
        let rows = read_list(path)?;
        Ok(EpaList::from_rows(&path.display().to_string(), rows))
    }

    /// The test vehicles with this id (every configuration, or the one asked for).
    pub fn find(&self, id: &str, config: Option<&str>) -> Result<&TestVehicle> {
        let matches: Vec<&TestVehicle> = self
            .vehicles
            .iter()
            .filter(|v| v.id.eq_ignore_ascii_case(id.trim()) && config.is_none_or(|c| v.config == c.trim()))
            .collect();
        match matches.as_slice() {
            [one] => Ok(one),
            [] => Err(Error::input(
                &self.source,
                "Test Vehicle ID",
                format!(
                    "{id}{}: expected the id of a test vehicle in the list (find one with `routes2report vehicles search TEXT --epa FILE`)",
                    config.map(|c| format!(" configuration {c}")).unwrap_or_default()
                ),
            )),
            many => Err(Error::input(
                &self.source,
                "Test Veh Configuration #",
                format!(
                    "{id} has configurations {}: expected --config N",
                    many.iter().map(|v| v.config.as_str()).collect::<Vec<_>>().join(", ")
                ),
            )),
        }
    }

    /// Test vehicles whose year, make, model or id contain every word of `text`
    /// (case-insensitive), in file order.
    pub fn search(&self, text: &str) -> Vec<&TestVehicle> {
        let words: Vec<String> = text.split_whitespace().map(str::to_lowercase).collect();
        self.vehicles
            .iter()
            .filter(|v| {
                let hay = v.label().to_lowercase() + " " + &v.id.to_lowercase();
                words.iter().all(|w| hay.contains(w.as_str()))
            })
            .collect()
    }
}

impl TestVehicle {
    /// The first row (every row of a test vehicle carries the same vehicle data).
    pub fn first(&self) -> &TestRow {
        &self.rows[0]
    }

    /// "2016 BMW X5 xDrive40e".
    pub fn label(&self) -> String {
        let r = self.first();
        format!("{} {} {}", r.model_year, r.make, r.model)
    }

    /// A file-name-safe vehicle name: `epa-2016-bmw-x5-xdrive40e-0f74534-0`.
    pub fn vehicle_name(&self) -> String {
        let raw = format!("epa {} {} {}", self.label(), self.id, self.config).to_lowercase();
        let mut name = String::new();
        for c in raw.chars() {
            if c.is_ascii_alphanumeric() {
                name.push(c);
            } else if !name.ends_with('-') {
                name.push('-');
            }
        }
        name.trim_matches('-').to_string()
    }

    /// The fuel of its fuel tests: gasoline when it has gasoline FTP or HWFET tests, else
    /// diesel, else electricity (a battery electric car), else none this tool models.
    pub fn fuel(&self) -> TestFuel {
        let has = |fuel: TestFuel| {
            self.rows.iter().any(|r| r.fuel == fuel && matches!(r.procedure, Procedure::Ftp | Procedure::Hwfet))
        };
        if has(TestFuel::Gasoline) {
            TestFuel::Gasoline
        } else if has(TestFuel::Diesel) {
            TestFuel::Diesel
        } else if self.rows.iter().any(|r| r.fuel == TestFuel::Electricity) {
            TestFuel::Electricity
        } else {
            TestFuel::Other
        }
    }

    /// The powertrain from the data: electricity only = electric; charge-depleting tests
    /// beside fuel tests = plug-in; a hybrid's name (hybrid, HEV, a Lexus-style `450h`, Prius,
    /// Insight, CR-Z) = hybrid; else conventional.
    pub fn powertrain(&self) -> Powertrain {
        let fuel = self.fuel();
        if fuel == TestFuel::Electricity {
            return Powertrain::Electric;
        }
        let depleting = self.rows.iter().any(|r| matches!(r.procedure, Procedure::CdUdds | Procedure::CdHighway));
        let model = self.first().model.to_lowercase();
        if depleting || model.contains("plug-in") || model.contains("phev") {
            return Powertrain::PlugIn;
        }
        let lexus_h = model.split(|c: char| !c.is_ascii_alphanumeric()).any(|word| {
            word.len() >= 2 && word.ends_with('h') && word[..word.len() - 1].chars().any(|c| c.is_ascii_digit())
        });
        let named = ["hybrid", "hev", "prius", "insight", "cr-z"].iter().any(|w| model.contains(w));
        if lexus_h || named { Powertrain::Hybrid } else { Powertrain::Conventional }
    }

    /// Test weight and target coefficients (the same on every row).
    pub fn coastdown(&self) -> CoastdownUs {
        let r = self.first();
        CoastdownUs {
            test_weight_lb: r.etw_lb,
            a_lbf: r.a_lbf,
            b_lbf_per_mph: r.b_lbf_per_mph,
            c_lbf_per_mph2: r.c_lbf_per_mph2,
        }
    }
}

/// Fuel constants by test fuel: density kg/l, energy kWh/l, well-to-wheel CO2 kg per kg.
/// Gasoline: the thesis's (section 4.1.1, Table 1). Diesel: density 0.832 kg/l and lower
/// heating value 43 MJ/kg (= 9.94 kWh/l; EN 590 reference values), tank-to-wheel CO2
/// 2.689 kg/l (US EPA, 10,180 g per gallon) plus a well-to-tank share of 26.3 % of it (the
/// ratio of the thesis's gasoline figures, 0.603 / 2.289; an assumption) = 3.397 kg/l.
pub fn fuel_constants(fuel: TestFuel) -> (f64, f64, f64) {
    match fuel {
        TestFuel::Diesel => (0.832, 9.94, 2.689 * (1.0 + 0.603 / 2.289) / 0.832),
        _ => (0.74, 9.2, 3.908),
    }
}

/// Battery and motor assumed for a powertrain the list does not describe (it has neither):
/// (motor kW, battery kWh, maximum recuperation kW). Hybrid: a 1.0 kWh / 50 kW system (the
/// FASTSim vehicle database's 2016 C-MAX HEV, Highlander Hybrid and Prius span 0.75-2 kWh and
/// 35-123 kW); plug-in: the thesis's X5 xDrive40e (Table 5: 83 kW, 6.8 kWh, 20 kW); they act
/// only in the hybrid, plug-in and electric modes, never in `ice` mode, where the fit is made.
pub fn assumed_electric(powertrain: Powertrain) -> (f64, f64, f64) {
    match powertrain {
        Powertrain::Hybrid => (50.0, 1.0, 30.0),
        Powertrain::PlugIn => (83.0, 6.8, 20.0),
        // Conventional: placeholders the format requires; `ice` mode never uses them.
        _ => (1.0, 0.1, 0.0),
    }
}

/// The vehicle a test vehicle stands for, before its fuel model is fitted: test mass and road
/// load (SI), engine power, powertrain, fuel constants; the fuel parameters are the thesis's
/// until the fit replaces them. `electric` overrides the assumed motor and battery.
pub fn base_vehicle(tv: &TestVehicle, electric: Option<&Vehicle>) -> Result<Vehicle> {
    let row = tv.first();
    let coast = tv.coastdown();
    coast.validate(&format!("{} line {}", row.source, row.line))?;
    let powertrain = tv.powertrain();
    let engine_kw = if powertrain == Powertrain::Electric { 0.0 } else { row.rated_hp * KW_PER_HP };
    let (motor_kw, battery_kwh, rec_kw) = match (electric, powertrain) {
        (Some(e), _) => (e.motor_power_kw, e.battery_capacity_kwh, e.max_recuperation_power_kw),
        (None, Powertrain::Electric) => (row.rated_hp * KW_PER_HP, 30.0, 50.0),
        (None, kind) => assumed_electric(kind),
    };
    let (density, energy, co2) = fuel_constants(tv.fuel());
    let hybrid = matches!(powertrain, Powertrain::Hybrid | Powertrain::PlugIn);
    let vehicle = Vehicle {
        name: tv.vehicle_name(),
        description: format!(
            "{} (EPA test vehicle {} configuration {}, {} {} l, {})",
            tv.label(),
            tv.id,
            tv.config,
            row.rated_hp,
            row.displacement_l,
            powertrain.as_str()
        ),
        mass_kg: coast.mass_kg(),
        // Unused while road_load is given (the format requires them): typical car values.
        frontal_area_m2: 2.5,
        drag_coefficient: 0.3,
        rolling_resistance_coefficient: 0.009,
        friction_coefficient: 1.1,
        // As leaf-2013-d3: the dyno simulates the test mass; the driven axle's rotating parts add.
        inertia_factor: 1.03,
        system_power_kw: engine_kw.max(motor_kw) + if hybrid { motor_kw.min(engine_kw) } else { 0.0 },
        motor_power_kw: motor_kw,
        engine_power_kw: engine_kw,
        // The thesis's X5 rule scaled: 30 kW of 180 kW (Table 5); hybrid modes only.
        engine_min_power_kw: if hybrid { engine_kw / 6.0 } else { 0.0 },
        battery_capacity_kwh: battery_kwh,
        max_recuperation_power_kw: rec_kw,
        max_engine_charging_power_kw: None,
        electric_path_efficiency: electric.map_or(0.85, |e| e.electric_path_efficiency),
        specific_fuel_consumption_g_per_kwh: 200.0,
        engine_idle_fuel_l_per_h: 0.5,
        battery_base_load_w: 250.0,
        fuel_density_kg_per_l: density,
        fuel_energy_density_kwh_per_l: energy,
        fuel_co2_kg_per_kg: co2,
        recuperation_efficiency: None,
        quadratic_loss_w_per_kw2: 0.0,
        fuel_consumption_rise_at_rated_power: 0.0,
        ice_mode_recuperation_share: 0.0,
        powertrain: Some(powertrain),
        road_load: Some(coast.road_load()),
        ltm: None,
    };
    vehicle.validate(&format!("{} line {}", row.source, row.line))?;
    Ok(vehicle)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(model: &str, procedure: Procedure, fuel: TestFuel) -> TestRow {
        TestRow::made_up("V1", "0", model, procedure, fuel)
    }

    #[test]
    fn powertrain_from_the_data() {
        let tv = |rows: Vec<TestRow>| TestVehicle { id: "V1".into(), config: "0".into(), rows };
        let conv = tv(vec![row("Corolla", Procedure::Ftp, TestFuel::Gasoline)]);
        assert_eq!(conv.powertrain(), Powertrain::Conventional);
        let lexus = tv(vec![row("RX 450h AWD", Procedure::Ftp, TestFuel::Gasoline)]);
        assert_eq!(lexus.powertrain(), Powertrain::Hybrid);
        let phev = tv(vec![
            row("X5 xDrive40e", Procedure::Ftp, TestFuel::Gasoline),
            row("X5 xDrive40e", Procedure::CdUdds, TestFuel::Electricity),
        ]);
        assert_eq!(phev.powertrain(), Powertrain::PlugIn);
        let bev = tv(vec![row("LEAF", Procedure::CdUdds, TestFuel::Electricity)]);
        assert_eq!(bev.powertrain(), Powertrain::Electric);
        assert_eq!(phev.vehicle_name(), "epa-2016-made-up-x5-xdrive40e-v1-0");
        let v = base_vehicle(&phev, None).unwrap();
        assert_eq!(v.powertrain, Some(Powertrain::PlugIn));
        assert!((v.mass_kg - 4000.0 * 0.45359237).abs() < 1e-9);
    }

    #[test]
    fn search_needs_every_word() {
        let list = EpaList::from_rows(
            "x.csv",
            vec![
                TestRow::made_up("A1", "0", "X5 xDrive40e", Procedure::Ftp, TestFuel::Gasoline),
                TestRow::made_up("A2", "0", "X5 xDrive35i", Procedure::Ftp, TestFuel::Gasoline),
                TestRow::made_up("A1", "0", "X5 xDrive40e", Procedure::Hwfet, TestFuel::Gasoline),
            ],
        );
        assert_eq!(list.vehicles.len(), 2);
        assert_eq!(list.search("2016 x5 40E").len(), 1);
        assert_eq!(list.search("x5").len(), 2);
        assert!(list.find("a1", None).is_ok());
        let err = list.find("nope", None).unwrap_err().to_string();
        assert!(err.contains("x.csv") && err.contains("vehicles search"), "{err}");
    }
}
