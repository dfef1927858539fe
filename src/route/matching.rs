//! Map matching (issue 33): the roads a route follows, by a hidden-Markov model as navigation
//! engines do it (Newson & Krumm, "Hidden Markov Map Matching Through Noise and Sparseness",
//! ACM SIGSPATIAL 2009).
//!
//! - States: for each route point, candidate positions on the road segments within
//!   [`MatchOptions::search_radius_m`] (found in an R-tree of segments, `rstar`), the nearest
//!   one per way, at most [`MatchOptions::max_candidates`].
//! - Emission: a Gaussian of the point's distance to the candidate, sigma
//!   [`MatchOptions::gps_sigma_m`].
//! - Transition: exponential in |route distance - great-circle distance| between consecutive
//!   points' candidates, scale [`MatchOptions::transition_beta_m`]: the road path between two
//!   candidates (Dijkstra over the way graph, one-way streets respected, bounded by
//!   [`MatchOptions::max_detour_factor`]) must be about as long as the straight line, so a
//!   parallel road 40 m away loses to the one whose path the points follow.
//! - Viterbi gives the most likely sequence; the path between chosen candidates is the road's
//!   (sparse planned routes get the road's length, not the straight line's).
//! - Breaks: a point with no road within the radius, or no road path to the next point (first
//!   tried with one-way streets respected, then without: "where a route allows it"), ends a
//!   chain; the route between chains is kept as it is and counted as unmatched.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rstar::{AABB, RTree, primitives::GeomWithData, primitives::Line};

use crate::ingest::osm::{NodeControl, Oneway, RoadMap};

/// Matcher parameters (stated defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchOptions {
    /// Standard deviation of a point's distance to its road, m (Newson & Krumm measured 4.07 m
    /// for their receiver; phones in cities show 5-10 m: 10 m keeps both).
    pub gps_sigma_m: f64,
    /// Roads further than this from a point are no candidates, m.
    pub search_radius_m: f64,
    /// Candidates per point (nearest first, one per way).
    pub max_candidates: usize,
    /// Scale of the transition's exponential, m (Newson & Krumm's beta; larger accepts
    /// route paths that differ more from the straight line between points).
    pub transition_beta_m: f64,
    /// The road path between two points may be this many times their straight distance ...
    pub max_detour_factor: f64,
    /// ... plus this, m.
    pub detour_slack_m: f64,
    /// Points closer than this to the last kept one are skipped (noise at standstill), m.
    pub min_point_spacing_m: f64,
}

impl Default for MatchOptions {
    fn default() -> Self {
        MatchOptions {
            gps_sigma_m: 10.0,
            search_radius_m: 50.0,
            max_candidates: 8,
            transition_beta_m: 30.0,
            max_detour_factor: 3.0,
            detour_slack_m: 300.0,
            min_point_spacing_m: 5.0,
        }
    }
}

/// One road segment between two map nodes (both directions share it).
#[derive(Debug, Clone, Copy)]
struct Segment {
    from: u32,
    to: u32,
    way: u32,
    length_m: f64,
    forward: bool,
    backward: bool,
}

/// The map as a graph with a segment index.
pub struct RoadGraph<'a> {
    map: &'a RoadMap,
    segments: Vec<Segment>,
    /// CSR adjacency: node -> segment indices touching it.
    first: Vec<u32>,
    touching: Vec<u32>,
    tree: RTree<GeomWithData<Line<[f64; 2]>, u32>>,
    lat0_cos: f64,
}

/// Local chart of the whole map (x east, y north, m): for the R-tree only; distances that
/// count are computed in each point's own chart.
fn chart(lat: f64, lon: f64, cos0: f64) -> [f64; 2] {
    let k = crate::units::EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
    [lon * cos0 * k, lat * k]
}

fn haversine_m(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let dp = p2 - p1;
    let dl = (lon2 - lon1).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * crate::units::EARTH_RADIUS_M * a.sqrt().min(1.0).asin()
}

