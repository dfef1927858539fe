//! Recorded drives from GPX timestamps: the speed a logger actually drove, as profile
//! `recorded` (issues 12 and 21).
//!
//! The timestamps are cleaned for what real loggers do (GPX corpus README): points without a
//! time are skipped, repeated timestamps keep their first point, a single timestamp out of
//! line with both neighbours (an hour ahead, a day behind) is dropped alone, and whatever
//! still goes backwards is dropped. Speed and position then come from the fixes through the
//! route stage's Kalman/RTS smoother ([`crate::route::filter`]): fixes that need an impossible
//! acceleration (multipath jumps, a fix kilometres off) are rejected, dropouts and sparse
//! logging are bridged by the motion model, a device's own `<speed>` is preferred when most
//! fixes have one, standstill wander is no speed. Heights come from the fixes' altitudes,
//! smoothed over distance to road grades ([`crate::route::filter::smooth_heights`]). Long
//! pauses inside a drive stay as standstill (a parking stop has already ended the drive,
//! `route_drives`). Everything cleaned is counted in [`Cleaning`] and said in the report.

use crate::cycle::{Cycle, DriveKind};
use crate::error::{Error, Result};
use crate::ingest::{GpxRoute, MeasuredDrive};
use crate::route::filter::{self, FilterOptions, Fix, HeightOptions, SpeedSource};

/// Profile name of the recorded speed.
pub const PROFILE_NAME: &str = "recorded";

/// Share of points that must carry a timestamp for a track to count as recorded ("most").
pub const MIN_TIMED_SHARE: f64 = 0.8;

/// Cleaning and filter parameters (defaults documented in ARCHITECTURE.md's table of readings).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RecordedOptions {
    pub filter: FilterOptions,
    pub heights: HeightOptions,
}

/// What the cleaning did, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cleaning {
    pub points: usize,
    pub without_time: usize,
    pub repeated_time: usize,
    /// Single timestamps out of line with both neighbours, dropped alone.
    pub time_outliers: usize,
    pub backwards: usize,
    /// Fixes rejected by the filter's gate (impossible acceleration).
    pub jumps: usize,
    /// Output nodes whose acceleration was limited.
    pub limited: usize,
    /// Longest time between two kept points, s.
    pub longest_pause_s: f64,
    /// Time span of the kept points, s.
    pub span_s: f64,
    pub speed_source: Option<SpeedSource>,
    /// Height nodes whose grade was limited, and altitude spikes rejected.
    pub grade_limited: usize,
    pub height_spikes: usize,
    /// Whether the fixes had altitudes.
    pub has_heights: bool,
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
        count(self.time_outliers, "single timestamps out of line with their neighbours dropped");
        count(self.backwards, "points with time going backwards dropped");
        count(self.jumps, "fixes needing an impossible acceleration rejected");
        count(self.limited, &format!("speed nodes limited to {} m/s²", options.filter.max_accel_mps2));
        let f = &options.filter;
        parts.push(match self.speed_source {
            Some(SpeedSource::Device) => "speed: the device's own <speed>, Kalman/RTS-smoothed".to_string(),
            _ => format!(
                "speed: constant-acceleration Kalman filter with RTS smoothing of the positions ({} m fix error, jerk {} m²/s⁵, gate {} sigma)",
                f.position_sigma_m, f.jerk_psd, f.gate_sigma
            ),
        });
        parts.push(format!("below {} m/s standstill", f.standstill_mps));
        parts.push(format!("longest pause {:.0} s kept as standstill", self.longest_pause_s));
        parts.join("; ")
    }

    /// Where the heights came from, for the page.
    pub fn describe_heights(&self, options: &RecordedOptions) -> String {
        if !self.has_heights {
            return "none in the recording: flat road".to_string();
        }
        let h = &options.heights;
        format!(
            "GPS altitude of the fixes: {} spikes rejected, averaged per {} m of travelled distance, smoothed over {} m, grade over {} m, limited to {:.0} % ({} nodes limited)",
            self.height_spikes,
            h.grid_step_m,
            h.smoothing_window_m,
            h.grade_baseline_m,
            h.max_grade * 100.0,
            self.grade_limited
        )
    }
}

