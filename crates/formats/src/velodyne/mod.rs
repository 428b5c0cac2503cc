//! Velodyne sensors: their data packets ([`packet`]), one laser table per model
//! ([`model`]), which model a capture holds ([`detect`]) and the NMEA sentences of their
//! position packets ([`nmea`]).

pub mod detect;
pub mod model;
pub mod nmea;
pub mod packet;

pub use model::{Laser, Model};
pub use packet::{DataPacket, Decoder, PacketError, Return, ReturnChoice};
