//! Issue #13: untrusted shard folders, stale shards, sizes from input, a report folder at every
//! instant, no NaN in outputs, escaped messages, and the fuzz corpus replayed.

use std::path::Path;
use std::process::{Command, Output};

use crate::util::{assert_bad_input, copy_tree, read, root, run_in, stderr};

/// fixtures/portfolio copied to `ws/nightly` (the manifest is `nightly/portfolio.toml`).
fn workspace() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_tree(&root().join("fixtures/portfolio"), &dir.path().join("nightly"));
    dir
}

/// Runs the three shards of `nightly/portfolio.toml` into `shards/shard-I`.
fn shards(ws: &Path, which: &[usize]) {
    for i in which {
        let out = format!("shards/shard-{i}");
        let res = run_in(ws, &["portfolio", "nightly/portfolio.toml", "--shard", &format!("{i}/3"), "--out", &out]);
        assert!(matches!(res.status.code(), Some(0 | 1)), "{}", stderr(&res));
    }
}

fn merge(ws: &Path, out: &str) -> Output {
    run_in(ws, &["merge", "shards/shard-0", "shards/shard-1", "shards/shard-2", "--out", out])
}

/// The shard that holds the route `id`.
fn shard_with(ws: &Path, id: &str) -> usize {
    (0..3)
        .find(|i| String::from_utf8(read(ws.join(format!("shards/shard-{i}/portfolio.json")))).unwrap().contains(id))
        .expect("a shard holds the route")
}

#[test]
fn merged_pages_and_results_are_byte_identical_whatever_the_working_directory() {
    let ws = workspace();
    let reference = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "reference"]);
    assert_eq!(reference.status.code(), Some(1), "{}", stderr(&reference));
    // Shards started from different folders, the manifest spelled three ways.
    std::fs::create_dir_all(ws.path().join("shards")).unwrap();
    let spellings: [(&Path, &str, &str); 3] = [
        (ws.path(), "nightly/portfolio.toml", "shards/shard-0"),
        (&ws.path().join("nightly"), "portfolio.toml", "../shards/shard-1"),
        (&ws.path().join("shards"), "./../nightly/../nightly/portfolio.toml", "shard-2"),
    ];
    for (i, (dir, manifest, out)) in spellings.iter().enumerate() {
        let res = run_in(dir, &["portfolio", manifest, "--shard", &format!("{i}/3"), "--out", out]);
        assert!(matches!(res.status.code(), Some(0 | 1)), "{}", stderr(&res));
    }
    let merged = merge(ws.path(), "merged");
    assert_eq!(merged.status.code(), Some(1), "failures carry over: {}", stderr(&merged));
    for file in ["results.csv", "results.parquet", "index.html", "portfolio.json"] {
        assert!(
            read(ws.path().join("merged").join(file)) == read(ws.path().join("reference").join(file)),
            "{file} differs"
        );
    }
    let csv = String::from_utf8(read(ws.path().join("merged/results.csv"))).unwrap();
    assert!(csv.contains("drives/broken.csv: line 4"), "{csv}");
    assert!(!csv.contains("nightly/drives"), "no spelling of the manifest path in the error column");
}

#[test]
fn a_stale_shard_is_refused_naming_it() {
    let ws = workspace();
    shards(ws.path(), &[0, 1, 2]);
    assert_eq!(merge(ws.path(), "night-1").status.code(), Some(1));
    // The next night a route changes, and its shard is not rerun (node failure).
    let hills = ws.path().join("nightly/drives/hills.csv");
    std::fs::write(&hills, std::fs::read_to_string(&hills).unwrap().replace("120,70", "120,75")).unwrap();
    let stale = shard_with(ws.path(), "drives/hills.csv");
    let rerun: Vec<usize> = (0..3).filter(|i| *i != stale).collect();
    shards(ws.path(), &rerun);
    let out = merge(ws.path(), "night-2");
    assert_bad_input(&out, &[&format!("shards/shard-{stale}: portfolio.json: input_identity"), "stale"]);
    assert!(!ws.path().join("night-2").exists(), "nothing written");
    // With --manifest from another folder: the same verdict.
    let out = run_in(
        &ws.path().join("nightly"),
        &["merge", "../shards/shard-0", "../shards/shard-1", "../shards/shard-2", "--manifest", "portfolio.toml"],
    );
    assert_bad_input(&out, &[&format!("shard-{stale}"), "stale"]);
    shards(ws.path(), &[stale]);
    assert_eq!(merge(ws.path(), "night-2").status.code(), Some(1), "current shards merge");
}

