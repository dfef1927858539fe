//! The main job `routes2report <INPUT>...`: report folder and files, escaping of user text,
//! sanitised folder names, atomic replacement, a self-contained well-formed page, golden
//! text of the thesis-style tables, and a real-browser check with headless Chromium.

use std::path::{Path, PathBuf};
use std::process::Command;

use routes2report::cycle::{Cycle, KeyData};
use routes2report::ingest::source::SourceFile;
use routes2report::model::{Mode, ModelKind, RunResult, SimOptions, avm};
use routes2report::report::{self, DriveRuns, ReportInput, Run, tables};
use routes2report::route::view::{RouteFacts, RouteView};
use routes2report::scenario::{Grid, Scenario};
use routes2report::vehicle::Vehicle;

use crate::util::{assert_bad_input, root, run, stderr, stdout};

fn out_dir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

fn report_of(args: &[&str], out: &Path) -> std::process::Output {
    let mut all: Vec<&str> = args.to_vec();
    let out = out.to_str().expect("utf-8 temp path");
    all.extend_from_slice(&["--out", out]);
    run(&all)
}

fn fixture(relative: &str) -> String {
    root().join("fixtures").join(relative).display().to_string()
}

/// Every file name in `dir` (hidden ones too), sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// Structural HTML check: the page is well-formed markup (every element closed and properly
/// nested, void elements self-closed), starts with the HTML5 doctype and loads nothing.
fn assert_self_contained_page(html: &str) {
    assert!(html.starts_with("<!DOCTYPE html>"), "{}", &html[..40.min(html.len())]);
    let mut reader = quick_xml::Reader::from_str(html);
    reader.config_mut().check_end_names = true;
    let mut depth = 0i64;
    loop {
        match reader.read_event() {
            Ok(quick_xml::events::Event::Start(_)) => depth += 1,
            Ok(quick_xml::events::Event::End(_)) => depth -= 1,
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(_) => {}
            Err(err) => panic!("markup error at byte {}: {err}", reader.buffer_position()),
        }
    }
    assert_eq!(depth, 0, "unclosed elements");
    let mut ids = std::collections::HashSet::new();
    for (idx, _) in html.match_indices(" id=\"") {
        let rest = &html[idx + 5..];
        let id = &rest[..rest.find('"').unwrap()];
        assert!(!id.is_empty() && !id.contains(char::is_whitespace), "bad id {id:?}");
        assert!(ids.insert(id.to_string()), "duplicate id {id:?}");
    }
    let lower = html.to_ascii_lowercase();
    for forbidden in ["<script src", "<script type=\"module", "<link", "<img", "<iframe", "@import", "url(", "https:"] {
        assert!(!lower.contains(forbidden), "page must not load anything: found {forbidden}");
    }
    // At most one small inline script (the print helper); the page works without it.
    assert_eq!(lower.matches("<script").count(), lower.matches("<script data-print-helper>").count(), "only ours");
    let scripts: Vec<&str> =
        lower.split("<script data-print-helper>").skip(1).map(|s| &s[..s.find("</script>").unwrap()]).collect();
    assert!(scripts.len() <= 1 && scripts.iter().all(|s| s.len() < 400), "{scripts:?}");
    assert!(scripts.iter().all(|s| !s.contains("fetch") && !s.contains("xmlhttprequest") && !s.contains("import")));
    let http: Vec<_> = lower.match_indices("http:").map(|(i, _)| &lower[i..(i + 27).min(lower.len())]).collect();
    assert!(http.iter().all(|h| h.starts_with("http://www.w3.org/2000/svg")), "{http:?}");
}

#[test]
fn report_writes_page_and_results_and_prints_where() {
    let out = out_dir();
    let output = report_of(&["nedc"], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = out.path().join("nedc");
    assert_eq!(stdout(&output).trim(), folder.join("index.html").display().to_string());
    assert_eq!(entries(out.path()), vec!["nedc"], "no temporary folders left");
    assert_eq!(entries(&folder), vec!["index.html", "results.csv", "results.parquet", "run.json"]);

    let html = std::fs::read_to_string(folder.join("index.html")).unwrap();
    assert_self_contained_page(&html);
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    for section in [
        "id=\"drive\"",
        "id=\"results\"",
        "id=\"timeseries\"",
        "id=\"steady\"",
        "id=\"provenance\"",
        "id=\"table-12\"",
        "id=\"table-13-x5-40e\"",
        "id=\"table-14-x5-40e\"",
    ] {
        assert!(html.contains(section), "missing {section}");
    }
    // Default runs: Leaf electric, X5 in all four modes.
    let csv = std::fs::read_to_string(folder.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 8, "5 AVM runs and the Leaf's two LTM runs + header: {csv}");
    assert_eq!(lines.iter().filter(|l| l.contains(",avm,")).count(), 5);
    assert!(lines[0].starts_with("run,run_id,route,source_path,source_sha256,report,drive,profile"), "{}", lines[0]);
    let parquet = std::fs::read(folder.join("results.parquet")).unwrap();
    assert!(parquet.starts_with(b"PAR1") && parquet.ends_with(b"PAR1"));

    // The report's numbers are the model's: compare with `simulate --format json`.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    let results: Vec<&serde_json::Value> =
        json["results"].as_array().unwrap().iter().filter(|r| r["model"] == "avm").collect();
    assert_eq!(results.len(), 5);
    assert_eq!(json["grid"], "austria", "NEDC takes the Austrian mix as in the thesis");
    assert_eq!(json["scenario"]["small_consumers_w"], 350.0);
    let simulated =
        run(&["simulate", "--cycle", "nedc", "--vehicle", "x5-40e", "--mode", "plugin", "--format", "json"]);
    let simulated: serde_json::Value = serde_json::from_slice(&simulated.stdout).unwrap();
    let in_report = results.iter().find(|r| r["vehicle"] == "x5-40e" && r["mode"] == "plugin").unwrap();
    for field in ["kwh_per_100km", "fuel_l", "battery_kwh", "soc_end_pct", "relative_control_error"] {
        assert_eq!(in_report[field], simulated[field], "{field}");
    }
    assert!(csv.contains(&format!("{}", in_report["kwh_per_100km"].as_f64().unwrap())), "CSV keeps full precision");
}

#[test]
fn vehicles_and_modes_follow_the_flags() {
    let out = out_dir();
    let output = report_of(
        &["nedc", "--vehicle", "leaf-ze0", "--mode", "electric", "--mode", "ice", "--grid", "japan"],
        out.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("leaf-ze0: no combustion engine"), "{}", stderr(&output));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("nedc/run.json")).unwrap()).unwrap();
    assert_eq!(json["results"].as_array().unwrap().iter().filter(|r| r["model"] == "avm").count(), 1);
    assert_eq!(json["grid"], "japan");
    let html = std::fs::read_to_string(out.path().join("nedc/index.html")).unwrap();
    assert!(!html.contains("id=\"table-12\""), "a vehicle comparison needs two vehicles");
}

