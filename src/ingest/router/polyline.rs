//! The encoded polyline of Google's Maps Platform ("Encoded Polyline Algorithm Format"), shared
//! by the three JSON router formats: GraphHopper (precision 1e5, optionally a third value per
//! point, the elevation in cm), OSRM (`polyline` = 1e5 or `polyline6` = 1e6) and Valhalla
//! (always 1e6).
//!
//! Each value is the difference to the previous point's value, times the precision factor,
//! zig-zag signed (`v << 1`, inverted when negative), cut into 5-bit chunks from the lowest, each
//! chunk `| 0x20` when another follows, plus 63 to make a printable character (`?` .. `~`).

/// Why a string is not a polyline: the byte offset and what is wrong there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolylineError {
    pub offset: usize,
    pub what: &'static str,
}

impl std::fmt::Display for PolylineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at character {}", self.what, self.offset)
    }
}

/// One decoded point: degrees north and east, and the third value (GraphHopper's elevation, m)
/// when the string carries three values per point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolyPoint {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub ele_m: Option<f64>,
}

/// The number of encoded values in `encoded` (a value ends at a chunk below 0x20), or the first
/// character that cannot be part of a polyline. Lets a caller tell two from three values per
/// point before decoding.
pub fn value_count(encoded: &str) -> Result<usize, PolylineError> {
    let mut count = 0usize;
    for (offset, &b) in encoded.as_bytes().iter().enumerate() {
        let chunk = b.wrapping_sub(63);
        if chunk > 63 {
            return Err(PolylineError { offset, what: "a character outside '?'..'~'" });
        }
        if chunk < 0x20 {
            count += 1;
        }
    }
    Ok(count)
}

/// Decodes `encoded` with `factor` (1e5 or 1e6) for latitude and longitude; with
/// `third_factor` (GraphHopper: 100) every point has a third value divided by it. At most
/// `max_points` points are decoded (more is an error: the string's length is bounded only by the
/// file's).
pub fn decode(
    encoded: &str,
    factor: f64,
    third_factor: Option<f64>,
    max_points: usize,
) -> Result<Vec<PolyPoint>, PolylineError> {
    let bytes = encoded.as_bytes();
    let dims = if third_factor.is_some() { 3 } else { 2 };
    let mut points = Vec::with_capacity((bytes.len() / (2 * dims)).min(max_points));
    let mut acc = [0i64; 3];
    let mut at = 0usize;
    while at < bytes.len() {
        for (k, total) in acc.iter_mut().enumerate().take(dims) {
            if at >= bytes.len() {
                return Err(PolylineError {
                    offset: at,
                    what: if k == 0 { "a complete value" } else { "all values of the last point (the string ends)" },
                });
            }
            let (delta, next) = value(bytes, at)?;
            *total = total.checked_add(delta).ok_or(PolylineError { offset: at, what: "a value in range" })?;
            at = next;
        }
        if points.len() >= max_points {
            return Err(PolylineError { offset: at, what: "no more points than the limit" });
        }
        points.push(PolyPoint {
            lat_deg: acc[0] as f64 / factor,
            lon_deg: acc[1] as f64 / factor,
            ele_m: third_factor.map(|f| acc[2] as f64 / f),
        });
    }
    Ok(points)
}

/// One zig-zag value starting at `at`: (value, offset after it).
fn value(bytes: &[u8], mut at: usize) -> Result<(i64, usize), PolylineError> {
    let start = at;
    let mut result: u64 = 0;
    let mut shift = 0u32;
    loop {
        let Some(&b) = bytes.get(at) else {
            return Err(PolylineError { offset: at, what: "a complete value (the string ends inside one)" });
        };
        let chunk = b.wrapping_sub(63);
        if chunk > 63 {
            return Err(PolylineError { offset: at, what: "a character outside '?'..'~'" });
        }
        if shift > 55 {
            return Err(PolylineError { offset: start, what: "a value of at most 12 characters" });
        }
        result |= u64::from(chunk & 0x1f) << shift;
        shift += 5;
        at += 1;
        if chunk < 0x20 {
            break;
        }
    }
    let value = if result & 1 != 0 { !(result >> 1) as i64 } else { (result >> 1) as i64 };
    Ok((value, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(points: &[PolyPoint]) -> Vec<(f64, f64)> {
        points.iter().map(|p| (p.lat_deg, p.lon_deg)).collect()
    }

    #[test]
    fn google_documented_example() {
        // The example of Google's "Encoded Polyline Algorithm Format" page.
        let points = decode("_p~iF~ps|U_ulLnnqC_mqNvxq`@", 1e5, None, 100).unwrap();
        assert_eq!(pairs(&points), vec![(38.5, -120.2), (40.7, -120.95), (43.252, -126.453)]);
        assert_eq!(value_count("_p~iF~ps|U_ulLnnqC_mqNvxq`@").unwrap(), 6);
    }

    #[test]
    fn precision_six_and_a_third_value() {
        // 38.5 / -120.2 at 1e6: deltas 38_500_000 and -120_200_000.
        let six = decode("_izlhA~rlgdF", 1e6, None, 10).unwrap();
        assert_eq!(pairs(&six), vec![(38.5, -120.2)]);
        // GraphHopper with elevation: (1.0, 2.0, 3.5 m) then (1.00001, 2.0, 3.0 m).
        let three = decode("_ibE_seK{TA?bB", 1e5, Some(100.0), 10).unwrap();
        assert_eq!(three.len(), 2);
        assert_eq!((three[0].lat_deg, three[0].lon_deg, three[0].ele_m), (1.0, 2.0, Some(3.5)));
        assert_eq!((three[1].lat_deg, three[1].lon_deg, three[1].ele_m), (1.00001, 2.0, Some(3.0)));
    }

    #[test]
    fn broken_strings_are_refused_with_the_offset() {
        // Truncated inside a value, a lone latitude, a character below '?', an endless value.
        assert_eq!(decode("_p~iF~ps|", 1e5, None, 10).unwrap_err().offset, 9);
        assert!(decode("_p~iF", 1e5, None, 10).unwrap_err().what.contains("last point"));
        assert_eq!(decode("_p~i F~ps|U", 1e5, None, 10).unwrap_err().offset, 4);
        assert!(decode(&"~".repeat(40), 1e5, None, 10).unwrap_err().what.contains("12 characters"));
        assert!(decode("_p~iF~ps|U_ulLnnqC", 1e5, None, 1).unwrap_err().what.contains("limit"));
        assert!(value_count("ab\u{e9}").is_err());
        assert_eq!(decode("", 1e5, None, 10).unwrap(), vec![]);
    }
}
