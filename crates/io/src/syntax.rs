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
        .map_err(|e| SyntaxError {
            file: file.to_string(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: explain(
                text,
                e.span.start.line,
                e.span.start.col,
                &e.code.to_string(),
            ),
        })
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
        return format!("{message}: this field takes a whole number, found a fraction or exponent");
    }
    message.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let e = parse_ron::<S>("(seed: 1, colour: 2)", "s.ron").unwrap_err();
        assert!(e.message.contains("colour"), "{e}");
    }

    #[test]
    fn a_fraction_in_an_integer_field_is_named() {
        let t = "(\n    seed: 7.5,\n)";
        assert_eq!(
            explain(t, 2, 12, "Expected comma"),
            "Expected comma: this field takes a whole number, found a fraction or exponent"
        );
        assert_eq!(explain(t, 2, 5, "Expected comma"), "Expected comma");
        assert_eq!(explain(t, 9, 1, "Unexpected end"), "Unexpected end");
    }
}
