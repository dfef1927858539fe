//! GPX 1.0 / 1.1 ingestion: one streaming pass per file (issue 20: no second parse).
//!
//! Every file is streamed once with quick-xml ([`scan`]). That pass checks what must hold
//! for any file we accept - well-formed XML, bound namespace prefixes, a `<gpx>` root in the GPX
//! 1.0 / 1.1 namespace (or none), no DTD entity declarations and no unknown entity references
//! (quick-xml never expands custom entities, so an entity bomb is an error, not a memory
//! explosion), nesting below [`MAX_DEPTH`], lat/lon present, numeric and in range on every
//! `trkpt`, `rtept` and `wpt`, numeric `<ele>` - and collects the points (with `<time>`,
//! `<ele>` and the device's `<speed>`), skipping every element it does not know (counted; all
//! but extensions named in a warning). The `gpx` crate, which used to read small files a
//! second time, refused valid real files for schema strictness only (GPX 1.0 `course`/`speed`
//! where it did not expect them, `extensions` inside `trkseg`, a byte-order mark) and added
//! nothing the pass does not collect.
//!
//! Points: all tracks and all their segments joined in file order; if the file has no track
//! with at least two points, all routes (`rte`/`rtept`) joined in order. Waypoints only is an
//! error (a waypoint list is not a drive).

use std::collections::BTreeMap;
use std::path::Path;

use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;

use crate::error::{Error, Result};

pub mod extensions;
pub use extensions::RouterExtensions;

/// Elements nested deeper than this are refused (well-formed files from devices and apps stay
/// below 20; the bound keeps the parser's name stack small for adversarial input).
pub const MAX_DEPTH: usize = 262_144;
/// Files up to this size are read whole before the pass (UTF-16 files always: they are
/// transcoded first); larger ones are streamed from disk, never held whole.
pub const READ_WHOLE_MAX_BYTES: usize = 256 * 1024;

const GPX10_NS: &[u8] = b"http://www.topografix.com/GPX/1/0";
const GPX11_NS: &[u8] = b"http://www.topografix.com/GPX/1/1";

/// One point of a track or route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpxPoint {
    /// Latitude, degrees north (WGS 84), in [-90, 90].
    pub lat_deg: f64,
    /// Longitude, degrees east, in [-180, 180].
    pub lon_deg: f64,
    /// Elevation, m above sea level, when the file has one.
    pub elevation_m: Option<f64>,
    /// Timestamp, s since 1970-01-01 UTC, when the file has one.
    pub unix_time_s: Option<f64>,
    /// The device's own speed (GPX 1.0 `<speed>`), m/s, when the file has one.
    pub speed_mps: Option<f64>,
    /// Index into [`GpxRoute::parts`]: the track or route the point belongs to.
    pub part: u32,
}

/// A device speed above this is no speed (a sentinel or garbage) and counts as missing, m/s.
pub const MAX_DEVICE_SPEED_MPS: f64 = 150.0;

/// A track or route of the file (the unit `<type>` and `<name>` belong to).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GpxPart {
    pub name: Option<String>,
    /// The `<type>` text (used for street classes when there is no sidecar).
    pub type_: Option<String>,
    /// Index of the part's first point in [`GpxRoute::points`].
    pub first_point: usize,
}

/// Whether the points come from tracks or from routes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointsFrom {
    Track,
    Route,
}

/// How the points of a file were read ([`GpxRoute::reader`], the page's "GPX reader"
/// provenance): the one validating pass over a file read whole (at most
/// [`READ_WHOLE_MAX_BYTES`], or UTF-16) ...
pub const READ_WHOLE: &str = "one validating quick-xml pass (file read whole)";
/// ... or over a larger file streamed from disk.
pub const STREAMED: &str = "one validating quick-xml pass (file streamed from disk)";

/// A GPX file reduced to what the route stage needs.
#[derive(Debug, Clone, PartialEq)]
pub struct GpxRoute {
    /// The file path as given.
    pub source: String,
    /// Metadata name, else the first track/route name, else the file stem.
    pub name: String,
    /// "1.0", "1.1" or whatever the file claims.
    pub version: String,
    /// How the file was read: [`READ_WHOLE`] or [`STREAMED`].
    pub reader: String,
    pub from: PointsFrom,
    /// Points in file order (tracks: all segments joined).
    pub points: Vec<GpxPoint>,
    /// The tracks or routes the points came from.
    pub parts: Vec<GpxPart>,
    /// Indices in `points` where a new track segment or route starts (always contains 0).
    pub segment_starts: Vec<usize>,
    /// Number of waypoints in the file (not used for the route).
    pub waypoints: usize,
    /// Elements the pass skipped, by qualified name, with counts.
    pub skipped: BTreeMap<String, usize>,
    pub warnings: Vec<String>,
}

