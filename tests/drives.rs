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
    assert!(page.contains("Recorded speed") && page.contains("standstill jitter"), "the page says what was cleaned");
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
    for name in ["gpsbabel__f90g-sample.gpx", "gpxpy__around-visnjan-with-car.gpx", "graphhopper__test1.gpx"] {
        let path = reference(&format!("gpx/{name}"));
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("p.csv");
        let out = run(&["profile", path.to_str().unwrap(), "--out", csv.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
        assert!(stdout(&out).contains("profile: recorded"), "{name}: {}", stdout(&out));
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
