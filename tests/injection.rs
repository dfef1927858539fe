//! Issue 32, item 2: text from outside reaches the files the product writes only through the
//! format's serializer or escaper (review repros on `vehicles from-epa`, `validate --epa` and
//! `validate --tests`). The list `fixtures/epa/hostile_make_model.csv` is MU-CONV-1 of the
//! made-up list with a make that holds newlines and a live TOML key, and a model with ESC, NUL,
//! U+2028 and U+202E.

use crate::util::{run, run_json, stderr};

const HOSTILE: &str = "fixtures/epa/hostile_make_model.csv";
const LIST: &str = "fixtures/epa/made_up_test_car_list.csv";

/// True when `text` holds a control character other than a line feed (or a bidirectional
/// control or line/paragraph separator).
fn has_raw_controls(text: &str) -> bool {
    text.chars().any(|c| {
        (c.is_control() && c != '\n')
            || matches!(c, '\u{2028}' | '\u{2029}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
    })
}

#[test]
fn from_epa_header_cannot_be_injected_and_the_file_loads_as_the_fitted_vehicle() {
    let dir = tempfile::tempdir().unwrap();
    let write = |list: &str, id: &str, name: &str| {
        let out = dir.path().join(name);
        let output = run(&["vehicles", "from-epa", list, "--vehicle-id", id, "--out", out.to_str().unwrap()]);
        assert!(output.status.success(), "{}", stderr(&output));
        out
    };
    let hostile = write(HOSTILE, "MU-HOSTILE-1", "hostile.toml");
    let honest = write(LIST, "MU-CONV-1", "honest.toml");
    let text = std::fs::read_to_string(&hostile).unwrap();
    // No raw control character anywhere (TOML strings escape them), none of the separators or
    // bidirectional controls in the comment header, and no line of the header is a key.
    assert!(!text.chars().any(|c| c.is_control() && c != '\n'), "{text:?}");
    assert!(text.lines().filter(|l| l.starts_with('#')).all(|l| !has_raw_controls(l)), "{text:?}");
    let value: toml::Table = toml::from_str(&text).unwrap();
    assert!(!value.contains_key("ice_mode_recuperation_share"), "{text}");
    // The file loads and drives as the same car as the honest list's.
    let l100 = |path: &std::path::Path| {
        let json = run_json(&[
            "simulate",
            "--vehicle",
            path.to_str().unwrap(),
            "--cycle",
            "udds",
            "--mode",
            "ice",
            "--format",
            "json",
        ]);
        json["l_per_100km"].as_f64().unwrap()
    };
    assert_eq!(l100(&hostile), l100(&honest));
}

#[test]
fn validate_epa_csv_and_page_carry_no_raw_controls() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("epa");
    let output = run(&["validate", "--epa", HOSTILE, "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let csv = std::fs::read_to_string(out.join("epa-validation.csv")).unwrap();
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    // The CSV's quoted make keeps its line feeds only inside quotes; no ESC, NUL or bidi.
    assert!(!has_raw_controls(&csv), "{csv:?}");
    assert!(!page.contains('\u{1b}') && !page.contains('\0') && !page.contains('\u{202e}'), "raw controls on the page");
    assert!(csv.contains("MU-HOSTILE-1"), "{csv}");
}

#[test]
fn validate_tests_csv_and_page_carry_no_raw_esc() {
    let dir = tempfile::tempdir().unwrap();
    let udds = crate::util::root().join("fixtures/d3/90000001_udds_test_data.txt");
    let manifest = dir.path().join("tests.toml");
    let text = format!("[[test]]\nfile = {:?}\ncycle = \"UDDS\\u001b[31m\\u0000\\u202e\"\n", udds.to_str().unwrap());
    std::fs::write(&manifest, text).unwrap();
    let out = dir.path().join("v");
    let output = run(&["validate", "--tests", manifest.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!has_raw_controls(&csv), "{csv:?}");
    assert!(!page.contains('\u{1b}') && !page.contains('\0') && !page.contains('\u{202e}'), "raw controls on the page");
}

#[test]
fn a_route_named_with_esc_leaves_no_raw_controls_in_results_csv_or_page() {
    let dir = tempfile::tempdir().unwrap();
    let name = "r\u{1b}[31m\u{202e}.gpx";
    std::fs::copy(crate::util::root().join("routes/nagoya.gpx"), dir.path().join(name)).unwrap();
    let output = crate::util::run_in(dir.path(), &[name, "--vehicle", "leaf-ze0", "--out", "o"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = std::fs::read_dir(dir.path().join("o")).unwrap().next().unwrap().unwrap().path();
    let csv = std::fs::read_to_string(folder.join("results.csv")).unwrap();
    assert!(!has_raw_controls(&csv), "{csv:?}");
    assert!(csv.contains("r\\e[31m\\u{202e}.gpx"), "{csv}");
    let page = std::fs::read_to_string(folder.join("index.html")).unwrap();
    assert!(!page.contains('\u{1b}') && !page.contains('\u{202e}'), "raw controls on the page");
}
