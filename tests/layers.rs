//! The layers of ARCHITECTURE.md, kept by test (the way rust-analyzer's tidy tests keep its
//! rules): every `crate::` path in `src/` (outside `#[cfg(test)]` modules), every path through a
//! renamed crate (`use crate as x`) and every `super::` / `super::super::` path is an import
//! edge from the file's module to the module it names. The source is read as code by a small
//! lexer ([`lex`]: comments and the contents of strings, raw strings and chars blanked), so
//! nothing inside a literal or a comment counts. An edge may point down a layer or
//! stay inside one; an edge up a layer fails, and so does any circle between modules (checked
//! on the modules two levels deep, so `ingest::drive <-> ingest::gpx` is a circle too). Each
//! failure names the file and line.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, lowest first; each top-level module of `src/` belongs to exactly one.
/// The same table is printed in ARCHITECTURE.md ("Layers").
const LAYERS: &[(&str, &[&str])] = &[
    ("foundation", &["units", "error", "text", "limits", "suggest", "output", "stats"]),
    ("input reading", &["input_file", "csv_input", "ingest"]),
    ("parameters and route", &["vehicle", "epa", "grid_factors", "scenario", "overrides", "cycle", "route", "profile"]),
    ("drive", &["drive"]),
    ("model", &["model"]),
    ("outputs", &["results", "report"]),
    ("jobs", &["job", "portfolio", "study", "validate"]),
    ("commands", &["cli", "commands", "lib", "main"]),
];

/// One import: from module path `from` (file `file`, line `line`) to the module path `to`.
#[derive(Debug, Clone)]
struct Edge {
    from: Vec<String>,
    to: Vec<String>,
    file: String,
    line: usize,
}

fn layer_of(top: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, modules)| modules.contains(&top))
}

/// The module path of a source file relative to `src/` (`ingest/gpx.rs` -> `[ingest, gpx]`).
fn module_path(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if let Some(last) = parts.last_mut() {
        *last = last.trim_end_matches(".rs").to_string();
    }
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// `text` read as code (issue 28): every comment (line, block, nested block, doc) and the
/// contents of every string, byte string, raw string and char literal become spaces, newlines
/// kept, so lines stay where they were and a `crate::`, `fn` or brace inside a literal or a
/// comment is not seen. Lifetimes and labels (`'a`) stay.
fn lex(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < chars.len() {
        let (c, next) = (chars[i], chars.get(i + 1).copied());
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                out.push(' ');
                i += 1;
            }
            continue;
        }
        if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < chars.len() {
                let pair = (chars[i], chars.get(i + 1).copied());
                if pair == ('/', Some('*')) || pair == ('*', Some('/')) {
                    depth += if pair.0 == '/' { 1 } else { -1 };
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                    continue;
                }
                out.push(blank(chars[i]));
                i += 1;
            }
            continue;
        }
        // Raw strings: r"...", r#"..."#, br##"..."## (a raw identifier r#type is no string).
        let after_ident = i > 0 && is_ident(chars[i - 1]);
        if !after_ident && (c == 'r' || (c == 'b' && next == Some('r'))) {
            let mut j = if c == 'b' { i + 2 } else { i + 1 };
            let hashes = chars[j.min(chars.len())..].iter().take_while(|&&h| h == '#').count();
            j += hashes;
            if chars.get(j) == Some(&'"') {
                out.extend(&chars[i..=j]);
                i = j + 1;
                while i < chars.len() {
                    if chars[i] == '"' && (1..=hashes).all(|h| chars.get(i + h) == Some(&'#')) {
                        out.extend(&chars[i..=i + hashes]);
                        i += 1 + hashes;
                        break;
                    }
                    out.push(blank(chars[i]));
                    i += 1;
                }
                continue;
            }
        }
        if c == '"' {
            out.push('"');
            i += 1;
            while i < chars.len() {
                match chars[i] {
                    '\\' => {
                        out.push(' ');
                        if let Some(&escaped) = chars.get(i + 1) {
                            out.push(blank(escaped));
                        }
                        i += 2;
                    }
                    '"' => {
                        out.push('"');
                        i += 1;
                        break;
                    }
                    other => {
                        out.push(blank(other));
                        i += 1;
                    }
                }
            }
            continue;
        }
        if c == '\'' {
            // A char literal ('{', '\'', '\n', '\u{1b}') becomes quotes around spaces.
            let end = if next == Some('\\') {
                (i + 3..chars.len().min(i + 12)).find(|&j| chars[j] == '\'')
            } else {
                (chars.get(i + 2) == Some(&'\'') && next != Some('\n')).then_some(i + 2)
            };
            if let Some(end) = end {
                out.push('\'');
                out.extend(std::iter::repeat_n(' ', end - i - 1));
                out.push('\'');
                i = end + 1;
                continue;
            }
        }
        out.push(c);
        i += 1;
    }
    out
}

