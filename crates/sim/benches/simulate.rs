//! Criterion benchmark: one two-sensor frame of `urban_static` at full resolution.
fn main() {}