impl GpxRoute {
    /// True when every point has an elevation.
    pub fn has_elevation(&self) -> bool {
        self.points.iter().all(|p| p.elevation_m.is_some())
    }

    /// The points with a finite timestamp: (index into `points`, Unix time in s).
    pub fn timed_points(&self) -> Vec<(usize, f64)> {
        self.points
            .iter()
            .enumerate()
            .filter_map(|(k, p)| p.unix_time_s.filter(|t| t.is_finite()).map(|t| (k, t)))
            .collect()
    }
}

/// Reads a GPX file with the one validating pass of the module documentation. Files larger
/// than [`READ_WHOLE_MAX_BYTES`] are streamed from disk through it (never held whole: a
/// 2-million-point track is 130 MB of XML); smaller ones, and UTF-16 files (transcoded
/// first), are read whole and parsed by [`parse_gpx`].
pub fn load_gpx(path: &Path) -> Result<GpxRoute> {
    load_gpx_with_extensions(path).map(|(route, _)| route)
}

/// [`load_gpx`] that also returns the router data of the file's extensions (GraphHopper
/// instructions, OsmAnd route segments), collected in the same pass.
pub fn load_gpx_with_extensions(path: &Path) -> Result<(GpxRoute, RouterExtensions)> {
    use std::io::Read as _;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let source = path.display().to_string();
    let size = crate::input_file::check_regular_file(path)?;
    let cannot = |err: std::io::Error| Error::input_file(path, "", format!("cannot read file ({err})"));
    let mut file = std::fs::File::open(path).map_err(cannot)?;
    let mut head = [0u8; 2];
    let got = file.read(&mut head).map_err(cannot)?;
    let utf16 = got == 2 && (head == [0xFF, 0xFE] || head == [0xFE, 0xFF]);
    if size as usize <= READ_WHOLE_MAX_BYTES || utf16 {
        drop(file);
        let bytes = crate::input_file::read_input_file(path)?;
        return parse_gpx_with_extensions(&bytes, &source, &name);
    }
    let file = std::fs::File::open(path).map_err(cannot)?;
    let input = std::io::BufReader::with_capacity(1 << 16, file.take(crate::limits::MAX_INPUT_FILE_BYTES + 1));
    // Line numbers are counted only for a message (the file is read again up to the error).
    let line_at = |pos: u64| -> usize {
        let Ok(file) = std::fs::File::open(path) else { return 0 };
        let mut lines = 1usize;
        let mut reader = std::io::BufReader::new(file.take(pos));
        let mut buffer = [0u8; 1 << 16];
        while let Ok(n) = reader.read(&mut buffer) {
            if n == 0 {
                break;
            }
            lines += buffer[..n].iter().filter(|&&b| b == b'\n').count();
        }
        lines
    };
    let scanned = scan(input, &source, &line_at)?;
    finish_scan(&source, &name, scanned, STREAMED)
}

/// The route of a finished pass, with its router extensions split off.
fn finish_scan(source: &str, stem: &str, scanned: Scanned, reader: &'static str) -> Result<(GpxRoute, RouterExtensions)> {
    let mut collected = scanned.collected;
    let router = std::mem::take(&mut collected.router);
    let version = scanned.version;
    let route = assemble(source, stem, version, scanned.has_namespace, reader, collected, scanned.skipped)?;
    Ok((route, router))
}

/// Parses GPX bytes; `source` names the file in messages, `stem` is the fallback route name.
pub fn parse_gpx(bytes: &[u8], source: &str, stem: &str) -> Result<GpxRoute> {
    parse_gpx_with_extensions(bytes, source, stem).map(|(route, _)| route)
}

/// [`parse_gpx`] that also returns the router data of the file's extensions.
pub fn parse_gpx_with_extensions(bytes: &[u8], source: &str, stem: &str) -> Result<(GpxRoute, RouterExtensions)> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::input(source, "", "a GPX document (the file is empty)"));
    }
    // UTF-16 files (with a byte-order mark) are transcoded to UTF-8 first.
    let transcoded = utf16_to_utf8(bytes).transpose().map_err(|what| Error::input(source, "", what))?;
    let bytes = transcoded.as_deref().unwrap_or(bytes);
    let scanned = scan(bytes, source, &|pos| line_of(bytes, pos))?;
    finish_scan(source, stem, scanned, READ_WHOLE)
}