/// The source read as code ([`lex`]) without the `#[cfg(test)] mod ... { }` block (tests may
/// use any layer).
fn code_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_tests = false;
    let mut pending_cfg_test = false;
    let mut depth: i64 = 0;
    let lexed = lex(text);
    for line in lexed.lines() {
        let trimmed = line.trim();
        if !in_tests && pending_cfg_test && trimmed.starts_with("mod ") && trimmed.ends_with('{') {
            in_tests = true;
            depth = 0;
        }
        if trimmed == "#[cfg(test)]" {
            pending_cfg_test = true;
        } else if !trimmed.is_empty() {
            pending_cfg_test = false;
        }
        if in_tests {
            depth += line.matches('{').count() as i64 - line.matches('}').count() as i64;
            if depth <= 0 {
                in_tests = false;
            }
            out.push(String::new());
            continue;
        }
        out.push(line.to_string());
    }
    out
}

/// The paths a `crate::` occurrence names: `crate::a::b::C` gives `[a, b, C]`; a group
/// `crate::{a::b, c}` gives each member.
fn paths_after(text: &str) -> Vec<Vec<String>> {
    let segments = |s: &str| -> Vec<String> {
        s.split("::")
            .map(|seg| seg.trim().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>())
            .take_while(|seg| !seg.is_empty())
            .collect()
    };
    let text = text.trim_start();
    if let Some(group) = text.strip_prefix('{') {
        let mut members = Vec::new();
        let (mut depth, mut current) = (0, String::new());
        for c in group.chars() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => {
                    members.push(current.clone());
                    break;
                }
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    members.push(std::mem::take(&mut current));
                    continue;
                }
                _ => {}
            }
            current.push(c);
        }
        members.iter().map(|m| segments(m)).filter(|p| !p.is_empty()).collect()
    } else {
        let end = text.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(text.len());
        let path = segments(&text[..end]);
        if path.is_empty() { Vec::new() } else { vec![path] }
    }
}

