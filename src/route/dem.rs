//! Heights from a terrain model (issue 21, `--dem DIR`): SRTM `.hgt` tiles give heights to
//! tracks without `<ele>` and replace GPS altitude, the noisiest coordinate of a fix.
//!
//! A tile covers one degree square and is named by its south-west corner (`N35E136.hgt`,
//! `S01W037.hgt`); it holds n x n big-endian signed 16-bit heights in metres, rows from north
//! to south, columns from west to east, the edges shared with the neighbours (SRTM1: n = 3601,
//! SRTM3: n = 1201; any n >= 2 with the right file size is read). -32768 marks a void. Heights
//! are interpolated bilinearly between the four surrounding samples (voids left out); a point
//! without a tile, or in a void, keeps what the file says. Tiles are read once per run.
//!
//! What the folder cannot give is said, never skipped silently: a tile name that is not a
//! regular file (a FIFO, a folder, a device) is refused naming it; a tile named in lower case
//! (`n35e136.hgt`, as some mirrors ship them) is read when the upper-case name is absent; a
//! sample outside [`crate::limits::ELEVATION_M`] (other than the void marker) refuses the tile
//! naming the bound, its row and column.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The void marker of SRTM tiles.
const VOID: i16 = -32768;

/// One tile: its side in samples and the samples, north row first.
struct Tile {
    n: usize,
    samples: Vec<i16>,
}

/// A folder of `.hgt` tiles, read on demand.
pub struct Dem {
    dir: PathBuf,
    tiles: HashMap<(i32, i32), Option<Tile>>,
}

/// The file name of the tile whose south-west corner is (`lat`, `lon`), whole degrees.
pub fn tile_name(lat: i32, lon: i32) -> String {
    format!(
        "{}{:02}{}{:03}.hgt",
        if lat >= 0 { 'N' } else { 'S' },
        lat.unsigned_abs(),
        if lon >= 0 { 'E' } else { 'W' },
        lon.unsigned_abs()
    )
}

impl Dem {
    /// The terrain model of folder `dir` (refused when it is not a folder).
    pub fn open(dir: &Path) -> Result<Dem> {
        if !dir.is_dir() {
            return Err(Error::input(
                "--dem",
                dir.display().to_string(),
                "a folder of SRTM .hgt tiles (N35E136.hgt, ...)",
            ));
        }
        Ok(Dem { dir: dir.to_path_buf(), tiles: HashMap::new() })
    }

    /// The tile of the square with south-west corner (`lat`, `lon`): `None` when the folder has
    /// none; an error when it has one that is not a tile.
    fn tile(&mut self, lat: i32, lon: i32) -> Result<Option<&Tile>> {
        if !self.tiles.contains_key(&(lat, lon)) {
            let tile = match self.tile_path(lat, lon)? {
                Some(path) => Some(read_tile(&path)?),
                None => None,
            };
            self.tiles.insert((lat, lon), tile);
        }
        Ok(self.tiles[&(lat, lon)].as_ref())
    }

    /// The file of the tile (`lat`, `lon`): its upper-case name, else its lower-case name, else
    /// none; a name that exists but is no regular file is refused.
    fn tile_path(&self, lat: i32, lon: i32) -> Result<Option<PathBuf>> {
        let name = tile_name(lat, lon);
        for candidate in [name.clone(), name.to_lowercase()] {
            let path = self.dir.join(&candidate);
            // `metadata` follows links: a link to a tile is a tile.
            match std::fs::metadata(&path) {
                Ok(meta) if meta.is_file() => return Ok(Some(path)),
                Ok(_) => {
                    return Err(Error::input_file(
                        &path,
                        "",
                        format!("an SRTM tile ({name}) as a regular file (this is a folder, FIFO or device)"),
                    ));
                }
                Err(_) => {}
            }
        }
        Ok(None)
    }

    /// The terrain height at a point, m; `None` without a tile or in a void.
    pub fn height_m(&mut self, lat_deg: f64, lon_deg: f64) -> Result<Option<f64>> {
        if !(lat_deg.is_finite() && lon_deg.is_finite()) {
            return Ok(None);
        }
        let (lat0, lon0) = (lat_deg.floor(), lon_deg.floor());
        let Some(tile) = self.tile(lat0 as i32, lon0 as i32)? else { return Ok(None) };
        let last = (tile.n - 1) as f64;
        // Row 0 is the tile's north edge.
        let row = ((lat0 + 1.0 - lat_deg) * last).clamp(0.0, last);
        let col = ((lon_deg - lon0) * last).clamp(0.0, last);
        let (r0, c0) = (row.floor() as usize, col.floor() as usize);
        let (r1, c1) = ((r0 + 1).min(tile.n - 1), (c0 + 1).min(tile.n - 1));
        let (fr, fc) = (row - r0 as f64, col - c0 as f64);
        let (mut sum, mut weight) = (0.0, 0.0);
        for (r, c, w) in
            [(r0, c0, (1.0 - fr) * (1.0 - fc)), (r0, c1, (1.0 - fr) * fc), (r1, c0, fr * (1.0 - fc)), (r1, c1, fr * fc)]
        {
            let h = tile.samples[r * tile.n + c];
            if h != VOID && w > 0.0 {
                sum += w * h as f64;
                weight += w;
            }
        }
        Ok((weight > 1e-12).then(|| sum / weight))
    }
}

