//! # dsgrid-formats — the recording formats of the field, without simulator types
//!
//! **What it is.** The byte layouts that LiDAR recordings and the tools around them use, as
//! plain encoders and decoders that neither the simulator nor the fusion library owns:
//!
//! - [`vlp16`]: the Velodyne VLP-16 UDP data packet (VLP-16 user manual, ch. 9): 12 blocks
//!   of a 0xFFEE flag, an azimuth in 0.01° and 2 × 16 channels of distance (2 mm units) and
//!   reflectivity, a timestamp in µs past the hour, the return mode and product bytes.
//! - [`pcap`]: classic libpcap capture files of Ethernet/IPv4/UDP frames, as `tcpdump`,
//!   Wireshark, VeloView and velodyne_decoder read them; [`recording`] reads a VLP-16
//!   capture back as revolutions.
//! - [`ros2`]: the ROS 2 messages dsgrid writes, CDR-encoded with their `ros2msg` schemas;
//!   [`ros2_read`] decodes the ones it reads (point clouds, transforms, odometry), and
//!   [`bag`] reads them from a ROS 2 bag in MCAP.
//! - [`npy`]: NumPy `.npy` array files, for maps users take away.
//!
//! The crate depends on `std` and the `mcap` crate only: the simulator writes through it,
//! and a reader of recorded data can use it without pulling in either.

pub mod bag;
pub mod npy;
pub mod pcap;
pub mod recording;
pub mod ros2;
pub mod ros2_read;
pub mod vlp16;
