//! Look-up tables of the LTM (thesis section 3.3: efficiency "depending on the motor speed and
//! the motor moment"): 2-D grids over (motor speed, motor torque) with bilinear interpolation,
//! clamped at the edges, and the two CSV formats user maps come in.
//!
//! CSV formats (efficiency in percent, 0 < η <= 100):
//! - wide: first header cell `speed_rpm\torque_nm` (or `speed_rpm/torque_nm`), the other header
//!   cells are the torque nodes in N m; every following row is a speed node in rpm and one
//!   efficiency per torque node.
//! - long: header `speed_rpm,torque_nm,efficiency_pct` (any column order), one node per row;
//!   every (speed, torque) pair of the grid must appear exactly once.
//!
//! Both axes must be strictly increasing (wide: as written; long: after sorting), with at least
//! two nodes, and torque and speed nodes must be > 0 (efficiency is undefined at zero output).
//! A missing or empty cell is a hole and refused. An efficiency of exactly 0 is read as "outside
//! the operating envelope" (the convention of digitised maps) and filled from the nearest
//! in-envelope node of the same speed row, preferring lower torque; the number of filled cells
//! is reported. Negative, non-finite or > 100 % efficiencies are refused.

use std::path::Path;

use crate::error::{Error, Result};
use crate::input_file::read_input_text;

/// One strictly increasing axis. Uniform axes are located by an index computation, others by a
/// binary search.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    nodes: Vec<f64>,
    first: f64,
    last: f64,
    /// 1 / node spacing when the axis is uniform (relative spacing error < 1e-9), else 0.
    inv_step: f64,
}

impl Axis {
    /// An axis from its nodes; `Err` says what is wrong (for the caller to place in a message).
    pub fn new(nodes: Vec<f64>) -> std::result::Result<Axis, String> {
        if nodes.len() < 2 {
            return Err(format!("at least 2 nodes, found {}", nodes.len()));
        }
        for (k, pair) in nodes.windows(2).enumerate() {
            if !(pair[0].is_finite() && pair[1].is_finite() && pair[1] > pair[0]) {
                return Err(format!(
                    "strictly increasing finite nodes, found {} then {} (nodes {} and {})",
                    pair[0],
                    pair[1],
                    k + 1,
                    k + 2
                ));
            }
        }
        let first = nodes[0];
        let last = nodes[nodes.len() - 1];
        let step = (last - first) / (nodes.len() - 1) as f64;
        let uniform =
            nodes.iter().enumerate().all(|(k, &x)| (x - (first + k as f64 * step)).abs() <= 1e-9 * (last - first));
        Ok(Axis { first, last, inv_step: if uniform { 1.0 / step } else { 0.0 }, nodes })
    }

    /// `n` evenly spaced nodes from `first` to `last`.
    pub fn linspace(first: f64, last: f64, n: usize) -> Axis {
        let nodes: Vec<f64> = (0..n).map(|k| first + (last - first) * k as f64 / (n - 1) as f64).collect();
        // Evenly spaced increasing nodes always form a valid axis for n >= 2 and first < last.
        Axis::new(nodes).expect("linspace axis is increasing")
    }

    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Cell index `i` (nodes i and i+1), fraction in [0, 1] and whether `x` lay outside the
    /// axis (and was clamped to its edge).
    #[inline(always)]
    pub fn locate(&self, x: f64) -> (usize, f64, bool) {
        let n = self.nodes.len();
        if x <= self.first || x.is_nan() {
            return (0, 0.0, x < self.first);
        }
        if x >= self.last {
            return (n - 2, 1.0, x > self.last);
        }
        if self.inv_step > 0.0 {
            let pos = (x - self.first) * self.inv_step;
            let i = (pos as usize).min(n - 2);
            return (i, (pos - i as f64).clamp(0.0, 1.0), false);
        }
        let i = self.nodes.partition_point(|&node| node <= x).saturating_sub(1).min(n - 2);
        let x0 = self.nodes[i];
        (i, (x - x0) / (self.nodes[i + 1] - x0), false)
    }
}

/// Values on a speed x torque grid (row-major: one row per speed node).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid2 {
    pub speed: Axis,
    pub torque: Axis,
    values: Vec<f64>,
}

