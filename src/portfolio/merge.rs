//! `merge DIR...`: combines shard folders of one manifest into one portfolio output with the
//! same results and index page as an unsharded run (rows in plan order, reports copied from the
//! shards).
//!
//! A shard folder is untrusted input (it may come from another machine, an artefact store, a
//! half-finished night). Merge therefore:
//! - recomputes the plan and the input identity ([`Plan::input_identity`]) from the manifest
//!   (`--manifest`, else the path the shard recorded relative to itself) and refuses, naming the
//!   shard, any shard produced from other inputs (a stale shard: exit 2); the identity a shard
//!   states is not trusted: every row's run key and every route's report key are recomputed
//!   from tonight's files ([`Plan::run_keys`]), so a stale shard with tonight's identity pasted
//!   in is refused all the same;
//! - takes from a shard only the routes and runs the plan gives that shard: route folder names
//!   must be the plan's, report paths must lie inside the route's folder, run numbers and route
//!   ids must match the plan, values must be finite;
//! - reads nothing outside the shard folder, follows no symbolic link, and copies (never
//!   hard-links) only the regular files each route folder's `SHA256SUMS` records, each checked
//!   against its hash; a page a row names that is missing refuses the shard
//!   ([`pages::copy_verified`]).

use std::collections::HashSet;
use std::path::{Component, Path, PathBuf};

use super::cache::{Meta, report_key};
use super::manifest::Manifest;
use super::pages::{self, CopyError};
use super::plan::{Plan, RouteUnit, shard_of};
use crate::error::{Error, Result};
use crate::results::{Row, read_rows};

/// The manifest's path relative to the output folder `out` (both made absolute), recorded in a
/// shard's `portfolio.json` so that `merge` finds the manifest without `--manifest`.
pub fn manifest_from_output(manifest: &Path, out: &Path) -> Option<String> {
    let manifest = std::fs::canonicalize(manifest).ok()?;
    let out = match std::fs::canonicalize(out) {
        Ok(out) => out,
        Err(_) => {
            let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
            std::fs::canonicalize(parent).ok()?.join(out.file_name()?)
        }
    };
    let from: Vec<Component> = out.components().collect();
    let to: Vec<Component> = manifest.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut relative = PathBuf::new();
    for _ in common..from.len() {
        relative.push("..");
    }
    for part in &to[common..] {
        relative.push(part.as_os_str());
    }
    relative.to_str().map(|s| s.replace('\\', "/"))
}

/// Whether `path` is a relative path of plain names (no `..`, no root, no `.` parts, no empty
/// parts, no backslashes), as report links in a results table must be.
fn is_plain_relative(path: &str) -> bool {
    !path.is_empty()
        && !path.contains('\\')
        && path.split('/').all(|part| !part.is_empty() && part != "." && part != ".." && !part.contains(':'))
}

/// Bad content of a shard folder.
fn bad_shard(dir: &Path, location: impl Into<String>, expected: impl Into<String>) -> Error {
    Error::input(dir.display().to_string(), location, expected)
}

/// Finds the manifest: `--manifest`, else the path the first shard recorded relative to itself.
fn locate_manifest(explicit: Option<&Path>, metas: &[(PathBuf, Meta)]) -> Result<PathBuf> {
    if let Some(path) = explicit {
        return Ok(path.to_path_buf());
    }
    for (dir, meta) in metas {
        if let Some(relative) = &meta.manifest_from_output {
            let candidate = dir.join(relative);
            if candidate.is_file() {
                return Ok(candidate);
            }
        }
    }
    let (dir, meta) = &metas[0];
    Err(Error::input(
        "--manifest",
        "",
        format!(
            "the manifest the shards were run from, to prove they are current ({} records {}, which was not found; pass --manifest FILE)",
            dir.display(),
            meta.manifest_from_output.as_deref().unwrap_or("no path")
        ),
    ))
}

