//! Plainer words for a few parser messages that mislead.
//!
//! The RON parser reads `seed: 7.5` for an integer field as the integer `7` followed by
//! something unexpected, and says "Expected comma". [`explain`] looks at the text where the
//! parser stopped and says what is really wrong.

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