/// UTF-16 with a byte-order mark -> UTF-8 bytes; `None` for anything else.
fn utf16_to_utf8(bytes: &[u8]) -> Option<std::result::Result<Vec<u8>, String>> {
    let little = match bytes {
        [0xFF, 0xFE, ..] => true,
        [0xFE, 0xFF, ..] => false,
        _ => return None,
    };
    let units: Vec<u16> = bytes[2..]
        .chunks_exact(2)
        .map(|c| if little { u16::from_le_bytes([c[0], c[1]]) } else { u16::from_be_bytes([c[0], c[1]]) })
        .collect();
    Some(
        String::from_utf16(&units)
            .map(String::into_bytes)
            .map_err(|_| "valid UTF-16 text after the UTF-16 byte-order mark".to_string()),
    )
}

/// Points as collected by the pass, before tracks or routes are chosen.
#[derive(Debug, Default)]
struct Collected {
    metadata_name: Option<String>,
    tracks: PartPoints,
    routes: PartPoints,
    waypoints: usize,
    router: RouterExtensions,
}

/// All tracks' (or all routes') points in file order in one vector, as the route stage takes
/// them: the chosen kind moves into [`GpxRoute`] without a copy.
#[derive(Debug, Default)]
struct PartPoints {
    parts: Vec<GpxPart>,
    /// Points, `part` set to the index in `parts`.
    points: Vec<GpxPoint>,
    /// Where each segment (track segment, or route) starts in `points`, in order; empty
    /// segments start where the next one does.
    segment_starts: Vec<usize>,
}

impl PartPoints {
    fn start_part(&mut self) {
        self.parts.push(GpxPart { first_point: self.points.len(), ..GpxPart::default() });
    }

    fn start_segment(&mut self) {
        self.segment_starts.push(self.points.len());
    }

    fn push(&mut self, mut point: GpxPoint) {
        point.part = self.parts.len().saturating_sub(1) as u32;
        self.points.push(point);
    }
}

/// A point with lat/lon only (what the start tag gives).
fn bare_point(lat_deg: f64, lon_deg: f64) -> GpxPoint {
    GpxPoint { lat_deg, lon_deg, elevation_m: None, unix_time_s: None, speed_mps: None, part: 0 }
}

fn assemble(
    source: &str,
    stem: &str,
    version: String,
    has_namespace: bool,
    reader: &'static str,
    collected: Collected,
    skipped: BTreeMap<String, usize>,
) -> Result<GpxRoute> {
    let track_points = collected.tracks.points.len();
    let route_points = collected.routes.points.len();
    let mut warnings = Vec::new();
    let (from, chosen) = if track_points >= 2 {
        if route_points > 0 {
            warnings.push(format!("{source}: {route_points} route points (rte) ignored: the track is used"));
        }
        (PointsFrom::Track, collected.tracks)
    } else if route_points >= 2 {
        if track_points > 0 {
            warnings.push(format!("{source}: {track_points} track point(s) ignored: the route (rte) is used"));
        }
        (PointsFrom::Route, collected.routes)
    } else if collected.waypoints > 0 && track_points + route_points == 0 {
        return Err(Error::input(
            source,
            "",
            format!(
                "waypoints only ({} wpt): expected a track (trk/trkseg/trkpt) or a route (rte/rtept)",
                collected.waypoints
            ),
        ));
    } else {
        return Err(Error::input(
            source,
            "",
            format!(
                "a track or route with at least 2 points (found {track_points} track and {route_points} route points)"
            ),
        ));
    };
    crate::limits::check_points(chosen.points.len(), source)?;
    let PartPoints { parts: out_parts, mut points, segment_starts: all_starts } = chosen;
    points.shrink_to_fit();
    // Segments that hold points; an empty one starts where the next one does (or at the end).
    let mut segment_starts = Vec::with_capacity(all_starts.len());
    let mut empty_segments = 0usize;
    for (k, &start) in all_starts.iter().enumerate() {
        let end = all_starts.get(k + 1).copied().unwrap_or(points.len());
        if end == start {
            empty_segments += 1;
        } else {
            segment_starts.push(start);
        }
    }
    if empty_segments > 0 {
        warnings.push(format!("{source}: {empty_segments} empty track segment(s) or route(s) ignored"));
    }
    if !has_namespace {
        warnings.push(format!("{source}: root <gpx> has no GPX namespace; read as GPX {version}"));
    }
    // Extensions are device data the model has no use for; anything else skipped is named.
    let unused: Vec<String> = skipped
        .iter()
        .filter(|(name, _)| !name.ends_with("extensions"))
        .map(|(name, n)| format!("{n} x <{name}>"))
        .collect();
    if !unused.is_empty() {
        warnings.push(format!("{source}: elements not used: {}", unused.join(", ")));
    }
    let with_ele = points.iter().filter(|p| p.elevation_m.is_some()).count();
    if with_ele == 0 {
        warnings.push(format!("{source}: no elevation in the file: the route is treated as flat"));
    } else if with_ele < points.len() {
        warnings.push(format!(
            "{source}: {} of {} points without elevation: filled by interpolation over distance",
            points.len() - with_ele,
            points.len()
        ));
    }
    let name = collected
        .metadata_name
        .filter(|n| !n.trim().is_empty())
        .or_else(|| out_parts.iter().find_map(|p| p.name.clone().filter(|n| !n.trim().is_empty())))
        .unwrap_or_else(|| stem.to_string());
    Ok(GpxRoute {
        source: source.to_string(),
        name: name.trim().to_string(),
        version,
        reader: reader.to_string(),
        from,
        points,
        parts: out_parts,
        segment_starts,
        waypoints: collected.waypoints,
        skipped,
        warnings,
    })
}

