//! # dsgrid-align — where the transforms come from
//!
//! **The concept.** Every map dsgrid builds places each scan with a sensor mount (where the
//! LiDAR sits on the vehicle) and a pose (where the vehicle is). On a vehicle both are
//! estimated. This crate estimates the first, as the thesis's App. B does: the vehicle
//! stands on flat ground with a second plane (a wall) in view of both sensors; RANSAC fits
//! both planes in each sensor's cloud ([`plane`]); the ground's normal gives each sensor's
//! roll, pitch and height (a rotation to a temporary frame by Rodrigues' formula, Eq.
//! B.1–B.6); the wall's normal gives the second sensor's yaw relative to the first, and its
//! distances with the measured baseline between the sensors the translation (Eq.
//! B.7–B.13); the vehicle frame lies halfway between the sensors on the ground, its x axis
//! halfway between theirs (Eq. B.14–B.15) ([`calibration`]); point-to-plane ICP of the
//! overlapping clouds refines it ([`refine`]). And it estimates the second
//! by LiDAR odometry in the manner of KISS-ICP: each scan registered by point-to-point ICP
//! against a voxel-hash map of the scans before it ([`odometry`], [`voxel`]).
//!
//! The crate works on plain point arrays in each sensor's frame: recorded clouds and
//! simulated ones go through it alike. Every random draw (RANSAC's samples) comes from a
//! seeded generator, so a calibration is reproducible bit for bit.

pub mod calibration;
pub mod odometry;
pub mod plane;
pub mod refine;
pub mod voxel;
