//! Speed and height from noisy GPS fixes (issue 21), the way navigation filters do it: a
//! constant-acceleration Kalman filter on local metric coordinates with a backward
//! Rauch-Tung-Striebel pass, not differences of raw positions.
//!
//! - Coordinates: each fix is placed on a local east/north chart by adding the geodesic-scale
//!   displacement from the previous fix (metres east = Δlon · R · cos(mid-latitude), north =
//!   Δlat · R), so a long drive never leaves the chart's accurate neighbourhood.
//! - Motion model, per axis: position, velocity, acceleration driven by white jerk of spectral
//!   density [`FilterOptions::jerk_psd`] (the Singer/"nearly constant acceleration" model of
//!   navigation filters). Nodes are the fixes' times plus predict-only nodes every
//!   [`FilterOptions::step_s`] inside gaps (dropouts, sparse logging), so the output never
//!   steps more than `step_s`.
//! - Outliers: a fix whose innovation lies more than [`FilterOptions::gate_sigma`] standard
//!   deviations from the prediction needs an acceleration the model finds impossible and is
//!   rejected (multipath jumps, a single fix kilometres off). The prediction's spread grows
//!   while fixes are rejected, so a lasting real change is accepted again after a few seconds.
//! - Speed: the smoothed velocity's magnitude; a device's own speed (GPX `<speed>`) is used
//!   instead when most fixes carry one (Doppler speed is better than position differences),
//!   after the same gate on its own one-dimensional filter. Below
//!   [`FilterOptions::standstill_mps`] the car stands (GPS wander at a red light is no speed).
//! - Heights ([`smooth_heights`]): GPS altitude is the noisiest coordinate. Spikes are removed
//!   by the Hampel filter of the route stage, the fixes are averaged per cell of a uniform
//!   distance grid (a standstill's many fixes count as one place), smoothed over a distance
//!   window, and the grade is limited to [`HeightOptions::max_grade`] (steeper is noise on a
//!   road); the profile is re-integrated from the limited grade so heights and grades agree.
//!
//! Everything here is a deterministic function of the fixes; nothing is read or printed.

use crate::cycle::GradeProfile;
use crate::units::EARTH_RADIUS_M;

/// One fix of a recording: time, position and what the device measured besides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Time since the drive's first fix, s (strictly increasing).
    pub t_s: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// GPS altitude, m (NaN when the fix has none).
    pub ele_m: f64,
    /// The device's own speed, m/s (NaN when the fix has none).
    pub speed_mps: f64,
}

/// Filter parameters (stated defaults, see ARCHITECTURE.md's table of readings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// Standard deviation of a fix's horizontal error per axis, m (phones: 3-5 m; larger
    /// than the white part because the error is correlated over tens of seconds). The defaults
    /// were chosen by the parameter scan `examples/noisy_scan.rs`: jerk 0.1-1 x
    /// sigma 3-6 m on eight recordings of WLTC 3b at 1, 3, 5 and 10 s logging; 0.5 and 6 m
    /// kept every energy within 1.9 %, fuel within 3.0 %, distance within 0.9 %.
    pub position_sigma_m: f64,
    /// Spectral density of the white jerk per axis, m²/s⁵ (how quickly a car's acceleration
    /// can change).
    pub jerk_psd: f64,
    /// A fix further than this many standard deviations from the prediction is rejected.
    pub gate_sigma: f64,
    /// Largest step between output nodes inside a gap, s.
    pub step_s: f64,
    /// Smoothed speeds below this are standstill, m/s.
    pub standstill_mps: f64,
    /// Standard deviation of a device's own speed, m/s.
    pub device_speed_sigma_mps: f64,
    /// Share of fixes that must carry a device speed for it to be used.
    pub device_speed_share: f64,
    /// Take the smoothed velocity variance off the speed's magnitude (its upward bias). Off by
    /// default: between sparse fixes the variance is the interpolation's uncertainty, not
    /// noise, and taking it off lost 2.5 % of the distance at 10 s logging (the scan in
    /// `examples/noisy_scan.rs`).
    pub speed_bias_correction: bool,
    /// Largest acceleration and deceleration of the output speed, m/s² (a passenger car's
    /// full-throttle average is 3-4 m/s²; what needs more is filter noise, not the drive).
    pub max_accel_mps2: f64,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            position_sigma_m: 6.0,
            jerk_psd: 0.5,
            gate_sigma: 4.0,
            step_s: 1.0,
            standstill_mps: 0.3,
            device_speed_sigma_mps: 0.5,
            device_speed_share: 0.8,
            speed_bias_correction: false,
            max_accel_mps2: 4.0,
        }
    }
}