/// Whether most points of `gpx` (a track) carry a timestamp.
pub fn has_recorded_speed(gpx: &GpxRoute) -> bool {
    // Route points (`<rte>`) are a planned drive: their times (where a router or an editor
    // wrote any) are when the points were made, not when a car passed them (issue 21).
    if gpx.from == crate::ingest::PointsFrom::Route {
        return false;
    }
    let timed = gpx.points.iter().filter(|p| p.unix_time_s.is_some_and(f64::is_finite)).count();
    timed >= 2 && timed as f64 >= MIN_TIMED_SHARE * gpx.points.len() as f64
}

/// A recorded drive that covers less than this is a parked device's wander, not a drive, m
/// (the split's shortest drive, `route_drives::MIN_DRIVE_M`).
pub const MIN_RECORDED_M: f64 = 10.0;

/// Largest acceleration a fix may need to be reached and left again, m/s² (3 g: beyond any road
/// vehicle's braking or cornering, about 1 g; far above a phone's fix noise at 1 Hz, 2 x 5 m
/// over 1 s² = 10 m/s²). A fix that needs more is an outlier ([`drop_impossible_fixes`]).
pub const IMPOSSIBLE_ACCEL_MPS2: f64 = 30.0;

/// The recorded drive of a (timed) GPX drive as a measured-drive cycle with its grade. A
/// recording that covers (almost) nothing is refused naming the way out.
pub fn recorded_cycle(gpx: &GpxRoute, options: &RecordedOptions) -> Result<(Cycle, Cleaning)> {
    recorded_cycle_if_moving(gpx, options)?.ok_or_else(|| {
        Error::input(
            &gpx.source,
            "speed",
            format!(
                "a recorded drive that moves (its timestamps cover less than {MIN_RECORDED_M} m: a parked device); \
                 --profile p1 (or p2-p4) drives the track's path with a synthetic speed profile instead"
            ),
        )
    })
}

/// [`recorded_cycle`], or `None` when the recording covers less than [`MIN_RECORDED_M`] (a
/// piece of a file that is a parked device: the caller skips it with a note).
pub fn recorded_cycle_if_moving(gpx: &GpxRoute, options: &RecordedOptions) -> Result<Option<(Cycle, Cleaning)>> {
    let (drive, mut cleaning, ele) = recorded_parts(gpx, options)?;
    let covered: f64 =
        drive.time_s.windows(2).zip(drive.speed_mps.windows(2)).map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0])).sum();
    if !(covered >= MIN_RECORDED_M) {
        return Ok(None);
    }
    if let Some(k) = drive.speed_mps.iter().position(|&v| v > crate::limits::MAX_SPEED_MPS) {
        return Err(Error::input(
            &gpx.source,
            format!("recorded speed at {:.0} s", drive.time_s[k]),
            format!(
                "{:.1} km/h: a speed in [0, {:.0}] km/h after the outliers are dropped; --profile p1 (or p2-p4) drives \
                 the track's path with a synthetic speed profile instead",
                drive.speed_mps[k] * 3.6,
                crate::limits::MAX_SPEED_MPS * 3.6
            ),
        ));
    }
    let mut cycle =
        Cycle::new(drive.name.clone(), drive.source.clone(), DriveKind::MeasuredDrive, drive.time_s, drive.speed_mps)?;
    crate::limits::check_moves(&cycle.time_s, &cycle.speed_mps, &cycle.source)?;
    let mut travelled = Vec::with_capacity(cycle.time_s.len());
    let mut total = 0.0;
    for k in 0..cycle.time_s.len() {
        if k > 0 {
            total += 0.5 * (cycle.speed_mps[k] + cycle.speed_mps[k - 1]) * (cycle.time_s[k] - cycle.time_s[k - 1]);
        }
        travelled.push(total);
    }
    crate::limits::check_grid(total, options.heights.grid_step_m, &cycle.source)?;
    cleaning.has_heights = ele.iter().any(|e| e.is_finite());
    if cleaning.has_heights
        && let Some(heights) = filter::smooth_heights(&travelled, &ele, &options.heights)
    {
        cleaning.grade_limited = heights.limited;
        cleaning.height_spikes = heights.spikes;
        cycle = cycle.with_grade(heights.grade);
    } else {
        cleaning.has_heights = false;
        cycle.warnings.push(format!("{}: no elevation in the recording: the drive is treated as flat", gpx.source));
    }
    cycle.name = format!("{} (recorded)", gpx.name);
    cycle.source = format!("{} (recorded speed from the GPX timestamps)", gpx.source);
    Ok(Some((cycle, cleaning)))
}

