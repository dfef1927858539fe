//! Routes stage: the GPX reference corpus, self-made fixtures (fixtures/gpx, fixtures/drives),
//! the Nagoya route against thesis Table 10, and the `profile` / `simulate` commands.

use std::path::{Path, PathBuf};
use std::process::Command;

use routes2report::ingest::{self, Input};
use routes2report::profile::{self, ProfileSpec};
use routes2report::route::{ClassSource, Route, RouteOptions};

const BIN: &str = env!("CARGO_BIN_EXE_routes2report");
const CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/gpx");
const MEASURED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/reference/measured/cmap");

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(BIN).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Corpus expectations from its README: the rows of the "Malformed files" table, and for valid
/// files the number of track + route points in the "Content" column.
struct Corpus {
    malformed: Vec<String>,
    /// (name, track points, route points)
    valid_points: Vec<(String, usize, usize)>,
}

fn corpus() -> Option<Corpus> {
    let readme = std::fs::read_to_string(Path::new(CORPUS).join("README.md")).ok()?;
    let (valid, malformed) = readme.split_once("## Malformed files")?;
    let names = |text: &str| -> Vec<(String, String)> {
        text.lines()
            .filter_map(|l| {
                let rest = l.strip_prefix("| `")?;
                let (name, rest) = rest.split_once('`')?;
                Some((name.to_string(), rest.to_string()))
            })
            .collect()
    };
    let valid_points = names(valid.split_once("## Valid files")?.1)
        .into_iter()
        .map(|(name, row)| {
            // Content column, e.g. "rte 1 (34 rtept), trk 1 (264 trkpt)".
            let content = row.split('|').nth(4).unwrap_or("").to_string();
            let (mut trk, mut rte) = (0, 0);
            let words: Vec<&str> = content.split(|c: char| c == '(' || c == ')' || c == ',' || c == ' ').collect();
            for w in words.windows(2) {
                if let Ok(n) = w[0].parse::<usize>() {
                    match w[1] {
                        "trkpt" => trk += n,
                        "rtept" => rte += n,
                        _ => {}
                    }
                }
            }
            (name, trk, rte)
        })
        .collect();
    Some(Corpus { malformed: names(malformed).into_iter().map(|(n, _)| n).collect(), valid_points })
}