/// Where the output speed came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedSource {
    /// The Kalman/RTS-smoothed velocity of the positions.
    Positions,
    /// The device's own speed (GPX `<speed>`), filtered.
    Device,
}

/// The smoothed drive at its nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Smoothed {
    /// Node times, s since the first fix (strictly increasing).
    pub time_s: Vec<f64>,
    pub speed_mps: Vec<f64>,
    /// Smoothed position per node, degrees.
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    /// GPS altitude per node (NaN at predict-only nodes and fixes without one), m.
    pub ele_m: Vec<f64>,
    /// Fixes rejected by the gate.
    pub rejected: usize,
    /// Output nodes whose acceleration was limited to [`FilterOptions::max_accel_mps2`].
    pub limited: usize,
    pub speed_source: SpeedSource,
}

/// Symmetric 3x3 matrix stored as (00, 01, 02, 11, 12, 22).
type Sym = [f64; 6];

fn sym_get(p: &Sym, i: usize, j: usize) -> f64 {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    match (i, j) {
        (0, 0) => p[0],
        (0, 1) => p[1],
        (0, 2) => p[2],
        (1, 1) => p[3],
        (1, 2) => p[4],
        _ => p[5],
    }
}

fn sym_from(m: &[[f64; 3]; 3]) -> Sym {
    [m[0][0], 0.5 * (m[0][1] + m[1][0]), 0.5 * (m[0][2] + m[2][0]), m[1][1], 0.5 * (m[1][2] + m[2][1]), m[2][2]]
}

fn full(p: &Sym) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = sym_get(p, i, j);
        }
    }
    m
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[j][i];
        }
    }
    m
}

/// Inverse of a symmetric positive definite 3x3 matrix (cofactors); `None` if singular.
fn inverse(p: &Sym) -> Option<[[f64; 3]; 3]> {
    let a = full(p);
    let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    let det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    if !(det.is_finite() && det.abs() > 1e-300) {
        return None;
    }
    let inv = [
        [c00, a[0][2] * a[2][1] - a[0][1] * a[2][2], a[0][1] * a[1][2] - a[0][2] * a[1][1]],
        [c01, a[0][0] * a[2][2] - a[0][2] * a[2][0], a[0][2] * a[1][0] - a[0][0] * a[1][2]],
        [c02, a[0][1] * a[2][0] - a[0][0] * a[2][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]],
    ];
    Some(inv.map(|row| row.map(|v| v / det)))
}

fn transition(dt: f64) -> [[f64; 3]; 3] {
    [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
}

/// Process noise of white jerk with spectral density `q` over `dt`.
fn process_noise(dt: f64, q: f64) -> Sym {
    let (d2, d3) = (dt * dt, dt * dt * dt);
    let (d4, d5) = (d3 * dt, d3 * d2);
    [q * d5 / 20.0, q * d4 / 8.0, q * d3 / 6.0, q * d3 / 3.0, q * d2 / 2.0, q * dt]
}

fn predict_state(x: &[f64; 3], dt: f64) -> [f64; 3] {
    [x[0] + dt * x[1] + 0.5 * dt * dt * x[2], x[1] + dt * x[2], x[2]]
}

fn predict_cov(p: &Sym, dt: f64, q: f64) -> Sym {
    let f = transition(dt);
    let m = mul(&mul(&f, &full(p)), &transpose(&f));
    let qn = process_noise(dt, q);
    let s = sym_from(&m);
    std::array::from_fn(|k| s[k] + qn[k])
}

/// Scalar measurement of state component `h` (0 = position, 1 = velocity) with variance `r`.
fn update(x: &mut [f64; 3], p: &mut Sym, h: usize, z: f64, r: f64) {
    let s = sym_get(p, h, h) + r;
    let k: [f64; 3] = std::array::from_fn(|i| sym_get(p, i, h) / s);
    let innovation = z - x[h];
    for i in 0..3 {
        x[i] += k[i] * innovation;
    }
    let old = *p;
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = sym_get(&old, i, j) - k[i] * sym_get(&old, h, j);
        }
    }
    *p = sym_from(&m);
}