/// The recorded speed trace of a timed GPX drive (see the module doc for the cleaning).
pub fn recorded_drive(gpx: &GpxRoute, options: &RecordedOptions) -> Result<(MeasuredDrive, Cleaning)> {
    let (drive, cleaning, _) = recorded_parts(gpx, options)?;
    Ok((drive, cleaning))
}

fn recorded_parts(gpx: &GpxRoute, options: &RecordedOptions) -> Result<(MeasuredDrive, Cleaning, Vec<f64>)> {
    let mut cleaning = Cleaning { points: gpx.points.len(), ..Cleaning::default() };
    let fixes = clean_points(gpx, &mut cleaning);
    if fixes.len() < 2 || fixes.last().map(|k| k.t_s).unwrap_or(0.0) <= 0.0 {
        return Err(Error::input(
            &gpx.source,
            "time",
            "at least two points with increasing timestamps for the recorded speed; --profile p1 (or p2-p4) drives the \
             track's path with a synthetic speed profile instead",
        ));
    }
    cleaning.span_s = fixes.last().map(|k| k.t_s).unwrap_or(0.0);
    // The span decides the node count: checked before the filter allocates it (a route whose
    // points carry creation dates months apart is not a drive to sample every second).
    let samples = cleaning.span_s / options.filter.step_s + fixes.len() as f64;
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
    let fixes = drop_impossible_fixes(fixes, &mut cleaning);
    let smoothed = filter::smooth(&fixes, &options.filter);
    drop(fixes);
    cleaning.jumps += smoothed.rejected;
    cleaning.limited = smoothed.limited;
    cleaning.speed_source = Some(smoothed.speed_source);
    let mut map = crate::ingest::drive::MapThinner::new();
    smoothed.lat_deg.iter().zip(&smoothed.lon_deg).for_each(|(&a, &o)| map.push(a, o));
    let has_elevation = smoothed.ele_m.iter().any(|e| e.is_finite());
    let drive = MeasuredDrive {
        name: gpx.name.clone(),
        source: gpx.source.clone(),
        time_s: smoothed.time_s,
        speed_mps: smoothed.speed_mps,
        track: map.finish(),
        elevation_m: has_elevation.then(|| smoothed.ele_m.iter().map(|&e| e as f32).collect()),
        warnings: Vec::new(),
    };
    Ok((drive, cleaning, smoothed.ele_m))
}

