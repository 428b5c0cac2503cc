//! The one RON parse of dsgrid's files, and plainer words for parser messages that mislead.
//!
//! Scenarios, pipeline configs and tracker configs are all read by [`parse_ron`]: the same
//! RON options (implicit `Some`), the byte-order mark dropped, and a syntax error or unknown
//! field as a [`SyntaxError`] naming file, line and column. The RON parser reads `seed: 7.5`
//! for an integer field as the integer `7` followed by something unexpected, and says
//! "Expected comma"; [`explain`] looks at the text where the parser stopped and says what is
//! really wrong.

/// A file whose text does not parse into its schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyntaxError {
    /// File name.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What the parser expected.
    pub message: String,
}

impl std::fmt::Display for SyntaxError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.column, self.message
        )
    }
}

impl std::error::Error for SyntaxError {}

/// Parses RON `text` (read from `file`, named in errors) into `T`.
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, SyntaxError> {
    let text = crate::read::without_bom(text);
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text)
        .map_err(|e| {
            let (line, column) = (e.span.start.line, e.span.start.col);
            if let Some((l, c)) = unclosed_string(text, line, column) {
                return SyntaxError {
                    file: file.to_string(),
                    line: l,
                    column: c,
                    message: format!(
                        "the string opened here is not closed on its line: add the closing quote (the parser read on to {line}:{column}, where it stopped: {})",
                        e.code
                    ),
                };
            }
            SyntaxError {
                file: file.to_string(),
                line,
                column,
                message: explain(text, line, column, &e.code.to_string()),
            }
        })
}

/// Where the string literal that ran on past its line before 1-based (`line`, `column`)
/// opened: the position of its opening quote, when the last string before the error spans
/// lines (no value of dsgrid's files holds a line break, so a string that does is one
/// whose closing quote is missing, and the parser's own error comes later, at the next
/// quote).
fn unclosed_string(text: &str, line: usize, column: usize) -> Option<(usize, usize)> {
    let (mut l, mut c) = (1usize, 1usize);
    let mut open: Option<(usize, usize, bool)> = None; // (line, column, spans lines)
    let mut last: Option<(usize, usize, bool)> = None;
    let mut escaped = false;
    for ch in text.chars() {
        if (l, c) >= (line, column) {
            break;
        }
        match open.as_mut() {
            Some(o) => {
                if escaped {
                    escaped = false;
                } else if ch == '\\' {
                    escaped = true;
                } else if ch == '"' {
                    last = open.take();
                } else if ch == '\n' {
                    o.2 = true;
                }
            }
            None if ch == '"' => open = Some((l, c, false)),
            None => {}
        }
        if ch == '\n' {
            l += 1;
            c = 1;
        } else {
            c += 1;
        }
    }
    match open.or(last) {
        Some((l, c, true)) => Some((l, c)),
        _ => None,
    }
}

/// The parser's `message` for an error at 1-based `line`, `column` of `text`, with a plainer
/// explanation added where the text shows one.
pub fn explain(text: &str, line: usize, column: usize, message: &str) -> String {
    let Some(l) = text.lines().nth(line.saturating_sub(1)) else {
        return message.to_string();
    };
    let chars: Vec<char> = l.chars().collect();
    let at = column.saturating_sub(1);
    let here = chars.get(at).copied();
    let before = at.checked_sub(1).and_then(|i| chars.get(i)).copied();
    let digit_before = before.is_some_and(|c| c.is_ascii_digit());
    if digit_before && matches!(here, Some('.' | 'e' | 'E')) {
        // The parser read the digits as a whole number and then expected a comma; what is
        // wrong is the number.
        return "this field takes a whole number, found a fraction or exponent".to_string();
    }
    if message == "Integer is out of bounds" {
        // A whole number the field's integer type cannot hold: the parser names neither
        // the number nor the range.
        let start = (0..at.min(chars.len()))
            .rev()
            .take_while(|&i| chars[i].is_ascii_digit() || chars[i] == '-')
            .last()
            .unwrap_or(at);
        let number: String = chars[start.min(chars.len())..]
            .iter()
            .enumerate()
            .take_while(|(i, c)| c.is_ascii_digit() || (*i == 0 && **c == '-'))
            .map(|(_, c)| c)
            .collect();
        let field = l[..l.char_indices().nth(start).map_or(l.len(), |(b, _)| b)]
            .trim_end()
            .strip_suffix(':')
            .map(|f| {
                f.rsplit(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .next()
                    .unwrap_or("")
                    .to_string()
            })
            .filter(|f| !f.is_empty());
        let field = field.map_or(String::new(), |f| format!("{f}: "));
        if number.starts_with('-') {
            return format!(
                "{field}expected a whole number ≥ 0 (a count or a seed), found {number}"
            );
        }
        // The field's type holds less than the number: the widest unsigned type that does.
        let max = match number.parse::<u128>() {
            Ok(n) => [
                u8::MAX as u128,
                u16::MAX as u128,
                u32::MAX as u128,
                u64::MAX as u128,
            ]
            .into_iter()
            .rev()
            .find(|&m| m < n)
            .unwrap_or(u64::MAX as u128),
            Err(_) => u64::MAX as u128,
        };
        return format!("{field}expected a whole number of at most {max}, found {number}");
    }
    if message.contains("raw identifier") {
        // A value where a structure's field name belongs: the structure was written as a
        // tuple of values, `(30, 30, 30)`, and the parser suggests a Rust raw identifier.
        let found: String = chars[at.min(chars.len())..]
            .iter()
            .take_while(|c| !matches!(c, ',' | ')' | ' '))
            .collect();
        return format!(
            "expected a field name here, found the value {found:?}: write the structure's fields by name, e.g. `(size_x: 30, size_y: 30)`, not as a list of values"
        );
    }
    message.to_string()
}

/// A float value of a config's RON text, as pretty RON writes it (one value per line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FloatField {
    /// 0-based line.
    pub line: usize,
    /// The field it is the value of: `name` for `name: 0.5,`, the enclosing field's name
    /// for an element of a tuple or list written on a line of its own.
    pub field: String,
    /// Byte range of the literal in the line.
    pub range: std::ops::Range<usize>,
}