#[test]
fn user_text_is_escaped_and_folder_names_are_sanitised() {
    let dir = out_dir();
    let nasty = dir.path().join("<script>alert(1)<%2Fscript> & \"x\".csv");
    std::fs::copy(fixture("cycles/short_trip.csv"), &nasty).unwrap();
    let dots = dir.path().join("...csv");
    std::fs::copy(fixture("cycles/short_trip.csv"), &dots).unwrap();
    let out = dir.path().join("out");
    let output = report_of(&[nasty.to_str().unwrap(), dots.to_str().unwrap(), "--vehicle", "leaf-ze0"], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(entries(&out), vec!["route", "script-alert-1-2fscript-x"]);
    let html = std::fs::read_to_string(out.join("script-alert-1-2fscript-x/index.html")).unwrap();
    assert!(!html.contains("<script>alert"), "user text must not become markup");
    assert!(html.contains("&lt;script&gt;alert(1)&lt;%2Fscript&gt; &amp; &quot;x&quot;"), "the name shows as text");
    assert_self_contained_page(&html);
    // Nothing was written outside the output folder.
    assert_eq!(entries(dir.path()).len(), 3, "{:?}", entries(dir.path()));
}

#[test]
fn failed_rerun_leaves_the_previous_report_intact() {
    let dir = out_dir();
    let input = dir.path().join("drive.csv");
    std::fs::copy(fixture("cycles/short_trip.csv"), &input).unwrap();
    let out = dir.path().join("out");
    let first = report_of(&[input.to_str().unwrap()], &out);
    assert!(first.status.success(), "{}", stderr(&first));
    let before: Vec<Vec<u8>> =
        entries(&out.join("drive")).iter().map(|f| std::fs::read(out.join("drive").join(f)).unwrap()).collect();
    // The input goes bad: the run fails with one line naming the file and the line.
    std::fs::write(&input, "time_s,speed_kmh\n0,0\n1,fast\n").unwrap();
    let second = report_of(&[input.to_str().unwrap()], &out);
    assert_bad_input(&second, &["drive.csv", "line 3"]);
    let after: Vec<Vec<u8>> =
        entries(&out.join("drive")).iter().map(|f| std::fs::read(out.join("drive").join(f)).unwrap()).collect();
    assert_eq!(before, after, "previous report unchanged");
    assert_eq!(entries(&out), vec!["drive"], "no temporary folders left");
}

#[test]
fn one_bad_input_among_several_the_rest_are_written() {
    let dir = out_dir();
    let out = dir.path().join("out");
    let output = report_of(&["nedc", &fixture("cycles/bad_row.csv"), "--vehicle", "leaf-ze0"], &out);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains("bad_row.csv"), "{}", stderr(&output));
    assert!(out.join("nedc/index.html").is_file());
    assert!(!out.join("bad_row").exists());
}

#[test]
fn vehicle_names_from_user_files_are_escaped() {
    let dir = out_dir();
    let toml_path = dir.path().join("evil.toml");
    let text = run(&["vehicles", "show", "leaf-ze0"]);
    let text = stdout(&text).replace("name = \"leaf-ze0\"", "name = \"<img src=x onerror=alert(1)> leaf\"");
    std::fs::write(&toml_path, text).unwrap();
    let out = dir.path().join("out");
    let output = report_of(&["nedc", "--vehicle", toml_path.to_str().unwrap(), "--vehicle", "leaf-ze0"], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    let html = std::fs::read_to_string(out.join("nedc/index.html")).unwrap();
    assert_self_contained_page(&html);
    assert!(html.contains("&lt;img src=x onerror=alert(1)&gt; leaf"));
}

#[test]
fn bad_flags_and_inputs_exit_2_with_one_line() {
    let out = out_dir();
    assert_bad_input(&report_of(&["nedc", "--vehicle", "tesla"], out.path()), &["--vehicle", "tesla"]);
    assert_bad_input(&report_of(&["nedc", "--mode", "warp"], out.path()), &["--mode", "warp"]);
    assert_bad_input(&report_of(&["nedc", "--grid", "mars"], out.path()), &["--grid", "mars"]);
    assert_bad_input(&report_of(&["missing-file.csv"], out.path()), &["missing-file.csv"]);
    assert_bad_input(&report_of(&["no-such-cycle"], out.path()), &["no-such-cycle", "built-in cycle"]);
    assert_bad_input(&report_of(&["fixtures"], out.path()), &["fixtures", "folder"]);
    assert_bad_input(&report_of(&["Cargo.toml"], out.path()), &["Cargo.toml", ".gpx route"]);
    assert!(entries(out.path()).is_empty(), "nothing written for bad input");
}

// ---- golden text of the tables (hand-built results, so only layout and formatting count) ----

fn result(vehicle: &str, mode: Mode, cycle: &str, battery_kwh: f64, fuel_kg: f64, distance_km: f64) -> RunResult {
    let v = Vehicle::resolve(vehicle).unwrap();
    let mut scenario = Scenario::real_drive();
    scenario.grid = Grid::Japan;
    let mut r = RunResult::from_totals(
        ModelKind::Avm,
        &v,
        mode,
        cycle,
        &scenario,
        distance_km * 1000.0,
        900.0,
        battery_kwh * 3.6e6,
        fuel_kg,
    );
    r.soc_end_pct = 100.0 - battery_kwh / v.battery_capacity_kwh * 100.0;
    r.relative_control_error = 0.004;
    r
}

fn golden_rows() -> Vec<(String, RunResult)> {
    let mut rows = Vec::new();
    for (col, scale) in [("SDP1", 1.0), ("SDP2", 1.25)] {
        rows.push((col.to_string(), result("leaf-ze0", Mode::Electric, col, 1.40 * scale, 0.0, 10.2)));
        rows.push((col.to_string(), result("x5-40e", Mode::Electric, col, 2.10 * scale, 0.0, 10.2)));
        rows.push((col.to_string(), result("x5-40e", Mode::Plugin, col, 1.20 * scale, 0.30 * scale, 10.2)));
        rows.push((col.to_string(), result("x5-40e", Mode::Hybrid, col, 0.05 * scale, 0.55 * scale, 10.2)));
        rows.push((col.to_string(), result("x5-40e", Mode::Ice, col, 0.0, 0.80 * scale, 10.2)));
    }
    // One run that ran out of battery.
    rows[1].1.completed = false;
    rows
}

fn check_golden(name: &str, actual: &str) {
    let path = root().join("fixtures/expected").join(name);
    let expected =
        std::fs::read_to_string(&path).unwrap_or_else(|_| panic!("{} missing; actual:\n{actual}", path.display()));
    assert_eq!(actual, expected, "{name} differs; actual:\n{actual}");
}

#[test]
fn thesis_tables_match_golden_text() {
    let owned = golden_rows();
    let rows: Vec<tables::RunRow<'_>> = owned.iter().map(|(d, r)| tables::RunRow { drive: d, result: r }).collect();
    let mut text = String::new();
    text.push_str(&tables::vehicle_comparison(&rows, &["leaf-ze0", "x5-40e"], Grid::Japan).unwrap().to_text());
    text.push('\n');
    let (ec, co2) = tables::mode_comparison(&rows, "x5-40e").unwrap();
    text.push_str(&ec.to_text());
    text.push('\n');
    text.push_str(&co2.to_text());
    text.push('\n');
    text.push_str(&tables::profile_comparison(&rows, "x5-40e", "SDP1", "SDP2", "Traffic").unwrap().to_text());
    check_golden("thesis_tables.txt", &text);
    assert!(tables::mode_comparison(&rows, "leaf-ze0").is_none(), "one mode: no mode comparison");
}

#[test]
fn key_data_matches_golden_text() {
    let drives = vec![
        (
            "Profile 1".to_string(),
            KeyData {
                duration_s: 879.4,
                distance_m: 10_223.2,
                max_speed_kmh: 80.0,
                avg_speed_kmh: 41.73,
                idle_share: 0.159,
            },
        ),
        (
            "Profile 2".to_string(),
            KeyData {
                duration_s: 1351.0,
                distance_m: 10_223.0,
                max_speed_kmh: 80.0,
                avg_speed_kmh: 27.24,
                idle_share: 0.4231,
            },
        ),
    ];
    let facts = RouteFacts {
        length_m: 10_223.0,
        max_height_difference_m: 37.7,
        start_finish_height_m: 0.0,
        ascent_m: 52.25,
        descent_m: 52.25,
    };
    check_golden("key_data.txt", &tables::key_data(&drives, Some(&facts)).to_text());
}

// ---- library-level rendering of the route and LTM sections ----

/// A small loop with two street classes and a hill, and NEDC runs to go with it.
fn input_with_route(title: &str) -> ReportInput {
    let n = 200;
    let mut view = RouteView {
        class_names: vec!["main street".into(), "<b>highway</b>".into()],
        length_m: (n - 1) as f64 * 50.0,
        ..RouteView::default()
    };
    for k in 0..n {
        let a = k as f64 / (n - 1) as f64 * std::f64::consts::TAU;
        view.lat_deg.push(35.15 + 0.02 * a.sin());
        view.lon_deg.push(136.93 + 0.03 * (1.0 - a.cos()));
        view.profile_distance_m.push(k as f64 * 50.0);
        view.elevation_m.push(20.0 + 15.0 * (a / 2.0).sin());
        view.grade.push(0.01 * a.cos());
        view.street_class.push(usize::from(k >= n / 2));
    }
    let scenario = Scenario::real_drive();
    let cycle = Cycle::nedc();
    let leaf = Vehicle::resolve("leaf-ze0").unwrap();
    let options = SimOptions { keep_trace: true, ..SimOptions::default() };
    let (result, trace) = avm::simulate(&leaf, &scenario, Mode::Electric, &cycle, &options).unwrap();
    ReportInput {
        title: title.into(),
        folder_name: "loop".into(),
        source: Some(SourceFile::from_bytes("loop.gpx", b"<gpx/>")),
        command_line: "routes2report loop.gpx".into(),
        generated_at: "2026-01-01T00:00:00Z".into(),
        route: Some(view),
        drives: vec![DriveRuns {
            label: "Profile 1".into(),
            column: "SDP1".into(),
            profile: Some("p1".into()),
            part: 0,
            cycle,
            runs: vec![Run { result, trace: trace.unwrap() }],
            speed_source: routes2report::profile::SpeedSource::ThesisClasses,
            speed_limit_kmh: Vec::new(),
            speed_note: String::new(),
        }],
        scenario,
        vehicles: vec![leaf],
        profile_arg: "p1".into(),
        seed: Some(7),
        step_s: 0.1,
        notes: vec!["The route is an approximation.".into()],
        warnings: Vec::new(),
        provenance: vec![("Street classes".into(), "loop.toml".into())],
        choices: vec!["a choice".into()],
        documents: vec![("Street classes".into(), "0 m - 5000 m <main>".into())],
        ltm: None,
        seed_spread: None,
        grid_reason: String::new(),
        prices: Default::default(),
    }
}

#[test]
fn route_section_draws_map_height_and_grade() {
    let input = input_with_route("Loop <i>drive</i>");
    let rendered = report::render(&input).unwrap();
    let html = &rendered.html;
    // Kept for looking at (and for the browser test's second page).
    std::fs::write(Path::new(env!("CARGO_TARGET_TMPDIR")).join("route-section.html"), html).unwrap();
    assert_self_contained_page(html);
    let route_start = html.find("id=\"route\"").expect("route section");
    let route = &html[route_start..route_start + html[route_start..].find("</section>").unwrap()];
    assert_eq!(route.matches("<svg").count(), 3, "map, height and grade");
    assert!(route.contains("start") && route.contains("finish"));
    assert!(route.contains("&lt;b&gt;highway&lt;&#x2f;b&gt;"), "class names are escaped");
    assert!(html.contains("Loop &lt;i&gt;drive&lt;&#x2f;i&gt;"));
    assert!(html.contains("Height difference, maximum"), "route facts in the key data");
    assert!(html.contains("The route is an approximation."));
    assert!(section(html, "provenance").contains("0 m - 5000 m &lt;main&gt;"), "documents are shown, escaped");
    assert!(!html.contains("id=\"ltm\""), "no LTM section without an LTM result");
}

#[test]
fn ltm_section_renders_when_given() {
    let mut input = input_with_route("Loop");
    let avm_run = input.drives[0].runs[0].clone();
    let mut ltm = avm_run.clone();
    ltm.result.model = ModelKind::Ltm;
    ltm.result.kwh_per_100km *= 0.8;
    ltm.trace.motor_speed_rpm = avm_run.trace.speed_mps.iter().map(|v| v * 600.0).collect();
    ltm.trace.motor_torque_nm = vec![50.0; avm_run.trace.len()];
    let grid = report::EfficiencyGrid {
        speed_rpm: (0..11).map(|k| k as f64 * 1000.0).collect(),
        torque_nm: (0..9).map(|k| k as f64 * 35.0).collect(),
        efficiency: (0..9).map(|t| (0..11).map(|s| 0.7 + 0.02 * (s + t) as f64 / 2.0).collect()).collect(),
    };
    input.ltm = Some(report::LtmComparison {
        drive: "SDP1".into(),
        avm: avm_run,
        ltm,
        ltm_with_aux: None,
        efficiency_map: Some(grid),
        notes: vec!["LTM without auxiliary loads".into()],
    });
    let rendered = report::render(&input).unwrap();
    let html = &rendered.html;
    assert_self_contained_page(html);
    let section = section(html, "ltm");
    assert_eq!(section.matches("<svg").count(), 2, "battery overlay and efficiency map");
    assert!(section.contains(">AVM<") && section.contains(">LTM<"));
    assert!(section.contains("-20.0 %"), "LTM vs AVM change row");
    let csv = String::from_utf8(rendered.results_csv).unwrap();
    assert!(csv.lines().any(|l| l.contains(",ltm,")), "{csv}");
}

// ---- real browser ----

fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(out) = Command::new("which").arg(name).output()
            && out.status.success()
        {
            return Some(PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()));
        }
    }
    None
}

