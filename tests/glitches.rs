//! One glitch never loses a file (issue 29): a fix that needs an impossible speed or
//! acceleration is dropped and counted; a piece of a file that covers nothing (a parked
//! device) is skipped with a note; a refusal names the way out.

use std::path::Path;

use crate::util::{root, run, stderr};

fn page(args: &[&str], out: &Path) -> String {
    let mut all = args.to_vec();
    all.extend_from_slice(&["--out", out.to_str().unwrap(), "--vehicle", "leaf-ze0"]);
    let output = run(&all);
    assert!(output.status.success(), "{}", stderr(&output));
    let folder = std::fs::read_dir(out).unwrap().next().unwrap().unwrap().path();
    std::fs::read_to_string(folder.join("index.html")).unwrap()
}

#[test]
fn a_file_whose_one_part_is_a_parked_device_gives_a_page_with_a_note() {
    let out = tempfile::tempdir().unwrap();
    let gpx = root().join("fixtures/gpx/selfmade_drive-then-parked-device.gpx");
    let html = page(&[gpx.to_str().unwrap()], out.path());
    assert!(html.contains("a parked device, not a drive): skipped"), "the note on the page");
    let json: serde_json::Value = serde_json::from_slice(
        &std::fs::read(std::fs::read_dir(out.path()).unwrap().next().unwrap().unwrap().path().join("run.json"))
            .unwrap(),
    )
    .unwrap();
    assert_eq!(json["drives"].as_array().unwrap().len(), 1, "{}", json["drives"]);
    assert!(json["results"][0]["distance_km"].as_f64().unwrap() > 5.0);
}

#[test]
fn a_file_that_is_only_a_parked_device_is_refused_naming_the_way_out() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("fixtures/gpx/selfmade_drive-then-parked-device.gpx")).unwrap();
    let parked = text.split("</trkseg><trkseg>").nth(1).expect("the parked segment").to_string();
    let gpx = dir.path().join("parked.gpx");
    std::fs::write(
        &gpx,
        format!(
            "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\" xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>{parked}"
        ),
    )
    .unwrap();
    let output = run(&[gpx.to_str().unwrap(), "--out", dir.path().join("out").to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let err = stderr(&output);
    assert!(err.contains("parked device") && err.contains("--profile p1"), "{err}");
}

#[test]
fn one_fix_jumped_90_m_sideways_is_dropped_and_counted() {
    let out = tempfile::tempdir().unwrap();
    let gpx = root().join("fixtures/gpx/selfmade_jump-90m-1hz.gpx");
    let output = run(&[gpx.to_str().unwrap(), "--out", out.path().to_str().unwrap(), "--vehicle", "leaf-ze0"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).contains("1 outlier fix(es)"), "{}", stderr(&output));
    let folder = std::fs::read_dir(out.path()).unwrap().next().unwrap().unwrap().path();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(folder.join("run.json")).unwrap()).unwrap();
    let top = json["drives"][0]["key_data"]["max_speed_kmh"].as_f64().unwrap();
    assert!(top < 60.0, "no speed from the jump: {top} km/h");
}