/// Every float value of `text` written one per line, as `ron::ser::to_string_pretty`
/// writes a config: `name: 0.5,` and, inside a tuple or list, `0.5,`. A literal is a float
/// when it has a point or an exponent (`1.0`, `1e-6`) or is `inf`/`NaN`; whole numbers are
/// integers and left out. For tests that feed every float field of a config a value its
/// rules must refuse.
pub fn float_fields(text: &str) -> Vec<FloatField> {
    let is_float = |v: &str| {
        let t = v.trim_start_matches('-');
        (t.contains(['.', 'e', 'E']) || t == "inf" || t == "NaN")
            && t.parse::<f64>().is_ok()
            && !t.starts_with('.')
    };
    let mut out = Vec::new();
    let mut open: Vec<String> = Vec::new();
    for (line, l) in text.lines().enumerate() {
        let body = l.trim_end().trim_end_matches(',');
        let lead = body.len() - body.trim_start().len();
        let (field, value, at) = match body.trim_start().split_once(": ") {
            Some((name, v)) if name.chars().all(|c| c.is_alphanumeric() || c == '_') => {
                (name.to_string(), v, lead + name.len() + 2)
            }
            _ => (
                open.last().cloned().unwrap_or_default(),
                body.trim_start(),
                lead,
            ),
        };
        if value.ends_with('(') || value.ends_with('[') {
            open.push(field.clone());
        }
        let closes = body.trim_start().starts_with([')', ']']);
        if closes {
            open.pop();
        }
        if is_float(value) {
            out.push(FloatField {
                line,
                field,
                range: at..at + value.len(),
            });
        } else if let Some(inner) = value
            .strip_prefix('(')
            .and_then(|v| v.strip_suffix(')'))
            .filter(|v| !v.contains([':', '(', '"']))
        {
            // An inline tuple of numbers, `center: (10.0, -5.5, 0.75)`: each float element,
            // under the tuple's field.
            let mut from = at + 1;
            for element in inner.split(',') {
                let lit = element.trim();
                let start = from + (element.len() - element.trim_start().len());
                if is_float(lit) {
                    out.push(FloatField {
                        line,
                        field: field.clone(),
                        range: start..start + lit.len(),
                    });
                }
                from += element.len() + 1;
            }
        }
    }
    out
}

