//! The drive layer end to end (issue 12, issue 11 item 3): recorded GPX speed, several drives
//! per file, one scenario rule, any column names, built-in standard cycles from any folder,
//! CO2 on any grid, built-in drives found from any working folder.

use std::path::{Path, PathBuf};

use crate::util::{assert_bad_input, reference, root, run, run_in, run_json, stderr, stdout};

/// The rows of a report's results.csv as (header -> value) maps.
fn results(folder: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut reader = csv::Reader::from_path(folder.join("results.csv")).expect("results.csv");
    let header: Vec<String> = reader.headers().unwrap().iter().map(str::to_string).collect();
    reader.records().map(|r| header.iter().cloned().zip(r.unwrap().iter().map(str::to_string)).collect()).collect()
}

fn num(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row.get(key).unwrap_or_else(|| panic!("no column {key}")).parse().unwrap_or_else(|_| panic!("{key}: {row:?}"))
}

/// First and last `<time>` of a GPX file, s (a plain scan: the test does not trust the reader).
fn time_span_s(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let times: Vec<f64> = text
        .match_indices("<time>")
        .filter_map(|(i, _)| {
            let rest = &text[i + 6..];
            let end = rest.find("</time>")?;
            let t = time::OffsetDateTime::parse(&rest[..end], &time::format_description::well_known::Rfc3339).ok()?;
            Some(t.unix_timestamp() as f64)
        })
        .collect();
    // The first <time> of these loggers' files is the metadata's (1970 or the file's start):
    // take the track's span from the second one on.
    let track: Vec<f64> = times.iter().copied().filter(|&t| t > 86_400.0).collect();
    track.iter().copied().fold(f64::MIN, f64::max) - track.iter().copied().fold(f64::MAX, f64::min)
}

