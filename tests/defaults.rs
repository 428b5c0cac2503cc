//! The defaults the parameter docs state against the values `Default` sets: a field whose
//! doc says `(default 0.005)` must default to 0.005, so a reader of the docs (or of the
//! generated API pages) is never told a value the code no longer uses.

use std::path::Path;

use serde::Serialize;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// (field, its doc comment) of `pub struct name` in `file`.
fn field_docs(file: &str, name: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(root().join(file)).unwrap();
    let start = text
        .find(&format!("pub struct {name} {{"))
        .unwrap_or_else(|| panic!("{file}: no struct {name}"));
    let body = &text[start..start + text[start..].find("\n}\n").unwrap()];
    let mut out = Vec::new();
    let mut doc = String::new();
    for line in body.lines().skip(1) {
        let t = line.trim();
        if let Some(d) = t.strip_prefix("///") {
            doc.push(' ');
            doc.push_str(d.trim());
        } else if let Some(field) = t.strip_prefix("pub ") {
            let field = field.split(':').next().unwrap().trim().to_string();
            out.push((field, std::mem::take(&mut doc)));
        } else if !t.starts_with("#[") {
            doc.clear();
        }
    }
    out
}

/// The value a doc states: the number after `default ` (`200,000` read as 200000), or
/// `true`/`false`; None where it states none.
fn stated(doc: &str) -> Option<String> {
    let at = doc.find("(default ")? + "(default ".len();
    let rest = &doc[at..];
    let chars: Vec<char> = rest.chars().collect();
    let mut v = String::new();
    for (i, &c) in chars.iter().enumerate() {
        let digits_after = chars[i + 1..]
            .iter()
            .take_while(|d| d.is_ascii_digit())
            .count();
        if c.is_ascii_digit() || c == '.' || c == '-' || c == 'e' && !v.is_empty() {
            v.push(c);
        } else if c == ',' && !v.is_empty() && digits_after == 3 {
            continue; // a thousands separator
        } else {
            break;
        }
    }
    let v = v.trim_end_matches('.').to_string();
    if !v.is_empty() && v.parse::<f64>().is_ok() {
        return Some(v);
    }
    ["true", "false"]
        .into_iter()
        .find(|b| rest.starts_with(b))
        .map(str::to_string)
}

/// Each top-level field of a struct serialised as RON, with its value's text.
fn values(v: &impl Serialize) -> Vec<(String, String)> {
    let text = ron::ser::to_string(v).unwrap();
    let inner = &text[text.find('(').unwrap() + 1..text.rfind(')').unwrap()];
    let (mut out, mut depth, mut cur) = (Vec::new(), 0i32, String::new());
    for c in inner.chars().chain(std::iter::once(',')) {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth -= 1,
            ',' if depth == 0 => {
                if let Some((k, v)) = cur.split_once(':') {
                    out.push((k.trim().to_string(), v.trim().to_string()));
                }
                cur.clear();
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    out
}

/// Every stated default of `name` in `file` is `value`'s; at least `min` are stated.
fn check(file: &str, name: &str, value: &impl Serialize, min: usize) {
    let actual = values(value);
    let mut checked = 0;
    let mut wrong = Vec::new();
    for (field, doc) in field_docs(file, name) {
        let Some(want) = stated(&doc) else { continue };
        let got = actual
            .iter()
            .find(|(k, _)| *k == field)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("{name}.{field} is not serialised"));
        let same = match (want.parse::<f64>(), got.parse::<f64>()) {
            (Ok(a), Ok(b)) => (a - b).abs() <= 1e-6 * a.abs().max(b.abs()),
            _ => want == got,
        };
        if !same {
            wrong.push(format!(
                "{name}.{field}: the doc says {want}, Default sets {got}"
            ));
        }
        checked += 1;
    }
    assert!(wrong.is_empty(), "{file}:\n{}", wrong.join("\n"));
    assert!(
        checked >= min,
        "{file}: only {checked} stated defaults of {name}"
    );
}

#[test]
fn stated_defaults_are_the_defaults() {
    use dsgrid_fusion::sensor_model::{FaultTolerantParams, FreeSpaceParams, Vlp16Params};
    check(
        "crates/sim/src/sensor_errors.rs",
        "SensorErrors",
        &dsgrid_sim::sensor_errors::SensorErrors::default(),
        15,
    );
    check(
        "crates/fusion/src/hbof/params.rs",
        "HbofParams",
        &dsgrid_fusion::hbof::HbofParams::default(),
        9,
    );
    check(
        "crates/fusion/src/dogm/params.rs",
        "DogmParams",
        &dsgrid_fusion::dogm::DogmParams::default(),
        10,
    );
    check(
        "crates/fusion/src/label.rs",
        "LabelRule",
        &dsgrid_fusion::label::LabelRule::default(),
        3,
    );
    check(
        "crates/fusion/src/sensor_model/vlp16.rs",
        "Vlp16Params",
        &Vlp16Params::default(),
        1,
    );
    check(
        "crates/fusion/src/sensor_model/free_space.rs",
        "FreeSpaceParams",
        &FreeSpaceParams::default(),
        1,
    );
    check(
        "crates/fusion/src/sensor_model/fault_tolerant/params.rs",
        "FaultTolerantParams",
        &FaultTolerantParams::default(),
        1,
    );
}

#[test]
fn the_reader_of_docs_reads_what_they_state() {
    assert_eq!(
        stated("Particles (default 200,000)."),
        Some("200000".into())
    );
    assert_eq!(stated("a bias (default 0.005)"), Some("0.005".into()));
    assert_eq!(stated("weakest: default 1e-5"), None);
    assert_eq!(
        stated("(default 1e-5, a 100 m return)"),
        Some("1e-5".into())
    );
    assert_eq!(stated("(default 0.3°: neighbours"), Some("0.3".into()));
    assert_eq!(stated("(default false)"), Some("false".into()));
    assert_eq!(stated("(default 15 [1.1.3])"), Some("15".into()));
}