/// Result of the streaming pass.
struct Scanned {
    version: String,
    has_namespace: bool,
    collected: Collected,
    skipped: BTreeMap<String, usize>,
}

/// What an open element means to the streaming pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Tag {
    Gpx,
    Metadata,
    MetadataName,
    Trk,
    Trkseg,
    Rte,
    PartName,
    PartType,
    Point,
    Ele,
    Time,
    Speed,
    /// `<extensions>` of a route point (GraphHopper's `gh:distance` / `gh:time`).
    RteExtensions,
    GhDistance,
    GhTime,
    /// `<extensions>` of a track segment (OsmAnd's `route` and `types`).
    SegExtensions,
    OsmandRoute,
    OsmandTypes,
    /// A known element whose content is not needed (kept for depth bookkeeping).
    Other,
}

/// The namespace of an element, owned (so the reader can be used while it is held).
enum Ns {
    Gpx,
    Unbound,
    Other(Vec<u8>),
    Unknown(Vec<u8>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PointKind {
    Trk,
    Rte,
    Wpt,
}

fn line_of(bytes: &[u8], pos: u64) -> usize {
    let end = (pos as usize).min(bytes.len());
    bytes[..end].iter().filter(|&&b| b == b'\n').count() + 1
}

/// The streaming pass: validation plus point collection (see the module docs).
/// `input` is any buffered byte stream (bytes in memory, or a file streamed from disk);
/// `line_at` turns a byte position into a line number for messages (error path only).
fn scan<R: std::io::BufRead>(input: R, source: &str, line_at: &dyn Fn(u64) -> usize) -> Result<Scanned> {
    let mut reader = quick_xml::NsReader::from_reader(input);
    reader.config_mut().check_end_names = true;
    reader.config_mut().expand_empty_elements = true;
    let mut buf = Vec::new();
    let mut scanner = Scanner::new(source, line_at);
    loop {
        buf.clear();
        let event = match reader.read_event_into(&mut buf) {
            Ok(event) => event,
            Err(err) => {
                let line = line_at(reader.error_position());
                return Err(Error::input(source, format!("line {line}"), format!("well-formed XML ({err})")));
            }
        };
        match event {
            Event::Start(start) => scanner.start(&reader, &start)?,
            Event::End(_) => scanner.end(&reader)?,
            Event::Text(t) => {
                if scanner.wants_text() {
                    match t.xml_content() {
                        Ok(s) => scanner.text.push_str(&s),
                        // Names in a legacy encoding (ISO-8859-1 files): kept lossily.
                        Err(_) => {
                            scanner.lossy_text += 1;
                            scanner.text.push_str(&String::from_utf8_lossy(t.as_ref()));
                        }
                    }
                }
            }
            Event::CData(t) => {
                if scanner.wants_text() {
                    scanner.text.push_str(&String::from_utf8_lossy(t.as_ref()));
                }
            }
            Event::GeneralRef(r) => scanner.general_ref(&reader, &r)?,
            Event::DocType(doctype) => {
                if String::from_utf8_lossy(doctype.as_ref()).contains("<!ENTITY") {
                    return Err(scanner.err_at(
                        &reader,
                        "no DTD entity declarations (<!ENTITY ...> is not supported, entities are never expanded)"
                            .to_string(),
                    ));
                }
            }
            Event::Eof => {
                if scanner.depth > 0 {
                    return Err(scanner.err_at(
                        &reader,
                        format!(
                            "well-formed XML (the file ends inside an element, {} still open: truncated?)",
                            scanner.depth
                        ),
                    ));
                }
                break;
            }
            _ => {}
        }
    }
    scanner.finish()
}

/// The state of the streaming pass ([`scan`]): the open elements, what is collected, and the
/// counts of what was skipped.
struct Scanner<'a> {
    source: &'a str,
    line_at: &'a dyn Fn(u64) -> usize,
    stack: Vec<Tag>,
    /// Depth inside an unknown element being skipped (0 = not skipping).
    skip_depth: usize,
    depth: usize,
    collected: Collected,
    skipped: BTreeMap<String, usize>,
    version: String,
    has_namespace: bool,
    seen_root: bool,
    text: String,
    point_kind: PointKind,
    point: GpxPoint,
    bad_times: usize,
    empty_ele: usize,
    sentinel_ele: usize,
    lossy_text: usize,
    /// The current route point's `gh:distance` (m) and `gh:time` (ms).
    gh: (Option<f64>, Option<f64>),
}

impl<'a> Scanner<'a> {
    fn new(source: &'a str, line_at: &'a dyn Fn(u64) -> usize) -> Scanner<'a> {
        Scanner {
            source,
            line_at,
            stack: Vec::new(),
            skip_depth: 0,
            depth: 0,
            collected: Collected::default(),
            skipped: BTreeMap::new(),
            version: String::new(),
            has_namespace: false,
            seen_root: false,
            text: String::new(),
            point_kind: PointKind::Trk,
            point: bare_point(0.0, 0.0),
            bad_times: 0,
            empty_ele: 0,
            sentinel_ele: 0,
            lossy_text: 0,
            gh: (None, None),
        }
    }

