//! OpenStreetMap road maps (`--osm`): the drivable ways and their nodes inside an area, from
//! `.osm.pbf` (the `osmpbf` crate) or `.osm` XML (quick-xml, the reader the GPX pass uses).
//!
//! One streaming pass: PBF blobs are read in order and decoded in parallel in small batches
//! (rayon), so a country extract of several hundred MB is read in bounded memory: only nodes
//! inside the area (the route's bounding box plus a margin) are kept, as sorted ids with
//! coordinates, and a way is kept where two or more consecutive nodes of it are inside. PBF files
//! are sorted nodes-before-ways (osmium and Geofabrik write them so; the `Sort.Type_then_ID`
//! feature): a node block after a way block is refused with the fix (`osmium sort`).
//!
//! Hostile files: osmpbf refuses blob headers over 64 KiB and stops inflating a blob at 32 MiB
//! (the format's limit), so a compression bomb costs 32 MiB per blob at most; anything the
//! decoder refuses is exit 2 naming the file.
//!
//! Map data © OpenStreetMap contributors, available under the Open Database License (ODbL).

use std::path::Path;

use rayon::prelude::*;

use crate::error::{Error, Result};

/// Blobs decoded in parallel per batch (bounds the memory of decoded blocks to a few dozen MB).
const BATCH_BLOBS: usize = 8;

/// A latitude/longitude box, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoBox {
    pub min_lat_deg: f64,
    pub min_lon_deg: f64,
    pub max_lat_deg: f64,
    pub max_lon_deg: f64,
}

impl GeoBox {
    /// The empty box (grows with [`GeoBox::include`]).
    pub fn empty() -> GeoBox {
        GeoBox {
            min_lat_deg: f64::INFINITY,
            min_lon_deg: f64::INFINITY,
            max_lat_deg: -f64::INFINITY,
            max_lon_deg: -f64::INFINITY,
        }
    }

    /// The box around the points.
    pub fn around(lat_deg: &[f64], lon_deg: &[f64]) -> GeoBox {
        let mut b = GeoBox::empty();
        for (&lat, &lon) in lat_deg.iter().zip(lon_deg) {
            b.include(lat, lon);
        }
        b
    }

    pub fn include(&mut self, lat_deg: f64, lon_deg: f64) {
        self.min_lat_deg = self.min_lat_deg.min(lat_deg);
        self.max_lat_deg = self.max_lat_deg.max(lat_deg);
        self.min_lon_deg = self.min_lon_deg.min(lon_deg);
        self.max_lon_deg = self.max_lon_deg.max(lon_deg);
    }

    pub fn is_empty(&self) -> bool {
        !(self.min_lat_deg <= self.max_lat_deg && self.min_lon_deg <= self.max_lon_deg)
    }

    /// The box grown by `margin_m` on every side.
    pub fn grown(&self, margin_m: f64) -> GeoBox {
        let dlat = crate::units::m_to_deg_lat(margin_m);
        let mid = 0.5 * (self.min_lat_deg + self.max_lat_deg);
        let dlon = crate::units::m_to_deg_lon(margin_m, mid.abs().min(89.0));
        GeoBox {
            min_lat_deg: self.min_lat_deg - dlat,
            min_lon_deg: self.min_lon_deg - dlon,
            max_lat_deg: self.max_lat_deg + dlat,
            max_lon_deg: self.max_lon_deg + dlon,
        }
    }

    pub fn contains(&self, lat_deg: f64, lon_deg: f64) -> bool {
        lat_deg >= self.min_lat_deg
            && lat_deg <= self.max_lat_deg
            && lon_deg >= self.min_lon_deg
            && lon_deg <= self.max_lon_deg
    }

    /// `lat 60.1-60.2, lon 24.9-25.0` for messages.
    pub fn describe(&self) -> String {
        if self.is_empty() {
            return "no nodes".to_string();
        }
        format!(
            "lat {:.4} to {:.4}, lon {:.4} to {:.4}",
            self.min_lat_deg, self.max_lat_deg, self.min_lon_deg, self.max_lon_deg
        )
    }
}