/// Reads every shard's `portfolio.json` and checks that the shards are `i/n` of one `n`, each
/// once, none missing.
fn read_shards(dirs: &[PathBuf]) -> Result<Vec<(PathBuf, Meta)>> {
    let source = |dir: &Path| dir.display().to_string();
    let mut metas: Vec<(PathBuf, Meta)> = Vec::new();
    for dir in dirs {
        if !dir.is_dir() {
            return Err(bad_shard(dir, "", "a shard folder (written with --shard i/n)"));
        }
        let meta = Meta::read(dir)?;
        let Some([index, count]) = meta.shard else {
            return Err(bad_shard(dir, "portfolio.json: shard", "a shard folder (written with --shard i/n)"));
        };
        if count == 0 || index >= count {
            return Err(bad_shard(dir, "portfolio.json: shard", "[i, n] with 0 <= i < n"));
        }
        if meta.input_identity.is_empty() {
            return Err(bad_shard(
                dir,
                "portfolio.json: input_identity",
                "a shard written by this version of routes2report (run it again)",
            ));
        }
        if let Some((first_dir, first)) = metas.first()
            && first.shard.map(|s| s[1]) != Some(count)
        {
            return Err(bad_shard(
                dir,
                "portfolio.json: shard",
                format!("a shard i/{} like {}", first.shard.map_or(0, |s| s[1]), source(first_dir)),
            ));
        }
        if metas.iter().any(|(_, m)| m.shard == Some([index, count])) {
            return Err(bad_shard(dir, "portfolio.json: shard", format!("shard {index}/{count} given once")));
        }
        metas.push((dir.clone(), meta));
    }
    let Some((_, first)) = metas.first() else {
        return Err(Error::input("merge", "", "at least one shard folder"));
    };
    let count = first.shard.map_or(1, |s| s[1]);
    let missing: Vec<String> = (0..count)
        .filter(|i| !metas.iter().any(|(_, m)| m.shard == Some([*i, count])))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::input("merge", "", format!("every shard of the manifest; missing {}", missing.join(", "))));
    }
    Ok(metas)
}

/// Reads the shards, proves they belong together, are complete and current, copies their
/// reports into `out` and returns the merged metadata and rows.
pub fn merge(dirs: &[PathBuf], manifest: Option<&Path>, out: &Path) -> Result<(Meta, Vec<Row>)> {
    let metas = read_shards(dirs)?;
    // Prove the shards current: the identity of tonight's inputs, recomputed (a first, cheap
    // check; every row's run key and every page's hash are proven below).
    let manifest_path = locate_manifest(manifest, &metas)?;
    let plan = Plan::new(Manifest::from_file(&manifest_path)?, None);
    let identity = plan.input_identity();
    for (dir, meta) in &metas {
        if meta.input_identity != identity || meta.manifest_sha256 != plan.manifest.sha256 {
            return Err(stale(dir, meta, "portfolio.json: input_identity", &manifest_path));
        }
    }
    let mut merged = Meta {
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        manifest: plan.manifest.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default(),
        manifest_sha256: plan.manifest.sha256.clone(),
        shard: None,
        total_runs: plan.total_runs,
        skipped: plan.skipped.clone(),
        change_threshold_pct: plan.manifest.change_threshold_pct,
        routes: Vec::new(),
        input_identity: identity.clone(),
        manifest_from_output: None,
    };
    let mut rows = Vec::new();
    let mut seen_runs: HashSet<u32> = HashSet::new();
    for (dir, meta) in &metas {
        let shard = ShardFolder { plan: &plan, dir, meta, manifest_path: &manifest_path };
        let units = shard.check_routes()?;
        let shard_rows = shard.proven_rows(&units, &mut seen_runs)?;
        shard.copy_reports(&units, &shard_rows, out)?;
        rows.extend(shard_rows);
        merged.routes.extend(meta.routes.iter().cloned());
    }
    rows.sort_by_key(|r| r.run);
    merged.routes.sort_by(|a, b| a.id.cmp(&b.id));
    if rows.len() != merged.total_runs {
        return Err(Error::input(
            "merge",
            "",
            format!(
                "shards that hold each of the manifest's {} runs once (found {} rows)",
                merged.total_runs,
                rows.len()
            ),
        ));
    }
    Ok((merged, rows))
}

