//! `merge DIR...`: combines shard folders of one manifest into one portfolio output with the
//! same results as an unsharded run (rows in plan order, reports linked from the shards).

use std::path::{Path, PathBuf};

use super::cache::{Meta, link_tree};
use super::results::{Row, read_rows};
use crate::error::{Error, Result};

/// Reads the shards, checks they belong together and are complete, links their reports into
/// `out` and returns the merged metadata and rows.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Meta, Vec<Row>)> {
    let source = |dir: &Path| dir.display().to_string();
    let mut metas: Vec<(PathBuf, Meta)> = Vec::new();
    for dir in dirs {
        let meta = Meta::read(dir)?;
        let Some([index, count]) = meta.shard else {
            return Err(Error::input(
                source(dir),
                "portfolio.json: shard",
                "a shard folder (written with --shard i/n)",
            ));
        };
        if let Some((first_dir, first)) = metas.first() {
            if first.manifest_sha256 != meta.manifest_sha256 || first.tool_version != meta.tool_version {
                return Err(Error::input(
                    source(dir),
                    "portfolio.json: manifest_sha256",
                    format!("a shard of the same manifest and tool version as {}", source(first_dir)),
                ));
            }
            if first.shard.map(|s| s[1]) != Some(count) {
                return Err(Error::input(
                    source(dir),
                    "portfolio.json: shard",
                    format!("a shard i/{}", first.shard.map_or(0, |s| s[1])),
                ));
            }
        }
        if metas.iter().any(|(_, m)| m.shard == Some([index, count])) {
            return Err(Error::input(
                source(dir),
                "portfolio.json: shard",
                format!("shard {index}/{count} given once"),
            ));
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
    let mut merged = Meta { shard: None, routes: Vec::new(), ..first.clone() };
    let mut rows = Vec::new();
    for (dir, meta) in &metas {
        rows.extend(read_rows(&dir.join("results.parquet"))?);
        for route in &meta.routes {
            if !route.report.is_empty() {
                let relative = Path::new("routes").join(&route.folder);
                link_tree(&dir.join(&relative), &out.join(&relative))
                    .map_err(|err| Error::output(&out.join(&relative), err))?;
            }
            merged.routes.push(route.clone());
        }
    }
    rows.sort_by_key(|r| r.run);
    merged.routes.sort_by(|a, b| a.id.cmp(&b.id));
    if rows.len() != merged.total_runs || rows.windows(2).any(|w| w[0].run == w[1].run) {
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
