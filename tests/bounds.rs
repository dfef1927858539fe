//! Issue 32, item 5: bounds and text (review repros): the driver gains, the EPA list's rated
//! power and fuel economy and the DEM heights under stated bounds (`src/limits.rs`, exit 2
//! naming them); what `--dem` cannot use is said; quotes of input escape line and paragraph
//! separators and bidirectional controls.

use std::path::Path;

use crate::util::{assert_bad_input, run, run_in, stderr};

const LIST: &str = "fixtures/epa/made_up_test_car_list.csv";

#[test]
fn driver_gains_are_bounded() {
    let sim = |flag: &str, value: &str| run(&["simulate", "--cycle", "udds", "--vehicle", "leaf-ze0", flag, value]);
    assert_bad_input(&sim("--p-gain", "1000"), &["DRIVER_P_GAIN", "--p-gain", "1000"]);
    assert_bad_input(&sim("--i-gain", "1000"), &["DRIVER_I_GAIN", "--i-gain"]);
    let output = sim("--p-gain", "1.5");
    assert!(output.status.success(), "{}", stderr(&output));
}

/// The made-up list with one field of MU-CONV-1's first row replaced.
fn list_with(dir: &Path, column: &str, value: &str) -> String {
    let text = std::fs::read_to_string(LIST).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let k = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    cells[k] = value.to_string();
    lines[1] = cells.join(",");
    let path = dir.join(format!("list-{}.csv", column.len()));
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn epa_rated_power_and_fuel_economy_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let hp = list_with(dir.path(), "Rated Horsepower", "1e308");
    assert_bad_input(
        &run(&["vehicles", "from-epa", &hp, "--vehicle-id", "MU-CONV-1"]),
        &["EPA_RATED_POWER_HP", "line 2", "Rated Horsepower"],
    );
    let fe = list_with(dir.path(), "FE Bag 2", "1e-300");
    assert_bad_input(
        &run(&["vehicles", "from-epa", &fe, "--vehicle-id", "MU-CONV-1"]),
        &["EPA_FUEL_ECONOMY", "line 2", "FE Bag 2"],
    );
}

/// A 3 x 3 SRTM tile of `heights` as `name` in `dir`, and a 2 km route without elevations on it.
fn dem_case(dir: &Path, name: &str, heights: [i16; 9]) {
    let tiles = dir.join("tiles");
    std::fs::create_dir_all(&tiles).unwrap();
    std::fs::write(tiles.join(name), heights.iter().flat_map(|h| h.to_be_bytes()).collect::<Vec<u8>>()).unwrap();
    let points: String =
        (0..=20).map(|k| format!("<rtept lat=\"35.5\" lon=\"{:.6}\"/>", 136.2 + k as f64 * 100.0 / 90_640.0)).collect();
    std::fs::write(dir.join("climb.gpx"), format!("<gpx version=\"1.1\"><rte>{points}</rte></gpx>")).unwrap();
}

#[test]
fn dem_heights_beyond_the_bound_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    dem_case(dir.path(), "N35E136.hgt", [0, 0, 0, 0, 32767, 0, 0, 0, 0]);
    assert_bad_input(
        &run_in(dir.path(), &["climb.gpx", "--vehicle", "leaf-ze0", "--dem", "tiles", "--out", "o"]),
        &["N35E136.hgt", "ELEVATION_M", "32767"],
    );
}

#[test]
fn dem_says_what_it_cannot_use() {
    // A folder under a tile's name.
    let dir = tempfile::tempdir().unwrap();
    dem_case(dir.path(), "N00E000.hgt", [0; 9]);
    std::fs::create_dir(dir.path().join("tiles/N35E136.hgt")).unwrap();
    assert_bad_input(
        &run_in(dir.path(), &["climb.gpx", "--vehicle", "leaf-ze0", "--dem", "tiles", "--out", "o"]),
        &["N35E136.hgt", "regular file"],
    );
    // A FIFO under a tile's name: refused, never opened (the run does not block).
    let dir = tempfile::tempdir().unwrap();
    dem_case(dir.path(), "N00E000.hgt", [0; 9]);
    let fifo = dir.path().join("tiles/N35E136.hgt");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    assert_bad_input(
        &run_in(dir.path(), &["climb.gpx", "--vehicle", "leaf-ze0", "--dem", "tiles", "--out", "o"]),
        &["N35E136.hgt", "regular file"],
    );
    // A lower-case tile name is read: the climb shows on the page.
    let dir = tempfile::tempdir().unwrap();
    dem_case(dir.path(), "n35e136.hgt", [0, 3000, 6000, 0, 3000, 6000, 0, 3000, 6000]);
    let output = run_in(dir.path(), &["climb.gpx", "--vehicle", "leaf-ze0", "--dem", "tiles", "--out", "o"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let page = std::fs::read_to_string(dir.path().join("o/climb/index.html")).unwrap();
    assert!(page.contains("for 21 of 21 points"), "the lower-case tile was not used");
    // --dem on a CSV drive: a warning, not silence.
    let drive = crate::util::root().join("fixtures/drives/selfmade_with-elevation.csv");
    let output =
        run_in(dir.path(), &[drive.to_str().unwrap(), "--vehicle", "leaf-ze0", "--dem", "tiles", "--out", "csv"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stderr(&output).lines().any(|l| l.starts_with("warning:") && l.contains("--dem")), "{}", stderr(&output));
}

#[test]
fn quotes_escape_separators_and_bidirectional_controls() {
    let output = run(&["simulate", "--cycle", "udds", "--vehicle", "leaf\u{2028}x\u{202e}gpj.exe"]);
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(2), "{err}");
    assert!(!err.contains('\u{2028}') && !err.contains('\u{202e}'), "{err:?}");
    assert!(err.contains("\\u{2028}") && err.contains("\\u{202e}"), "{err}");
}

#[test]
fn a_zero_grid_factor_gives_no_nan_or_inf_anywhere_and_ties_the_electric_options() {
    let dir = tempfile::tempdir().unwrap();
    let o = crate::util::run(&["routes/nagoya.gpx", "--grid-kg-per-kwh", "0", "--out", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", crate::util::stderr(&o));
    for file in ["index.html", "run.json", "results.csv"] {
        let text = std::fs::read_to_string(dir.path().join("nagoya").join(file)).unwrap();
        assert!(!text.contains("NaN") && !text.contains("inf %") && !text.contains("inf,"), "{file}");
    }
    let page = std::fs::read_to_string(dir.path().join("nagoya/index.html")).unwrap();
    assert!(page.contains("the other criteria decide"), "a tie at zero CO2 is named");
}
