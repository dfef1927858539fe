//! Unit tests of the measured-drive reader, kept beside the module in their own file.

use super::*;

fn drive(text: &str) -> Result<MeasuredDrive> {
    from_csv_reader(text.as_bytes(), text.len() as u64, "d", "d.csv", &DriveColumns::default())
}

#[test]
fn units_by_header() {
    let d = drive("timestamp,speed_mph\n2007-05-17 08:02:07,0\n2007-05-17 08:02:08,10\n").unwrap();
    assert_eq!(d.time_s, vec![0.0, 1.0]);
    assert!((d.speed_mps[1] - 4.4704).abs() < 1e-9);
    let d = drive("time_ms,speed_mps,ele\n0,0,10\n500,2,11\n").unwrap();
    assert_eq!(d.time_s, vec![0.0, 0.5]);
    assert_eq!(d.elevation_m.unwrap(), vec![10.0, 11.0]);
    // No-fix sentinels (and values past f32's range) are missing, never infinite.
    let d = drive("time_s,speed_mps,ele\n0,0,10\n1,2,-32768\n2,2,1e300\n3,2,12\n").unwrap();
    let ele = d.elevation_m.unwrap();
    assert!(ele[0] == 10.0 && ele[1].is_nan() && ele[2].is_nan() && ele[3] == 12.0, "{ele:?}");
    assert!(d.warnings.iter().any(|w| w.contains("2 rows without elevation")), "{:?}", d.warnings);
}

#[test]
fn irregular_time_bases_are_repaired_with_warnings() {
    let d = drive("time_s,speed_kmh\n0,0\n2,10\n1,5\n1,7\n3,0\n20,0\n21,3\n").unwrap();
    assert_eq!(d.time_s[..4], [0.0, 1.0, 2.0, 3.0]);
    assert!((d.speed_mps[1] - 6.0 / 3.6).abs() < 1e-9);
    assert!(d.warnings.iter().any(|w| w.contains("sorted")), "{:?}", d.warnings);
    assert!(d.warnings.iter().any(|w| w.contains("merged")), "{:?}", d.warnings);
    assert!(d.warnings.iter().any(|w| w.contains("bridged at standstill")), "{:?}", d.warnings);
    // Standstill kept through the gap: two bridge samples just inside it.
    let k = d.time_s.iter().position(|&t| t > 10.0).unwrap();
    assert_eq!(d.speed_mps[k], 0.0);
    assert_eq!(d.time_s.len(), 8);
    assert!((d.time_s[4] - 3.017).abs() < 1e-9 && (d.time_s[5] - 19.983).abs() < 1e-9, "{:?}", d.time_s);
}