impl Grid2 {
    /// A grid from its axes and row-major values (`speed.len() * torque.len()` of them).
    pub fn new(speed: Axis, torque: Axis, values: Vec<f64>) -> Grid2 {
        assert_eq!(values.len(), speed.len() * torque.len(), "grid size matches its axes");
        Grid2 { speed, torque, values }
    }

    /// Fills a grid by evaluating `f(speed, torque)` at every node.
    pub fn from_fn(speed: Axis, torque: Axis, mut f: impl FnMut(f64, f64) -> f64) -> Grid2 {
        let mut values = Vec::with_capacity(speed.len() * torque.len());
        for &s in speed.nodes() {
            for &t in torque.nodes() {
                values.push(f(s, t));
            }
        }
        Grid2 { speed, torque, values }
    }

    /// The value at node (row `i`, column `j`).
    pub fn node(&self, i: usize, j: usize) -> f64 {
        self.values[i * self.torque.len() + j]
    }

    /// Bilinear interpolation at (`speed`, `torque`), clamped at the edges; the flag says
    /// whether either coordinate was outside the grid.
    #[inline(always)]
    pub fn at(&self, speed: f64, torque: f64) -> (f64, bool) {
        let (i, u, out_s) = self.speed.locate(speed);
        let (j, w, out_t) = self.torque.locate(torque);
        let cols = self.torque.len();
        let base = i * cols + j;
        let v00 = self.values[base];
        let v01 = self.values[base + 1];
        let v10 = self.values[base + cols];
        let v11 = self.values[base + cols + 1];
        let low = v00 + (v01 - v00) * w;
        let high = v10 + (v11 - v10) * w;
        (low + (high - low) * u, out_s | out_t)
    }

    /// Same grid, values mapped node by node.
    pub fn map(&self, mut f: impl FnMut(f64, f64, f64) -> f64) -> Grid2 {
        let cols = self.torque.len();
        let values = self
            .values
            .iter()
            .enumerate()
            .map(|(k, &v)| f(self.speed.nodes()[k / cols], self.torque.nodes()[k % cols], v))
            .collect();
        Grid2 { speed: self.speed.clone(), torque: self.torque.clone(), values }
    }
}

/// An efficiency map read from CSV: speed in rpm, torque in N m, efficiency as a fraction.
#[derive(Debug, Clone, PartialEq)]
pub struct EfficiencyMap {
    pub grid: Grid2,
    /// Cells that read 0 ("outside the envelope") and were filled from their row.
    pub filled_cells: usize,
    pub source: String,
}

