//! AVM speed: one run on NEDC (11,800 steps at 0.1 s) and on a long cycle (10 x NEDC), per mode.
//! Divan's items/s counter gives the time per 0.1 s step. Run with RUST_BACKTRACE unset:
//! `env -u RUST_BACKTRACE cargo bench --bench models`.

use divan::{Bencher, black_box, counter::ItemsCount};
use routes2report::cycle::{Cycle, DriveKind};
use routes2report::model::Mode;
use routes2report::model::NoRecord;
use routes2report::model::avm::{Prepared, PreparedDrive, run};
use routes2report::scenario::Scenario;
use routes2report::vehicle::Vehicle;

fn main() {
    divan::main();
}

fn long_cycle() -> Cycle {
    let nedc = Cycle::nedc();
    let mut time_s = Vec::new();
    let mut speed_mps = Vec::new();
    for rep in 0..10 {
        let offset = rep as f64 * (nedc.duration_s() + 1.0);
        time_s.extend(nedc.time_s.iter().map(|t| t + offset));
        speed_mps.extend_from_slice(&nedc.speed_mps);
    }
    Cycle::new("10xnedc", "bench", DriveKind::StandardCycle, time_s, speed_mps).unwrap()
}

fn bench_run(bencher: Bencher, vehicle: &str, mode: Mode, cycle: &Cycle) {
    let vehicle = Vehicle::resolve(vehicle).unwrap();
    // The PHEV starts half full so that every mode drives the whole cycle.
    let soc = if mode == Mode::Electric { 100.0 } else { 60.0 };
    let scenario = Scenario { initial_soc_pct: soc, ..Scenario::test_cycle() };
    let prepared = Prepared::new(&vehicle, &scenario);
    let drive = PreparedDrive::new(cycle, 0.1);
    let steps = drive.target_mps.len() - 1;
    assert!(
        run(&prepared, &scenario, mode, &drive, &mut NoRecord).completed,
        "the benchmark must drive the whole cycle"
    );
    bencher
        .counter(ItemsCount::new(steps))
        .bench(|| run(black_box(&prepared), &scenario, black_box(mode), black_box(&drive), &mut NoRecord));
}

#[divan::bench(args = [Mode::Electric, Mode::Ice, Mode::Hybrid, Mode::Plugin])]
fn avm_nedc_x5(bencher: Bencher, mode: Mode) {
    bench_run(bencher, "x5-40e", mode, &Cycle::nedc());
}

#[divan::bench]
fn avm_nedc_leaf(bencher: Bencher) {
    bench_run(bencher, "leaf-ze0", Mode::Electric, &Cycle::nedc());
}

#[divan::bench]
fn avm_long_leaf(bencher: Bencher) {
    bench_run(bencher, "leaf-ze0", Mode::Electric, &long_cycle());
}

#[divan::bench(args = [Mode::Ice, Mode::Hybrid])]
fn avm_long_x5(bencher: Bencher, mode: Mode) {
    bench_run(bencher, "x5-40e", mode, &long_cycle());
}

/// The whole library call including resampling and result assembly (what `simulate` does).
#[divan::bench]
fn avm_simulate_nedc_leaf(bencher: Bencher) {
    let vehicle = Vehicle::resolve("leaf-ze0").unwrap();
    let scenario = Scenario::test_cycle();
    let cycle = Cycle::nedc();
    let options = routes2report::model::SimOptions::default();
    bencher.counter(ItemsCount::new(11_800usize)).bench(|| {
        routes2report::model::avm::simulate(&vehicle, &scenario, Mode::Electric, black_box(&cycle), &options).unwrap()
    });
}
