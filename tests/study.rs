//! `study`: table shapes and labels, the physics every study relies on (monotonic relations),
//! the Monte Carlo statistics, pages and bad input.

use routes2report::cycle::{Cycle, DriveKind, GradeProfile};
use routes2report::error::Result;
use routes2report::model::{Mode, SimOptions, avm};
use routes2report::scenario::Scenario;
use routes2report::study::render::{self, NOT_AVAILABLE};
use routes2report::commands::study::CliDrives;
use routes2report::study::{
    Availability, Axis, Cell, Change, DriveId, DriveSource, Metric, Part, RunSpec, StudyDef, StudyOptions, TableDef,
    VehicleId, defs, run_studies,
};
use routes2report::vehicle::Vehicle;

use crate::util::{assert_bad_input, optional_jc08, optional_reference, reference, run, stderr, stdout};

/// A real 1 Hz measured drive for the RWD column (Chicago CMAP, urban, 4.8 km).
const CMAP: &str = "measured/cmap/cmap_4115766_2_20070328T073131.csv";

fn cmap() -> Option<std::path::PathBuf> {
    optional_reference(CMAP)
}

/// Drives for the library tests: NEDC, JC08 and a CMAP trace when the reference data is there;
/// SDP drives are missing (the route stage is not part of these tests).
struct TestDrives {
    rwd: Option<Cycle>,
    jc08: Option<Cycle>,
}

impl TestDrives {
    fn new() -> TestDrives {
        TestDrives {
            rwd: cmap().map(|p| Cycle::from_csv_path(&p, DriveKind::MeasuredDrive).unwrap()),
            jc08: optional_jc08().map(|p| Cycle::from_csv_path(&p, DriveKind::StandardCycle).unwrap()),
        }
    }
}

impl DriveSource for TestDrives {
    fn resolve(&self, drive: DriveId, _seed: Option<u64>) -> Result<Availability> {
        let some = |c: &Option<Cycle>| match c {
            Some(c) => Availability::Available(c.clone()),
            None => Availability::Missing("reference data absent".into()),
        };
        Ok(match drive {
            DriveId::Nedc => Availability::Available(Cycle::nedc()),
            DriveId::Jc08 => some(&self.jc08),
            DriveId::RealWorldDrive => some(&self.rwd),
            DriveId::Sdp(_) => Availability::Missing("no route in this test".into()),
            DriveId::ConstantKmh(v) => Availability::Available(routes2report::study::constant_speed_cycle(v)?),
        })
    }
}

fn labels(axes: &[Axis]) -> Vec<&str> {
    axes.iter().map(|a| a.label.as_str()).collect()
}