impl EfficiencyMap {
    /// Reads a map in the wide or the long format (module docs).
    pub fn from_csv_file(path: &Path) -> Result<EfficiencyMap> {
        let text = read_input_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parses map CSV text; `source` names it in errors.
    pub fn from_csv_str(text: &str, source: &str) -> Result<EfficiencyMap> {
        let records = csv_records(text, source)?;
        let mut lines = records.iter().map(|(line, record)| (*line, record));
        let Some((_, header)) = lines.next() else {
            return Err(Error::input(
                source,
                "line 1",
                "a header: speed_rpm,torque_nm,efficiency_pct or speed_rpm\\torque_nm,T1,T2,...",
            ));
        };
        let cells: Vec<&str> = header.iter().collect();
        let first = cells[0].to_ascii_lowercase();
        let (speed, torque, mut raw) = if matches!(first.as_str(), "speed_rpm\\torque_nm" | "speed_rpm/torque_nm") {
            read_wide(source, &cells, lines)?
        } else if cells.len() == 3
            && ["speed_rpm", "torque_nm", "efficiency_pct"].iter().all(|name| cells.contains(name))
        {
            read_long(source, &cells, lines)?
        } else {
            return Err(Error::input(
                source,
                "line 1",
                format!(
                    "header {:?}: expected speed_rpm,torque_nm,efficiency_pct (long) or speed_rpm\\torque_nm followed by torque nodes in N m (wide)",
                    cells.join(",")
                ),
            ));
        };
        let speed_axis =
            Axis::new(speed.clone()).map_err(|e| Error::input(source, "speed_rpm", format!("expected {e}")))?;
        let torque_axis =
            Axis::new(torque.clone()).map_err(|e| Error::input(source, "torque_nm", format!("expected {e}")))?;
        for (label, first) in [("speed_rpm", speed_axis.nodes()[0]), ("torque_nm", torque_axis.nodes()[0])] {
            if first <= 0.0 {
                return Err(Error::input(
                    source,
                    label,
                    format!("node {first}: expected nodes > 0 (efficiency is undefined at zero output)"),
                ));
            }
        }
        let cols = torque.len();
        let mut filled = 0;
        for (row, &speed_rpm) in speed.iter().enumerate() {
            let cells = &mut raw[row * cols..(row + 1) * cols];
            if cells.iter().all(|&v| v == 0.0) {
                return Err(Error::input(
                    source,
                    format!("speed {speed_rpm} rpm"),
                    "at least one efficiency > 0 in every speed row",
                ));
            }
            let original: Vec<f64> = cells.to_vec();
            for j in 0..cols {
                if original[j] == 0.0 {
                    let lower = (0..j).rev().find(|&k| original[k] > 0.0);
                    let higher = (j + 1..cols).find(|&k| original[k] > 0.0);
                    let from = lower.or(higher).unwrap_or(j);
                    cells[j] = original[from];
                    filled += 1;
                }
            }
        }
        let values = raw.into_iter().map(|pct| pct / 100.0).collect();
        Ok(EfficiencyMap {
            grid: Grid2::new(speed_axis, torque_axis, values),
            filled_cells: filled,
            source: source.to_string(),
        })
    }
}

fn parse_number(source: &str, line: usize, what: &str, text: &str) -> Result<f64> {
    let text = text.trim();
    if text.is_empty() {
        return Err(Error::input(
            source,
            format!("line {line}"),
            format!("{what}: empty cell (a hole in the map): expected a number"),
        ));
    }
    text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
        Error::input(source, format!("line {line}"), format!("{what} {text:?}: expected a finite number"))
    })
}

fn check_efficiency(source: &str, line: usize, value: f64) -> Result<f64> {
    if !(0.0..=100.0).contains(&value) {
        return Err(Error::input(
            source,
            format!("line {line}"),
            format!("efficiency {value}: expected a percentage 0 < x <= 100 (0 marks outside the envelope)"),
        ));
    }
    Ok(value)
}

type RawMap = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The map's non-empty records with their line numbers (the `csv` crate: quoted cells and
/// CRLF line ends read as the rest; cells trimmed; rows may differ in length, checked by the
/// readers with the line named).
fn csv_records(text: &str, source: &str) -> Result<Vec<(usize, csv::StringRecord)>> {
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|err| {
            let line = err.position().map(|p| p.line()).unwrap_or(0);
            Error::input(source, format!("line {line}"), format!("{err}: expected comma-separated cells"))
        })?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        if record.iter().all(str::is_empty) {
            continue;
        }
        out.push((line, record));
    }
    Ok(out)
}

fn read_wide<'a>(
    source: &str,
    header: &[&str],
    lines: impl Iterator<Item = (usize, &'a csv::StringRecord)>,
) -> Result<RawMap> {
    let torque: Vec<f64> =
        header[1..].iter().map(|cell| parse_number(source, 1, "torque node", cell)).collect::<Result<_>>()?;
    Axis::new(torque.clone()).map_err(|e| Error::input(source, "line 1", format!("torque nodes: expected {e}")))?;
    let mut speed = Vec::new();
    let mut values = Vec::new();
    for (number, line) in lines {
        let cells: Vec<&str> = line.iter().collect();
        if cells.len() != torque.len() + 1 {
            return Err(Error::input(
                source,
                format!("line {number}"),
                format!(
                    "{} cells (speed + one per torque node), found {}: a hole in the map",
                    torque.len() + 1,
                    cells.len()
                ),
            ));
        }
        let s = parse_number(source, number, "speed", cells[0])?;
        if let Some(&previous) = speed.last()
            && s <= previous
        {
            return Err(Error::input(
                source,
                format!("line {number}"),
                format!("speed {s} rpm after {previous} rpm: expected strictly increasing speed rows"),
            ));
        }
        speed.push(s);
        for cell in &cells[1..] {
            let v = parse_number(source, number, "efficiency", cell)?;
            values.push(check_efficiency(source, number, v)?);
        }
    }
    Ok((speed, torque, values))
}

