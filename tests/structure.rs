//! The repository's structure, read from its own sources: within every crate the imports
//! between files, and between the rooms of every folder (a folder's files and sub-folders,
//! each taken whole), form no circle, so every import runs down a floor; no source file is
//! longer than 700 lines and no function longer than 120, test modules excepted.
//!
//! An import is any path that names a module of the crate: `use` trees (`use
//! crate::{a, b::C}`), inline paths (`crate::config::Rules`, `super::Particles`) and paths
//! through a declared child module (`update::update_cells`). A name a module re-exports
//! (`pub use`) is followed to the module that defines it. Comments and `#[cfg(test)]`
//! modules are not read.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Longest source file accepted, lines outside its test module.
const MAX_FILE_LINES: usize = 700;
/// Longest function accepted, lines from its signature to its closing brace.
const MAX_FN_LINES: usize = 120;

/// One crate's sources: module path (`["hbof", "update"]`) → file.
struct Crate {
    modules: BTreeMap<Vec<String>, PathBuf>,
    /// Module → its text with comments and test modules blanked.
    text: BTreeMap<Vec<String>, String>,
}

/// The source roots: every crate's `src/` and the binary's.
fn crates() -> Vec<(PathBuf, PathBuf)> {
    let mut out = vec![(root().join("src"), root().join("src/main.rs"))];
    for entry in std::fs::read_dir(root().join("crates")).unwrap() {
        let dir = entry.unwrap().path().join("src");
        if dir.join("lib.rs").exists() {
            out.push((dir.clone(), dir.join("lib.rs")));
        }
    }
    out.sort();
    out
}

/// `text` with comments blanked and `#[cfg(test)]` items (a test module, inline or a
/// declared file) cut out. Line count is kept (blanked lines stay as empty lines).
fn strip(text: &str) -> String {
    let mut out = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let t = lines[i].trim_start();
        if t.starts_with("#[cfg(test)]") {
            // The item that follows: to its `;`, or to the brace that closes it.
            let indent = lines[i].len() - t.len();
            out.push(String::new());
            i += 1;
            while i < lines.len() && lines[i].trim_start().starts_with("#[") {
                out.push(String::new());
                i += 1;
            }
            if i < lines.len() && lines[i].trim_end().ends_with(';') {
                out.push(String::new());
                i += 1;
                continue;
            }
            while i < lines.len() {
                let l = lines[i];
                out.push(String::new());
                i += 1;
                if l.trim_end() == format!("{}}}", " ".repeat(indent)) {
                    break;
                }
            }
            continue;
        }
        let code = match lines[i].find("//") {
            // A `//` inside a string (a URL) is rare in code; cut at the first outside quotes.
            Some(p) if lines[i][..p].matches('"').count() % 2 == 0 => &lines[i][..p],
            _ => lines[i],
        };
        out.push(code.to_string());
        i += 1;
    }
    out.join("\n")
}