/// A shard produced from other inputs than tonight's.
fn stale(dir: &Path, meta: &Meta, location: &str, manifest_path: &Path) -> Error {
    let [i, n] = meta.shard.unwrap_or([0, 0]);
    bad_shard(
        dir,
        location,
        format!(
            "shard {i}/{n} produced from the current inputs of {} (its manifest, routes, vehicles, scenarios or tool version differ: the shard is stale, run it again)",
            manifest_path.display()
        ),
    )
}

/// One shard being merged, against the plan recomputed from the manifest.
struct ShardFolder<'a> {
    plan: &'a Plan,
    dir: &'a Path,
    meta: &'a Meta,
    manifest_path: &'a Path,
}

impl ShardFolder<'_> {
    fn index_count(&self) -> [usize; 2] {
        self.meta.shard.unwrap_or([0, 1])
    }

    /// The plan's units of this shard, after checking that the shard's routes are exactly
    /// those, with the plan's folders and report paths inside them.
    fn check_routes(&self) -> Result<Vec<&RouteUnit>> {
        let [index, count] = self.index_count();
        let units: Vec<&RouteUnit> = self.plan.units.iter().filter(|u| shard_of(&u.route.id, count) == index).collect();
        let ids: Vec<&str> = self.meta.routes.iter().map(|r| r.id.as_str()).collect();
        let expected: Vec<&str> = units.iter().map(|u| u.route.id.as_str()).collect();
        if ids != expected {
            return Err(bad_shard(
                self.dir,
                "portfolio.json: routes",
                format!("the {} routes the manifest gives shard {index}/{count}", expected.len()),
            ));
        }
        for (route, unit) in self.meta.routes.iter().zip(&units) {
            if route.folder != unit.folder {
                return Err(bad_shard(
                    self.dir,
                    format!("portfolio.json: routes ({}).folder", route.id),
                    format!("the folder name {} (the plan's, inside routes/)", unit.folder),
                ));
            }
            let prefix = format!("routes/{}/", unit.folder);
            if !route.report.is_empty() && !(route.report.starts_with(&prefix) && is_plain_relative(&route.report)) {
                return Err(bad_shard(
                    self.dir,
                    format!("portfolio.json: routes ({}).report", route.id),
                    format!("a page inside {prefix}"),
                ));
            }
        }
        Ok(units)
    }

    /// The shard's rows, each proven: a run the plan gives this shard, once, with finite values,
    /// a report inside its route's folder, and the run key recomputed from tonight's inputs
    /// (the route file's hash, drive options, profile, seed, scenario, vehicle, mode, tool
    /// version): a stale row is refused whatever the shard's metadata claims.
    fn proven_rows(&self, units: &[&RouteUnit], seen_runs: &mut HashSet<u32>) -> Result<Vec<Row>> {
        let [index, count] = self.index_count();
        let dir = self.dir;
        let shard_rows = read_shard_rows(dir)?;
        let keys: Vec<(&RouteUnit, Vec<String>)> =
            units.iter().map(|u| (*u, self.plan.run_keys(u, &super::plan::route_content_hash(&u.route)))).collect();
        for row in &shard_rows {
            let at = |what: &str| format!("results.parquet: run {}{what}", row.run);
            let found = keys.iter().find_map(|(u, k)| {
                u.runs.iter().position(|r| r.index == row.run as usize).map(|pos| (*u, k[pos].as_str()))
            });
            let Some((unit, key)) = found.filter(|(u, _)| u.route.id == row.route()) else {
                return Err(bad_shard(dir, at(""), format!("only runs the manifest gives shard {index}/{count}")));
            };
            let prefix = format!("routes/{}/", unit.folder);
            if !row.report().is_empty() && !(row.report().starts_with(&prefix) && is_plain_relative(row.report())) {
                return Err(bad_shard(dir, at(" report"), format!("a page inside {prefix}")));
            }
            if row.values.iter().flatten().any(|v| !v.is_finite()) {
                return Err(bad_shard(dir, at(""), "finite numbers"));
            }
            if row.run_key() != key {
                return Err(stale(dir, self.meta, &at(" run_key"), self.manifest_path));
            }
            if !seen_runs.insert(row.run) {
                return Err(bad_shard(dir, at(""), "each run once"));
            }
        }
        for (route, (_, route_keys)) in self.meta.routes.iter().zip(&keys) {
            let refs: Vec<&str> = route_keys.iter().map(String::as_str).collect();
            let expected = report_key(super::route_report::REPORT_VERSION, &refs);
            if !route.report.is_empty() && route.report_key != expected {
                let location = format!("portfolio.json: routes ({}).report_key", route.id);
                return Err(stale(dir, self.meta, &location, self.manifest_path));
            }
        }
        Ok(shard_rows)
    }

    /// Copies each route's report folder, proven file by file against its `SHA256SUMS` (every
    /// page a row or the metadata names must be one of them), into `out`.
    fn copy_reports(&self, units: &[&RouteUnit], rows: &[Row], out: &Path) -> Result<()> {
        let dir = self.dir;
        for (route, unit) in self.meta.routes.iter().zip(units) {
            let prefix = format!("routes/{}/", unit.folder);
            let mut wanted: Vec<&str> = rows
                .iter()
                .filter(|r| r.route() == unit.route.id)
                .filter_map(|r| r.report().strip_prefix(prefix.as_str()))
                .collect();
            wanted.extend(route.report.strip_prefix(prefix.as_str()));
            if wanted.is_empty() {
                continue;
            }
            // `routes` itself must be a real folder of the shard, not a link out of it.
            let routes_meta = std::fs::symlink_metadata(dir.join("routes"))
                .map_err(|err| bad_shard(dir, "routes", format!("a routes folder ({err})")))?;
            if !routes_meta.file_type().is_dir() {
                let kind = crate::input_file::file_kind(&routes_meta);
                return Err(bad_shard(dir, "routes", format!("a folder (this is {kind})")));
            }
            let target = pages::route_dir(out, &unit.folder);
            match pages::copy_verified(&pages::route_dir(dir, &unit.folder), &target, &wanted) {
                Ok(_) => {}
                Err(CopyError::Invalid(why)) => {
                    return Err(bad_shard(
                        dir,
                        prefix.trim_end_matches('/'),
                        format!("the route's report pages as recorded ({why})"),
                    ));
                }
                Err(CopyError::Write(err)) => return Err(err),
            }
        }
        Ok(())
    }
}

