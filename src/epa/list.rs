//! Reading the EPA Test Car List CSV: columns found by their names (the list's own header,
//! e.g. `Equivalent Test Weight (lbs.)`), Latin-1 text (the EPA's encoding) or UTF-8, every
//! number checked. A required number that is missing or not a number is bad input naming the
//! file, the line and the column; an optional one (a bag result, the fuel economy) may be
//! empty.

use std::path::Path;

use crate::csv_input::{parse_number, record_line};
use crate::error::{Error, Result};

/// The test procedure of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Procedure {
    /// FTP-75 in any of the list's variants (Federal/California fuel 2- or 3-day exhaust, CVS
    /// 75 and later): bag 1 cold 505 s, bag 2 stabilised 867 s, bag 3 hot 505 s (bag 4, when
    /// given, the stabilised 867 s again, hot).
    Ftp,
    /// HWFET ("HWFE").
    Hwfet,
    /// US06 (removed from the shared copies, kept when a list has it).
    Us06,
    /// Charge-depleting UDDS of a plug-in or electric car.
    CdUdds,
    /// Charge-depleting highway test.
    CdHighway,
    /// Anything else (SC03, cold CO, ...): not used.
    Other,
}

impl Procedure {
    fn from_description(text: &str, category: &str) -> Procedure {
        let lower = text.to_lowercase();
        if lower.contains("us06") || category.eq_ignore_ascii_case("us06") {
            Procedure::Us06
        } else if lower.starts_with("charge depleting udds") {
            Procedure::CdUdds
        } else if lower.starts_with("charge depleting highway") {
            Procedure::CdHighway
        } else if lower == "hwfe" || lower.starts_with("hwfet") {
            Procedure::Hwfet
        } else if lower.contains("fuel 2-day exhaust")
            || lower.contains("fuel 3-day exhaust")
            || lower.starts_with("cvs 75")
        {
            Procedure::Ftp
        } else {
            Procedure::Other
        }
    }
}

/// The test fuel of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestFuel {
    Gasoline,
    Diesel,
    Electricity,
    /// E85, CNG, LPG, hydrogen, the cold-CO fuels: not modelled.
    Other,
}

impl TestFuel {
    fn from_description(text: &str) -> TestFuel {
        let lower = text.to_lowercase();
        if lower.contains("cold co") || lower.contains("e85") {
            TestFuel::Other
        } else if lower.contains("gasoline") || lower.contains("indolene") {
            TestFuel::Gasoline
        } else if lower.contains("diesel") {
            TestFuel::Diesel
        } else if lower.contains("electricity") {
            TestFuel::Electricity
        } else {
            TestFuel::Other
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            TestFuel::Gasoline => "gasoline",
            TestFuel::Diesel => "diesel",
            TestFuel::Electricity => "electricity",
            TestFuel::Other => "other",
        }
    }
}

/// One row (test) of the list, with what this tool uses of it.
#[derive(Debug, Clone, PartialEq)]
pub struct TestRow {
    /// File and 1-based line, for messages and the vehicle file's source notes.
    pub source: String,
    pub line: u64,
    pub model_year: String,
    pub make: String,
    pub model: String,
    pub vehicle_id: String,
    pub config: String,
    pub test_number: String,
    pub displacement_l: String,
    pub etw_lb: f64,
    pub rated_hp: f64,
    pub a_lbf: f64,
    pub b_lbf_per_mph: f64,
    pub c_lbf_per_mph2: f64,
    pub procedure: Procedure,
    pub procedure_text: String,
    pub fuel: TestFuel,
    pub fuel_text: String,
    /// `RND_ADJ_FE` and its unit `FE_UNIT`.
    pub fe: Option<f64>,
    pub fe_unit: String,
    /// `FE Bag 1..4`, mpg.
    pub bags: [Option<f64>; 4],
}

impl TestRow {
    /// A made-up row for unit tests: a 4000 lb car, A 30 lbf, B 0.2 lbf/mph, C 0.02 lbf/mph².
    pub fn made_up(id: &str, config: &str, model: &str, procedure: Procedure, fuel: TestFuel) -> TestRow {
        TestRow {
            source: "made-up.csv".into(),
            line: 2,
            model_year: "2016".into(),
            make: "Made Up".into(),
            model: model.into(),
            vehicle_id: id.into(),
            config: config.into(),
            test_number: "T1".into(),
            displacement_l: "2.0".into(),
            etw_lb: 4000.0,
            rated_hp: 200.0,
            a_lbf: 30.0,
            b_lbf_per_mph: 0.2,
            c_lbf_per_mph2: 0.02,
            procedure,
            procedure_text: String::new(),
            fuel,
            fuel_text: fuel.as_str().into(),
            fe: Some(30.0),
            fe_unit: "MPG".into(),
            bags: [None; 4],
        }
    }
}

