//! Recorded drives from GPX timestamps: the speed a logger actually drove, as profile
//! `recorded` (issue 12).
//!
//! The speed comes from the timestamps and the geodesic distance between points, cleaned for
//! what real loggers do (GPX corpus README): points without a time are skipped, repeated
//! timestamps keep their first point, time going backwards drops the point, a point that
//! would need more than `max_speed_mps` to reach is a jump and dropped (a lasting jump is
//! accepted after `jump_reset_points` points), GPS jitter at standstill is removed by counting
//! distance only once the position has left a `jitter_radius_m` circle around the last
//! counted position, and long pauses stay in the drive as standstill (the drive lasts as long
//! as the recording). The distance over time is then sampled at `step_s` and differentiated;
//! a centred moving average over `smoothing_s` removes the 1 m / 1 s quantisation.
//! Everything cleaned is counted in [`Cleaning`] and said in the report.

use crate::cycle::Cycle;
use crate::error::{Error, Result};
use crate::ingest::{GpxRoute, MeasuredDrive};
use crate::route::{RouteOptions, geodesic_m, measured_cycle};

/// Profile name of the recorded speed.
pub const PROFILE_NAME: &str = "recorded";

/// Share of points that must carry a timestamp for a track to count as recorded ("most").
pub const MIN_TIMED_SHARE: f64 = 0.8;

/// Cleaning parameters (defaults documented in ARCHITECTURE.md's table of readings).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedOptions {
    /// Faster than this between two points is a GPS jump, m/s (250 km/h).
    pub max_speed_mps: f64,
    /// After this many consecutive points beyond a jump, the new position is accepted.
    pub jump_reset_points: usize,
    /// Positions within this radius of the last counted one add no distance (standstill
    /// jitter), m.
    pub jitter_radius_m: f64,
    /// Sampling step of the recorded trace, s.
    pub step_s: f64,
    /// Width of the centred moving average over the speed, s.
    pub smoothing_s: f64,
}

impl Default for RecordedOptions {
    fn default() -> Self {
        RecordedOptions {
            max_speed_mps: 250.0 / 3.6,
            jump_reset_points: 10,
            jitter_radius_m: 5.0,
            step_s: 1.0,
            smoothing_s: 3.0,
        }
    }
}

/// What the cleaning did, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cleaning {
    pub points: usize,
    pub without_time: usize,
    pub repeated_time: usize,
    pub backwards: usize,
    pub jumps: usize,
    /// Distance the jitter filter did not count, m.
    pub jitter_removed_m: f64,
    /// Longest time between two kept points, s.
    pub longest_pause_s: f64,
    /// Time span of the kept points, s.
    pub span_s: f64,
}

impl Cleaning {
    /// One sentence for the report.
    pub fn describe(&self, options: &RecordedOptions) -> String {
        let mut parts = vec![format!("{} points, {:.0} s recorded", self.points, self.span_s)];
        let mut count = |n: usize, what: &str| {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        };
        count(self.without_time, "points without time skipped");
        count(self.repeated_time, "repeated timestamps merged (first point kept)");
        count(self.backwards, "points with time going backwards dropped");
        count(self.jumps, &format!("jumps faster than {:.0} km/h dropped", options.max_speed_mps * 3.6));
        parts.push(format!(
            "standstill jitter within {} m ignored ({:.0} m not counted)",
            options.jitter_radius_m, self.jitter_removed_m
        ));
        parts.push(format!("longest pause {:.0} s kept as standstill", self.longest_pause_s));
        parts.push(format!(
            "speed from geodesic distance over time, sampled every {} s, {} s moving average",
            options.step_s, options.smoothing_s
        ));
        parts.join("; ")
    }
}

/// Whether most points of `gpx` carry a timestamp.
pub fn has_recorded_speed(gpx: &GpxRoute) -> bool {
    let timed = gpx.points.iter().filter(|p| p.unix_time_s.is_some_and(f64::is_finite)).count();
    timed >= 2 && timed as f64 >= MIN_TIMED_SHARE * gpx.points.len() as f64
}