#[test]
#[ignore = "needs ../shared/reference"]
fn recorded_gpx_speed_is_the_default_and_lasts_the_recording() {
    let path = reference("gpx/gpsbabel__sbn-v13.gpx");
    let span = time_span_s(&path);
    assert!(span > 3000.0, "{span}");
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["--vehicle", "leaf-ze0", path.to_str().unwrap(), "--out", dir.path().to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = results(&dir.path().join("gpsbabel__sbn-v13"));
    let recorded: Vec<_> = rows.iter().filter(|r| r["profile"] == "recorded").collect();
    assert!(!recorded.is_empty(), "{rows:?}");
    let duration = num(recorded[0], "duration_s");
    assert!((duration - span).abs() < 0.03 * span, "duration {duration} vs time span {span}");
    assert!(rows.iter().all(|r| r["scenario"].starts_with("real-drive")), "a file is a real drive: {rows:?}");
    let page = std::fs::read_to_string(dir.path().join("gpsbabel__sbn-v13/index.html")).unwrap();
    assert!(page.contains("Recorded speed") && page.contains("Kalman"), "the page says what was cleaned");
    // simulate and profile agree; --profile p1 still gives the synthetic drive.
    let json = run_json(&["simulate", "--cycle", path.to_str().unwrap(), "--vehicle", "leaf-ze0", "--format", "json"]);
    assert!((json["duration_s"].as_f64().unwrap() - span).abs() < 0.03 * span, "{json}");
    let p1 = run_json(&[
        "simulate",
        "--cycle",
        path.to_str().unwrap(),
        "--vehicle",
        "leaf-ze0",
        "--profile",
        "p1",
        "--format",
        "json",
    ]);
    assert!((p1["duration_s"].as_f64().unwrap() - span).abs() > 0.05 * span, "p1 is synthetic: {p1}");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn every_timed_car_drive_of_the_corpus_has_a_recorded_drive() {
    // GraphHopper's export is timed too, but its times are the router's estimate: it drives
    // the router's own speeds per instruction (issue 33), not a "recorded" speed.
    for (name, profile) in [
        ("gpsbabel__f90g-sample.gpx", "profile: recorded"),
        ("gpxpy__around-visnjan-with-car.gpx", "profile: recorded"),
        ("graphhopper__test1.gpx", "profile: router"),
    ] {
        let path = reference(&format!("gpx/{name}"));
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("p.csv");
        let out = run(&["profile", path.to_str().unwrap(), "--out", csv.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        assert!(stdout(&out).contains(profile), "{name}: {}", stdout(&out));
        let text = std::fs::read_to_string(&csv).unwrap();
        let speeds: Vec<f64> = text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
        assert!(speeds.iter().all(|v| (0.0..250.0).contains(v)), "{name}: speeds in range");
        assert!(speeds.iter().copied().fold(0.0, f64::max) > 20.0, "{name}: a car drive");
    }
}

#[test]
fn separate_routes_are_separate_drives_and_no_long_straight_line_is_driven() {
    let dir = three_routes_report();
    let rows = results(&dir.path().join("selfmade_three-routes"));
    let mut drives: Vec<String> = rows.iter().filter(|r| r["model"] == "avm").map(|r| r["drive"].clone()).collect();
    drives.dedup();
    assert_eq!(drives, ["D1 SDP1", "D2 SDP1", "D3 SDP1"], "{rows:?}");
    for row in rows.iter().filter(|r| r["model"] == "avm") {
        let km = num(row, "distance_km");
        assert!((km - 1.11).abs() < 0.05, "each route alone, no 3.4 km jump: {km}");
    }
    let page = std::fs::read_to_string(dir.path().join("selfmade_three-routes/index.html")).unwrap();
    assert!(page.contains("Morning") && page.contains("Evening"), "drives named by their <name>");
    // A join distance above the gaps gives one drive; profile picks a drive with --drive.
    let json = run_json(&[
        "simulate",
        "--cycle",
        "fixtures/gpx/selfmade_three-routes.gpx",
        "--vehicle",
        "leaf-ze0",
        "--join-distance-m",
        "5000",
        "--format",
        "json",
    ]);
    assert!(json["distance_km"].as_f64().unwrap() > 9.0, "{json}");
    let csv = dir.path().join("d3.csv");
    let out =
        run(&["profile", "fixtures/gpx/selfmade_three-routes.gpx", "--drive", "3", "--out", csv.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("drives in the file: 3"), "{}", stdout(&out));
    assert_bad_input(
        &run(&["profile", "fixtures/gpx/selfmade_three-routes.gpx", "--drive", "4", "--out", csv.to_str().unwrap()]),
        &["--drive", "1 to 3"],
    );
}

/// A stop-and-go drive written with three headers.
fn write_drive(dir: &Path) -> [PathBuf; 3] {
    let speeds_kmh: Vec<f64> = (0..=900)
        .map(|t| {
            let phase = (t % 180) as f64;
            if phase < 20.0 {
                0.0
            } else if phase < 40.0 {
                (phase - 20.0) * 2.5
            } else if phase < 150.0 {
                50.0
            } else {
                (180.0 - phase) * 50.0 / 30.0
            }
        })
        .collect();
    let a = dir.join("kmh.csv");
    let b = dir.join("mps.csv");
    let c = dir.join("semicolon.csv");
    let mut ta = String::from("time_s,speed_kmh\n");
    let mut tb = String::from("time_s,speed_mps\n");
    let mut tc = String::from("Time [s];Speed [km/h]\n");
    for (t, v) in speeds_kmh.iter().enumerate() {
        ta.push_str(&format!("{t},{v:.3}\n"));
        tb.push_str(&format!("{t},{:.5}\n", v / 3.6));
        tc.push_str(&format!("{t};{}\n", format!("{v:.3}").replace('.', ",")));
    }
    std::fs::write(&a, ta).unwrap();
    std::fs::write(&b, tb).unwrap();
    std::fs::write(&c, tc).unwrap();
    [a, b, c]
}

#[test]
fn one_drive_with_three_headers_gives_one_result_under_one_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let files = write_drive(dir.path());
    let mut ec = Vec::new();
    for file in &files {
        let out = run(&[file.to_str().unwrap(), "--vehicle", "leaf-ze0", "--out", out_dir.to_str().unwrap()]);
        assert!(out.status.success(), "{}: {}", file.display(), stderr(&out));
        let stem = file.file_stem().unwrap().to_str().unwrap();
        let rows = results(&out_dir.join(stem));
        let avm = rows.iter().find(|r| r["model"] == "avm").unwrap();
        assert_eq!(avm["scenario"], "real-drive", "{stem}: every file is a real drive");
        ec.push(num(avm, "kwh_per_100km"));
        let page = std::fs::read_to_string(out_dir.join(stem).join("index.html")).unwrap();
        assert!(page.contains("air conditioning 1000 W"), "{stem}: the header states the scenario and its loads");
    }
    for v in &ec[1..] {
        assert!((v / ec[0] - 1.0).abs() < 0.005, "{ec:?}");
    }
    // --scenario test-cycle on the main job.
    let out = run(&[
        files[0].to_str().unwrap(),
        "--vehicle",
        "leaf-ze0",
        "--scenario",
        "test-cycle",
        "--out",
        dir.path().join("tc").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = results(&dir.path().join("tc/kmh"));
    let avm = rows.iter().find(|r| r["model"] == "avm").unwrap();
    assert_eq!(avm["scenario"], "test-cycle");
    assert!(num(avm, "kwh_per_100km") < ec[0] * 0.95, "350 W instead of 1750 W");
    // Named columns on simulate; error hints name only flags of the command at hand.
    let odd = dir.path().join("odd.csv");
    std::fs::write(&odd, "secs,vel\n0,0\n1,3\n2,6\n3,6\n4,0\n").unwrap();
    let json = run_json(&[
        "simulate",
        "--cycle",
        odd.to_str().unwrap(),
        "--vehicle",
        "leaf-ze0",
        "--time-col",
        "secs",
        "--speed-col",
        "vel",
        "--speed-unit",
        "mps",
        "--format",
        "json",
    ]);
    assert!((json["distance_km"].as_f64().unwrap() - 0.015).abs() < 0.002, "{json}");
    assert_bad_input(&run(&["simulate", "--cycle", odd.to_str().unwrap(), "--vehicle", "leaf-ze0"]), &["--time-col"]);
    assert_bad_input(&run(&[odd.to_str().unwrap(), "--out", dir.path().to_str().unwrap()]), &["--time-col"]);
}

#[test]
fn standard_cycles_are_built_in_and_found_from_an_empty_folder() {
    let empty = tempfile::tempdir().unwrap();
    for (name, km) in [("wltc", 23.27), ("udds", 11.99), ("hwfet", 16.51), ("us06", 12.89), ("nedc", 11.02)] {
        let out = run_in(empty.path(), &["simulate", "--cycle", name, "--vehicle", "leaf-ze0", "--format", "json"]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let d = json["distance_km"].as_f64().unwrap();
        assert!((d - km).abs() < 0.02 * km, "{name}: {d} km");
        assert_eq!(json["scenario"], "test-cycle", "{name}: a cycle by name is a test cycle");
    }
    let out = run_in(empty.path(), &["cycles"]);
    let text = stdout(&out);
    for name in ["nedc", "wltc3b", "udds", "hwfet", "us06"] {
        assert!(text.contains(name), "{name}: {text}");
    }
}

#[test]
fn co2_on_any_grid_is_battery_times_factor_plus_fuel() {
    for vehicle in ["leaf-ze0", "x5-40e"] {
        let mode = if vehicle == "x5-40e" { "hybrid" } else { "electric" };
        let json = run_json(&[
            "simulate",
            "--cycle",
            "udds",
            "--vehicle",
            vehicle,
            "--mode",
            mode,
            "--grid-kg-per-kwh",
            "0.35",
            "--format",
            "json",
        ]);
        let battery = json["battery_kwh"].as_f64().unwrap();
        let fuel = json["fuel_kg"].as_f64().unwrap();
        // A user's factor applies to the electricity drawn from the grid: battery kWh / 0.86
        // (the default charging efficiency, issue 25).
        let expected = battery / 0.86 * 0.35 + fuel * 3.908;
        let got = json["co2_selected_kg"].as_f64().unwrap();
        assert!((got - expected).abs() < 1e-9 + 1e-9 * expected.abs(), "{vehicle}: {got} vs {expected}");
        let per_km = json["co2_g_per_km"].as_f64().unwrap();
        assert!((per_km - got * 1000.0 / json["distance_km"].as_f64().unwrap()).abs() < 1e-6, "{json}");
    }
    // A country by name, and the route's country on the page.
    let de = run_json(&["simulate", "--cycle", "udds", "--vehicle", "leaf-ze0", "--grid", "de", "--format", "json"]);
    assert_eq!(de["grid"], "de");
    let dir = three_routes_report();
    let page = std::fs::read_to_string(dir.path().join("selfmade_three-routes/index.html")).unwrap();
    assert!(page.contains("Netherlands (NL)"), "Delft is in the Netherlands");
    assert!(page.contains(" g/km (nl)") || page.contains(" g&#x2f;km (nl)"), "CO2 per km on the page");
    let rows = results(&dir.path().join("selfmade_three-routes"));
    assert!(rows.iter().all(|r| r["grid"] == "nl" && num(r, "co2_g_per_km") > 0.0), "{rows:?}");
}

#[test]
fn studies_find_their_built_in_drives_from_any_folder() {
    let empty = tempfile::tempdir().unwrap();
    let out_dir = empty.path().join("studies");
    let out = run_in(empty.path(), &["study", "modes", "--out", out_dir.to_str().unwrap()]);
    assert!(out_dir.join("modes.html").is_file(), "the study is written: {}", stderr(&out));
    let page = std::fs::read_to_string(out_dir.join("modes.html")).unwrap();
    assert!(page.contains("SDP1") && !page.contains("route routes/nagoya.gpx not found"), "Nagoya is built in");
    // The JC08 stand-in is found beside the executable when the reference data exist; else the
    // study names it and exits 1.
    if root().join("../shared/reference/measured/anl_d3").is_dir() {
        assert!(out.status.success(), "{}", stderr(&out));
    } else {
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        assert!(stderr(&out).contains("JC08"), "{}", stderr(&out));
    }
}

#[test]
fn manifest_routes_name_their_columns() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..=20).map(|t| format!("{t},{}\n", if t == 0 || t == 20 { 0 } else { 10 })).collect();
    std::fs::write(dir.path().join("odd.csv"), format!("secs,vel\n{rows}")).unwrap();
    std::fs::write(
        dir.path().join("m.toml"),
        "output = \"out\"\nvehicles = [\"leaf-ze0\"]\n\n[[route]]\npath = \"odd.csv\"\ntime_col = \"secs\"\nspeed_col = \"vel\"\nspeed_unit = \"mps\"\n",
    )
    .unwrap();
    let out = run(&["portfolio", dir.path().join("m.toml").to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = results(&dir.path().join("out"));
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(rows[0]["status"], "ok", "{rows:?}");
    assert!((num(&rows[0], "distance_km") - 0.19).abs() < 0.01, "{rows:?}");
    // Without the names the drive has no speed column; the hint names the manifest field.
    std::fs::write(dir.path().join("m.toml"), "output = \"out2\"\nvehicles = [\"leaf-ze0\"]\nroutes = [\"odd.csv\"]\n")
        .unwrap();
    let out = run(&["portfolio", dir.path().join("m.toml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let rows = results(&dir.path().join("out2"));
    assert!(rows[0]["error"].contains("time_col in the manifest"), "{rows:?}");
}

/// The main job on the three-routes fixture (Leaf only), into a temporary folder.
fn three_routes_report() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&[
        "fixtures/gpx/selfmade_three-routes.gpx",
        "--vehicle",
        "leaf-ze0",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    dir
}

/// Issue 21: recordings of a known drive, made as a phone makes them, give the drive's energy
/// and distance. The drive: WLTC class 3b laid along a winding road with hills (at most about
/// 7.5 % grade), exact at 1 Hz. The recordings: 3 m horizontal and 5 m vertical noise
/// correlated over 20 s (first-order Gauss-Markov), white 1 m on top, five multipath jumps of
/// 20-60 m lasting 1-4 s, three dropouts of 6-15 s; and sparse variants logging every 5 s and
/// every 10 s. Seeded (ChaCha8), so the test is deterministic.
mod noisy_recordings {
    use crate::noisy_drive::{energies, recording, truth};
    use routes2report::drive::{DriveOptions, load};

    #[test]
    fn noisy_recordings_give_the_drives_energy_and_distance() {
        let truth = truth();
        assert!(truth.max_grade > 0.06 && truth.max_grade < 0.08, "{}", truth.max_grade);
        let (ev_true, fuel_true, km_true) = energies(&truth.cycle);
        let dir = tempfile::tempdir().unwrap();
        let mut report = Vec::new();
        for (seed, every) in [(1u64, 1usize), (2, 1), (3, 1), (4, 5), (5, 10)] {
            let path = dir.path().join(format!("rec-{seed}-{every}.gpx"));
            std::fs::write(&path, recording(&truth, seed, every)).unwrap();
            let loaded = load(&path, &DriveOptions::default()).unwrap();
            assert_eq!(loaded.drives.len(), 1, "one drive: {:?}", loaded.provenance);
            let cycle = loaded.drives[0].cycle();
            let (ev, fuel, km) = energies(cycle);
            let accel = cycle
                .time_s
                .windows(2)
                .zip(cycle.speed_mps.windows(2))
                .map(|(t, v)| ((v[1] - v[0]) / (t[1] - t[0])).abs())
                .fold(0.0f64, f64::max);
            let grade = cycle.grade.as_ref().map(|g| g.grade.iter().fold(0.0f64, |m, x| m.max(x.abs()))).unwrap_or(0.0);
            let line = format!(
                "seed {seed} every {every} s: energy {:+.2} %, fuel {:+.2} %, distance {:+.2} %, max accel {accel:.2} m/s², max grade {:.2} % (road {:.2} %)",
                (ev / ev_true - 1.0) * 100.0,
                (fuel / fuel_true - 1.0) * 100.0,
                (km / km_true - 1.0) * 100.0,
                grade * 100.0,
                truth.max_grade * 100.0
            );
            println!("{line}");
            report.push((line, ev / ev_true - 1.0, fuel / fuel_true - 1.0, km / km_true - 1.0, accel, grade));
        }
        for (line, ev, fuel, km, accel, grade) in &report {
            assert!(ev.abs() <= 0.03 && fuel.abs() <= 0.03, "{line}");
            assert!(km.abs() <= 0.015, "{line}");
            assert!(*accel <= 4.0, "{line}");
            assert!(*grade <= truth.max_grade + 0.02, "{line}");
        }
    }
}

/// Issue 21, drives from what the file is: GPX text of timed track points `(lat, lon, unix s)`
/// per track.
fn timed_gpx(tracks: &[Vec<(f64, f64, i64)>]) -> String {
    let mut xml = String::from(
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">"#,
    );
    for (k, points) in tracks.iter().enumerate() {
        xml.push_str(&format!("<trk><name>T{}</name><trkseg>", k + 1));
        for &(lat, lon, t) in points {
            let stamp = time::OffsetDateTime::from_unix_timestamp(t)
                .unwrap()
                .format(&time::format_description::well_known::Rfc3339)
                .unwrap();
            xml.push_str(&format!(r#"<trkpt lat="{lat:.7}" lon="{lon:.7}"><time>{stamp}</time></trkpt>"#));
        }
        xml.push_str("</trkseg></trk>");
    }
    xml.push_str("</gpx>");
    xml
}

/// A straight drive north from `lat0` at `speed_mps`, a fix every `every_s` from `t0` for `secs`.
fn north(lat0: f64, t0: i64, speed_mps: f64, secs: i64, every_s: i64) -> Vec<(f64, f64, i64)> {
    (0..=secs / every_s)
        .map(|k| {
            let s = speed_mps * (k * every_s) as f64;
            (lat0 + s / 111_195.0, 11.0, t0 + k * every_s)
        })
        .collect()
}

fn load_text(dir: &Path, name: &str, text: &str) -> routes2report::drive::LoadedInput {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    routes2report::drive::load(&path, &routes2report::drive::DriveOptions::default()).unwrap()
}

fn drive_km(loaded: &routes2report::drive::LoadedInput, k: usize) -> f64 {
    let c = loaded.drives[k].cycle();
    routes2report::cycle::key_data_of(&c.time_s, &c.speed_mps).distance_m / 1000.0
}

#[test]
fn drives_end_where_the_trip_ends_and_continue_across_driven_gaps() {
    let dir = tempfile::tempdir().unwrap();
    let t0 = 1_700_000_000;
    // Logged every 60 s at 120 km/h: one drive of its full length (was "shorter than 10 m").
    let sparse = load_text(dir.path(), "sparse.gpx", &timed_gpx(&[north(48.0, t0, 33.3, 1800, 60)]));
    assert_eq!(sparse.drives.len(), 1);
    assert!((drive_km(&sparse, 0) - 60.0).abs() < 1.0, "{}", drive_km(&sparse, 0));
    // A logger that skipped 3 minutes while driving at 50 km/h: one drive.
    let mut gap = north(48.0, t0, 13.9, 600, 1);
    gap.retain(|p| !(300..480).contains(&(p.2 - t0)));
    let gapped = load_text(dir.path(), "gapped.gpx", &timed_gpx(&[gap]));
    assert_eq!(gapped.drives.len(), 1, "{:?}", gapped.provenance);
    assert!((drive_km(&gapped, 0) - 8.34).abs() < 0.1, "{}", drive_km(&gapped, 0));
    // One fix 11 km off: dropped alone, counted on the page.
    let mut off = north(48.0, t0, 13.9, 600, 1);
    off[300].0 += 0.1;
    let outlier = load_text(dir.path(), "outlier.gpx", &timed_gpx(&[off]));
    assert_eq!(outlier.drives.len(), 1);
    assert!(outlier.provenance.iter().any(|(_, v)| v.contains("1 outlier fix")), "{:?}", outlier.provenance);
    // One timestamp an hour ahead: dropped alone, the rest of the drive stays.
    let mut ahead = north(48.0, t0, 13.9, 600, 1);
    ahead[200].2 += 3600;
    let ahead = load_text(dir.path(), "ahead.gpx", &timed_gpx(&[ahead]));
    assert_eq!(ahead.drives.len(), 1, "{:?}", ahead.provenance);
    assert!((drive_km(&ahead, 0) - 8.34).abs() < 0.1, "{}", drive_km(&ahead, 0));
    // Parked an hour inside one track (the logger on): two drives, the hour not driven.
    let mut parked = north(48.0, t0, 13.9, 600, 1);
    let end = *parked.last().unwrap();
    parked.extend((1..=3600).map(|k| (end.0, end.1, end.2 + k)));
    parked.extend(north(end.0, end.2 + 3601, 13.9, 600, 1));
    let parked = load_text(dir.path(), "parked.gpx", &timed_gpx(&[parked]));
    assert_eq!(parked.drives.len(), 2, "{:?}", parked.provenance);
    let span: f64 = parked.drives.iter().map(|d| d.cycle().duration_s()).sum();
    assert!(span < 1300.0, "the parked hour is not driven: {span} s");
    assert!(parked.provenance.iter().any(|(_, v)| v.contains("parked")), "{:?}", parked.provenance);
    // Three tracks on three days: three drives.
    let days: Vec<Vec<(f64, f64, i64)>> = (0..3).map(|d| north(48.0, t0 + d * 86_400, 13.9, 600, 1)).collect();
    let days = load_text(dir.path(), "days.gpx", &timed_gpx(&days));
    assert_eq!(days.drives.len(), 3, "{:?}", days.provenance);
}

#[test]
fn a_planned_route_is_one_drive_of_its_full_length() {
    // 300 route points 2 km apart (a router's export along a motorway): one drive, 598 km.
    let dir = tempfile::tempdir().unwrap();
    let mut xml = String::from(
        r#"<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1"><rte><name>I-65</name>"#,
    );
    for k in 0..300 {
        xml.push_str(&format!(r#"<rtept lat="{:.6}" lon="-86.5"></rtept>"#, 34.0 + k as f64 * 2000.0 / 111_195.0));
    }
    xml.push_str("</rte></gpx>");
    let loaded = load_text(dir.path(), "route.gpx", &xml);
    assert_eq!(loaded.drives.len(), 1, "{:?}", loaded.provenance);
    assert!((loaded.routes[0].length_m() / 1000.0 - 598.0).abs() < 2.0, "{}", loaded.routes[0].length_m());
}

#[test]
fn every_drive_of_a_file_is_a_row_with_its_own_run_id() {
    let dir = tempfile::tempdir().unwrap();
    let t0 = 1_700_000_000;
    let days: Vec<Vec<(f64, f64, i64)>> = (0..3).map(|d| north(48.0, t0 + d * 86_400, 13.9, 300, 1)).collect();
    let path = dir.path().join("days.gpx");
    std::fs::write(&path, timed_gpx(&days)).unwrap();
    let out = dir.path().join("out");
    let output = run(&[path.to_str().unwrap(), "--vehicle", "leaf-ze0", "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows: Vec<_> = results(&out.join("days")).into_iter().filter(|r| r["model"] == "avm").collect();
    assert_eq!(rows.len(), 3, "{rows:?}");
    let ids: std::collections::HashSet<&String> = rows.iter().map(|r| &r["run_id"]).collect();
    assert_eq!(ids.len(), 3, "run_id unique per row: {rows:?}");
    let page = std::fs::read_to_string(out.join("days/index.html")).unwrap();
    assert!(page.contains("Trip total"), "a trip total on the page");
    // The portfolio: a row per drive, unique ids.
    let manifest = dir.path().join("portfolio.toml");
    std::fs::write(&manifest, "routes = [\"days.gpx\"]\nvehicles = [\"leaf-ze0\"]\nprofiles = [\"recorded\"]\n").unwrap();
    let pout = dir.path().join("pf");
    let output = run(&["portfolio", manifest.to_str().unwrap(), "--out", pout.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows = results(&pout);
    assert_eq!(rows.len(), 3, "{rows:?}");
    let ids: std::collections::HashSet<&String> = rows.iter().map(|r| &r["run_id"]).collect();
    assert_eq!(ids.len(), 3, "{rows:?}");
    assert!(rows.iter().all(|r| r["status"] == "ok"), "{rows:?}");
}

/// Issue 20 item 2: one time/speed reader. The same rows (out of order, a repeated time) in a
/// bare `time_s,speed_kmh` file, with an elevation column, with `;` and decimal commas, and
/// tab separated with units in brackets give the same drive; a moving gap gives the same error.
#[test]
fn the_same_rows_in_any_csv_layout_give_the_same_drive_or_the_same_error() {
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<(f64, f64)> = vec![(0.0, 0.0), (1.0, 3.5), (3.0, 10.0), (2.0, 7.25), (3.0, 10.5), (4.0, 12.0), (5.0, 0.0)];
    let layouts = |rows: &[(f64, f64)]| -> Vec<(&'static str, String)> {
        let mut out = vec![
            ("plain.csv", "time_s,speed_kmh\n".to_string()),
            ("ele.csv", "time_s,speed_kmh,elevation_m\n".to_string()),
            ("semi.csv", "time_s;speed_kmh\n".to_string()),
            ("d3.txt", "Time[sec]\tDyno_Speed[km/h]\tOther[V]\n".to_string()),
        ];
        for &(t, v) in rows {
            out[0].1.push_str(&format!("{t},{v}\n"));
            out[1].1.push_str(&format!("{t},{v},100\n"));
            out[2].1.push_str(&format!("{t};{}\n", v.to_string().replace('.', ",")));
            out[3].1.push_str(&format!("{t}\t{v}\t1.5\n"));
        }
        out
    };
    let read = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        routes2report::drive::load(&path, &routes2report::drive::DriveOptions::default())
            .map(|l| (l.drives[0].cycle().time_s.clone(), l.drives[0].cycle().speed_mps.clone()))
            .map_err(|e| e.to_string().replace(&path.display().to_string(), "FILE"))
    };
    let results: Vec<_> = layouts(&rows).iter().map(|(name, text)| read(name, text)).collect();
    assert!(results[0].is_ok(), "{:?}", results[0]);
    for r in &results[1..] {
        assert_eq!(r, &results[0]);
    }
    // A 10 s gap while moving: bridged the same way whatever the layout.
    let gapped = vec![(0.0, 0.0), (1.0, 30.0), (11.0, 30.0), (12.0, 0.0)];
    let bridged: Vec<_> = layouts(&gapped).iter().map(|(name, text)| read(name, text)).collect();
    assert!(bridged[0].is_ok(), "{:?}", bridged[0]);
    for b in &bridged[1..] {
        assert_eq!(b, &bridged[0]);
    }
    // A speed that is no number: the same error naming the line and the field (the layouts
    // that name the column alike).
    let mut bad: Vec<(&str, String)> = layouts(&rows);
    for (_, text) in bad.iter_mut() {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        lines[3] = lines[3].replacen("10", "fast", 1);
        *text = lines.join("\n") + "\n";
    }
    let errors: Vec<String> = bad.iter().map(|(name, text)| read(name, text).unwrap_err()).collect();
    assert!(errors[0].contains("line 4") && errors[0].contains("\"fast\": expected a number"), "{}", errors[0]);
    assert_eq!(errors[1], errors[0]);
    assert_eq!(errors[2], errors[0]);
    assert!(errors[3].contains("line 4") && errors[3].contains("\"fast\": expected a number"), "{}", errors[3]);
}

#[test]
fn speed_units_come_from_the_column_name_also_when_named_by_flag() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mps.csv");
    std::fs::write(&path, "t,speed_mps,gps_kmh\n0,0,0\n1,10,36\n2,10,36\n3,0,0\n").unwrap();
    let mut options = routes2report::drive::DriveOptions::default();
    options.columns.time = Some("t".into());
    options.columns.speed = Some("speed_mps".into());
    let loaded = routes2report::drive::load(&path, &options).unwrap();
    let max = loaded.drives[0].cycle().speed_mps.iter().copied().fold(0.0, f64::max);
    assert!((max - 10.0).abs() < 1e-9, "speed_mps is m/s: {max}");
}

#[test]
#[ignore = "needs ../shared/reference"]
fn a_d3_txt_file_runs_as_a_measured_drive() {
    let path = reference("measured/anl_d3/2013_nissan_leaf/61403013_udds_test_data.txt");
    let json = run_json(&["simulate", "--cycle", path.to_str().unwrap(), "--vehicle", "leaf-ze0", "--format", "json"]);
    let km = json["distance_km"].as_f64().unwrap();
    // The UDDS is 11.99 km; the dyno run drives it (plus the soak before and after).
    assert!((km - 11.99).abs() < 0.3, "{json}");
}

/// Issue 21, `--dem`: a route without `<ele>` gets its heights from SRTM tiles the test writes
/// (a 3 x 3 tile rising 3,000 m per half degree eastwards, about 6.6 %): the page says where
/// the heights came from, and the climb costs the Leaf more than the flat file does.
#[test]
fn terrain_tiles_give_heights_to_a_route_without_elevation() {
    let dir = tempfile::tempdir().unwrap();
    let tiles = dir.path().join("tiles");
    std::fs::create_dir(&tiles).unwrap();
    let heights: [i16; 9] = [0, 3000, 6000, 0, 3000, 6000, 0, 3000, 6000];
    std::fs::write(tiles.join("N35E136.hgt"), heights.iter().flat_map(|h| h.to_be_bytes()).collect::<Vec<u8>>())
        .unwrap();
    // 2 km east along 35.5 N, a point every 100 m, no elevations.
    let points: String = (0..=20)
        .map(|k| format!("<rtept lat=\"35.5\" lon=\"{:.6}\"/>", 136.2 + k as f64 * 100.0 / 90_640.0))
        .collect();
    std::fs::write(dir.path().join("climb.gpx"), format!("<gpx version=\"1.1\"><rte>{points}</rte></gpx>")).unwrap();
    let energy = |extra: &[&str], out: &str| {
        let mut args = vec!["climb.gpx", "--vehicle", "leaf-ze0", "--out", out];
        args.extend_from_slice(extra);
        let output = run_in(dir.path(), &args);
        assert!(output.status.success(), "{}", stderr(&output));
        let folder = dir.path().join(out).join("climb");
        let page = std::fs::read_to_string(folder.join("index.html")).unwrap();
        let rows = results(&folder);
        (num(&rows[0], "battery_kwh"), page)
    };
    let (flat, flat_page) = energy(&[], "flat");
    let (climb, climb_page) = energy(&["--dem", tiles.to_str().unwrap()], "dem");
    assert!(climb_page.contains("SRTM tiles") && !flat_page.contains("SRTM tiles"));
    // 2 km at 6.6 % lifts the 1.6 t Leaf by about 130 m: 0.6 kWh at the wheel.
    assert!(climb > flat + 0.3, "{climb} vs {flat}");
    // A folder that is not there is refused naming the flag.
    assert_bad_input(&run_in(dir.path(), &["climb.gpx", "--dem", "no-such-folder"]), &["--dem", "no-such-folder"]);
}