/// What a node tells a driver (`highway=traffic_signals`, `highway=stop`, `highway=give_way`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NodeControl {
    #[default]
    None,
    TrafficSignals,
    Stop,
    GiveWay,
}

impl NodeControl {
    fn from_highway(value: &str) -> NodeControl {
        match value {
            "traffic_signals" => NodeControl::TrafficSignals,
            "stop" => NodeControl::Stop,
            "give_way" => NodeControl::GiveWay,
            _ => NodeControl::None,
        }
    }
}

/// Direction a way may be driven in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Oneway {
    Both,
    /// Only in the order of its nodes.
    Forward,
    /// Only against the order of its nodes (`oneway=-1`).
    Backward,
}

/// A drivable way (or the part of it inside the area).
#[derive(Debug, Clone, PartialEq)]
pub struct RoadWay {
    pub id: i64,
    /// The `highway=*` value (`motorway`, `primary_link`, `residential`, ...).
    pub highway: String,
    /// `maxspeed` as tagged (`50`, `30 mph`, `DE:urban`, `none`, `walk`), else `maxspeed:type`
    /// or `source:maxspeed` or `zone:maxspeed` (implicit limits).
    pub maxspeed: Option<String>,
    pub oneway: Oneway,
    /// `junction=roundabout` (or `circular`).
    pub roundabout: bool,
    pub name: Option<String>,
    /// Indices into the map's node arrays, in way order.
    pub nodes: Vec<u32>,
}

/// The road network of an area.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadMap {
    /// The file as given.
    pub source: String,
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    pub control: Vec<NodeControl>,
    pub ways: Vec<RoadWay>,
    /// The box of every node in the file (or the header's box): what the map covers.
    pub file_bounds: GeoBox,
    /// The area asked for.
    pub area: GeoBox,
}

/// `highway=*` values a car drives on (the street classes' OSM words, issue 33's mapping);
/// paths, tracks, footways, construction and the like are not roads for a car.
pub fn is_drivable(highway: &str) -> bool {
    matches!(
        highway,
        "motorway"
            | "motorway_link"
            | "trunk"
            | "trunk_link"
            | "primary"
            | "primary_link"
            | "secondary"
            | "secondary_link"
            | "tertiary"
            | "tertiary_link"
            | "unclassified"
            | "residential"
            | "living_street"
            | "service"
            | "road"
    )
}

/// The tags of one way as read (borrowed from the block or owned from XML).
#[derive(Debug, Default, Clone)]
struct WayTags {
    highway: Option<String>,
    maxspeed: Option<String>,
    implicit_maxspeed: Option<String>,
    oneway: Option<String>,
    junction: Option<String>,
    name: Option<String>,
    closed_to_cars: bool,
    area: bool,
}

impl WayTags {
    fn take(&mut self, key: &str, value: &str) {
        match key {
            "highway" => self.highway = Some(value.to_string()),
            "maxspeed" => self.maxspeed = Some(value.to_string()),
            "maxspeed:type" | "source:maxspeed" | "zone:maxspeed" if self.implicit_maxspeed.is_none() => {
                self.implicit_maxspeed = Some(value.to_string())
            }
            "oneway" => self.oneway = Some(value.to_string()),
            "junction" => self.junction = Some(value.to_string()),
            "name" => self.name = Some(value.to_string()),
            "area" => self.area = value == "yes",
            "access" | "motor_vehicle" | "motorcar" => {
                if matches!(value, "no" | "private") {
                    self.closed_to_cars = true;
                } else if key != "access" && matches!(value, "yes" | "designated" | "destination" | "permissive") {
                    self.closed_to_cars = false;
                }
            }
            _ => {}
        }
    }

    fn keep(&self) -> bool {
        self.highway.as_deref().is_some_and(is_drivable) && !self.closed_to_cars && !self.area
    }

    fn oneway(&self) -> Oneway {
        let roundabout = self.roundabout();
        let motorway = matches!(self.highway.as_deref(), Some("motorway"));
        match self.oneway.as_deref() {
            Some("yes" | "true" | "1") => Oneway::Forward,
            Some("-1" | "reverse") => Oneway::Backward,
            Some("no" | "false" | "0") => Oneway::Both,
            // Implied one-way: roundabouts and motorways (OSM wiki, Key:oneway).
            _ if roundabout || motorway => Oneway::Forward,
            _ => Oneway::Both,
        }
    }