fn read_crate(src: &Path, lib: &Path) -> Crate {
    let mut modules = BTreeMap::new();
    let mut files = Vec::new();
    walk(src, &mut files);
    for f in files {
        let rel = f.strip_prefix(src).unwrap();
        let mut parts: Vec<String> = rel
            .iter()
            .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
            .collect();
        let last = parts.last().unwrap().clone();
        if f == lib {
            parts.clear();
        } else if last == "mod" {
            parts.pop();
        } else if f.parent() == Some(src) && (last == "main" || last == "lib") {
            continue; // the other target's root
        }
        if parts.iter().any(|p| p == "tests" || p.ends_with("_tests")) {
            continue;
        }
        modules.insert(parts, f);
    }
    let text = modules
        .iter()
        .map(|(m, f)| (m.clone(), strip(&std::fs::read_to_string(f).unwrap())))
        .collect();
    Crate { modules, text }
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            walk(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths of every `use` tree in `text`, expanded (`a::{b, c::D}` → `a::b`, `a::c::D`),
/// and every inline path `x::y::z` whose first segment is `crate`, `super`, `self` or one
/// of `children`.
fn paths(text: &str, children: &BTreeSet<String>) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // use trees
    let mut rest = text;
    let mut outside_use = String::new();
    while let Some(p) = find_word(rest, "use") {
        let after = &rest[p + 3..];
        let Some(end) = after.find(';') else { break };
        expand(&squeeze(&after[..end]), Vec::new(), &mut out);
        outside_use.push_str(&rest[..p]);
        outside_use.push(' ');
        rest = &after[end..];
    }
    outside_use.push_str(rest);
    // inline paths, outside the use trees
    let chars: Vec<char> = outside_use.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if ident(chars[i]) && (i == 0 || !(ident(chars[i - 1]) || chars[i - 1] == ':')) {
            let mut j = i;
            let mut segs = vec![String::new()];
            loop {
                while j < chars.len() && ident(chars[j]) {
                    segs.last_mut().unwrap().push(chars[j]);
                    j += 1;
                }
                if j + 2 < chars.len()
                    && chars[j] == ':'
                    && chars[j + 1] == ':'
                    && ident(chars[j + 2])
                {
                    j += 2;
                    segs.push(String::new());
                } else {
                    break;
                }
            }
            let first = segs[0].as_str();
            if segs.len() > 1
                && (matches!(first, "crate" | "super" | "self") || children.contains(first))
            {
                out.push(segs);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

fn find_word(s: &str, w: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(p) = s[from..].find(w) {
        let at = from + p;
        let before = s[..at].chars().next_back();
        let after = s[at + w.len()..].chars().next();
        if !before.is_some_and(ident) && after.is_some_and(char::is_whitespace) {
            return Some(at);
        }
        from = at + w.len();
    }
    None
}

/// A use tree without whitespace, its renames (`x as y`) written `x@y`.
fn squeeze(tree: &str) -> String {
    tree.split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace(" as ", "@")
        .replace(' ', "")
}

/// Expands a whitespace-free use tree onto `prefix`.
fn expand(tree: &str, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim_start_matches("::");
    if let Some(open) = tree.find('{') {
        let mut base = prefix.clone();
        base.extend(
            tree[..open]
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string),
        );
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&inner[start..k], base.clone(), out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand(&inner[start..], base, out);
    } else if !tree.is_empty() {
        let mut p = prefix;
        let tree = tree.split('@').next().unwrap();
        p.extend(
            tree.split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string),
        );
        if p.last().is_some_and(|s| s == "self") {
            p.pop();
        }
        out.push(p);
    }
}

impl Crate {
    /// The child modules `m` declares.
    fn children(&self, m: &[String]) -> BTreeSet<String> {
        self.modules
            .keys()
            .filter(|k| k.len() == m.len() + 1 && k.starts_with(m))
            .map(|k| k.last().unwrap().clone())
            .collect()
    }

    /// The module a path written in `m` names an item of, following re-exports.
    fn resolve(&self, m: &[String], path: &[String], depth: usize) -> Option<Vec<String>> {
        let mut at: Vec<String> = m.to_vec();
        let mut segs = path;
        match segs.first().map(String::as_str) {
            Some("crate") => {
                at.clear();
                segs = &segs[1..];
            }
            Some("self") => segs = &segs[1..],
            Some("super") => {
                while segs.first().is_some_and(|s| s == "super") {
                    at.pop()?;
                    segs = &segs[1..];
                }
            }
            Some(first) if self.children(m).contains(first) => {}
            _ => return None, // another crate, or std
        }
        for s in segs {
            let mut next = at.clone();
            next.push(s.clone());
            if self.modules.contains_key(&next) {
                at = next;
                continue;
            }
            // An item of `at`: defined there, or re-exported from elsewhere.
            if depth < 8 {
                if let Some(target) = self.reexport(&at, s, depth) {
                    return Some(target);
                }
            }
            return Some(at);
        }
        Some(at)
    }

    /// Where `name`, re-exported by module `m` (`pub use x::name`, `pub use x::*`), lives.
    fn reexport(&self, m: &[String], name: &str, depth: usize) -> Option<Vec<String>> {
        let text = self.text.get(m)?;
        for stmt in text.split(';') {
            let Some(p) = find_word(stmt, "use") else {
                continue;
            };
            if !stmt[..p].trim_end().ends_with("pub") && !stmt[..p].contains("pub(") {
                continue;
            }
            let mut trees = Vec::new();
            expand(&squeeze(&stmt[p + 3..]), Vec::new(), &mut trees);
            for t in trees {
                let hit = t.last().is_some_and(|l| l == name || l == "*");
                if hit {
                    let mut path = t.clone();
                    if path.last().is_some_and(|l| l == "*") {
                        path.pop();
                        path.push(name.to_string());
                    }
                    if let Some(target) = self.resolve(m, &path, depth + 1) {
                        if target != m {
                            // A glob hit counts only where the name is found there.
                            if t.last().is_some_and(|l| l == "*") && !self.defines(&target, name) {
                                continue;
                            }
                            return Some(target);
                        }
                    }
                }
            }
        }
        None
    }

    fn defines(&self, m: &[String], name: &str) -> bool {
        self.text.get(m).is_some_and(|t| {
            [
                "fn ", "struct ", "enum ", "trait ", "type ", "const ", "static ", "mod ",
            ]
            .iter()
            .any(|k| t.contains(&format!("{k}{name}")))
        })
    }

    /// Every import edge: file module → module it takes a name from.
    fn edges(&self) -> BTreeSet<(Vec<String>, Vec<String>)> {
        let mut out = BTreeSet::new();
        for (m, text) in &self.text {
            let children = self.children(m);
            for p in paths(text, &children) {
                if let Some(t) = self.resolve(m, &p, 0) {
                    if &t != m && self.modules.contains_key(&t) {
                        out.insert((m.clone(), t));
                    }
                }
            }
        }
        out
    }
}

/// A circle in the graph `edges`, if any (as the nodes on it).
fn circle<N: Ord + Clone>(edges: &BTreeSet<(N, N)>) -> Option<Vec<N>> {
    let mut next: BTreeMap<&N, Vec<&N>> = BTreeMap::new();
    for (a, b) in edges {
        next.entry(a).or_default().push(b);
    }
    // 0 unseen, 1 on the stack, 2 done.
    let mut state: BTreeMap<&N, u8> = BTreeMap::new();
    fn visit<'a, N: Ord>(
        n: &'a N,
        next: &BTreeMap<&'a N, Vec<&'a N>>,
        state: &mut BTreeMap<&'a N, u8>,
        stack: &mut Vec<&'a N>,
    ) -> Option<Vec<&'a N>> {
        state.insert(n, 1);
        stack.push(n);
        for &m in next.get(n).map(Vec::as_slice).unwrap_or(&[]) {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|s| *s == m).unwrap();
                    return Some(stack[from..].to_vec());
                }
                0 => {
                    if let Some(c) = visit(m, next, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n, 2);
        None
    }
    let nodes: Vec<&N> = next.keys().copied().collect();
    for n in nodes {
        if state.get(n).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, &next, &mut state, &mut stack) {
                return Some(c.into_iter().cloned().collect());
            }
        }
    }
    None
}