/// The columns read, by their names in the list's header.
const TEXT_COLUMNS: [&str; 9] = [
    "Model Year",
    "Represented Test Veh Make",
    "Represented Test Veh Model",
    "Test Vehicle ID",
    "Test Veh Configuration #",
    "Test Number",
    "Test Veh Displacement (L)",
    "Test Procedure Description",
    "Test Fuel Type Description",
];
const REQUIRED_NUMBERS: [&str; 5] = [
    "Equivalent Test Weight (lbs.)",
    "Rated Horsepower",
    "Target Coef A (lbf)",
    "Target Coef B (lbf/mph)",
    "Target Coef C (lbf/mph**2)",
];
const OPTIONAL_NUMBERS: [&str; 5] = ["RND_ADJ_FE", "FE Bag 1", "FE Bag 2", "FE Bag 3", "FE Bag 4"];

/// The file's text: UTF-8 when it is valid UTF-8, else Latin-1 (each byte one character).
fn decode(bytes: &[u8]) -> String {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(text) => text.to_string(),
        Err(_) => bytes.iter().map(|&b| b as char).collect(),
    }
}

/// Reads every row of a list file.
pub fn read_list(path: &Path) -> Result<Vec<TestRow>> {
    let bytes = crate::input_file::read_input_file(path)?;
    read_list_bytes(&bytes, &path.display().to_string())
}

/// Reads every row of a list's bytes; `source` names it in errors.
pub fn read_list_bytes(bytes: &[u8], source: &str) -> Result<Vec<TestRow>> {
    let text = decode(bytes);
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let headers =
        reader.headers().map_err(|err| Error::input(source, "line 1", format!("a CSV header ({err})")))?.clone();
    let find = |name: &str| -> Result<usize> {
        crate::csv_input::column(&headers, name)
            .ok_or_else(|| Error::input(source, "line 1", format!("a column \"{name}\" (an EPA Test Car List header)")))
    };
    let text_idx: Vec<usize> = TEXT_COLUMNS.iter().map(|c| find(c)).collect::<Result<_>>()?;
    let req_idx: Vec<usize> = REQUIRED_NUMBERS.iter().map(|c| find(c)).collect::<Result<_>>()?;
    let opt_idx: Vec<usize> = OPTIONAL_NUMBERS.iter().map(|c| find(c)).collect::<Result<_>>()?;
    let unit_idx = crate::csv_input::column(&headers, "FE_UNIT");
    let category_idx = crate::csv_input::column(&headers, "Test Category");
    let mut rows = Vec::new();
    for record in reader.byte_records() {
        let record = record.map_err(crate::csv_input::row_error(source))?;
        let line = record_line(&record);
        if record.iter().all(|f| f.is_empty()) {
            continue;
        }
        crate::limits::check_points(rows.len() + 1, source)?;
        rows.push(parse_row(&record, line, source, &text_idx, &req_idx, &opt_idx, unit_idx, category_idx)?);
    }
    if rows.is_empty() {
        return Err(Error::input(source, "line 2", "at least one test row"));
    }
    Ok(rows)
}

fn field(record: &csv::ByteRecord, i: usize) -> String {
    String::from_utf8_lossy(record.get(i).unwrap_or_default()).trim().to_string()
}

/// A number field: `Ok(None)` when empty, an error naming line and column when not a number.
fn number(record: &csv::ByteRecord, i: usize, column: &str, line: u64, source: &str) -> Result<Option<f64>> {
    let raw = record.get(i).unwrap_or_default();
    if raw.trim_ascii().is_empty() {
        return Ok(None);
    }
    match parse_number(raw) {
        Some(v) if v.is_finite() => Ok(Some(v)),
        _ => Err(Error::input(
            source,
            format!("line {line}, column \"{column}\""),
            format!("\"{}\": expected a number", String::from_utf8_lossy(raw)),
        )),
    }
}

