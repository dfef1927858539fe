//! A synthetic profile as a timed GPX track (`profile --format gpx`, issue 33): what was
//! assumed, for any GPX viewer (JOSM, QGIS, a phone), written with the `gpx` crate.
//!
//! One track point per whole second of the profile, placed at the profile's distance along the
//! route (the matched road path where a map was used), with the cleaned height, a time from
//! 2000-01-01T00:00:00Z (a fixed, stated start: the profile has no date), the street class in the
//! point's `<type>` and the posted limit in its `<cmt>` (`speed_limit_kmh=50`): the gpx crate
//! writes no `<extensions>`, and `<type>`/`<cmt>` are shown by the viewers named above.

use crate::error::{Error, Result};
use crate::route::Route;

use super::SyntheticProfile;

/// 2000-01-01T00:00:00Z, s since the Unix epoch: the track's stated start.
pub const GPX_START_UNIX_S: i64 = 946_684_800;

/// Cleaned height at distance `s` (the route stage's uniform grid).
fn height_at(route: &Route, s: f64) -> Option<f64> {
    if !route.has_elevation {
        return None;
    }
    let grid = &route.grade.distance_m;
    let k = grid.partition_point(|&x| x < s).min(grid.len().saturating_sub(1));
    route.elevation_clean_m.get(k).copied()
}

impl SyntheticProfile {
    /// The profile as GPX 1.1 bytes (see the module docs).
    pub fn to_gpx(&self, route: &Route) -> Result<Vec<u8>> {
        if route.distance_m.len() < 2 {
            return Err(Error::input(&route.source, "", "a route of at least two points for a GPX track"));
        }
        let start = time::OffsetDateTime::from_unix_timestamp(GPX_START_UNIX_S)
            .map_err(|e| Error::output(std::path::Path::new(&route.source), e))?;
        let mut segment = gpx::TrackSegment::new();
        let mut next_second = 0.0f64;
        for k in 0..self.cycle.time_s.len() {
            let t = self.cycle.time_s[k];
            let last = k + 1 == self.cycle.time_s.len();
            if t + 1e-9 < next_second && !last {
                continue;
            }
            next_second = t.floor() + 1.0;
            let (lat, lon) =
                crate::route::position_at(&route.distance_m, &route.lat_deg, &route.lon_deg, self.distance_m[k]);
            let mut point = gpx::Waypoint::new(geo::Point::new(lon, lat));
            point.elevation = height_at(route, self.distance_m[k]);
            point.time = Some((start + time::Duration::seconds_f64(t)).into());
            point.type_ = Some(self.class_at(k).to_string()).filter(|c| !c.is_empty());
            point.comment = self.limit_at(k).map(|l| format!("speed_limit_kmh={l:.0}"));
            segment.points.push(point);
        }
        let mut track = gpx::Track::new();
        track.name = Some(format!("{} ({})", route.name, self.spec.name));
        track.description = Some(format!("routes2report profile {}: {}", self.spec.name, self.speed_note));
        track.segments.push(segment);
        let document = gpx::Gpx {
            version: gpx::GpxVersion::Gpx11,
            creator: Some(format!("routes2report {}", env!("CARGO_PKG_VERSION"))),
            tracks: vec![track],
            ..Default::default()
        };
        let mut out = Vec::new();
        gpx::write(&document, &mut out).map_err(|e| Error::output(std::path::Path::new(&route.source), e))?;
        Ok(out)
    }
}
