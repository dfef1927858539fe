//! The route geometry a report draws (map and height profile), and its thinning to a bounded
//! number of points: owned by the route layer, so the drive layer fills it and the report only
//! draws it.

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
    /// peak survives); the track keeps every n-th point and both points of every change of
    /// street class. Short views are returned as they are.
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
            let stride = n.div_ceil(max_points / 2).max(1);
            let class = &self.street_class;
            let keep: Vec<usize> = (0..n)
                .filter(|&k| {
                    k % stride == 0
                        || k == n - 1
                        || (k > 0 && class[k] != class[k - 1])
                        || (k + 1 < n && class[k + 1] != class[k])
                })
                .collect();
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
}
