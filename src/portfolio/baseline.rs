//! Night over night: runs whose consumption (kWh/100 km) or CO2 (kg, the scenario's grid)
//! moved by more than the manifest's `change_threshold_pct` against a previous output.
//! Runs are matched by their id (route | profile | seed | scenario | vehicle | mode), not by
//! their key: the point is to see what changed when an input changed.

use std::collections::HashMap;
use std::path::Path;

use crate::error::Result;
use crate::results::{CO2_SELECTED_KG, KWH_PER_100KM, Row, read_rows};

/// One flagged change.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    pub run_id: String,
    pub report: String,
    /// `kWh/100 km` or `CO2 kg`.
    pub metric: &'static str,
    pub before: f64,
    pub after: f64,
    /// (after - before) / |before| x 100; infinite when before was 0.
    pub change_pct: f64,
}

/// The comparison against a baseline folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub baseline: String,
    pub threshold_pct: f64,
    /// Runs found in both with numbers on both sides.
    pub compared: usize,
    /// Runs new tonight, and runs of the baseline no longer in the portfolio.
    pub added: usize,
    pub removed: usize,
    pub changes: Vec<Change>,
}

/// Compares `rows` with the rows of `baseline/results.parquet`.
pub fn compare(baseline: &Path, rows: &[Row], threshold_pct: f64) -> Result<Comparison> {
    let before_rows = read_rows(&baseline.join("results.parquet"))?;
    Ok(compare_rows(&baseline.display().to_string(), &before_rows, rows, threshold_pct))
}

/// Compares two sets of rows (in the order of `rows`, consumption before CO2).
pub fn compare_rows(baseline: &str, before_rows: &[Row], rows: &[Row], threshold_pct: f64) -> Comparison {
    let before: HashMap<&str, &Row> = before_rows.iter().map(|r| (r.run_id(), r)).collect();
    let mut comparison = Comparison {
        baseline: baseline.to_string(),
        threshold_pct,
        compared: 0,
        added: 0,
        removed: 0,
        changes: Vec::new(),
    };
    let mut seen = 0usize;
    for row in rows {
        let Some(old) = before.get(row.run_id()) else {
            comparison.added += 1;
            continue;
        };
        seen += 1;
        let mut compared = false;
        for (metric, idx) in [("kWh/100 km", KWH_PER_100KM), ("CO2 kg", CO2_SELECTED_KG)] {
            let (Some(b), Some(a)) = (old.value(idx), row.value(idx)) else {
                continue;
            };
            compared = true;
            let change_pct = if b != 0.0 {
                (a - b) / b.abs() * 100.0
            } else if a == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            if change_pct.abs() > threshold_pct {
                comparison.changes.push(Change {
                    run_id: row.run_id().to_string(),
                    report: row.report().to_string(),
                    metric,
                    before: b,
                    after: a,
                    change_pct,
                });
            }
        }
        if compared {
            comparison.compared += 1;
        }
    }
    comparison.removed = before_rows.len() - seen.min(before_rows.len());
    comparison
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(id: &str, kwh: f64, co2: f64) -> Row {
        let mut r = Row::new(0, id.into(), "r", "", "-", None, "auto", "v", "electric", "k");
        r.values[KWH_PER_100KM] = Some(kwh);
        r.values[CO2_SELECTED_KG] = Some(co2);
        r
    }

    #[test]
    fn flags_changes_above_threshold_only() {
        let before = vec![row("a", 10.0, 1.0), row("b", 20.0, 2.0), row("gone", 1.0, 1.0)];
        let after = vec![row("a", 10.05, 1.0), row("b", 21.0, 2.0), row("new", 1.0, 1.0)];
        let c = compare_rows("base", &before, &after, 1.0);
        assert_eq!(c.changes.len(), 1);
        assert_eq!(c.changes[0].run_id, "b");
        assert!((c.changes[0].change_pct - 5.0).abs() < 1e-9);
        assert_eq!((c.compared, c.added, c.removed), (2, 1, 1));
    }
}