/// Whether a sample is inside [`crate::limits::ELEVATION_M`].
fn in_elevation_bound(h: i16) -> bool {
    let h = h as f64;
    h >= crate::limits::ELEVATION_M.min && h <= crate::limits::ELEVATION_M.max
}

/// Reads one tile, checking that its size is a square of 16-bit samples.
fn read_tile(path: &Path) -> Result<Tile> {
    let bytes = crate::input_file::read_input_file(path)?;
    let samples = bytes.len() / 2;
    let n = (samples as f64).sqrt().round() as usize;
    if bytes.len() % 2 != 0 || n < 2 || n * n != samples {
        return Err(Error::input_file(
            path,
            "",
            format!(
                "an SRTM tile of n x n 16-bit heights (1201 x 1201 or 3601 x 3601); this file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let samples: Vec<i16> = bytes.chunks_exact(2).map(|b| i16::from_be_bytes([b[0], b[1]])).collect();
    if let Some(k) = samples.iter().position(|&h| h != VOID && !in_elevation_bound(h)) {
        crate::limits::ELEVATION_M.check(
            samples[k] as f64,
            &path.display().to_string(),
            format!("row {}, column {}", k / n + 1, k % n + 1),
        )?;
    }
    Ok(Tile { n, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 x 3 tile: heights 0/100/200 from west to east on every row, a void in the middle.
    fn write_tile(dir: &Path, name: &str, heights: [i16; 9]) {
        let bytes: Vec<u8> = heights.iter().flat_map(|h| h.to_be_bytes()).collect();
        std::fs::write(dir.join(name), bytes).unwrap();
    }

    #[test]
    fn heights_are_interpolated_inside_a_tile_and_voids_left_out() {
        let dir = tempfile::tempdir().unwrap();
        write_tile(dir.path(), "N35E136.hgt", [0, 100, 200, 0, VOID, 200, 0, 100, 200]);
        write_tile(dir.path(), "S01W037.hgt", [50; 9]);
        let mut dem = Dem::open(dir.path()).unwrap();
        // West edge, east edge, a quarter of the way east on the north row (just inside the
        // tile: 36.0 N itself is the next tile's south edge).
        let north = 36.0 - 1e-12;
        assert_eq!(dem.height_m(north, 136.0).unwrap().map(|h| h.round()), Some(0.0));
        assert_eq!(dem.height_m(north, 137.0 - 1e-12).unwrap().map(|h| h.round()), Some(200.0));
        assert!((dem.height_m(north, 136.25).unwrap().unwrap() - 50.0).abs() < 1e-6);
        // Next to the void: only the valid neighbours count.
        let h = dem.height_m(35.5 + 1e-9, 136.5 - 1e-9).unwrap().unwrap();
        assert!((0.0..=200.0).contains(&h), "{h}");
        // The southern and western hemispheres' names.
        assert_eq!(tile_name(-1, -37), "S01W037.hgt");
        assert_eq!(dem.height_m(-0.5, -36.5).unwrap(), Some(50.0));
        // No tile: nothing.
        assert_eq!(dem.height_m(10.0, 10.0).unwrap(), None);
        // Not a tile: refused naming the file; not a folder: refused naming the flag.
        std::fs::write(dir.path().join("N20E020.hgt"), [0u8; 7]).unwrap();
        let err = dem.height_m(20.5, 20.5).unwrap_err().to_string();
        assert!(err.contains("N20E020.hgt") && err.contains("SRTM tile"), "{err}");
        let err = Dem::open(&dir.path().join("nope")).err().unwrap().to_string();
        assert!(err.contains("--dem"), "{err}");
        // A sample beyond the elevation bound refuses the tile naming the bound and the sample.
        write_tile(dir.path(), "N15E015.hgt", [0, 0, 0, 0, 32767, 0, 0, 0, 0]);
        let err = dem.height_m(15.5, 15.5).unwrap_err().to_string();
        assert!(err.contains("ELEVATION_M") && err.contains("row 2, column 2") && err.contains("N15E015.hgt"), "{err}");
        // A lower-case name is read; a folder under a tile's name is refused naming it.
        write_tile(dir.path(), "n11e011.hgt", [70; 9]);
        assert_eq!(dem.height_m(11.5, 11.5).unwrap(), Some(70.0));
        std::fs::create_dir(dir.path().join("N12E012.hgt")).unwrap();
        let err = dem.height_m(12.5, 12.5).unwrap_err().to_string();
        assert!(err.contains("N12E012.hgt") && err.contains("regular file"), "{err}");
    }
}
