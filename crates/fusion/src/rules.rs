//! The range rules of config files, one message form for every config dsgrid reads (the
//! pipeline's, the trackers', the experiments'), and the one RON parse of them.
//!
//! **The concept.** Each component's parameters say what they accept by implementing
//! [`Validate`] beside their own definition; [`Rules`] carries the file being checked and
//! writes every broken rule the same way: the file, the field's path, the rule, and the
//! value found, printed readably ([`Found`]). The limits shared by several components
//! live here, once.

use crate::error::FusionError;

/// Largest grid-centre coordinate accepted, metres.
pub const MAX_COORDINATE_M: f64 = 1.0e6;
/// Highest band limit (`ground_max`, `obstacle_max`) above the ground, metres.
pub const MAX_BAND_M: f32 = 50.0;
/// Largest height step or inlier distance of a ground separator (`zdiff.lambda`,
/// `ransac.inlier_distance`, the Z-difference baseline's `lambda`), metres.
pub const MAX_STEP_M: f64 = 10.0;
/// Longest free-space sweep accepted, metres (twice the VLP-16's range).
pub const MAX_SWEEP_M: f64 = 200.0;
/// Most RANSAC iterations accepted (a scan takes about 1 ms per 100 at the defaults).
pub const MAX_RANSAC_ITERATIONS: usize = 100_000;
/// Finest evaluation grid accepted, metres (the VLP-16 measures range to ±3 cm).
pub const MIN_RESOLUTION_M: f64 = 0.01;

/// A value as an error prints it: readably, and a single-precision one's infinity explained.
pub struct Found(String);

impl From<f64> for Found {
    fn from(v: f64) -> Self {
        Found(dsgrid_io::num::readable(v))
    }
}

impl From<f32> for Found {
    fn from(v: f32) -> Self {
        Found(dsgrid_io::num::found32(v))
    }
}

macro_rules! found_from_int {
    ($($t:ty),*) => {$(
        impl From<$t> for Found {
            fn from(v: $t) -> Self {
                Found(dsgrid_io::num::readable(f64::from(v)))
            }
        }
    )*};
}
found_from_int!(u8, u16, u32, i8, i16, i32);

/// The range rules of config files, one message form for every config that dsgrid reads
/// (the pipeline's, the tracker's, the experiments'): each check names the file, the field
/// and the rule, and prints the value found readably.
pub struct Rules<'a> {
    /// The file the values came from, named in every error.
    pub file: &'a str,
}

impl Rules<'_> {
    /// `ok`, or an error saying that `field` expected `rule` and found `value`.
    pub fn check(
        &self,
        ok: bool,
        field: &str,
        rule: &str,
        value: impl Into<Found>,
    ) -> Result<(), FusionError> {
        if ok {
            Ok(())
        } else {
            Err(FusionError::Config {
                file: self.file.to_string(),
                field: field.to_string(),
                message: format!("expected {rule}, found {}", value.into().0),
            })
        }
    }

    /// A finite coordinate of magnitude ≤ [`MAX_COORDINATE_M`].
    pub fn coordinate(&self, v: f64, field: &str) -> Result<(), FusionError> {
        self.check(
            v.is_finite() && v.abs() <= MAX_COORDINATE_M,
            field,
            "a finite coordinate within ±10⁶ m",
            v,
        )
    }

    /// A value strictly between 0 and 1.
    pub fn open01(&self, v: f64, field: &str) -> Result<(), FusionError> {
        self.check(v > 0.0 && v < 1.0, field, "a value in (0, 1)", v)
    }

    /// A finite value > 0.
    pub fn positive(&self, v: f64, field: &str) -> Result<(), FusionError> {
        self.check(v > 0.0 && v.is_finite(), field, "a finite value > 0", v)
    }

    /// A finite height > 0 and at most `max` metres (a single-precision field).
    pub fn height_up_to(&self, v: f32, max: f64, field: &str) -> Result<(), FusionError> {
        self.check(
            v > 0.0 && f64::from(v) <= max,
            field,
            &format!("a height in (0, {max}] m"),
            v,
        )
    }
}

/// Parses RON text into `T`; a syntax error or unknown field names `file`, line and column
/// ([`dsgrid_io::syntax::parse_ron`], the one RON parse).
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T, FusionError> {
    Ok(dsgrid_io::syntax::parse_ron(text, file)?)
}