/// Edits a shard's portfolio.json text.
fn edit_meta(ws: &Path, shard: usize, edit: impl Fn(String) -> String) {
    let path = ws.join(format!("shards/shard-{shard}/portfolio.json"));
    let text = String::from_utf8(read(path.clone())).unwrap();
    std::fs::write(&path, edit(text)).unwrap();
}

#[test]
fn hostile_shard_folders_are_refused() {
    let ws = workspace();
    shards(ws.path(), &[0, 1, 2]);
    let victim = shard_with(ws.path(), "drives/city.csv");
    let meta = String::from_utf8(read(ws.path().join(format!("shards/shard-{victim}/portfolio.json")))).unwrap();
    // The folder of a route that has a report page.
    let report = meta.split("\"report\": \"routes/").nth(1).expect("a route with a report");
    let folder = report.split('/').next().unwrap().to_string();

    // A folder name that leaves the output.
    edit_meta(ws.path(), victim, |t| {
        t.replacen(&format!("\"folder\": \"{folder}\""), "\"folder\": \"../../../../X\"", 1)
    });
    assert_bad_input(&merge(ws.path(), "m1"), &[&format!("shard-{victim}"), "folder"]);
    assert!(!ws.path().join("X").exists() && !ws.path().join("m1").exists());
    edit_meta(ws.path(), victim, |t| {
        t.replacen("\"folder\": \"../../../../X\"", &format!("\"folder\": \"{folder}\""), 1)
    });

    // A report path outside the route's folder.
    edit_meta(ws.path(), victim, |t| t.replacen(&format!("\"routes/{folder}/index.html\""), "\"../../etc/passwd\"", 1));
    assert_bad_input(&merge(ws.path(), "m2"), &[&format!("shard-{victim}"), "report"]);
    edit_meta(ws.path(), victim, |t| t.replacen("\"../../etc/passwd\"", &format!("\"routes/{folder}/index.html\""), 1));

    // A route folder that is a symbolic link to /etc, or holds one.
    #[cfg(unix)]
    {
        let route_dir = ws.path().join(format!("shards/shard-{victim}/routes/{folder}"));
        let kept = ws.path().join("kept");
        std::fs::rename(&route_dir, &kept).unwrap();
        std::os::unix::fs::symlink("/etc", &route_dir).unwrap();
        assert_bad_input(&merge(ws.path(), "m3"), &[&format!("shard-{victim}"), "symbolic link"]);
        assert!(!ws.path().join("m3").exists());
        std::fs::remove_file(&route_dir).unwrap();
        std::fs::rename(&kept, &route_dir).unwrap();
        std::os::unix::fs::symlink("/etc/passwd", route_dir.join("passwd")).unwrap();
        assert_bad_input(&merge(ws.path(), "m4"), &["symbolic link"]);
        std::fs::remove_file(route_dir.join("passwd")).unwrap();
    }
    assert_eq!(merge(ws.path(), "m5").status.code(), Some(1), "{}", stderr(&merge(ws.path(), "m5")));
}

