//! The route geometry a report draws (map and height profile), and its thinning to a bounded
//! number of points: owned by the route layer, so the drive layer fills it and the report only
//! draws it.

use crate::units::EARTH_RADIUS_M;

/// Route facts shown under the key data (thesis Table 9's height rows).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteFacts {
    pub length_m: f64,
    pub max_height_difference_m: f64,
    pub start_finish_height_m: f64,
    pub ascent_m: f64,
    pub descent_m: f64,
}

/// The route geometry a report draws, filled from the route stage's `Route` (or from a
/// measured drive with coordinates): the track points in order, and the height profile over
/// distance (on any grid, e.g. the route stage's uniform cleaning grid).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RouteView {
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    /// Index into `class_names` for each track point (the class of the stretch from there on).
    pub street_class: Vec<usize>,
    pub class_names: Vec<String>,
    /// Distance of the height-profile samples from the start, m.
    pub profile_distance_m: Vec<f64>,
    /// Cleaned elevation at each profile sample, m.
    pub elevation_m: Vec<f64>,
    /// sin(α) at each profile sample.
    pub grade: Vec<f64>,
    /// Route length (geodesic), m.
    pub length_m: f64,
    /// The facts of the full-resolution profile, kept by [`RouteView::thinned`] (ascent and
    /// descent depend on the resolution); `None`: computed from the profile as it is.
    pub profile_facts: Option<RouteFacts>,
}

/// Most track points and most profile samples a report's view keeps (the map and the profile
/// charts are 900 px wide): a days-long drive or a 2-million-point track is drawn from this.
pub const VIEW_POINTS: usize = 20_000;

impl RouteView {
    /// Length, height differences, ascent and descent (thesis Table 9's height rows), from the
    /// cleaned profile at full resolution.
    pub fn facts(&self) -> RouteFacts {
        self.profile_facts.unwrap_or_else(|| self.profile_facts_now())
    }

    /// The view reduced to about `max_points` track points and profile samples, for drawing:
    /// the facts are taken first at full resolution; the profile keeps, from each bucket of
    /// consecutive samples, its ends and the minimum and maximum of height and grade (every
    /// peak survives); the track is simplified by Ramer-Douglas-Peucker (`geo`) to about
    /// half the points and keeps both points of every change of street class. Short views are returned as they are.
    pub fn thinned(mut self, max_points: usize) -> RouteView {
        self.profile_facts = Some(self.facts());
        let m = self.profile_distance_m.len().min(self.elevation_m.len()).min(self.grade.len());
        if m > max_points {
            let keep = envelope_indices(&[&self.elevation_m, &self.grade], m, (max_points / 6).max(1));
            for column in [&mut self.profile_distance_m, &mut self.elevation_m, &mut self.grade] {
                *column = keep.iter().map(|&k| column[k]).collect();
            }
        }
        let n = self.lat_deg.len().min(self.lon_deg.len()).min(self.street_class.len());
        if n > max_points {
            let keep =
                simplified_track(&self.lat_deg[..n], &self.lon_deg[..n], &self.street_class[..n], max_points / 2);
            self.lat_deg = keep.iter().map(|&k| self.lat_deg[k]).collect();
            self.lon_deg = keep.iter().map(|&k| self.lon_deg[k]).collect();
            self.street_class = keep.iter().map(|&k| self.street_class[k]).collect();
        }
        self
    }

    fn profile_facts_now(&self) -> RouteFacts {
        let (mut ascent, mut descent) = (0.0, 0.0);
        for pair in self.elevation_m.windows(2) {
            let dh = pair[1] - pair[0];
            if dh > 0.0 {
                ascent += dh;
            } else {
                descent -= dh;
            }
        }
        let max = self.elevation_m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = self.elevation_m.iter().copied().fold(f64::INFINITY, f64::min);
        RouteFacts {
            length_m: self.length_m,
            max_height_difference_m: if max >= min { max - min } else { 0.0 },
            start_finish_height_m: match (self.elevation_m.first(), self.elevation_m.last()) {
                (Some(a), Some(b)) => b - a,
                _ => 0.0,
            },
            ascent_m: ascent,
            descent_m: descent,
        }
    }

    /// Whether the view has what the map and the height chart need (two points of each, columns
    /// of equal length).
    pub fn is_drawable(&self) -> bool {
        let n = self.lat_deg.len();
        let m = self.profile_distance_m.len();
        n >= 2
            && self.lon_deg.len() == n
            && self.street_class.len() == n
            && m >= 2
            && self.elevation_m.len() == m
            && self.grade.len() == m
    }
}


/// Local equirectangular projection around (`lat0_deg`, `lon0_deg`): metres east and north.
/// Adequate for drawing a route and for simplifying it (distortion below 0.1 % over 20 km);
/// distances in tables come from the route stage's geodesic lengths, not from this.
pub fn project_m(lat_deg: f64, lon_deg: f64, lat0_deg: f64, lon0_deg: f64) -> (f64, f64) {
    let x = (lon_deg - lon0_deg).to_radians() * lat0_deg.to_radians().cos() * EARTH_RADIUS_M;
    let y = (lat_deg - lat0_deg).to_radians() * EARTH_RADIUS_M;
    (x, y)
}

/// Most points handed to the Ramer-Douglas-Peucker search: longer tracks are first cut to
/// this by an even stride (at 250,000 points a 1,000 km drive keeps a point every 4 m,
/// far below a pixel of the map), so the search costs the same for any recording.
const SIMPLIFY_INPUT_POINTS: usize = 250_000;