#[test]
fn every_study_has_the_thesis_layout() {
    type Layout<'a> = (&'a [&'a str], &'a [&'a str]);
    let expect: &[(&str, &[Layout])] = &[
        (
            "vehicles",
            &[
                (&["Nissan Leaf", "BMW X5 40e"], &["JC08", "NEDC", "RWD", "SDP1"]),
                (&["AVM", "LTM (no auxiliary loads)", "LTM with auxiliary loads"], &["JC08", "NEDC", "RWD", "SDP1"]),
            ],
        ),
        (
            "modes",
            &[
                (&["All electric", "Plug-in hybrid", "Hybrid", "ICE"], &["JC08", "NEDC", "RWD", "SDP1"]),
                (&["All electric", "Plug-in hybrid", "Hybrid", "ICE"], &["JC08", "NEDC", "RWD", "SDP1"]),
            ],
        ),
        ("mass", &[(&["2377 kg", "2615 kg", "2853 kg"], &["RWD", "SDP2"])]),
        (
            "aux",
            &[(
                &["All electric, RWD", "All electric, SDP3", "Hybrid, RWD", "Hybrid, SDP3"],
                &["350 W", "750 W", "750 + 1000 W", "750 + 2500 W", "750 + 4500 W"],
            )],
        ),
        (
            "traffic",
            &[
                (&["Profile 1", "Profile 2"], &["All electric", "Plug-in hybrid", "Hybrid", "ICE"]),
                (&["Profile 1", "Profile 3"], &["All electric", "Plug-in hybrid", "Hybrid", "ICE"]),
                (&["Profile 1", "Profile 4"], &["All electric", "Plug-in hybrid", "Hybrid", "ICE"]),
            ],
        ),
        (
            "height",
            &[(
                &["Flat", "With height profile"],
                &["ICE", "All electric, 20 kW recuperation", "All electric, unlimited recuperation"],
            )],
        ),
        ("driver", &[(&["P = 1", "P = 1.5"], &["I = 0", "I = 0.097334", "I = 1"])]),
        (
            "recuperation",
            &[(
                &[
                    "All electric, JC08",
                    "All electric, RWD",
                    "All electric, SDP3",
                    "Plug-in hybrid, JC08",
                    "Plug-in hybrid, RWD",
                    "Plug-in hybrid, SDP3",
                ],
                &["0 kW", "20 kW", "40 kW", "60 kW", "80 kW"],
            )],
        ),
    ];
    for (name, tables) in expect {
        let def = defs::by_name(name).unwrap();
        let shown: Vec<&TableDef> = def.tables.iter().filter(|t| t.shown).collect();
        assert_eq!(shown.len(), tables.len(), "{name}");
        for (table, (rows, cols)) in shown.iter().zip(tables.iter()) {
            assert_eq!(labels(&table.rows), *rows, "{name} {}", table.id);
            assert_eq!(labels(&table.cols), *cols, "{name} {}", table.id);
            assert_eq!(table.cells.len(), rows.len());
            assert!(table.cells.iter().all(|r| r.len() == cols.len()));
        }
    }
    // Table 15: one 3 x 3 table per mode, plus the two hidden 25 x 25 maps.
    let eff = defs::efficiency();
    let shown: Vec<&TableDef> = eff.tables.iter().filter(|t| t.shown).collect();
    assert_eq!(shown.len(), 4);
    for table in shown {
        assert_eq!(labels(&table.rows), ["80 %", "85 %", "90 %"]);
        assert_eq!(labels(&table.cols), ["188 g/kWh", "200 g/kWh", "212 g/kWh"]);
    }
    let maps: Vec<&TableDef> = eff.tables.iter().filter(|t| !t.shown).collect();
    assert_eq!(maps.len(), 2);
    assert!(maps.iter().all(|m| m.cells.len() == 25 && m.cells.iter().all(|r| r.len() == 25)));
    assert!(defs::speed().tables[0].cols.len() == 6 && defs::speed().tables[0].rows.len() >= 20);
    assert_eq!(defs::all().len(), defs::NAMES.len());
}

#[test]
fn rendered_tables_have_percentage_rows_averages_and_missing_drives() {
    let outcomes = run_studies(defs::all(), &TestDrives::new(), &StudyOptions::default()).unwrap();
    for outcome in &outcomes {
        for (t, table) in outcome.def.tables.iter().enumerate().filter(|(_, t)| t.shown) {
            let text = render::text_table(outcome, t);
            let width = table.cols.len() + 1 + usize::from(table.average_column);
            assert_eq!(text.header.len(), width, "{}", table.id);
            assert_eq!(text.rows.len(), table.rows.len() + table.pct_rows.len(), "{}", table.id);
            assert!(text.rows.iter().all(|r| r.cells.len() == width), "{}", table.id);
        }
    }
    let vehicles = &outcomes[0];
    let text = render::text_table(vehicles, 0);
    assert_eq!(text.rows[2].cells[0], "Percentage increase");
    assert!(text.rows[2].derived);
    assert!(text.header.last().unwrap().starts_with("Average (") && text.header.last().unwrap().contains("NEDC"));
    // SDP1 is missing in this test: its column says so, the NEDC column has "EC / CO2 (thesis)".
    assert_eq!(text.rows[0].cells[4], NOT_AVAILABLE);
    let nedc = &text.rows[0].cells[2];
    assert!(nedc.contains(" / ") && nedc.contains('('), "{nedc}");
    // The X5 is heavier and larger: the percentage increase is positive.
    assert!(text.rows[2].cells[2].starts_with('+'), "{}", text.rows[2].cells[2]);
}

/// EC rate of every cell of a one-table study, by row and column (None when missing).
fn ec_grid(def: StudyDef, source: &dyn DriveSource) -> Vec<Vec<Option<f64>>> {
    let options = StudyOptions::default();
    let outcome = run_studies(vec![def], source, &options).unwrap().remove(0);
    outcome.cells[0].iter().map(|row| row.iter().map(|cell| cell.median(Metric::EcRate, &options)).collect()).collect()
}

/// A one-table study: rows are parameter values (`change(row)`), columns mode x drive.
fn sweep(values: &[f64], change: impl Fn(f64) -> Vec<Change>) -> StudyDef {
    let columns: Vec<(Mode, DriveId)> = Mode::ALL
        .iter()
        .flat_map(|&m| [DriveId::Nedc, DriveId::Jc08, DriveId::RealWorldDrive].map(|d| (m, d)))
        .collect();
    let table = TableDef::grid(
        "sweep",
        "sweep",
        "value",
        values.iter().map(|&v| Axis::new(v.to_string(), v)).collect(),
        columns.iter().map(|(m, d)| Axis::new(format!("{m} {}", d.label()), 0.0)).collect(),
        vec![Part::Value(Metric::EcRate, 3)],
        |r, c| {
            let mut spec = RunSpec::new(VehicleId::X5, columns[c].0, columns[c].1);
            for ch in change(values[r]) {
                spec = spec.with(ch);
            }
            spec
        },
    );
    StudyDef {
        name: "sweep",
        title: "sweep".into(),
        thesis: String::new(),
        conditions: Vec::new(),
        tables: vec![table],
        figures: Vec::new(),
    }
}

/// Asserts that the EC rate never falls from one row to the next, in every available column.
fn assert_non_decreasing(grid: &[Vec<Option<f64>>], what: &str) {
    let mut checked = 0;
    for c in 0..grid[0].len() {
        for r in 1..grid.len() {
            if let (Some(a), Some(b)) = (grid[r - 1][c], grid[r][c]) {
                assert!(b >= a - 1e-9 * a.abs(), "{what}: column {c}, row {r}: {b} < {a}");
                checked += 1;
            }
        }
    }
    assert!(checked >= 4 * (grid.len() - 1), "{what}: too few comparisons ({checked})");
}

#[test]
fn more_mass_never_lowers_consumption() {
    let grid =
        ec_grid(sweep(&[1800.0, 2377.0, 2615.0, 2853.0, 3200.0], |m| vec![Change::MassKg(m)]), &TestDrives::new());
    assert_non_decreasing(&grid, "mass");
}

#[test]
fn more_aux_power_never_lowers_consumption() {
    let levels: Vec<f64> = (0..=6).map(|k| k as f64 * 750.0).collect();
    // Split the total like Table 17: small consumers up to 750 W, then air conditioning, then big.
    let grid = ec_grid(
        sweep(&levels, |w| {
            let small = w.min(750.0);
            let ac = (w - small).min(3000.0);
            vec![Change::SmallConsumersW(small), Change::AirConditioningW(ac), Change::BigConsumersW(w - small - ac)]
        }),
        &TestDrives::new(),
    );
    assert_non_decreasing(&grid, "aux");
}

#[test]
fn lower_efficiency_or_higher_fuel_consumption_never_lowers_consumption() {
    let grid = ec_grid(
        sweep(&[0.95, 0.9, 0.85, 0.8, 0.75], |eta| vec![Change::ElectricPathEfficiency(eta)]),
        &TestDrives::new(),
    );
    assert_non_decreasing(&grid, "efficiency");
    let grid =
        ec_grid(sweep(&[180.0, 188.0, 200.0, 212.0, 230.0], |be| vec![Change::SfcGPerKwh(be)]), &TestDrives::new());
    assert_non_decreasing(&grid, "specific fuel consumption");
}

#[test]
fn recuperation_limits_above_the_braking_power_change_nothing() {
    // The largest braking power at the wheel on NEDC in electric mode, from one traced run.
    let x5 = Vehicle::resolve("x5-40e").unwrap();
    let options = SimOptions { keep_trace: true, ..SimOptions::default() };
    let mut unlimited = x5.clone();
    unlimited.max_recuperation_power_kw = 1e6;
    let (_, trace) =
        avm::simulate(&unlimited, &Scenario::test_cycle(), Mode::Electric, &Cycle::nedc(), &options).unwrap();
    let max_braking_kw = trace.unwrap().wheel_power_w.iter().fold(0.0f64, |m, &p| m.max(-p)) / 1e3;
    assert!(max_braking_kw > 5.0, "{max_braking_kw}");
    // The limit is the battery's charging limit: in plug-in mode it also caps the engine's
    // charging power (at most the engine's minimum power), so "above" means above both.
    let above_kw = max_braking_kw.max(x5.engine_min_power_kw);
    let limits = [0.0, above_kw * 0.5, above_kw * 1.001, above_kw * 2.0, 1e6];
    let table = TableDef::grid(
        "rec",
        "rec",
        "limit",
        limits.iter().map(|&l| Axis::new(l.to_string(), l)).collect(),
        vec![Axis::new("electric", 0.0), Axis::new("plugin", 1.0)],
        vec![Part::Value(Metric::EcRate, 3)],
        |r, c| {
            RunSpec::new(VehicleId::X5, [Mode::Electric, Mode::Plugin][c], DriveId::Nedc)
                .with(Change::MaxRecuperationKw(limits[r]))
        },
    );
    let def = StudyDef {
        name: "rec",
        title: String::new(),
        thesis: String::new(),
        conditions: Vec::new(),
        tables: vec![table],
        figures: Vec::new(),
    };
    let grid = ec_grid(def, &TestDrives::new());
    for c in 0..2 {
        let ec: Vec<f64> = grid.iter().map(|row| row[c].unwrap()).collect();
        if c == 0 {
            assert!(ec[0] > ec[1] && ec[1] > ec[2], "electric: a limit below the braking power costs energy: {ec:?}");
        }
        assert_eq!(ec[2], ec[3], "limits above the braking power change nothing: {ec:?}");
        assert_eq!(ec[3], ec[4], "limits above the braking power change nothing: {ec:?}");
    }
}

/// NEDC with two hills (start and finish at the same height) for the height comparison.
struct HillyNedc;

impl DriveSource for HillyNedc {
    fn resolve(&self, drive: DriveId, _seed: Option<u64>) -> Result<Availability> {
        let grade = GradeProfile {
            distance_m: vec![0.0, 1500.0, 3000.0, 4500.0, 6000.0, 8000.0, 9500.0, 11_100.0],
            grade: vec![0.0, 0.04, 0.0, -0.04, 0.0, 0.03, -0.03, 0.0],
        };
        Ok(match drive {
            DriveId::Nedc => Availability::Available(Cycle::nedc().with_grade(grade)),
            _ => Availability::Missing("not in this test".into()),
        })
    }
}

#[test]
fn flat_road_never_needs_more_energy_than_hilly_in_ice_mode() {
    let table = TableDef::grid(
        "height",
        "height",
        "road",
        vec![Axis::new("flat", 0.0), Axis::new("hilly", 1.0)],
        vec![Axis::new("ice", 0.0), Axis::new("electric", 1.0), Axis::new("electric unlimited", 2.0)],
        vec![Part::Value(Metric::EcRate, 3)],
        |r, c| {
            let mut spec = RunSpec::new(VehicleId::X5, [Mode::Ice, Mode::Electric, Mode::Electric][c], DriveId::Nedc);
            if c == 2 {
                spec = spec.with(Change::MaxRecuperationKw(defs::UNLIMITED_RECUPERATION_KW));
            }
            if r == 0 { spec.flat() } else { spec }
        },
    );
    let def = StudyDef {
        name: "h",
        title: String::new(),
        thesis: String::new(),
        conditions: Vec::new(),
        tables: vec![table],
        figures: Vec::new(),
    };
    let grid = ec_grid(def, &HillyNedc);
    let (flat, hilly) = (grid[0][0].unwrap(), grid[1][0].unwrap());
    assert!(flat < hilly, "ICE: flat {flat} vs hilly {hilly}");
    // The climb is paid through η_ep twice (up and back down): the EV also needs more on the
    // hills, and unlimited recuperation recovers more of the descents than 20 kW.
    let extra = |c: usize| grid[1][c].unwrap() / grid[0][c].unwrap();
    assert!(extra(1) > 1.0 && extra(2) > 1.0 && extra(2) <= extra(1), "{} {}", extra(1), extra(2));
}

/// Test-only drive source for the statistics: the "synthetic" drive is NEDC followed by a
/// standstill of `seed` x 10 s, so every seed gives a different (known) consumption. It is not
/// a random drive and never leaves this test.
struct SeededStandstill;

impl DriveSource for SeededStandstill {
    fn resolve(&self, drive: DriveId, seed: Option<u64>) -> Result<Availability> {
        let mut cycle = Cycle::nedc();
        if let (DriveId::Sdp(_), Some(seed)) = (drive, seed) {
            let end = *cycle.time_s.last().unwrap();
            cycle.time_s.push(end + 10.0 * seed as f64 + 1.0);
            cycle.speed_mps.push(0.0);
            cycle.kind = DriveKind::SyntheticRoute;
        }
        Ok(Availability::Available(cycle))
    }
}

#[test]
fn monte_carlo_reports_median_and_percentiles_over_seeds() {
    let options = StudyOptions { samples: 21, seed: Some(0), ..StudyOptions::default() };
    let outcome = run_studies(vec![defs::vehicles()], &SeededStandstill, &options).unwrap().remove(0);
    let sdp1 = &outcome.cells[0][0][3];
    let Cell::Runs(runs) = sdp1 else { panic!("SDP1 available in this test") };
    assert_eq!(runs.len(), 21);
    let seeds: Vec<u64> = runs.iter().map(|r| r.seed.unwrap()).collect();
    assert_eq!(seeds, (0..21).collect::<Vec<u64>>());
    let spread = sdp1.spread(Metric::EcRate, &options).unwrap();
    // Standstill costs only time-dependent energy: EC rises linearly with the seed, so the
    // median is seed 10's and the 5th / 95th percentiles are seeds 1 and 19.
    let ec: Vec<f64> = runs.iter().map(|r| r.result.kwh_per_100km).collect();
    assert!(ec.windows(2).all(|w| w[1] > w[0]), "{ec:?}");
    assert!((spread.median - ec[10]).abs() < 1e-12);
    assert!((spread.p5 - ec[1]).abs() < 1e-9 && (spread.p95 - ec[19]).abs() < 1e-9, "{spread:?}");
    // Cells on other drives run once; the text shows the range only for the synthetic drive.
    assert_eq!(outcome.cells[0][0][1].runs().len(), 1);
    let text = render::text_table(&outcome, 0);
    assert!(text.rows[0].cells[4].contains('[') && !text.rows[0].cells[2].contains('['), "{:?}", text.rows[0]);
    assert!(text.notes[0].contains("21 seeds"));
    // Same seeds, same numbers.
    let again = run_studies(vec![defs::vehicles()], &SeededStandstill, &options).unwrap().remove(0);
    assert_eq!(again.cells[0][0][3].spread(Metric::EcRate, &options), Some(spread));
}

#[test]
#[ignore = "needs ../shared/reference"]
fn cli_writes_pages_csv_and_index() {
    let measured = reference(CMAP);
    let dir = tempfile::tempdir().unwrap();
    // A file name with markup: the page must escape it.
    let odd = dir.path().join("drive<b>.csv");
    std::fs::copy(&measured, &odd).unwrap();
    let out = dir.path().join("studies");
    let output = run(&["study", "all", "--measured", odd.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    for name in defs::NAMES {
        assert!(index.contains(&format!("href=\"{name}.html\"")), "{name}");
        assert!(out.join(format!("{name}.csv")).is_file() && out.join(format!("{name}_runs.csv")).is_file());
    }
    let page = std::fs::read_to_string(out.join("efficiency.html")).unwrap();
    assert!(page.contains("drive&lt;b&gt;.csv") && !page.contains("drive<b>"), "measured file name must be escaped");
    assert!(page.contains("<svg") && page.contains("Fig. 18"));
    let vehicles = std::fs::read_to_string(out.join("vehicles.html")).unwrap();
    assert!(vehicles.contains("nagoya") && vehicles.contains("profile p1"), "SDP1 names its route and profile");
    let layout = std::fs::read_to_string(out.join("vehicles.csv")).unwrap();
    assert!(
        layout.contains("Vehicle,JC08,NEDC,RWD,SDP1,\"Average (") && layout.contains("Percentage increase"),
        "{layout}"
    );
    // Trace figures (one traced run per cell), drive profiles, minima of the speed curves.
    let driver = std::fs::read_to_string(out.join("driver.html")).unwrap();
    assert!(driver.contains("Fig. 25") && driver.contains("Fig. 26") && driver.contains("Fig. 27"));
    assert!(!driver.contains("not available (its drives are missing)"), "SDP1 is there: every figure is drawn");
    let recuperation = std::fs::read_to_string(out.join("recuperation.html")).unwrap();
    assert!(recuperation.contains("Fig. 29") && recuperation.contains("recuperated power"));
    let height = std::fs::read_to_string(out.join("height.html")).unwrap();
    assert!(height.contains("Height profile of the drives"));
    let speed = std::fs::read_to_string(out.join("speed.html")).unwrap();
    assert!(speed.contains("minimum of each line (X5 ICE, 350 W:"), "speed page names the minima");
    let runs = std::fs::read_to_string(out.join("efficiency_runs.csv")).unwrap();
    // 4 x 9 table cells + 2 x 625 map cells.
    assert_eq!(runs.lines().count(), 1 + 36 + 1250);

    // A single study prints its table.
    let output = run(&["study", "modes", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).contains("Table 13") && stdout(&output).contains("Plug-in hybrid"));
}

#[test]
fn cli_bad_input_is_one_line() {
    assert_bad_input(&run(&["study", "colours"]), &["colours", "efficiency", "all"]);
    assert_bad_input(&run(&["study", "mass", "--samples", "0"]), &["--samples"]);
    assert_bad_input(&run(&["study", "mass", "--measured", "no/such/drive.csv"]), &["no/such/drive.csv"]);
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time_s,speed_kmh\n0,0\n1,fast\n").unwrap();
    assert_bad_input(
        &run(&["study", "mass", "--measured", bad.to_str().unwrap(), "--out", dir.path().to_str().unwrap()]),
        &["bad.csv", "line 3"],
    );
    assert_bad_input(&run(&["study", "vehicles", "--cycle", "no-such-cycle"]), &["no-such-cycle"]);
}

/// The synthetic Nagoya drive from the route stage (`routes/nagoya.gpx`).
fn nagoya() -> CliDrives {
    CliDrives {
        jc08: None,
        measured: None,
        route: crate::util::root().join("routes/nagoya.gpx").to_string_lossy().into_owned(),
        route_given: true,
        columns: Default::default(),
        osm: None,
        class_speeds: Default::default(),
    }
}

#[test]
fn height_study_on_nagoya_flat_never_needs_more_than_hilly_in_ice_mode() {
    let options = StudyOptions::default();
    let outcome = run_studies(vec![defs::height()], &nagoya(), &options).unwrap().remove(0);
    let ec = |r: usize, c: usize| outcome.cells[0][r][c].median(Metric::EcRate, &options).unwrap();
    assert!(outcome.drives.iter().any(|d| d.id == DriveId::Sdp(1) && d.available && d.has_grade));
    assert!(ec(0, 0) < ec(1, 0), "ICE: flat {} vs with height {}", ec(0, 0), ec(1, 0));
    // Unlimited recuperation never needs more than 20 kW, on either road.
    assert!(ec(0, 2) <= ec(0, 1) && ec(1, 2) <= ec(1, 1));
}

#[test]
fn monte_carlo_on_nagoya_spreads_with_random_stops() {
    let options = StudyOptions { samples: 6, seed: Some(3), ..StudyOptions::default() };
    let outcome = run_studies(vec![defs::traffic()], &nagoya(), &options).unwrap().remove(0);
    let cell = &outcome.cells[0][1][3]; // Profile 2, ICE
    assert_eq!(cell.runs().len(), 6);
    let spread = cell.spread(Metric::EcRate, &options).unwrap();
    assert!(spread.p5 < spread.median && spread.median < spread.p95, "random stops change the drive: {spread:?}");
    // The percentage row pairs the runs seed by seed and reports the spread of the changes.
    let text = render::text_table(&outcome, 0);
    assert!(text.rows[2].derived && text.rows[2].cells[4].contains(" [+"), "{:?}", text.rows[2]);
    let sdp = outcome.drives.iter().find(|d| d.id == DriveId::Sdp(2)).unwrap();
    assert_eq!(sdp.seeds, (3..9).map(Some).collect::<Vec<_>>());
    assert!(sdp.source.contains("random stops"));
    // Without a seed the thesis's fixed stops: one run per cell, and the same one every time.
    let fixed = run_studies(vec![defs::traffic()], &nagoya(), &StudyOptions::default()).unwrap().remove(0);
    assert_eq!(fixed.cells[0][1][3].runs().len(), 1);
    assert!(fixed.drives.iter().find(|d| d.id == DriveId::Sdp(2)).unwrap().source.contains("fixed spacing"));
}