#[test]
#[ignore = "needs ../shared/reference"]
fn every_valid_corpus_file_loads_and_every_malformed_one_is_refused() {
    let corpus = corpus().unwrap_or_else(|| panic!("GPX reference corpus not found at {CORPUS}: this test needs it"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(CORPUS)
        .expect("corpus folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e != "md"))
        .collect();
    files.sort();
    let (mut loaded, mut refused_no_route, mut refused_malformed) = (0, 0, 0);
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if corpus.malformed.contains(&name) {
            let (code, stdout, stderr) = run(&["profile", path.to_str().unwrap(), "--out", "/dev/null"]);
            assert_eq!(code, 2, "{name}: expected exit 2, got {code}: {stderr}");
            assert!(stdout.is_empty(), "{name}: {stdout}");
            assert_eq!(stderr.trim().lines().count(), 1, "{name}: one line: {stderr}");
            assert!(stderr.contains(&name), "{name}: message names the file: {stderr}");
            assert!(!stderr.contains("panicked"), "{name}: {stderr}");
            refused_malformed += 1;
            continue;
        }
        let (trk, rte) = corpus
            .valid_points
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|(_, t, r)| (*t, *r))
            .unwrap_or_else(|| panic!("{name} is in neither table of the corpus README"));
        // The track is used when it has 2 points or more, else the routes.
        let points = if trk >= 2 { trk } else { rte };
        let result = ingest::load_input(path);
        if points < 2 {
            // Valid GPX, but nothing to drive: waypoints only, empty, or a single point.
            let err = result.expect_err(&name).to_string();
            assert!(err.contains("waypoints only") || err.contains("at least 2 points"), "{name}: {err}");
            refused_no_route += 1;
            continue;
        }
        let input = result.unwrap_or_else(|err| panic!("{name}: valid file refused: {err}"));
        let Input::Route(gpx) = input else { panic!("{name}: not a route") };
        assert_eq!(gpx.points.len(), points, "{name}: points (track or route, whichever is used)");
        // One pass per file: over the file read whole when it is small (or UTF-16), else streamed.
        let head = std::fs::read(path).unwrap();
        let small = head.len() <= ingest::gpx::READ_WHOLE_MAX_BYTES || head.starts_with(&[0xFF, 0xFE]) || head.starts_with(&[0xFE, 0xFF]);
        let how = if small { ingest::gpx::READ_WHOLE } else { ingest::gpx::STREAMED };
        assert_eq!(gpx.reader, how, "{name}: one pass per file");
        let route =
            Route::from_gpx(&gpx, Some(path), &RouteOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(route.length_m() >= 0.0 && route.grade.grade.iter().all(|g| g.is_finite() && g.abs() < 1.0), "{name}");
        if !route.has_elevation {
            assert!(route.warnings.iter().any(|w| w.contains("flat")), "{name}: no elevation warns");
        }
        loaded += 1;
    }
    eprintln!(
        "corpus: {loaded} valid files loaded, {refused_no_route} valid files without a drivable track or route refused, {refused_malformed} malformed refused"
    );
    assert_eq!(loaded + refused_no_route + refused_malformed, files.len());
    assert!(refused_malformed >= 1 && loaded >= 1);
}

#[test]
#[ignore = "needs ../shared/reference"]
fn car_drives_of_the_corpus_build_profiles() {
    assert!(Path::new(CORPUS).is_dir(), "GPX reference corpus not found at {CORPUS}: this test needs it");
    for name in
        ["gpsbabel__sbn-v13.gpx", "organicmaps__osmand1.gpx", "graphhopper__test1.gpx", "gpsbabel__f90g-sample.gpx"]
    {
        let path = Path::new(CORPUS).join(name);
        if !path.is_file() {
            eprintln!("skipped: {name} not in the corpus");
            continue;
        }
        let route = Route::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        let built = profile::build(&route, &ProfileSpec::preset("p1").unwrap(), 1).unwrap();
        assert!((built.key_data.distance_m - route.length_m()).abs() < 0.01 * route.length_m() + 5.0, "{name}");
        assert_eq!(route.class_source, ClassSource::Default, "{name}");
    }
}

/// Expected outcome of each self-made fixture: Ok, or Err with a needle in the message.
fn fixture_expectation(name: &str) -> Result<(), &'static str> {
    match name {
        "selfmade_two-segments.gpx"
        | "selfmade_gpx10-course-speed.gpx"
        | "selfmade_route-types.gpx"
        | "selfmade_bom-no-namespace.gpx"
        | "selfmade_three-routes.gpx"
        | "selfmade_with-elevation.csv"
        | "selfmade_unordered-mph.csv"
        | "selfmade_sheet-mps.xlsx"
        // One time/speed reader (issue 20): a moving gap is bridged linearly with a warning,
        // in a measured drive as in a plain trace of breakpoints.
        | "selfmade_moving-gap.csv"
        // Issue 29: a route longer than a Leaf's range, one fix 90 m off (dropped), a drive
        // followed by a parked device (skipped with a note).
        | "selfmade_long-route-600km.gpx"
        | "selfmade_jump-90m-1hz.gpx"
        | "selfmade_drive-then-parked-device.gpx" => Ok(()),
        "selfmade_entity-bomb.gpx" => Err("ENTITY"),
        "selfmade_unknown-entity.gpx" => Err("&undefined;"),
        "selfmade_truncated.gpx" => Err("truncated"),
        "selfmade_lat-nan.gpx" => Err("lat=\"NaN\""),
        "selfmade_lat-out-of-range.gpx" => Err("lat=\"91.5\""),
        "selfmade_missing-lon.gpx" => Err("without a lon"),
        "selfmade_waypoints-only.gpx" => Err("waypoints only"),
        "selfmade_bad-number.csv" => Err("line 3"),
        "selfmade_no-speed-column.csv" => Err("speed column"),
        "selfmade_broken-sheet.xlsx" => Err("workbook"),
        // Its first sheet is notes; the drive is on the second (`--sheet`).
        "selfmade_two-sheets.xlsx" => Err("a time column"),
        other => panic!("fixture {other} has no expectation: add it to fixture_expectation"),
    }
}

#[test]
fn self_made_fixtures_load_or_are_refused_with_a_reason() {
    for dir in ["fixtures/gpx", "fixtures/drives"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(repo(dir)).unwrap().map(|e| e.unwrap().path()).collect();
        files.sort();
        assert!(!files.is_empty());
        for path in files {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let rel = format!("{dir}/{name}");
            let (code, stdout, stderr) = run(&["profile", &rel, "--out", "/dev/null"]);
            match fixture_expectation(&name) {
                Ok(()) => {
                    assert_eq!(code, 0, "{name}: {stderr}");
                    assert!(stdout.contains("duration:"), "{name}: {stdout}");
                }
                Err(needle) => {
                    assert_eq!(code, 2, "{name}: {stdout} {stderr}");
                    assert_eq!(stderr.trim().lines().count(), 1, "{name}: {stderr}");
                    assert!(stderr.contains(&rel), "{name}: names the file: {stderr}");
                    assert!(stderr.contains(needle), "{name}: says {needle:?}: {stderr}");
                }
            }
        }
    }
}

#[test]
fn fixture_details() {
    // GPX <type> tags give the classes.
    let route = Route::load(&repo("fixtures/gpx/selfmade_route-types.gpx")).unwrap();
    assert_eq!(route.class_source, ClassSource::GpxType);
    let classes: Vec<&str> = route.classes.iter().map(|c| c.class.as_str()).collect();
    assert_eq!(classes, ["main", "highway"]);
    assert!(!route.has_elevation && route.grade.grade.iter().all(|&g| g == 0.0));
    // Two segments joined; 20 m climb.
    let route = Route::load(&repo("fixtures/gpx/selfmade_two-segments.gpx")).unwrap();
    assert!((route.length_m() - 1001.0).abs() < 5.0, "{}", route.length_m());
    assert!(route.region.is_some());
    // A measured drive with elevation has grade; unordered timestamps are repaired.
    let Input::Drive(drive) = ingest::load_input(&repo("fixtures/drives/selfmade_with-elevation.csv")).unwrap() else {
        panic!()
    };
    let cycle = routes2report::route::measured_cycle(&drive, &RouteOptions::default()).unwrap();
    assert_eq!(cycle.kind, routes2report::cycle::DriveKind::MeasuredDrive);
    assert!(cycle.grade.as_ref().unwrap().grade.iter().any(|&g| g > 0.0));
    let Input::Drive(drive) = ingest::load_input(&repo("fixtures/drives/selfmade_sheet-mps.xlsx")).unwrap() else {
        panic!()
    };
    assert_eq!(drive.time_s.len(), 41);
    assert_eq!(drive.speed_mps[10], 10.0);
    assert!(drive.elevation_m.is_some());
}

#[test]
fn nagoya_route_matches_the_thesis_description_and_table_10() {
    let route = Route::load(&repo("routes/nagoya.gpx")).unwrap();
    assert!((route.length_m() - 10_223.0).abs() < 0.005 * 10_223.0, "{}", route.length_m());
    assert!((route.totals.height_difference_m - 37.7).abs() < 0.5, "{:?}", route.totals);
    assert!((route.totals.start_elevation_m - route.totals.end_elevation_m).abs() < 0.5);
    assert!(matches!(route.class_source, ClassSource::Sidecar(_)));
    assert_eq!(route.region, Some(routes2report::scenario::Grid::Japan));
    assert!(route.note.as_deref().unwrap_or("").contains("approximation"));
    let lengths = route.class_lengths();
    let get = |n: &str| lengths.iter().find(|(c, _)| c == n).map(|(_, m)| *m).unwrap_or(0.0);
    assert!((get("small") - 1100.0).abs() < 150.0 && (get("main") - 4100.0).abs() < 150.0);
    assert!((get("highway") - 5000.0).abs() < 150.0);
    // Thesis Table 10: duration s, idle share.
    let table10 = [("p1", 879.0, 0.159), ("p2", 1351.0, 0.423), ("p3", 652.0, 0.19), ("p4", 1271.0, 0.112)];
    for (name, duration, idle) in table10 {
        let built = profile::build(&route, &ProfileSpec::preset(name).unwrap(), 1).unwrap();
        let k = built.key_data;
        eprintln!(
            "{name}: duration {:.0} s (thesis {duration}, {:+.1} %), idle {:.1} % (thesis {:.1}, {:+.1} % rel), avg {:.1} km/h, max {:.0} km/h, stops {}",
            k.duration_s,
            (k.duration_s / duration - 1.0) * 100.0,
            k.idle_share * 100.0,
            idle * 100.0,
            (k.idle_share / idle - 1.0) * 100.0,
            k.avg_speed_kmh,
            k.max_speed_kmh,
            built.stops.len()
        );
        // Issue 22: ramps bounded to 1-3 m/s², L = 21 m fitted to this table
        // (examples/profile_ramp_fit.rs). P1, P2 and P4 within 5 %; P3 cannot be: even 3 m/s² on
        // every ramp (the fastest the bounds allow) gives 693 s (+6.3 %), the documented
        // exception (src/profiles/p3.toml, ARCHITECTURE.md). Measured 885 / 1362 / 693 / 1232 s:
        // each duration is held to 0.5 % of its measured value so a change shows.
        let measured = match name {
            "p1" => 885.0,
            "p2" => 1362.0,
            "p3" => 693.0,
            _ => 1232.0,
        };
        assert!((k.duration_s / measured - 1.0).abs() < 0.005, "{name}: duration {} vs {measured}", k.duration_s);
        if name == "p3" {
            assert!(k.duration_s / duration - 1.0 > 0.05, "P3 is the documented exception: {}", k.duration_s);
        } else {
            assert!((k.duration_s / duration - 1.0).abs() < 0.05, "{name}: duration {}", k.duration_s);
        }
        assert!((k.idle_share - idle).abs() < 0.015, "{name}: idle {}", k.idle_share);
    }
    // The fastest plausible ramps (3 / -3 m/s² everywhere) still miss P3 by more than 5 %.
    let mut fastest = ProfileSpec::preset("p3").unwrap();
    fastest.ramps.mode = profile::RampMode::Limited;
    fastest.ramps.accel_mps2 = profile::ORDINARY_ACCEL_BOUNDS_MPS2.1;
    fastest.ramps.decel_mps2 = profile::ORDINARY_ACCEL_BOUNDS_MPS2.1;
    let built = profile::build(&route, &fastest, 1).unwrap();
    assert!(built.key_data.duration_s > 652.0 * 1.05, "{}", built.key_data.duration_s);
}

#[test]
fn profile_command_writes_the_csv_and_prints_key_data() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p2.csv");
    let (code, stdout, stderr) =
        run(&["profile", "routes/nagoya.gpx", "--profile", "p2", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("duration:") && stdout.contains("idle share:"), "{stdout}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,speed_kmh,distance_m,grade,street_class,speed_limit_kmh"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() > 10_000);
    assert!(rows.iter().any(|r| r[4] == "highway") && rows.iter().any(|r| r[4] == "small"));
    let last: f64 = rows.last().unwrap()[2].parse().unwrap();
    assert!((last - 10_223.0).abs() < 60.0, "{last}");
    // Same seed, same random profile; different seeds differ.
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    let c = dir.path().join("c.csv");
    for (path, seed) in [(&a, "7"), (&b, "7"), (&c, "8")] {
        let (code, _, stderr) = run(&[
            "profile",
            "routes/nagoya.gpx",
            "--profile",
            "p1-random",
            "--seed",
            seed,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
    }
    let read = |p: &PathBuf| std::fs::read(p).unwrap();
    assert_eq!(read(&a), read(&b));
    assert_ne!(read(&a), read(&c));
    // A bad profile name is a usage error.
    let (code, _, stderr) = run(&["profile", "routes/nagoya.gpx", "--profile", "p7", "--out", "x.csv"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--profile"), "{stderr}");
}

#[test]
fn simulate_drives_routes_and_measured_drives() {
    let (code, stdout, stderr) = run(&[
        "simulate",
        "--cycle",
        "routes/nagoya.gpx",
        "--vehicle",
        "leaf-ze0",
        "--mode",
        "electric",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let km = json["distance_km"].as_f64().unwrap();
    assert!((km - 10.223).abs() < 0.15, "{km}");
    let (code, stdout, stderr) = run(&[
        "simulate",
        "--cycle",
        "fixtures/drives/selfmade_unordered-mph.csv",
        "--vehicle",
        "leaf-ze0",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("sorted by time"), "{stderr}");
    assert!(stdout.contains("distance_km"));
    let (code, _, stderr) =
        run(&["simulate", "--cycle", "fixtures/drives/selfmade_sheet-mps.xlsx", "--vehicle", "leaf-ze0"]);
    assert_eq!(code, 0, "{stderr}");
    // Plain cycle names still work.
    let (code, _, stderr) = run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0"]);
    assert_eq!(code, 0, "{stderr}");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn measured_reference_drives_load_with_gaps_at_standstill() {
    let original = Path::new(MEASURED).join("original");
    assert!(original.is_dir(), "measured reference drives not found at {MEASURED}: this test needs them");
    let summary = std::fs::read_to_string(Path::new(MEASURED).join("cmap_selected_summary.csv")).unwrap_or_default();
    let mut checked = 0;
    for line in summary.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let (Some(file), Some(km)) = (fields.first(), fields.get(6).and_then(|v| v.parse::<f64>().ok())) else {
            continue;
        };
        // The original rows: timestamp, cycle_sec, timestep, speed_mph (header convention: mph).
        let path = original.join(file);
        let Input::Drive(drive) = ingest::load_input(&path).unwrap_or_else(|e| panic!("{file}: {e}")) else { panic!() };
        let cycle = routes2report::route::measured_cycle(&drive, &RouteOptions::default()).unwrap();
        let key = cycle.key_data();
        assert!(
            (key.distance_m / 1000.0 - km).abs() < 0.01 * km + 0.01,
            "{file}: {} km vs {km}",
            key.distance_m / 1000.0
        );
        checked += 1;
    }
    assert!(checked > 0);
}

#[test]
#[ignore = "needs ../shared/reference"]
fn large_reference_gpx_files_stream_to_the_points_the_in_memory_reader_finds() {
    // Files above the strict parser's size are streamed from disk (never held whole): they must
    // give exactly what the same pass finds on the same bytes in memory.
    let folder = crate::util::reference("gpx");
    let mut streamed = 0;
    for entry in std::fs::read_dir(folder).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let is_gpx = matches!(path.extension().and_then(|e| e.to_str()), Some("gpx" | "xml"));
        if !is_gpx || bytes.len() <= routes2report::ingest::gpx::READ_WHOLE_MAX_BYTES || bytes.starts_with(&[0xFF, 0xFE]) {
            continue;
        }
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let from_disk = ingest::gpx::load_gpx(&path);
        let in_memory = ingest::gpx::parse_gpx(&bytes, &path.display().to_string(), &stem);
        match (from_disk, in_memory) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.points, b.points, "{}", path.display());
                assert_eq!((a.parts, a.segment_starts, a.warnings), (b.parts, b.segment_starts, b.warnings));
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
            (a, b) => panic!("{}: streamed {:?} vs in memory {:?}", path.display(), a.is_ok(), b.is_ok()),
        }
        streamed += 1;
    }
    assert!(streamed >= 3, "only {streamed} large reference GPX files");
}

/// Issue 22: no synthetic-profile target asks for more than the accelerations of ordinary
/// driving (`profile::ORDINARY_ACCEL_BOUNDS_MPS2`, 1-3 m/s²), at stops and at street-class
/// changes, on P1-P4 and their random-stop variants (five seeds each).
#[test]
fn synthetic_profiles_stay_within_ordinary_accelerations() {
    let route = Route::load(&repo("routes/nagoya.gpx")).unwrap();
    let (_, max) = profile::ORDINARY_ACCEL_BOUNDS_MPS2;
    for name in ["p1", "p2", "p3", "p4", "p1-random", "p2-random", "p3-random", "p4-random"] {
        let spec = ProfileSpec::preset(name).unwrap();
        let seeds: &[u64] = if name.ends_with("random") { &[1, 2, 3, 4, 5] } else { &[1] };
        for &seed in seeds {
            let built = profile::build(&route, &spec, seed).unwrap();
            let (t, v) = (&built.cycle.time_s, &built.cycle.speed_mps);
            let (mut max_a, mut max_d) = (0.0f64, 0.0f64);
            for k in 1..t.len() {
                let a = (v[k] - v[k - 1]) / (t[k] - t[k - 1]);
                max_a = max_a.max(a);
                max_d = max_d.max(-a);
            }
            eprintln!("{name} seed {seed}: largest target acceleration {max_a:.2} m/s², deceleration {max_d:.2} m/s²");
            assert!(max_a <= max + 1e-6, "{name} seed {seed}: {max_a} m/s²");
            assert!(max_d <= max + 1e-6, "{name} seed {seed}: -{max_d} m/s²");
            // The ramps are used (the bound is reached from 50 km/h up), not a creep.
            assert!(max_a > 0.9 * max && max_d > 0.9 * max, "{name} seed {seed}: {max_a} / -{max_d}");
        }
    }
}

/// What the thesis's model promises (section 3.2.4, Fig. 17): on the synthetic profiles the
/// plug-in and hybrid modes need less total energy (battery + fuel) than ICE mode, from any
/// start SoC, under both load presets. (NEDC, WLTC, UDDS, US06: `avm::tests`.)
#[test]
fn electrified_modes_need_less_energy_than_ice_on_the_synthetic_profiles() {
    use routes2report::model::{Mode, SimOptions, avm};
    use routes2report::scenario::Scenario;
    let route = Route::load(&repo("routes/nagoya.gpx")).unwrap();
    let vehicle = routes2report::vehicle::Vehicle::resolve("x5-40e").unwrap();
    for name in ["p1", "p2", "p3", "p4"] {
        let cycle = profile::build(&route, &ProfileSpec::preset(name).unwrap(), 1).unwrap().cycle;
        for base in [Scenario::real_drive(), Scenario::test_cycle()] {
            for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
                let scenario = Scenario { initial_soc_pct: soc0, ..base.clone() };
                let run = |mode| avm::simulate(&vehicle, &scenario, mode, &cycle, &SimOptions::default()).unwrap().0;
                let ice = run(Mode::Ice).energy_kwh;
                for mode in [Mode::Plugin, Mode::Hybrid] {
                    let ratio = run(mode).energy_kwh / ice;
                    assert!(ratio < 0.95, "{name} {} SoC0 {soc0}: {mode} {ratio:.4} of ICE", scenario.name);
                }
            }
        }
    }
}

#[test]
#[ignore = "needs ../shared/reference"]
fn electrified_modes_need_less_energy_than_ice_on_the_jc08_stand_in() {
    use routes2report::cycle::{Cycle, DriveKind};
    use routes2report::model::{Mode, SimOptions, avm};
    use routes2report::scenario::Scenario;
    let cycle = Cycle::from_csv_path(&crate::util::jc08(), DriveKind::StandardCycle).unwrap();
    let vehicle = routes2report::vehicle::Vehicle::resolve("x5-40e").unwrap();
    for soc0 in [30.0, 50.0, 70.0, 90.0, 100.0] {
        let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::test_cycle() };
        let run = |mode| avm::simulate(&vehicle, &scenario, mode, &cycle, &SimOptions::default()).unwrap().0;
        let ice = run(Mode::Ice).energy_kwh;
        for mode in [Mode::Plugin, Mode::Hybrid] {
            let ratio = run(mode).energy_kwh / ice;
            assert!(ratio < 0.95, "JC08 SoC0 {soc0}: {mode} {ratio:.4} of ICE");
        }
    }
}

/// Section 3.2.4 as issue 30 reads it: on the timed car drives of the GPX reference corpus
/// (their recorded speed and grade), from SoC0 30-90 %, the lift above the start SoC keeps the
/// hybrid from ending more than 1 point above it (measured +0.55), and the lowering gain lets it
/// fall at most the base threshold over the gain (10 points: there the engine takes every
/// traction demand; measured −5.07, sbn-v13 from 90 %); what it drew is put back in fuel at
/// b_e / η_ep by the SoC-corrected figure.
#[test]
#[ignore = "needs ../shared/reference"]
fn hybrid_keeps_its_soc_in_the_band_on_the_timed_car_drives() {
    use routes2report::drive::{self, DriveOptions};
    use routes2report::model::{Mode, SimOptions, avm};
    use routes2report::scenario::Scenario;
    let vehicle = routes2report::vehicle::Vehicle::resolve("x5-40e").unwrap();
    let per_kwh_l = 0.2 / 0.85 / 0.74;
    for file in [
        "gpxpy__around-visnjan-with-car.gpx",
        "gpsbabel__f90g-sample.gpx",
        "graphhopper__test1.gpx",
        "gpsbabel__sbn-v13.gpx",
    ] {
        let path = crate::util::reference(&format!("gpx/{file}"));
        let input = drive::load(&path, &DriveOptions::default()).unwrap();
        let cycle = input.drives[0].cycle();
        assert!(cycle.key_data().distance_m > 2000.0, "{file}: a drive");
        for soc0 in [30.0, 50.0, 70.0, 90.0] {
            let scenario = Scenario { initial_soc_pct: soc0, ..Scenario::real_drive() };
            let band = scenario.hybrid.hybrid_base_speed_mps / scenario.hybrid.gain_mps_per_pct;
            let r = avm::simulate(&vehicle, &scenario, Mode::Hybrid, cycle, &SimOptions::default()).unwrap().0;
            assert!(r.completed, "{file}");
            let drift = r.soc_end_pct - soc0;
            assert!(drift <= 1.0 && drift >= -band, "{file} SoC0 {soc0}: ends at {:.2} %", r.soc_end_pct);
            let added = r.fuel_l_soc_corrected - r.fuel_l;
            assert!((added - r.battery_kwh * per_kwh_l).abs() < 1e-9, "{file} SoC0 {soc0}: {added} l");
        }
    }
}

/// Issue 21: `--sheet` picks a spreadsheet's sheet by name or number; an unknown sheet is
/// refused listing the workbook's sheets.
#[test]
fn the_sheet_flag_reads_the_named_sheet() {
    let file = "fixtures/drives/selfmade_two-sheets.xlsx";
    let base = ["simulate", "--cycle", file, "--vehicle", "leaf-ze0", "--format", "json"];
    for sheet in ["drive", "2", "DRIVE"] {
        let (code, stdout, stderr) = run(&[&base[..], &["--sheet", sheet]].concat());
        assert_eq!(code, 0, "--sheet {sheet}: {stderr}");
        let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert!((json["distance_km"].as_f64().unwrap() - 0.136).abs() < 0.01, "{json}");
    }
    let (code, _, stderr) = run(&[&base[..], &["--sheet", "nope"]].concat());
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--sheet") && stderr.contains("notes, drive"), "{stderr}");
    let (code, _, stderr) = run(&base);
    assert_eq!(code, 2, "the first sheet holds notes: {stderr}");
}
