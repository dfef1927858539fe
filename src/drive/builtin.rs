//! Built-in routes, embedded in the binary so that every command finds them from any folder
//! (issue 11: `cd /tmp && routes2report study modes` must run the same drives as in the
//! repository). The files in `routes/` stay the editable originals; these are their bytes.

/// `routes/nagoya.gpx`: the hand-placed approximation of the thesis's synthetic Nagoya drive.
pub const NAGOYA_GPX: &str = include_str!("../../routes/nagoya.gpx");
/// `routes/nagoya.toml`: its street classes by distance (the sidecar).
pub const NAGOYA_SIDECAR: &str = include_str!("../../routes/nagoya.toml");

/// Names the drive layer accepts for the built-in routes (no file of that name exists).
pub const BUILT_IN_ROUTES: [&str; 2] = ["nagoya", "routes/nagoya.gpx"];

/// The embedded GPX and sidecar of a built-in route name (`nagoya`, or the repository path
/// `routes/nagoya.gpx` when no such file is in the working folder).
pub fn built_in_route(name: &str) -> Option<(&'static str, &'static str)> {
    let lower = name.to_ascii_lowercase();
    let lower = lower.strip_prefix("./").unwrap_or(&lower);
    BUILT_IN_ROUTES.contains(&lower).then_some((NAGOYA_GPX, NAGOYA_SIDECAR))
}