    fn err_at<R>(&self, reader: &quick_xml::NsReader<R>, what: String) -> Error {
        Error::input(self.source, format!("line {}", (self.line_at)(reader.buffer_position())), what)
    }

    /// Whether the text at hand belongs to an element whose content is read.
    fn wants_text(&self) -> bool {
        self.skip_depth == 0 && wants_text(self.stack.last())
    }

    /// A start tag: namespace and depth checks, then what the element means.
    fn start<R>(&mut self, reader: &quick_xml::NsReader<R>, start: &BytesStart) -> Result<()> {
        let ns = match reader.resolve_element(start.name()).0 {
            ResolveResult::Bound(n) if n.as_ref() == GPX10_NS || n.as_ref() == GPX11_NS => Ns::Gpx,
            ResolveResult::Bound(n) => Ns::Other(n.as_ref().to_vec()),
            ResolveResult::Unbound => Ns::Unbound,
            ResolveResult::Unknown(prefix) => Ns::Unknown(prefix),
        };
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err_at(reader, format!("elements nested at most {MAX_DEPTH} deep")));
        }
        if let Ns::Unknown(prefix) = &ns {
            return Err(self.err_at(
                reader,
                format!("a declared namespace prefix (\"{}\" is not bound)", String::from_utf8_lossy(prefix)),
            ));
        }
        // Attributes with unbound prefixes are namespace errors too.
        if start.attributes_raw().contains(&b':') {
            check_attribute_prefixes(reader, start).map_err(|what| self.err_at(reader, what))?;
        }
        if self.skip_depth > 0 {
            self.skip_depth += 1;
            return Ok(());
        }
        let tag = if !self.seen_root {
            Some(self.root(reader, start, &ns)?)
        } else if matches!(
            self.stack.last(),
            Some(Tag::RteExtensions | Tag::SegExtensions | Tag::OsmandRoute | Tag::OsmandTypes)
        ) {
            match self.extension_child(reader, start, &ns)? {
                Some(tag) => Some(tag),
                // Skipped without a name (inside a route point's extensions).
                None if self.skip_depth > 0 => return Ok(()),
                None => None,
            }
        } else if !matches!(ns, Ns::Gpx | Ns::Unbound) {
            None
        } else {
            self.child(reader, start)?
        };
        match tag {
            Some(tag) => {
                self.text.clear();
                self.stack.push(tag);
            }
            None => {
                let qname = start.name();
                let name = String::from_utf8_lossy(qname.as_ref());
                match self.skipped.get_mut(name.as_ref()) {
                    Some(count) => *count += 1,
                    None => {
                        self.skipped.insert(name.into_owned(), 1);
                    }
                }
                self.skip_depth = 1;
            }
        }
        Ok(())
    }

    /// The root element: `<gpx>` in the GPX 1.0 / 1.1 namespace or none.
    fn root<R>(&mut self, reader: &quick_xml::NsReader<R>, start: &BytesStart, ns: &Ns) -> Result<Tag> {
        if start.local_name().as_ref() != b"gpx" {
            return Err(self.err_at(
                reader,
                format!("a <gpx> root element, found <{}>", String::from_utf8_lossy(start.name().as_ref())),
            ));
        }
        match ns {
            Ns::Gpx => self.has_namespace = true,
            Ns::Other(n) => {
                return Err(self.err_at(
                    reader,
                    format!("the GPX 1.0 or 1.1 namespace on <gpx>, found {}", String::from_utf8_lossy(n)),
                ));
            }
            _ => self.has_namespace = false,
        }
        self.seen_root = true;
        self.version = attribute(start, b"version").map_err(|what| self.err_at(reader, what))?.unwrap_or_default();
        Ok(Tag::Gpx)
    }

    /// An element inside the root: its meaning from its parent (`None`: skipped).
    fn child<R>(&mut self, reader: &quick_xml::NsReader<R>, start: &BytesStart) -> Result<Option<Tag>> {
        let local = start.local_name();
        let local = local.as_ref();
        let collected = &mut self.collected;
        Ok(match (self.stack.last().copied(), local) {
            (Some(Tag::Gpx), b"metadata") => Some(Tag::Metadata),
            (Some(Tag::Metadata), b"name") => Some(Tag::MetadataName),
            // GPX 1.0 has name directly under gpx.
            (Some(Tag::Gpx), b"name") => Some(Tag::MetadataName),
            (Some(Tag::Gpx), b"trk") => {
                collected.tracks.start_part();
                Some(Tag::Trk)
            }
            (Some(Tag::Gpx), b"rte") => {
                collected.routes.start_part();
                collected.routes.start_segment();
                Some(Tag::Rte)
            }
            (Some(Tag::Trk), b"trkseg") => {
                collected.tracks.start_segment();
                Some(Tag::Trkseg)
            }
            (Some(Tag::Trk | Tag::Rte), b"name") => Some(Tag::PartName),
            (Some(Tag::Trk | Tag::Rte), b"type") => Some(Tag::PartType),
            (Some(Tag::Trkseg), b"trkpt") | (Some(Tag::Rte), b"rtept") | (Some(Tag::Gpx), b"wpt") => {
                self.point_kind = match local {
                    b"trkpt" => PointKind::Trk,
                    b"rtept" => PointKind::Rte,
                    _ => PointKind::Wpt,
                };
                self.point = read_lat_lon(start).map_err(|what| self.err_at(reader, what))?;
                self.gh = (None, None);
                Some(Tag::Point)
            }
            (Some(Tag::Point), b"extensions") if self.point_kind == PointKind::Rte => {
                Some(self.route_point_extensions())
            }
            (Some(Tag::Trkseg), b"extensions") => Some(Tag::SegExtensions),
            (Some(Tag::Point), b"ele") => Some(Tag::Ele),
            (Some(Tag::Point), b"time") => Some(Tag::Time),
            (Some(Tag::Point), b"speed") => Some(Tag::Speed),
            (Some(Tag::Point | Tag::Trk | Tag::Rte | Tag::Metadata | Tag::Gpx), b"extensions") => None,
            (Some(Tag::Point | Tag::Trk | Tag::Rte | Tag::Metadata | Tag::Gpx | Tag::Trkseg), _) => Some(Tag::Other),
            _ => None,
        })
    }

    /// An end tag: the element's text goes where it belongs.
    fn end<R>(&mut self, reader: &quick_xml::NsReader<R>) -> Result<()> {
        self.depth = self.depth.saturating_sub(1);
        if self.skip_depth > 0 {
            self.skip_depth -= 1;
            return Ok(());
        }
        let Some(tag) = self.stack.pop() else { return Ok(()) };
        match tag {
            Tag::MetadataName => self.collected.metadata_name = Some(self.text.trim().to_string()),
            Tag::PartName | Tag::PartType => {
                let value = Some(self.text.trim().to_string());
                let part = match self.stack.last() {
                    Some(Tag::Trk) => self.collected.tracks.parts.last_mut(),
                    _ => self.collected.routes.parts.last_mut(),
                };
                if let Some(part) = part {
                    if tag == Tag::PartName {
                        part.name = value;
                    } else {
                        part.type_ = value;
                    }
                }
            }
            Tag::Ele => self.elevation(reader)?,
            Tag::Speed => {
                self.point.speed_mps = self
                    .text
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && (0.0..=MAX_DEVICE_SPEED_MPS).contains(v))
            }
            Tag::Time => match parse_time(self.text.trim()) {
                Some(t) => self.point.unix_time_s = Some(t),
                None => self.bad_times += 1,
            },
            Tag::GhDistance | Tag::GhTime => self.gh_value(reader, tag)?,
            Tag::Point => match self.point_kind {
                PointKind::Wpt => self.collected.waypoints += 1,
                PointKind::Trk => self.collected.tracks.push(self.point),
                PointKind::Rte => {
                    if self.gh != (None, None) {
                        self.push_instruction();
                    }
                    self.collected.routes.push(self.point)
                }
            },
            _ => {}
        }
        self.text.clear();
        Ok(())
    }

    /// `<ele>`: a number in metres; empty or a no-fix sentinel counts as missing.
    fn elevation<R>(&mut self, reader: &quick_xml::NsReader<R>) -> Result<()> {
        let value = self.text.trim();
        if value.is_empty() {
            self.empty_ele += 1;
            return Ok(());
        }
        match value.parse::<f64>() {
            Ok(e) if e.is_finite() && e.abs() < super::MAX_ABS_ELEVATION_M => self.point.elevation_m = Some(e),
            // Sentinels such as -32768 or 99999 for "no fix": missing.
            Ok(e) if e.is_finite() => self.sentinel_ele += 1,
            _ => {
                return Err(
                    self.err_at(reader, format!("<ele>{value}</ele>: expected an elevation in metres (a number)"))
                );
            }
        }
        Ok(())
    }

    /// A character or entity reference: predefined entities only (custom ones never expand).
    fn general_ref<R>(&mut self, reader: &quick_xml::NsReader<R>, r: &quick_xml::events::BytesRef) -> Result<()> {
        let resolved = if r.is_char_ref() {
            match r.resolve_char_ref() {
                Ok(Some(c)) => c.to_string(),
                _ => return Err(self.err_at(reader, "a valid character reference".to_string())),
            }
        } else {
            let name = r.decode().map_err(|err| self.err_at(reader, format!("UTF-8 text ({err})")))?;
            match quick_xml::escape::resolve_predefined_entity(&name) {
                Some(s) => s.to_string(),
                None => {
                    return Err(self.err_at(
                        reader,
                        format!(
                            "only the predefined XML entities (&{name}; is not one; custom entities are not expanded)"
                        ),
                    ));
                }
            }
        };
        if self.wants_text() {
            self.text.push_str(&resolved);
        }
        Ok(())
    }

    /// The pass's result, with the skipped counts.
    fn finish(self) -> Result<Scanned> {
        if !self.seen_root {
            return Err(Error::input(self.source, "", "a <gpx> root element (no element found)"));
        }
        let mut scanned = Scanned {
            version: if self.version.is_empty() { "1.1".to_string() } else { self.version },
            has_namespace: self.has_namespace,
            collected: self.collected,
            skipped: self.skipped,
        };
        for (count, what) in [
            (self.bad_times, "time (unparsable)"),
            (self.empty_ele, "ele (empty)"),
            (self.lossy_text, "text (not UTF-8, kept lossily)"),
            (self.sentinel_ele, "ele (beyond +-20 km: no-fix sentinel)"),
        ] {
            if count > 0 {
                *scanned.skipped.entry(what.to_string()).or_insert(0) += count;
            }
        }
        Ok(scanned)
    }
}