/// A headless Chromium command with a fresh profile folder, wrapped in coreutils' timeout
/// when present (a hung browser must not hang the test run).
fn headless(browser: &Path, profile: &Path) -> Command {
    let has_timeout = Command::new("timeout").arg("--version").output().is_ok_and(|o| o.status.success());
    let mut cmd = if has_timeout {
        let mut cmd = Command::new("timeout");
        cmd.arg("120").arg(browser);
        cmd
    } else {
        Command::new(browser)
    };
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--enable-logging=stderr",
        "--v=0",
    ]);
    cmd.arg(format!("--user-data-dir={}", profile.display()));
    cmd
}

/// The browser test's inputs: chromium (and pdftotext for the print test); an explicit run
/// (`--ignored`) without them fails saying what is missing.
fn browser_or_fail(need_pdftotext: bool) -> PathBuf {
    let browser = chromium().expect("chromium not found (apt-get install chromium): this test needs it");
    if need_pdftotext {
        assert!(
            Command::new("pdftotext").arg("-v").output().is_ok(),
            "pdftotext not found (apt-get install poppler-utils): this test needs it"
        );
    }
    browser
}

/// Opens the report in headless Chromium at desktop width and at 400 px (a phone): it must
/// load without console errors and show the sections in the DOM; screenshots are saved
/// (target/tmp/report-screenshot.png, report-screenshot-400px.png).
#[test]
#[ignore = "needs chromium (apt-get install chromium); .ci/run runs it"]
fn report_renders_in_headless_chromium() {
    let browser = browser_or_fail(false);
    let out = out_dir();
    let output = report_of(&[&nagoya()], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let page = out.path().join("nagoya/index.html");
    let url = format!("file://{}", page.display());
    for (name, size) in [("report-screenshot.png", "1280,4000"), ("report-screenshot-400px.png", "400,3000")] {
        let screenshot = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
        let _ = std::fs::remove_file(&screenshot);
        let profile = out_dir();
        let shot = headless(&browser, profile.path())
            .arg(format!("--screenshot={}", screenshot.display()))
            .arg(format!("--window-size={size}"))
            .arg("--hide-scrollbars")
            .arg(&url)
            .output()
            .expect("chromium runs");
        let log = String::from_utf8_lossy(&shot.stderr);
        let console: Vec<&str> = log.lines().filter(|l| l.contains("CONSOLE") || l.contains("Uncaught")).collect();
        assert!(console.is_empty(), "console messages: {console:?}");
        assert!(!log.contains("ERR_FILE_NOT_FOUND") && !log.contains("net::ERR"), "{log}");
        let png = std::fs::read(&screenshot).unwrap_or_else(|_| panic!("no screenshot; chromium said: {log}"));
        assert!(png.starts_with(b"\x89PNG") && png.len() > 20_000, "{} bytes", png.len());
        eprintln!("screenshot: {}", screenshot.display());
    }

    let profile = out_dir();
    let dom = headless(&browser, profile.path()).arg("--dump-dom").arg(&url).output().expect("chromium runs");
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("id=\"provenance\"") && dom.contains("Vehicle comparison"),
        "DOM: {}",
        &dom[..dom.len().min(400)]
    );
    assert!(dom.contains("id=\"route\""), "route section in the DOM");
    assert!(dom.matches("<svg").count() >= 10, "charts in the DOM");
}