#[test]
fn sizes_from_input_are_checked_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let huge = dir.path().join("huge.csv");
    std::fs::write(&huge, "time_s,speed_kmh\n0,0\n1e12,0\n").unwrap();
    let path = huge.to_str().unwrap();
    for args in [
        vec!["simulate", "--cycle", path, "--vehicle", "leaf-ze0"],
        vec!["simulate", "--cycle", path, "--vehicle", "leaf-ze0", "--scenario", "real-drive"],
        vec![path],
    ] {
        let out = run_in(dir.path(), &args);
        assert_bad_input(&out, &["huge.csv", "at most 336 h"]);
    }
    // A moving drive at a tiny step: the step count is checked.
    let long = dir.path().join("long.csv");
    std::fs::write(&long, "time_s,speed_kmh\n0,0\n100000,50\n").unwrap();
    let out = run_in(
        dir.path(),
        &["simulate", "--cycle", long.to_str().unwrap(), "--vehicle", "leaf-ze0", "--step-s", "0.001"],
    );
    assert_bad_input(&out, &["long.csv", "simulation steps"]);
    // One endless line in a streamed CSV: refused at that line, not held in memory.
    let endless = dir.path().join("endless.csv");
    std::fs::write(&endless, format!("time_s,speed_kmh,elevation_m\n0,0,1\n1,{},1\n", "9".repeat(2 << 20))).unwrap();
    let plain = dir.path().join("endless_plain.csv");
    std::fs::write(&plain, format!("time_s,speed_kmh\n0,0\n1,{}\n", "9".repeat(2 << 20))).unwrap();
    for args in
        [vec![endless.to_str().unwrap()], vec!["simulate", "--cycle", plain.to_str().unwrap(), "--vehicle", "leaf-ze0"]]
    {
        let out = run_in(dir.path(), &args);
        assert_bad_input(&out, &["endless", "line 3", "longer than 1 MiB"]);
    }
    // A spreadsheet with one far cell: refused with its range.
    let out = run_in(dir.path(), &[root().join("fixtures/hardening/far-cell.xlsx").to_str().unwrap()]);
    assert_bad_input(&out, &["far-cell.xlsx", "A1:XFD1048576"]);
    // A route "file" that is a device: refused without reading it.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("/dev/zero", dir.path().join("zero.gpx")).unwrap();
        let out = run_in(dir.path(), &["zero.gpx"]);
        assert_bad_input(&out, &["zero.gpx", "a regular file (this is a device)"]);
    }
}

#[test]
fn a_portfolio_survives_any_single_bad_route() {
    let ws = workspace();
    let drives = ws.path().join("nightly/drives");
    std::fs::write(drives.join("huge.csv"), "time_s,speed_kmh\n0,0\n1e12,0\n").unwrap();
    std::fs::write(drives.join("parked.csv"), "time_s,speed_kmh\n0,0\n600,0\n").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink("/dev/zero", drives.join("zero.csv")).unwrap();
    let out = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "out"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let csv = String::from_utf8(read(ws.path().join("out/results.csv"))).unwrap();
    let status = |route: &str| -> Vec<String> {
        csv.lines().filter(|l| l.contains(&format!(",{route},"))).map(|l| l.to_string()).collect()
    };
    for bad in ["drives/huge.csv", "drives/parked.csv"] {
        assert!(!status(bad).is_empty() && status(bad).iter().all(|l| l.contains(",failed,")), "{bad}: {csv}");
    }
    assert!(status("drives/city.csv").iter().all(|l| l.contains(",ok,")), "{csv}");
    assert!(csv.contains("at most 336 h") && csv.contains("a drive that moves"), "{csv}");
    assert!(!csv.contains("NaN") && !csv.to_lowercase().contains(",inf"), "{csv}");
}

#[test]
fn a_drive_that_never_moves_is_refused_and_outputs_hold_no_nan() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("parked.csv"), "time_s,speed_kmh\n0,0\n60,0\n120,0\n").unwrap();
    let out = run_in(dir.path(), &["parked.csv", "--out", "reports"]);
    assert_bad_input(&out, &["parked.csv", "a drive that moves"]);
    std::fs::write(dir.path().join("parked.csv"), "timestamp,speed_mps\n0,0\n60,0\n120,0\n").unwrap();
    assert_bad_input(&run_in(dir.path(), &["parked.csv", "--out", "reports"]), &["a drive that moves"]);
    // A real report: no NaN or inf anywhere in what it writes.
    let out =
        run_in(dir.path(), &[root().join("fixtures/portfolio/drives/hills.csv").to_str().unwrap(), "--out", "reports"]);
    assert!(out.status.success(), "{}", stderr(&out));
    for entry in std::fs::read_dir(dir.path().join("reports/hills")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "csv" || e == "json" || e == "html") {
            let text = String::from_utf8_lossy(&read(path.clone())).into_owned();
            assert!(!text.contains("NaN") && !text.contains("inf l/") && !text.contains(",inf"), "{}", path.display());
        }
    }
}

