//! Which tests a validation runs: a folder of one-cycle D3 files, or a manifest that picks
//! cycles out of D3 files as they are downloaded (several cycles one after another, told apart
//! only by the `Phase_#` column; the cycle names are in the summary sheet).
//!
//! A manifest is TOML or CSV (by extension); paths are relative to the manifest.
//!
//! ```toml
//! [[test]]
//! file = "61403102 Test Data.txt"
//! phases = [1]          # optional: all samples of the file when absent
//! cycle = "ECE"         # optional: from the file name when absent
//! role = "holdout"      # optional: "fit" or "holdout"; else --fit-cycles decides
//! id = "61403102-ece"   # optional: <file id>-p<phases> when absent
//! ```
//!
//! CSV: a header with `file` and optionally `phases` (`1`, `1;2`, `1 2`, empty = all), `cycle`,
//! `role`, `id`; one test per row.
//!
//! The folder form gives exactly the tests a manifest listing each file without `phases` gives.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::Role;
use super::d3::{self, D3Test};
use crate::error::{Error, Result};
use crate::input_file::read_input_text;
use crate::text::quote;

/// One test to validate, with the role the manifest gave it (if any).
#[derive(Debug, Clone)]
pub struct SelectedTest {
    pub test: D3Test,
    pub role: Option<Role>,
}