/// `text` with the float of `f` replaced by `value`.
pub fn with_float(text: &str, f: &FloatField, value: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == f.line {
                format!("{}{value}{}", &l[..f.range.start], &l[f.range.end..])
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Floats on their own lines are found with their field; integers and names are not.
    #[test]
    fn float_fields_of_pretty_ron() {
        let t = "(\n    seed: 3,\n    mass: 0.5,\n    big: 1e-6,\n    pos: (\n        1.5,\n        -2.0,\n    ),\n    name: \"a.b\",\n    max_range: 2.0,\n    \"key\": 0.5,\n    at: (1.0, -2.5, 3),\n)";
        let f = float_fields(t);
        let names: Vec<&str> = f.iter().map(|f| f.field.as_str()).collect();
        // Field names with underscores count; a quoted map key is not a field name.
        assert_eq!(
            names,
            ["mass", "big", "pos", "pos", "max_range", "at", "at"]
        );
        let line = t.lines().nth(f[6].line).unwrap();
        assert_eq!(
            (&line[f[5].range.clone()], &line[f[6].range.clone()]),
            ("1.0", "-2.5")
        );
        assert_eq!(
            &t.lines().nth(f[0].line).unwrap()[f[0].range.clone()],
            "0.5"
        );
        let changed = with_float(t, &f[3], "NaN");
        assert!(changed.contains("        NaN,"), "{changed}");
        assert_eq!(float_fields(&changed).len(), 7);
        assert!(with_float(t, &f[6], "NaN").contains("    at: (1.0, NaN, 3),"));
        assert!(with_float(t, &f[4], "inf").contains("    max_range: inf,"));
    }

    #[test]
    fn parse_names_file_line_and_column() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        struct S {
            #[allow(dead_code)]
            seed: u64,
            #[allow(dead_code)]
            name: Option<String>,
        }
        let ok: S = parse_ron("\u{feff}(seed: 3, name: \"a\")", "s.ron").unwrap();
        assert_eq!(ok.seed, 3);
        let e = parse_ron::<S>("(\n    seed: 7.5,\n)", "s.ron").unwrap_err();
        assert_eq!((e.file.as_str(), e.line, e.column), ("s.ron", 2, 12));
        assert!(e.to_string().starts_with("s.ron:2:12: "), "{e}");
        assert!(e.message.contains("whole number"), "{e}");
        assert!(!e.message.contains("Expected comma"), "{e}");
        // An unclosed string is reported at its opening quote, not where the parser
        // stopped (the next quote, lines later).
        let text = "(\n    seed: 3,\n    name: \"a,\n    other: 1,\n    more: \"b\",\n)";
        let e = parse_ron::<S>(text, "s.ron").unwrap_err();
        assert_eq!((e.line, e.column), (3, 11), "{e}");
        assert!(e.message.contains("not closed on its line"), "{e}");
        // A closed string before an error elsewhere is not blamed.
        let e = parse_ron::<S>("(\n    name: \"a\",\n    seed: x,\n)", "s.ron").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        let e = parse_ron::<S>("(seed: 1, colour: 2)", "s.ron").unwrap_err();
        assert!(e.message.contains("colour"), "{e}");
        // A structure written as a tuple of values: no Rust raw identifier suggested.
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        struct Outer {
            #[allow(dead_code)]
            inner: S,
        }
        let e = parse_ron::<Outer>("(inner: (30, 30, 30))", "g.ron").unwrap_err();
        assert_eq!((e.line, e.column), (1, 10), "{e}");
        assert!(
            e.message
                .contains("expected a field name here, found the value \"30\"")
                && !e.message.contains("r#"),
            "{e}"
        );
    }

    #[test]
    fn a_fraction_in_an_integer_field_is_named() {
        let t = "(\n    seed: 7.5,\n)";
        assert_eq!(
            explain(t, 2, 12, "Expected comma"),
            "this field takes a whole number, found a fraction or exponent"
        );
        assert_eq!(explain(t, 2, 5, "Expected comma"), "Expected comma");
        // After a digit, only a point or an exponent is a fraction.
        assert_eq!(
            explain("    seed: 7x,", 1, 12, "Expected comma"),
            "Expected comma"
        );
        assert_eq!(explain(t, 9, 1, "Unexpected end"), "Unexpected end");
        // A negative or too large whole number: the field, the number and the range.
        let t = "(\n    seed: -1,\n    particles: 99999999999999999999999,\n    young_cycles: 5000000000,\n)";
        assert_eq!(
            explain(t, 2, 12, "Integer is out of bounds"),
            "seed: expected a whole number ≥ 0 (a count or a seed), found -1"
        );
        let e = explain(t, 3, 16, "Integer is out of bounds");
        assert!(
            e.starts_with("particles: expected a whole number of at most 18446744073709551615")
                && e.ends_with("found 99999999999999999999999"),
            "{e}"
        );
        // Below 2⁶⁴ the field is narrower: a 32-bit one.
        assert_eq!(
            explain(t, 4, 19, "Integer is out of bounds"),
            "young_cycles: expected a whole number of at most 4294967295, found 5000000000"
        );
    }
}
