//! # dsgrid-fusion — evidential occupancy grids (work in progress)
//!
//! This crate will turn LiDAR point clouds — plain points in the world frame with their laser
//! origin, the vehicle pose and a timestamp — into a Dempster–Shafer occupancy grid, with
//! ground separation, the VLP-16 sensor model, baselines and HBOF velocity tracking
//! (SPEC §2–§4). It deliberately does not depend on the simulator, so recorded data flows
//! through it unchanged. Nothing is implemented yet.