/// One manifest entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub file: PathBuf,
    pub phases: Option<Vec<u32>>,
    pub cycle: Option<String>,
    pub role: Option<Role>,
    pub id: Option<String>,
    /// Where the entry is, for messages (`test 2` / `line 3`).
    pub location: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlManifest {
    #[serde(rename = "test")]
    tests: Vec<TomlEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TomlEntry {
    file: PathBuf,
    #[serde(default)]
    phases: Option<Vec<u32>>,
    #[serde(default)]
    cycle: Option<String>,
    #[serde(default)]
    role: Option<String>,
    #[serde(default)]
    id: Option<String>,
}

fn parse_role(text: &str, source: &str, location: &str) -> Result<Option<Role>> {
    match text.trim().to_ascii_lowercase().as_str() {
        "" => Ok(None),
        "fit" => Ok(Some(Role::Fit)),
        "holdout" | "hold-out" | "hold_out" => Ok(Some(Role::Holdout)),
        other => Err(Error::input(source, location, format!("role = {}: expected fit or holdout", quote(other)))),
    }
}

/// Reads a manifest (TOML or CSV by extension); file paths become relative to its folder.
pub fn read(path: &Path) -> Result<Vec<Entry>> {
    let text = read_input_text(path)?;
    let source = path.display().to_string();
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let mut entries = if is_csv { parse_csv(&text, &source)? } else { parse_toml(&text, &source)? };
    let folder = path.parent().unwrap_or(Path::new(""));
    for entry in &mut entries {
        if entry.file.is_relative() {
            entry.file = folder.join(&entry.file);
        }
    }
    if entries.is_empty() {
        return Err(Error::input(&source, "", "at least one test ([[test]] with file = ...)"));
    }
    Ok(entries)
}

/// Parses TOML manifest text.
pub fn parse_toml(text: &str, source: &str) -> Result<Vec<Entry>> {
    let manifest: TomlManifest = toml::from_str(text).map_err(|err| crate::error::toml_error(source, text, &err))?;
    manifest
        .tests
        .into_iter()
        .enumerate()
        .map(|(k, e)| {
            let location = format!("test {}", k + 1);
            Ok(Entry {
                role: parse_role(e.role.as_deref().unwrap_or(""), source, &location)?,
                file: e.file,
                phases: e.phases,
                cycle: e.cycle.filter(|c| !c.trim().is_empty()),
                id: e.id.filter(|c| !c.trim().is_empty()),
                location,
            })
        })
        .collect()
}

/// Parses CSV manifest text.
pub fn parse_csv(text: &str, source: &str) -> Result<Vec<Entry>> {
    let (mut reader, headers) = crate::csv_input::reader_with_header(text.as_bytes(), source)?;
    let [file_col] = crate::csv_input::required_columns(&headers, source, ["file"])?;
    let col = |name: &str| crate::csv_input::column(&headers, name);
    let (phases_col, cycle_col, role_col, id_col) = (col("phases"), col("cycle"), col("role"), col("id"));
    let mut entries = Vec::new();
    for record in reader.records() {
        let record = record.map_err(crate::csv_input::row_error(source))?;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let location = format!("line {line}");
        let get = |c: Option<usize>| c.and_then(|c| record.get(c)).unwrap_or("").trim().to_string();
        let phases_text = get(phases_col);
        let phases = if phases_text.is_empty() || phases_text.eq_ignore_ascii_case("all") {
            None
        } else {
            let mut list = Vec::new();
            for token in phases_text.split([';', ' ', '+', '|']).filter(|t| !t.is_empty()) {
                list.push(token.parse::<u32>().map_err(|_| {
                    Error::input(
                        source,
                        &location,
                        format!(
                            "phases = {}: expected phase numbers separated by ';' (e.g. 1;2) or empty for all",
                            quote(&phases_text)
                        ),
                    )
                })?);
            }
            Some(list)
        };
        let file = get(Some(file_col));
        if file.is_empty() {
            return Err(Error::input(source, &location, "file = \"\": expected the path of a D3 test file"));
        }
        entries.push(Entry {
            file: PathBuf::from(file),
            phases,
            cycle: Some(get(cycle_col)).filter(|c| !c.is_empty()),
            role: parse_role(&get(role_col), source, &location)?,
            id: Some(get(id_col)).filter(|c| !c.is_empty()),
            location,
        });
    }
    Ok(entries)
}

/// The entries of a folder: each `*_test_data.txt` file whole, role from the fit cycles.
pub fn folder_entries(dir: &Path) -> Result<Vec<Entry>> {
    Ok(super::d3_files(dir)?
        .into_iter()
        .map(|file| Entry { file, phases: None, cycle: None, role: None, id: None, location: String::new() })
        .collect())
}

/// Reads the entries' files (each file once) and cuts out their phases.
pub fn load(entries: &[Entry], manifest_source: &str) -> Result<Vec<SelectedTest>> {
    let mut files: BTreeMap<PathBuf, D3Test> = BTreeMap::new();
    let mut out = Vec::with_capacity(entries.len());
    for entry in entries {
        if !files.contains_key(&entry.file) {
            files.insert(entry.file.clone(), d3::read_d3_file(&entry.file)?);
        }
        let whole = &files[&entry.file];
        let mut test = match &entry.phases {
            None => whole.clone(),
            Some(phases) if phases.is_empty() => {
                return Err(Error::input(
                    manifest_source,
                    &entry.location,
                    "phases = []: expected phase numbers, or no phases key for the whole file",
                ));
            }
            Some(phases) => {
                let suffix = phases.iter().map(u32::to_string).collect::<Vec<_>>().join("+");
                let id = format!("{}-p{suffix}", whole.id);
                let cycle = format!("{}-P{suffix}", whole.cycle);
                whole.select_phases(phases, &id, &cycle)?
            }
        };
        if let Some(cycle) = &entry.cycle {
            test.cycle = d3::cycle_label(cycle);
        }
        if let Some(id) = &entry.id {
            test.id = id.clone();
        }
        out.push(SelectedTest { test, role: entry.role });
    }
    let mut seen = std::collections::HashSet::new();
    for (selected, entry) in out.iter().zip(entries) {
        if !seen.insert(selected.test.id.clone()) {
            return Err(Error::input(
                manifest_source,
                &entry.location,
                format!("id {} twice: expected a distinct id per test (give id = ...)", quote(&selected.test.id)),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_and_csv_manifests_read_the_same() {
        let toml = "[[test]]\nfile = \"a.txt\"\nphases = [1, 2]\ncycle = \"udds\"\nrole = \"fit\"\n\n[[test]]\nfile = \"a.txt\"\nphases = [3]\n";
        let csv = "file,phases,cycle,role\na.txt,1;2,udds,fit\na.txt,3,,\n";
        let a = parse_toml(toml, "m.toml").unwrap();
        let b = parse_csv(csv, "m.csv").unwrap();
        assert_eq!(a.len(), 2);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!((&x.file, &x.phases, &x.cycle, x.role), (&y.file, &y.phases, &y.cycle, y.role));
        }
        assert_eq!(a[0].phases, Some(vec![1, 2]));
        assert_eq!(a[1].role, None);
    }

    #[test]
    fn bad_manifest_entries_are_named() {
        let err = parse_csv("file,phases\na.txt,one\n", "m.csv").unwrap_err().to_string();
        assert!(err.contains("m.csv") && err.contains("line 2") && err.contains("phases"), "{err}");
        let err = parse_toml("[[test]]\nfile = \"a\"\nrole = \"maybe\"\n", "m.toml").unwrap_err().to_string();
        assert!(err.contains("test 1") && err.contains("fit or holdout"), "{err}");
        let err = parse_toml("[[test]]\nfile = \"a\"\nphase = [1]\n", "m.toml").unwrap_err().to_string();
        assert!(err.contains("m.toml") && err.contains("line"), "{err}");
    }
}