/// The range rules of one component of a config, written the same way for every component
/// (the pipeline's and the tracker's alike): [`Rules`] names the file, `field` is the
/// component's path in it (`sensor_model`, `hbof`), and the first rule broken is the error.
pub trait Validate {
    /// Checks every range rule of `self`, found at `field` of `r`'s file.
    fn validate_in(&self, r: &Rules<'_>, field: &str) -> Result<(), FusionError>;
}

impl Rules<'_> {
    /// The range rules of a component at `field`.
    pub fn component(&self, c: &impl Validate, field: &str) -> Result<(), FusionError> {
        c.validate_in(self, field)
    }
}

/// Fields renamed to carry their units, (old name, new name): files that use an old name
/// still load (a serde alias on each field), and so do sweep paths ([`current_path`]).
pub const RENAMED: [(&str, &str); 10] = [
    ("accel_std", "accel_std_mps2"),
    ("v_max", "v_max_mps"),
    ("t_max", "t_max_s"),
    ("position_noise", "position_noise_m"),
    ("velocity_noise", "velocity_noise_mps"),
    ("newborn_velocity_std", "newborn_velocity_std_mps"),
    ("initial_velocity_max", "initial_velocity_max_mps"),
    ("margin", "margin_m"),
    ("min_range", "min_range_m"),
    ("max_range", "max_range_m"),
];

/// A field path into a pipeline or tracker config (`hbof.accel_std`,
/// `free_space.min_range`) with every renamed field under its current name
/// (`hbof.accel_std_mps2`); the other fields as they are.
pub fn current_path(path: &str) -> String {
    path.split('.')
        .map(|segment| {
            let (name, index) = segment.split_at(segment.find('[').unwrap_or(segment.len()));
            match RENAMED.iter().find(|(old, _)| *old == name) {
                Some((_, new)) => format!("{new}{index}"),
                None => segment.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join(".")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each rule at its bounds: in, at, beyond, and not a number.
    #[test]
    fn the_rules_accept_their_ranges_and_nothing_else() {
        let r = Rules { file: "f.ron" };
        assert!(r.positive(1.0, "x").is_ok());
        for v in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert!(r.positive(v, "x").is_err(), "{v}");
        }
        assert!(r.open01(0.5, "x").is_ok());
        for v in [0.0, 1.0, f64::NAN] {
            assert!(r.open01(v, "x").is_err(), "{v}");
        }
        assert!(r.height_up_to(10.0, 10.0, "x").is_ok());
        for v in [0.0, 10.5, f32::NAN] {
            assert!(r.height_up_to(v, 10.0, "x").is_err(), "{v}");
        }
        assert!(r.coordinate(MAX_COORDINATE_M, "x").is_ok());
        for v in [1.5e6, -1.5e6, f64::NAN, f64::INFINITY] {
            assert!(r.coordinate(v, "x").is_err(), "{v}");
        }
        let e = r.positive(-2.0, "a.b").unwrap_err().to_string();
        assert!(
            e.contains("f.ron") && e.contains("a.b") && e.contains("found -2"),
            "{e}"
        );
    }

    #[test]
    fn renamed_fields_are_read_under_their_old_names() {
        assert_eq!(current_path("hbof.accel_std"), "hbof.accel_std_mps2");
        assert_eq!(
            current_path("free_space.min_range"),
            "free_space.min_range_m"
        );
        assert_eq!(current_path("hbof.particles"), "hbof.particles");
        assert_eq!(current_path("a[2].margin"), "a[2].margin_m");
        assert_eq!(current_path("v_max[1]"), "v_max_mps[1]");
        let old: crate::hbof::HbofParams =
            parse_ron("(accel_std: 3.5, v_max: 9.0, t_max: 2.0)", "x").unwrap();
        assert_eq!(
            (old.accel_std_mps2, old.v_max_mps, old.t_max_s),
            (3.5, 9.0, 2.0)
        );
        let fs: crate::sensor_model::FreeSpaceParams =
            parse_ron("(margin: 0.2, min_range: 2.0, max_range: 30.0)", "x").unwrap();
        assert_eq!(
            (fs.margin_m, fs.min_range_m, fs.max_range_m),
            (0.2, 2.0, 30.0)
        );
        let d: crate::dogm::DogmParams = parse_ron(
            "(position_noise: 0.1, velocity_noise: 0.3, newborn_velocity_std: 4.0, initial_velocity_max: 5.0)",
            "x",
        )
        .unwrap();
        assert_eq!(
            (
                d.position_noise_m,
                d.velocity_noise_mps,
                d.newborn_velocity_std_mps,
                d.initial_velocity_max_mps
            ),
            (0.1, 0.3, 4.0, 5.0)
        );
        let sf: crate::self_filter::SelfFilter = parse_ron("(min_range: 1.5)", "x").unwrap();
        assert_eq!(sf.min_range_m, 1.5);
    }
}
