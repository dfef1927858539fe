//! `portfolio` and `merge` end to end, over the self-made fixtures in fixtures/portfolio/
//! (copied to a temporary folder so that outputs and edits stay out of the repository).

use std::path::{Path, PathBuf};

use crate::util::{assert_bad_input, copy_tree, read, root, run_in, stderr};

/// A copy of fixtures/portfolio in a fresh temporary folder.
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_tree(&root().join("fixtures/portfolio"), dir.path());
    dir
}

/// The index page with minijinja's escaped slashes decoded.
fn index_page(path: PathBuf) -> String {
    String::from_utf8(read(path)).unwrap().replace("&#x2f;", "/")
}

fn csv_rows(dir: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let mut rows = vec![header];
    for record in reader.records() {
        rows.push(record.unwrap().iter().map(String::from).collect());
    }
    rows
}

fn column(rows: &[Vec<String>], name: &str) -> Vec<String> {
    let idx = rows[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    rows[1..].iter().map(|r| r[idx].clone()).collect()
}

#[test]
fn broken_route_is_reported_and_the_rest_finish() {
    let ws = workspace();
    let out = run_in(ws.path(), &["portfolio", "portfolio.toml"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let rows = csv_rows(&ws.path().join("out"));
    let status = column(&rows, "status");
    let route = column(&rows, "route");
    // 4 drives x (x5-40e: 4 modes + leaf-ze0: electric).
    assert_eq!(status.len(), 20);
    for (s, r) in status.iter().zip(&route) {
        assert_eq!(s == "failed", r == "drives/broken.csv", "{r}: {s}");
    }
    let errors = column(&rows, "error");
    assert!(errors.iter().any(|e| e.contains("drives/broken.csv: line 4")), "{errors:?}");
    let kwh = column(&rows, "kwh_per_100km");
    assert!(kwh.iter().zip(&status).all(|(v, s)| (s == "ok") == v.parse::<f64>().is_ok_and(|v| v > 0.0)));

    let index = index_page(ws.path().join("out/index.html"));
    let failures = index.find("Failures (5)").expect("failures listed");
    assert!(failures < index.find("Summary per route").unwrap(), "failures on top");
    assert!(index.contains("leaf-ze0: ice, hybrid, plugin not run"), "skip rule stated");
    assert!(
        index.contains("<svg")
            && !index.contains("<script src")
            && !index.contains("src=\"http")
            && !index.contains("href=\"http")
    );
    // Good routes link to their report; the broken one has none.
    let reports = column(&rows, "report");
    for (report, r) in reports.iter().zip(&route) {
        assert_eq!(report.is_empty(), r == "drives/broken.csv", "{r}: {report}");
        if !report.is_empty() {
            assert!(ws.path().join("out").join(report).is_file(), "{report}");
            assert!(index.contains(&format!("href=\"{report}\"")));
        }
    }
}

#[test]
fn faults_of_vehicles_and_files_are_isolated() {
    let ws = workspace();
    let out = run_in(ws.path(), &["portfolio", "faults.toml"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let rows = csv_rows(&ws.path().join("faults-out"));
    let ids = column(&rows, "run_id");
    let status = column(&rows, "status");
    let errors = column(&rows, "error");
    let find = |needle: &str| ids.iter().position(|id| id.contains(needle)).unwrap();
    let good = find("drives/city.csv | - | - | auto | leaf-ze0");
    assert_eq!(status[good], "ok");
    let tiny = find("drives/city.csv | - | - | auto | vehicles/tiny-battery.toml");
    assert_eq!(status[tiny], "incomplete");
    assert!(errors[tiny].contains("battery empty"), "{}", errors[tiny]);
    let impossible = find("drives/city.csv | - | - | auto | vehicles/impossible.toml");
    assert_eq!(status[impossible], "failed");
    assert!(errors[impossible].contains("engine_min_power_kw"), "{}", errors[impossible]);
    let missing = find("drives/missing.csv | - | - | auto | leaf-ze0");
    assert!(errors[missing].contains("cannot read"), "{}", errors[missing]);
}

#[test]
fn rerun_reuses_results_and_is_byte_identical() {
    let ws = workspace();
    let first = run_in(ws.path(), &["portfolio", "portfolio.toml"]);
    assert!(stderr(&first).contains("0 reused"), "{}", stderr(&first));
    let parquet = read(ws.path().join("out/results.parquet"));
    let csv = read(ws.path().join("out/results.csv"));

    let page = ws.path().join("out/routes").join(csv_rows(&ws.path().join("out"))[6][5].trim_start_matches("routes/"));
    let page_bytes = read(page.clone());

    let second = run_in(ws.path(), &["portfolio", "portfolio.toml"]);
    assert_eq!(second.status.code(), Some(1));
    assert!(stderr(&second).contains("20 runs over 4 routes, 15 reused"), "{}", stderr(&second));
    assert_eq!(read(page), page_bytes, "unchanged routes keep their report pages");
    assert_eq!(read(ws.path().join("out/results.parquet")), parquet);
    assert_eq!(read(ws.path().join("out/results.csv")), csv);

    let forced = run_in(ws.path(), &["portfolio", "portfolio.toml", "--force"]);
    assert!(stderr(&forced).contains("0 reused"), "{}", stderr(&forced));
    assert_eq!(read(ws.path().join("out/results.parquet")), parquet);

    // A fresh folder elsewhere, one thread: the same bytes.
    let other = run_in(ws.path(), &["portfolio", "portfolio.toml", "--out", "elsewhere", "--jobs", "1"]);
    assert_eq!(other.status.code(), Some(1));
    assert_eq!(read(ws.path().join("elsewhere/results.parquet")), parquet);
    assert_eq!(read(ws.path().join("elsewhere/results.csv")), csv);

    // One changed route: only its runs are recomputed.
    let hills = ws.path().join("drives/hills.csv");
    let text = std::fs::read_to_string(&hills).unwrap().replace("120,70", "120,75");
    std::fs::write(&hills, text).unwrap();
    let changed = run_in(ws.path(), &["portfolio", "portfolio.toml"]);
    assert!(stderr(&changed).contains("10 reused"), "{}", stderr(&changed));
}

#[test]
fn shards_merge_into_the_unsharded_results() {
    let ws = workspace();
    run_in(ws.path(), &["portfolio", "portfolio.toml"]);
    let mut dirs = Vec::new();
    for i in 0..3 {
        let shard = format!("{i}/3");
        let out = run_in(ws.path(), &["portfolio", "portfolio.toml", "--shard", &shard]);
        assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
        let dir = format!("out-shard-{i}-of-3");
        assert!(ws.path().join(&dir).join("portfolio.json").is_file(), "{dir}");
        dirs.push(dir);
    }
    let mut args = vec!["merge", "--out", "merged"];
    args.extend(dirs.iter().map(String::as_str));
    let merged = run_in(ws.path(), &args);
    assert_eq!(merged.status.code(), Some(1), "failures carry over: {}", stderr(&merged));
    assert_eq!(read(ws.path().join("merged/results.csv")), read(ws.path().join("out/results.csv")));
    assert_eq!(read(ws.path().join("merged/results.parquet")), read(ws.path().join("out/results.parquet")));
    for row in csv_rows(&ws.path().join("merged")).iter().skip(1) {
        let report = &row[5];
        assert!(report.is_empty() || ws.path().join("merged").join(report).is_file(), "{report}");
    }

    // A missing shard is refused.
    let incomplete = run_in(ws.path(), &["merge", "--out", "partial", &dirs[0], &dirs[1]]);
    assert_bad_input(&incomplete, &["missing 2/3"]);
    assert!(!ws.path().join("partial/results.csv").exists());
}

#[test]
fn baseline_flags_the_changed_route() {
    let ws = workspace();
    run_in(ws.path(), &["portfolio", "portfolio.toml", "--out", "last-night"]);
    let hills = ws.path().join("drives/hills.csv");
    let text = std::fs::read_to_string(&hills).unwrap().replace("120,70", "120,90").replace("180,70", "180,90");
    std::fs::write(&hills, text).unwrap();
    let out = run_in(ws.path(), &["portfolio", "portfolio.toml", "--out", "tonight", "--baseline", "last-night"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let index = index_page(ws.path().join("tonight/index.html"));
    let start = index.find("Changes against the baseline").expect("baseline section");
    let section = &index[start..start + index[start..].find("</section>").unwrap()];
    assert!(section.contains("drives/hills.csv"), "{section}");
    assert!(!section.contains("drives/city.csv") && !section.contains("drives/highway.csv"), "{section}");
    assert!(section.contains("15 runs compared"), "{section}");
    assert!(section.contains("kWh/100 km") && section.contains("CO2 kg"), "{section}");
    // A fresh folder reuses the unchanged runs from the baseline.
    assert!(stderr(&out).contains("20 runs over 4 routes, 10 reused"), "{}", stderr(&out));
}

#[test]
fn bad_manifests_and_arguments_exit_2() {
    let ws = workspace();
    std::fs::write(ws.path().join("typo.toml"), "routes = [\"drives/*.csv\"]\nvehicle = [\"x5-40e\"]\n").unwrap();
    assert_bad_input(&run_in(ws.path(), &["portfolio", "typo.toml"]), &["typo.toml", "line 2", "vehicle"]);
    std::fs::write(ws.path().join("nomatch.toml"), "routes = [\"drives/*.gpx\"]\n").unwrap();
    assert_bad_input(
        &run_in(ws.path(), &["portfolio", "nomatch.toml"]),
        &["nomatch.toml", "routes[0] (line 1)", "matches"],
    );
    std::fs::write(ws.path().join("mode.toml"), "routes = [\"drives/*.csv\"]\nmodes = [\"ice\",\n \"warp\"]\n")
        .unwrap();
    assert_bad_input(&run_in(ws.path(), &["portfolio", "mode.toml"]), &["mode.toml", "modes[1] (line 3)"]);
    std::fs::write(
        ws.path().join("none.toml"),
        "routes = [\"drives/*.csv\"]\nvehicles = [\"leaf-ze0\"]\nmodes = [\"ice\"]\n",
    )
    .unwrap();
    assert_bad_input(&run_in(ws.path(), &["portfolio", "none.toml"]), &["none.toml", "modes"]);
    assert_bad_input(&run_in(ws.path(), &["portfolio", "portfolio.toml", "--shard", "2/2"]), &["--shard"]);
    assert_bad_input(&run_in(ws.path(), &["portfolio", "portfolio.toml", "--jobs", "0"]), &["--jobs"]);
    assert_bad_input(&run_in(ws.path(), &["portfolio", "portfolio.toml", "--baseline", "drives"]), &["--baseline"]);
    // An existing folder that is not a portfolio output is never replaced.
    assert_bad_input(&run_in(ws.path(), &["portfolio", "portfolio.toml", "--out", "drives"]), &["--out", "drives"]);
    assert!(ws.path().join("drives/city.csv").is_file());
}

#[test]
fn gpx_routes_run_per_profile_and_seed_and_track_their_sidecar() {
    let ws = workspace();
    let out = run_in(ws.path(), &["portfolio", "gpx.toml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let rows = csv_rows(&ws.path().join("gpx-out"));
    let ids = column(&rows, "run_id");
    assert_eq!(
        ids,
        [
            "drives/city.csv | - | - | auto | leaf-ze0 | electric",
            "tracks/loop.gpx | p1 | 1 | auto | leaf-ze0 | electric",
            "tracks/loop.gpx | p1 | 2 | auto | leaf-ze0 | electric",
            "tracks/loop.gpx | p3 | 1 | auto | leaf-ze0 | electric",
            "tracks/loop.gpx | p3 | 2 | auto | leaf-ze0 | electric",
        ]
    );
    let index = index_page(ws.path().join("gpx-out/index.html"));
    assert!(index.contains("profiles and seeds apply to GPX routes only"));
    // One report page per scenario: every seed and profile of the route on the same page,
    // which shows the spread over the seeds and draws one representative seed per profile.
    let reports = column(&rows, "report");
    assert!(reports[0].ends_with("/index.html") && !reports[0].contains("seed"), "{}", reports[0]);
    assert!(reports[1].starts_with("routes/loop") && reports[1].ends_with("/index.html"), "{}", reports[1]);
    assert!(!reports[1].contains("seed"), "{}", reports[1]);
    assert!(reports[1..].iter().all(|r| *r == reports[1]), "{reports:?}");
    for report in &reports {
        let page = String::from_utf8(read(ws.path().join("gpx-out").join(report))).unwrap();
        assert!(page.starts_with("<!DOCTYPE html>") && page.contains("<svg"), "{report}");
    }
    let page = String::from_utf8(read(ws.path().join("gpx-out").join(&reports[1]))).unwrap();
    assert!(page.contains("Spread over seeds") && page.contains("id=\"seed-spread\""), "no seed spread");
    // Both seeds counted per profile x vehicle x mode; one seed drawn per profile.
    assert!(page.matches(">2</td>").count() >= 2, "seed counts");
    assert!(page.matches("(seed ").count() >= 2, "drawn seed named per drive");
    // A street-class sidecar beside the GPX changes the drive: its runs are recomputed.
    std::fs::write(ws.path().join("tracks/loop.toml"), "[[range]]\nfrom_m = 0\nclass = \"highway\"\n").unwrap();
    let again = run_in(ws.path(), &["portfolio", "gpx.toml"]);
    assert!(stderr(&again).contains("5 runs over 2 routes, 1 reused"), "{}", stderr(&again));
    let before = column(&rows, "kwh_per_100km");
    let after = column(&csv_rows(&ws.path().join("gpx-out")), "kwh_per_100km");
    assert_eq!(before[0], after[0]);
    assert_ne!(before[1], after[1]);
}
