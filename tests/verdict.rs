//! The verdict is fair (issues 29 and 32): only runs that covered the whole distance are ranked,
//! per km; a run that stopped early is listed apart with where, why and what charging finishes
//! the trip; alternative profiles of one drive are never summed; `run.json` carries it.

use std::path::Path;

use crate::util::{root, run, stderr};

fn report(args: &[&str], out: &Path) -> (String, serde_json::Value) {
    let mut all = args.to_vec();
    all.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let output = run(&all);
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = std::fs::read_dir(out).unwrap().next().unwrap().unwrap().path();
    let html = std::fs::read_to_string(folder.join("index.html")).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    (html, json)
}

fn verdict_section(html: &str) -> &str {
    let start = html.find("id=\"verdict\"").expect("a verdict");
    &html[start..start + html[start..].find("</section>").unwrap()]
}

fn criterion<'a>(json: &'a serde_json::Value, prefix: &str) -> &'a serde_json::Value {
    json["verdict"]["criteria"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["criterion"].as_str().unwrap().starts_with(prefix))
        .unwrap_or_else(|| panic!("criterion {prefix}: {json}"))
}

#[test]
fn a_leaf_that_runs_empty_on_600_km_is_listed_apart_never_ranked() {
    let out = tempfile::tempdir().unwrap();
    let gpx = root().join("fixtures/gpx/selfmade_long-route-600km.gpx");
    let (html, json) = report(&[gpx.to_str().unwrap(), "--profile", "p1"], out.path());
    let co2 = criterion(&json, "Lowest CO2");
    assert!(co2["winner"].as_str().unwrap().starts_with("x5-40e"), "{co2}");
    assert_eq!(co2["unit"], "g/km");
    let compared: Vec<&str> =
        co2["compared"].as_array().unwrap().iter().map(|c| c["option"].as_str().unwrap()).collect();
    assert!(!compared.iter().any(|o| o.starts_with("leaf-ze0")), "{compared:?}");
    assert!(co2["winner_run_ids"][0].as_str().unwrap().contains("x5-40e"), "{co2}");
    let left = json["verdict"]["left_out"].as_array().unwrap();
    let leaf = left.iter().find(|l| l["option"].as_str().unwrap().starts_with("leaf-ze0")).expect("the Leaf left out");
    let stopped = leaf["stopped_at_km"].as_f64().unwrap();
    assert!(stopped > 50.0 && stopped < 300.0, "{leaf}");
    assert!(leaf["reason"].as_str().unwrap().contains("battery empty"), "{leaf}");
    // The rest of the trip at its own consumption per km, in charges of its 22 kWh battery.
    let per_km = json["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["vehicle"] == "leaf-ze0")
        .map(|r| r["battery_kwh"].as_f64().unwrap() / r["distance_km"].as_f64().unwrap())
        .unwrap();
    let need = leaf["charge_to_finish_kwh"].as_f64().unwrap();
    assert!((need - per_km * (leaf["target_km"].as_f64().unwrap() - stopped)).abs() < 1e-6, "{leaf}");
    assert_eq!(leaf["charges_to_finish"].as_u64().unwrap(), (need / 22.0).ceil() as u64);
    let page = verdict_section(&html);
    assert!(page.contains("Not ranked") && page.contains("stopped at km"), "{page}");
    assert!(page.contains("charges of its 22.0 kWh usable battery"), "{page}");
    assert!(!page.contains("leaf-ze0 all electric, "), "the Leaf wins nothing: {page}");
}

#[test]
fn alternative_profiles_of_one_drive_are_never_summed() {
    let out = tempfile::tempdir().unwrap();
    let nagoya = root().join("routes/nagoya.gpx");
    let (html, json) = report(&[nagoya.to_str().unwrap(), "--profile", "all", "--vehicle", "leaf-ze0"], out.path());
    let verdict = &json["verdict"];
    assert_eq!(verdict["drives_summed"], 1, "{verdict}");
    assert_eq!(verdict["profile"], "p1");
    assert_eq!(verdict["alternatives"].as_array().unwrap().len(), 3, "{verdict}");
    let page = verdict_section(&html);
    assert!(!page.contains("drives summed"), "{page}");
    assert!(page.contains("alternative speed profiles"), "{page}");
    // Every run completes here: no "cut short" or "not ranked" mark anywhere in the verdict.
    assert!(!page.contains("stopped early") && !page.contains("*</td>"), "{page}");
    assert!(verdict["left_out"].as_array().unwrap().is_empty());
}

#[test]
fn a_repeated_profile_is_folded_with_a_note() {
    let out = tempfile::tempdir().unwrap();
    let nagoya = root().join("routes/nagoya.gpx");
    let (html, json) = report(&[nagoya.to_str().unwrap(), "--profile", "p1,p1", "--vehicle", "leaf-ze0"], out.path());
    assert_eq!(json["drives"].as_array().unwrap().len(), 1, "{}", json["drives"]);
    let co2 = criterion(&json, "Lowest CO2");
    assert_eq!(co2["compared"].as_array().unwrap().len(), 1, "one run, not two: {co2}");
    assert_eq!(co2["compared"][0]["run_ids"].as_array().unwrap().len(), 1, "{co2}");
    assert_eq!(json["verdict"]["drives_summed"], 1);
    assert!(!verdict_section(&html).contains("drives summed"));
    assert!(html.contains("names p1 more than once"), "the note on the page");
}