#[test]
fn messages_escape_control_characters() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("evil.csv"), "time_s,speed_kmh\n0,0\n1,\u{1b}[31mred\r\n").unwrap();
    let out = run_in(dir.path(), &["simulate", "--cycle", "evil.csv", "--vehicle", "leaf-ze0"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains('\u{1b}') && !err.contains('\r'), "{err:?}");
    assert_eq!(err.trim_end_matches('\n').lines().count(), 1, "{err:?}");
    let name = "bad\nname\u{1b}[2J.csv";
    std::fs::write(dir.path().join(name), "time_s,speed_kmh\n0,0\n1,x\n").unwrap();
    let out = run_in(dir.path(), &["simulate", "--cycle", name, "--vehicle", "leaf-ze0"]);
    let err = stderr(&out);
    assert!(err.contains("bad\\nname\\e[2J.csv"), "{err:?}");
    assert_eq!(err.trim_end_matches('\n').lines().count(), 1, "{err:?}");
}

#[test]
fn report_folders_exist_at_every_instant_and_leftovers_are_cleaned() {
    let ws = workspace();
    let first = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "out"]);
    assert_eq!(first.status.code(), Some(1), "{}", stderr(&first));
    // Kill runs at different moments: the output folder is whole after each kill.
    for delay_ms in [5u64, 20, 40, 80, 150] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_routes2report"))
            .args(["portfolio", "nightly/portfolio.toml", "--out", "out", "--force"])
            .current_dir(ws.path())
            .stderr(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        for file in ["portfolio.json", "results.parquet", "results.csv", "index.html"] {
            assert!(ws.path().join("out").join(file).is_file(), "{file} missing after a kill at {delay_ms} ms");
        }
    }
    // A leftover of a dead process (pid beyond any pid_max) and of an old naming: a later run
    // removes ours and leaves nothing behind.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let host: String =
        host.trim().chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    if !host.is_empty() {
        std::fs::create_dir(ws.path().join(format!(".out.tmp-{host}-4194999-abcdef"))).unwrap();
    }
    let again = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "out"]);
    assert_eq!(again.status.code(), Some(1), "{}", stderr(&again));
    let leftovers: Vec<String> = std::fs::read_dir(ws.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out."))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[cfg(unix)]
#[test]
fn out_that_is_a_link_replaces_the_link_target() {
    let ws = workspace();
    std::fs::create_dir_all(ws.path().join("reports")).unwrap();
    let out = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "reports/2026-12-14"]);
    assert_eq!(out.status.code(), Some(1));
    std::os::unix::fs::symlink("2026-12-14", ws.path().join("reports/last")).unwrap();
    let out = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "reports/last", "--force"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let link = std::fs::symlink_metadata(ws.path().join("reports/last")).unwrap();
    assert!(link.file_type().is_symlink(), "the link stays a link");
    assert!(ws.path().join("reports/2026-12-14/results.csv").is_file());
    // The same for a single report folder.
    let hills = root().join("fixtures/portfolio/drives/hills.csv");
    let res = run_in(ws.path(), &[hills.to_str().unwrap(), "--out", "r"]);
    assert!(res.status.success(), "{}", stderr(&res));
    std::fs::rename(ws.path().join("r/hills"), ws.path().join("r/hills-1")).unwrap();
    std::os::unix::fs::symlink("hills-1", ws.path().join("r/hills")).unwrap();
    let res = run_in(ws.path(), &[hills.to_str().unwrap(), "--out", "r"]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(std::fs::symlink_metadata(ws.path().join("r/hills")).unwrap().file_type().is_symlink());
    assert!(ws.path().join("r/hills-1/index.html").is_file());
}

#[path = "../fuzz/src/entries.rs"]
mod fuzz_entries;

#[test]
fn fuzz_corpus_replays_without_panics() {
    let counts = fuzz_entries::replay_all(&root().join("fixtures/fuzz"));
    assert_eq!(counts.len(), 9, "every fuzz target replayed: {counts:?}");
    assert!(counts.iter().all(|&(_, n)| n >= 1), "every target has a seed: {counts:?}");
}

#[test]
#[should_panic(expected = "No such file")]
fn fuzz_replay_fails_on_a_missing_corpus_folder() {
    let empty = tempfile::tempdir().unwrap();
    fuzz_entries::replay_all(empty.path());
}

// --- Issue #24: the nightly path publishes no broken night, merges only what it can prove, and
// bounds every message and every count.

