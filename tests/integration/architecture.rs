//! The layers of ARCHITECTURE.md, checked: no module of `src/` uses one of a higher layer, and the
//! graph of the top-level modules has no cycle.
//!
//! The graph is read from the source, without compiling it: every `crate::X` path (`use
//! crate::X::...`, `crate::X::f(...)`, the names of `use crate::{X, Y::...}`, and `crate::Name`
//! of a name that `lib.rs` re-exports from `X`) outside comments, string literals and
//! `#[cfg(test)]` items (test modules, inline or in their own files) is an edge from the file's
//! top-level module to `X`.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A use of module `to` at `line` of a file, spelled `path`.
#[derive(Debug, Clone, PartialEq)]
struct Reference {
    to: String,
    line: usize,
    path: String,
}

/// `text` with comments, string and character literals blanked out (each of their characters but
/// newlines replaced by a space, so that lines keep their numbers).
fn strip_comments_and_strings(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if let Some(hashes) = raw_string_start(&c, i) {
            // r"..", r#".."#, br#".."#: up to the quote followed by as many hashes.
            let open = c[i..].iter().position(|&ch| ch == '"').unwrap() + i;
            for &ch in &c[i..=open] {
                blank(&mut out, ch);
            }
            i = open + 1;
            while i < c.len() {
                let closes = c[i] == '"' && (1..=hashes).all(|k| c.get(i + k) == Some(&'#'));
                if closes {
                    for _ in 0..=hashes {
                        out.push(' ');
                    }
                    i += hashes + 1;
                    break;
                }
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    blank(&mut out, c[i]);
                    i += 1;
                }
                if i < c.len() {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == 'b'
            && next == Some('"')
            && !is_ident(c.get(i.wrapping_sub(1)).copied(), i)
        {
            // A byte string: blank the `b`, the literal follows.
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\u{..}'), or a lifetime ('a), which stays.
            let end = if next == Some('\\') {
                c[i + 2..].iter().position(|&ch| ch == '\'').map(|p| p + i + 2)
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(end) => {
                    for &ch in &c[i..=end] {
                        blank(&mut out, ch);
                    }
                    i = end + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Whether `ch` (the character before position `i`) continues an identifier.
fn is_ident(ch: Option<char>, i: usize) -> bool {
    i > 0 && ch.is_some_and(|ch| ch.is_alphanumeric() || ch == '_')
}

/// The number of hashes of a raw string starting at `i` (`r"`, `r#"`, `br##"`, ...).
fn raw_string_start(c: &[char], i: usize) -> Option<usize> {
    if is_ident(c.get(i.wrapping_sub(1)).copied(), i) {
        return None;
    }
    let mut j = i;
    if c.get(j) == Some(&'b') {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = c[j..].iter().take_while(|&&ch| ch == '#').count();
    (c.get(j + hashes) == Some(&'"')).then_some(hashes)
}

/// `code` (already without comments and strings) with every `#[cfg(test)]` item blanked out,
/// and the names of the `#[cfg(test)] mod name;` whose files are test code.
fn strip_test_items(code: &str) -> (String, Vec<String>) {
    let c: Vec<char> = code.chars().collect();
    let mut out: Vec<char> = c.clone();
    let mut test_modules = Vec::new();
    let mut i = 0;
    while let Some(start) = find_cfg_test(&c, i) {
        let mut j = start;
        // The attribute itself, then any further attributes of the item.
        loop {
            while j < c.len() && c[j].is_whitespace() {
                j += 1;
            }
            if c.get(j) == Some(&'#') {
                j = skip_balanced(&c, c[j + 1..].iter().position(|&ch| ch == '[').unwrap() + j + 1);
            } else {
                break;
            }
        }
        let item_start = j;
        // An item ends at a `;` outside brackets, or at the `}` closing its first `{`; anything
        // else (a field, a match arm, an expression) also at a `,` outside brackets or at the
        // bracket that closes the one it is in.
        let first_word: String =
            c[j..].iter().take_while(|ch| ch.is_alphanumeric() || **ch == '_').collect();
        let is_item = ITEM_KEYWORDS.contains(&first_word.as_str());
        let mut depth = 0usize;
        while j < c.len() {
            match c[j] {
                '(' | '[' => depth += 1,
                ')' | ']' | '}' if depth == 0 => break,
                ')' | ']' => depth -= 1,
                ';' if depth == 0 => {
                    j += 1;
                    break;
                }
                ',' if depth == 0 && !is_item => {
                    j += 1;
                    break;
                }
                '{' if depth == 0 => {
                    j = skip_balanced(&c, j);
                    break;
                }
                '{' => j = skip_balanced(&c, j) - 1,
                _ => {}
            }
            j += 1;
        }
        let item: String = c[item_start..j.min(c.len())].iter().collect();
        let words: Vec<&str> = item
            .split(|ch: char| !(ch.is_alphanumeric() || ch == '_'))
            .filter(|w| !w.is_empty())
            .collect();
        if let Some(k) = words.iter().position(|w| *w == "mod") {
            if item.trim_end().ends_with(';') {
                if let Some(name) = words.get(k + 1) {
                    test_modules.push(name.to_string());
                }
            }
        }
        for ch in out.iter_mut().take(j.min(c.len())).skip(start) {
            if *ch != '\n' {
                *ch = ' ';
            }
        }
        i = j.max(start + 1);
    }
    (out.into_iter().collect(), test_modules)
}

/// The words an item can start with (after its attributes).
const ITEM_KEYWORDS: &[&str] = &[
    "pub",
    "fn",
    "mod",
    "use",
    "impl",
    "struct",
    "enum",
    "union",
    "const",
    "static",
    "type",
    "trait",
    "unsafe",
    "extern",
    "async",
    "macro_rules",
    "let",
];

/// The position of the next `#[cfg(test)]` (spaces allowed inside) at or after `from`.
fn find_cfg_test(c: &[char], from: usize) -> Option<usize> {
    let mut i = from;
    while i < c.len() {
        if c[i] == '#' {
            let squeezed: String =
                c[i..c.len().min(i + 40)].iter().filter(|ch| !ch.is_whitespace()).collect();
            if squeezed.starts_with("#[cfg(test)]") {
                return Some(i);
            }
        }
        i += 1;
    }
    None
}

/// The position just after the bracket that closes the one at `open` (`(`, `[` or `{`).
fn skip_balanced(c: &[char], open: usize) -> usize {
    let mut depth = 0usize;
    let mut j = open;
    while j < c.len() {
        match c[j] {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => {
                depth -= 1;
                if depth == 0 {
                    return j + 1;
                }
            }
            _ => {}
        }
        j += 1;
    }
    c.len()
}

/// The `crate::` paths of `code` (without comments, strings and test items) that name a
/// top-level module of `modules`, or a name that the crate root re-exports from one
/// (`reexports`: name to module).
fn crate_references(
    code: &str,
    modules: &BTreeSet<String>,
    reexports: &BTreeMap<String, String>,
) -> Vec<Reference> {
    let c: Vec<char> = code.chars().collect();
    let line_of = |pos: usize| c[..pos].iter().filter(|&&ch| ch == '\n').count() + 1;
    let ident_at = |mut j: usize| {
        let start = j;
        while j < c.len() && (c[j].is_alphanumeric() || c[j] == '_') {
            j += 1;
        }
        (c[start..j].iter().collect::<String>(), j)
    };
    let skip_space = |mut j: usize| {
        while j < c.len() && c[j].is_whitespace() {
            j += 1;
        }
        j
    };
    let resolve = |name: &str| {
        if modules.contains(name) {
            Some(name.to_string())
        } else {
            reexports.get(name).cloned()
        }
    };
    let mut found = Vec::new();
    let mut i = 0;
    while i + 5 <= c.len() {
        let word_start = i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_');
        if !(c[i] == 'c' && word_start && c[i..i + 5].iter().copied().eq("crate".chars())) {
            i += 1;
            continue;
        }
        let mut j = skip_space(i + 5);
        if !(c.get(j) == Some(&':') && c.get(j + 1) == Some(&':')) {
            i += 5;
            continue;
        }
        j = skip_space(j + 2);
        if c.get(j) == Some(&'{') {
            // `crate::{a, b::c, d::{e, f}}`: the first name of each item at depth 1.
            let end = skip_balanced(&c, j);
            let mut depth = 0;
            let mut expect_name = true;
            let mut k = j;
            while k < end {
                match c[k] {
                    '{' => {
                        depth += 1;
                        expect_name = depth == 1;
                        k += 1;
                    }
                    '}' => {
                        depth -= 1;
                        k += 1;
                    }
                    ',' if depth == 1 => {
                        expect_name = true;
                        k += 1;
                    }
                    ch if expect_name && depth == 1 && (ch.is_alphabetic() || ch == '_') => {
                        let (name, after) = ident_at(k);
                        if let Some(to) = resolve(&name) {
                            let path = format!("crate::{{{name}, ..}}");
                            found.push(Reference { to, line: line_of(k), path });
                        }
                        expect_name = false;
                        k = after;
                    }
                    _ => k += 1,
                }
            }
            i = end;
        } else {
            let (name, after) = ident_at(j);
            if let Some(to) = resolve(&name) {
                // The path as written, up to its end, for the message.
                let mut e = after;
                while e < c.len() && (c[e].is_alphanumeric() || c[e] == '_' || c[e] == ':') {
                    e += 1;
                }
                let rest: String = c[after..e].iter().collect();
                let path = format!("crate::{name}{}", rest.trim_end_matches(':'));
                found.push(Reference { to, line: line_of(i), path });
            }
            i = after.max(i + 5);
        }
    }
    found
}

/// The layers of ARCHITECTURE.md's table: module name to layer number. Rows are
/// `| <number> | `module`, `module` | ... |`.
fn parse_layers(markdown: &str) -> Result<BTreeMap<String, u32>, String> {
    let mut layers = BTreeMap::new();
    for row in markdown.lines().map(str::trim).filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
        let Ok(layer) = cells[0].parse::<u32>() else { continue };
        let modules = cells.get(1).ok_or(format!("layer {layer}: no modules in `{row}`"))?;
        for name in modules.split(',').map(|m| m.trim().trim_matches('`')).filter(|m| !m.is_empty())
        {
            if let Some(earlier) = layers.insert(name.to_string(), layer) {
                return Err(format!("`{name}` is in layers {earlier} and {layer}"));
            }
        }
    }
    if layers.is_empty() {
        return Err("no table of layers (rows `| <layer> | `module`, ... | ... |`)".into());
    }
    Ok(layers)
}

/// The names that `lib.rs` re-exports at the crate root, and the module each comes from
/// (`pub use error::{Error, Result};`).
fn root_reexports(lib: &str) -> BTreeMap<String, String> {
    let code = strip_comments_and_strings(lib);
    let mut names = BTreeMap::new();
    for statement in code.split(';') {
        let statement = statement.trim();
        let Some(path) = statement.strip_prefix("pub use ") else { continue };
        let path = path.trim().trim_start_matches("crate::").trim_start_matches("self::");
        let Some((module, rest)) = path.split_once("::") else { continue };
        let rest = rest.trim().trim_start_matches('{').trim_end_matches('}');
        for item in rest.split(',') {
            let name = item.split(" as ").last().unwrap_or("").trim();
            if !name.is_empty() && !name.contains("::") {
                names.insert(name.to_string(), module.trim().to_string());
            }
        }
    }
    names
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// The top-level module of a file of `src/` (`src/sim/engine.rs` is in `sim`); `None` for the
/// crate root and the binary.
fn top_module(relative: &Path) -> Option<String> {
    let first = relative.components().next()?.as_os_str().to_str()?.to_string();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (!matches!(name.as_str(), "lib" | "main")).then_some(name)
}

/// The module graph of a source tree given as `(path relative to src, text)`: for each file
/// of each top-level module, the references to other top-level modules. Files of test modules
/// declared `#[cfg(test)] mod name;` are left out.
fn module_graph(
    files: &[(PathBuf, String)],
    modules: &BTreeSet<String>,
    reexports: &BTreeMap<String, String>,
) -> BTreeMap<String, Vec<(PathBuf, Reference)>> {
    let mut test_files = BTreeSet::new();
    let mut stripped = Vec::new();
    for (path, text) in files {
        let (code, test_modules) = strip_test_items(&strip_comments_and_strings(text));
        // `a/b.rs` and `a/b/mod.rs` declare their children in `a/b/`; `a/mod.rs`, in `a/`.
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let dir = match stem {
            "mod" | "lib" | "main" => path.parent().unwrap_or(Path::new("")).to_path_buf(),
            _ => path.with_extension(""),
        };
        for m in test_modules {
            test_files.insert(dir.join(format!("{m}.rs")));
            test_files.insert(dir.join(&m));
        }
        stripped.push((path.clone(), code));
    }
    let mut graph: BTreeMap<String, Vec<(PathBuf, Reference)>> = BTreeMap::new();
    for (path, code) in stripped {
        if test_files.iter().any(|t| path.starts_with(t)) {
            continue;
        }
        let Some(from) = top_module(&path) else { continue };
        let entry = graph.entry(from.clone()).or_default();
        for r in crate_references(&code, modules, reexports) {
            if r.to != from {
                entry.push((path.clone(), r));
            }
        }
    }
    graph
}

/// A cycle of the graph (its modules, the first repeated at the end), if it has one.
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_string(), 1);
        stack.push(node.to_string());
        for next in edges.get(node).into_iter().flatten() {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|m| m == next).unwrap();
                    let mut cycle = stack[start..].to_vec();
                    cycle.push(next.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(cycle) = visit(next, edges, state, stack) {
                        return Some(cycle);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in edges.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(cycle) = visit(node, edges, &mut state, &mut Vec::new()) {
                return Some(cycle);
            }
        }
    }
    None
}

/// Every breach of the layers in `graph`: module missing from the table, import of a higher
/// layer, cycle. Empty when the architecture holds.
fn breaches(
    graph: &BTreeMap<String, Vec<(PathBuf, Reference)>>,
    modules: &BTreeSet<String>,
    layers: &BTreeMap<String, u32>,
) -> Vec<String> {
    let mut problems = Vec::new();
    for m in modules {
        if !layers.contains_key(m) {
            problems.push(format!("module `{m}` is in no layer of ARCHITECTURE.md's table"));
        }
    }
    for m in layers.keys() {
        if !modules.contains(m) {
            problems.push(format!("ARCHITECTURE.md names a module `{m}` that src/ does not have"));
        }
    }
    for (from, references) in graph {
        for (path, r) in references {
            if let (Some(&a), Some(&b)) = (layers.get(from), layers.get(&r.to)) {
                if b > a {
                    problems.push(format!(
                        "src/{}:{}: `{}`: `{from}` (layer {a}) imports `{}` (layer {b}), a higher \
                         layer",
                        path.display(),
                        r.line,
                        r.path,
                        r.to
                    ));
                }
            }
        }
    }
    let edges: BTreeMap<String, BTreeSet<String>> = graph
        .iter()
        .map(|(from, refs)| (from.clone(), refs.iter().map(|(_, r)| r.to.clone()).collect()))
        .collect();
    if let Some(cycle) = find_cycle(&edges) {
        let mut message = format!("the module graph has a cycle: {}", cycle.join(" -> "));
        for pair in cycle.windows(2) {
            if let Some((path, r)) = graph[&pair[0]].iter().find(|(_, r)| r.to == pair[1]) {
                let _ = write!(message, "\n  src/{}:{}: `{}`", path.display(), r.line, r.path);
            }
        }
        problems.push(message);
    }
    problems
}

/// The top-level modules of `src/`: its `.rs` files but `lib.rs` and `main.rs`, and its
/// folders.
fn modules_of(src: &Path) -> BTreeSet<String> {
    let mut modules = BTreeSet::new();
    for entry in std::fs::read_dir(src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if path.is_dir()
            || (path.extension().is_some_and(|e| e == "rs") && name != "lib" && name != "main")
        {
            modules.insert(name);
        }
    }
    modules
}

#[test]
fn modules_import_only_their_layer_and_those_below_without_cycles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("src");
    let markdown = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let layers = parse_layers(&markdown).unwrap_or_else(|e| panic!("ARCHITECTURE.md: {e}"));
    let modules = modules_of(&src);
    let reexports = root_reexports(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    let files: Vec<(PathBuf, String)> = rust_files(&src)
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p.strip_prefix(&src).unwrap().to_path_buf(), text)
        })
        .collect();
    let graph = module_graph(&files, &modules, &reexports);
    // Not vacuous: the graph has the edges every layer is built on.
    let uses = |a: &str, b: &str| graph.get(a).is_some_and(|r| r.iter().any(|(_, r)| r.to == b));
    assert!(uses("metrics", "data") && uses("pipeline", "config") && uses("commands", "pipeline"));
    let problems = breaches(&graph, &modules, &layers);
    assert!(
        problems.is_empty(),
        "the layers of ARCHITECTURE.md do not hold:\n{}",
        problems.join("\n")
    );
}

// The checker's own parts, on synthetic sources: it must see what it is meant to.

fn names(list: &[&str]) -> BTreeSet<String> {
    list.iter().map(|s| s.to_string()).collect()
}

fn graph_of(
    files: &[(&str, &str)],
    modules: &[&str],
) -> BTreeMap<String, Vec<(PathBuf, Reference)>> {
    let files: Vec<(PathBuf, String)> =
        files.iter().map(|(p, t)| (PathBuf::from(p), t.to_string())).collect();
    let reexports = root_reexports("pub use error::{Error, Result};");
    module_graph(&files, &names(modules), &reexports)
}

fn targets(graph: &BTreeMap<String, Vec<(PathBuf, Reference)>>, from: &str) -> Vec<String> {
    graph.get(from).map(|r| r.iter().map(|(_, r)| r.to.clone()).collect()).unwrap_or_default()
}

const LAYERS: &str =
    "| layer | modules | owns |\n|---|---|---|\n| 0 | `error` | |\n| 1 | `data` | |\n\
                      | 2 | `metrics`, `sim` | |\n";

#[test]
fn an_upward_import_is_reported_with_its_file_line_and_path() {
    let layers = parse_layers(LAYERS).unwrap();
    assert_eq!(layers["sim"], 2);
    let modules = names(&["error", "data", "metrics", "sim"]);
    let graph = graph_of(
        &[
            ("data/mod.rs", "use crate::error::Error;\n\nfn f() { crate::metrics::score(); }\n"),
            ("metrics.rs", "use crate::error::Error;\n"),
        ],
        &["error", "data", "metrics", "sim"],
    );
    let problems = breaches(&graph, &modules, &layers);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].starts_with("src/data/mod.rs:3: `crate::metrics::score`"),
        "{}",
        problems[0]
    );
    assert!(
        problems[0].contains("`data` (layer 1) imports `metrics` (layer 2)"),
        "{}",
        problems[0]
    );
}

