//! LTM vs AVM speed on NEDC (11,800 steps at 0.1 s), the Leaf in electric mode. Divan's items/s
//! counter gives the time per step; the LTM must stay within 3x the AVM. Run with
//! RUST_BACKTRACE unset: `env -u RUST_BACKTRACE cargo bench --bench ltm`.

use divan::{Bencher, black_box, counter::ItemsCount};
use routes2report::cycle::Cycle;
use routes2report::model::Mode;
use routes2report::model::NoRecord;
use routes2report::model::avm::{self, Prepared, PreparedDrive};
use routes2report::model::ltm::{self, PreparedLtm};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

fn main() {
    divan::main();
}

fn setup() -> (Vehicle, Scenario, PreparedDrive) {
    let vehicle = Vehicle::resolve("leaf-ze0").unwrap();
    (vehicle, Scenario::test_cycle(), PreparedDrive::new(&Cycle::nedc(), 0.1))
}

#[divan::bench]
fn avm_nedc_leaf(bencher: Bencher) {
    let (vehicle, scenario, drive) = setup();
    let prepared = Prepared::new(&vehicle, &scenario);
    let steps = drive.target_mps.len() - 1;
    bencher.counter(ItemsCount::new(steps)).bench(|| {
        avm::run(
            black_box(&prepared),
            &scenario,
            black_box(Mode::Electric),
            black_box(&drive),
            &mut routes2report::model::NoRecord,
        )
    });
}

#[divan::bench]
fn ltm_nedc_leaf(bencher: Bencher) {
    let (vehicle, scenario, drive) = setup();
    let prepared = PreparedLtm::new(&vehicle, &scenario, vehicle.ltm.as_ref().unwrap()).unwrap();
    let steps = drive.target_mps.len() - 1;
    assert!(ltm::run(&prepared, &scenario, &drive, &mut NoRecord).completed);
    bencher
        .counter(ItemsCount::new(steps))
        .bench(|| ltm::run(black_box(&prepared), &scenario, black_box(&drive), &mut NoRecord));
}

/// The whole library call: map generation and calibration, resampling, result assembly.
#[divan::bench]
fn ltm_simulate_nedc_leaf(bencher: Bencher) {
    let (vehicle, scenario, _) = setup();
    let cycle = Cycle::nedc();
    let options = routes2report::model::SimOptions::default();
    bencher
        .counter(ItemsCount::new(11_800usize))
        .bench(|| ltm::simulate(&vehicle, &scenario, Mode::Electric, black_box(&cycle), &options).unwrap());
}
