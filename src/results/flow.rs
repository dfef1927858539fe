//! Where a run's energy goes: the total energy (battery net + fuel chemical energy) split into
//! parts that add up to it exactly (issue 25). The parts come from the model's energy
//! bookkeeping ([`crate::model::EnergyBreakdown`]); the drivetrain losses are what is left,
//! so the table closes by construction, and a test checks that the other parts are the
//! model's sums (the remainder stays small and, in the thesis's Eq. 10, non-negative).
//!
//! Signs: a part is energy used (positive) or given back (negative: a net descent, a drive
//! that ends faster than it started).

use serde::Serialize;

use crate::model::RunResult;

/// One part of the flow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowPart {
    /// The results column (`flow_road_load_kwh`, ...).
    pub column: &'static str,
    pub label: &'static str,
    /// What the reader should know about the part.
    pub meaning: &'static str,
    pub kwh: f64,
}

/// The parts of a run's total energy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnergyFlow {
    pub total_kwh: f64,
    pub parts: Vec<FlowPart>,
    /// Braking energy the generator took back (inside the parts: it drove the car again).
    pub recuperated_kwh: f64,
    /// All braking energy at the wheel (friction + recuperated).
    pub braking_kwh: f64,
}

/// The flow columns of the results, in order (each a [`FlowPart::column`]).
pub const FLOW_COLUMNS: [&str; 8] = [
    "flow_road_load_kwh",
    "flow_grade_kwh",
    "flow_kinetic_kwh",
    "flow_friction_brakes_kwh",
    "flow_aux_kwh",
    "flow_battery_base_kwh",
    "flow_engine_losses_kwh",
    "flow_drivetrain_losses_kwh",
];

impl EnergyFlow {
    /// The flow of one result.
    pub fn of(r: &RunResult) -> EnergyFlow {
        let e = &r.energy;
        let kinetic = e.wheel_traction_kwh - e.wheel_braking_kwh - e.road_load_kwh - e.grade_kwh;
        let engine_losses = if r.fuel_energy_kwh > 0.0 { r.fuel_energy_kwh - e.engine_kwh } else { 0.0 };
        let mut parts = vec![
            FlowPart {
                column: FLOW_COLUMNS[0],
                label: "Rolling resistance and air drag",
                meaning: "road load at the wheel (Eqs. 6-7, or coast-down coefficients)",
                kwh: e.road_load_kwh,
            },
            FlowPart {
                column: FLOW_COLUMNS[1],
                label: "Climbing (net)",
                meaning: "potential energy gained; negative when the drive ends lower than it started",
                kwh: e.grade_kwh,
            },
            FlowPart {
                column: FLOW_COLUMNS[2],
                label: "Speed at the end",
                meaning: "kinetic energy left at the end minus at the start (about zero for a drive from stop to stop)",
                kwh: kinetic,
            },
            FlowPart {
                column: FLOW_COLUMNS[3],
                label: "Braking, friction brakes",
                meaning: "braking energy the generator could not take (limits, engine running, full battery)",
                kwh: e.friction_brake_kwh,
            },
            FlowPart {
                column: FLOW_COLUMNS[4],
                label: "Auxiliary consumers",
                meaning: "small consumers, air conditioning and other big consumers (Table 2), at the consumer",
                kwh: e.aux_kwh,
            },
            FlowPart {
                column: FLOW_COLUMNS[5],
                label: "Battery base load",
                meaning: "P_Bat,0 of Eq. 10",
                kwh: e.battery_base_kwh,
            },
            FlowPart {
                column: FLOW_COLUMNS[6],
                label: "Engine losses",
                meaning: "fuel chemical energy not turned into engine output (Eq. 9: idle fuel and b_e)",
                kwh: engine_losses,
            },
        ];
        let known: f64 = parts.iter().map(|p| p.kwh).sum();
        parts.push(FlowPart {
            column: FLOW_COLUMNS[7],
            label: "Drivetrain and battery losses",
            meaning: "motor, power electronics and battery (η of Eq. 10) on traction, recuperation, engine \
                      charging and the electric consumers: the total minus the parts above",
            kwh: r.energy_kwh - known,
        });
        EnergyFlow {
            total_kwh: r.energy_kwh,
            parts,
            recuperated_kwh: e.recuperated_kwh,
            braking_kwh: e.wheel_braking_kwh,
        }
    }

    /// The parts' sum (equals [`EnergyFlow::total_kwh`] to round-off).
    pub fn sum_kwh(&self) -> f64 {
        self.parts.iter().map(|p| p.kwh).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::Cycle;
    use crate::model::{Mode, SimOptions, avm};
    use crate::scenario::Scenario;
    use crate::vehicle::Vehicle;

    /// The parts add up to the total energy, the parts other than the remainder are the
    /// model's own sums, and the remainder (drivetrain and battery losses) is a plausible loss:
    /// non-negative, and nothing at all in ICE mode (the battery is unused there).
    #[test]
    fn parts_sum_to_the_total_on_every_mode() {
        let x5 = Vehicle::resolve("x5-40e").unwrap();
        let leaf = Vehicle::resolve("leaf-ze0").unwrap();
        for (vehicle, mode) in
            [(&leaf, Mode::Electric), (&x5, Mode::Ice), (&x5, Mode::Electric), (&x5, Mode::Hybrid), (&x5, Mode::Plugin)]
        {
            for scenario in [Scenario::test_cycle(), Scenario::real_drive()] {
                let (r, _) = avm::simulate(vehicle, &scenario, mode, &Cycle::nedc(), &SimOptions::default()).unwrap();
                let flow = EnergyFlow::of(&r);
                let what = format!("{} {mode:?} {}", vehicle.name, scenario.name);
                assert!((flow.sum_kwh() - r.energy_kwh).abs() <= 1e-9 * r.energy_kwh.abs().max(1.0), "{what}");
                assert_eq!(flow.parts.len(), FLOW_COLUMNS.len());
                assert_eq!(flow.parts[0].kwh, r.energy.road_load_kwh);
                assert_eq!(flow.parts[4].kwh, r.energy.aux_kwh);
                let losses = flow.parts[7].kwh;
                assert!(losses >= -1e-9, "{what}: drivetrain losses {losses}");
                assert!(
                    losses < 0.35 * r.energy_kwh.max(1e-9),
                    "{what}: drivetrain losses {losses} of {}",
                    r.energy_kwh
                );
                if mode == Mode::Ice {
                    assert!(losses.abs() < 1e-6, "{what}: {losses}");
                    assert!(flow.parts[6].kwh > 0.5 * r.energy_kwh, "{what}: engine losses");
                }
                // A drive from stop to stop ends with no kinetic energy to speak of.
                assert!(flow.parts[2].kwh.abs() < 1e-3, "{what}: {}", flow.parts[2].kwh);
            }
        }
    }
}
