//! The repository's own documents and settings against the code they name: every path in
//! ARCHITECTURE.md exists, and every mutant that `.cargo/mutants.toml` excludes by
//! line:column still points at the operator and function it names (an entry left behind
//! by an edit would silently excuse some other line).

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `(a|b)` → [a, b]; anything else → [itself]; regex escapes (`\+`, `\|`, `\*`) undone.
fn alternatives(s: &str) -> Vec<String> {
    let unescape = |t: &str| {
        t.replace("\\+", "+")
            .replace("\\*", "*")
            .replace("\\|", "|")
    };
    match s.strip_prefix('(').and_then(|t| t.strip_suffix(')')) {
        Some(inner) => {
            // Split on `|` not preceded by a backslash.
            let mut parts = Vec::new();
            let mut cur = String::new();
            let mut prev = ' ';
            for c in inner.chars() {
                if c == '|' && prev != '\\' {
                    parts.push(unescape(&cur));
                    cur.clear();
                } else {
                    cur.push(c);
                }
                prev = c;
            }
            parts.push(unescape(&cur));
            parts
        }
        None => vec![unescape(s)],
    }
}

/// The name of the innermost function whose body holds line `line` (1-based) of
/// `lines`: the nearest definition above it, less indented, whose body has not closed
/// (no lone `}` at its indentation in between).
fn enclosing_fn(lines: &[&str], line: usize) -> Option<String> {
    let indent = |l: &str| l.len() - l.trim_start().len();
    let target = indent(lines[line - 1]);
    let mut closed = std::collections::HashSet::new();
    for l in lines[..line - 1].iter().rev() {
        let t = l.trim_start();
        if t == "}" {
            closed.insert(indent(l));
            continue;
        }
        let t = t
            .strip_prefix("pub(super) ")
            .or_else(|| t.strip_prefix("pub(crate) "))
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        let t = t.strip_prefix("const ").unwrap_or(t);
        if let Some(name) = t.strip_prefix("fn ") {
            if indent(l) < target && !closed.contains(&indent(l)) {
                return Some(
                    name.chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect(),
                );
            }
        }
    }
    None
}

