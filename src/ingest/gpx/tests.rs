//! Unit tests of the GPX reader, kept beside the module in their own file.

use super::*;

const TRACK: &str = r#"<?xml version="1.0"?>
<gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1">
 <trk><name>A &amp; B</name><type>main</type>
  <trkseg><trkpt lat="35.0" lon="136.0"><ele>10</ele><time>2020-01-01T00:00:00Z</time></trkpt>
   <trkpt lat="35.001" lon="136.0"><ele>11</ele></trkpt></trkseg>
  <trkseg><trkpt lat="35.002" lon="136.0"/></trkseg>
 </trk></gpx>"#;

#[test]
fn reads_a_track_in_one_pass() {
    let route = parse_gpx(TRACK.as_bytes(), "t.gpx", "t").unwrap();
    assert_eq!(route.reader, READ_WHOLE);
    assert_eq!(route.points.len(), 3);
    assert_eq!(route.segment_starts, vec![0, 2]);
    assert_eq!(route.name, "A & B");
    assert_eq!(route.parts[0].type_.as_deref(), Some("main"));
    assert_eq!(route.points[0].elevation_m, Some(10.0));
    assert_eq!(route.points[0].unix_time_s, Some(1_577_836_800.0));
}

#[test]
fn gpx10_extras_are_read_or_named() {
    let text = TRACK
        .replace("<ele>11</ele>", "<ele>11</ele><course>12</course><speed>3</speed>")
        .replace("<trkseg>", "<trkseg><extensions><x>1</x></extensions>");
    let route = parse_gpx(text.as_bytes(), "t.gpx", "t").unwrap();
    assert_eq!(route.points.len(), 3);
    // GPX 1.0's <speed> is the device's speed; unknown elements are named.
    assert_eq!(route.points[1].speed_mps, Some(3.0));
    assert!(route.warnings.iter().any(|w| w.contains("not used") && w.contains("<x>")), "{:?}", route.warnings);
}

