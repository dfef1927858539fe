//! What router exports put into GPX extensions, kept by the one streaming pass (issue 33): the
//! rest of a file's extensions is skipped as before, so a plain GPX file costs nothing more.
//!
//! - GraphHopper (`xmlns:gh="https://graphhopper.com/public/schema/gpx/1.1"`): every `<rtept>` of
//!   the `<rte>` is an instruction's first point, with `<extensions><gh:distance>` (m, to the next
//!   instruction) and `<gh:time>` (ms); the `<trk>` holds the full geometry.
//! - OsmAnd (OsmAnd's "Calculated Route(s)" layout): each `<trkseg>` ends in `<extensions>` with
//!   `<route>` (`<segment length="points" startTrkptIdx="i" segmentTime="s" speed="m/s"
//!   types="0,1,.."/>`, neighbouring segments sharing their boundary point) and `<types>` (`<type
//!   t="highway" v="primary"/>`, indexed by `types`). Written without a prefix by OsmAnd's
//!   writer and with `osmand:` by others; both are read.

use quick_xml::events::BytesStart;

use super::{Ns, Scanner, Tag};
use crate::error::Result;

/// One GraphHopper instruction point (`rtept` with `gh:` extensions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GhInstruction {
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// `gh:distance`, m, from this point to the next instruction.
    pub distance_m: Option<f64>,
    /// `gh:time`, ms, from this point to the next instruction.
    pub time_ms: Option<f64>,
}

/// One OsmAnd route segment (`<segment>` of a track segment's `<route>`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OsmandSegment {
    /// Index of the track segment (`trkseg`, in file order over all tracks).
    pub trkseg: usize,
    /// Index in the track points of the track segment's first point.
    pub trkseg_first_point: usize,
    /// Points of the segment (`length`).
    pub length: usize,
    /// `startTrkptIdx`, relative to the track segment, when given.
    pub start_trkpt_idx: Option<usize>,
    /// `segmentTime`, s.
    pub segment_time_s: Option<f64>,
    /// `speed`, m/s.
    pub speed_mps: Option<f64>,
    /// `types`: indices into the track segment's `<types>` list.
    pub types: Vec<usize>,
}

/// One `<type t=".." v=".."/>` of a track segment's `<types>` list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OsmandType {
    pub trkseg: usize,
    pub tag: String,
    pub value: String,
}

/// Router data found in the extensions of one GPX file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RouterExtensions {
    /// GraphHopper instruction points in file order (all routes joined).
    pub instructions: Vec<GhInstruction>,
    /// OsmAnd route segments in file order.
    pub osmand_segments: Vec<OsmandSegment>,
    /// OsmAnd type lists, in file order (each names its track segment).
    pub osmand_types: Vec<OsmandType>,
}

impl RouterExtensions {
    /// True when the file carried no router extension at all.
    pub fn is_empty(&self) -> bool {
        self.instructions.is_empty() && self.osmand_segments.is_empty() && self.osmand_types.is_empty()
    }
}

/// Whether an element namespace (its URI, `None` when unprefixed in the GPX or no namespace) is
/// GraphHopper's.
pub(super) fn is_graphhopper(uri: Option<&[u8]>) -> bool {
    uri.is_some_and(|u| contains(u, b"graphhopper"))
}

/// Whether an element namespace is OsmAnd's, or the GPX one / none (OsmAnd's own writer).
pub(super) fn is_osmand_or_plain(uri: Option<&[u8]>) -> bool {
    uri.is_none_or(|u| contains(u, b"osmand"))
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w.eq_ignore_ascii_case(needle))
}

/// A `gh:distance` (m) or `gh:time` (ms) text: a finite number >= 0.
pub(super) fn gh_number(text: &str, name: &str, unit: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "<gh:{name}>{}</gh:{name}>: expected the instruction's {name} in {unit} (a number >= 0)",
            crate::text::bounded(text.trim(), 40)
        )),
    }
}

/// The attributes of a `<segment>`; `trkseg` and its first point come from the pass.
pub(super) fn osmand_segment(
    start: &BytesStart,
    trkseg: usize,
    trkseg_first_point: usize,
) -> Result<OsmandSegment, String> {
    let mut segment = OsmandSegment { trkseg, trkseg_first_point, ..OsmandSegment::default() };
    let mut length = None;
    for attr in start.attributes().with_checks(true) {
        let attr = attr.map_err(|err| format!("well-formed attributes ({err})"))?;
        let key = attr.key.local_name();
        let key = key.as_ref();
        if !matches!(key, b"length" | b"startTrkptIdx" | b"segmentTime" | b"speed" | b"types") {
            continue;
        }
        let name = String::from_utf8_lossy(key).into_owned();
        let text = attr.unescape_value().map_err(|err| format!("attribute {name} without unknown entities ({err})"))?;
        let text = text.trim();
        let bad = |what: &str| format!("<segment {name}={}>: expected {what}", crate::text::quote(text));
        match key {
            b"length" => {
                length = Some(text.parse::<usize>().ok().filter(|&n| n >= 1).ok_or_else(|| bad("a point count >= 1"))?)
            }
            b"startTrkptIdx" => {
                segment.start_trkpt_idx = Some(text.parse::<usize>().map_err(|_| bad("a point index"))?)
            }
            b"segmentTime" => {
                segment.segment_time_s = Some(non_negative(text).ok_or_else(|| bad("a time in s (a number >= 0)"))?)
            }
            b"speed" => {
                segment.speed_mps = Some(non_negative(text).ok_or_else(|| bad("a speed in m/s (a number >= 0)"))?)
            }
            _ => {
                segment.types = text
                    .split(',')
                    .map(str::trim)
                    .filter(|t| !t.is_empty())
                    .map(|t| t.parse::<usize>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad("comma-separated type indices"))?;
            }
        }
    }
    segment.length =
        length.ok_or_else(|| "<segment> without a length attribute: expected its point count".to_string())?;
    Ok(segment)
}