/// Drops (and counts in [`Cleaning::jumps`]) each fix that needs an impossible speed or
/// acceleration to be reached from the last kept fix and left for the next one, while those two
/// agree with each other (issue 29: one glitch never loses a file): its offset from the straight
/// motion between them, d, needs an acceleration of about 2 d / (dt1 dt2) (the second difference
/// of position); above [`IMPOSSIBLE_ACCEL_MPS2`] it is an outlier, as is a fix reached and left
/// above the plausible speed ([`crate::limits::MAX_SPEED_MPS`]) between neighbours that are not.
/// Done before the filter and before any plausibility bound is checked.
fn drop_impossible_fixes(fixes: Vec<Fix>, cleaning: &mut Cleaning) -> Vec<Fix> {
    let n = fixes.len();
    if n < 3 {
        return fixes;
    }
    let planar = |a: &Fix, b: &Fix| -> (f64, f64) {
        let mid = (0.5 * (a.lat_deg + b.lat_deg)).to_radians().cos();
        let r = crate::units::EARTH_RADIUS_M;
        ((b.lon_deg - a.lon_deg).to_radians() * r * mid, (b.lat_deg - a.lat_deg).to_radians() * r)
    };
    let max_v = crate::limits::MAX_SPEED_MPS;
    // The acceleration `here` needs between `prev` and `next`, and whether it is reached and
    // left faster than plausible while the two agree.
    let needs = |prev: &Fix, here: &Fix, next: &Fix| -> (f64, bool) {
        let (dt1, dt2) = (here.t_s - prev.t_s, next.t_s - here.t_s);
        let (pe, pn) = planar(prev, here);
        let (ne, nn) = planar(prev, next);
        let share = dt1 / (dt1 + dt2);
        let offset = ((pe - share * ne).powi(2) + (pn - share * nn).powi(2)).sqrt();
        let (v_in, v_skip) = ((pe * pe + pn * pn).sqrt() / dt1, (ne * ne + nn * nn).sqrt() / (dt1 + dt2));
        let (oe, on) = planar(here, next);
        let v_out = (oe * oe + on * on).sqrt() / dt2;
        (2.0 * offset / (dt1 * dt2), v_in > max_v && v_out > max_v && v_skip <= max_v)
    };
    let mut kept: Vec<Fix> = Vec::with_capacity(n);
    kept.push(fixes[0]);
    for k in 1..n {
        let here = &fixes[k];
        let (Some(prev), Some(next)) = (kept.last(), fixes.get(k + 1)) else {
            kept.push(*here);
            continue;
        };
        let (accel, too_fast) = needs(prev, here, next);
        // The fix before a jump needs much too: it is the outlier only when the next fix is
        // possible without it.
        let next_fine =
            fixes.get(k + 2).map(|after| needs(prev, next, after).0 <= IMPOSSIBLE_ACCEL_MPS2).unwrap_or(true);
        if too_fast || (accel > IMPOSSIBLE_ACCEL_MPS2 && next_fine) {
            cleaning.jumps += 1;
            continue;
        }
        kept.push(*here);
    }
    kept
}