/// Forward filter and RTS pass of one or more axes sharing times, measurement variances and
/// gating (so they share one covariance). `z[axis][node]` is NaN where a node has no
/// measurement. Returns the smoothed states per axis and node and the rejected count.
fn smooth_axes(
    t: &[f64],
    z: &[Vec<f64>],
    h: usize,
    r: f64,
    q: f64,
    gate: f64,
    init: Sym,
) -> (Vec<Vec<[f64; 3]>>, Vec<f64>, usize) {
    let n = t.len();
    let axes = z.len();
    let mut x_f = vec![vec![[0.0; 3]; n]; axes];
    let mut x_p = vec![vec![[0.0; 3]; n]; axes];
    let mut p_f: Vec<Sym> = vec![[0.0; 6]; n];
    let mut p_p: Vec<Sym> = vec![[0.0; 6]; n];
    let mut rejected = 0usize;
    let measured_at = |k: usize| (0..axes).all(|a| z[a][k].is_finite());
    let first = (0..n).find(|&k| measured_at(k)).unwrap_or(0);
    let second = (first + 1..n).find(|&k| measured_at(k));
    let mut x: Vec<[f64; 3]> = (0..axes)
        .map(|a| {
            let mut s = [0.0; 3];
            s[h] = if z[a][first].is_finite() { z[a][first] } else { 0.0 };
            // Positions: the first velocity from the first two fixes (no start-up transient).
            if h == 0
                && let Some(j) = second
                && t[j] > t[first]
            {
                s[1] = (z[a][j] - z[a][first]) / (t[j] - t[first]);
            }
            s
        })
        .collect();
    let mut p = init;
    for k in 0..n {
        if k > 0 {
            let dt = t[k] - t[k - 1];
            for state in x.iter_mut() {
                *state = predict_state(state, dt);
            }
            p = predict_cov(&p, dt, q);
        }
        for a in 0..axes {
            x_p[a][k] = x[a];
        }
        p_p[k] = p;
        let measured = (0..axes).all(|a| z[a][k].is_finite());
        if measured {
            let s = sym_get(&p, h, h) + r;
            let d2: f64 = (0..axes).map(|a| (z[a][k] - x[a][h]).powi(2)).sum::<f64>() / s;
            if k == first || d2 <= gate * gate * axes as f64 {
                let mut shared = p;
                for (a, state) in x.iter_mut().enumerate() {
                    let mut pa = p;
                    update(state, &mut pa, h, z[a][k], r);
                    shared = pa;
                }
                p = shared;
            } else {
                rejected += 1;
            }
        }
        for a in 0..axes {
            x_f[a][k] = x[a];
        }
        p_f[k] = p;
    }
    let (x_s, var_v) = rts_pass(t, &x_f, &x_p, &p_f, &p_p, init);
    (x_s, var_v, rejected)
}

/// Filtered states and covariances of a forward pass (per axis and node) and its predictions.
type States = Vec<Vec<[f64; 3]>>;