/// Every file under `dir` with its bytes (the state of an output folder).
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.insert(path.strip_prefix(dir).unwrap().display().to_string(), read(path));
            }
        }
    }
    out
}

/// Runs the binary in `dir` with every file it writes limited to `kib` KiB (RLIMIT_FSIZE, with
/// SIGXFSZ ignored): a write beyond it fails (EFBIG) as on a full disk, without privileges.
fn run_on_a_full_disk(dir: &Path, kib: u64, args: &[&str]) -> Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -f {kib} && trap '' XFSZ && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_routes2report"))
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("bash runs")
}

/// Exit 3 with one line naming what could not be written, and no panic.
fn assert_write_failure(out: &Output) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Names in `dir` that start with a dot (temporary folders left behind).
fn hidden_entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn a_full_disk_keeps_the_previous_output_and_exits_3() {
    let ws = workspace();
    let first = run_in(ws.path(), &["portfolio", "nightly/portfolio.toml", "--out", "night"]);
    assert_eq!(first.status.code(), Some(1), "{}", stderr(&first));
    let before = tree(&ws.path().join("night"));
    // Route pages are larger than 16 KiB: the first page write fails.
    let full = run_on_a_full_disk(ws.path(), 16, &["portfolio", "nightly/portfolio.toml", "--out", "night", "--force"]);
    assert_write_failure(&full);
    assert!(tree(&ws.path().join("night")) == before, "the previous folder is untouched");
    assert!(hidden_entries(ws.path()).is_empty(), "{:?}", hidden_entries(ws.path()));
    // A fresh folder on a full disk: nothing appears.
    let fresh = run_on_a_full_disk(ws.path(), 16, &["portfolio", "nightly/portfolio.toml", "--out", "fresh"]);
    assert_write_failure(&fresh);
    assert!(!ws.path().join("fresh").exists());

    // Shards and merge: a shard that cannot write keeps its previous folder; a merge that cannot
    // write publishes nothing.
    shards(ws.path(), &[0, 1, 2]);
    let shard_before = tree(&ws.path().join("shards/shard-0"));
    let args = ["portfolio", "nightly/portfolio.toml", "--shard", "0/3", "--out", "shards/shard-0", "--force"];
    assert_write_failure(&run_on_a_full_disk(ws.path(), 16, &args));
    assert!(tree(&ws.path().join("shards/shard-0")) == shard_before, "the previous shard folder is untouched");
    let dirs = ["merge", "shards/shard-0", "shards/shard-1", "shards/shard-2", "--out", "merged"];
    assert_write_failure(&run_on_a_full_disk(ws.path(), 16, &dirs));
    assert!(!ws.path().join("merged").exists());
    assert_eq!(merge(ws.path(), "merged").status.code(), Some(1), "with room it merges");
}

/// A tmpfs of `kib` KiB mounted on `dir` (a real full disk: ENOSPC), unmounted on drop. Panics
/// saying why where mounting is not allowed: the test that needs it is `#[ignore = "needs root
/// ..."]`, so it is counted as ignored where it cannot run and fails, never passes, when it is
/// run there anyway (`.ci/run` runs it in its ignored pass as root).
struct Tmpfs(std::path::PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, kib: u64) -> Tmpfs {
        std::fs::create_dir_all(dir).unwrap();
        let options = format!("size={kib}k");
        let output = Command::new("mount").args(["-t", "tmpfs", "-o", &options, "tmpfs"]).arg(dir).output();
        match output {
            Ok(o) if o.status.success() => Tmpfs(dir.to_path_buf()),
            Ok(o) => panic!(
                "cannot mount a tmpfs here ({}): this test needs root; run it as root or leave it ignored",
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(err) => panic!("cannot run mount ({err}): this test needs root and mount(8)"),
        }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).output();
    }
}