fn show(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

#[test]
fn imports_form_no_circle_between_files_or_rooms() {
    let mut problems = Vec::new();
    let mut edges_seen = 0;
    for (src, lib) in crates() {
        let c = read_crate(&src, &lib);
        let edges = c.edges();
        edges_seen += edges.len();
        // `STRUCTURE_SHOW=module::path` prints what that module imports.
        if let Ok(show_mod) = std::env::var("STRUCTURE_SHOW") {
            for (a, b) in &edges {
                if show(a) == show_mod || show(b) == show_mod {
                    eprintln!("{} → {}", show(a), show(b));
                }
            }
        }
        let name = src.parent().unwrap().file_name().unwrap().to_string_lossy();
        if let Some(cyc) = circle(&edges) {
            problems.push(format!(
                "{name}: files import each other: {}",
                cyc.iter().map(|m| show(m)).collect::<Vec<_>>().join(" → ")
            ));
        }
        // Every folder: its rooms (child files and sub-folders whole, and its own file).
        let folders: Vec<Vec<String>> = c
            .modules
            .iter()
            .filter(|(_, f)| f.ends_with("mod.rs") || **f == lib)
            .map(|(m, _)| m.clone())
            .collect();
        for folder in folders {
            let room = |m: &Vec<String>| -> Option<Vec<String>> {
                if !m.starts_with(&folder) {
                    return None;
                }
                Some(m[..(folder.len() + 1).min(m.len())].to_vec())
            };
            let rooms: BTreeSet<(Vec<String>, Vec<String>)> = edges
                .iter()
                .filter_map(|(a, b)| Some((room(a)?, room(b)?)))
                .filter(|(a, b)| a != b)
                .collect();
            if let Some(cyc) = circle(&rooms) {
                problems.push(format!(
                    "{name}: rooms of {} import each other: {}",
                    show(&folder),
                    cyc.iter().map(|m| show(m)).collect::<Vec<_>>().join(" → ")
                ));
            }
        }
    }
    assert!(edges_seen > 200, "only {edges_seen} imports read");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The experiment module `m` belongs to: a file of `experiments/` or
/// `experiments/tracking/`, or a folder there (an experiment in several files); None for
/// the registries themselves (`experiments`, `experiments::tracking`).
fn experiment_of(m: &[String]) -> Option<&[String]> {
    if m.first().is_none_or(|s| s != "experiments") {
        return None;
    }
    let depth = if m.get(1).is_some_and(|s| s == "tracking") {
        3
    } else {
        2
    };
    (m.len() >= depth).then(|| &m[..depth])
}

#[test]
fn no_experiment_imports_another() {
    let (src, lib) = crates()
        .into_iter()
        .find(|(s, _)| s.ends_with("eval/src"))
        .expect("the eval crate");
    let c = read_crate(&src, &lib);
    let experiments: BTreeSet<&[String]> =
        c.modules.keys().filter_map(|m| experiment_of(m)).collect();
    assert!(
        experiments.len() >= 18,
        "only {} experiments found",
        experiments.len()
    );
    let problems: Vec<String> = c
        .edges()
        .into_iter()
        .filter(|(a, b)| match (experiment_of(a), experiment_of(b)) {
            (Some(x), Some(y)) => x != y,
            _ => false,
        })
        .map(|(a, b)| format!("{} imports {}", show(&a), show(&b)))
        .collect();
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn no_file_or_function_too_long() {
    let mut problems = Vec::new();
    for (src, lib) in crates() {
        let c = read_crate(&src, &lib);
        for (m, f) in &c.modules {
            let text = &c.text[m];
            let lines: Vec<&str> = text.lines().collect();
            let code = lines
                .iter()
                .rposition(|l| !l.trim().is_empty())
                .map_or(0, |p| p + 1);
            let rel = f.strip_prefix(root()).unwrap().display().to_string();
            if code > MAX_FILE_LINES {
                problems.push(format!("{rel}: {code} lines (at most {MAX_FILE_LINES})"));
            }
            for (i, l) in lines.iter().enumerate() {
                let t = l.trim_start();
                let is_fn = [
                    "fn ",
                    "pub fn ",
                    "pub(crate) fn ",
                    "pub(super) fn ",
                    "const fn ",
                ]
                .iter()
                .any(|k| t.starts_with(k));
                if !is_fn || t.ends_with(';') {
                    continue;
                }
                let indent = l.len() - t.len();
                let close = format!("{}}}", " ".repeat(indent));
                if let Some(len) = lines[i..].iter().position(|x| x.trim_end() == close) {
                    if len + 1 > MAX_FN_LINES {
                        let name: String = t
                            .split("fn ")
                            .nth(1)
                            .unwrap()
                            .chars()
                            .take_while(|c| ident(*c))
                            .collect();
                        problems.push(format!(
                            "{rel}:{}: fn {name} has {} lines (at most {MAX_FN_LINES})",
                            i + 1,
                            len + 1
                        ));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_reader_finds_a_circle_where_there_is_one() {
    let edges: BTreeSet<(u8, u8)> = [(1, 2), (2, 3), (3, 1), (3, 4)].into_iter().collect();
    assert_eq!(circle(&edges).map(|c| c.len()), Some(3));
    let edges: BTreeSet<(u8, u8)> = [(1, 2), (2, 3), (1, 3)].into_iter().collect();
    assert_eq!(circle(&edges), None);
    let mut out = Vec::new();
    expand("crate::{a::{B,c},d::E}", Vec::new(), &mut out);
    assert_eq!(
        out,
        vec![
            vec!["crate", "a", "B"],
            vec!["crate", "a", "c"],
            vec!["crate", "d", "E"]
        ]
    );
    let stripped =
        strip("fn a() {}\n// crate::x\n#[cfg(test)]\nmod tests {\n    use super::*;\n}\nfn b() {}");
    assert_eq!(stripped.lines().count(), 7);
    assert!(!stripped.contains("super") && !stripped.contains("crate::x"));
    assert!(stripped.contains("fn b"));
}
