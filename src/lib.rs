//! routes2report: GPS routes and measured drives in, vehicle energy-consumption and CO2
//! reports out.
//!
//! Pipeline (one module per stage, see ARCHITECTURE.md):
//! `cycle` (standard cycles, CSV traces) -> `model::avm` (the thesis's averaged value model)
//! -> results; `vehicle` and `scenario` hold the parameters (thesis Tables 1-6) as data.
//!
//! ```
//! use routes2report::{cycle::Cycle, model::{Mode, SimOptions, avm}, scenario::Scenario, vehicle::Vehicle};
//! let leaf = Vehicle::resolve("leaf-ze0").unwrap();
//! let (result, _) = avm::simulate(&leaf, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &SimOptions::default()).unwrap();
//! // What Eqs. 1-10 give for the Leaf on NEDC (13.864 kWh/100 km; the run is deterministic, so
//! // 1e-6 relative only allows a reordering of floating-point sums).
//! assert!((result.kwh_per_100km / 13.864_395_947 - 1.0).abs() < 1e-6, "{}", result.kwh_per_100km);
//! ```

pub mod cli;
pub mod commands;
pub mod csv_input;
pub mod cycle;
pub mod drive;
pub mod epa;
pub mod error;
pub mod grid_factors;
pub mod ingest;
pub mod input_file;
pub mod job;
pub mod limits;
pub mod model;
pub mod output;
pub mod overrides;
pub mod portfolio;
pub mod profile;
pub mod report;
pub mod results;
pub mod route;
pub mod scenario;
pub mod stats;
pub mod study;
pub mod suggest;
pub mod text;
pub mod units;
pub mod validate;
pub mod vehicle;
