//! The shape of the code: within every crate of the workspace, no source
//! file imports one that imports it back (tests left aside), and the
//! crates depend on each other in the layers the README's layout names.
//!
//! A file's imports are every path it names that starts at its crate
//! (`crate::`), its parent (`super::`) or one of its own child modules,
//! resolved to the file that defines the longest module prefix of the path;
//! `use` trees (`use crate::a::{b, c::{d, e}}`) count each leaf.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module's path inside its crate (`["suite", "row"]`); the crate root
/// is the empty path.
type ModPath = Vec<String>;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The source directory of every crate of the workspace.
fn crate_sources() -> Vec<PathBuf> {
    let root = root();
    let mut dirs = vec![
        root.join("src"),
        root.join("shared/src"),
        root.join("planner/src"),
        root.join("world/src"),
        root.join("monitor/src"),
    ];
    let mut members: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .map(|e| e.expect("an entry").path().join("src"))
        .filter(|p| p.is_dir())
        .collect();
    members.sort();
    dirs.extend(members);
    dirs
}

/// Every library module file under `src` (binaries in `src/bin` are
/// crates of their own), by module path.
fn modules(src: &Path) -> BTreeMap<ModPath, PathBuf> {
    fn walk(dir: &Path, src: &Path, out: &mut BTreeMap<ModPath, PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("a source directory") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                if path != src.join("bin") {
                    walk(&path, src, out);
                }
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).expect("under src");
            let mut parts: ModPath = rel
                .with_extension("")
                .iter()
                .map(|p| p.to_string_lossy().into_owned())
                .collect();
            if parts.len() == 1 && ["lib", "main"].contains(&parts[0].as_str()) {
                parts.clear();
            } else if parts.last().is_some_and(|p| p == "mod") {
                parts.pop();
            }
            out.insert(parts, path);
        }
    }
    let mut out = BTreeMap::new();
    walk(src, src, &mut out);
    out
}

/// `text` without comments and with string and char literals emptied, so
/// that neither a brace nor a path inside them counts.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                let mut depth = 0;
                while i < b.len() {
                    if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                        depth += 1;
                        i += 2;
                    } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
            }
            b'r' if (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#'))
                && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) =>
            {
                // A raw string: r"..." or r#"..."#.
                let mut j = i + 1;
                let mut hashes = 0;
                while b.get(j) == Some(&b'#') {
                    hashes += 1;
                    j += 1;
                }
                if b.get(j) != Some(&b'"') {
                    out.push('r');
                    i += 1;
                    continue;
                }
                let close: Vec<u8> = std::iter::once(b'"')
                    .chain(std::iter::repeat_n(b'#', hashes))
                    .collect();
                j += 1;
                while j < b.len() && !b[j..].starts_with(&close) {
                    j += 1;
                }
                out.push_str("\"\"");
                i = j + close.len();
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            b'\'' => {
                // A char literal ('x', '\n', '\''), or a lifetime.
                let end = if b.get(i + 1) == Some(&b'\\') {
                    (i + 2..b.len().min(i + 12)).find(|&j| b[j] == b'\'' && j > i + 2)
                } else {
                    let len = text[i + 1..].chars().next().map_or(1, char::len_utf8);
                    (b.get(i + 1 + len) == Some(&b'\'')).then_some(i + 1 + len)
                };
                match end {
                    Some(end) => {
                        out.push_str("' '");
                        i = end + 1;
                    }
                    None => {
                        out.push('\'');
                        i += 1;
                    }
                }
            }
            _ => {
                let len = text[i..].chars().next().map_or(1, char::len_utf8);
                out.push_str(&text[i..i + len]);
                i += len;
            }
        }
    }
    out
}