#[test]
fn refusals_name_the_problem() {
    let cases: &[(&str, &str)] = &[
        (&TRACK.replace("lat=\"35.001\"", "lat=\"abc\""), "lat=\"abc\""),
        (&TRACK.replace("lat=\"35.001\" ", ""), "without a lat"),
        (&TRACK.replace("lon=\"136.0\"><ele>10", "lon=\"-180.5\"><ele>10"), "lon=\"-180.5\""),
        (&TRACK.replace("<ele>10</ele>", "<ele>high</ele>"), "<ele>high</ele>"),
        (&TRACK.replace("</trk>", ""), "well-formed"),
        (&TRACK.replace("A &amp; B", "A &bomb; B"), "&bomb;"),
        (&TRACK.replace("/GPX/1/1", "/other"), "namespace"),
        (&TRACK.replace("<trk>", "<trk><x:y/>"), "not bound"),
    ];
    for (text, needle) in cases {
        let err = parse_gpx(text.as_bytes(), "bad.gpx", "bad").unwrap_err().to_string();
        assert!(err.starts_with("bad.gpx: "), "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn entity_bomb_is_refused_without_expansion() {
    let bomb = format!(
        "<?xml version=\"1.0\"?><!DOCTYPE gpx [<!ENTITY a \"aaaaaaaaaa\">{}]><gpx version=\"1.1\"><trk><name>&e;</name></trk></gpx>",
        (b'b'..=b'e')
            .map(|c| {
                let prev = (c - 1) as char;
                format!("<!ENTITY {} \"{}\">", c as char, format!("&{prev};").repeat(10))
            })
            .collect::<String>()
    );
    let err = parse_gpx(bomb.as_bytes(), "bomb.gpx", "bomb").unwrap_err().to_string();
    assert!(err.contains("ENTITY"), "{err}");
    // Without a DOCTYPE the reference is simply unknown.
    let err = parse_gpx(b"<gpx><trk><name>&e;</name></trk></gpx>", "b.gpx", "b").unwrap_err().to_string();
    assert!(err.contains("&e;"), "{err}");
}

#[test]
fn deep_nesting_skips_the_crate_and_loads() {
    let depth = 50_000;
    let mut text = String::from("<gpx version=\"1.1\"><trk><trkseg><trkpt lat=\"1\" lon=\"1\"><extensions>");
    text.push_str(&"<a>".repeat(depth));
    text.push_str(&"</a>".repeat(depth));
    text.push_str("</extensions></trkpt><trkpt lat=\"1.001\" lon=\"1\"/></trkseg></trk></gpx>");
    let route = parse_gpx(text.as_bytes(), "deep.gpx", "deep").unwrap();
    assert_eq!(route.points.len(), 2);
}

#[test]
fn waypoints_only_and_empty_are_errors() {
    let err =
        parse_gpx(b"<gpx version=\"1.1\"><wpt lat=\"1\" lon=\"2\"/></gpx>", "w.gpx", "w").unwrap_err().to_string();
    assert!(err.contains("waypoints only"), "{err}");
    let err = parse_gpx(b"", "e.gpx", "e").unwrap_err().to_string();
    assert!(err.contains("empty"), "{err}");
    let err = parse_gpx(b"<notgpx/>", "n.gpx", "n").unwrap_err().to_string();
    assert!(err.contains("<gpx> root"), "{err}");
}

#[test]
fn fast_time_parser_agrees_with_the_time_crate() {
    for text in [
        "2020-01-01T00:00:00Z",
        "2024-02-29T23:59:59.25Z",
        "2019-05-01T06:31:11+01:15",
        "1999-12-31T12:00:00-05:00",
        "2010-10-03T10:00:00",
    ] {
        let fast = fast_time(text.as_bytes()).unwrap();
        let slow = slow_time(text).unwrap();
        assert!((fast - slow).abs() < 1e-6, "{text}: {fast} vs {slow}");
    }
    assert!(fast_time(b"2020-13-01T00:00:00Z").is_none());
    assert!(parse_time("yesterday").is_none());
}

#[test]
fn legacy_encodings_are_read() {
    let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain(TRACK.encode_utf16().flat_map(|u| u.to_le_bytes())).collect();
    let route = parse_gpx(&utf16, "u.gpx", "u").unwrap();
    assert_eq!(route.points.len(), 3);
    let latin1 = TRACK.replace("A &amp; B", "M\u{fc}ller").replace("<?xml version=\"1.0\"?>", "");
    let mut bytes = b"<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>".to_vec();
    bytes.extend(latin1.bytes().flat_map(|b| {
        if b == 0xC3 {
            None
        } else if b == 0xBC {
            Some(0xFC)
        } else {
            Some(b)
        }
    }));
    let route = parse_gpx(&bytes, "l.gpx", "l").unwrap();
    assert_eq!(route.points.len(), 3);
    assert!(route.name.starts_with('M'), "{}", route.name);
}

#[test]
fn routes_are_used_when_there_is_no_track() {
    let text = r#"<gpx version="1.0" xmlns="http://www.topografix.com/GPX/1/0"><rte><rtept lat="1" lon="1"/><rtept lat="1.01" lon="1"/></rte><rte><rtept lat="1.02" lon="1"/></rte></gpx>"#;
    let route = parse_gpx(text.as_bytes(), "r.gpx", "r").unwrap();
    assert_eq!(route.from, PointsFrom::Route);
    assert_eq!(route.points.len(), 3);
    assert_eq!(route.parts.len(), 2);
}

#[test]
fn large_files_are_streamed_from_disk_with_the_same_points_and_line_numbers() {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"t\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n",
    );
    for (track, points) in [("first", 4000), ("second", 3000)] {
        text.push_str(&format!("<trk><name>{track}</name>\n<trkseg></trkseg>\n<trkseg>\n"));
        for k in 0..points {
            let (lat, lon) = (35.0 + k as f64 * 1e-5, 137.0 + k as f64 * 2e-5);
            text.push_str(&format!("<trkpt lat=\"{lat:.7}\" lon=\"{lon:.7}\"><ele>{}</ele></trkpt>\n", k % 50));
        }
        text.push_str("</trkseg></trk>\n");
    }
    text.push_str("</gpx>\n");
    assert!(text.len() > READ_WHOLE_MAX_BYTES, "{} bytes: not a large file", text.len());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.gpx");
    std::fs::write(&path, &text).unwrap();
    let streamed = load_gpx(&path).unwrap();
    let in_memory = parse_gpx(text.as_bytes(), &path.display().to_string(), "big").unwrap();
    assert_eq!((streamed.reader.as_str(), in_memory.reader.as_str()), (STREAMED, READ_WHOLE));
    assert_eq!(streamed.points, in_memory.points);
    assert_eq!(streamed.parts, in_memory.parts);
    assert_eq!(streamed.segment_starts, vec![0, 4000]);
    assert_eq!(streamed.points.len(), 7000);
    assert_eq!(streamed.points[4000].part, 1);
    assert!(streamed.warnings.iter().any(|w| w.contains("2 empty track segment")), "{:?}", streamed.warnings);
    // An error deep in the streamed file names its line.
    let bad = text.replacen("lat=\"35.0300000\"", "lat=\"95\"", 1);
    std::fs::write(&path, &bad).unwrap();
    let line = bad.lines().position(|l| l.contains("lat=\"95\"")).unwrap() + 1;
    let err = load_gpx(&path).unwrap_err().to_string();
    assert!(err.contains(&format!("line {line}")) && err.contains("lat=\"95\""), "{err} (line {line})");
}
