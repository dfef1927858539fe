//! Reading CSV inputs with named columns: one place for the header checks and their messages.

use crate::error::{Error, Result};

/// A CSV reader over `bytes` (a leading byte-order mark dropped, fields trimmed) and its header.
pub fn reader_with_header<'a>(bytes: &'a [u8], source: &str) -> Result<(csv::Reader<&'a [u8]>, csv::StringRecord)> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(bytes);
    let headers =
        reader.headers().map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?.clone();
    Ok((reader, headers))
}

/// Index of the column named `wanted` (case-insensitive).
pub fn column(headers: &csv::StringRecord, wanted: &str) -> Option<usize> {
    headers.iter().position(|h| h.eq_ignore_ascii_case(wanted))
}

/// Indices of the required columns, or an error naming them and what the header holds.
pub fn required_columns<const N: usize>(
    headers: &csv::StringRecord,
    source: &str,
    wanted: [&str; N],
) -> Result<[usize; N]> {
    let mut found = [0; N];
    for (slot, name) in found.iter_mut().zip(wanted) {
        *slot = column(headers, name).ok_or_else(|| {
            Error::input(
                source,
                "line 1",
                format!(
                    "header with columns {}, found: {}",
                    wanted.join(" and "),
                    headers.iter().collect::<Vec<_>>().join(",")
                ),
            )
        })?;
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_columns_and_names_missing_ones() {
        let (_, headers) = reader_with_header(b"\xEF\xBB\xBFTime_s, speed_kmh\n0,0\n", "x.csv").unwrap();
        assert_eq!(required_columns(&headers, "x.csv", ["time_s", "speed_kmh"]).unwrap(), [0, 1]);
        let err = required_columns(&headers, "x.csv", ["test", "fastsim_wh"]).unwrap_err().to_string();
        assert!(err.contains("x.csv: line 1") && err.contains("test and fastsim_wh"), "{err}");
    }
}