/// Indices of the track points to draw: Ramer-Douglas-Peucker (`geo::SimplifyIdx`) with the
/// smallest tolerance, found by bisection, that keeps at most `target` points, plus both
/// points of every change of street class (the map colours by class).
fn simplified_track(lat_deg: &[f64], lon_deg: &[f64], class: &[usize], target: usize) -> Vec<usize> {
    use geo::{Coord, LineString, SimplifyIdx};
    let n = lat_deg.len();
    let stride = n.div_ceil(SIMPLIFY_INPUT_POINTS).max(1);
    let base: Vec<usize> = (0..n).filter(|&k| k % stride == 0 || k == n - 1).collect();
    let (lat0, lon0) = (lat_deg[0], lon_deg[0]);
    let line: LineString<f64> = base
        .iter()
        .map(|&k| {
            let (x, y) = project_m(lat_deg[k], lon_deg[k], lat0, lon0);
            Coord { x, y }
        })
        .collect();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut best = line.simplify_idx(hi);
    while best.len() > target.max(2) && hi < 1e7 {
        lo = hi;
        hi *= 4.0;
        best = line.simplify_idx(hi);
    }
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        let kept = line.simplify_idx(mid);
        if kept.len() <= target.max(2) {
            best = kept;
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo < 0.01 {
            break;
        }
    }
    let mut keep: Vec<usize> = best.into_iter().map(|i| base[i]).collect();
    keep.extend((1..n).filter(|&k| class[k] != class[k - 1]).flat_map(|k| [k - 1, k]));
    keep.sort_unstable();
    keep.dedup();
    keep
}

/// Sample indices that keep, for each of `buckets` stretches of `n` samples, the stretch's
/// first and last sample and each series' minimum and maximum, in order.
pub fn envelope_indices(series: &[&[f64]], n: usize, buckets: usize) -> Vec<usize> {
    let size = n.div_ceil(buckets.max(1)).max(1);
    let mut keep = Vec::with_capacity(buckets * (2 + 2 * series.len()));
    let mut stretch = Vec::with_capacity(2 + 2 * series.len());
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        stretch.clear();
        stretch.extend([start, end - 1]);
        for y in series {
            let (mut lo, mut hi) = (start, start);
            for k in start..end {
                if y[k] < y[lo] {
                    lo = k;
                }
                if y[k] > y[hi] {
                    hi = k;
                }
            }
            stretch.extend([lo, hi]);
        }
        stretch.sort_unstable();
        stretch.dedup();
        keep.extend_from_slice(&stretch);
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thinned_view_keeps_its_facts_peaks_and_class_changes() {
        let n = 300_000;
        let mut view =
            RouteView { class_names: vec!["a".into(), "b".into()], length_m: n as f64, ..RouteView::default() };
        for k in 0..n {
            let x = k as f64;
            view.lat_deg.push(35.0 + x * 1e-6);
            view.lon_deg.push(137.0);
            view.street_class.push(usize::from((k / 1000) % 7 == 3 || k == 200_001));
            view.profile_distance_m.push(x);
            view.elevation_m.push(100.0 + 30.0 * (x / 5000.0).sin() + if k == 77_777 { 12.0 } else { 0.0 });
            view.grade.push(0.03 * (x / 700.0).cos() + if k == 150_001 { 0.2 } else { 0.0 });
        }
        let facts = view.facts();
        let thin = view.clone().thinned(VIEW_POINTS);
        assert_eq!(thin.facts(), facts);
        assert!(thin.is_drawable());
        assert!(thin.profile_distance_m.len() <= VIEW_POINTS + 6, "{}", thin.profile_distance_m.len());
        let max = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
        assert_eq!(max(&thin.elevation_m), max(&view.elevation_m));
        assert_eq!(max(&thin.grade), max(&view.grade));
        assert!(thin.profile_distance_m.windows(2).all(|w| w[0] < w[1]));
        // Every change of street class survives (both sides), so the map colours the same stretches.
        let changes = |v: &RouteView| {
            v.street_class
                .windows(2)
                .zip(v.lat_deg.windows(2))
                .filter(|(c, _)| c[0] != c[1])
                .map(|(_, l)| l[1])
                .collect::<Vec<_>>()
        };
        assert_eq!(changes(&thin), changes(&view));
        assert!(thin.lat_deg.len() < 2 * VIEW_POINTS, "{}", thin.lat_deg.len());
        let small = RouteView { lat_deg: vec![1.0, 2.0], ..RouteView::default() };
        assert_eq!(small.clone().thinned(VIEW_POINTS).lat_deg, small.lat_deg);
    }

    /// The map keeps the track's shape: every corner of a zigzag survives the thinning
    /// (Ramer-Douglas-Peucker keeps the points furthest from the simplified line), although
    /// no corner lies on an even stride.
    #[test]
    fn a_thinned_track_keeps_its_corners() {
        let n = 200_000;
        let corner = |k: usize| k % 10_000 == 7;
        let mut view = RouteView { class_names: vec!["a".into()], ..RouteView::default() };
        let (mut lat, mut lon, mut north) = (35.0, 137.0, true);
        for k in 0..n {
            view.lat_deg.push(lat);
            view.lon_deg.push(lon);
            view.street_class.push(0);
            if corner(k) {
                north = !north;
            }
            lat += if north { 1e-6 } else { 0.0 };
            lon += if north { 0.0 } else { 1e-6 };
        }
        let thin = view.clone().thinned(VIEW_POINTS);
        assert!(thin.lat_deg.len() <= VIEW_POINTS / 2, "{}", thin.lat_deg.len());
        for k in (0..n).filter(|&k| corner(k)) {
            let kept =
                thin.lat_deg.iter().zip(&thin.lon_deg).any(|(&a, &b)| a == view.lat_deg[k] && b == view.lon_deg[k]);
            assert!(kept, "corner at point {k} dropped");
        }
    }
}