/// Prints the report to PDF in headless Chromium (the browser's own print path, with the
/// page's `@media print` and `@page` rules) and reads the PDF's text with pdftotext: the
/// results table keeps its CO2 and SoC columns, every run's power-split chart is printed
/// (collapsed runs are expanded), and every page carries the route title and its number.
/// The PDF is kept as target/tmp/report-print.pdf for a look (pdftoppm -png).
#[test]
#[ignore = "needs chromium and poppler-utils (pdftotext); .ci/run runs it"]
fn report_prints_to_pdf_in_headless_chromium() {
    let browser = browser_or_fail(true);
    let out = out_dir();
    let output = report_of(&[&nagoya()], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let page = out.path().join("nagoya/index.html");
    let html = std::fs::read_to_string(&page).unwrap();
    let runs = html.matches("<details class=\"run\"").count();
    assert_eq!(runs, 5, "five runs on the page");
    let pdf = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-print.pdf");
    let _ = std::fs::remove_file(&pdf);
    let profile = out_dir();
    let printed = headless(&browser, profile.path())
        .arg(format!("--print-to-pdf={}", pdf.display()))
        .arg("--no-pdf-header-footer")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    let bytes = std::fs::read(&pdf)
        .unwrap_or_else(|_| panic!("no PDF; chromium said: {}", String::from_utf8_lossy(&printed.stderr)));
    assert!(bytes.starts_with(b"%PDF"), "a PDF");
    let text = Command::new("pdftotext").arg("-layout").arg(&pdf).arg("-").output().expect("pdftotext runs");
    assert!(text.status.success(), "{}", String::from_utf8_lossy(&text.stderr));
    let text = String::from_utf8_lossy(&text.stdout);
    let pages: Vec<&str> = text.split('\u{c}').filter(|p| !p.trim().is_empty()).collect();
    eprintln!("PDF: {} pages, {} bytes: {}", pages.len(), bytes.len(), pdf.display());
    // The results table: the CO2 columns and the SoC columns survive printing.
    let results = text.find("Results").expect("results section printed");
    let after = &text[results..];
    assert!(after.contains("CO2"), "CO2 column in the printed results table");
    assert!(after.contains("SoC"), "SoC column in the printed results table");
    // Every run's charts are printed, not only the first (open) run's.
    assert_eq!(text.matches("Power split").count(), runs, "every run's power-split chart is printed");
    for label in
        ["leaf-ze0 all electric", "x5-40e ice", "x5-40e all electric", "x5-40e hybrid", "x5-40e plug-in hybrid"]
    {
        assert!(text.contains(label), "{label} printed");
    }
    // The route title and the page number on every page (the @page margin boxes).
    for (k, p) in pages.iter().enumerate() {
        assert!(p.contains("Nagoya"), "page {} carries the route title", k + 1);
        assert!(p.contains(&format!("page {} of {}", k + 1, pages.len())), "page {} is numbered: {p}", k + 1);
    }
}

// ---- routes and measured drives through the binary ----

fn nagoya() -> String {
    root().join("routes/nagoya.gpx").display().to_string()
}

fn section<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("section {id} missing"));
    &html[start..start + html[start..].find("</section>").unwrap()]
}

#[test]
fn nagoya_report_with_the_defaults() {
    let out = out_dir();
    let output = report_of(&[&nagoya()], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(stdout(&output).trim(), out.path().join("nagoya/index.html").display().to_string());
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("nagoya/run.json")).unwrap()).unwrap();
    assert_eq!(json["grid"], "japan", "the route's region decides the grid mix");
    assert_eq!(json["scenario"]["name"], "real-drive");
    assert_eq!(json["scenario"]["small_consumers_w"], 750.0);
    assert_eq!(json["scenario"]["air_conditioning_w"], 1000.0);
    assert_eq!(
        json["results"].as_array().unwrap().iter().filter(|r| r["model"] == "avm").count(),
        5,
        "Leaf electric + X5 in four modes"
    );
    assert_eq!(json["drives"][0]["column"], "SDP1");
    let html = std::fs::read_to_string(out.path().join("nagoya/index.html")).unwrap();
    assert_self_contained_page(&html);
    let route = section(&html, "route");
    assert_eq!(route.matches("<svg").count(), 3, "map, height and grade");
    for class in ["small", "main", "highway"] {
        assert!(route.contains(&format!("</span>{class}</li>")), "class {class} in the legend");
    }
    assert!(html.to_lowercase().contains("approximation"), "the page says the route is an approximation");
    // The grid is the sidecar's thesis region, and the page says so (not "the start's country").
    assert!(html.contains("region of the route&#x27;s sidecar") || html.contains("region of the route's sidecar"));
    let provenance = section(&html, "provenance");
    assert!(provenance.contains("sidecar"), "street class source in the provenance");
    assert!(
        provenance.contains("Profile p1 (TOML)") && provenance.contains("speed_kmh"),
        "the profile recipe is shown"
    );
    assert!(provenance.contains("highway"), "street class ranges are shown");
    let key = section(&html, "drive");
    assert!(key.contains("Height difference, maximum"));
    // The Leaf has LTM drivetrain data: AVM vs LTM on Profile 1, with the efficiency map.
    let ltm = section(&html, "ltm");
    assert_eq!(ltm.matches("<svg").count(), 2, "battery overlay and operating points");
    assert!(ltm.contains("LTM + auxiliary loads"));
    let csv = std::fs::read_to_string(out.path().join("nagoya/results.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",ltm,leaf-ze0,")).count(), 2, "{csv}");
}

/// The README's overrides work on the main job (issue 20: one run plan for every command): the
/// runs start from 50 % SoC with 300 W small consumers, and the page says so.
#[test]
fn main_job_takes_the_run_flags_and_the_page_states_them() {
    let out = out_dir();
    let output = report_of(&[&nagoya(), "--soc0", "50", "--aux-w", "300"], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("nagoya/run.json")).unwrap()).unwrap();
    assert_eq!(json["scenario"]["initial_soc_pct"], 50.0);
    assert_eq!(json["scenario"]["small_consumers_w"], 300.0);
    for result in json["results"].as_array().unwrap().iter().filter(|r| r["model"] == "avm") {
        assert_eq!(result["soc_start_pct"], 50.0, "{result}");
    }
    let html = std::fs::read_to_string(out.path().join("nagoya/index.html")).unwrap();
    assert!(html.contains("--soc0 50 --aux-w 300"), "the page names the flags");
    assert!(html.contains("initial SoC 50 %") && html.contains("small auxiliary consumers 300 W"), "and their effect");
    // A bad value is refused before anything is read, naming the flag.
    let bad = report_of(&[&nagoya(), "--soc0", "150"], out.path());
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    assert!(stderr(&bad).contains("soc"), "{}", stderr(&bad));
}

