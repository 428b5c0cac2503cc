//! One field of a scenario or config, named by its path, set to a new value.
//!
//! A parameter study varies fields of the files dsgrid reads: `sensor_model.alpha_fa` of a
//! pipeline config, `hbof.particles` of a tracker config, `movers[0].trajectory.vx.after`
//! or `sensors[0].position[2]` of a scenario. A path is field names joined by `.`, each
//! optionally followed by `[k]` to pick the k-th element of a list or tuple; enum variants
//! are not named (`vx.after` is the `after` of whatever profile `vx` is, `Step(…)` say).
//!
//! [`set`] works on the text of the resolved file as `ron::ser::to_string_pretty` writes it
//! (every field present, one per line, four spaces per level; tuples of numbers inline):
//! it finds the field by the path and replaces its value with the given RON text. The
//! caller then parses the result into its schema, so a value of the wrong type or one the
//! rules refuse is the schema's own error — the same message as in a user's file.

use std::fmt;

/// Why a path does not name a field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PathError {
    /// The path.
    pub path: String,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

impl std::error::Error for PathError {}

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step {
    Field(String),
    Index(usize),
}

/// The steps of `path`, or why it is not a path.
fn steps(path: &str) -> Result<Vec<Step>, String> {
    let mut out = Vec::new();
    if path.is_empty() {
        return Err("an empty path: name a field, e.g. sensor_model.alpha_fa".into());
    }
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!(
                "{part:?} is not a field name (letters, digits and _, then optional [k])"
            ));
        }
        out.push(Step::Field(name.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("{part:?}: expected [k] after the field name"))?;
            let k = rest[1..close]
                .parse::<usize>()
                .map_err(|_| format!("{part:?}: [{}] is not an index ≥ 0", &rest[1..close]))?;
            out.push(Step::Index(k));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

/// Leading spaces of a line.
fn indent(l: &str) -> usize {
    l.len() - l.trim_start().len()
}

/// Whether a value opens a block that continues on the next lines.
fn opens(value: &str) -> bool {
    value.ends_with('(') || value.ends_with('[')
}

/// A value in the text: a block of lines (`first` holds its opening, `last` its closing)
/// or an inline value on one line.
#[derive(Debug, Clone, Copy)]
enum Place {
    Block {
        first: usize,
        last: usize,
        child: usize,
    },
    Inline {
        line: usize,
        range: (usize, usize),
    },
}

/// The line closing the block opened on `first` (children indented by `child`).
fn closing(lines: &[&str], first: usize, child: usize) -> usize {
    (first + 1..lines.len())
        .find(|&i| {
            let t = lines[i].trim_start();
            indent(lines[i]) + 4 == child && t.starts_with([')', ']'])
        })
        .unwrap_or(lines.len() - 1)
}

/// The value part of line `i` (after `name: ` when it has a name), without the trailing
/// comma: its byte range in the line.
fn value_range(line: &str, named: bool) -> (usize, usize) {
    let start = if named {
        line.find(": ").map_or(indent(line), |p| p + 2)
    } else {
        indent(line)
    };
    let end = line.trim_end().trim_end_matches(',').len().max(start);
    (start, end)
}

/// The place of a value that starts on line `i`.
fn place_at(lines: &[&str], i: usize, named: bool, child: usize) -> Place {
    let (a, b) = value_range(lines[i], named);
    if opens(&lines[i][a..b]) {
        Place::Block {
            first: i,
            last: closing(lines, i, child + 4),
            child: child + 4,
        }
    } else {
        Place::Inline {
            line: i,
            range: (a, b),
        }
    }
}

/// `text` (pretty RON) with the value at `path` replaced by `value` (RON text); the error
/// says which step of the path names nothing and what is there instead.
pub fn set(text: &str, path: &str, value: &str) -> Result<String, PathError> {
    let fail = |message: String| PathError {
        path: path.to_string(),
        message,
    };
    let steps = steps(path).map_err(fail)?;
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() || !opens(lines[0].trim_end()) {
        return Err(fail("the file is not a RON structure".into()));
    }
    let mut place = Place::Block {
        first: 0,
        last: closing(&lines, 0, 4),
        child: 4,
    };
    let mut walked = String::new();
    for step in &steps {
        let here = if walked.is_empty() {
            "the file".to_string()
        } else {
            walked.clone()
        };
        place = match (step, place) {
            (Step::Field(name), Place::Block { first, last, child }) => {
                let children: Vec<usize> = (first + 1..last)
                    .filter(|&i| indent(lines[i]) == child)
                    .collect();
                let named = |i: &usize| {
                    lines[*i]
                        .trim_start()
                        .split_once(": ")
                        .map(|(n, _)| n.to_string())
                };
                match children
                    .iter()
                    .find(|i| named(i).as_deref() == Some(name.as_str()))
                {
                    Some(&i) => place_at(&lines, i, true, child),
                    None => {
                        let fields: Vec<String> = children.iter().filter_map(named).collect();
                        return Err(fail(if fields.is_empty() {
                            format!("{here} has no fields (it is a list or a tuple: use [k])")
                        } else {
                            format!(
                                "{here} has no field {name:?}; its fields are {}",
                                fields.join(", ")
                            )
                        }));
                    }
                }
            }
            (Step::Index(k), Place::Block { first, last, child }) => {
                let elements: Vec<usize> = (first + 1..last)
                    .filter(|&i| indent(lines[i]) == child)
                    .filter(|&i| !lines[i].trim_start().starts_with([')', ']']))
                    .collect();
                if elements
                    .first()
                    .is_some_and(|&i| lines[i].trim_start().contains(": "))
                {
                    return Err(fail(format!(
                        "{here} is a structure, not a list: name one of its fields"
                    )));
                }
                match elements.get(*k) {
                    Some(&i) => place_at(&lines, i, false, child),
                    None => {
                        return Err(fail(format!(
                            "{here} has {} elements, so [{k}] is beyond its end",
                            elements.len()
                        )))
                    }
                }
            }
            (Step::Index(k), Place::Inline { line, range }) => {
                inline_element(&lines, line, range, *k, &here).map_err(fail)?
            }
            (Step::Field(name), Place::Inline { line, range }) => {
                return Err(fail(format!(
                    "{here} is {}, which has no field {name:?}",
                    &lines[line][range.0..range.1]
                )));
            }
        };
        walked.push_str(&match step {
            Step::Field(n) if walked.is_empty() => n.clone(),
            Step::Field(n) => format!(".{n}"),
            Step::Index(k) => format!("[{k}]"),
        });
    }
    Ok(replaced(&lines, place, value))
}

/// Element `k` of the inline list or tuple at `range` of line `line` (`here` names it in
/// the error).
fn inline_element(
    lines: &[&str],
    line: usize,
    range: (usize, usize),
    k: usize,
    here: &str,
) -> Result<Place, String> {
    let v = &lines[line][range.0..range.1];
    let inner = v
        .strip_prefix('(')
        .or_else(|| v.strip_prefix('['))
        .and_then(|v| v.strip_suffix([')', ']']))
        .filter(|v| !v.contains(['(', '[', ':']))
        .ok_or_else(|| format!("{here} is {v}, not a list or tuple"))?;
    let parts: Vec<&str> = if inner.trim().is_empty() {
        Vec::new()
    } else {
        inner.split(',').collect()
    };
    let Some(part) = parts.get(k) else {
        return Err(format!(
            "{here} has {} elements, so [{k}] is beyond its end",
            parts.len()
        ));
    };
    let before: usize = parts[..k].iter().map(|p| p.len() + 1).sum();
    let start = range.0 + 1 + before + (part.len() - part.trim_start().len());
    Ok(Place::Inline {
        line,
        range: (start, start + part.trim().len()),
    })
}

/// `lines` with what `place` holds replaced by `value`, joined.
fn replaced(lines: &[&str], place: Place, value: &str) -> String {
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match place {
        Place::Inline { line, range } => {
            let l = lines[line];
            out[line] = format!("{}{value}{}", &l[..range.0], &l[range.1..]);
        }
        Place::Block { first, last, .. } => {
            // A whole structure replaced: the opening line keeps its name, the closing
            // line its comma.
            let (a, _) = value_range(lines[first], lines[first].trim_start().contains(": "));
            let comma = if lines[last].trim_end().ends_with(',') {
                ","
            } else {
                ""
            };
            out[first] = format!("{}{value}{comma}", &lines[first][..a]);
            out.drain(first + 1..=last);
        }
    }
    out.join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    enum Profile {
        Constant(f32),
        Step { t0: f64, after: f32 },
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Mover {
        name: String,
        vx: Profile,
        at: (f32, f32, f32),
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Inner {
        alpha: f64,
        count: usize,
        free: Option<Vec<f64>>,
    }

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct File {
        model: Inner,
        movers: Vec<Mover>,
        empty: Vec<u8>,
    }

    fn file() -> File {
        let mover = |name: &str, vx| Mover {
            name: name.into(),
            vx,
            at: (1.0, 2.0, 3.0),
        };
        File {
            model: Inner {
                alpha: 0.1,
                count: 3,
                free: Some(vec![0.5, 0.25]),
            },
            movers: vec![
                mover("a", Profile::Constant(1.0)),
                mover(
                    "b",
                    Profile::Step {
                        t0: 0.0,
                        after: 5.0,
                    },
                ),
            ],
            empty: Vec::new(),
        }
    }

    fn text() -> String {
        ron::ser::to_string_pretty(&file(), ron::ser::PrettyConfig::default()).unwrap()
    }

    fn read(t: &str) -> File {
        ron::from_str(t).unwrap_or_else(|e| panic!("{e}\n{t}"))
    }

    /// Fields, list elements, enum variants' fields and tuple elements are set where the
    /// path says, and nothing else changes.
    #[test]
    fn a_path_sets_its_field_and_only_it() {
        let t = text();
        let mut want = file();
        want.model.alpha = 0.3;
        assert_eq!(read(&set(&t, "model.alpha", "0.3").unwrap()), want);
        let mut want = file();
        want.movers[1].vx = Profile::Step {
            t0: 0.0,
            after: -2.5,
        };
        assert_eq!(read(&set(&t, "movers[1].vx.after", "-2.5").unwrap()), want);
        let mut want = file();
        want.movers[0].at.2 = 9.0;
        assert_eq!(read(&set(&t, "movers[0].at[2]", "9").unwrap()), want);
        let mut want = file();
        want.model.free = Some(vec![0.5, 0.75]);
        assert_eq!(read(&set(&t, "model.free[1]", "0.75").unwrap()), want);
        // A whole structure replaced by a value of another variant.
        let mut want = file();
        want.movers[1].vx = Profile::Constant(4.0);
        assert_eq!(
            read(&set(&t, "movers[1].vx", "Constant(4.0)").unwrap()),
            want
        );
        let mut want = file();
        want.model.free = None;
        assert_eq!(read(&set(&t, "model.free", "None").unwrap()), want);
    }

    /// A path that names nothing says which step and what is there.
    #[test]
    fn a_wrong_path_says_what_is_there() {
        let t = text();
        let e = set(&t, "model.alhpa", "1").unwrap_err();
        assert_eq!(e.path, "model.alhpa");
        assert!(
            e.message
                .contains("model has no field \"alhpa\"; its fields are alpha, count, free"),
            "{e}"
        );
        let e = set(&t, "movers[2].name", "\"c\"").unwrap_err();
        assert!(e.message.contains("movers has 2 elements, so [2]"), "{e}");
        let e = set(&t, "model[0]", "1").unwrap_err();
        assert!(
            e.message.contains("model is a structure, not a list"),
            "{e}"
        );
        let e = set(&t, "model.alpha.x", "1").unwrap_err();
        assert!(
            e.message.contains("model.alpha is 0.1, which has no field"),
            "{e}"
        );
        let e = set(&t, "movers[0].at[3]", "1").unwrap_err();
        assert!(e.message.contains("movers[0].at has 3 elements"), "{e}");
        let e = set(&t, "empty[0]", "1").unwrap_err();
        assert!(e.message.contains("empty has 0 elements"), "{e}");
        let e = set(&t, "nope", "1").unwrap_err();
        assert!(e.message.contains("the file has no field \"nope\""), "{e}");
        for bad in ["", "a..b", "a[x]", "a[1", "a b"] {
            assert!(set(&t, bad, "1").is_err(), "{bad:?}");
        }
        assert!(set("not ron", "a", "1").is_err());
    }
}
