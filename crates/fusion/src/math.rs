//! Numerical functions the crate needs that `std` lacks.

/// The error function, Abramowitz & Stegun 7.1.26 (|error| < 1.5·10⁻⁷).
pub fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let y = 1.0 - poly * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        -y
    }
}

/// vᵀΣ⁻¹v of a velocity (or a velocity error) against a 2 × 2 covariance: the DS-DOGM's
/// dynamic test (the mean velocity against its own spread) and the NEES of an estimate.
/// None where Σ is singular — its determinant below 10⁻¹² of the variances' product
/// (relative, so the test does not depend on the units), as with a single particle or no
/// velocity noise.
pub fn mahalanobis2(v: [f64; 2], c: [[f64; 2]; 2]) -> Option<f64> {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    let scale = c[0][0] * c[1][1];
    let regular = det > 1e-12 * scale && scale > 0.0;
    if !regular {
        return None;
    }
    Some((c[1][1] * v[0] * v[0] - 2.0 * c[0][1] * v[0] * v[1] + c[0][0] * v[1] * v[1]) / det)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against tabulated values (Abramowitz & Stegun Table 7.1) within the approximation's
    /// 1.5·10⁻⁷; odd.
    #[test]
    fn erf_matches_its_table() {
        for (x, want) in [
            (0.0, 0.0),
            (0.1, 0.112_462_916),
            (0.5, 0.520_499_878),
            (1.0, 0.842_700_793),
            (2.0, 0.995_322_265),
            (3.0, 0.999_977_910),
        ] {
            assert!((erf(x) - want).abs() < 1.5e-7, "erf({x}) = {}", erf(x));
            assert!((erf(-x) + want).abs() < 1.5e-7);
        }
    }
}