/// The backward Rauch-Tung-Striebel pass over a forward pass's filtered (`x_f`, `p_f`) and
/// predicted (`x_p`, `p_p`) states: the smoothed states and the smoothed velocity variance.
fn rts_pass(t: &[f64], x_f: &States, x_p: &States, p_f: &[Sym], p_p: &[Sym], init: Sym) -> (States, Vec<f64>) {
    let n = t.len();
    let axes = x_f.len();
    let mut x_s = x_f.clone();
    let mut var_v = vec![0.0; n];
    let mut p_s = p_f.last().copied().unwrap_or(init);
    if n > 0 {
        var_v[n - 1] = sym_get(&p_s, 1, 1);
    }
    for k in (0..n.saturating_sub(1)).rev() {
        let dt = t[k + 1] - t[k];
        let Some(p_inv) = inverse(&p_p[k + 1]) else {
            p_s = p_f[k];
            var_v[k] = sym_get(&p_s, 1, 1);
            continue;
        };
        let c = mul(&mul(&full(&p_f[k]), &transpose(&transition(dt))), &p_inv);
        let diff = full(&p_s);
        let pred = full(&p_p[k + 1]);
        let mut d = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = diff[i][j] - pred[i][j];
            }
        }
        let cdc = mul(&mul(&c, &d), &transpose(&c));
        let pf = full(&p_f[k]);
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = pf[i][j] + cdc[i][j];
            }
        }
        p_s = sym_from(&m);
        var_v[k] = sym_get(&p_s, 1, 1).max(0.0);
        for a in 0..axes {
            let next = x_s[a][k + 1];
            let pred = x_p[a][k + 1];
            let diff = [next[0] - pred[0], next[1] - pred[1], next[2] - pred[2]];
            let mut s = x_f[a][k];
            for i in 0..3 {
                s[i] += (0..3).map(|j| c[i][j] * diff[j]).sum::<f64>();
            }
            x_s[a][k] = s;
        }
    }
    (x_s, var_v)
}

/// Smooths a recording's fixes (see the module doc). `fixes` must have strictly increasing
/// times and at least two entries.
pub fn smooth(fixes: &[Fix], options: &FilterOptions) -> Smoothed {
    // Nodes: the fixes plus predict-only nodes inside gaps longer than the step.
    let mut time_s = Vec::with_capacity(fixes.len());
    let mut fix_at: Vec<Option<usize>> = Vec::with_capacity(fixes.len());
    for (k, fix) in fixes.iter().enumerate() {
        if k > 0 {
            let (t0, gap) = (fixes[k - 1].t_s, fix.t_s - fixes[k - 1].t_s);
            let inserted = (gap / options.step_s).ceil() as usize;
            for j in 1..inserted {
                time_s.push(t0 + gap * j as f64 / inserted as f64);
                fix_at.push(None);
            }
        }
        time_s.push(fix.t_s);
        fix_at.push(Some(k));
    }
    let n = time_s.len();
    // Local chart: accumulated displacements.
    let (mut east, mut north) = (vec![f64::NAN; n], vec![f64::NAN; n]);
    let (mut ex, mut ny) = (0.0, 0.0);
    let mut previous: Option<&Fix> = None;
    for (node, at) in fix_at.iter().enumerate() {
        let Some(k) = at else { continue };
        let fix = &fixes[*k];
        if let Some(prev) = previous {
            let mid = 0.5 * (prev.lat_deg + fix.lat_deg);
            ex += (fix.lon_deg - prev.lon_deg).to_radians() * EARTH_RADIUS_M * mid.to_radians().cos();
            ny += (fix.lat_deg - prev.lat_deg).to_radians() * EARTH_RADIUS_M;
        }
        east[node] = ex;
        north[node] = ny;
        previous = Some(fix);
    }
    let r = options.position_sigma_m.powi(2);
    let init: Sym = [r, 0.0, 0.0, 30.0f64.powi(2), 0.0, 3.0f64.powi(2)];
    let (states, var_v, rejected) =
        smooth_axes(&time_s, &[east, north], 0, r, options.jerk_psd, options.gate_sigma, init);
    // Back to degrees: the smoothed chart positions relative to the first fix.
    let (lat0, lon0) = (fixes[0].lat_deg, fixes[0].lon_deg);
    let lat_deg: Vec<f64> =
        states[1].iter().map(|s| lat0 + (s[0] / EARTH_RADIUS_M).to_degrees()).collect();
    let lon_deg: Vec<f64> = states[0]
        .iter()
        .zip(&lat_deg)
        .map(|(s, lat)| lon0 + (s[0] / (EARTH_RADIUS_M * lat.to_radians().cos().max(1e-6))).to_degrees())
        .collect();
    let with_speed = fixes.iter().filter(|f| f.speed_mps.is_finite() && f.speed_mps >= 0.0).count();
    let device = with_speed as f64 >= options.device_speed_share * fixes.len() as f64 && with_speed >= 2;
    let (mut speed_mps, speed_source, device_rejected) = if device {
        let z: Vec<f64> = fix_at
            .iter()
            .map(|at| at.map(|k| fixes[k].speed_mps).filter(|v| v.is_finite() && *v >= 0.0).unwrap_or(f64::NAN))
            .collect();
        let r = options.device_speed_sigma_mps.powi(2);
        let init: Sym = [r, 0.0, 0.0, 3.0f64.powi(2), 0.0, 1.0];
        let (v, _, bad) = smooth_axes(&time_s, &[z], 0, r, options.jerk_psd, options.gate_sigma, init);
        (v[0].iter().map(|s| s[0].max(0.0)).collect::<Vec<f64>>(), SpeedSource::Device, bad)
    } else {
        // The magnitude of a noisy velocity is biased upwards by its variance (two axes):
        // E|v + e|² = |v|² + 2 var. The smoothed variance is taken off.
        let bias = options.speed_bias_correction;
        let speed = states[0]
            .iter()
            .zip(&states[1])
            .zip(&var_v)
            .map(|((x, y), var)| {
                let sq = x[1] * x[1] + y[1] * y[1];
                if bias { (sq - 2.0 * var).max(0.0).sqrt() } else { sq.sqrt() }
            })
            .collect();
        (speed, SpeedSource::Positions, 0)
    };
    for v in speed_mps.iter_mut() {
        if *v < options.standstill_mps {
            *v = 0.0;
        }
    }
    standstill_gaps(fixes, &fix_at, &mut speed_mps, options);
    let limited = limit_acceleration(&time_s, &mut speed_mps, options.max_accel_mps2);
    let ele_m = fix_at.iter().map(|at| at.map(|k| fixes[k].ele_m).unwrap_or(f64::NAN)).collect();
    Smoothed {
        time_s,
        speed_mps,
        lat_deg,
        lon_deg,
        ele_m,
        rejected: rejected + device_rejected,
        limited,
        speed_source,
    }
}