#[test]
fn grouped_imports_and_root_reexports_count() {
    let graph = graph_of(
        &[("data.rs", "use crate::{\n    error::{self, Location},\n    sim::{a, b::c},\n};\nuse crate::{Result};\n")],
        &["error", "data", "sim"],
    );
    assert_eq!(targets(&graph, "data"), ["error", "sim", "error"]);
}

#[test]
fn comments_strings_and_test_code_do_not_count() {
    let source = r####"
        //! See [`crate::sim`].
        /* crate::sim /* nested crate::sim */ crate::sim */
        const A: &str = "crate::sim";
        const B: &str = r#"crate::sim "quoted""#;
        const C: char = '"';
        fn life<'a>(x: &'a str) -> &'a str { x }
        #[cfg(test)]
        fn helper() { crate::sim::run(); }
        #[cfg(test)]
        use crate::sim::Thing;
        #[cfg(test)]
        #[allow(unused)]
        pub(crate) mod tests {
            use crate::sim::Other;
            fn f() { if true { crate::sim::g(); } }
        }
        #[cfg(test)]
        mod more;
        struct S { #[cfg(test)] a: crate::sim::X, b: crate::error::E }
        fn real() { crate::error::f(); }
    "####;
    let graph = graph_of(
        &[
            ("data/mod.rs", source),
            ("data/more.rs", "use crate::sim::x;"),
            ("data/more/deep.rs", "use crate::sim::y;"),
        ],
        &["error", "data", "sim"],
    );
    assert_eq!(targets(&graph, "data"), ["error", "error"]);
}

#[test]
fn a_cycle_is_found_and_named() {
    let graph = graph_of(
        &[
            ("data.rs", "use crate::metrics::X;"),
            ("metrics.rs", "use crate::sim::Y;"),
            ("sim.rs", "fn f() { crate::data::g() }"),
        ],
        &["data", "metrics", "sim"],
    );
    let layers = parse_layers("| 0 | `data`, `metrics`, `sim` | |").unwrap();
    let problems = breaches(&graph, &names(&["data", "metrics", "sim"]), &layers);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("data -> metrics -> sim -> data"), "{}", problems[0]);
    assert!(problems[0].contains("src/sim.rs:1: `crate::data::g`"), "{}", problems[0]);
}

#[test]
fn modules_missing_from_the_table_are_reported() {
    let layers = parse_layers(LAYERS).unwrap();
    let problems =
        breaches(&BTreeMap::new(), &names(&["error", "data", "metrics", "sim", "new"]), &layers);
    assert_eq!(problems, ["module `new` is in no layer of ARCHITECTURE.md's table"]);
    assert!(parse_layers("no table here").is_err());
    assert!(parse_layers("| 0 | `a` |\n| 1 | `a` |").is_err());
}