#[allow(clippy::too_many_arguments)]
fn parse_row(
    record: &csv::ByteRecord,
    line: u64,
    source: &str,
    text_idx: &[usize],
    req_idx: &[usize],
    opt_idx: &[usize],
    unit_idx: Option<usize>,
    category_idx: Option<usize>,
) -> Result<TestRow> {
    let t: Vec<String> = text_idx.iter().map(|&i| field(record, i)).collect();
    let mut req = [0.0; 5];
    for (k, (&i, name)) in req_idx.iter().zip(REQUIRED_NUMBERS).enumerate() {
        req[k] = number(record, i, name, line, source)?.ok_or_else(|| {
            Error::input(source, format!("line {line}, column \"{name}\""), "a number (the field is empty)")
        })?;
    }
    let mut opt = [None; 5];
    for (k, (&i, name)) in opt_idx.iter().zip(OPTIONAL_NUMBERS).enumerate() {
        // Fuel economy must be positive to be used; 0 (the list's "no value") counts as none.
        opt[k] = number(record, i, name, line, source)?.filter(|v| *v > 0.0);
    }
    if t[3].is_empty() {
        return Err(Error::input(source, format!("line {line}, column \"Test Vehicle ID\""), "a test vehicle id"));
    }
    let category = category_idx.map(|i| field(record, i)).unwrap_or_default();
    let at = |column: &str| format!("line {line}, column \"{column}\"");
    crate::limits::EPA_RATED_POWER_HP.check(req[1], source, at("Rated Horsepower"))?;
    for (k, value) in opt.iter().enumerate() {
        if let Some(v) = value {
            crate::limits::EPA_FUEL_ECONOMY.check(*v, source, at(OPTIONAL_NUMBERS[k]))?;
        }
    }
    Ok(TestRow {
        source: source.to_string(),
        line,
        model_year: t[0].clone(),
        make: t[1].clone(),
        model: t[2].clone(),
        vehicle_id: t[3].clone(),
        config: t[4].clone(),
        test_number: t[5].clone(),
        displacement_l: t[6].clone(),
        etw_lb: req[0],
        rated_hp: req[1],
        a_lbf: req[2],
        b_lbf_per_mph: req[3],
        c_lbf_per_mph2: req[4],
        procedure: Procedure::from_description(&t[7], &category),
        procedure_text: t[7].clone(),
        fuel: TestFuel::from_description(&t[8]),
        fuel_text: t[8].clone(),
        fe: opt[0],
        fe_unit: unit_idx.map(|i| field(record, i)).unwrap_or_default(),
        bags: [opt[1], opt[2], opt[3], opt[4]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "Model Year,Represented Test Veh Make,Represented Test Veh Model,Test Vehicle ID,Test Veh Configuration #,Test Veh Displacement (L),Rated Horsepower,Equivalent Test Weight (lbs.),Test Number,Test Procedure Description,Test Fuel Type Description,Test Category,RND_ADJ_FE,FE_UNIT,FE Bag 1,FE Bag 2,FE Bag 3,FE Bag 4,Target Coef A (lbf),Target Coef B (lbf/mph),Target Coef C (lbf/mph**2)";

    #[test]
    fn reads_rows_by_column_name_in_latin1() {
        let text = format!(
            "{HEADER}\n2016,Caf\u{e9},Made Up,ID1,0,2.0,200,4000,T1,Federal fuel 2-day exhaust (w/can load),Tier 2 Cert Gasoline,FTP,30.1,MPG,25,30,33,,30,0.2,0.02\n\
             2016,Caf\u{e9},Made Up,ID1,0,2.0,200,4000,T2,HWFE,Tier 2 Cert Gasoline,HWY,45,MPG,,,,,30,0.2,0.02\n"
        );
        // Latin-1 bytes: é is one byte 0xE9.
        let bytes: Vec<u8> = text.chars().map(|c| c as u32 as u8).collect();
        let rows = read_list_bytes(&bytes, "list.csv").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].make, "Café");
        assert_eq!(rows[0].procedure, Procedure::Ftp);
        assert_eq!(rows[0].bags, [Some(25.0), Some(30.0), Some(33.0), None]);
        assert_eq!(rows[1].procedure, Procedure::Hwfet);
        assert_eq!(rows[1].line, 3);
    }

    #[test]
    fn bad_numbers_and_missing_columns_name_line_and_column() {
        let text =
            format!("{HEADER}\n2016,M,X,ID1,0,2.0,200,heavy,T1,HWFE,Tier 2 Cert Gasoline,HWY,45,MPG,,,,,30,0.2,0.02\n");
        let err = read_list_bytes(text.as_bytes(), "list.csv").unwrap_err().to_string();
        assert!(err.contains("list.csv") && err.contains("line 2") && err.contains("Equivalent Test Weight"), "{err}");
        let text =
            format!("{HEADER}\n2016,M,X,ID1,0,2.0,,4000,T1,HWFE,Tier 2 Cert Gasoline,HWY,45,MPG,,,,,30,0.2,0.02\n");
        let err = read_list_bytes(text.as_bytes(), "list.csv").unwrap_err().to_string();
        assert!(err.contains("Rated Horsepower") && err.contains("empty"), "{err}");
        let err = read_list_bytes(b"a,b\n1,2\n", "other.csv").unwrap_err().to_string();
        assert!(err.contains("other.csv") && err.contains("line 1") && err.contains("Model Year"), "{err}");
    }
}