    fn roundabout(&self) -> bool {
        matches!(self.junction.as_deref(), Some("roundabout" | "circular"))
    }
}

/// A way as read, before its nodes are looked up.
struct RawWay {
    id: i64,
    tags: WayTags,
    refs: Vec<i64>,
}

/// What one block gave: nodes inside the area (id, lat, lon, control) and drivable ways.
struct BlockContent {
    nodes: Vec<(i64, f64, f64, NodeControl)>,
    ways: Vec<RawWay>,
    /// The header's box (header blocks only).
    header_bounds: Option<GeoBox>,
    /// The box of every node of the block, inside the area or not.
    node_bounds: GeoBox,
}

/// Builds the map while blocks arrive in file order.
struct Collector {
    source: String,
    area: GeoBox,
    ids: Vec<i64>,
    lat: Vec<f64>,
    lon: Vec<f64>,
    control: Vec<NodeControl>,
    ways: Vec<(RawWay, Vec<u32>)>,
    seen_way: bool,
    sorted: bool,
    file_bounds: GeoBox,
}

impl Collector {
    fn new(source: &str, area: GeoBox) -> Collector {
        Collector {
            source: source.to_string(),
            area,
            ids: Vec::new(),
            lat: Vec::new(),
            lon: Vec::new(),
            control: Vec::new(),
            ways: Vec::new(),
            seen_way: false,
            sorted: true,
            file_bounds: GeoBox::empty(),
        }
    }

    fn add_nodes(&mut self, nodes: Vec<(i64, f64, f64, NodeControl)>, pbf: bool) -> Result<()> {
        if self.seen_way && !nodes.is_empty() && pbf {
            return Err(Error::input(
                &self.source,
                "node blocks",
                "a PBF file sorted nodes before ways (as osmium and Geofabrik write them; `osmium sort` fixes it)",
            ));
        }
        for (id, lat, lon, control) in nodes {
            if self.ids.last().is_some_and(|&last| id <= last) {
                self.sorted = false;
            }
            self.ids.push(id);
            self.lat.push(lat);
            self.lon.push(lon);
            self.control.push(control);
        }
        Ok(())
    }

    /// Sorts the node arrays by id once (XML files may be in any order); duplicates keep the first.
    fn sort_nodes(&mut self) {
        if self.sorted {
            return;
        }
        let mut order: Vec<usize> = (0..self.ids.len()).collect();
        order.sort_by_key(|&k| self.ids[k]);
        order.dedup_by_key(|k| self.ids[*k]);
        self.ids = order.iter().map(|&k| self.ids[k]).collect();
        self.lat = order.iter().map(|&k| self.lat[k]).collect();
        self.lon = order.iter().map(|&k| self.lon[k]).collect();
        self.control = order.iter().map(|&k| self.control[k]).collect();
        self.sorted = true;
    }

    /// Keeps the runs of two or more consecutive nodes inside the area, each as a way piece.
    fn add_ways(&mut self, ways: Vec<RawWay>) {
        if !ways.is_empty() && !self.seen_way {
            self.seen_way = true;
            self.sort_nodes();
        }
        for way in ways {
            let mut run: Vec<u32> = Vec::new();
            for r in &way.refs {
                match self.ids.binary_search(r) {
                    Ok(k) => run.push(k as u32),
                    Err(_) => {
                        if run.len() >= 2 {
                            self.ways.push((
                                RawWay { id: way.id, tags: way.tags.clone(), refs: Vec::new() },
                                std::mem::take(&mut run),
                            ));
                        }
                        run.clear();
                    }
                }
            }
            if run.len() >= 2 {
                self.ways.push((RawWay { id: way.id, tags: way.tags, refs: Vec::new() }, run));
            }
        }
    }

