//! User-chosen names that become file or folder names.
//!
//! A scenario's `name` names its output folder and a sensor's `name` its point-cloud files.
//! Both pass [`check`] first: 1–64 characters of `A–Z a–z 0–9 _ - .`, not starting with a
//! dot. So `../x`, `/etc`, `a/b`, a NUL byte or a name hidden as a dot-file never reach the
//! file system.

/// Longest name accepted, characters.
pub const MAX_LEN: usize = 64;

/// Why a name cannot be a file name.
pub fn problem(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("expected a non-empty name".into());
    }
    if name.chars().count() > MAX_LEN {
        return Some(format!(
            "expected at most {MAX_LEN} characters, found {}",
            name.chars().count()
        ));
    }
    if name.starts_with('.') {
        return Some(format!(
            "expected a name that does not start with '.', found {name:?}"
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Some(format!(
            "expected only letters, digits, '_', '-' and '.' (it becomes a file name), found {c:?} in {name:?}"
        ));
    }
    None
}

/// `name` when it is a safe file name, else the reason.
pub fn check(name: &str) -> Result<&str, String> {
    match problem(name) {
        None => Ok(name),
        Some(p) => Err(p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_safe_names_pass() {
        for ok in ["urban_static", "front-left", "v1.2", "A"] {
            assert_eq!(check(ok), Ok(ok));
        }
        for bad in [
            "", "../x", "/abs", "a/b", "a\\b", "a\0b", ".hidden", "a b", "é",
        ] {
            assert!(check(bad).is_err(), "{bad:?}");
        }
        assert!(check(&"x".repeat(65)).is_err());
        assert!(check(&"x".repeat(64)).is_ok());
    }
}