fn non_negative(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|v| v.is_finite() && *v >= 0.0)
}

/// The `t` and `v` attributes of a `<type>`.
pub(super) fn osmand_type(start: &BytesStart, trkseg: usize) -> Result<OsmandType, String> {
    let (mut tag, mut value) = (String::new(), String::new());
    for attr in start.attributes().with_checks(true) {
        let attr = attr.map_err(|err| format!("well-formed attributes ({err})"))?;
        let slot = match attr.key.local_name().as_ref() {
            b"t" => &mut tag,
            b"v" => &mut value,
            _ => continue,
        };
        *slot =
            attr.unescape_value().map_err(|err| format!("attribute without unknown entities ({err})"))?.into_owned();
    }
    Ok(OsmandType { trkseg, tag, value })
}

// Kept out of line: the pass over a plain GPX file never calls these.
impl Scanner<'_> {
    /// A route point's `<extensions>`: counted as skipped as before (only GraphHopper's two values
    /// are read from it).
    #[inline(never)]
    pub(super) fn route_point_extensions(&mut self) -> Tag {
        *self.skipped.entry("extensions".to_string()).or_insert(0) += 1;
        Tag::RteExtensions
    }

    /// The end of `gh:distance` or `gh:time`.
    #[inline(never)]
    pub(super) fn gh_value<R>(&mut self, reader: &quick_xml::NsReader<R>, tag: Tag) -> Result<()> {
        let (name, unit) = if tag == Tag::GhTime { ("time", "ms") } else { ("distance", "m") };
        let value = gh_number(&self.text, name, unit).map_err(|what| self.err_at(reader, what))?;
        if tag == Tag::GhTime {
            self.gh.1 = Some(value);
        } else {
            self.gh.0 = Some(value);
        }
        Ok(())
    }

    /// The end of a route point with GraphHopper values.
    #[inline(never)]
    pub(super) fn push_instruction(&mut self) {
        self.collected.router.instructions.push(GhInstruction {
            lat_deg: self.point.lat_deg,
            lon_deg: self.point.lon_deg,
            distance_m: self.gh.0,
            time_ms: self.gh.1,
        });
    }

    /// An element inside router extensions, by its local name and namespace (`None`: skipped;
    /// with `skip_depth` set: skipped without being named).
    #[inline(never)]
    pub(super) fn extension_child<R>(
        &mut self,
        reader: &quick_xml::NsReader<R>,
        start: &BytesStart,
        ns: &Ns,
    ) -> Result<Option<Tag>> {
        let uri = match ns {
            Ns::Other(uri) => Some(uri.as_slice()),
            _ => None,
        };
        let local = start.local_name();
        let plain_or_osmand = is_osmand_or_plain(uri);
        let tracks = &self.collected.tracks;
        let trkseg = tracks.segment_starts.len().saturating_sub(1);
        let first_point = tracks.segment_starts.last().copied().unwrap_or(0);
        Ok(match (self.stack.last().copied(), local.as_ref()) {
            (Some(Tag::RteExtensions), b"distance") if is_graphhopper(uri) => Some(Tag::GhDistance),
            (Some(Tag::RteExtensions), b"time") if is_graphhopper(uri) => Some(Tag::GhTime),
            (Some(Tag::SegExtensions), b"route") if plain_or_osmand => Some(Tag::OsmandRoute),
            (Some(Tag::SegExtensions), b"types") if plain_or_osmand => Some(Tag::OsmandTypes),
            (Some(Tag::OsmandRoute), b"segment") if plain_or_osmand => {
                let segment = osmand_segment(start, trkseg, first_point).map_err(|what| self.err_at(reader, what))?;
                self.collected.router.osmand_segments.push(segment);
                Some(Tag::Other)
            }
            (Some(Tag::OsmandTypes), b"type") if plain_or_osmand => {
                let type_ = osmand_type(start, trkseg).map_err(|what| self.err_at(reader, what))?;
                self.collected.router.osmand_types.push(type_);
                Some(Tag::Other)
            }
            // Inside a route point's extensions nothing is named (as when they were skipped whole).
            (Some(Tag::RteExtensions), _) => {
                self.skip_depth = 1;
                None
            }
            _ => None,
        })
    }
}