#[test]
#[ignore = "needs root: mounts a tmpfs (run by .ci/run's ignored pass as root)"]
fn a_portfolio_on_a_full_or_read_only_tmpfs_keeps_the_previous_output_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let disk = dir.path().join("disk");
    // Room for one night's output (about 1.8 MB: three route pages of about 0.6 MB) and not two.
    let _mounted = Tmpfs::mount(&disk, 2600);
    copy_tree(&root().join("fixtures/portfolio"), &disk.join("nightly"));
    let first = run_in(&disk, &["portfolio", "nightly/portfolio.toml", "--out", "night"]);
    assert_eq!(first.status.code(), Some(1), "{}", stderr(&first));
    let before = tree(&disk.join("night"));
    let full = run_in(&disk, &["portfolio", "nightly/portfolio.toml", "--out", "night", "--force"]);
    assert_write_failure(&full);
    assert!(stderr(&full).contains("No space left on device"), "{}", stderr(&full));
    assert!(tree(&disk.join("night")) == before, "the previous folder is untouched");
    assert!(hidden_entries(&disk).is_empty(), "{:?}", hidden_entries(&disk));
    // The same file system read-only (a permission or read-only failure, not a route failure).
    let remount = Command::new("mount").args(["-o", "remount,ro"]).arg(&disk).output().unwrap();
    assert!(remount.status.success(), "{}", String::from_utf8_lossy(&remount.stderr));
    let read_only = run_in(&disk, &["portfolio", "nightly/portfolio.toml", "--out", "night", "--force"]);
    assert_write_failure(&read_only);
    assert!(tree(&disk.join("night")) == before, "the previous folder is untouched");
}

#[test]
fn reuse_recomputes_a_deleted_or_edited_page_and_changed_columns() {
    let ws = workspace();
    // A measured drive at 1 s steps: up to 40 and back to standstill in two minutes.
    let rows: String = (0..=120).map(|t: i32| format!("{t},{}\n", 40 - (t - 60).abs() * 2 / 3)).collect();
    std::fs::write(ws.path().join("nightly/drives/steady.csv"), format!("time_s,speed_kmh\n{rows}")).unwrap();
    let manifest = |unit: &str| {
        let text = format!(
            "output = \"cols\"\nvehicles = [\"leaf-ze0\"]\n[[route]]\npath = \"drives/steady.csv\"\nspeed_unit = \"{unit}\"\n"
        );
        std::fs::write(ws.path().join("nightly/cols.toml"), text).unwrap();
    };
    let run = || run_in(ws.path(), &["portfolio", "nightly/cols.toml"]);
    let distance = || {
        let csv = String::from_utf8(read(ws.path().join("nightly/cols/results.csv"))).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "distance_km").expect("distance_km");
        csv.lines().nth(1).unwrap().split(',').nth(col).unwrap().to_string()
    };
    manifest("kmh");
    assert!(stderr(&run()).contains("0 reused"));
    let kmh = distance();
    assert!(stderr(&run()).contains("1 reused"), "unchanged: reused");
    // The unit changes the drive: recomputed, not the old numbers.
    manifest("mps");
    let out = run();
    assert!(stderr(&out).contains("0 reused"), "{}", stderr(&out));
    let mps: f64 = distance().parse().unwrap();
    // The simulated distance: the vehicle follows 144 km/h peaks a little behind.
    assert!((mps / kmh.parse::<f64>().unwrap() - 3.6).abs() < 0.05, "{kmh} km vs {mps} km");
    // A deleted page is recomputed (and stays there on later nights); so is an edited one.
    let folder = std::fs::read_dir(ws.path().join("nightly/cols/routes")).unwrap().next().unwrap().unwrap().path();
    std::fs::remove_file(folder.join("index.html")).unwrap();
    assert!(stderr(&run()).contains("0 reused"));
    assert!(folder.join("index.html").is_file(), "the page is back");
    assert!(stderr(&run()).contains("1 reused"));
    std::fs::write(folder.join("index.html"), "<p>edited</p>").unwrap();
    assert!(stderr(&run()).contains("0 reused"));
    assert!(String::from_utf8(read(folder.join("index.html"))).unwrap().len() > 100);
    let sums = String::from_utf8(read(folder.join("SHA256SUMS"))).unwrap();
    assert!(sums.lines().any(|l| l.ends_with("  index.html")), "{sums}");
}