#[test]
fn nagoya_all_profiles_stays_small_and_adds_profile_tables() {
    let out = out_dir();
    let output = report_of(&[&nagoya(), "--profile", "all"], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = out.path().join("nagoya");
    let html = std::fs::read_to_string(folder.join("index.html")).unwrap();
    assert!(html.len() < 3_000_000, "{} bytes", html.len());
    eprintln!("nagoya --profile all: {} bytes", html.len());
    for id in ["profiles-x5-40e-sdp2", "profiles-x5-40e-sdp3", "profiles-x5-40e-sdp4", "profiles-leaf-ze0-sdp2"] {
        assert!(html.contains(&format!("id=\"{id}\"")), "missing {id}");
    }
    for column in ["SDP1", "SDP2", "SDP3", "SDP4", "Average"] {
        assert!(section(&html, "results").contains(&format!(">{column}</th>")), "missing column {column}");
    }
    let csv = std::fs::read_to_string(folder.join("results.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",avm,")).count(), 20, "4 profiles x 5 runs");
    // Different profiles give different drives.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    let durations: Vec<f64> =
        json["drives"].as_array().unwrap().iter().map(|d| d["key_data"]["duration_s"].as_f64().unwrap()).collect();
    assert_eq!(durations.len(), 4);
    assert!(durations[1] > durations[0] && durations[2] < durations[0], "{durations:?}");
}

fn write_gpx(path: &Path, name: &str) {
    let mut points = String::new();
    for k in 0..40 {
        let lat = 48.20 + k as f64 * 0.0005;
        let lon = 16.37 + (k as f64 * 0.3).sin() * 0.001;
        points.push_str(&format!(
            "<trkpt lat=\"{lat:.6}\" lon=\"{lon:.6}\"><ele>{:.1}</ele></trkpt>\n",
            170.0 + k as f64 * 0.2
        ));
    }
    let gpx = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<gpx version=\"1.1\" creator=\"test\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n\
         <metadata><name>{name}</name></metadata>\n<trk><name>{name}</name><trkseg>\n{points}</trkseg></trk>\n</gpx>\n"
    );
    std::fs::write(path, gpx).unwrap();
}

#[test]
fn script_in_a_gpx_name_shows_as_text() {
    let dir = out_dir();
    let gpx = dir.path().join("vienna <b>.gpx");
    write_gpx(&gpx, "&lt;script&gt;alert(&quot;gpx&quot;)&lt;/script&gt; Ring");
    let out = dir.path().join("out");
    let output = report_of(&[gpx.to_str().unwrap(), "--vehicle", "leaf-ze0"], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(entries(&out), vec!["vienna-b"]);
    let html = std::fs::read_to_string(out.join("vienna-b/index.html")).unwrap();
    assert_self_contained_page(&html);
    assert!(!html.contains("<script>"), "the GPX name must not become a script");
    assert!(html.contains("&lt;script&gt;alert(&quot;gpx&quot;)&lt;&#x2f;script&gt; Ring"), "it shows as text");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("vienna-b/run.json")).unwrap()).unwrap();
    assert_eq!(json["grid"], "at", "a route in Vienna takes Austria's Ember factor (not the thesis's)");
    assert_eq!(json["grid_factor"]["year"], 2025);
    assert!(json["grid_factor"]["source"].as_str().unwrap().starts_with("Ember"));
}

#[test]
fn measured_drive_with_positions_gets_a_track() {
    let dir = out_dir();
    let csv = dir.path().join("ring_drive.csv");
    let mut text = String::from("time_s,speed_kmh,lat,lon,elevation_m\n");
    let mut lat = 48.2000;
    for k in 0..300 {
        let v = if (20..280).contains(&k) { 30.0 } else { 0.0 };
        lat += v / 3.6 / 111_000.0;
        text.push_str(&format!("{k},{v},{lat:.7},16.3700000,{:.2}\n", 170.0 + k as f64 * 0.01));
    }
    std::fs::write(&csv, text).unwrap();
    let out = dir.path().join("out");
    let output = report_of(&[csv.to_str().unwrap(), "--vehicle", "leaf-ze0"], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    let html = std::fs::read_to_string(out.join("ring_drive/index.html")).unwrap();
    assert_eq!(section(&html, "route").matches("<svg").count(), 3);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("ring_drive/run.json")).unwrap()).unwrap();
    assert_eq!(json["scenario"]["name"], "real-drive", "a measured drive is a real drive");
    assert_eq!(json["drives"][0]["column"], "RWD");
    assert_eq!(json["grid"], "at");
}

#[test]
fn broken_gpx_is_refused_with_one_line_and_nothing_written() {
    let dir = out_dir();
    let gpx = dir.path().join("broken.gpx");
    std::fs::write(&gpx, "<gpx version=\"1.1\"><trk><trkseg><trkpt lat=\"91\" lon=\"0\"></trkpt></trkseg>").unwrap();
    let out = dir.path().join("out");
    assert_bad_input(&report_of(&[gpx.to_str().unwrap()], &out), &["broken.gpx"]);
    assert!(!out.join("broken").exists());
}

#[test]
fn random_stops_are_reproducible_from_the_seed() {
    let dir = out_dir();
    let results = |seed: &str, sub: &str| -> String {
        let out = dir.path().join(sub);
        let output = report_of(&[&nagoya(), "--profile", "p1-random", "--seed", seed, "--vehicle", "leaf-ze0"], &out);
        assert!(output.status.success(), "{}", stderr(&output));
        std::fs::read_to_string(out.join("nagoya/results.csv")).unwrap()
    };
    let first = results("5", "a");
    assert_eq!(first, results("5", "b"), "same seed, same results");
    assert_ne!(first, results("6", "c"), "another seed, other stops");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("a/nagoya/run.json")).unwrap()).unwrap();
    assert_eq!(json["seed"], 5);
    assert_eq!(json["drives"][0]["column"], "SDP1r");
}

// ---- what readers see: cards, hover values, map, warnings, the results schema ----

/// (label, headline) of every card in the "at a glance" section, per row.
fn glance_cards(html: &str) -> Vec<Vec<(String, String)>> {
    let glance = section(html, "glance");
    glance
        .split("<div class=\"glance-row\">")
        .skip(1)
        .map(|row| {
            row.split("<div class=\"label\">")
                .skip(1)
                .map(|card| {
                    let label = card[..card.find('<').unwrap()].to_string();
                    let big = &card[card.find("<div class=\"big\">").unwrap()..];
                    (label, big[..big.find("</div>").unwrap()].to_string())
                })
                .collect()
        })
        .collect()
}

