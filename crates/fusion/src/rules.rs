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