#[test]
fn a_shard_with_a_forged_identity_or_page_is_refused() {
    let ws = workspace();
    shards(ws.path(), &[0, 1, 2]);
    assert_eq!(merge(ws.path(), "night-1").status.code(), Some(1));
    // What is published is copied, never hard-linked.
    #[cfg(unix)]
    for (name, _) in tree(&ws.path().join("night-1")) {
        use std::os::unix::fs::MetadataExt;
        assert_eq!(std::fs::metadata(ws.path().join("night-1").join(&name)).unwrap().nlink(), 1, "{name}");
    }
    // A route changes, its shard is not rerun, and tonight's identity is pasted into it.
    let hills = ws.path().join("nightly/drives/hills.csv");
    std::fs::write(&hills, std::fs::read_to_string(&hills).unwrap().replace("120,70", "120,75")).unwrap();
    let stale = shard_with(ws.path(), "drives/hills.csv");
    let rerun: Vec<usize> = (0..3).filter(|i| *i != stale).collect();
    shards(ws.path(), &rerun);
    let current = String::from_utf8(read(ws.path().join(format!("shards/shard-{}/portfolio.json", rerun[0])))).unwrap();
    let identity_of = |text: &str| text.split("\"input_identity\": \"").nth(1).unwrap()[..64].to_string();
    let tonight = identity_of(&current);
    edit_meta(ws.path(), stale, |t| t.replace(&identity_of(&t), &tonight));
    let out = merge(ws.path(), "night-2");
    assert_bad_input(&out, &[&format!("shards/shard-{stale}"), "run_key", "stale"]);
    assert!(!ws.path().join("night-2").exists());
    shards(ws.path(), &[stale]);
    assert_eq!(merge(ws.path(), "night-2").status.code(), Some(1), "{}", stderr(&merge(ws.path(), "night-2")));

    // An edited page, a missing page, an extra file: refused, naming the route folder.
    let victim = shard_with(ws.path(), "drives/city.csv");
    let routes = ws.path().join(format!("shards/shard-{victim}/routes"));
    let folder =
        std::fs::read_dir(&routes).unwrap().map(|e| e.unwrap().path()).find(|p| p.join("index.html").is_file());
    let folder = folder.expect("a route folder with a page");
    let page = folder.join("index.html");
    let original = read(page.clone());
    std::fs::write(&page, b"<p>forged</p>").unwrap();
    assert_bad_input(&merge(ws.path(), "m1"), &[&format!("shard-{victim}"), "differ from SHA256SUMS"]);
    std::fs::remove_file(&page).unwrap();
    assert_bad_input(&merge(ws.path(), "m2"), &[&format!("shard-{victim}"), "missing: index.html"]);
    std::fs::write(&page, &original).unwrap();
    std::fs::write(folder.join("extra.html"), b"x").unwrap();
    assert_bad_input(&merge(ws.path(), "m3"), &["not recorded: extra.html"]);
    std::fs::remove_file(folder.join("extra.html")).unwrap();
    assert_eq!(merge(ws.path(), "m4").status.code(), Some(1));
}

#[test]
fn ids_of_routes_outside_the_manifest_folder_are_relative_and_readable() {
    let ws = workspace();
    let city = ws.path().join("nightly/drives/city.csv");
    std::fs::create_dir_all(ws.path().join("m")).unwrap();
    let text = format!("output = \"out\"\nroutes = [{:?}]\nvehicles = [\"leaf-ze0\"]\n", city.display().to_string());
    std::fs::write(ws.path().join("m/portfolio.toml"), text).unwrap();
    let out = run_in(ws.path(), &["portfolio", "m/portfolio.toml"]);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
    let csv = String::from_utf8(read(ws.path().join("m/out/results.csv"))).unwrap();
    assert!(csv.contains(",../nightly/drives/city.csv,"), "{csv}");
    assert!(!csv.contains("//") && !csv.contains(&ws.path().display().to_string()), "{csv}");
}