    /// The map with only the nodes its ways use.
    fn finish(mut self) -> RoadMap {
        self.sort_nodes();
        let mut remap = vec![u32::MAX; self.ids.len()];
        let (mut lat, mut lon, mut control) = (Vec::new(), Vec::new(), Vec::new());
        let mut ways = Vec::with_capacity(self.ways.len());
        for (raw, nodes) in self.ways {
            let nodes: Vec<u32> = nodes
                .into_iter()
                .map(|k| {
                    let k = k as usize;
                    if remap[k] == u32::MAX {
                        remap[k] = lat.len() as u32;
                        lat.push(self.lat[k]);
                        lon.push(self.lon[k]);
                        control.push(self.control[k]);
                    }
                    remap[k]
                })
                .collect();
            ways.push(RoadWay {
                id: raw.id,
                oneway: raw.tags.oneway(),
                roundabout: raw.tags.roundabout(),
                highway: raw.tags.highway.clone().unwrap_or_default(),
                maxspeed: raw.tags.maxspeed.clone().or(raw.tags.implicit_maxspeed.clone()),
                name: raw.tags.name.clone(),
                nodes,
            });
        }
        RoadMap {
            source: self.source,
            lat_deg: lat,
            lon_deg: lon,
            control,
            ways,
            file_bounds: self.file_bounds,
            area: self.area,
        }
    }
}

/// Reads the drivable roads of `area` from an `.osm.pbf` or `.osm` file (by content: XML
/// starts with `<`). Exit 2 naming the file for anything that is not a readable map.
pub fn read_road_map(path: &Path, area: &GeoBox) -> Result<RoadMap> {
    let source = path.display().to_string();
    crate::input_file::check_regular_file_up_to(path, crate::limits::MAX_STREAMED_FILE_BYTES)?;
    let mut head = [0u8; 64];
    let n = {
        use std::io::Read;
        let mut f =
            std::fs::File::open(path).map_err(|e| Error::input(&source, "", format!("a readable map file ({e})")))?;
        f.read(&mut head).map_err(|e| Error::input(&source, "", format!("a readable map file ({e})")))?
    };
    let text = head[..n]
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .is_some_and(|k| head[k] == b'<' || head[k..].starts_with(&[0xEF, 0xBB, 0xBF]));
    if text { read_xml(path, &source, area) } else { read_pbf(path, &source, area) }
}

fn pbf_error(source: &str, err: osmpbf::Error) -> Error {
    Error::input(source, "", format!("an OpenStreetMap PBF file ({})", crate::text::quote(&err.to_string())))
}

fn read_pbf(path: &Path, source: &str, area: &GeoBox) -> Result<RoadMap> {
    let reader = osmpbf::BlobReader::from_path(path).map_err(|e| pbf_error(source, e))?;
    let mut collector = Collector::new(source, *area);
    let mut batch: Vec<osmpbf::Blob> = Vec::with_capacity(BATCH_BLOBS);
    let mut blobs = reader.into_iter();
    let mut header_seen = false;
    let mut header_bounds = None;
    loop {
        batch.clear();
        for blob in blobs.by_ref().take(BATCH_BLOBS) {
            batch.push(blob.map_err(|e| pbf_error(source, e))?);
        }
        if batch.is_empty() {
            break;
        }
        let contents: Vec<Result<BlockContent>> =
            batch.par_iter().map(|blob| decode_blob(blob, area, source)).collect();
        for content in contents {
            let content = content?;
            if let Some(b) = content.header_bounds {
                header_seen = true;
                header_bounds = Some(b);
            }
            if !content.node_bounds.is_empty() {
                collector.file_bounds.include(content.node_bounds.min_lat_deg, content.node_bounds.min_lon_deg);
                collector.file_bounds.include(content.node_bounds.max_lat_deg, content.node_bounds.max_lon_deg);
            }
            collector.add_nodes(content.nodes, true)?;
            collector.add_ways(content.ways);
        }
    }
    if !header_seen && collector.ids.is_empty() && collector.ways.is_empty() {
        return Err(Error::input(source, "", "an OpenStreetMap PBF file (no OSMHeader block)"));
    }
    if collector.file_bounds.is_empty()
        && let Some(b) = header_bounds
    {
        collector.file_bounds = b;
    }
    Ok(collector.finish())
}