fn read_long<'a>(
    source: &str,
    header: &[&str],
    lines: impl Iterator<Item = (usize, &'a csv::StringRecord)>,
) -> Result<RawMap> {
    let column = |name: &str| header.iter().position(|c| *c == name).unwrap_or(0);
    let (cs, ct, ce) = (column("speed_rpm"), column("torque_nm"), column("efficiency_pct"));
    let mut rows: Vec<(f64, f64, f64, usize)> = Vec::new();
    for (number, line) in lines {
        let cells: Vec<&str> = line.iter().collect();
        if cells.len() != 3 {
            return Err(Error::input(source, format!("line {number}"), format!("3 cells, found {}", cells.len())));
        }
        let s = parse_number(source, number, "speed_rpm", cells[cs])?;
        let t = parse_number(source, number, "torque_nm", cells[ct])?;
        let e = check_efficiency(source, number, parse_number(source, number, "efficiency_pct", cells[ce])?)?;
        rows.push((s, t, e, number));
    }
    let mut speed: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let mut torque: Vec<f64> = rows.iter().map(|r| r.1).collect();
    for axis in [&mut speed, &mut torque] {
        axis.sort_by(f64::total_cmp);
        axis.dedup();
    }
    let cols = torque.len();
    let mut values = vec![f64::NAN; speed.len() * cols];
    for &(s, t, e, number) in &rows {
        // Both values come from these rows, so the searches find them.
        let i = speed.partition_point(|&x| x < s);
        let j = torque.partition_point(|&x| x < t);
        let cell = &mut values[i * cols + j];
        if !cell.is_nan() {
            return Err(Error::input(
                source,
                format!("line {number}"),
                format!("({s} rpm, {t} N m) appears twice: expected each node once"),
            ));
        }
        *cell = e;
    }
    if let Some(k) = values.iter().position(|v| v.is_nan()) {
        return Err(Error::input(
            source,
            format!("speed {} rpm, torque {} N m", speed[k / cols], torque[k % cols]),
            "a row for every (speed, torque) pair of the grid: this node is a hole",
        ));
    }
    Ok((speed, torque, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid2 {
        // v = 1 + 2 s + 3 t + s t on s in {0, 1, 3}, t in {0, 2}: bilinear is exact per cell.
        let speed = Axis::new(vec![0.0, 1.0, 3.0]).unwrap();
        let torque = Axis::new(vec![0.0, 2.0]).unwrap();
        Grid2::from_fn(speed, torque, |s, t| 1.0 + 2.0 * s + 3.0 * t + s * t)
    }

    #[test]
    fn exact_at_nodes() {
        let g = grid();
        for &s in g.speed.nodes() {
            for &t in g.torque.nodes() {
                let (v, clamped) = g.at(s, t);
                assert_eq!(v, 1.0 + 2.0 * s + 3.0 * t + s * t);
                assert!(!clamped);
            }
        }
        // The generated maps' uniform axes (index computation instead of a search).
        let f = |s: f64, t: f64| (s / 1000.0).powf(1.5) + (t / 50.0).powi(2) + 0.1;
        let g = Grid2::from_fn(Axis::linspace(0.0, 10_400.0, 27), Axis::linspace(0.0, 280.0, 29), f);
        for (i, &s) in g.speed.nodes().iter().enumerate() {
            for (j, &t) in g.torque.nodes().iter().enumerate() {
                let (v, clamped) = g.at(s, t);
                assert!((v - g.node(i, j)).abs() <= 1e-12 * g.node(i, j), "({s}, {t}): {v} vs {}", g.node(i, j));
                assert!((g.node(i, j) - f(s, t)).abs() < 1e-12 && !clamped);
            }
        }
    }

    #[test]
    fn bilinear_between_nodes() {
        let g = grid();
        for (s, t) in [(0.5, 1.0), (2.0, 0.5), (2.9, 1.9), (0.1, 0.1)] {
            let (v, clamped) = g.at(s, t);
            assert!((v - (1.0 + 2.0 * s + 3.0 * t + s * t)).abs() < 1e-12, "{s} {t} {v}");
            assert!(!clamped);
        }
        // A non-bilinear function: the value is the weighted mean of the 4 corners.
        let h =
            Grid2::from_fn(Axis::linspace(0.0, 1.0, 2), Axis::linspace(0.0, 1.0, 2), |s, t| (s * 3.0).powi(2) + t * t);
        let (v, _) = h.at(0.25, 0.5);
        let expected = 0.75 * 0.5 * (0.0 + 1.0) + 0.25 * 0.5 * (9.0 + 10.0);
        assert!((v - expected).abs() < 1e-12, "{v} vs {expected}");
    }

    #[test]
    fn clamped_outside_and_flagged() {
        let g = grid();
        assert_eq!(g.at(-1.0, 1.0), (g.at(0.0, 1.0).0, true));
        assert_eq!(g.at(5.0, 3.0), (g.node(2, 1), true));
        assert_eq!(g.at(1.0, -4.0), (g.at(1.0, 0.0).0, true));
        assert!(g.at(f64::NAN, 1.0).0.is_finite());
    }

    #[test]
    fn uniform_and_search_agree() {
        let uniform = Axis::linspace(0.0, 10.0, 11);
        let mut nodes = uniform.nodes().to_vec();
        nodes[5] += 1e-3;
        let uneven = Axis::new(nodes).unwrap();
        for k in 0..1000 {
            let x = k as f64 * 0.01;
            let (i, f, _) = uniform.locate(x);
            let (i2, _, _) = uneven.locate(x);
            assert!((uniform.nodes()[i] + f - x).abs() < 1e-9, "{x}");
            assert!(i2 <= 9 && uneven.nodes()[i2] <= x + 1e-12 && x <= uneven.nodes()[i2 + 1] + 1e-12, "{x}");
        }
    }

    #[test]
    fn wide_and_long_formats_read_the_same_map() {
        let wide = "speed_rpm\\torque_nm,10,20,30\n1000,90,92,0\n2000,91,93,94\n";
        let long = "torque_nm,speed_rpm,efficiency_pct\n10,1000,90\n20,1000,92\n30,1000,0\n10,2000,91\n20,2000,93\n30,2000,94\n";
        let a = EfficiencyMap::from_csv_str(wide, "wide.csv").unwrap();
        let b = EfficiencyMap::from_csv_str(long, "long.csv").unwrap();
        assert_eq!(a.grid, b.grid);
        assert_eq!(a.filled_cells, 1);
        assert_eq!(a.grid.node(0, 2), 0.92);
        assert_eq!(a.grid.node(1, 2), 0.94);
    }

    #[test]
    fn bad_maps_are_refused_with_the_place() {
        let cases = [
            ("speed_rpm\\torque_nm,10,30,20\n1000,90,92,93\n", "torque nodes"),
            ("speed_rpm\\torque_nm,10,20\n2000,90,92\n1000,90,92\n", "line 3"),
            ("speed_rpm\\torque_nm,10,20\n1000,90,\n", "hole"),
            ("speed_rpm\\torque_nm,10,20\n1000,90\n", "hole"),
            ("speed_rpm\\torque_nm,10,20\n1000,90,-3\n", "efficiency -3"),
            ("speed_rpm\\torque_nm,10,20\n1000,90,120\n", "efficiency 120"),
            ("speed_rpm,torque_nm,efficiency_pct\n1000,10,90\n1000,20,90\n2000,10,91\n", "hole"),
            ("speed_rpm,torque_nm,efficiency_pct\n1000,10,90\n1000,10,91\n", "twice"),
            ("rpm,nm,eta\n1,2,3\n", "header"),
            ("speed_rpm\\torque_nm,0,20\n1000,90,92\n2000,90,92\n", "torque_nm"),
            ("speed_rpm\\torque_nm,10,20\n1000,0,0\n2000,90,92\n", "every speed row"),
        ];
        for (text, needle) in cases {
            let err = EfficiencyMap::from_csv_str(text, "map.csv").unwrap_err();
            let message = err.to_string();
            assert_eq!(err.exit_code(), 2);
            assert!(message.starts_with("map.csv: ") && message.contains(needle), "{needle:?} not in {message}");
            assert!(!message.contains('\n'));
        }
    }
}
