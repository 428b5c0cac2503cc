//! # dsgrid-formats — the recording formats of the field, without simulator types
//!
//! **What it is.** The byte layouts that LiDAR recordings and the tools around them use, as
//! plain encoders and decoders that neither the simulator nor the fusion library owns:
//!
//! - [`velodyne`]: the Velodyne UDP data packet (12 blocks of a 0xFFEE flag, an azimuth in
//!   0.01° and 32 channels of distance and reflectivity, a timestamp in µs past the hour,
//!   the return mode and product bytes) and the laser tables of the VLP-16, HDL-32E and
//!   VLP-32C that turn it into points; which model a capture holds; the `$GPRMC` sentences
//!   of the position packets.
//! - [`pcap`]: classic libpcap and pcapng capture files of Ethernet/IPv4/UDP frames, as
//!   `tcpdump`, Wireshark, VeloView and velodyne_decoder read them (whole, or from a file a
//!   chunk at a time); [`recording`] reads a Velodyne capture back as revolutions (all at
//!   once, or one at a time from its file), counting what it skips; [`timeline`] judges
//!   which packets' timestamps are in line with the packets around them.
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
pub mod timeline;
pub mod velodyne;