/// A node of a block: widens the block's box, kept (with its control) when inside the area.
fn keep_node<'a>(
    out: &mut BlockContent,
    bounds: &mut GeoBox,
    area: &GeoBox,
    (id, lat, lon): (i64, f64, f64),
    highway: impl FnOnce() -> Option<&'a str>,
) {
    bounds.include(lat, lon);
    if area.contains(lat, lon) {
        let control = highway().map(NodeControl::from_highway).unwrap_or_default();
        out.nodes.push((id, lat, lon, control));
    }
}

/// Decodes one blob: the header's box, or the block's nodes inside the area and drivable ways.
fn decode_blob(blob: &osmpbf::Blob, area: &GeoBox, source: &str) -> Result<BlockContent> {
    let mut out =
        BlockContent { nodes: Vec::new(), ways: Vec::new(), header_bounds: None, node_bounds: GeoBox::empty() };
    match blob.decode().map_err(|e| pbf_error(source, e))? {
        osmpbf::BlobDecode::OsmHeader(header) => {
            let features = header.required_features();
            if let Some(f) = features
                .iter()
                .find(|f| !matches!(f.as_str(), "OsmSchema-V0.6" | "DenseNodes" | "HistoricalInformation"))
            {
                return Err(Error::input(
                    source,
                    "OSMHeader",
                    format!("a PBF file without required feature {}", crate::text::quote(f)),
                ));
            }
            out.header_bounds = header.bbox().map(|b| GeoBox {
                min_lat_deg: b.bottom,
                min_lon_deg: b.left,
                max_lat_deg: b.top,
                max_lon_deg: b.right,
            });
        }
        osmpbf::BlobDecode::OsmData(block) => {
            let mut bounds = GeoBox::empty();
            block.for_each_element(|element| match element {
                osmpbf::Element::DenseNode(node) => {
                    let highway = || node.tags().find(|(k, _)| *k == "highway").map(|(_, v)| v);
                    keep_node(&mut out, &mut bounds, area, (node.id(), node.lat(), node.lon()), highway);
                }
                osmpbf::Element::Node(node) => {
                    let highway = || node.tags().find(|(k, _)| *k == "highway").map(|(_, v)| v);
                    keep_node(&mut out, &mut bounds, area, (node.id(), node.lat(), node.lon()), highway);
                }
                osmpbf::Element::Way(way) => {
                    let mut tags = WayTags::default();
                    for (k, v) in way.tags() {
                        tags.take(k, v);
                    }
                    if tags.keep() {
                        out.ways.push(RawWay { id: way.id(), tags, refs: way.refs().collect() });
                    }
                }
                osmpbf::Element::Relation(_) => {}
            });
            out.node_bounds = bounds;
        }
        osmpbf::BlobDecode::Unknown(_) => {}
    }
    Ok(out)
}

fn xml_error(source: &str, position: u64, what: impl std::fmt::Display) -> Error {
    Error::input(source, format!("byte {position}"), format!("OpenStreetMap XML ({what})"))
}