/// `code` without its `#[cfg(test)] mod tests { ... }` blocks.
fn without_tests(code: &str) -> String {
    let mut out = code.to_string();
    while let Some(at) = out.find("#[cfg(test)]") {
        let open = out[at..].find('{').map(|o| at + o);
        let semi = out[at..].find(';').map(|s| at + s);
        let end = match (open, semi) {
            (Some(open), semi) if semi.is_none_or(|s| s > open) => {
                let mut depth = 0;
                let mut end = out.len();
                for (k, c) in out[open..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = open + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                end
            }
            (_, Some(semi)) => semi + 1,
            _ => out.len(),
        };
        out.replace_range(at..end, "");
    }
    out
}

/// The leaves of a `use` tree, as paths: `a::{b, c::{d, e}}` gives
/// `a::b`, `a::c::d` and `a::c::e` (`self` in a group names the prefix).
fn use_leaves(tree: &str) -> Vec<String> {
    let tree: String = tree.split_whitespace().collect();
    let Some(open) = tree.find('{') else {
        let path = tree.split(" as ").next().unwrap_or(&tree);
        return vec![path.trim_end_matches("::*").to_string()];
    };
    let prefix = tree[..open].trim_end_matches("::");
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let mut items = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (k, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&inner[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    items.push(&inner[start..]);
    items
        .into_iter()
        .filter(|i| !i.is_empty())
        .flat_map(|item| {
            use_leaves(item).into_iter().map(move |leaf| {
                if leaf == "self" {
                    prefix.to_string()
                } else {
                    format!("{prefix}::{leaf}")
                }
            })
        })
        .collect()
}

/// Every path in `code` that may name a module of this crate: `use` trees'
/// leaves, and paths elsewhere that start with `crate`, `super`, `self`
/// or a name followed by `::`.
fn paths(code: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut rest = code.to_string();
    // `use` trees first, then what is left.
    while let Some(at) = find_word(&rest, "use") {
        let Some(end) = rest[at..].find(';').map(|e| at + e) else {
            break;
        };
        found.extend(use_leaves(&rest[at + 3..end]));
        rest.replace_range(at..=end, " ");
    }
    let bytes = rest.as_bytes();
    let is_ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < bytes.len() {
        if is_ident(bytes[i]) && (i == 0 || !(is_ident(bytes[i - 1]) || bytes[i - 1] == b':')) {
            let mut j = i;
            while j < bytes.len() && (is_ident(bytes[j]) || rest[j..].starts_with("::")) {
                j += if bytes[j] == b':' { 2 } else { 1 };
            }
            let path = rest[i..j].trim_end_matches("::");
            if path.contains("::") {
                found.push(path.to_string());
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    found
}

/// Where `word` stands alone in `text`, as a keyword would.
fn find_word(text: &str, word: &str) -> Option<usize> {
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(k) = text[from..].find(word).map(|k| from + k) {
        let before = text[..k].chars().next_back();
        let after = text[k + word.len()..].chars().next();
        if !before.is_some_and(is_ident) && !after.is_some_and(is_ident) {
            return Some(k);
        }
        from = k + word.len();
    }
    None
}

/// The module (a file) that `path`, named inside module `at`, leads to:
/// the longest prefix of it that is a module of the crate, if any.
fn resolve(path: &str, at: &ModPath, mods: &BTreeMap<ModPath, PathBuf>) -> Option<ModPath> {
    let mut parts = path.split("::").peekable();
    let mut base: ModPath = match *parts.peek()? {
        "crate" => {
            parts.next();
            Vec::new()
        }
        "self" => {
            parts.next();
            at.clone()
        }
        "super" => Vec::new(), // handled below
        _ => at.clone(),       // a child module of `at`, if any
    };
    if path.starts_with("super") {
        base = at.clone();
        while parts.peek() == Some(&"super") {
            parts.next();
            base.pop();
        }
    }
    let starts_at_child = !matches!(path.split("::").next(), Some("crate" | "self" | "super"));
    let mut best = (!starts_at_child && mods.contains_key(&base)).then(|| base.clone());
    let mut current = base;
    for part in parts {
        current.push(part.to_string());
        if mods.contains_key(&current) {
            best = Some(current.clone());
        } else if starts_at_child && best.is_none() {
            return None; // an outside crate or a local item, not a module here
        }
    }
    best
}

/// Each module's imports of other modules of its crate.
fn imports(src: &Path) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    let mods = modules(src);
    let mut graph = BTreeMap::new();
    for (module, file) in &mods {
        let text = std::fs::read_to_string(file).expect("a source file");
        let code = without_tests(&code_only(&text));
        let edges: BTreeSet<ModPath> = paths(&code)
            .iter()
            .filter_map(|p| resolve(p, module, &mods))
            .filter(|target| target != module)
            .collect();
        graph.insert(module.clone(), edges);
    }
    graph
}

/// The modules that import each other in a circle (strongly connected
/// components of more than one module), by Tarjan's algorithm.
fn cycles(graph: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    struct Tarjan<'g> {
        graph: &'g BTreeMap<ModPath, BTreeSet<ModPath>>,
        index: BTreeMap<&'g ModPath, usize>,
        low: BTreeMap<&'g ModPath, usize>,
        stack: Vec<&'g ModPath>,
        found: Vec<Vec<ModPath>>,
    }
    impl<'g> Tarjan<'g> {
        fn visit(&mut self, v: &'g ModPath) {
            let n = self.index.len();
            self.index.insert(v, n);
            self.low.insert(v, n);
            self.stack.push(v);
            for w in self.graph.get(v).into_iter().flatten() {
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let low = self.low[v].min(self.low[w]);
                    self.low.insert(v, low);
                } else if self.stack.contains(&w) {
                    let low = self.low[v].min(self.index[w]);
                    self.low.insert(v, low);
                }
            }
            if self.low[v] == self.index[v] {
                let mut component = Vec::new();
                while let Some(w) = self.stack.pop() {
                    component.push(w.clone());
                    if w == v {
                        break;
                    }
                }
                if component.len() > 1 {
                    component.sort();
                    self.found.push(component);
                }
            }
        }
    }
    let mut t = Tarjan {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        found: Vec::new(),
    };
    for v in graph.keys() {
        if !t.index.contains_key(v) {
            t.visit(v);
        }
    }
    t.found
}

fn show(module: &ModPath) -> String {
    if module.is_empty() {
        "(crate root)".into()
    } else {
        module.join("::")
    }
}

/// No module of any crate imports one that imports it back.
#[test]
fn no_module_imports_one_that_imports_it_back() {
    let mut found = Vec::new();
    for src in crate_sources() {
        for cycle in cycles(&imports(&src)) {
            let names: Vec<String> = cycle.iter().map(show).collect();
            found.push(format!("{}: {}", src.display(), names.join(" <-> ")));
        }
    }
    assert!(
        found.is_empty(),
        "modules that import each other:\n  {}",
        found.join("\n  ")
    );
}

/// The checker itself finds what it must: a parent and a child that use
/// each other, a circle through a `use` group, and no circle through a
/// comment, a string or a test module.
#[test]
fn the_checker_sees_circles_and_only_circles() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("a")).unwrap();
    std::fs::write(
        src.join("lib.rs"),
        "mod a;\nmod b;\nmod c;\n// crate::c::x\nconst S: &str = \"crate::c::y {\";\n",
    )
    .unwrap();
    std::fs::write(
        src.join("a/mod.rs"),
        "pub mod child;\npub fn f() { child::g() }\n",
    )
    .unwrap();
    std::fs::write(src.join("a/child.rs"), "pub fn g() { super::f() }\n").unwrap();
    std::fs::write(src.join("b.rs"), "use crate::{c::{self}, a::child};\n").unwrap();
    std::fs::write(
        src.join("c.rs"),
        "use crate::b;\n#[cfg(test)]\nmod tests { use crate::a; }\n",
    )
    .unwrap();
    let graph = imports(src);
    let names = |c: &Vec<ModPath>| c.iter().map(show).collect::<Vec<_>>();
    let found: Vec<Vec<String>> = cycles(&graph).iter().map(names).collect();
    assert_eq!(
        found,
        vec![
            vec!["a".to_string(), "a::child".to_string()],
            vec!["b".into(), "c".into()]
        ],
        "{graph:?}"
    );
    assert!(
        graph[&Vec::<String>::new()].is_empty(),
        "comments and strings name nothing: {graph:?}"
    );
    assert!(!graph[&vec!["c".to_string()]].contains(&vec!["a".to_string()]));
}

/// The workspace crates `crate_dir` depends on (normal dependencies).
fn dependencies(crate_dir: &Path) -> BTreeSet<String> {
    let manifest = std::fs::read_to_string(crate_dir.join("Cargo.toml")).unwrap();
    let mut in_dependencies = false;
    let mut found = BTreeSet::new();
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_dependencies = line == "[dependencies]";
            continue;
        }
        if in_dependencies {
            if let Some(name) = line.split(['.', ' ', '=']).next() {
                if !name.is_empty() && !name.starts_with('#') {
                    found.insert(name.to_string());
                }
            }
        }
    }
    found
}