/// A gap between two fixes at (nearly) the same place is standstill (a logger that pauses
/// while the car waits at a light): no speed at the nodes inside it, whatever the motion
/// model's interpolation makes of the velocities at its edges. "The same place": closer than
/// the fix error [`FilterOptions::position_sigma_m`], or covered below
/// [`FilterOptions::standstill_mps`].
fn standstill_gaps(fixes: &[Fix], fix_at: &[Option<usize>], speed_mps: &mut [f64], options: &FilterOptions) {
    let mut previous: Option<usize> = None;
    for (node, at) in fix_at.iter().enumerate() {
        let Some(k) = at else { continue };
        if let Some(p) = previous
            && node > p + 1
            && *k > 0
        {
            let (a, b) = (&fixes[k - 1], &fixes[*k]);
            let mid = (0.5 * (a.lat_deg + b.lat_deg)).to_radians().cos();
            let de = (b.lon_deg - a.lon_deg).to_radians() * EARTH_RADIUS_M * mid;
            let dn = (b.lat_deg - a.lat_deg).to_radians() * EARTH_RADIUS_M;
            let moved = (de * de + dn * dn).sqrt();
            if moved < options.position_sigma_m.max(options.standstill_mps * (b.t_s - a.t_s)) {
                speed_mps[p + 1..node].iter_mut().for_each(|v| *v = 0.0);
            }
        }
        previous = Some(node);
    }
}

/// Limits |dv/dt| to `max_mps2` by a forward pass (acceleration) and a backward pass
/// (deceleration); returns the number of nodes changed.
fn limit_acceleration(time_s: &[f64], speed_mps: &mut [f64], max_mps2: f64) -> usize {
    let mut changed = 0usize;
    for k in 1..speed_mps.len() {
        let cap = speed_mps[k - 1] + max_mps2 * (time_s[k] - time_s[k - 1]);
        if speed_mps[k] > cap + 1e-12 {
            speed_mps[k] = cap;
            changed += 1;
        }
    }
    for k in (0..speed_mps.len().saturating_sub(1)).rev() {
        let cap = speed_mps[k + 1] + max_mps2 * (time_s[k + 1] - time_s[k]);
        if speed_mps[k] > cap + 1e-12 {
            speed_mps[k] = cap;
            changed += 1;
        }
    }
    changed
}