/// The unescaped value of attribute `name`.
fn xml_attr(e: &quick_xml::events::BytesStart<'_>, name: &[u8]) -> Option<String> {
    e.attributes().flatten().find(|a| a.key.as_ref() == name).and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

/// A finite number in attribute `name`, else exit 2 naming it.
fn xml_number(e: &quick_xml::events::BytesStart<'_>, name: &[u8], source: &str, position: u64) -> Result<f64> {
    xml_attr(e, name)
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .ok_or_else(|| xml_error(source, position, format!("a number in attribute {}", String::from_utf8_lossy(name))))
}

/// `.osm` XML: `<node id lat lon>` with `<tag k v>`, `<way id>` with `<nd ref>` and `<tag>`.
fn read_xml(path: &Path, source: &str, area: &GeoBox) -> Result<RoadMap> {
    use quick_xml::events::Event;
    let file = std::fs::File::open(path).map_err(|e| Error::input(source, "", format!("a readable map file ({e})")))?;
    let mut reader = quick_xml::Reader::from_reader(std::io::BufReader::new(file));
    let mut pass = XmlPass {
        source,
        area: *area,
        collector: Collector::new(source, *area),
        node: None,
        way: None,
        nodes: Vec::new(),
        ways: Vec::new(),
    };
    let mut buf = Vec::new();
    let mut depth = 0usize;
    loop {
        let position = reader.buffer_position();
        let event = reader.read_event_into(&mut buf).map_err(|e| xml_error(source, position, e))?;
        match &event {
            Event::Start(e) | Event::Empty(e) => {
                let empty = matches!(event, Event::Empty(_));
                depth += usize::from(!empty);
                if depth > 64 {
                    return Err(xml_error(source, position, "elements nested at most 64 deep"));
                }
                pass.start(e, empty, position)?;
            }
            Event::End(e) => {
                depth = depth.saturating_sub(1);
                pass.end(e.name().as_ref());
            }
            Event::Eof => break,
            _ => {}
        }
        buf.clear();
    }
    let XmlPass { mut collector, nodes, ways, .. } = pass;
    collector.add_nodes(nodes, false)?; // XML may list ways before nodes: all nodes first
    collector.add_ways(ways);
    Ok(collector.finish())
}

/// The state of the `.osm` XML pass: the open node or way and what was collected.
struct XmlPass<'a> {
    source: &'a str,
    area: GeoBox,
    collector: Collector,
    node: Option<(i64, f64, f64, NodeControl)>,
    way: Option<RawWay>,
    nodes: Vec<(i64, f64, f64, NodeControl)>,
    ways: Vec<RawWay>,
}

impl XmlPass<'_> {
    /// An opening (or self-closing) element: `node`, `way`, `nd`, `tag`, `bounds`.
    fn start(&mut self, e: &quick_xml::events::BytesStart<'_>, empty: bool, position: u64) -> Result<()> {
        let number = |name: &[u8]| xml_number(e, name, self.source, position);
        match e.name().as_ref() {
            b"node" => {
                let id = number(b"id")? as i64;
                let (lat, lon) = (number(b"lat")?, number(b"lon")?);
                if !((-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon)) {
                    return Err(xml_error(self.source, position, "lat in [-90, 90] and lon in [-180, 180]"));
                }
                self.collector.file_bounds.include(lat, lon);
                let n = (id, lat, lon, NodeControl::None);
                match empty {
                    true if self.area.contains(lat, lon) => self.nodes.push(n),
                    true => {}
                    false => self.node = Some(n),
                }
            }
            // A self-closing way has no nodes: nothing to keep.
            b"way" if !empty => {
                self.way = Some(RawWay { id: number(b"id")? as i64, tags: WayTags::default(), refs: Vec::new() });
            }
            b"nd" => {
                if let Some(w) = self.way.as_mut() {
                    w.refs.push(number(b"ref")? as i64);
                }
            }
            b"tag" => {
                let (k, v) = (xml_attr(e, b"k").unwrap_or_default(), xml_attr(e, b"v").unwrap_or_default());
                if let Some(n) = self.node.as_mut()
                    && k == "highway"
                {
                    n.3 = NodeControl::from_highway(&v);
                }
                if let Some(w) = self.way.as_mut() {
                    w.tags.take(&k, &v);
                }
            }
            b"bounds" => {
                if let (Ok(a), Ok(b), Ok(c), Ok(d)) =
                    (number(b"minlat"), number(b"minlon"), number(b"maxlat"), number(b"maxlon"))
                {
                    self.collector.file_bounds.include(a, b);
                    self.collector.file_bounds.include(c, d);
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// A closing element: a finished node inside the area or a drivable way is kept.
    fn end(&mut self, name: &[u8]) {
        match name {
            b"node" => {
                if let Some(n) = self.node.take()
                    && self.area.contains(n.1, n.2)
                {
                    self.nodes.push(n);
                }
            }
            b"way" => {
                if let Some(w) = self.way.take()
                    && w.tags.keep()
                {
                    self.ways.push(w);
                }
            }
            _ => {}
        }
    }
}