/// Every import edge of the source tree at `src`.
fn edges(src: &Path) -> Vec<Edge> {
    let mut files = Vec::new();
    collect_rs(src, &mut files);
    let mut out = Vec::new();
    for file in files {
        let relative = file.strip_prefix(src).unwrap().to_path_buf();
        let from = module_path(&relative);
        let text = std::fs::read_to_string(&file).unwrap();
        let lines = code_lines(&text);
        let joined = lines.join("\n");
        let file = format!("src/{}", relative.display());
        // `crate::` and every name `crate` is renamed to (`use crate as r2r;`).
        let mut roots = vec!["crate".to_string()];
        roots.extend(word_starts(&joined, "crate as ").into_iter().filter_map(|offset| {
            let alias: String = joined[offset + "crate as ".len()..].chars().take_while(|c| is_ident(*c)).collect();
            (!alias.is_empty()).then_some(alias)
        }));
        for root in &roots {
            let prefix = format!("{root}::");
            for offset in word_starts(&joined, &prefix) {
                let line = joined[..offset].matches('\n').count() + 1;
                for to in paths_after(&joined[offset + prefix.len()..]) {
                    out.push(Edge { from: from.clone(), to, file: file.clone(), line });
                }
            }
        }
        // `super::x` names a module relative to this one, `super::super::x` one further up: an
        // edge like any other (inside the same top-level module it counts for the circle check).
        for offset in word_starts(&joined, "super::") {
            if joined[..offset].ends_with(':') {
                continue;
            }
            let mut rest = &joined[offset..];
            let mut ups = 0;
            while let Some(tail) = rest.strip_prefix("super::") {
                ups += 1;
                rest = tail.trim_start();
            }
            if ups > from.len() {
                continue;
            }
            let line = joined[..offset].matches('\n').count() + 1;
            for tail in paths_after(rest) {
                let mut to = from[..from.len() - ups].to_vec();
                to.extend(tail);
                out.push(Edge { from: from.clone(), to, file: file.clone(), line });
            }
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Where `pattern` starts in `text` as a whole word (no identifier character before it).
fn word_starts(text: &str, pattern: &str) -> Vec<usize> {
    text.match_indices(pattern)
        .map(|(offset, _)| offset)
        .filter(|&offset| !text[..offset].chars().next_back().is_some_and(is_ident))
        .collect()
}

fn collect_rs(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            collect_rs(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") && !path.ends_with("tests.rs") {
            // A `tests.rs` file is a `#[cfg(test)] mod tests;` moved out of its module: test
            // code, which may use any layer.
            out.push(path);
        }
    }
}

/// The node of a module path for the circle check: its first two segments when the second is a
/// module of the tree (a file or folder), else the first.
fn node(path: &[String], modules: &BTreeSet<Vec<String>>) -> String {
    if path.len() >= 2 && modules.contains(&path[..2].to_vec()) {
        format!("{}::{}", path[0], path[1])
    } else {
        path[0].clone()
    }
}

/// The rule violations of the tree at `src`: upward edges and circles, one line each.
fn violations(src: &Path) -> Vec<String> {
    let all = edges(src);
    let mut problems = Vec::new();
    let mut modules: BTreeSet<Vec<String>> = BTreeSet::new();
    let mut files = Vec::new();
    collect_rs(src, &mut files);
    for file in &files {
        let path = module_path(file.strip_prefix(src).unwrap());
        for depth in 1..=path.len() {
            modules.insert(path[..depth].to_vec());
        }
    }
    for top in modules.iter().filter(|m| m.len() == 1) {
        if layer_of(&top[0]).is_none() {
            problems.push(format!(
                "src/{}: module `{}` is in no layer (add it to LAYERS and ARCHITECTURE.md)",
                top[0], top[0]
            ));
        }
    }
    // Upward edges between top-level modules.
    for edge in &all {
        let (from, to) = (&edge.from[0], &edge.to[0]);
        if from == to || !modules.contains(&vec![to.clone()]) {
            continue;
        }
        if let (Some(a), Some(b)) = (layer_of(from), layer_of(to)) {
            if b > a {
                problems.push(format!(
                    "{}:{}: `{from}` ({}) imports `crate::{}` ({}): an import up a layer",
                    edge.file,
                    edge.line,
                    LAYERS[a].0,
                    edge.to.join("::"),
                    LAYERS[b].0
                ));
            }
        }
    }
    // Circles between nodes (modules two levels deep).
    let mut graph: BTreeMap<String, BTreeMap<String, (String, usize)>> = BTreeMap::new();
    for edge in &all {
        if !modules.contains(&vec![edge.to[0].clone()]) {
            continue;
        }
        // An import up a layer is reported above; it does not count again as part of a circle.
        if let (Some(la), Some(lb)) = (layer_of(&edge.from[0]), layer_of(&edge.to[0]))
            && lb > la
        {
            continue;
        }
        let (a, b) = (node(&edge.from, &modules), node(&edge.to, &modules));
        if a != b && !b.starts_with(&format!("{a}::")) && !a.starts_with(&format!("{b}::")) {
            graph.entry(a).or_default().entry(b).or_insert((edge.file.clone(), edge.line));
        }
    }
    for cycle in circles(&graph) {
        let steps: Vec<String> = cycle
            .windows(2)
            .map(|w| {
                let (file, line) = &graph[&w[0]][&w[1]];
                format!("{} -> {} ({file}:{line})", w[0], w[1])
            })
            .collect();
        problems.push(format!("import circle: {}", steps.join(", ")));
    }
    problems
}

/// One circle per strongly connected component with more than one node (Tarjan's algorithm),
/// as a closed walk `[a, b, ..., a]`.
fn circles(graph: &BTreeMap<String, BTreeMap<String, (String, usize)>>) -> Vec<Vec<String>> {
    let nodes: BTreeSet<&String> = graph.keys().chain(graph.values().flat_map(|m| m.keys())).collect();
    let mut out = Vec::new();
    let mut done: BTreeSet<String> = BTreeSet::new();
    for start in nodes {
        if done.contains(start) {
            continue;
        }
        // Breadth-first search for the shortest way back to `start`.
        let mut previous: BTreeMap<String, String> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([start.clone()]);
        let mut found = None;
        while let Some(n) = queue.pop_front() {
            for next in graph.get(&n).map(|m| m.keys().cloned().collect::<Vec<_>>()).unwrap_or_default() {
                if &next == start {
                    found = Some(n.clone());
                    break;
                }
                if !previous.contains_key(&next) {
                    previous.insert(next.clone(), n.clone());
                    queue.push_back(next);
                }
            }
            if found.is_some() {
                break;
            }
        }
        if let Some(last) = found {
            let mut walk = vec![start.clone()];
            let mut n = last;
            let mut back = vec![n.clone()];
            while &n != start {
                match previous.get(&n) {
                    Some(p) if p != start => {
                        back.push(p.clone());
                        n = p.clone();
                    }
                    _ => break,
                }
            }
            back.reverse();
            walk.extend(back);
            walk.push(start.clone());
            for n in &walk {
                done.insert(n.clone());
            }
            out.push(walk);
        }
    }
    out
}

#[test]
fn imports_point_down_the_layers_and_close_no_circle() {
    let src = crate::util::root().join("src");
    let problems = violations(&src);
    assert!(problems.is_empty(), "{} layer rule violation(s):\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn architecture_md_lists_the_same_layers() {
    let text = std::fs::read_to_string(crate::util::root().join("ARCHITECTURE.md")).unwrap();
    for (name, modules) in LAYERS {
        let row = text
            .lines()
            .find(|l| l.trim_start().starts_with('|') && l.contains(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("ARCHITECTURE.md has no layer row `| {name} |`"));
        for module in *modules {
            let root = crate::util::root().join("src");
            assert!(
                root.join(format!("{module}.rs")).is_file() || root.join(module).join("mod.rs").is_file(),
                "LAYERS names `{module}`, which is not a module of src/"
            );
            assert!(
                row.contains(&format!("`{module}`")),
                "ARCHITECTURE.md's `{name}` row does not name `{module}`: {row}"
            );
        }
    }
}

/// Issue 28: ARCHITECTURE.md is a map, not a notebook: no line over 200 characters (a reading's
/// cell is one sentence; measurements go to CHANGELOG.md or an example's output).
#[test]
fn architecture_md_has_no_line_over_200_characters() {
    let text = std::fs::read_to_string(crate::util::root().join("ARCHITECTURE.md")).unwrap();
    let long = long_lines(&text, 200);
    assert!(long.is_empty(), "ARCHITECTURE.md lines over 200 characters:\n{}", long.join("\n"));
}

/// The lines of `text` longer than `max` characters (not bytes), as `line N: M characters`.
fn long_lines(text: &str, max: usize) -> Vec<String> {
    text.lines()
        .enumerate()
        .map(|(k, line)| (k + 1, line.chars().count()))
        .filter(|&(_, n)| n > max)
        .map(|(k, n)| format!("line {k}: {n} characters"))
        .collect()
}

#[test]
fn the_line_check_counts_characters_and_names_the_line() {
    let ok = format!("{}\n{}\n", "a".repeat(200), "é".repeat(200));
    assert!(long_lines(&ok, 200).is_empty(), "200 characters (400 bytes of é) pass");
    let text = format!("short\n{}\n", "x".repeat(201));
    assert_eq!(long_lines(&text, 200), ["line 2: 201 characters"]);
}

/// A test of the test: a small tree with an upward import and a circle is refused, with the
/// file and line named; the same tree without them passes.
#[test]
fn the_layer_check_catches_an_upward_import_and_a_circle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let write = |rel: &str, text: &str| write_source(&src, rel, text);
    write("lib.rs", "pub mod units;\npub mod model;\npub mod ingest;\n");
    write("units.rs", "pub const G: f64 = 9.81;\n");
    write("model/mod.rs", "use crate::units::G;\n// use crate::report::X; (a comment is no import)\n");
    write("ingest/mod.rs", "pub mod gpx;\npub mod drive;\n");
    write("ingest/gpx.rs", "use crate::units::G;\n");
    write("ingest/drive.rs", "use super::gpx;\n#[cfg(test)]\nmod tests {\n    use crate::model::X;\n}\n");
    assert_eq!(violations(&src), Vec::<String>::new());

    // Up a layer: units (foundation) imports the model.
    write("units.rs", "pub const G: f64 = 9.81;\nfn f() { let _ = crate::model::step(); }\n");
    // A circle inside one layer: ingest::gpx uses ingest::drive, which uses ingest::gpx.
    write("ingest/gpx.rs", "use crate::{units::G, ingest::drive::Samples};\n");
    let problems = violations(&src);
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with("src/units.rs:2:") && p.contains("crate::model::step") && p.contains("up a layer")),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.contains("import circle") && p.contains("ingest::gpx") && p.contains("ingest::drive")),
        "{problems:?}"
    );
    // The upward import is reported once, not a second time as a circle with the model's own
    // import of units.
    assert_eq!(problems.len(), 2, "{problems:?}");
}