/// The recorded drive of a (timed) GPX drive as a measured-drive cycle with its grade.
pub fn recorded_cycle(gpx: &GpxRoute, options: &RecordedOptions) -> Result<(Cycle, Cleaning)> {
    let (drive, cleaning) = recorded_drive(gpx, options)?;
    let mut cycle = measured_cycle(&drive, &RouteOptions::default())?;
    cycle.name = format!("{} (recorded)", gpx.name);
    cycle.source = format!("{} (recorded speed from the GPX timestamps)", gpx.source);
    Ok((cycle, cleaning))
}

/// A kept point: time since the first kept point, counted distance, position, elevation.
struct Kept {
    t_s: f64,
    s_m: f64,
    lat: f64,
    lon: f64,
    ele: f64,
}

/// The recorded speed trace of a timed GPX drive (see the module doc for the cleaning).
pub fn recorded_drive(gpx: &GpxRoute, options: &RecordedOptions) -> Result<(MeasuredDrive, Cleaning)> {
    let mut cleaning = Cleaning { points: gpx.points.len(), ..Cleaning::default() };
    let kept = clean_points(gpx, options, &mut cleaning);
    if kept.len() < 2 || kept.last().map(|k| k.t_s).unwrap_or(0.0) <= 0.0 {
        return Err(Error::input(
            &gpx.source,
            "time",
            "at least two points with increasing timestamps for the recorded speed",
        ));
    }
    cleaning.span_s = kept.last().map(|k| k.t_s).unwrap_or(0.0);
    // The span decides the sample count: checked before sampling allocates it (a route whose
    // points carry creation dates months apart is not a drive to sample every second).
    let samples = cleaning.span_s / options.step_s + 1.0;
    if crate::limits::check_drive_duration(cleaning.span_s, &gpx.source).is_err()
        || samples > crate::limits::MAX_POINTS as f64
    {
        return Err(Error::input(
            &gpx.source,
            "time",
            format!(
                "timestamps of a recorded drive, spanning at most {} h (these span {:.1} days); --profile p1 (or p2-p4) drives the track with a synthetic speed profile instead",
                crate::limits::MAX_DRIVE_DURATION_S / 3600.0,
                cleaning.span_s / 86_400.0
            ),
        ));
    }
    let (time_s, distance_m, lat, lon, ele) = sample(&kept, options.step_s);
    let speed_mps = smooth_speed(&time_s, &distance_m, options);
    let has_elevation = ele.iter().any(|e| e.is_finite());
    let mut map = crate::ingest::drive::MapThinner::new();
    lat.iter().zip(&lon).for_each(|(&a, &o)| map.push(a, o));
    let drive = MeasuredDrive {
        name: gpx.name.clone(),
        source: gpx.source.clone(),
        time_s,
        speed_mps,
        track: map.finish(),
        elevation_m: has_elevation.then(|| ele.iter().map(|&e| e as f32).collect()),
        warnings: Vec::new(),
    };
    Ok((drive, cleaning))
}

