//! The road load of the AVM checked against the thesis's equations written out here, from the
//! raw parameters of the built-in vehicles (Tables 4-6 as read from their TOML files), not from
//! the model's own coefficients: a lost ½ in the drag term, a wrong g or a rolling resistance
//! without the mass would fail this test, whatever the steady-state tests say.

use routes2report::model::avm::Prepared;
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

/// Air density of every simulation, kg/m³ (thesis Table 4 / section 3.3: 1.225).
const RHO_KG_PER_M3: f64 = 1.225;
/// Gravitational acceleration, m/s² (standard gravity, rounded as the project states it).
const G_MPS2: f64 = 9.81;

/// Eq. 6: F_Drag = ρ v² / 2 · c_d · A.
fn drag_n(v: &Vehicle, speed_mps: f64) -> f64 {
    RHO_KG_PER_M3 * speed_mps * speed_mps / 2.0 * v.drag_coefficient * v.frontal_area_m2
}

/// Eq. 7: F_Roll = m g f_r.
fn rolling_n(v: &Vehicle) -> f64 {
    v.mass_kg * G_MPS2 * v.rolling_resistance_coefficient
}

/// Eq. 8: F_Grade = m g sin α.
fn climbing_n(v: &Vehicle, alpha_rad: f64) -> f64 {
    v.mass_kg * G_MPS2 * alpha_rad.sin()
}

#[test]
fn the_road_load_is_eqs_6_to_8_of_the_raw_parameters() {
    for scenario in [Scenario::test_cycle(), Scenario::real_drive()] {
        assert_eq!(scenario.air_density_kg_per_m3, RHO_KG_PER_M3, "the thesis's air density");
        let mut checked = Vec::new();
        // The thesis's vehicles (Tables 5 and 6); a vehicle with a coast-down polynomial
        // (`road_load`) does not use c_d, A and f_r.
        for vehicle in Vehicle::built_ins().into_iter().filter(|v| v.road_load.is_none()) {
            let p = Prepared::new(&vehicle, &scenario);
            for speed_kmh in [0.0, 10.0, 50.0, 90.0, 130.0] {
                // Grades of -8 %, flat and +3 % and +12 % (as angles).
                for grade in [-0.08f64, 0.0, 0.03, 0.12] {
                    let alpha = grade.atan();
                    let speed_mps = speed_kmh / 3.6;
                    let expected = drag_n(&vehicle, speed_mps) + rolling_n(&vehicle) + climbing_n(&vehicle, alpha);
                    let model = p.resistance_n(speed_mps, alpha.sin());
                    let relative = (model - expected).abs() / expected.abs().max(1.0);
                    assert!(
                        relative <= 1e-9,
                        "{} at {speed_kmh} km/h, grade {grade}: model {model} N, Eqs. 6-8 {expected} N",
                        vehicle.name
                    );
                }
            }
            checked.push(vehicle.name.clone());
        }
        checked.sort();
        assert_eq!(checked, ["leaf-ze0", "x5-40e"], "the thesis's vehicles");
    }
}

/// The magnitudes for one case worked by hand, so the written-out equations are themselves
/// checked: the Leaf (m = 1590 kg, c_d = 0.28, A = 2.75 m², f_r = 0.00925) at 100 km/h on the
/// flat: drag 1.225 x 27.78² / 2 x 0.28 x 2.75 = 363.91 N, rolling 1590 x 9.81 x 0.00925 =
/// 144.28 N.
#[test]
fn the_written_out_equations_match_a_hand_calculation() {
    let leaf = Vehicle::resolve("leaf-ze0").unwrap();
    assert_eq!((leaf.mass_kg, leaf.drag_coefficient, leaf.frontal_area_m2), (1590.0, 0.28, 2.75));
    assert_eq!(leaf.rolling_resistance_coefficient, 0.00925);
    let v = 100.0 / 3.6;
    assert!((drag_n(&leaf, v) - 363.908).abs() < 0.001, "{}", drag_n(&leaf, v));
    assert!((rolling_n(&leaf) - 144.281).abs() < 0.001, "{}", rolling_n(&leaf));
    // 5 % of the weight on a grade whose sine is 0.05.
    assert!((climbing_n(&leaf, 0.05f64.asin()) - 779.895).abs() < 0.001);
}
