//! Consumption over constant speed (thesis Figs. 3, 4 and 23), from the AVM's equations at
//! steady state on a flat road, so that the curve costs microseconds instead of one simulation
//! per speed.
//!
//! At a constant speed `v` the PI driver (Eq. 1) settles where the drive force equals the
//! resistance `R(v)` (Eqs. 4-7 with a = 0, sin α = 0), so the wheel power is `R(v) v`. Then
//! - electric mode, Eq. 10: `P_bat = (P_Bat,0 + P_aux) / η_ep + R(v) v / η_ep`;
//! - ICE mode, Eq. 9: `ṁ = ṁ_0 + b_e (P_aux + R(v) v)`, fuel power `ṁ H`, plus the battery base
//!   load if the scenario draws it in ICE mode,
//!
//! and the consumption per distance is that power divided by `v`. Speeds the mode's power limit
//! (Eq. 3) cannot hold are left out. Hybrid and plug-in modes have no single steady state (it
//! depends on the SoC history), so they get no curve. A unit test checks the formulas against
//! the time-stepping AVM.

use crate::model::Mode;
use crate::model::avm::Prepared;
use crate::scenario::Scenario;
use crate::units::kmh_to_mps;
use crate::vehicle::Vehicle;

/// Lowest speed of the curves, km/h (consumption per distance diverges at standstill).
pub const MIN_SPEED_KMH: f64 = 5.0;
/// Highest speed of the curves, km/h.
pub const MAX_SPEED_KMH: f64 = 160.0;
/// Speed step of the curves, km/h.
pub const STEP_KMH: f64 = 1.0;

/// Consumption over constant speed for one vehicle, mode and auxiliary power.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyCurve {
    pub vehicle: String,
    pub mode: Mode,
    pub aux_w: f64,
    pub speed_kmh: Vec<f64>,
    /// Battery plus fuel energy per distance, kWh/100 km.
    pub kwh_per_100km: Vec<f64>,
}

impl SteadyCurve {
    /// Speed and consumption at the minimum of the curve.
    pub fn minimum(&self) -> Option<(f64, f64)> {
        self.kwh_per_100km
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(idx, &v)| (self.speed_kmh[idx], v))
    }
}

/// Whether a steady-state curve exists for a mode (see the module docs).
pub fn has_steady_state(mode: Mode) -> bool {
    matches!(mode, Mode::Electric | Mode::Ice)
}

/// Source power (battery + fuel) at constant speed on a flat road, W; `None` when the mode's
/// power limit cannot hold the speed or the mode has no steady state.
pub fn steady_power_w(p: &Prepared, scenario: &Scenario, mode: Mode, speed_mps: f64) -> Option<f64> {
    let resistance_n = p.resistance_n(speed_mps, 0.0);
    let wheel_w = resistance_n * speed_mps;
    if wheel_w > p.power_limit_w(mode) || resistance_n > p.friction_force_n {
        return None;
    }
    let aux_w = p.small_aux_w + p.big_aux_w;
    match mode {
        Mode::Electric => Some((p.battery_base_w + aux_w + wheel_w) * p.inv_eta),
        Mode::Ice => {
            let idle = if scenario.ice_idles_at_standstill { p.idle_fuel_kg_per_s } else { 0.0 };
            let fuel_kg_per_s = idle + p.sfc_kg_per_j * (aux_w + wheel_w);
            let battery_w = if scenario.battery_base_load_in_ice_mode { p.battery_base_w * p.inv_eta } else { 0.0 };
            Some(fuel_kg_per_s * p.fuel_energy_j_per_kg + battery_w)
        }
        Mode::Hybrid | Mode::Plugin => None,
    }
}

/// The curve for `vehicle` in `mode` with the scenario's consumers replaced by `aux_w` in
/// total (small consumers; the split does not matter in these two modes).
pub fn steady_curve(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, aux_w: f64) -> SteadyCurve {
    let mut scenario = scenario.clone();
    scenario.small_consumers_w = aux_w;
    scenario.air_conditioning_w = 0.0;
    scenario.big_consumers_w = 0.0;
    let prepared = Prepared::new(vehicle, &scenario);
    let n = ((MAX_SPEED_KMH - MIN_SPEED_KMH) / STEP_KMH).round() as usize + 1;
    let mut speed_kmh = Vec::with_capacity(n);
    let mut kwh_per_100km = Vec::with_capacity(n);
    for k in 0..n {
        let v_kmh = MIN_SPEED_KMH + k as f64 * STEP_KMH;
        let v = kmh_to_mps(v_kmh);
        let Some(power_w) = steady_power_w(&prepared, &scenario, mode, v) else {
            continue;
        };
        // W / (m/s) = J/m; x 1e5 m per 100 km / 3.6e6 J per kWh.
        speed_kmh.push(v_kmh);
        kwh_per_100km.push(power_w / v * 1e5 / 3.6e6);
    }
    SteadyCurve { vehicle: vehicle.name.clone(), mode, aux_w, speed_kmh, kwh_per_100km }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::{Cycle, DriveKind};
    use crate::model::{SimOptions, avm};

    fn simulated_kwh_per_100km(vehicle: &Vehicle, scenario: &Scenario, mode: Mode, v_kmh: f64) -> f64 {
        let v = kmh_to_mps(v_kmh);
        let cycle = Cycle::new("const", "test", DriveKind::StandardCycle, vec![0.0, 600.0], vec![v, v]).unwrap();
        let (result, _) = avm::simulate(vehicle, scenario, mode, &cycle, &SimOptions::default()).unwrap();
        result.kwh_per_100km
    }

    #[test]
    fn steady_state_matches_the_time_stepping_model() {
        let scenario = Scenario::test_cycle();
        for (name, mode) in [("leaf-ze0", Mode::Electric), ("x5-40e", Mode::Electric), ("x5-40e", Mode::Ice)] {
            let vehicle = Vehicle::resolve(name).unwrap();
            let curve = steady_curve(&vehicle, &scenario, mode, 350.0);
            for v_kmh in [30.0, 60.0, 100.0] {
                let idx = curve.speed_kmh.iter().position(|&s| s == v_kmh).unwrap();
                let simulated = simulated_kwh_per_100km(&vehicle, &scenario, mode, v_kmh);
                let rel = (curve.kwh_per_100km[idx] - simulated).abs() / simulated;
                assert!(
                    rel < 0.005,
                    "{name} {mode} {v_kmh} km/h: steady {} vs simulated {simulated}",
                    curve.kwh_per_100km[idx]
                );
            }
        }
    }

    #[test]
    fn minimum_moves_up_with_aux_power_and_ev_minimum_is_lower() {
        let scenario = Scenario::real_drive();
        let x5 = Vehicle::resolve("x5-40e").unwrap();
        let (v_ev_low, _) = steady_curve(&x5, &scenario, Mode::Electric, 350.0).minimum().unwrap();
        let (v_ev_high, _) = steady_curve(&x5, &scenario, Mode::Electric, crate::scenario::FULL_AUX_W).minimum().unwrap();
        let (v_ice_low, _) = steady_curve(&x5, &scenario, Mode::Ice, 350.0).minimum().unwrap();
        assert!(v_ev_high > v_ev_low, "{v_ev_low} {v_ev_high}");
        // Thesis Figs. 3-4: the EV's minimum is at a lower speed than the ICE's.
        assert!(v_ev_low < v_ice_low, "{v_ev_low} {v_ice_low}");
        assert!(steady_curve(&x5, &scenario, Mode::Hybrid, 350.0).speed_kmh.is_empty());
    }
}