fn clean_points(gpx: &GpxRoute, options: &RecordedOptions, cleaning: &mut Cleaning) -> Vec<Kept> {
    let mut kept: Vec<Kept> = Vec::with_capacity(gpx.points.len());
    let mut t0 = None;
    // Last counted position (jitter anchor) and the run of points beyond a jump.
    let mut anchor = (0.0, 0.0);
    let mut beyond_jump = 0usize;
    for point in &gpx.points {
        let Some(t) = point.unix_time_s.filter(|t| t.is_finite()) else {
            cleaning.without_time += 1;
            continue;
        };
        let ele = point.elevation_m.unwrap_or(f64::NAN);
        let Some(start) = t0 else {
            t0 = Some(t);
            anchor = (point.lat_deg, point.lon_deg);
            kept.push(Kept { t_s: 0.0, s_m: 0.0, lat: point.lat_deg, lon: point.lon_deg, ele });
            continue;
        };
        let t_rel = t - start;
        let last = kept.last().expect("one point kept");
        if t_rel == last.t_s {
            cleaning.repeated_time += 1;
            continue;
        }
        if t_rel < last.t_s {
            cleaning.backwards += 1;
            continue;
        }
        let step_m = geodesic_m(last.lat, last.lon, point.lat_deg, point.lon_deg);
        let dt = t_rel - last.t_s;
        if step_m / dt > options.max_speed_mps && beyond_jump < options.jump_reset_points {
            beyond_jump += 1;
            cleaning.jumps += 1;
            continue;
        }
        beyond_jump = 0;
        let from_anchor = geodesic_m(anchor.0, anchor.1, point.lat_deg, point.lon_deg);
        let s_m = if from_anchor > options.jitter_radius_m {
            anchor = (point.lat_deg, point.lon_deg);
            last.s_m + from_anchor
        } else {
            cleaning.jitter_removed_m += step_m;
            last.s_m
        };
        cleaning.longest_pause_s = cleaning.longest_pause_s.max(dt);
        kept.push(Kept { t_s: t_rel, s_m, lat: point.lat_deg, lon: point.lon_deg, ele });
    }
    kept
}

type Sampled = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// Distance, position and elevation at every `step_s` from 0 to the last kept time (linear
/// between kept points; the last sample is the last point).
fn sample(kept: &[Kept], step_s: f64) -> Sampled {
    let span = kept.last().map(|k| k.t_s).unwrap_or(0.0);
    let n = (span / step_s).floor() as usize + 1;
    let mut out: Sampled = (
        Vec::with_capacity(n + 1),
        Vec::with_capacity(n + 1),
        Vec::with_capacity(n + 1),
        Vec::with_capacity(n + 1),
        Vec::with_capacity(n + 1),
    );
    let mut j = 0usize;
    let mut push = |t: f64, j: usize| {
        let (a, b) = (&kept[j], &kept[(j + 1).min(kept.len() - 1)]);
        let w = if b.t_s > a.t_s { ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0) } else { 0.0 };
        let lerp = |x: f64, y: f64| x + w * (y - x);
        out.0.push(t);
        out.1.push(lerp(a.s_m, b.s_m));
        out.2.push(lerp(a.lat, b.lat));
        out.3.push(lerp(a.lon, b.lon));
        out.4.push(if a.ele.is_finite() && b.ele.is_finite() {
            lerp(a.ele, b.ele)
        } else if a.ele.is_finite() {
            a.ele
        } else {
            b.ele
        });
    };
    for k in 0..n {
        let t = k as f64 * step_s;
        while j + 1 < kept.len() - 1 && kept[j + 1].t_s <= t {
            j += 1;
        }
        push(t, j);
    }
    if span - (n - 1) as f64 * step_s > 1e-9 {
        push(span, kept.len() - 2);
    }
    out
}

