//! Timestamps of measured drives: ISO 8601 date-times or Unix seconds, as loggers write them.

/// ISO 8601 date-time (`2007-05-17 08:02:07`, `2007-05-17T08:02:07Z`, with offset) or Unix
/// seconds -> Unix seconds. Without an offset the time is taken as UTC (only differences
/// matter). The common shapes are parsed directly (they are on every row of a 10 Hz log).
pub fn parse_timestamp(text: &str) -> Option<f64> {
    if let Ok(v) = text.parse::<f64>() {
        return v.is_finite().then_some(v);
    }
    let bytes = text.as_bytes();
    if bytes.len() <= 40 {
        let mut copy = [0u8; 40];
        copy[..bytes.len()].copy_from_slice(bytes);
        if copy[10] == b' ' {
            copy[10] = b'T';
        }
        if let Some(t) = crate::ingest::gpx::fast_time(&copy[..bytes.len()]) {
            return Some(t);
        }
    }
    use time::format_description::well_known::Rfc3339;
    if let Ok(t) = time::OffsetDateTime::parse(text, &Rfc3339) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    let normalized = text.replacen(' ', "T", 1);
    if let Ok(t) = time::OffsetDateTime::parse(&normalized, &Rfc3339) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    let format = time::macros::format_description!(
        version = 2,
        "[year]-[month]-[day][first [T][ ]][hour]:[minute]:[second][optional [.[subsecond]]]"
    );
    time::PrimitiveDateTime::parse(text, &format).ok().map(|t| t.assume_utc().unix_timestamp_nanos() as f64 * 1e-9)
}