fn wants_text(tag: Option<&Tag>) -> bool {
    matches!(
        tag,
        Some(
            Tag::MetadataName
                | Tag::PartName
                | Tag::PartType
                | Tag::Ele
                | Tag::Time
                | Tag::Speed
                | Tag::GhDistance
                | Tag::GhTime
        )
    )
}

fn check_attribute_prefixes<R>(reader: &quick_xml::NsReader<R>, start: &BytesStart) -> std::result::Result<(), String> {
    for attr in start.attributes().with_checks(true) {
        let attr = attr.map_err(|err| format!("well-formed attributes ({err})"))?;
        let key = attr.key;
        if key.as_namespace_binding().is_some() {
            continue;
        }
        if let (ResolveResult::Unknown(prefix), _) = reader.resolve_attribute(key) {
            return Err(format!("a declared namespace prefix ({} is not bound)", crate::text::quote_bytes(&prefix)));
        }
    }
    Ok(())
}

/// An attribute's value, unescaped (unknown entities are an error).
fn attribute(start: &BytesStart, name: &[u8]) -> std::result::Result<Option<String>, String> {
    for attr in start.attributes().with_checks(true) {
        let attr = attr.map_err(|err| format!("well-formed attributes ({err})"))?;
        if attr.key.local_name().as_ref() == name && attr.key.prefix().is_none() {
            let value = attr.unescape_value().map_err(|err| {
                format!("attribute {} without unknown entities ({err})", String::from_utf8_lossy(name))
            })?;
            return Ok(Some(value.into_owned()));
        }
    }
    Ok(None)
}

