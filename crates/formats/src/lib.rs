//! # dsgrid-formats — the recording formats of the field, without simulator types
//!
//! **What it is.** The byte layouts that LiDAR recordings and the tools around them use, as
//! plain encoders and decoders that neither the simulator nor the fusion library owns:
//!
//! - [`vlp16`]: the Velodyne VLP-16 UDP data packet (VLP-16 user manual, ch. 9): 12 blocks
//!   of a 0xFFEE flag, an azimuth in 0.01° and 2 × 16 channels of distance (2 mm units) and
//!   reflectivity, a timestamp in µs past the hour, the return mode and product bytes.
//! - [`pcap`]: classic libpcap capture files of Ethernet/IPv4/UDP frames, as `tcpdump`,
//!   Wireshark, VeloView and velodyne_decoder read them.
//!
//! The crate depends on nothing but `std`: the simulator writes through it, and a reader of
//! recorded data can use it without pulling in either.

pub mod pcap;
pub mod recording;
pub mod ros2;
pub mod vlp16;
