//! Velocity particles as both trackers keep them: the struct-of-arrays store, the counting
//! sort that groups them by cell, and the storage helpers that split the store into
//! disjoint slots for parallel writers.
//!
//! **The concept.** A particle filter on a grid keeps many weighted velocity hypotheses,
//! each at a world position. Every cycle they move, and then have to be found by cell:
//! [`sort::counting_sort`] brings the particles of each cell together (parallel by target
//! range, deterministic for any thread count), so the per-cell update reads one contiguous
//! range. The HBOF ([`crate::hbof`]) and the DS-DOGM ([`crate::dogm`]) both use it; the
//! DS-DOGM keeps positions and velocities only (its particles share one weight per cell).

pub mod sort;
pub mod storage;
mod store;

pub use store::Particles;