#[test]
fn cards_lead_with_the_modes_unit_and_every_chart_answers_a_pointer() {
    let out = out_dir();
    let output = report_of(&[&nagoya(), "--profile", "all"], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let html = std::fs::read_to_string(out.path().join("nagoya/index.html")).unwrap();
    let rows = glance_cards(&html);
    assert_eq!(rows.len(), 4, "one card row per profile");
    for cards in &rows {
        assert_eq!(cards.len(), 5);
        for (label, big) in cards {
            let big = &big.replace("&#x2f;", "/");
            let leads_with = |unit: &str| big.find(unit).is_some_and(|i| big[..i].matches("<span").count() == 1);
            if label.ends_with(" ice") {
                assert!(leads_with("l/100 km") && !big.contains("kWh"), "{label}: {big}");
            } else if label.ends_with("all electric") {
                assert!(leads_with("kWh/100 km") && !big.contains("l/100 km"), "{label}: {big}");
            } else {
                assert!(leads_with("l/100 km") && big.contains("kWh/100 km"), "PHEV modes show both: {label}: {big}");
            }
        }
    }
    // Hover values: every line chart has a hover layer with a title per series and per group
    // of points; the titles carry the values with units.
    let timeseries = section(&html, "timeseries");
    let charts = timeseries.matches("<svg").count();
    assert!(charts >= 20, "{charts}");
    assert_eq!(timeseries.matches("<g class=\"hover\">").count(), charts, "every chart answers a pointer");
    let drive = section(&html, "drive");
    assert!(drive.contains("<title>target: "), "the target series has its title");
    assert!(drive.contains("<title>actual, x5-40e ice: "), "each actual trace has its title");
    assert!(drive.contains("<title>time: ") && drive.contains(" km/h\n"), "point groups list values with units");
    // The target is drawn last, thin and dashed, so it does not hide the actual traces.
    let legend = &drive[drive.find("Target and actual speed").unwrap()..];
    let legend = &legend[legend.find("<ul class=\"legend\">").unwrap()..];
    let legend = &legend[..legend.find("</ul>").unwrap()];
    assert!(legend.trim_end_matches("</li>").ends_with("</span>target"), "{legend}");
    assert!(legend.contains("swatch dashed\" style=\"--c: #191c20\"></span>target"), "{legend}");
    // The map: a latitude/longitude grid and distinct start and finish marks.
    let route = section(&html, "route");
    assert!(route.contains("° N") && route.contains("° E"), "grid labels");
    assert!(route.contains(">\nstart\n<") && route.contains(">\nfinish\n<"), "start and finish labelled");
    // Print and phone rules are in the page.
    for rule in ["@media print", "@page", "counter(pages)", "@media (max-width: 700px)", "::details-content"] {
        assert!(html.contains(rule), "{rule}");
    }
}

#[test]
fn warnings_are_shown_once_on_stderr_and_once_on_the_page() {
    let dir = out_dir();
    let gpx = dir.path().join("flat ring.gpx");
    // No elevation: the route stage warns, and every profile would repeat it.
    let mut points = String::new();
    for k in 0..60 {
        let lat = 48.20 + k as f64 * 0.0005;
        points.push_str(&format!("<trkpt lat=\"{lat:.6}\" lon=\"16.370000\"></trkpt>\n"));
    }
    std::fs::write(
        &gpx,
        format!("<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\" xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>\n{points}</trkseg></trk></gpx>\n"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let output = report_of(&[gpx.to_str().unwrap(), "--profile", "all", "--vehicle", "leaf-ze0"], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    let err = stderr(&output);
    let warnings: Vec<&str> = err.lines().filter_map(|l| l.strip_prefix("warning: ")).collect();
    assert!(warnings.iter().any(|w| w.contains("no elevation")), "{err}");
    let unique: std::collections::HashSet<&&str> = warnings.iter().collect();
    assert_eq!(unique.len(), warnings.len(), "each warning once on stderr: {err}");
    let html = std::fs::read_to_string(out.join("flat-ring/index.html")).unwrap();
    let page = section(&html, "warnings");
    for w in &warnings {
        let escaped = w.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('/', "&#x2f;");
        let shown = page.matches(&escaped).count() + if escaped != *w { page.matches(w).count() } else { 0 };
        assert_eq!(shown, 1, "{w:?} once on the page: {page}");
    }
    assert!(!page.contains("gpx crate") && !page.contains("kept for speed"), "plain words: {page}");
}

#[test]
fn report_results_use_the_one_results_schema_with_units() {
    use polars::prelude::*;
    use routes2report::results::{TEXT_COLUMNS, VALUE_COLUMNS};
    let out = out_dir();
    let output = report_of(&[&nagoya(), "--vehicle", "leaf-ze0"], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = out.path().join("nagoya");
    let mut expected = vec!["run"];
    for name in TEXT_COLUMNS {
        if name == "scenario" {
            expected.push("seed");
        }
        expected.push(name);
    }
    expected.extend(VALUE_COLUMNS.iter().map(|(name, _)| *name));
    let csv = std::fs::read_to_string(folder.join("results.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), expected.join(","), "the portfolio's header");
    let file = std::fs::File::open(folder.join("results.parquet")).unwrap();
    let mut reader = ParquetReader::new(file);
    let kv = reader.get_metadata().unwrap().key_value_metadata.clone().unwrap_or_default();
    for (name, unit) in VALUE_COLUMNS {
        assert!(kv.iter().any(|e| e.key == format!("unit:{name}") && e.value.as_deref() == Some(unit)), "{name}");
    }
    let frame = reader.finish().unwrap();
    let sha = frame.column("source_sha256").unwrap().str().unwrap().get(0).unwrap().to_string();
    assert_eq!(sha.len(), 64, "SHA-256 per row");
    assert_eq!(frame.column("source_path").unwrap().str().unwrap().get(0), Some(nagoya().as_str()));
    assert_eq!(frame.column("status").unwrap().str().unwrap().get(0), Some("ok"));
    assert_eq!(frame.column("drive").unwrap().str().unwrap().get(0), Some("SDP1"));
    assert_eq!(frame.column("profile").unwrap().str().unwrap().get(0), Some("p1"));
    let error = frame.column("control_error_pct").unwrap().f64().unwrap().get(0).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    let fraction = json["results"][0]["relative_control_error"].as_f64().unwrap();
    assert!((error - fraction * 100.0).abs() < 1e-9, "control error in %: {error} vs {fraction}");
    assert_eq!(frame.column("error").unwrap().null_count(), frame.height(), "no error: null, not \"\"");
}

/// A measured drive of 5 minutes starting at (lat, lon): 30 km/h northwards.
fn measured_drive_at(dir: &Path, name: &str, lat0: f64, lon: f64) -> PathBuf {
    let csv = dir.join(format!("{name}.csv"));
    let mut text = String::from("time_s,speed_kmh,lat,lon,elevation_m\n");
    let mut lat = lat0;
    for k in 0..300 {
        let v = if (20..280).contains(&k) { 30.0 } else { 0.0 };
        lat += v / 3.6 / 111_000.0;
        text.push_str(&format!("{k},{v},{lat:.7},{lon:.7},50\n"));
    }
    std::fs::write(&csv, text).unwrap();
    csv
}

fn results_column(dir: &Path, name: &str) -> Vec<String> {
    let mut reader = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let idx = reader.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    reader.records().map(|r| r.unwrap()[idx].to_string()).collect()
}

/// Issue 25: drives in Seoul, Toronto, Strasbourg and Helsinki carry their countries' Ember
/// factors (value, source, year) in results.csv, run.json and on the page, with the charging
/// losses counted; battery and fuel per 100 km are columns of their own. The country is given
/// with --grid and also taken from the drive's start (OpenStreetMap boundaries, issue 21): both
/// give the city's own country.
#[test]
fn ember_factors_of_four_cities_reach_results_json_and_page() {
    let dir = out_dir();
    for (city, lat, lon, code, g_per_kwh, year) in [
        ("seoul", 37.5665, 126.9780, "kr", 415.5, 2024),
        ("toronto", 43.6532, -79.3832, "ca", 185.3, 2024),
        ("strasbourg", 48.5734, 7.7521, "fr", 41.8, 2025),
        ("helsinki", 60.1699, 24.9384, "fi", 56.8, 2025),
    ] {
        let csv = measured_drive_at(dir.path(), city, lat, lon);
        for by_flag in [true, false] {
            let out = dir.path().join(format!("out-{city}-{by_flag}"));
            let mut args = vec![
                csv.to_str().unwrap(),
                "--vehicle",
                "leaf-ze0",
                "--vehicle",
                "x5-40e",
                "--mode",
                "electric",
                "--mode",
                "ice",
            ];
            if by_flag {
                args.extend_from_slice(&["--grid", code]);
            }
            let output = report_of(&args, &out);
            assert!(output.status.success(), "{}", stderr(&output));
            let folder = out.join(city);
            let grid = results_column(&folder, "grid");
            let found = grid[0].clone();
            assert_eq!(found, code, "{city} (by flag: {by_flag})");
            let row = routes2report::grid_factors::by_code(&found).expect("a country row");
            assert!(results_column(&folder, "grid_source").iter().all(|s| s.starts_with("Ember")), "{city}");
            for (k, factor) in results_column(&folder, "grid_kg_per_kwh").iter().enumerate() {
                assert_eq!(factor.parse::<f64>().unwrap(), row.kg_per_kwh, "{city} row {k}");
            }
            assert!(results_column(&folder, "grid_year").iter().all(|y| y.parse::<f64>().unwrap() == row.year as f64));
            assert!((row.kg_per_kwh * 1000.0 - g_per_kwh).abs() < 0.05 && row.year == year, "{row:?}");
            // CO2 of electricity = battery kWh / 0.86 x factor; battery and fuel per 100 km.
            let battery =
                results_column(&folder, "battery_kwh").iter().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
            let co2 = results_column(&folder, "co2_selected_kg")
                .iter()
                .map(|v| v.parse::<f64>().unwrap())
                .collect::<Vec<_>>();
            let modes = results_column(&folder, "mode");
            let per100 = results_column(&folder, "battery_kwh_per_100km");
            let fuel100 = results_column(&folder, "fuel_l_per_100km");
            for k in 0..modes.len() {
                if modes[k] == "electric" {
                    let expected = battery[k] / 0.86 * row.kg_per_kwh;
                    assert!((co2[k] - expected).abs() < 1e-9 * expected.max(1e-9), "{city}: {} vs {expected}", co2[k]);
                    assert!(per100[k].parse::<f64>().unwrap() > 5.0 && fuel100[k].parse::<f64>().unwrap() == 0.0);
                } else {
                    assert!(fuel100[k].parse::<f64>().unwrap() > 3.0, "{city}: ICE fuel per 100 km");
                }
            }
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
            assert_eq!(json["grid_factor"]["code"], found.as_str());
            assert_eq!(json["grid_factor"]["year"], row.year);
            assert_eq!(json["charging_efficiency"], 0.86);
            assert_eq!(json["results"][0]["grid_factor"]["source"], json["grid_factor"]["source"]);
            let html = std::fs::read_to_string(folder.join("index.html")).unwrap();
            let html = html.replace("&#x2f;", "/");
            let header = &html[..html.find("</header>").unwrap()];
            assert!(header.contains(&format!("{:.3} kg CO2-eq/kWh", row.kg_per_kwh)), "{city}: factor in the header");
            assert!(header.contains(&row.year.to_string()) && header.contains("Ember"), "{city}: year and source");
            assert!(!section(&html, "timeseries").contains("(Japan)"), "{city}: no thesis grids in the run lines");
        }
    }
}

#[test]
fn grids_lists_the_codes_and_a_bad_grid_names_them() {
    let output = run(&["grids"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    assert!(text.lines().count() > 200, "every country row");
    assert!(text.contains("japan") && text.contains("per battery kWh (thesis)"));
    assert!(text.lines().any(|l| l.starts_with("fr ") && l.contains("41.8") && l.contains("2025")), "{text}");
    let bad = run(&["nedc", "--grid", "xx", "--out", out_dir().path().to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(2));
    let message = stderr(&bad);
    assert!(
        message.contains("routes2report grids") && message.contains("japan, austria, ") && message.contains(" fr,"),
        "{message}"
    );
}

/// Issue 28: an unknown grid code in a file (a scenario's `grid`, a sidecar's `region`) is refused
/// where it is read, naming the file, the line, the code and the known codes; no grid of an
/// unknown code exists to carry a missing factor into a run.
#[test]
fn an_unknown_grid_code_in_a_file_is_refused_where_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = stdout(&run(&["scenario", "real-drive"])).replace("grid = \"japan\"", "grid = \"xx\"");
    let line = scenario.lines().position(|l| l == "grid = \"xx\"").expect("the scenario has a grid line") + 1;
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, scenario).unwrap();
    let bad = run(&["simulate", "--cycle", "nedc", "--vehicle", "leaf-ze0", "--scenario", path.to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    let message = stderr(&bad);
    assert!(message.contains(&format!("bad.toml: line {line}")) && message.contains("xx"), "{message}");
    assert!(message.contains("japan, austria, ") && message.contains(" fr,"), "{message}");
    // A route's sidecar with an unknown region.
    std::fs::copy(root().join("routes/nagoya.gpx"), dir.path().join("r.gpx")).unwrap();
    std::fs::write(dir.path().join("r.toml"), "region = \"zz\"\n").unwrap();
    let route = dir.path().join("r.gpx");
    let bad = run(&["simulate", "--cycle", route.to_str().unwrap(), "--vehicle", "leaf-ze0"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    let message = stderr(&bad);
    assert!(
        message.contains("r.toml: line 1") && message.contains("zz") && message.contains("japan, austria, "),
        "{message}"
    );
}

/// The visible text of an HTML fragment (tags dropped, the few entities the templates write
/// decoded).
fn text_of(html: &str) -> String {
    let mut out = String::new();
    let mut in_tag = false;
    for c in html.chars() {
        match c {
            '<' => in_tag = true,
            '>' => {
                in_tag = false;
                out.push(' ');
            }
            _ if !in_tag => out.push(c),
            _ => {}
        }
    }
    out.replace("&#x2f;", "/").replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"")
}

/// The cells of each row of the table with `id` (header row first).
fn table_cells(html: &str, id: &str) -> Vec<Vec<String>> {
    let start = html.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("table {id} missing"));
    let table = &html[start..start + html[start..].find("</table>").unwrap()];
    let table = &table[table.find("<thead").unwrap_or(0)..];
    table
        .split("<tr")
        .skip(1)
        .map(|row| {
            let mut cells = Vec::new();
            let mut rest = row;
            while let Some(open) = rest.find("<t") {
                let after = &rest[open..];
                let Some(gt) = after.find('>') else { break };
                let Some(close) = after.find("</t") else { break };
                cells.push(text_of(&after[gt + 1..close]).trim().to_string());
                rest = &after[close + 3..];
            }
            cells
        })
        .filter(|cells| !cells.is_empty())
        .collect()
}

/// Words of letters, digits and inner hyphens ("leaf-ze0", "Drive", "SDP1").
fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_alphanumeric() || c == '-'))
        .map(|w| w.trim_matches('-'))
        .filter(|w| w.chars().any(char::is_alphabetic))
        .map(str::to_string)
        .collect()
}

/// Issue 25's "done when", in a real browser: on the Nagoya page the verdict names the run with
/// the lowest CO2 (from run.json); each energy-flow table closes to its run's total within
/// 0.1 % (as printed, and against run.json); at 1280 px no table is cut (each fits its box or
/// sits in a scroll container, and the page itself never scrolls sideways; measured in the
/// browser by a script added to a copy of the page); printed to PDF, no word of a table is
/// broken (every word pdftotext finds that is not a word of the page is a piece of one: none
/// may be). Screenshots and the PDF are kept in target/tmp (verdict-1280.png, verdict-360.png,
/// verdict-print.pdf).
#[test]
#[ignore = "needs chromium and poppler-utils (pdftotext); .ci/run runs it"]
fn verdict_flow_and_layout_in_headless_chromium() {
    let browser = browser_or_fail(true);
    let out = out_dir();
    let output = report_of(&[&nagoya()], out.path());
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = out.path().join("nagoya");
    let html = std::fs::read_to_string(folder.join("index.html")).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    let avm: Vec<&serde_json::Value> =
        json["results"].as_array().unwrap().iter().filter(|r| r["model"] == "avm").collect();
    let label = |r: &serde_json::Value| -> String {
        let mode = match r["mode"].as_str().unwrap() {
            "ice" => "ice",
            "electric" => "all electric",
            "hybrid" => "hybrid",
            "plugin" => "plug-in hybrid",
            other => panic!("mode {other}"),
        };
        format!("{} {mode}", r["vehicle"].as_str().unwrap())
    };
    let lowest = avm
        .iter()
        .min_by(|a, b| a["co2_selected_kg"].as_f64().unwrap().total_cmp(&b["co2_selected_kg"].as_f64().unwrap()))
        .unwrap();

    // The verdict, as the browser shows it.
    let profile = out_dir();
    let dom = headless(&browser, profile.path())
        .arg("--dump-dom")
        .arg(format!("file://{}", folder.join("index.html").display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout).to_string();
    let verdict = text_of(section(&dom, "verdict"));
    let co2_line = verdict.split("Lowest CO2").nth(1).expect("a CO2 verdict line");
    let co2_line = &co2_line[..co2_line.find("Lowest energy").unwrap_or(co2_line.len())];
    assert!(co2_line.contains(&format!("{}, ", label(lowest))), "the verdict names {}: {co2_line}", label(lowest));
    assert!(dom.find("id=\"verdict\"").unwrap() < dom.find("id=\"glance\"").unwrap(), "the verdict comes first");

    // The energy flow closes to each run's total (printed figures and run.json).
    let rows = table_cells(&html, "flow-1");
    let header = &rows[0];
    let total_row = rows.iter().find(|r| r[0].starts_with("Total energy")).expect("a total row");
    let parts: Vec<&Vec<String>> = rows[1..].iter().take_while(|r| !r[0].starts_with("Total energy")).collect();
    assert!(parts.len() >= 8, "{parts:?}");
    for col in 1..header.len() {
        let sum: f64 = parts.iter().map(|r| r[col].parse::<f64>().unwrap()).sum();
        let total: f64 = total_row[col].parse().unwrap();
        assert!((sum - total).abs() <= 0.001 * total.abs(), "{}: parts {sum} vs total {total}", header[col]);
        let run = avm.iter().find(|r| label(r) == header[col]).unwrap_or_else(|| panic!("run {}", header[col]));
        let exact = run["energy_kwh"].as_f64().unwrap();
        assert!((sum - exact).abs() <= 0.001 * exact.abs(), "{}: parts {sum} vs run.json {exact}", header[col]);
    }

    // No table cut at 1280 px: measured by the browser on a copy of the page with a checker.
    let checker = r#"<script>
addEventListener("load", function () {
  var bad = [];
  document.querySelectorAll("table").forEach(function (t) {
    var box = t.parentElement, scrolls = false;
    for (var e = t.parentElement; e && e !== document.body; e = e.parentElement) {
      var o = getComputedStyle(e).overflowX;
      if (o === "auto" || o === "scroll") { scrolls = true; box = e; break; }
    }
    var fits = t.scrollWidth <= box.clientWidth + 1;
    if (!fits && !scrolls) bad.push((t.closest("[id]") || t).id + " " + t.scrollWidth + ">" + box.clientWidth);
  });
  if (document.documentElement.scrollWidth > innerWidth + 1) bad.push("page " + document.documentElement.scrollWidth);
  var pre = document.createElement("pre"); pre.id = "layout-check";
  pre.textContent = "LAYOUT:" + (bad.length ? bad.join("; ") : "ok") + ":END";
  document.body.appendChild(pre);
});
</script></body>"#;
    let checked = folder.join("checked.html");
    std::fs::write(&checked, html.replace("</body>", checker)).unwrap();
    for width in [1280, 360] {
        let profile = out_dir();
        let dom = headless(&browser, profile.path())
            .arg(format!("--window-size={width},2000"))
            .arg("--virtual-time-budget=3000")
            .arg("--dump-dom")
            .arg(format!("file://{}", checked.display()))
            .output()
            .unwrap();
        let dom = String::from_utf8_lossy(&dom.stdout);
        let result = dom
            .split("<pre id=\"layout-check\">LAYOUT:")
            .nth(1)
            .and_then(|r| r.split(":END").next())
            .expect("the checker ran");
        assert_eq!(result, "ok", "at {width} px");
        let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("verdict-{width}.png"));
        let profile = out_dir();
        headless(&browser, profile.path())
            .arg(format!("--screenshot={}", shot.display()))
            .arg(format!("--window-size={width},3000"))
            .arg("--hide-scrollbars")
            .arg(format!("file://{}", folder.join("index.html").display()))
            .output()
            .unwrap();
    }

    // Printed: no word of a table broken.
    let pdf = Path::new(env!("CARGO_TARGET_TMPDIR")).join("verdict-print.pdf");
    let _ = std::fs::remove_file(&pdf);
    let profile = out_dir();
    headless(&browser, profile.path())
        .arg(format!("--print-to-pdf={}", pdf.display()))
        .arg("--no-pdf-header-footer")
        .arg(format!("file://{}", folder.join("index.html").display()))
        .output()
        .unwrap();
    let text = Command::new("pdftotext").arg(&pdf).arg("-").output().expect("pdftotext runs");
    let text = String::from_utf8_lossy(&text.stdout).replace('\u{fb01}', "fi").replace('\u{fb02}', "fl");
    let page_words: std::collections::HashSet<String> =
        words(&text_of(&html)).into_iter().chain(["page", "of", "routes2report"].map(String::from)).collect();
    let mut table_words: std::collections::HashSet<String> = std::collections::HashSet::new();
    for (idx, _) in html.match_indices("<table") {
        let end = idx + html[idx..].find("</table>").unwrap();
        table_words.extend(words(&text_of(&html[idx..end])));
    }
    let broken: Vec<String> = words(&text)
        .into_iter()
        .filter(|w| !page_words.contains(w))
        .filter(|w| table_words.iter().any(|t| t.len() > w.len() && t.contains(w.as_str())))
        .collect();
    assert!(broken.is_empty(), "pieces of table words in the PDF: {broken:?}");
}

/// Issue 25: an edited scenario's `grid` is honoured in the main job (the drive's country does
/// not override it), as in a portfolio.
#[test]
fn a_scenario_files_grid_wins_over_the_drives_country() {
    let dir = out_dir();
    let csv = measured_drive_at(dir.path(), "vienna", 48.2000, 16.3700);
    let preset = run(&["scenario", "real-drive"]);
    assert!(preset.status.success(), "{}", stderr(&preset));
    let text = stdout(&preset);
    let grid_line = text.lines().find(|l| l.starts_with("grid =")).expect("a grid line").to_string();
    let edited = text.replace(&grid_line, "grid = \"de\"");
    let scenario = dir.path().join("mine.toml");
    std::fs::write(&scenario, edited).unwrap();
    let out = dir.path().join("out");
    let output =
        report_of(&[csv.to_str().unwrap(), "--vehicle", "leaf-ze0", "--scenario", scenario.to_str().unwrap()], &out);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("vienna/run.json")).unwrap()).unwrap();
    assert_eq!(json["grid"], "de", "the scenario file's grid, not Austria's");
    assert!(results_column(&out.join("vienna"), "grid").iter().all(|g| g == "de"));
}

/// Issue 25: a file with several drives shows the trip's total length and ranks the options on
/// the whole trip; the route facts (one route) are not repeated in every drive's column.
#[test]
fn several_drives_show_the_trip_total() {
    let out = out_dir();
    let output = report_of(
        &[
            &fixture("gpx/selfmade_three-routes.gpx"),
            "--vehicle",
            "leaf-ze0",
            "--vehicle",
            "x5-40e",
            "--mode",
            "electric",
            "--mode",
            "ice",
        ],
        out.path(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let html = std::fs::read_to_string(out.path().join("selfmade_three-routes/index.html")).unwrap();
    let header = &html[..html.find("</header>").unwrap()];
    assert!(header.contains("in 3 drives (trip total)"), "trip length in the header");
    let verdict = section(&html, "verdict");
    assert!(verdict.contains("On the whole trip (3 drives summed)"), "{verdict}");
    assert!(verdict.contains("less than the next"), "a comparison: {verdict}");
    assert!(!section(&html, "drive").contains("Route length"), "no route facts repeated per drive");
    assert_eq!(
        html.matches("id=\"flow-").count() - html.matches("id=\"flow-drive-").count(),
        3,
        "a flow table per drive"
    );
}
