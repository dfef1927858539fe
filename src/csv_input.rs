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

/// Longest CSV line accepted, bytes (1 MiB): a streamed file is read a record at a time, and
/// the csv crate holds a whole record, so one endless line would otherwise fill memory.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// A byte stream that fails (with a message naming the limit) once more than
/// [`MAX_LINE_BYTES`] pass without a line break.
pub struct LineGuard<R> {
    inner: R,
    since_newline: usize,
}

impl<R: std::io::Read> LineGuard<R> {
    pub fn new(inner: R) -> Self {
        LineGuard { inner, since_newline: 0 }
    }
}

impl<R: std::io::Read> std::io::Read for LineGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        match buf[..n].iter().rposition(|&b| b == b'\n') {
            Some(last) => self.since_newline = n - last - 1,
            None => self.since_newline += n,
        }
        if self.since_newline > MAX_LINE_BYTES {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("a line longer than {} MiB (expected one row per line)", MAX_LINE_BYTES >> 20),
            ));
        }
        Ok(n)
    }
}

/// A CSV reader over any byte stream (read in one pass, never held whole; the csv crate drops
/// a leading byte-order mark), the header trimmed, and the header. Fields are not trimmed by
/// the reader: [`parse_number`] trims while parsing (one pass over each field, not two).
pub fn stream_with_header<R: std::io::Read>(input: R, source: &str) -> Result<(csv::Reader<R>, csv::StringRecord)> {
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::Headers).buffer_capacity(1 << 16).from_reader(input);
    let headers =
        reader.headers().map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?.clone();
    Ok((reader, headers))
}

/// A CSV row that could not be read, as bad input naming its line (for `map_err`).
pub fn row_error(source: &str) -> impl Fn(csv::Error) -> Error + '_ {
    move |err| {
        let line = err.position().map(|p| p.line()).unwrap_or(0);
        Error::input(source, format!("line {line}"), format!("a CSV row ({err})"))
    }
}

/// A record that could not be read from a streaming `reader`, as bad input naming its line:
/// the error's own position, else (a failed read, such as an endless line) the line the
/// reader had reached.
pub fn read_error<R: std::io::Read>(reader: &csv::Reader<R>, source: &str, err: csv::Error) -> Error {
    let line = err.position().map(|p| p.line()).unwrap_or_else(|| reader.position().line());
    Error::input(source, format!("line {line}"), format!("a CSV row ({err})"))
}

/// A CSV field as a number: `None` when it is not one (the caller names the line and field).
/// Parses the bytes in place (no string is built per field): the fast-float parser on the
/// field with ASCII blanks trimmed, and Rust's own parser (Unicode blanks trimmed) only for
/// what that refuses, so every number Rust reads is still read, bit for bit the same.
#[inline]
pub fn parse_number(field: &[u8]) -> Option<f64> {
    match fast_float2::parse::<f64, _>(field.trim_ascii()) {
        Ok(value) => Some(value),
        Err(_) => std::str::from_utf8(field).ok()?.trim().parse().ok(),
    }
}

/// The 1-based line of a record (0 when unknown).
#[inline]
pub fn record_line(record: &csv::ByteRecord) -> u64 {
    record.position().map(|p| p.line()).unwrap_or(0)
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
    fn a_stream_drops_the_byte_order_mark() {
        let (_, headers) = stream_with_header(&b"\xEF\xBB\xBFtime_s,speed_kmh\n0,0\n"[..], "x.csv").unwrap();
        assert_eq!(column(&headers, "time_s"), Some(0));
        assert_eq!(parse_number(b" 12.5 "), Some(12.5));
        assert_eq!(parse_number(b"x"), None);
    }

    #[test]
    fn finds_columns_and_names_missing_ones() {
        let (_, headers) = reader_with_header(b"\xEF\xBB\xBFTime_s, speed_kmh\n0,0\n", "x.csv").unwrap();
        assert_eq!(required_columns(&headers, "x.csv", ["time_s", "speed_kmh"]).unwrap(), [0, 1]);
        let err = required_columns(&headers, "x.csv", ["test", "fastsim_wh"]).unwrap_err().to_string();
        assert!(err.contains("x.csv: line 1") && err.contains("test and fastsim_wh"), "{err}");
    }

    #[test]
    fn numbers_parse_like_rust_does() {
        for text in
            ["0", "12.5", " 12.5 ", "+3", "-0.25", "1e3", "2.5E-2", ".5", "5.", "00017", "1.7976931348623157e308"]
        {
            assert_eq!(parse_number(text.as_bytes()), text.trim().parse::<f64>().ok(), "{text:?}");
        }
        // Unicode blanks: Rust's trim after the fast parser refuses.
        assert_eq!(parse_number("\u{a0}7\u{a0}".as_bytes()), Some(7.0));
        for text in ["", "x", "1,5", "0x10", "1.2.3", "--1", "7 km"] {
            assert_eq!(parse_number(text.as_bytes()), None, "{text:?}");
        }
        assert!(parse_number(b"inf").is_some_and(f64::is_infinite));
        assert!(parse_number(b"NaN").is_some_and(f64::is_nan));
    }
}