/// The rows of a shard's `results.parquet` (a regular file; a file the Parquet reader chokes
/// on is bad input, one line, not a crash).
fn read_shard_rows(dir: &Path) -> Result<Vec<Row>> {
    let results = dir.join("results.parquet");
    crate::input_file::check_regular_file(&results)?;
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let read = std::panic::catch_unwind(|| read_rows(&results));
    std::panic::set_hook(hook);
    read.map_err(|_| bad_shard(dir, "results.parquet", "a results.parquet written by routes2report"))?
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_paths_must_be_plain() {
        assert!(is_plain_relative("routes/a-1234/index.html"));
        for bad in ["", "/etc/passwd", "routes/../../x", "routes//x", "routes/./x", "c:/x", "routes\\x"] {
            assert!(!is_plain_relative(bad), "{bad}");
        }
    }

    #[test]
    fn manifest_path_relative_to_the_output() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("nightly")).unwrap();
        std::fs::write(dir.path().join("nightly/p.toml"), "").unwrap();
        std::fs::create_dir_all(dir.path().join("shards")).unwrap();
        let rel = manifest_from_output(&dir.path().join("nightly/p.toml"), &dir.path().join("shards/s-0")).unwrap();
        assert_eq!(rel, "../../nightly/p.toml");
    }
}