/// What precedes `fn` on a line, without attributes (`#[inline]`) and with a visibility's path
/// (`pub(in crate::model)`) dropped, so `#[inline] pub(in crate::x) fn` reads as `pub fn`.
fn fn_head(head: &str) -> String {
    // The length of the bracketed group `s` starts with.
    let group = |s: &str, open: char, close: char| -> usize {
        let mut depth = 0;
        for (k, d) in s.char_indices() {
            if d == open {
                depth += 1;
            } else if d == close {
                depth -= 1;
                if depth == 0 {
                    return k + d.len_utf8();
                }
            }
        }
        s.len()
    };
    let mut out = String::new();
    let mut rest = head;
    while let Some(c) = rest.chars().next() {
        if rest.starts_with("#[") {
            rest = &rest[1 + group(&rest[1..], '[', ']')..];
            out.push(' ');
        } else if c == '(' && out.ends_with("pub") {
            rest = &rest[group(rest, '(', ')')..];
        } else {
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// Every `fn` of `text` with its first line (1-based) and its length in lines.
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<String> = lex(text).lines().map(str::to_string).collect();
    let mut out = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let Some(pos) = word_starts(trimmed, "fn ").first().copied() else { continue };
        let head = fn_head(&trimmed[..pos]);
        let is_fn = head.split_whitespace().all(|w| ["pub", "const", "async", "unsafe", "extern", "\"\""].contains(&w));
        if !is_fn || trimmed.trim_end().ends_with(';') {
            continue;
        }
        let name: String = trimmed[pos + 3..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        let (mut depth, mut opened) = (0i64, false);
        for (k, l) in lines.iter().enumerate().skip(start) {
            if l.contains('{') {
                opened = true;
            }
            depth += l.matches('{').count() as i64 - l.matches('}').count() as i64;
            if opened && depth <= 0 {
                out.push((name.clone(), start + 1, k - start + 1));
                break;
            }
            if !opened && l.trim_end().ends_with(';') {
                break;
            }
        }
    }
    out
}

/// Issue 20: functions a reader can hold (at most 100 lines) and files of at most 1,000
/// lines in `src/` (a module's unit tests may sit in its own `tests.rs`, which is exempt).
#[test]
fn no_function_over_100_lines_and_no_file_over_1000() {
    let src = crate::util::root().join("src");
    let mut files = Vec::new();
    collect_rs(&src, &mut files);
    let mut problems = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let name = format!("src/{}", file.strip_prefix(&src).unwrap().display());
        let lines = text.lines().count();
        if lines > 1000 {
            problems.push(format!("{name}: {lines} lines (at most 1,000: split it by responsibility)"));
        }
        for (function, line, length) in function_lengths(&text) {
            if length > 100 {
                problems.push(format!("{name}:{line}: fn {function} is {length} lines (at most 100)"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A test of the test (issue 28): the blind spots of a text search are covered by the lexer: an
/// upward `super::super::` path, a path through `use crate as x`, and no edge from a `crate::`
/// inside a string, a raw string, a char's neighbourhood or a comment.
#[test]
fn the_layer_check_reads_code_not_text() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let write = |rel: &str, text: &str| write_source(&src, rel, text);
    write("lib.rs", "pub mod units;\npub mod model;\n");
    write("model/mod.rs", "use crate::units::G;\n");
    write(
        "units/mod.rs",
        concat!(
            "pub mod inner;\n",
            "pub const G: f64 = 9.81;\n",
            "const A: &str = \"crate::model::step\"; // crate::model::step\n",
            "const B: &str = r#\"a \" crate::model::x\"#;\n",
            "/* crate::model::y /* nested */ crate::model::z */\n",
            "const C: char = '\"'; const D: &str = \"\\\" crate::model::w\";\n",
            "fn f<'a>(x: &'a str) -> &'a str { x }\n",
        ),
    );
    write("units/inner.rs", "pub fn g() -> f64 { super::G }\n");
    assert_eq!(violations(&src), Vec::<String>::new());

    write("units/inner.rs", "pub fn g() -> f64 { super::G }\nfn h() { super::super::model::step(); }\n");
    let problems = violations(&src);
    assert!(
        problems.iter().any(|p| p.starts_with("src/units/inner.rs:2:") && p.contains("crate::model::step")),
        "{problems:?}"
    );
    write("units/inner.rs", "use crate as r2r;\nfn h() { r2r::model::step(); }\n");
    let problems = violations(&src);
    assert!(
        problems.iter().any(|p| p.starts_with("src/units/inner.rs:2:") && p.contains("up a layer")),
        "{problems:?}"
    );
}

/// A test of the test (issue 28): a one-line `#[inline] fn` and a `pub(in ...) fn` are
/// functions too, and a `fn` inside a string or comment is none.
#[test]
fn the_length_check_sees_attributes_and_restricted_visibility() {
    let body: String = (0..120).map(|k| format!("    let x{k} = 1;\n")).collect();
    let text = format!(
        "#[inline] fn one() {{\n{body}}}\n#[must_use] pub(in crate::model) fn two() -> u8 {{\n{body}    0\n}}\n\
         const S: &str = \"fn three() {{\";\n// fn four() {{\n"
    );
    let found: Vec<(String, usize)> = function_lengths(&text).into_iter().map(|(name, _, n)| (name, n)).collect();
    assert_eq!(found, [("one".to_string(), 122), ("two".to_string(), 123)]);
}

#[test]
fn the_length_check_sees_a_long_function_and_ignores_braces_in_strings() {
    let body: String = (0..120).map(|k| format!("    let x{k} = \"{{\";\n")).collect();
    let text = format!("pub fn long() {{\n{body}}}\n\nfn short() -> char {{\n    '{{'\n}}\n");
    let found = function_lengths(&text);
    assert_eq!(found, vec![("long".to_string(), 1, 122), ("short".to_string(), 124, 3)]);
}

/// Writes `text` to `src/rel` of a test tree, making its folders.
fn write_source(src: &std::path::Path, rel: &str, text: &str) {
    let path = src.join(rel);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}