#[test]
fn mutants_exclusions_point_at_the_code_they_name() {
    let toml = std::fs::read_to_string(root().join(".cargo/mutants.toml")).unwrap();
    let start = toml.find("exclude_re = [").expect("exclude_re");
    let mut sources = Vec::new();
    rust_files(&root().join("crates"), &mut sources);
    // Mutants live in the library sources.
    sources.retain(|p| p.to_string_lossy().contains("/src/"));
    let mut checked = 0;
    for entry in toml[start..]
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with('\''))
    {
        let entry = entry.trim_end_matches(',').trim_matches('\'');
        let (file, rest) = entry.split_once(':').unwrap();
        let matches: Vec<&PathBuf> = sources
            .iter()
            .filter(|p| p.to_string_lossy().ends_with(&format!("/{file}")))
            .collect();
        assert_eq!(matches.len(), 1, "{entry}: {file} names {matches:?}");
        let text = std::fs::read_to_string(matches[0]).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let (what, function) = match rest.split_once(" in ") {
            Some((w, f)) => (w, Some(f.rsplit("::").next().unwrap())),
            None => (rest, None),
        };
        if let Some(f) = function {
            assert!(
                text.contains(&format!("fn {f}")),
                "{entry}: no fn {f} in {file}"
            );
        }
        // Entries by line:column: `L:C: replace OP with …`.
        let mut parts = what.splitn(3, ':');
        let (Some(l), Some(c), Some(op)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        if l.starts_with(".*") {
            continue;
        }
        let op = op
            .trim()
            .strip_prefix("replace ")
            .and_then(|o| o.split(" with ").next())
            .unwrap_or_else(|| panic!("{entry}: no `replace OP with`"));
        for l in alternatives(l) {
            for c in alternatives(c) {
                let (l, c): (usize, usize) = (l.parse().unwrap(), c.parse().unwrap());
                let code = lines
                    .get(l - 1)
                    .unwrap_or_else(|| panic!("{entry}: {file} has no line {l}"));
                let at: String = code.chars().skip(c - 1).collect();
                assert!(
                    alternatives(op).iter().any(|o| at.starts_with(o.as_str())),
                    "{entry}: {file}:{l}:{c} is `{at}`, not `{op}`"
                );
                if let Some(f) = function {
                    assert_eq!(
                        enclosing_fn(&lines, l).as_deref(),
                        Some(f),
                        "{entry}: {file}:{l} is not in fn {f}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 30, "only {checked} line:column entries checked");
}

#[test]
fn architecture_names_only_paths_that_exist() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    // Paths in backticks with a slash or a known extension, and the file names of the
    // per-crate listing (`dir/  a.rs · b.rs (…)`), resolved under their directory.
    let mut missing = Vec::new();
    let mut named = 0;
    for quoted in text.split('`').skip(1).step_by(2) {
        if quoted.contains('/') && !quoted.contains(' ') && !quoted.contains("::") {
            named += 1;
            if !root().join(quoted).exists() {
                missing.push(quoted.to_string());
            }
        }
    }
    let listing = text
        .split("```")
        .nth(1)
        .expect("ARCHITECTURE.md has a file listing");
    // Per crate: the words of its block that name files or folders.
    let mut blocks: Vec<(PathBuf, Vec<String>)> = Vec::new();
    for line in listing.lines() {
        let mut rest = line;
        if let Some((d, r)) = line.split_once("/src/") {
            blocks.push((root().join(format!("{}/src", d.trim())), Vec::new()));
            rest = r;
        }
        let Some((_, words)) = blocks.last_mut() else {
            continue;
        };
        words.extend(
            rest.split(|c: char| c.is_whitespace() || "·(),;:`".contains(c))
                .filter(|w| w.ends_with(".rs") || (w.ends_with('/') && w.len() > 1))
                .map(str::to_string),
        );
    }
    for (dir, words) in &blocks {
        let mut files = Vec::new();
        rust_files(dir, &mut files);
        let rel: Vec<String> = files
            .iter()
            .map(|f| f.strip_prefix(dir).unwrap().to_string_lossy().into_owned())
            .collect();
        for w in words {
            named += 1;
            let found = rel.iter().any(|r| {
                // A file by its path's tail; a folder (`ground/`) as a whole component.
                let r = format!("/{r}");
                if w.ends_with('/') {
                    r.contains(&format!("/{w}"))
                } else {
                    r.ends_with(&format!("/{w}"))
                }
            });
            if !found {
                missing.push(format!("{}/{w}", dir.display()));
            }
        }
        // And the converse: every source file is named (lib.rs and mod.rs by their folder).
        for r in &rel {
            let name = r.rsplit('/').next().unwrap();
            if name != "lib.rs" && name != "mod.rs" && !words.iter().any(|w| w == name) {
                missing.push(format!("{}/{r} (not listed)", dir.display()));
            }
        }
    }
    assert!(named > 40, "only {named} paths found in ARCHITECTURE.md");
    assert!(missing.is_empty(), "ARCHITECTURE.md names {missing:?}");
}

#[test]
fn method_citations_name_sections_that_exist() {
    let method = std::fs::read_to_string(root().join("METHOD.md")).unwrap();
    let sections: Vec<String> = method
        .lines()
        .filter(|l| l.starts_with('#'))
        .filter_map(|l| l.split_whitespace().find(|w| w.starts_with('§')))
        .map(str::to_string)
        .collect();
    assert!(sections.len() >= 12, "{sections:?}");
    let mut files = Vec::new();
    rust_files(&root().join("crates"), &mut files);
    rust_files(&root().join("src"), &mut files);
    files.push(root().join("README.md"));
    let mut cited = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, _) in text.match_indices("METHOD.md §") {
            let s: String = text[i + "METHOD.md ".len()..]
                .chars()
                .take_while(|c| *c == '§' || c.is_ascii_digit() || *c == '.')
                .collect();
            let s = s.trim_end_matches('.');
            // §3.2–3.3 cites its first section.
            assert!(
                sections.iter().any(|x| x == s),
                "{}: METHOD.md {s} is not a section ({sections:?})",
                f.display()
            );
            cited += 1;
        }
    }
    assert!(cited >= 25, "only {cited} citations");
}