/// The parts depend on each other in one direction: the contract on no
/// other part; the viewers never on the launcher or the drivers; the
/// launcher never on the drivers, the viewers or their drawing; the
/// process runtime only on the contract.
#[test]
fn the_crates_depend_in_layers() {
    let root = root();
    let workspace = [
        "shared", "runtime", "stats", "draw", "planner", "world", "monitor", "launch", "remote",
        "lab", "view",
    ];
    let deps = |dir: &str| -> BTreeSet<String> {
        dependencies(&root.join(dir))
            .into_iter()
            .filter(|d| workspace.contains(&d.as_str()))
            .collect()
    };
    let none: BTreeSet<String> = BTreeSet::new();
    let just = |names: &[&str]| names.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
    assert_eq!(deps("shared"), none, "the contract stands alone");
    assert_eq!(deps("crates/stats"), none);
    assert_eq!(deps("crates/draw"), none);
    assert_eq!(deps("crates/runtime"), just(&["shared"]));
    for forbidden in ["lab", "view", "draw", "stats"] {
        assert!(
            !deps("crates/launch").contains(forbidden),
            "launch uses {forbidden}"
        );
    }
    for forbidden in ["launch", "lab"] {
        assert!(
            !deps("crates/view").contains(forbidden),
            "view uses {forbidden}"
        );
    }
    for role in ["planner", "world", "monitor"] {
        for forbidden in ["launch", "lab", "view", "remote"] {
            assert!(!deps(role).contains(forbidden), "{role} uses {forbidden}");
        }
    }
}