/// Parameters of the height estimate from GPS altitude (stated defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightOptions {
    /// Uniform distance grid, m.
    pub grid_step_m: f64,
    /// Centred moving-average window over distance, m (GPS altitude errors last tens of
    /// seconds, hundreds of metres at road speed: longer than a route's 200 m). Chosen with
    /// [`HeightOptions::grade_baseline_m`] by the scan `examples/noisy_scan.rs` over
    /// eight recordings (5 m vertical noise correlated over 20 s): 300 m / 400 m kept energy
    /// within 2.0 %, X5 fuel within 2.5 % and the grade 1 point above the road's; 400 / 400
    /// biased fuel low (-2.9 %: hills flattened), 200 / 400 let the grade 1.4 points over,
    /// a 50 m baseline let noise reach the 15 % bound.
    pub smoothing_window_m: f64,
    /// The steepest grade a road has here, sin(alpha) (steeper is altitude noise).
    pub max_grade: f64,
    /// Baseline of the grade (height difference of the smoothed heights over this distance,
    /// centred), m.
    pub grade_baseline_m: f64,
}

impl Default for HeightOptions {
    fn default() -> Self {
        HeightOptions { grid_step_m: 5.0, smoothing_window_m: 300.0, max_grade: 0.15, grade_baseline_m: 400.0 }
    }
}

/// A height profile over travelled distance and what was done to get it.
#[derive(Debug, Clone, PartialEq)]
pub struct Heights {
    /// Height per grid node, m.
    pub elevation_m: Vec<f64>,
    pub grade: GradeProfile,
    pub spikes: usize,
    /// Grid nodes whose grade was limited to `max_grade`.
    pub limited: usize,
}