fn read_lat_lon(start: &BytesStart) -> std::result::Result<GpxPoint, String> {
    let element = || crate::text::bounded(&String::from_utf8_lossy(start.name().as_ref()), 80).into_owned();
    let (mut lat, mut lon) = (None, None);
    for attr in start.attributes().with_checks(true) {
        let attr = attr.map_err(|err| format!("well-formed attributes ({err})"))?;
        if attr.key.prefix().is_some() {
            continue;
        }
        let (slot, name, limit) = match attr.key.local_name().as_ref() {
            b"lat" => (&mut lat, "lat", 90.0),
            b"lon" => (&mut lon, "lon", 180.0),
            _ => continue,
        };
        let text = attr.unescape_value().map_err(|err| format!("attribute {name} without unknown entities ({err})"))?;
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v.abs() <= limit => *slot = Some(v),
            _ => {
                return Err(format!(
                    "<{}> {name}={}: expected a number in [-{limit}, {limit}] degrees",
                    element(),
                    crate::text::quote(&text)
                ));
            }
        }
    }
    let missing =
        |name: &str| format!("<{}> without a {name} attribute: expected lat and lon on every point", element());
    Ok(bare_point(lat.ok_or_else(|| missing("lat"))?, lon.ok_or_else(|| missing("lon"))?))
}