/// Speed from distance over time: central differences, then a centred moving average; never
/// negative, zero at both ends (a recording starts and ends at standstill as far as the
/// model is concerned only when the logger says so, so the ends keep their speed).
fn smooth_speed(time_s: &[f64], distance_m: &[f64], options: &RecordedOptions) -> Vec<f64> {
    let n = time_s.len();
    let mut raw = vec![0.0; n];
    for k in 0..n {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let dt = time_s[b] - time_s[a];
        raw[k] = if dt > 0.0 { ((distance_m[b] - distance_m[a]) / dt).max(0.0) } else { 0.0 };
    }
    let half = ((options.smoothing_s / options.step_s) / 2.0).floor() as usize;
    if half == 0 {
        return raw;
    }
    let mut prefix = vec![0.0; n + 1];
    for k in 0..n {
        prefix[k + 1] = prefix[k] + raw[k];
    }
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(n));
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::gpx::parse_gpx;

    fn track(points: &[(f64, f64, Option<f64>)]) -> GpxRoute {
        let mut xml = String::from(
            r#"<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>"#,
        );
        for (lat, lon, t) in points {
            xml.push_str(&format!(r#"<trkpt lat="{lat}" lon="{lon}">"#));
            if let Some(t) = t {
                let t = time::OffsetDateTime::from_unix_timestamp(1_600_000_000 + *t as i64).unwrap();
                let text = t.format(&time::format_description::well_known::Rfc3339).unwrap();
                xml.push_str(&format!("<time>{text}</time>"));
            }
            xml.push_str("</trkpt>");
        }
        xml.push_str("</trkseg></trk></gpx>");
        parse_gpx(xml.as_bytes(), "t.gpx", "t").unwrap()
    }

    /// 10 m/s due north for 100 s (1 Hz), with every kind of logger fault added.
    #[test]
    fn constant_speed_survives_logger_faults() {
        let m_per_deg = 111_195.0; // about, at 48 deg
        let mut pts: Vec<(f64, f64, Option<f64>)> =
            (0..=100).map(|k| (48.0 + 10.0 * k as f64 / m_per_deg, 16.0, Some(k as f64))).collect();
        pts.insert(50, (48.0 + 500.0 / m_per_deg, 16.0, Some(50.0))); // repeated time
        pts.insert(30, (48.0 + 100.0 / m_per_deg, 16.0, Some(12.0))); // backwards
        pts.insert(20, (49.0, 16.0, Some(20.5))); // 110 km jump
        pts.insert(10, (48.0 + 95.0 / m_per_deg, 16.0, None)); // no time
        let gpx = track(&pts);
        assert!(has_recorded_speed(&gpx));
        let (drive, cleaning) = recorded_drive(&gpx, &RecordedOptions::default()).unwrap();
        assert_eq!((cleaning.without_time, cleaning.repeated_time, cleaning.backwards, cleaning.jumps), (1, 1, 1, 1));
        assert!((cleaning.span_s - 100.0).abs() < 1e-9);
        let mid = &drive.speed_mps[5..95];
        let (lo, hi) = mid.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        // The meridian degree at 48 deg is 111,200 m: within 0.5 % of 10 m/s.
        assert!(lo > 9.9 && hi < 10.1, "{lo} {hi}");
    }

    #[test]
    fn standstill_jitter_adds_no_distance_and_pauses_stay() {
        // 60 s standing with 2 m jitter, then a 300 s gap, then 60 s standing.
        let mut pts = Vec::new();
        for k in 0..60 {
            let j = if k % 2 == 0 { 2.0 } else { -2.0 } / 111_195.0;
            pts.push((48.0 + j, 16.0, Some(k as f64)));
        }
        for k in 360..420 {
            pts.push((48.0, 16.0, Some(k as f64)));
        }
        let (drive, cleaning) = recorded_drive(&track(&pts), &RecordedOptions::default()).unwrap();
        assert!(drive.speed_mps.iter().all(|&v| v == 0.0));
        assert!(cleaning.jitter_removed_m > 100.0);
        assert!((cleaning.longest_pause_s - 301.0).abs() < 1e-9);
        assert!((drive.time_s.last().unwrap() - 419.0).abs() < 1e-9);
    }

    #[test]
    fn mostly_untimed_tracks_have_no_recorded_speed() {
        let pts: Vec<_> = (0..10).map(|k| (48.0 + k as f64 * 1e-4, 16.0, (k < 3).then_some(k as f64))).collect();
        assert!(!has_recorded_speed(&track(&pts)));
    }

    #[test]
    fn timestamps_months_apart_are_refused_before_sampling() {
        // Three points a few hundred metres apart, stamped 180 days apart (route points with
        // creation dates): 15.5 million 1 s samples would be allocated without the check.
        let day = 86_400.0;
        let gpx =
            track(&[(48.0, 16.0, Some(0.0)), (48.001, 16.0, Some(90.0 * day)), (48.002, 16.0, Some(180.0 * day))]);
        let err = recorded_drive(&gpx, &RecordedOptions::default()).unwrap_err().to_string();
        assert!(err.contains("180.0 days") && err.contains("--profile p1"), "{err}");
    }
}