impl<'a> RoadGraph<'a> {
    pub fn new(map: &'a RoadMap) -> RoadGraph<'a> {
        let mid_lat = if map.lat_deg.is_empty() { 0.0 } else { 0.5 * (map.area.min_lat_deg + map.area.max_lat_deg) };
        let cos0 = mid_lat.to_radians().cos().max(1e-6);
        let mut segments = Vec::new();
        for (w, way) in map.ways.iter().enumerate() {
            let (forward, backward) = match way.oneway {
                Oneway::Both => (true, true),
                Oneway::Forward => (true, false),
                Oneway::Backward => (false, true),
            };
            for pair in way.nodes.windows(2) {
                let (a, b) = (pair[0] as usize, pair[1] as usize);
                if a == b {
                    continue;
                }
                let length_m = haversine_m(map.lat_deg[a], map.lon_deg[a], map.lat_deg[b], map.lon_deg[b]);
                segments.push(Segment { from: pair[0], to: pair[1], way: w as u32, length_m, forward, backward });
            }
        }
        let n = map.lat_deg.len();
        let mut count = vec![0u32; n + 1];
        for s in &segments {
            count[s.from as usize + 1] += 1;
            count[s.to as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut touching = vec![0u32; segments.len() * 2];
        for (i, s) in segments.iter().enumerate() {
            for node in [s.from, s.to] {
                touching[fill[node as usize] as usize] = i as u32;
                fill[node as usize] += 1;
            }
        }
        let lines: Vec<GeomWithData<Line<[f64; 2]>, u32>> = segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let (a, b) = (s.from as usize, s.to as usize);
                GeomWithData::new(
                    Line::new(chart(map.lat_deg[a], map.lon_deg[a], cos0), chart(map.lat_deg[b], map.lon_deg[b], cos0)),
                    i as u32,
                )
            })
            .collect();
        RoadGraph { map, segments, first: count, touching, tree: RTree::bulk_load(lines), lat0_cos: cos0 }
    }

    /// Candidates of a point: the nearest position on each way within `radius_m`, nearest first.
    fn candidates(&self, lat: f64, lon: f64, options: &MatchOptions, out: &mut Vec<Candidate>) {
        out.clear();
        let p = chart(lat, lon, self.lat0_cos);
        // The chart's x scale is exact at the map's middle latitude only: widen the query box.
        let scale = (lat.to_radians().cos() / self.lat0_cos).max(1e-6);
        let r = options.search_radius_m * (1.0 / scale).max(1.0) * 1.05;
        let query = AABB::from_corners(
            [p[0] - r, p[1] - options.search_radius_m * 1.05],
            [p[0] + r, p[1] + options.search_radius_m * 1.05],
        );
        let cos_p = lat.to_radians().cos();
        let local = |la: f64, lo: f64| -> (f64, f64) {
            let k = crate::units::EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
            ((lo - lon) * cos_p * k, (la - lat) * k)
        };
        for line in self.tree.locate_in_envelope_intersecting(&query) {
            let s = &self.segments[line.data as usize];
            let (a, b) = (s.from as usize, s.to as usize);
            let pa = local(self.map.lat_deg[a], self.map.lon_deg[a]);
            let pb = local(self.map.lat_deg[b], self.map.lon_deg[b]);
            let (dx, dy) = (pb.0 - pa.0, pb.1 - pa.1);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 { (-(pa.0 * dx + pa.1 * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let (cx, cy) = (pa.0 + t * dx, pa.1 + t * dy);
            let d = (cx * cx + cy * cy).sqrt();
            if d > options.search_radius_m {
                continue;
            }
            match out.iter_mut().find(|c| self.segments[c.segment as usize].way == s.way) {
                Some(c) if c.distance_m <= d => {}
                Some(c) => *c = Candidate { segment: line.data, t, distance_m: d },
                None => out.push(Candidate { segment: line.data, t, distance_m: d }),
            }
        }
        out.sort_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
        out.truncate(options.max_candidates);
    }

    fn position(&self, c: &Candidate) -> (f64, f64) {
        let s = &self.segments[c.segment as usize];
        let (a, b) = (s.from as usize, s.to as usize);
        let m = self.map;
        (m.lat_deg[a] + c.t * (m.lat_deg[b] - m.lat_deg[a]), m.lon_deg[a] + c.t * (m.lon_deg[b] - m.lon_deg[a]))
    }
}

impl RoadGraph<'_> {
    /// The map node nearest a point (within `radius_m`), for building test drives.
    pub fn nearest_node(&self, lat: f64, lon: f64, radius_m: f64) -> Option<u32> {
        let options = MatchOptions { search_radius_m: radius_m, ..MatchOptions::default() };
        let mut cands = Vec::new();
        self.candidates(lat, lon, &options, &mut cands);
        let c = cands.first()?;
        let s = self.segments[c.segment as usize];
        Some(if c.t < 0.5 { s.from } else { s.to })
    }

    /// The shortest legal road path between two nodes: each node with the way that reached it
    /// (`None` for the first), or `None` when there is no path.
    pub fn shortest_path(&self, from: u32, to: u32) -> Option<Vec<(u32, Option<u32>)>> {
        let mut search = Search::new(self.map.lat_deg.len());
        search.relax(from, 0.0, u32::MAX);
        while let Some(HeapItem(d, node)) = search.heap.pop() {
            if d > search.dist[node as usize] {
                continue;
            }
            if node == to {
                break;
            }
            let (lo, hi) = (self.first[node as usize] as usize, self.first[node as usize + 1] as usize);
            for &si in &self.touching[lo..hi] {
                let e = self.segments[si as usize];
                let (next, allowed) = if e.from == node { (e.to, e.forward) } else { (e.from, e.backward) };
                if allowed {
                    search.relax(next, d + e.length_m, si);
                }
            }
        }
        if search.dist[to as usize].is_infinite() {
            return None;
        }
        let mut nodes = Vec::new();
        search.nodes_to(self, to, &mut nodes);
        Some(
            nodes
                .iter()
                .enumerate()
                .map(|(i, &n)| (n, (i > 0).then(|| self.segments[search.via[n as usize] as usize].way)))
                .collect(),
        )
    }
}

/// A position on a segment: fraction `t` from its `from` node.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    segment: u32,
    t: f64,
    distance_m: f64,
}

#[derive(Clone, Copy, PartialEq)]
struct HeapItem(f64, u32);
impl Eq for HeapItem {}
impl Ord for HeapItem {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(self.1.cmp(&other.1))
    }
}
impl PartialOrd for HeapItem {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Reusable Dijkstra state (nothing allocated per search once warm).
struct Search {
    dist: Vec<f64>,
    /// Segment by which a node was reached (u32::MAX for a seed).
    via: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<HeapItem>,
}

impl Search {
    fn new(nodes: usize) -> Search {
        Search {
            dist: vec![f64::INFINITY; nodes],
            via: vec![u32::MAX; nodes],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    fn reset(&mut self) {
        for &n in &self.touched {
            self.dist[n as usize] = f64::INFINITY;
            self.via[n as usize] = u32::MAX;
        }
        self.touched.clear();
        self.heap.clear();
    }

    fn relax(&mut self, node: u32, d: f64, via: u32) {
        let k = node as usize;
        if d < self.dist[k] {
            if self.dist[k].is_infinite() {
                self.touched.push(node);
            }
            self.dist[k] = d;
            self.via[k] = via;
            self.heap.push(HeapItem(d, node));
        }
    }

    /// Shortest road distances from `from` to every node within `cutoff_m`.
    fn run(&mut self, g: &RoadGraph<'_>, from: &Candidate, cutoff_m: f64, oneway: bool) {
        self.reset();
        let s = g.segments[from.segment as usize];
        if s.forward || !oneway {
            self.relax(s.to, (1.0 - from.t) * s.length_m, u32::MAX);
        }
        if s.backward || !oneway {
            self.relax(s.from, from.t * s.length_m, u32::MAX);
        }
        while let Some(HeapItem(d, node)) = self.heap.pop() {
            if d > self.dist[node as usize] {
                continue;
            }
            if d > cutoff_m {
                break;
            }
            let (lo, hi) = (g.first[node as usize] as usize, g.first[node as usize + 1] as usize);
            for &si in &g.touching[lo..hi] {
                let e = g.segments[si as usize];
                let (next, allowed) = if e.from == node { (e.to, e.forward) } else { (e.from, e.backward) };
                if allowed || !oneway {
                    self.relax(next, d + e.length_m, si);
                }
            }
        }
    }

    /// Road distance from the search's source candidate to `to` (after [`Search::run`]), and
    /// which end of `to`'s segment it arrives by (`None`: along the source's own segment).
    fn distance_to(&self, g: &RoadGraph<'_>, from: &Candidate, to: &Candidate, oneway: bool) -> (f64, Option<u32>) {
        let e = g.segments[to.segment as usize];
        let mut best = (f64::INFINITY, None);
        if from.segment == to.segment {
            if (e.forward || !oneway) && to.t >= from.t {
                best = ((to.t - from.t) * e.length_m, None);
            }
            if (e.backward || !oneway) && to.t <= from.t && (from.t - to.t) * e.length_m < best.0 {
                best = ((from.t - to.t) * e.length_m, None);
            }
        }
        if e.forward || !oneway {
            let d = self.dist[e.from as usize] + to.t * e.length_m;
            if d < best.0 {
                best = (d, Some(e.from));
            }
        }
        if e.backward || !oneway {
            let d = self.dist[e.to as usize] + (1.0 - to.t) * e.length_m;
            if d < best.0 {
                best = (d, Some(e.to));
            }
        }
        best
    }

    /// The nodes from the source to `end` (after [`Search::run`]), in driving order.
    fn nodes_to(&self, g: &RoadGraph<'_>, end: u32, out: &mut Vec<u32>) {
        let start = out.len();
        let mut node = end;
        out.push(node);
        while self.via[node as usize] != u32::MAX && out.len() - start <= g.segments.len() {
            let e = g.segments[self.via[node as usize] as usize];
            node = if e.to == node { e.from } else { e.to };
            out.push(node);
        }
        out[start..].reverse();
    }
}

/// The matched route: the road path through the matched points (and the route as given where
/// nothing matched), with the way driven on each segment and the controls passed.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchedPath {
    pub lat_deg: Vec<f64>,
    pub lon_deg: Vec<f64>,
    /// The input route's distance at each vertex, m (vertices between two matched points are
    /// spread over their distance in proportion to the road path).
    pub original_m: Vec<f64>,
    /// The map way driven from the previous vertex to this one (`None` at 0 and where unmatched).
    pub way: Vec<Option<u32>>,
    /// Controls at vertices: (vertex index, control).
    pub controls: Vec<(usize, NodeControl)>,
    /// Input points that had a road within the search radius.
    pub points_with_roads: usize,
    pub points: usize,
    /// Chains of consecutive matched points (1 = matched in one piece).
    pub chains: usize,
    /// Steps where one-way streets had to be ignored to find a path.
    pub oneway_ignored: usize,
}

/// One kept point of a chain with its candidates' Viterbi scores.
struct Step {
    point: usize,
    candidates: Vec<Candidate>,
    score: Vec<f64>,
    back: Vec<u16>,
}

/// Matches the points (`original_m` their distance along the input route) to the map.
pub fn match_points(
    graph: &RoadGraph<'_>,
    lat_deg: &[f64],
    lon_deg: &[f64],
    original_m: &[f64],
    options: &MatchOptions,
) -> MatchedPath {
    let n = lat_deg.len().min(lon_deg.len()).min(original_m.len());
    let mut search = Search::new(graph.map.lat_deg.len());
    let mut chains: Vec<Vec<Step>> = Vec::new();
    let mut chain: Vec<Step> = Vec::new();
    let mut cands = Vec::new();
    let mut with_roads = 0usize;
    let mut oneway_ignored = 0usize;
    let mut last_kept: Option<usize> = None;
    for k in 0..n {
        let is_last = k + 1 == n;
        if let Some(j) = last_kept
            && !is_last
            && haversine_m(lat_deg[j], lon_deg[j], lat_deg[k], lon_deg[k]) < options.min_point_spacing_m
        {
            continue;
        }
        graph.candidates(lat_deg[k], lon_deg[k], options, &mut cands);
        if cands.is_empty() {
            if !chain.is_empty() {
                chains.push(std::mem::take(&mut chain));
            }
            continue;
        }
        with_roads += 1;
        last_kept = Some(k);
        let emission: Vec<f64> = cands.iter().map(|c| -0.5 * (c.distance_m / options.gps_sigma_m).powi(2)).collect();
        let Some(prev) = chain.last() else {
            chain.push(Step { point: k, candidates: cands.clone(), score: emission, back: vec![0; cands.len()] });
            continue;
        };
        let gc = haversine_m(lat_deg[prev.point], lon_deg[prev.point], lat_deg[k], lon_deg[k]);
        let cutoff = gc * options.max_detour_factor + options.detour_slack_m;
        let mut step = transition(graph, &mut search, prev, &cands, &emission, gc, cutoff, options, true);
        if step.score.iter().all(|s| s.is_infinite()) {
            step = transition(graph, &mut search, prev, &cands, &emission, gc, cutoff, options, false);
            if step.score.iter().all(|s| s.is_infinite()) {
                chains.push(std::mem::take(&mut chain));
                chain.push(Step { point: k, candidates: cands.clone(), score: emission, back: vec![0; cands.len()] });
                continue;
            }
            oneway_ignored += 1;
        }
        step.point = k;
        chain.push(step);
    }
    if !chain.is_empty() {
        chains.push(chain);
    }
    assemble(graph, &mut search, &chains, lat_deg, lon_deg, original_m, n, with_roads, oneway_ignored, options)
}

/// One Viterbi step: the best predecessor of each candidate of the new point.
#[allow(clippy::too_many_arguments)]
fn transition(
    graph: &RoadGraph<'_>,
    search: &mut Search,
    prev: &Step,
    cands: &[Candidate],
    emission: &[f64],
    gc_m: f64,
    cutoff_m: f64,
    options: &MatchOptions,
    oneway: bool,
) -> Step {
    let mut score = vec![f64::NEG_INFINITY; cands.len()];
    let mut back = vec![0u16; cands.len()];
    for (i, from) in prev.candidates.iter().enumerate() {
        if prev.score[i].is_infinite() {
            continue;
        }
        search.run(graph, from, cutoff_m, oneway);
        for (j, to) in cands.iter().enumerate() {
            let (d, _) = search.distance_to(graph, from, to, oneway);
            if !(d <= cutoff_m) {
                continue;
            }
            let s = prev.score[i] - (d - gc_m).abs() / options.transition_beta_m + emission[j];
            if s > score[j] {
                score[j] = s;
                back[j] = i as u16;
            }
        }
    }
    Step { point: 0, candidates: cands.to_vec(), score, back }
}

/// Backtracks each chain and writes the path: road geometry inside chains, the input's points
/// between them.
#[allow(clippy::too_many_arguments)]
fn assemble(
    graph: &RoadGraph<'_>,
    search: &mut Search,
    chains: &[Vec<Step>],
    lat_deg: &[f64],
    lon_deg: &[f64],
    original_m: &[f64],
    n: usize,
    with_roads: usize,
    oneway_ignored: usize,
    options: &MatchOptions,
) -> MatchedPath {
    let mut out = MatchedPath {
        lat_deg: Vec::new(),
        lon_deg: Vec::new(),
        original_m: Vec::new(),
        way: Vec::new(),
        controls: Vec::new(),
        points_with_roads: with_roads,
        points: n,
        chains: chains.len(),
        oneway_ignored,
    };
    let mut next_input = 0usize;
    let mut nodes = Vec::new();
    for chain in chains {
        let Some(last) = chain.last() else { continue };
        // Viterbi backtrack.
        let mut best = (0..last.score.len()).max_by(|&a, &b| last.score[a].total_cmp(&last.score[b])).unwrap_or(0);
        let mut chosen = vec![0usize; chain.len()];
        for s in (0..chain.len()).rev() {
            chosen[s] = best;
            best = chain[s].back[best] as usize;
        }
        // The input as given up to this chain's first point (unmatched).
        let first = chain[0].point;
        while next_input < first {
            push_vertex(&mut out, lat_deg[next_input], lon_deg[next_input], original_m[next_input], None);
            next_input += 1;
        }
        let c0 = chain[0].candidates[chosen[0]];
        let (la, lo) = graph.position(&c0);
        push_vertex(&mut out, la, lo, original_m[first], None);
        for s in 1..chain.len() {
            let from = chain[s - 1].candidates[chosen[s - 1]];
            let to = chain[s].candidates[chosen[s]];
            let (d0, d1) = (original_m[chain[s - 1].point], original_m[chain[s].point]);
            road_leg(graph, search, &from, &to, (d0, d1), options, &mut nodes, &mut out);
        }
        next_input = last.point + 1;
    }
    while next_input < n {
        push_vertex(&mut out, lat_deg[next_input], lon_deg[next_input], original_m[next_input], None);
        next_input += 1;
    }
    out
}

fn push_vertex(out: &mut MatchedPath, lat: f64, lon: f64, original_m: f64, way: Option<u32>) {
    out.lat_deg.push(lat);
    out.lon_deg.push(lon);
    out.original_m.push(original_m);
    out.way.push(way);
}

/// The road between two chosen candidates, appended to the path with its ways and controls.
fn road_leg(
    graph: &RoadGraph<'_>,
    search: &mut Search,
    from: &Candidate,
    to: &Candidate,
    (d0, d1): (f64, f64),
    options: &MatchOptions,
    nodes: &mut Vec<u32>,
    out: &mut MatchedPath,
) {
    // The Viterbi step allowed paths up to its cutoff from the input points, which lie within
    // the search radius of these candidates: this bound holds every path it accepted.
    let (flat, flon) = graph.position(from);
    let (tlat0, tlon0) = graph.position(to);
    let cutoff = (haversine_m(flat, flon, tlat0, tlon0) + 2.0 * options.search_radius_m) * options.max_detour_factor
        + options.detour_slack_m;
    let mut found = (f64::INFINITY, None);
    for oneway in [true, false] {
        search.run(graph, from, cutoff, oneway);
        found = search.distance_to(graph, from, to, oneway);
        if found.0.is_finite() {
            break;
        }
    }
    let (total, via) = found;
    nodes.clear();
    if let Some(end) = via {
        search.nodes_to(graph, end, nodes);
    }
    let m = graph.map;
    let (from_seg, to_seg) = (graph.segments[from.segment as usize], graph.segments[to.segment as usize]);
    let span = if total.is_finite() && total > 0.0 { total } else { 1.0 };
    let mut along = 0.0;
    let (mut plat, mut plon) = graph.position(from);
    for (i, &node) in nodes.iter().enumerate() {
        let k = node as usize;
        // The way of the segment that reached this node: the source's own for the first node.
        let way = if i == 0 { from_seg.way } else { graph.segments[search.via[k] as usize].way };
        along += haversine_m(plat, plon, m.lat_deg[k], m.lon_deg[k]);
        push_vertex(out, m.lat_deg[k], m.lon_deg[k], d0 + (d1 - d0) * (along / span).min(1.0), Some(way));
        if m.control[k] != NodeControl::None {
            out.controls.push((out.lat_deg.len() - 1, m.control[k]));
        }
        (plat, plon) = (m.lat_deg[k], m.lon_deg[k]);
    }
    let (tlat, tlon) = graph.position(to);
    let way = if nodes.is_empty() { from_seg.way } else { to_seg.way };
    push_vertex(out, tlat, tlon, d1, Some(way));
}

#[cfg(test)]
mod tests;
