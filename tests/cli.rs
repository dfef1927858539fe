//! Command-line conventions: completions, man page, the bare invocation, one error prefix,
//! near-miss suggestions for names.

use crate::util::{assert_bad_input, run, stderr, stdout};

const SUBCOMMANDS: [&str; 13] = [
    "simulate",
    "profile",
    "cycles",
    "grids",
    "vehicles",
    "portfolio",
    "merge",
    "compare",
    "study",
    "scenario",
    "validate",
    "completions",
    "man",
];

#[test]
fn bare_invocation_prints_the_full_help() {
    let output = run(&[]);
    assert_eq!(output.status.code(), Some(2), "usage: nothing was done");
    let help = stderr(&output);
    for sub in SUBCOMMANDS {
        assert!(help.contains(&format!("  {sub} ")), "{sub} listed: {help}");
    }
    assert!(help.contains("--vehicle") && help.contains("--profile"), "the options too");
    assert!(!help.contains('\u{1b}'), "no terminal colour codes in a pipe");
    assert!(!help.contains("routes2report: routes2report"), "{help}");
}

#[test]
fn completions_and_man_page_cover_every_subcommand() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let output = run(&["completions", shell]);
        assert!(output.status.success(), "{shell}: {}", stderr(&output));
        let script = stdout(&output);
        for sub in ["simulate", "portfolio", "study", "validate"] {
            assert!(script.contains(sub), "{shell} completion knows {sub}");
        }
        assert!(script.contains("--vehicle"), "{shell} completion knows the flags");
    }
    let man = run(&["man"]);
    assert!(man.status.success(), "{}", stderr(&man));
    let page = stdout(&man);
    assert!(page.contains(".TH routes2report 1"), "{}", &page[..page.len().min(300)]);
    for sub in SUBCOMMANDS {
        assert!(page.contains(sub), "man page lists {sub}");
    }
    let dir = tempfile::tempdir().unwrap();
    let written = run(&["man", "--out", dir.path().to_str().unwrap()]);
    assert!(written.status.success(), "{}", stderr(&written));
    for sub in ["simulate", "portfolio", "completions"] {
        assert!(dir.path().join(format!("routes2report-{sub}.1")).is_file(), "page for {sub}");
    }
    assert!(run(&["completions", "tcsh"]).status.code() == Some(2), "unknown shell is a usage error");
}

#[test]
fn near_misses_get_a_suggestion() {
    let out = tempfile::tempdir().unwrap();
    let out = out.path().to_str().unwrap();
    assert_bad_input(&run(&["nedc", "--vehicle", "leaf-zeo", "--out", out]), &["--vehicle", "did you mean leaf-ze0?"]);
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedcc", "--vehicle", "leaf-ze0"]),
        &["--cycle", "did you mean nedc?"],
    );
    assert_bad_input(
        &run(&["simulate", "--cycle", "nedc", "--vehicle", "x5-40e", "--mode", "hybird"]),
        &["--mode", "did you mean hybrid?"],
    );
    assert_bad_input(
        &run(&["profile", "routes/nagoya.gpx", "--profile", "p1-randon", "--out", &format!("{out}/p.csv")]),
        &["--profile", "did you mean p1-random?"],
    );
    // No suggestion for a name far from every candidate.
    let far = run(&["simulate", "--cycle", "nedc", "--vehicle", "tesla-model-q"]);
    assert!(!stderr(&far).contains("did you mean"), "{}", stderr(&far));
}

#[test]
fn the_tool_and_the_parser_share_one_error_prefix() {
    let parser = stderr(&run(&["simulate", "--bogus"]));
    let tool = stderr(&run(&["simulate", "--cycle", "nedc", "--vehicle", "nope"]));
    let missing = stderr(&run(&["--out", "x"]));
    for text in [&parser, &tool, &missing] {
        assert!(text.starts_with("error: "), "{text}");
        assert!(!text.contains("routes2report: routes2report"), "{text}");
    }
    for sub in ["simulate", "portfolio", "validate", "completions"] {
        assert!(missing.contains(sub), "the missing-input error lists every subcommand: {missing}");
    }
}

/// Issue 25: the completions offer the built-in names for --vehicle, --mode and --grid (they
/// offered file names), while any file or name is still accepted and resolved by the tool.
#[test]
fn completions_offer_built_in_names() {
    let output = run(&["completions", "bash"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let script = stdout(&output);
    for name in ["leaf-ze0", "x5-40e", "plugin", "hybrid", "austria", "fr"] {
        assert!(script.contains(name), "bash completion offers {name}");
    }
    let fish = stdout(&run(&["completions", "fish"]));
    assert!(fish.contains("leaf-ze0") && fish.contains("electric"), "fish too");
}