/// xsd:dateTime (RFC 3339, or without an offset meaning UTC) -> s since the Unix epoch.
/// The common `YYYY-MM-DDThh:mm:ss[.f][Z|+hh:mm]` is parsed directly (it is on every point of
/// a 1 Hz log); anything else goes through the `time` crate.
fn parse_time(text: &str) -> Option<f64> {
    fast_time(text.as_bytes()).or_else(|| slow_time(text))
}

pub(crate) fn fast_time(b: &[u8]) -> Option<f64> {
    let digits = |r: std::ops::Range<usize>| -> Option<i64> {
        let part = b.get(r)?;
        let mut v = 0i64;
        for &c in part {
            if !c.is_ascii_digit() {
                return None;
            }
            v = v * 10 + (c - b'0') as i64;
        }
        Some(v)
    };
    if b.len() < 19 || b[4] != b'-' || b[7] != b'-' || b[10] != b'T' || b[13] != b':' || b[16] != b':' {
        return None;
    }
    let (y, mo, d) = (digits(0..4)?, digits(5..7)?, digits(8..10)?);
    let (h, mi, sec) = (digits(11..13)?, digits(14..16)?, digits(17..19)?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || sec > 60 {
        return None;
    }
    let mut i = 19;
    let mut frac = 0.0;
    if b.get(i) == Some(&b'.') {
        let start = i + 1;
        i = start;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i == start || i - start > 9 {
            return None;
        }
        frac = digits(start..i)? as f64 / 10f64.powi((i - start) as i32);
    }
    let offset_s = match b.get(i) {
        None => 0,
        Some(b'Z') if i + 1 == b.len() => 0,
        Some(&sign @ (b'+' | b'-')) if b.len() == i + 6 && b[i + 3] == b':' => {
            let v = digits(i + 1..i + 3)? * 3600 + digits(i + 4..i + 6)? * 60;
            if sign == b'+' { v } else { -v }
        }
        _ => return None,
    };
    // Days from the civil date (proleptic Gregorian).
    let (y2, m2) = if mo <= 2 { (y - 1, mo + 9) } else { (y, mo - 3) };
    let era = y2.div_euclid(400);
    let yoe = y2 - era * 400;
    let doy = (153 * m2 + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some((days * 86_400 + h * 3600 + mi * 60 + sec - offset_s) as f64 + frac)
}

fn slow_time(text: &str) -> Option<f64> {
    use time::format_description::well_known::{Iso8601, Rfc3339};
    if let Ok(t) = time::OffsetDateTime::parse(text, &Rfc3339) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    if let Ok(t) = time::OffsetDateTime::parse(text, &Iso8601::DEFAULT) {
        return Some(t.unix_timestamp_nanos() as f64 * 1e-9);
    }
    time::PrimitiveDateTime::parse(text, &Iso8601::DEFAULT)
        .ok()
        .map(|t| t.assume_utc().unix_timestamp_nanos() as f64 * 1e-9)
}

#[cfg(test)]
mod tests;