#[test]
fn messages_are_bounded_and_terminal_output_is_escaped() {
    let dir = tempfile::tempdir().unwrap();
    // A 512 KiB header line without a speed column, a 1 MiB latitude: each message stays one
    // short line.
    let header = format!("time_s,{}\n0,1\n1,2\n", "x".repeat(512 << 10));
    std::fs::write(dir.path().join("wide.csv"), header).unwrap();
    let out = run_in(dir.path(), &["wide.csv"]);
    assert_bad_input(&out, &["wide.csv", "line 1", "a speed column"]);
    assert!(stderr(&out).len() < 1024, "{} bytes", stderr(&out).len());
    let gpx = format!(
        "<gpx version=\"1.1\"><trk><trkseg><trkpt lat=\"{}\" lon=\"1\"/></trkseg></trk></gpx>",
        "9".repeat(1 << 20)
    );
    std::fs::write(dir.path().join("wide.gpx"), gpx).unwrap();
    let out = run_in(dir.path(), &["wide.gpx"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).len() < 1024, "{} bytes", stderr(&out).len());
    // A track name with terminal controls, printed by `profile`.
    let evil = "<gpx version=\"1.1\"><trk><name>evil\u{1b}[2J\r</name><trkseg><trkpt lat=\"35\" lon=\"137\"/><trkpt lat=\"35.004\" lon=\"137\"/></trkseg></trk></gpx>";
    std::fs::write(dir.path().join("evil.gpx"), evil).unwrap();
    let out = run_in(dir.path(), &["profile", "evil.gpx", "--out", "p.csv"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = crate::util::stdout(&out);
    assert!(!text.contains('\u{1b}') && !text.contains('\r') && text.contains("evil\\e[2J"), "{text:?}");
    // A cycle file whose name holds a terminal control, in `simulate`'s table.
    let name = "evil\u{1b}[2J.csv";
    std::fs::write(dir.path().join(name), "time_s,speed_kmh\n0,0\n10,30\n20,0\n").unwrap();
    let out = run_in(dir.path(), &["simulate", "--cycle", name, "--vehicle", "leaf-ze0"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = crate::util::stdout(&out);
    assert!(!text.contains('\u{1b}') && text.contains("\\e[2J"), "{text:?}");
}

#[test]
fn counts_and_numbers_from_input_are_bounded() {
    let dir = tempfile::tempdir().unwrap();
    // 150 drives in one file (tracks of 450 m, 110 km apart): refused naming the bound.
    let mut gpx = String::from("<gpx version=\"1.1\">");
    for k in 0..150 {
        let lat = -75.0 + k as f64;
        gpx.push_str(&format!(
            "<trk><trkseg><trkpt lat=\"{lat}\" lon=\"137\"/><trkpt lat=\"{}\" lon=\"137\"/></trkseg></trk>",
            lat + 0.004
        ));
    }
    gpx.push_str("</gpx>");
    std::fs::write(dir.path().join("many.gpx"), gpx).unwrap();
    assert_bad_input(&run_in(dir.path(), &["many.gpx"]), &["many.gpx", "MAX_DRIVES_PER_FILE", "150"]);
    // A recorded track at 3,200 km/h (890 m per second, within the join distance).
    let mut fast = String::from("<gpx version=\"1.1\"><trk><trkseg>");
    for k in 0..40 {
        fast.push_str(&format!(
            "<trkpt lat=\"{}\" lon=\"137\"><time>2026-01-01T00:00:{k:02}Z</time></trkpt>",
            30.0 + k as f64 * 0.008
        ));
    }
    fast.push_str("</trkseg></trk></gpx>");
    std::fs::write(dir.path().join("fast.gpx"), fast).unwrap();
    assert_bad_input(&run_in(dir.path(), &["fast.gpx"]), &["fast.gpx", "SPEED_KMH"]);
    // A speed of 1e308 in a measured drive; a coast-down of 1e308 lb or a negative C.
    std::fs::write(dir.path().join("huge.csv"), "time_s,speed_kmh\n0,0\n1,1e308\n2,0\n").unwrap();
    assert_bad_input(&run_in(dir.path(), &["huge.csv"]), &["huge.csv", "SPEED_KMH"]);
    let coast = |w: &str, c: &str| {
        run_in(
            dir.path(),
            &[
                "vehicles",
                "from-coastdown",
                "--base",
                "leaf-ze0",
                "--test-weight-lb",
                w,
                "--a-lbf",
                "30",
                "--b-lbf-per-mph",
                "0.1",
                "--c-lbf-per-mph2",
                c,
            ],
        )
    };
    assert_bad_input(&coast("1e308", "0.02"), &["--test-weight-lb", "VEHICLE_MASS_KG"]);
    assert_bad_input(&coast("3300", "-0.02"), &["--c-lbf-per-mph2", "ROAD_LOAD_F2_N_PER_MPS2"]);
    assert!(coast("3300", "0.02").status.success());
}
