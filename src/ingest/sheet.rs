//! The first sheet of a spreadsheet, read within the stated limits (`crate::limits`).
//!
//! The spreadsheet library turns the cells it finds into a dense range spanning the smallest
//! and largest positions, so a sheet with a header in A1 and one stray cell in XFD1048576 would
//! allocate 17 billion cells. XLSX and XLSB sheets are therefore streamed cell by cell and
//! refused (exit 2, naming the range) as soon as their span passes the limits; only then is the
//! dense range built. XLS and ODS have no cell stream in the library: for them the file-size
//! limit is the bound.

use std::path::Path;

use calamine::{Cell, Data, Range, Reader, Sheets};

use crate::error::{Error, Result};
use crate::limits;

/// Spreadsheet column letters of a 0-based column (0 -> A, 16383 -> XFD).
fn column_letters(mut col: u32) -> String {
    let mut letters = Vec::new();
    loop {
        letters.push(b'A' + (col % 26) as u8);
        if col < 26 {
            break;
        }
        col = col / 26 - 1;
    }
    letters.reverse();
    String::from_utf8(letters).unwrap_or_default()
}

/// `A1:XFD1048576` for 0-based (row, column) corners.
fn range_name(start: (u32, u32), end: (u32, u32)) -> String {
    format!("{}{}:{}{}", column_letters(start.1), u64::from(start.0) + 1, column_letters(end.1), u64::from(end.0) + 1)
}

/// Collects streamed cells, refusing as soon as the span or the count passes the limits.
struct Bounded {
    cells: Vec<Cell<Data>>,
    start: (u32, u32),
    end: (u32, u32),
}

impl Bounded {
    fn new() -> Bounded {
        Bounded { cells: Vec::new(), start: (u32::MAX, u32::MAX), end: (0, 0) }
    }

    fn push(&mut self, position: (u32, u32), value: Data, source: &str) -> Result<()> {
        if matches!(value, Data::Empty) {
            return Ok(());
        }
        self.start = (self.start.0.min(position.0), self.start.1.min(position.1));
        self.end = (self.end.0.max(position.0), self.end.1.max(position.1));
        let rows = u64::from(self.end.0 - self.start.0) + 1;
        let columns = u64::from(self.end.1 - self.start.1) + 1;
        limits::check_sheet_range(rows, columns, &range_name(self.start, self.end), source)?;
        self.cells.push(Cell::new(position, value));
        Ok(())
    }
}

/// A sheet of the workbook at `path` as a range, with the label the messages use: `sheet`
/// names it by name or 1-based number (the first when `None`); `source` names the file.
pub fn sheet_range(path: &Path, source: &str, sheet: Option<&str>) -> Result<(Range<Data>, String)> {
    crate::input_file::check_regular_file(path)?;
    let mut workbook = calamine::open_workbook_auto(path)
        .map_err(|err| Error::input(source, "", format!("a readable XLSX/XLS/ODS workbook ({err})")))?;
    let names = workbook.sheet_names();
    let index = match sheet {
        None => 0,
        Some(wanted) => pick_sheet(&names, wanted).ok_or_else(|| {
            Error::input(
                "--sheet",
                crate::text::quote(wanted),
                format!("a sheet of {source} by name or number: {}", crate::text::list(&names, ", ")),
            )
        })?,
    };
    let label = match names.get(index) {
        Some(name) if sheet.is_some() => crate::text::quote(name),
        _ => (index + 1).to_string(),
    };
    let first = names.get(index).cloned();
    let unreadable = |err: String| Error::input(source, format!("sheet {label}"), format!("a readable sheet ({err})"));
    let mut bounded = Bounded::new();
    match (&mut workbook, &first) {
        (Sheets::Xlsx(xlsx), Some(name)) => {
            let mut reader = xlsx.worksheet_cells_reader(name).map_err(|err| unreadable(err.to_string()))?;
            while let Some(cell) = reader.next_cell().map_err(|err| unreadable(err.to_string()))? {
                bounded.push(cell.get_position(), Data::from(cell.get_value().clone()), source)?;
            }
        }
        (Sheets::Xlsb(xlsb), Some(name)) => {
            let mut reader = xlsb.worksheet_cells_reader(name).map_err(|err| unreadable(err.to_string()))?;
            while let Some(cell) = reader.next_cell().map_err(|err| unreadable(err.to_string()))? {
                bounded.push(cell.get_position(), Data::from(cell.get_value().clone()), source)?;
            }
        }
        _ => {
            let range = workbook
                .worksheet_range_at(index)
                .ok_or_else(|| Error::input(source, "", "a workbook with at least one sheet"))?
                .map_err(|err| unreadable(err.to_string()))?;
            return Ok((range, label));
        }
    }
    Ok((Range::from_sparse(bounded.cells), label))
}

/// The index of the sheet `wanted` names: a 1-based number or a name (case-insensitive).
fn pick_sheet(names: &[String], wanted: &str) -> Option<usize> {
    let wanted = wanted.trim();
    if let Ok(n) = wanted.parse::<usize>() {
        return (1..=names.len()).contains(&n).then(|| n - 1);
    }
    names.iter().position(|n| n.eq_ignore_ascii_case(wanted))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_names() {
        assert_eq!(column_letters(0), "A");
        assert_eq!(column_letters(25), "Z");
        assert_eq!(column_letters(26), "AA");
        assert_eq!(column_letters(16383), "XFD");
        assert_eq!(range_name((0, 0), (1_048_575, 16_383)), "A1:XFD1048576");
    }

    #[test]
    fn a_far_cell_is_refused_before_the_range_is_built() {
        let mut bounded = Bounded::new();
        bounded.push((0, 0), Data::String("time_s".into()), "d.xlsx").unwrap();
        bounded.push((1, 0), Data::Float(0.0), "d.xlsx").unwrap();
        let err = bounded.push((1_048_575, 16_383), Data::Float(1.0), "d.xlsx").unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("A1:XFD1048576"), "{err}");
        assert_eq!(bounded.cells.len(), 2);
    }
}
