//! Curve radii of a route and the speed a car takes them at (issue 21): planned routes without
//! street classes are driven like the road they follow, slower in bends.
//!
//! The radius at a point is the circumradius of three positions on the route: the point and
//! the positions [`CurveOptions::baseline_m`] before and after it along the route (interpolated
//! on the polyline), in a local metric chart. The baseline is longer than GPS noise can bend
//! (3 m of noise over ±50 m reads as a radius of about 400 m, 127 km/h at the default bound),
//! and shorter than a hairpin. The speed in a bend is `sqrt(a_lat R)` with the lateral
//! acceleration bound [`CurveOptions::lateral_accel_mps2`].

use super::Route;
use crate::units::EARTH_RADIUS_M;

/// Curve speed parameters (stated defaults, ARCHITECTURE.md's readings table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveOptions {
    /// Lateral acceleration drivers take bends at, m/s². 3 m/s² (0.3 g): normal drivers keep
    /// below 3-4 m/s² in bends of city and rural roads (more at low speed, less at high
    /// speed); a planned route's hairpin of 20 m radius is taken at 28 km/h, a 500 m
    /// motorway bend at 139 km/h (no limit below the class speed).
    pub lateral_accel_mps2: f64,
    /// Half the chord the radius is measured over, m.
    pub baseline_m: f64,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions { lateral_accel_mps2: 3.0, baseline_m: 50.0 }
    }
}

/// Position on the route's polyline at distance `s` (east, north in m relative to the first
/// point), found from segment `hint` on (moved forward as `s` grows).
fn position_at(route: &Route, xy: &[(f64, f64)], s: f64, hint: &mut usize) -> (f64, f64) {
    let d = &route.distance_m;
    let n = d.len();
    while *hint + 2 < n && d[*hint + 1] < s {
        *hint += 1;
    }
    let (a, b) = (*hint, (*hint + 1).min(n - 1));
    let span = d[b] - d[a];
    let w = if span > 0.0 { ((s - d[a]) / span).clamp(0.0, 1.0) } else { 0.0 };
    (xy[a].0 + w * (xy[b].0 - xy[a].0), xy[a].1 + w * (xy[b].1 - xy[a].1))
}

/// Circumradius of a triangle, m (infinite for three points on a line).
fn circumradius(p: (f64, f64), q: (f64, f64), r: (f64, f64)) -> f64 {
    let side = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    let twice_area = ((q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0)).abs();
    if twice_area < 1e-9 {
        return f64::INFINITY;
    }
    side(p, q) * side(q, r) * side(r, p) / (2.0 * twice_area)
}

/// The curve speed at each route point, m/s (infinite on straights), as (distance along the
/// route m, speed m/s) per point.
pub fn curve_speeds(route: &Route, options: &CurveOptions) -> Vec<(f64, f64)> {
    let n = route.lat_deg.len().min(route.lon_deg.len()).min(route.distance_m.len());
    if n < 3 {
        return Vec::new();
    }
    let (lat0, lon0) = (route.lat_deg[0], route.lon_deg[0]);
    let cos0 = lat0.to_radians().cos().max(1e-6);
    let xy: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            (
                (route.lon_deg[k] - lon0).to_radians() * EARTH_RADIUS_M * cos0,
                (route.lat_deg[k] - lat0).to_radians() * EARTH_RADIUS_M,
            )
        })
        .collect();
    let length = route.distance_m[n - 1];
    let (mut back, mut ahead) = (0usize, 0usize);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let s = route.distance_m[k];
        if s < options.baseline_m || s + options.baseline_m > length {
            continue;
        }
        let before = position_at(route, &xy, s - options.baseline_m, &mut back);
        let after = position_at(route, &xy, s + options.baseline_m, &mut ahead);
        let radius = circumradius(before, xy[k], after);
        out.push((s, (options.lateral_accel_mps2 * radius).sqrt()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_radius_and_straight_line() {
        let r = 100.0;
        let at = |deg: f64| (r * deg.to_radians().cos(), r * deg.to_radians().sin());
        assert!((circumradius(at(0.0), at(30.0), at(60.0)) - r).abs() < 1e-9);
        assert!(circumradius((0.0, 0.0), (1.0, 0.0), (2.0, 0.0)).is_infinite());
    }
}
