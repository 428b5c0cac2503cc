//! Numbers in error messages: short, exact enough to recognise, never 309 digits.

/// `v` as a person would write it: the shortest round-trip form for ordinary magnitudes,
/// scientific notation outside [10⁻⁴, 10⁷), and `NaN`, `inf`, `-inf` as such.
pub fn readable(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else if v == 0.0 || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// [`readable`] of an `f32`, printed at `f32` precision (`0.1`, not `0.10000000149`).
pub fn readable32(v: f32) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else if v.is_finite() {
        format!("{v}")
    } else {
        readable(f64::from(v))
    }
}

/// [`readable32`] of a value found in a single-precision field, with the reason when it is
/// infinite: a number written beyond ±3.4e38 (such as `1e308`) reads as infinite there.
pub fn found32(v: f32) -> String {
    if v.is_infinite() {
        format!(
            "{} (this field is single precision: a number written beyond ±3.4e38, such as 1e308, reads as infinite)",
            readable32(v)
        )
    } else {
        readable32(v)
    }
}

/// A byte count in binary units (`4.8 GiB`).
pub fn bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_written() {
        assert_eq!(readable(1e308), "1e308");
        assert_eq!(readable(-3e38), "-3e38");
        assert_eq!(readable(0.1), "0.1");
        assert_eq!(readable(2.5e-5), "2.5e-5");
        assert_eq!(readable(99_999.0), "99999");
        assert_eq!(readable(1e7), "1e7");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(f64::NAN), "NaN");
        assert_eq!(readable(f64::NEG_INFINITY), "-inf");
        assert_eq!(readable32(0.1), "0.1");
        assert_eq!(readable32(1e20), "1e20");
        assert_eq!(readable32(f32::INFINITY), "inf");
        assert_eq!(found32(0.1), "0.1");
        assert!(found32(f32::NEG_INFINITY).starts_with("-inf (this field is single precision"));
        assert_eq!(bytes(512), "512 B");
        assert_eq!(bytes(5 << 30), "5.0 GiB");
        assert_eq!(bytes(1536), "1.5 KiB");
    }
}