/// The timed points as fixes with strictly increasing times (module doc).
fn clean_points(gpx: &GpxRoute, cleaning: &mut Cleaning) -> Vec<Fix> {
    let timed = gpx.timed_points();
    cleaning.without_time = gpx.points.len() - timed.len();
    // A timestamp out of line with both neighbours, which agree with each other, is the outlier.
    let outlier = |j: usize| -> bool {
        if j == 0 || j + 1 >= timed.len() {
            return false;
        }
        let (before, here, after) = (timed[j - 1].1, timed[j].1, timed[j + 1].1);
        after > before && (here < before || here > after)
    };
    let mut fixes: Vec<Fix> = Vec::with_capacity(timed.len());
    let mut t0 = None;
    for (j, &(k, t)) in timed.iter().enumerate() {
        if outlier(j) {
            cleaning.time_outliers += 1;
            continue;
        }
        let point = &gpx.points[k];
        let fix = |t_s: f64| Fix {
            t_s,
            lat_deg: point.lat_deg,
            lon_deg: point.lon_deg,
            ele_m: point.elevation_m.unwrap_or(f64::NAN),
            speed_mps: point.speed_mps.unwrap_or(f64::NAN),
        };
        let Some(start) = t0 else {
            t0 = Some(t);
            fixes.push(fix(0.0));
            continue;
        };
        let t_rel = t - start;
        let last = fixes.last().map(|f| f.t_s).unwrap_or(0.0);
        if t_rel == last {
            cleaning.repeated_time += 1;
            continue;
        }
        if t_rel < last {
            cleaning.backwards += 1;
            continue;
        }
        cleaning.longest_pause_s = cleaning.longest_pause_s.max(t_rel - last);
        fixes.push(fix(t_rel));
    }
    fixes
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
        pts.insert(20, (49.0, 16.0, Some(20.5))); // 110 km jump (its time is written as 20 s: a repeated time too)
        pts.insert(10, (48.0 + 95.0 / m_per_deg, 16.0, None)); // no time
        let gpx = track(&pts);
        assert!(has_recorded_speed(&gpx));
        let (drive, cleaning) = recorded_drive(&gpx, &RecordedOptions::default()).unwrap();
        assert_eq!(
            (cleaning.without_time, cleaning.repeated_time, cleaning.time_outliers, cleaning.backwards, cleaning.jumps),
            (1, 2, 1, 0, 1)
        );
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
        // The filter's start-up may show a few tenths of a m/s; the standstill adds no distance.
        let moved: f64 = drive
            .time_s
            .windows(2)
            .zip(drive.speed_mps.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum();
        assert!(moved < 3.0, "{moved} m: {:?}", drive.speed_mps);
        assert!(drive.speed_mps.iter().skip(70).take(280).all(|&v| v == 0.0), "the pause is standstill");
        assert!((cleaning.longest_pause_s - 301.0).abs() < 1e-9);
        assert!((drive.time_s.last().unwrap() - 419.0).abs() < 1e-9);
    }

    fn fixes(points: &[(f64, f64, f64)]) -> Vec<Fix> {
        points
            .iter()
            .map(|&(t_s, north_m, east_m)| Fix {
                t_s,
                lat_deg: 48.0 + north_m / 111_195.0,
                lon_deg: 16.0 + east_m / (111_195.0 * 48f64.to_radians().cos()),
                ele_m: f64::NAN,
                speed_mps: f64::NAN,
            })
            .collect()
    }

    #[test]
    fn a_fix_needing_an_impossible_acceleration_is_dropped_and_counted() {
        // 14 m/s north at 1 Hz; fix 50 jumped 90 m sideways (2 x 90 m / 1 s² = 180 m/s²).
        let pts: Vec<_> = (0..100).map(|k| (k as f64, 14.0 * k as f64, if k == 50 { 90.0 } else { 0.0 })).collect();
        let mut cleaning = Cleaning::default();
        let kept = drop_impossible_fixes(fixes(&pts), &mut cleaning);
        assert_eq!((kept.len(), cleaning.jumps), (99, 1));
        assert!(kept.iter().all(|f| f.t_s != 50.0));
        // 45 m off 0.1 s after its neighbour (inside the split's 50 m allowance): dropped too.
        let mut pts: Vec<_> = (0..100).map(|k| (k as f64, 14.0 * k as f64, 0.0)).collect();
        pts[50] = (49.1, 14.0 * 49.1, 45.0);
        let mut cleaning = Cleaning::default();
        assert_eq!(drop_impossible_fixes(fixes(&pts), &mut cleaning).len(), 99);
        assert_eq!(cleaning.jumps, 1);
    }

    #[test]
    fn real_driving_and_standstill_jitter_keep_every_fix() {
        // Full braking from 30 m/s at 9 m/s², a 90° corner at 15 m/s (radius 25 m: 9 m/s²),
        // and a phone's 5 m jitter at standstill (1 Hz): nothing is dropped.
        let mut pts = Vec::new();
        let (mut t, mut north, mut v) = (0.0, 0.0, 30.0f64);
        while v > 0.0 {
            pts.push((t, north, 0.0));
            north += v - 4.5;
            v -= 9.0;
            t += 1.0;
        }
        for k in 0..20 {
            pts.push((t, north + if k % 2 == 0 { 5.0 } else { -5.0 }, 2.5));
            t += 1.0;
        }
        for k in 0..=6 {
            let a = k as f64 / 6.0 * std::f64::consts::FRAC_PI_2;
            pts.push((t, north + 25.0 * a.sin(), 25.0 * (1.0 - a.cos())));
            t += 25.0 * std::f64::consts::FRAC_PI_2 / 6.0 / 15.0;
        }
        let mut cleaning = Cleaning::default();
        let n = pts.len();
        assert_eq!(drop_impossible_fixes(fixes(&pts), &mut cleaning).len(), n);
        assert_eq!(cleaning.jumps, 0);
    }

    #[test]
    fn a_parked_device_is_no_recorded_drive_and_its_refusal_names_the_way_out() {
        let pts: Vec<_> = (0..200).map(|k| (48.0 + (k % 3) as f64 * 1e-6, 16.0, Some(k as f64))).collect();
        let gpx = track(&pts);
        assert!(recorded_cycle_if_moving(&gpx, &RecordedOptions::default()).unwrap().is_none());
        let err = recorded_cycle(&gpx, &RecordedOptions::default()).unwrap_err().to_string();
        assert!(err.contains("parked device") && err.contains("--profile p1"), "{err}");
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