/// Heights over travelled distance from noisy altitudes (module doc): spikes out (the route
/// stage's Hampel filter), averaged per grid cell, gaps interpolated, smoothed over
/// `smoothing_window_m`, grade over the same baseline limited to `max_grade`, heights
/// re-integrated from it. `None` when no altitude is known.
pub fn smooth_heights(distance_m: &[f64], ele_m: &[f64], options: &HeightOptions) -> Option<Heights> {
    let n = distance_m.len().min(ele_m.len());
    let route_options = super::RouteOptions::default();
    let spikes = super::spike_flags(&distance_m[..n], &ele_m[..n], &route_options);
    let n_spikes = spikes.iter().filter(|&&s| s).count();
    let length = distance_m.get(n.wrapping_sub(1)).copied().unwrap_or(0.0);
    let step = options.grid_step_m;
    let cells = ((length / step).ceil() as usize).max(1) + 1;
    let (mut sum, mut count) = (vec![0.0; cells], vec![0usize; cells]);
    for k in 0..n {
        if spikes[k] || !ele_m[k].is_finite() {
            continue;
        }
        let cell = ((distance_m[k] / step).round() as usize).min(cells - 1);
        sum[cell] += ele_m[k];
        count[cell] += 1;
    }
    let known: Vec<usize> = (0..cells).filter(|&c| count[c] > 0).collect();
    if known.is_empty() {
        return None;
    }
    let mut raw = vec![0.0; cells];
    let mut next = 0usize;
    for (c, value) in raw.iter_mut().enumerate() {
        while next + 1 < known.len() && known[next + 1] <= c {
            next += 1;
        }
        let a = known[next];
        let mean = |i: usize| sum[i] / count[i] as f64;
        *value = if c <= a || next + 1 >= known.len() {
            mean(a)
        } else {
            let b = known[next + 1];
            mean(a) + (mean(b) - mean(a)) * (c - a) as f64 / (b - a) as f64
        };
    }
    let smooth = super::moving_average(&raw, step, options.smoothing_window_m);
    let half = ((options.grade_baseline_m / step / 2.0).round() as usize).max(1);
    let mut limited = 0usize;
    let mut tan: Vec<f64> = Vec::with_capacity(cells);
    let max_tan = options.max_grade / (1.0 - options.max_grade * options.max_grade).max(1e-9).sqrt();
    for i in 0..cells {
        let (a, b) = (i.saturating_sub(half), (i + half).min(cells - 1));
        let dx = (b - a) as f64 * step;
        let mut t = if dx > 0.0 { (smooth[b] - smooth[a]) / dx } else { 0.0 };
        if t.abs() > max_tan {
            t = t.signum() * max_tan;
            limited += 1;
        }
        tan.push(t);
    }
    // Heights re-integrated from the (limited) slope, anchored at the smoothed mean level.
    let mut elevation_m = Vec::with_capacity(cells);
    let mut h = 0.0;
    for i in 0..cells {
        if i > 0 {
            h += 0.5 * (tan[i] + tan[i - 1]) * step;
        }
        elevation_m.push(h);
    }
    let offset = smooth.iter().sum::<f64>() / cells as f64 - elevation_m.iter().sum::<f64>() / cells as f64;
    elevation_m.iter_mut().for_each(|e| *e += offset);
    let mut grid: Vec<f64> = (0..cells).map(|i| (i as f64 * step).min(length)).collect();
    let mut grade: Vec<f64> = tan.iter().map(|t| t / (1.0 + t * t).sqrt()).collect();
    if cells >= 2 && grid[cells - 1] <= grid[cells - 2] {
        grid.pop();
        grade.pop();
        elevation_m.pop();
    }
    if grid.len() < 2 {
        return None;
    }
    Some(Heights { elevation_m, grade: GradeProfile { distance_m: grid, grade }, spikes: n_spikes, limited })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixes_along_north(speed: impl Fn(f64) -> f64, seconds: usize) -> Vec<Fix> {
        let mut s = 0.0;
        (0..=seconds)
            .map(|k| {
                if k > 0 {
                    s += 0.5 * (speed(k as f64 - 1.0) + speed(k as f64));
                }
                Fix {
                    t_s: k as f64,
                    lat_deg: 48.0 + (s / EARTH_RADIUS_M).to_degrees(),
                    lon_deg: 16.0,
                    ele_m: f64::NAN,
                    speed_mps: f64::NAN,
                }
            })
            .collect()
    }

    #[test]
    fn constant_speed_is_kept_and_a_far_fix_is_rejected() {
        let mut fixes = fixes_along_north(|_| 15.0, 200);
        fixes[100].lat_deg += 0.1; // 11 km off
        let out = smooth(&fixes, &FilterOptions::default());
        assert_eq!(out.rejected, 1);
        for &v in &out.speed_mps[20..180] {
            assert!((v - 15.0).abs() < 0.05, "{v}");
        }
    }

    #[test]
    fn gaps_get_nodes_and_speed_is_continuous() {
        let fixes: Vec<Fix> = fixes_along_north(|_| 20.0, 300).into_iter().step_by(10).collect();
        let out = smooth(&fixes, &FilterOptions::default());
        assert_eq!(out.time_s.len(), 301);
        let worst = out.speed_mps[10..290].iter().map(|v| (v - 20.0).abs()).fold(0.0, f64::max);
        assert!(worst < 0.1, "{worst}: {:?}", &out.speed_mps[..40]);
    }

    #[test]
    fn device_speed_is_preferred() {
        let mut fixes = fixes_along_north(|_| 10.0, 100);
        fixes.iter_mut().for_each(|f| f.speed_mps = 12.0);
        let out = smooth(&fixes, &FilterOptions::default());
        assert_eq!(out.speed_source, SpeedSource::Device);
        assert!(out.speed_mps[10..90].iter().all(|v| (v - 12.0).abs() < 0.01));
    }

    #[test]
    fn heights_are_limited_to_road_grades() {
        let x: Vec<f64> = (0..=1000).map(|k| k as f64 * 10.0).collect();
        // A 30 % "ramp" of noise between flat stretches.
        let e: Vec<f64> = x.iter().map(|&x| if (5000.0..5100.0).contains(&x) { (x - 5000.0) * 0.3 } else if x >= 5100.0 { 30.0 } else { 0.0 }).collect();
        let h = smooth_heights(&x, &e, &HeightOptions::default()).unwrap();
        assert!(h.grade.grade.iter().all(|g| g.abs() <= 0.15 + 1e-12));
        assert!(h.limited == 0 || h.grade.grade.iter().any(|g| g.abs() > 0.14));
    }
}