#[test]
fn common_header_spellings_and_semicolons_are_recognised() {
    for (text, v_mps) in [
        ("Time [s];Speed [km/h]\n0;36,0\n1;36,0\n", 10.0),
        ("time_s,speed_mps\n0,10\n1,10\n", 10.0),
        ("t_s,v_kmh\n0,36\n1,36\n", 10.0),
        ("Time (s)\tSpeed (m/s)\n0\t10\n1\t10\n", 10.0),
        ("\u{feff}time_s, speed_kmh \n 0 , 36 \n1,36\n", 10.0),
        ("timestamp,Speed [mph]\n2024-01-01T00:00:00Z,10\n2024-01-01T00:00:01Z,10\n", 4.4704),
    ] {
        let d = drive(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
        assert!((d.speed_mps[1] - v_mps).abs() < 1e-9, "{text:?}: {:?}", d.speed_mps);
        assert_eq!(d.time_s, vec![0.0, 1.0], "{text:?}");
    }
    assert_eq!(normalize_header("Speed [km/h]"), "speed_kmh");
    assert_eq!(normalize_header(" Time [s] "), "time_s");
    assert_eq!(detect_delimiter(b"a;b;c\n1,2;3;4"), b';');
    assert_eq!(parse_decimal_comma("12,5"), Some(12.5));
    assert_eq!(parse_decimal_comma("12.5"), Some(12.5));
    assert_eq!(parse_decimal_comma("1,2,5"), None);
}

#[test]
fn a_units_row_under_the_header_gives_the_units() {
    let d = drive("time,speed\ns,m/s\n0,0\n1,10\n2,0\n").unwrap();
    assert_eq!(d.speed_mps, vec![0.0, 10.0, 0.0]);
    let d = drive("Time;Speed\n[ms];[mph]\n0;0\n1000;10\n2000;0\n").unwrap();
    assert!((d.speed_mps[1] - 4.4704).abs() < 1e-9 && (d.time_s[2] - 2.0).abs() < 1e-12, "{d:?}");
}

#[test]
fn moving_gap_is_refused_with_the_line() {
    // A moving gap is bridged with a warning; refused where a caller limits it.
    let bridged = drive("time_s,speed_kmh\n0,30\n1,30\n30,30\n").unwrap();
    assert!(bridged.warnings.iter().any(|w| w.contains("longest 29.0 s")), "{:?}", bridged.warnings);
    let limited = DriveColumns { max_moving_gap_s: 5.0, ..DriveColumns::default() };
    let err = from_csv_reader(&b"time_s,speed_kmh\n0,30\n1,30\n30,30\n"[..], 0, "t", "t.csv", &limited)
        .unwrap_err()
        .to_string();
    assert!(err.contains("line 4") && err.contains("moving"), "{err}");
    let err = drive("time,rpm\n0,1\n").unwrap_err().to_string();
    assert!(err.contains("line 1") && err.contains("speed column"), "{err}");
    let err = drive("time_s,speed_kmh\n0,1\nx,2\n").unwrap_err().to_string();
    assert!(err.contains("line 3") && err.contains("\"x\""), "{err}");
    let err = drive("time_s,speed_kmh,lat,lon\n0,1,95,0\n1,2,0,0\n").unwrap_err().to_string();
    assert!(err.contains("line 2") && err.contains("degrees"), "{err}");
}

#[test]
fn map_track_is_thinned_while_read_and_keeps_both_ends() {
    let mut thinner = MapThinner::new();
    let n = 10 * MAP_POINTS + 7;
    for k in 0..n {
        thinner.push(k as f64 * 1e-5, 0.0);
    }
    let track = thinner.finish().unwrap();
    assert!(track.lat_deg.len() >= MAP_POINTS && track.lat_deg.len() <= 2 * MAP_POINTS + 1, "{}", track.lat_deg.len());
    assert_eq!(track.lat_deg[0], 0.0);
    assert_eq!(*track.lat_deg.last().unwrap(), (n - 1) as f64 * 1e-5);
    // Evenly spaced: every kept index is a multiple of one stride.
    let step = track.lat_deg[1] - track.lat_deg[0];
    assert!(track.lat_deg.windows(2).rev().skip(1).all(|w| ((w[1] - w[0]) - step).abs() < 1e-9));
    assert_eq!(MapThinner::new().finish(), None);
    let d = drive("time_s,speed_kmh,lat,lon\n0,0,48.1,16.3\n1,5,,\n2,5,48.2,16.4\n").unwrap();
    assert_eq!(d.track.unwrap().lat_deg, vec![48.1, 48.2]);
}

#[test]
fn columns_are_sized_from_the_file_not_grown_by_doubling() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.csv");
    let mut text = String::from("time_s,speed_kmh,lat,lon,elevation_m\n");
    let rows = 50_000;
    for k in 0..rows {
        text.push_str(&format!(
            "{:.1},{:.1},48.{:06},16.3,{:.1}\n",
            k as f64 / 10.0,
            (k % 500) as f64 / 10.0,
            k,
            200.0
        ));
    }
    std::fs::write(&path, text).unwrap();
    let d = load_csv(&path, &DriveColumns::default()).unwrap();
    assert_eq!(d.time_s.len(), rows);
    for (name, len, capacity) in [
        ("time", d.time_s.len(), d.time_s.capacity()),
        ("speed", d.speed_mps.len(), d.speed_mps.capacity()),
        ("elevation", rows, d.elevation_m.as_ref().unwrap().capacity()),
    ] {
        assert!(capacity as f64 <= len as f64 * 1.1 + 32.0, "{name}: {capacity} slots for {len} rows");
    }
    let track = d.track.unwrap();
    assert!(track.lat_deg.len() <= 2 * MAP_POINTS + 1 && track.lat_deg.len() >= MAP_POINTS);
}
