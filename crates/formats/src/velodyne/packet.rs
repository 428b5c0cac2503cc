//! The Velodyne data packet: 1,206 bytes of UDP payload, sent to port 2368, the same
//! layout for the VLP-16, HDL-32E and VLP-32C ([`super::model`] says what differs).
//!
//! Layout (VLP-16 user manual §9.3): 12 data blocks of 100 bytes — the flag 0xFFEE, the
//! azimuth of the block's first firing in hundredths of a degree (0–35,999, clockwise seen
//! from above, 0 = the sensor's front; real sensors now and then send 36,000, which
//! VeloView and velodyne_decoder read as 0, and so does this decoder), then 32 channels of
//! 3 bytes: distance in the model's unit (0 = no return) and calibrated reflectivity
//! (0–255). Then a 4-byte timestamp, µs past the top of the hour of the packet's first
//! firing, the return mode (0x37 strongest, 0x38 last, 0x39 dual) and the product id (0x22
//! VLP-16, 0x21 HDL-32E, 0x28 VLP-32C). All multi-byte fields are little-endian. A decoder
//! ([`Decoder`]) turns a packet into returns with a model's laser table.

use super::model::Model;

/// Bytes of the UDP payload of a data packet.
pub const PACKET_BYTES: usize = 1206;
/// Data blocks per packet.
pub const BLOCKS: usize = 12;
/// Channels per block.
pub const CHANNELS: usize = 32;
/// Block start flag, as it appears on the wire (0xFF then 0xEE).
pub const BLOCK_FLAG: [u8; 2] = [0xFF, 0xEE];
/// Return-mode byte of strongest return.
pub const STRONGEST_RETURN: u8 = 0x37;
/// Return-mode byte of last return.
pub const LAST_RETURN: u8 = 0x38;
/// Return-mode byte of dual return: blocks in pairs of one azimuth, the even block the last
/// return, the odd block the strongest (the second strongest where the last is the
/// strongest), each pair one firing group (VLP-16 manual §9.3.2).
pub const DUAL_RETURN: u8 = 0x39;

/// Which returns of a dual-return packet to decode (single-return packets hold one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReturnChoice {
    /// The strongest return (dual: the odd blocks).
    #[default]
    Strongest,
    /// The last return (dual: the even blocks).
    Last,
    /// Both (dual: the strongest where it differs from the last, after the last).
    Both,
}
/// UDP port the data packets are sent to (and from).
pub const DATA_PORT: u16 = 2368;

/// The fastest rotation of the Velodyne sensors, Hz.
pub const MAX_ROTATION_HZ: f64 = 20.0;

/// One data block: an azimuth and 32 channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    /// Azimuth of the first firing, 0.01° clockwise from the front (0–35,999).
    pub azimuth: u16,
    /// Distance per channel in the model's unit (0: no return).
    pub distance: [u16; CHANNELS],
    /// Reflectivity per channel.
    pub reflectivity: [u8; CHANNELS],
}

impl Default for Block {
    fn default() -> Self {
        Block {
            azimuth: 0,
            distance: [0; CHANNELS],
            reflectivity: [0; CHANNELS],
        }
    }
}

/// One data packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DataPacket {
    /// The 12 blocks.
    pub blocks: [Block; BLOCKS],
    /// µs past the top of the hour of the first firing.
    pub timestamp_us: u32,
    /// Return mode byte.
    pub return_mode: u8,
    /// Product id byte.
    pub product: u8,
}

/// Why a payload is not a VLP-16 data packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PacketError {
    /// Not 1,206 bytes.
    Length(usize),
    /// Block `block` does not start with 0xFFEE (byte offset `offset`).
    Flag {
        /// The block.
        block: usize,
        /// Its byte offset in the payload.
        offset: usize,
    },
    /// An azimuth above 36,000.
    Azimuth {
        /// The block.
        block: usize,
        /// The value read.
        value: u16,
    },
    /// Another product id than the capture's other packets carry.
    Product {
        /// The byte read.
        found: u8,
        /// The byte of the capture's other packets.
        expected: u8,
    },
    /// A return-mode byte that is none of 0x37, 0x38, 0x39.
    ReturnMode(u8),
    /// A block whose azimuth is out of line with the blocks around it (a damaged azimuth
    /// within 0–36,000): the blocks on either side agree with each other, or, in a
    /// dual-return packet, the two blocks of one firing differ.
    AzimuthOutOfLine {
        /// The block.
        block: usize,
        /// The value read.
        value: u16,
        /// What the blocks around it say, 0.01°.
        expected: u16,
    },
}

impl std::fmt::Display for PacketError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PacketError::Length(n) => write!(
                f,
                "{n} bytes, expected a {PACKET_BYTES}-byte Velodyne data packet"
            ),
            PacketError::Flag { block, offset } => {
                write!(
                    f,
                    "block {block} (byte {offset}) does not start with the flag 0xFFEE"
                )
            }
            PacketError::Azimuth { block, value } => {
                write!(f, "block {block}: azimuth {value} is above 36000 (0.01°)")
            }
            PacketError::Product { found, expected } => write!(
                f,
                "product id 0x{found:02X}, expected 0x{expected:02X} as the capture's other packets"
            ),
            PacketError::ReturnMode(m) => write!(
                f,
                "return mode 0x{m:02X}, expected 0x37 (strongest), 0x38 (last) or 0x39 (dual)"
            ),
            PacketError::AzimuthOutOfLine {
                block,
                value,
                expected,
            } => write!(
                f,
                "block {block}: azimuth {value} out of line with the blocks around it (about {expected}, 0.01°)"
            ),
        }
    }
}

impl std::error::Error for PacketError {}

impl DataPacket {
    /// The payload bytes.
    pub fn encode(&self) -> [u8; PACKET_BYTES] {
        let mut out = [0u8; PACKET_BYTES];
        for (b, block) in self.blocks.iter().enumerate() {
            let o = b * 100;
            out[o..o + 2].copy_from_slice(&BLOCK_FLAG);
            out[o + 2..o + 4].copy_from_slice(&block.azimuth.to_le_bytes());
            for c in 0..CHANNELS {
                let k = o + 4 + 3 * c;
                out[k..k + 2].copy_from_slice(&block.distance[c].to_le_bytes());
                out[k + 2] = block.reflectivity[c];
            }
        }
        out[1200..1204].copy_from_slice(&self.timestamp_us.to_le_bytes());
        out[1204] = self.return_mode;
        out[1205] = self.product;
        out
    }

    /// Decodes a payload: its length, block flags and azimuths are checked (36,000 read as
    /// 0), its return-mode and product bytes are kept as they are for the reader to judge
    /// ([`DataPacket::check_mode`]).
    pub fn decode(bytes: &[u8]) -> Result<DataPacket, PacketError> {
        if bytes.len() != PACKET_BYTES {
            return Err(PacketError::Length(bytes.len()));
        }
        let mut p = DataPacket {
            timestamp_us: u32::from_le_bytes([bytes[1200], bytes[1201], bytes[1202], bytes[1203]]),
            return_mode: bytes[1204],
            product: bytes[1205],
            ..DataPacket::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            let o = b * 100;
            if bytes[o..o + 2] != BLOCK_FLAG {
                return Err(PacketError::Flag {
                    block: b,
                    offset: o,
                });
            }
            block.azimuth = match u16::from_le_bytes([bytes[o + 2], bytes[o + 3]]) {
                36_000 => 0,
                a if a > 36_000 => {
                    return Err(PacketError::Azimuth { block: b, value: a });
                }
                a => a,
            };
            for c in 0..CHANNELS {
                let k = o + 4 + 3 * c;
                block.distance[c] = u16::from_le_bytes([bytes[k], bytes[k + 1]]);
                block.reflectivity[c] = bytes[k + 2];
            }
        }
        Ok(p)
    }

    /// Whether the return-mode byte is one of the three modes; an HDL-32E before firmware
    /// 2.2.20 (2016) leaves it 0, read as strongest.
    pub fn check_mode(&self, model: Model) -> Result<(), PacketError> {
        match self.return_mode {
            STRONGEST_RETURN | LAST_RETURN | DUAL_RETURN => Ok(()),
            0 if model == Model::Hdl32e => Ok(()),
            m => Err(PacketError::ReturnMode(m)),
        }
    }
}

impl DataPacket {
    /// Whether every block's azimuth is in line with the blocks around it: in a
    /// single-return packet, no block whose steps from the block before and to the block
    /// after are both more than a sensor turns in a block's time (`model`'s, at 1.5 × 20 Hz)
    /// while the blocks on either side are within two such steps of each other (one jump is
    /// a splice of revolutions, which a driver or the field of view makes, and is read; two
    /// that cancel are a damaged azimuth); in a dual-return packet, the two blocks of each
    /// firing at one azimuth.
    pub fn check_azimuths(&self, model: Model) -> Result<(), PacketError> {
        let az = |b: usize| i64::from(self.blocks[b].azimuth);
        if self.return_mode == DUAL_RETURN {
            for g in 0..BLOCKS / 2 {
                if az(2 * g) != az(2 * g + 1) {
                    return Err(PacketError::AzimuthOutOfLine {
                        block: 2 * g + 1,
                        value: self.blocks[2 * g + 1].azimuth,
                        expected: self.blocks[2 * g].azimuth,
                    });
                }
            }
            return Ok(());
        }
        let max_step = (1.5 * MAX_ROTATION_HZ * model.block_us() * 1e-6 * 36_000.0).ceil() as i64;
        // Each block's step from the one before, across the 0/36000 wrap.
        let mut steps = [0i64; BLOCKS];
        let mut jumps = false;
        for (b, step) in steps.iter_mut().enumerate().skip(1) {
            let d = az(b) - az(b - 1);
            *step = if d < 0 { d + 36_000 } else { d };
            jumps |= *step > max_step;
        }
        if !jumps {
            return Ok(());
        }
        for b in 1..BLOCKS - 1 {
            let across = (steps[b] + steps[b + 1]) % 36_000;
            if steps[b] > max_step && steps[b + 1] > max_step && across <= 2 * max_step {
                return Err(PacketError::AzimuthOutOfLine {
                    block: b,
                    value: self.blocks[b].azimuth,
                    expected: ((az(b - 1) + across / 2) % 36_000) as u16,
                });
            }
        }
        Ok(())
    }
}

/// One return decoded from a data packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Return {
    /// Position in the sensor frame (x forward, y left, z up; REP-103), metres.
    pub point: [f32; 3],
    /// Firing time, µs past the top of the hour.
    pub time_us: f64,
    /// Laser id (firing order).
    pub laser: u8,
    /// Calibrated reflectivity.
    pub reflectivity: u8,
    /// Azimuth in the sensor frame, radians in [0, 2π), counter-clockwise from +x.
    pub azimuth: f32,
    /// Distance, metres.
    pub distance: f32,
}

/// One channel of a decoder's table: what a return on it needs besides its distance.
#[derive(Debug, Clone, Copy, Default)]
struct Channel {
    laser: u8,
    sin_elevation: f64,
    cos_elevation: f64,
    vertical_offset: f64,
    /// The laser's azimuth offset, radians.
    azimuth_offset: f64,
    /// Time after the block's first firing, µs.
    firing_us: f64,
}

/// Decodes data packets of one model into returns: its laser table made ready per channel.
#[derive(Debug, Clone)]
pub struct Decoder {
    model: Model,
    channels: [Channel; CHANNELS],
}

/// The counter-clockwise angle in [0, 2π) of a clockwise one in (−2π, 4π) (a group's
/// azimuth plus a channel's small delta), without a floating-point remainder.
fn counter_clockwise(cw: f64) -> f64 {
    use std::f64::consts::TAU;
    let mut a = -cw;
    while a < 0.0 {
        a += TAU;
    }
    while a >= TAU {
        a -= TAU;
    }
    a
}

/// sin and cos of a small angle (|x| ≤ 0.1 rad: error below 10⁻¹¹) by their series, in
/// multiplications only (a division costs several).
fn small_sin_cos(x: f64) -> (f64, f64) {
    const S: [f64; 3] = [1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0];
    const C: [f64; 3] = [0.5, 1.0 / 12.0, 1.0 / 30.0];
    let x2 = x * x;
    (
        x * (1.0 - x2 * S[0] * (1.0 - x2 * S[1] * (1.0 - x2 * S[2]))),
        1.0 - x2 * C[0] * (1.0 - x2 * C[1] * (1.0 - x2 * C[2])),
    )
}

impl Decoder {
    /// The decoder of `model`.
    pub fn new(model: Model) -> Decoder {
        let lasers = model.lasers();
        let mut channels = [Channel::default(); CHANNELS];
        for (c, ch) in channels.iter_mut().enumerate() {
            let laser = c % lasers.len();
            let l = lasers[laser];
            let (sin_elevation, cos_elevation) = f64::from(l.elevation_deg).to_radians().sin_cos();
            *ch = Channel {
                laser: laser as u8,
                sin_elevation,
                cos_elevation,
                vertical_offset: f64::from(l.vertical_offset_m),
                azimuth_offset: f64::from(l.azimuth_offset_deg).to_radians(),
                firing_us: model.firing_us(c),
            };
        }
        Decoder { model, channels }
    }

    /// The model decoded.
    pub fn model(&self) -> Model {
        self.model
    }

    /// Appends the returns `choice` selects (a single-return packet gives its one return
    /// whatever the choice), in firing order. Each firing group — a block, or a dual packet's
    /// pair of blocks — fires its channels at the model's times; a channel's azimuth is the
    /// group's advanced by the share of the packet's mean step between groups its firing
    /// time gives (VLP-16 manual §9.5 interpolates with the step to the next group; the
    /// packet's mean, of its plausible steps, is the steadier rate, as velodyne_decoder
    /// takes it), minus the laser's azimuth offset.
    pub fn returns(&self, packet: &DataPacket, choice: ReturnChoice, out: &mut Vec<Return>) {
        let dual = packet.return_mode == DUAL_RETURN;
        let (groups, stride) = if dual { (BLOCKS / 2, 2) } else { (BLOCKS, 1) };
        let azimuth = |g: usize| f64::from(packet.blocks[g * stride].azimuth);
        let group_us = self.model.block_us();
        let unit = self.model.distance_unit_m();
        // Hundredths of a degree from each group to the next, across the 0/36000 wrap, and
        // their mean over the packet: the rotation is steady over a packet, and the mean of
        // its 11 steps gives the rate to about 0.5 % where one step of whole hundredths
        // gives it to 5 % (an HDL-32E block turns 0.19° at 11.7 Hz) — the firing azimuths
        // of the last channels then 0.01° off, 9 mm at 50 m. velodyne_decoder takes the
        // packet's mean rate too. A step no sensor turns in a group's time (above 1.5 ×
        // 20 Hz, or backwards: a packet whose blocks jump, as where a driver or the
        // sensor's field of view splices revolutions) is left out of the mean.
        let max_step = 1.5 * MAX_ROTATION_HZ * group_us * 1e-6 * 36_000.0;
        let (mut sum, mut n) = (0.0, 0usize);
        for g in 0..groups - 1 {
            let d = (azimuth(g + 1) - azimuth(g)).rem_euclid(36_000.0);
            if d <= max_step {
                sum += d;
                n += 1;
            }
        }
        let step = if n > 0 { sum / n as f64 } else { 0.0 };
        for g in 0..groups {
            let az = azimuth(g);
            let blocks: &[usize] = match (dual, choice) {
                (false, _) => &[g],
                (true, ReturnChoice::Last) => &[2 * g],
                (true, ReturnChoice::Strongest) => &[2 * g + 1],
                (true, ReturnChoice::Both) => &[2 * g, 2 * g + 1],
            };
            let time_us = f64::from(packet.timestamp_us) + g as f64 * group_us;
            // Clockwise azimuth of the group, radians; per channel a small angle on top.
            let base = (az / 100.0).to_radians();
            let (sb, cb) = base.sin_cos();
            let per_us = (step / 100.0).to_radians() / group_us;
            for &b in blocks {
                // Both: the strongest block repeats the last where they are one return.
                let repeats = (dual && choice == ReturnChoice::Both && b % 2 == 1).then(|| b - 1);
                let block = &packet.blocks[b];
                for (c, ch) in self.channels.iter().enumerate() {
                    let raw = block.distance[c];
                    if raw == 0 || repeats.is_some_and(|r| packet.blocks[r].distance[c] == raw) {
                        continue;
                    }
                    let delta = per_us * ch.firing_us - ch.azimuth_offset;
                    let (sd, cd) = small_sin_cos(delta);
                    // cos and sin of the clockwise azimuth base + delta.
                    let (s, co) = (sb * cd + cb * sd, cb * cd - sb * sd);
                    let d = f64::from(raw) * unit;
                    let xy = d * ch.cos_elevation;
                    // Velodyne's azimuth is clockwise from the front; REP-103's is
                    // counter-clockwise from +x.
                    out.push(Return {
                        point: [
                            (xy * co) as f32,
                            (-xy * s) as f32,
                            (d * ch.sin_elevation + ch.vertical_offset) as f32,
                        ],
                        time_us: time_us + ch.firing_us,
                        laser: ch.laser,
                        reflectivity: block.reflectivity[c],
                        azimuth: counter_clockwise(base + delta) as f32,
                        distance: d as f32,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::velodyne::model::Model;

    #[test]
    fn the_layout_of_the_manual_and_a_round_trip() {
        let mut p = DataPacket {
            timestamp_us: 3_599_999_999,
            return_mode: STRONGEST_RETURN,
            product: Model::Vlp16.product_id(),
            ..Default::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            block.azimuth = (b as u16) * 40 + 35_000;
            for c in 0..CHANNELS {
                block.distance[c] = (b * 100 + c) as u16 * 7;
                block.reflectivity[c] = (b + c) as u8;
            }
        }
        let bytes = p.encode();
        // Block 1 starts at byte 100 with FF EE, azimuth 35040 = 0x88E0 little-endian.
        assert_eq!(bytes[100..104], [0xFF, 0xEE, 0xE0, 0x88]);
        // Its channel 2: distance (100 + 2)·7 = 714 = 0x02CA, reflectivity 3.
        assert_eq!(bytes[100 + 4 + 6..100 + 4 + 9], [0xCA, 0x02, 3]);
        assert_eq!(bytes[1204..], [0x37, 0x22]);
        assert_eq!(DataPacket::decode(&bytes), Ok(p));
        // Errors name what is wrong and where.
        assert_eq!(
            DataPacket::decode(&bytes[..1000]),
            Err(PacketError::Length(1000))
        );
        let mut bad = bytes;
        bad[500] = 0;
        assert_eq!(
            DataPacket::decode(&bad),
            Err(PacketError::Flag {
                block: 5,
                offset: 500
            })
        );
        // The product byte is kept for the reader to judge; azimuth 36000 reads as 0 (as
        // VeloView and velodyne_decoder read it), above it is an error naming the block.
        let mut other = bytes;
        other[1205] = 0x28;
        assert_eq!(DataPacket::decode(&other).unwrap().product, 0x28);
        other[402..404].copy_from_slice(&36_000u16.to_le_bytes());
        assert_eq!(DataPacket::decode(&other).unwrap().blocks[4].azimuth, 0);
        other[402..404].copy_from_slice(&36_001u16.to_le_bytes());
        assert_eq!(
            DataPacket::decode(&other).unwrap_err().to_string(),
            "block 4: azimuth 36001 is above 36000 (0.01°)"
        );
    }
    #[test]
    fn returns_at_the_manuals_azimuths_times_and_positions() {
        let mut p = DataPacket {
            timestamp_us: 1_000,
            return_mode: STRONGEST_RETURN,
            product: Model::Vlp16.product_id(),
            ..Default::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            // 0.4° per block, wrapping from 359.6° through 0.
            block.azimuth = ((35_960 + 40 * b) % 36_000) as u16;
        }
        // Block 1, second sequence, laser 0 (−15°) at 10 m; block 0, laser 1 (+1°) at 5 m.
        p.blocks[1].distance[16] = 5_000;
        p.blocks[1].reflectivity[16] = 77;
        p.blocks[0].distance[1] = 2_500;
        let mut out = Vec::new();
        Decoder::new(Model::Vlp16).returns(&p, ReturnChoice::Strongest, &mut out);
        assert_eq!(out.len(), 2);
        let (a, b) = (out[0], out[1]);
        // Every step implausible (azimuths alternating): no rate to interpolate with, the
        // block azimuths as they are — finite, never NaN.
        let mut jumpy = p;
        for (k, block) in jumpy.blocks.iter_mut().enumerate() {
            block.azimuth = if k % 2 == 0 { 1_000 } else { 20_000 };
        }
        let mut odd = Vec::new();
        Decoder::new(Model::Vlp16).returns(&jumpy, ReturnChoice::Strongest, &mut odd);
        assert_eq!(odd.len(), 2);
        assert!(odd.iter().all(|r| r.point.iter().all(|v| v.is_finite())));
        assert!((f64::from(odd[1].azimuth).to_degrees() - (360.0 - 200.0)).abs() < 1e-3);
        // Block 0, laser 1: azimuth 359.6° + 0.4°·2.304/110.592 clockwise.
        let cw = 359.6 + 0.4 * 2.304 / 110.592;
        assert!((f64::from(a.azimuth).to_degrees() - (360.0 - cw)).abs() < 1e-4);
        assert!((a.time_us - (1_000.0 + 2.304)).abs() < 1e-9);
        // Laser 1's origin sits 41.91 mm · tan(−1°) above the sensor's.
        let offset = -0.04191 * 1f32.to_radians().tan();
        assert!((a.point[2] - (5.0 * 1f32.to_radians().sin() + offset)).abs() < 1e-5);
        // Block 1, sequence 2: 0.0° + 0.2°, 10 m, −15°: x = 10 cos 15° cos 0.2°, y < 0 (to
        // the right: clockwise).
        assert!((b.time_us - (1_000.0 + 110.592 + 55.296)).abs() < 1e-9);
        let ec = 15f32.to_radians().cos() * 10.0;
        assert!((b.point[0] - ec * 0.2f32.to_radians().cos()).abs() < 1e-4);
        assert!((b.point[1] + ec * 0.2f32.to_radians().sin()).abs() < 1e-4);
        assert_eq!((b.laser, b.reflectivity), (0, 77));
        assert!((b.distance - 10.0).abs() < 1e-6);
    }

    #[test]
    fn a_block_before_a_jump_turns_at_the_packets_plausible_rate() {
        // A VLP-32C packet whose azimuths jump after block 7 (90.95° → 270.17°), as where a
        // bag keeps part of each turn: blocks 7 and 11 turn at the 0.2° step of the others.
        let mut p = DataPacket {
            timestamp_us: 0,
            product: Model::Vlp32c.product_id(),
            ..Default::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            block.azimuth = if b < 8 {
                9_000 + 20 * b
            } else {
                27_017 + 20 * (b - 8)
            } as u16;
            block.distance[31] = 1_000;
        }
        let mut out = Vec::new();
        Decoder::new(Model::Vlp32c).returns(&p, ReturnChoice::Strongest, &mut out);
        assert_eq!(out.len(), 12);
        let lag = 0.2 * Model::Vlp32c.firing_us(31) / 55.296;
        let offset = f64::from(Model::Vlp32c.lasers()[31].azimuth_offset_deg);
        for (b, r) in out.iter().enumerate() {
            let block = f64::from(p.blocks[b].azimuth) / 100.0;
            let cw = (360.0 - f64::from(r.azimuth).to_degrees()).rem_euclid(360.0);
            let expected = (block + lag - offset).rem_euclid(360.0);
            assert!(
                (cw - expected).abs() < 1e-3,
                "block {b}: {cw} vs {expected}"
            );
        }
    }

    #[test]
    fn a_block_out_of_line_with_its_neighbours_is_refused_a_splice_is_not() {
        // A VLP-16 at 10 Hz: 40 units (0.01°) per block, across the 0/36000 wrap; a step
        // of up to 120 units (a block's turn at 1.5 × 20 Hz) is plausible.
        let mut p = DataPacket {
            return_mode: STRONGEST_RETURN,
            ..DataPacket::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            block.azimuth = ((35_800 + 40 * b) % 36_000) as u16;
        }
        assert_eq!(p.check_azimuths(Model::Vlp16), Ok(()));
        // One jump (a splice of revolutions) is read.
        let mut splice = p;
        for b in 6..BLOCKS {
            splice.blocks[b].azimuth = (9_000 + 40 * b) as u16;
        }
        assert_eq!(splice.check_azimuths(Model::Vlp16), Ok(()));
        // A flipped bit in block 5 (0 → 4096): out of line, named with what it should be.
        let mut flipped = p;
        flipped.blocks[5].azimuth ^= 1 << 12;
        assert_eq!(
            flipped.check_azimuths(Model::Vlp16),
            Err(PacketError::AzimuthOutOfLine {
                block: 5,
                value: 4_096,
                expected: 0
            })
        );
        assert!(PacketError::AzimuthOutOfLine {
            block: 5,
            value: 4_096,
            expected: 0
        }
        .to_string()
        .contains("block 5: azimuth 4096 out of line"));
        // Two steps of 80 (a sensor at 20 Hz) are read.
        let mut fast = p;
        fast.blocks[5].azimuth = (p.blocks[4].azimuth + 80) % 36_000;
        fast.blocks[6].azimuth = (fast.blocks[5].azimuth + 80) % 36_000;
        for b in 7..BLOCKS {
            fast.blocks[b].azimuth = (fast.blocks[b - 1].azimuth + 40) % 36_000;
        }
        assert_eq!(fast.check_azimuths(Model::Vlp16), Ok(()));
        // At the limit: a VLP-16 block turns at most 120 units at 1.5 × 20 Hz, so a block
        // 80 units ahead of its place (a step of 120 to it, then back) is read, 81 is not.
        let mut limit = p;
        limit.blocks[5].azimuth = (p.blocks[5].azimuth + 80) % 36_000;
        assert_eq!(limit.check_azimuths(Model::Vlp16), Ok(()));
        limit.blocks[5].azimuth = (p.blocks[5].azimuth + 81) % 36_000;
        assert!(limit.check_azimuths(Model::Vlp16).is_err());
        // And behind its place: 80 units read (a step back, then one of 120), 81 not.
        limit.blocks[5].azimuth = (p.blocks[5].azimuth + 36_000 - 80) % 36_000;
        assert_eq!(limit.check_azimuths(Model::Vlp16), Ok(()));
        limit.blocks[5].azimuth = (p.blocks[5].azimuth + 36_000 - 81) % 36_000;
        assert!(limit.check_azimuths(Model::Vlp16).is_err());
        // Every step a jump, the jumps cancelling (azimuths alternating): out of line.
        let mut alternating = p;
        for (b, block) in alternating.blocks.iter_mut().enumerate() {
            block.azimuth = if b % 2 == 0 { 1_000 } else { 6_000 };
        }
        assert!(alternating.check_azimuths(Model::Vlp16).is_err());
        // A sensor that does not turn (every block at one azimuth): no jump, read.
        let mut still = p;
        for block in still.blocks.iter_mut() {
            block.azimuth = 12_345;
        }
        assert_eq!(still.check_azimuths(Model::Vlp16), Ok(()));
        // A block a degree backwards between two in line: out of line.
        let mut back = p;
        back.blocks[3].azimuth = ((u32::from(p.blocks[2].azimuth) + 35_900) % 36_000) as u16;
        assert!(back.check_azimuths(Model::Vlp16).is_err());
        // Dual return: the two blocks of a firing share an azimuth.
        let mut dual = DataPacket {
            return_mode: DUAL_RETURN,
            ..DataPacket::default()
        };
        for (b, block) in dual.blocks.iter_mut().enumerate() {
            block.azimuth = (1_000 + 80 * (b / 2)) as u16;
        }
        assert_eq!(dual.check_azimuths(Model::Vlp16), Ok(()));
        dual.blocks[7].azimuth += 1;
        assert_eq!(
            dual.check_azimuths(Model::Vlp16),
            Err(PacketError::AzimuthOutOfLine {
                block: 7,
                value: 1_241,
                expected: 1_240
            })
        );
    }

    #[test]
    fn the_small_angle_series_is_sin_and_cos() {
        for x in [-0.1f64, -0.03, -1e-4, 0.0, 0.007, 0.05, 0.1] {
            let (s, c) = small_sin_cos(x);
            assert!(
                (s - x.sin()).abs() < 1e-11 && (c - x.cos()).abs() < 1e-11,
                "{x}"
            );
        }
    }

    #[test]
    fn implausible_steps_take_the_plausible_one_before_or_after() {
        // A VLP-16 at 20 Hz turns 79.6 units (0.01°) per block; 1.5 × that is plausible.
        // Steps: block 0 → 1 jumps (implausible: block 0 takes the first plausible step
        // after it, 100), then 100 per block (plausible), block 6 → 7 jumps 130 (block 6
        // takes 100, the step before it).
        let mut p = DataPacket {
            product: Model::Vlp16.product_id(),
            ..Default::default()
        };
        let mut az = [0u32; 12];
        az[1] = 5_000;
        for b in 2..12 {
            az[b] = az[b - 1] + if b == 7 { 130 } else { 100 };
        }
        for (b, block) in p.blocks.iter_mut().enumerate() {
            block.azimuth = az[b] as u16;
            block.distance[16] = 1_000;
        }
        let mut out = Vec::new();
        Decoder::new(Model::Vlp16).returns(&p, ReturnChoice::Strongest, &mut out);
        assert_eq!(out.len(), 12);
        for (b, r) in out.iter().enumerate() {
            // Channel 16 fires 55.296 µs into its 110.592 µs block: half the block's step on.
            let cw = (360.0 - f64::from(r.azimuth).to_degrees()).rem_euclid(360.0);
            let expected = (f64::from(az[b]) + 50.0) / 100.0;
            assert!(
                (cw - expected).abs() < 1e-4,
                "block {b}: {cw} vs {expected}"
            );
        }
    }

    #[test]
    fn a_single_return_packet_gives_every_return_for_both() {
        let mut p = DataPacket {
            product: Model::Vlp16.product_id(),
            ..Default::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            block.azimuth = (40 * b) as u16;
            // Blocks 2k and 2k + 1 alike: in a dual packet the second would repeat the first.
            block.distance[0] = 1_000 + (b / 2) as u16;
        }
        for choice in [
            ReturnChoice::Strongest,
            ReturnChoice::Last,
            ReturnChoice::Both,
        ] {
            let mut out = Vec::new();
            Decoder::new(Model::Vlp16).returns(&p, choice, &mut out);
            assert_eq!(out.len(), 12, "{choice:?}");
        }
    }

    #[test]
    fn dual_return_packets_pair_their_blocks() {
        let mut p = DataPacket {
            timestamp_us: 2_000,
            return_mode: DUAL_RETURN,
            product: Model::Vlp16.product_id(),
            ..Default::default()
        };
        for (b, block) in p.blocks.iter_mut().enumerate() {
            // Six azimuths, 0.4° apart, each twice.
            block.azimuth = (1_000 + 40 * (b / 2)) as u16;
        }
        // Pair 1 (blocks 2, 3), second sequence, laser 0: last 20 m, strongest 8 m; laser 1
        // of the first sequence: one return in both blocks.
        p.blocks[2].distance[16] = 10_000;
        p.blocks[3].distance[16] = 4_000;
        p.blocks[2].distance[1] = 1_500;
        p.blocks[3].distance[1] = 1_500;
        let decode = |choice| {
            let mut out = Vec::new();
            Decoder::new(Model::Vlp16).returns(&p, choice, &mut out);
            out
        };
        let (last, strongest, both) = (
            decode(ReturnChoice::Last),
            decode(ReturnChoice::Strongest),
            decode(ReturnChoice::Both),
        );
        assert_eq!(last.len(), 2);
        assert_eq!(strongest.len(), 2);
        assert_eq!(both.len(), 3, "the repeated return once");
        let far = last.iter().find(|r| r.laser == 0).unwrap();
        let near = strongest.iter().find(|r| r.laser == 0).unwrap();
        assert!((far.distance - 20.0).abs() < 1e-6 && (near.distance - 8.0).abs() < 1e-6);
        // Pair 1 fires 2 × 55.296 µs after the packet; its second sequence 55.296 µs later,
        // at the azimuth halfway to pair 2's (10.4° + 0.2°).
        for r in [far, near] {
            assert!((r.time_us - (2_000.0 + 110.592 + 55.296)).abs() < 1e-9);
            assert!((f64::from(r.azimuth).to_degrees() - (360.0 - 10.6)).abs() < 1e-4);
        }
        // A single-return packet ignores the choice; an unknown mode is an error.
        p.return_mode = LAST_RETURN;
        let mut out = Vec::new();
        Decoder::new(Model::Vlp16).returns(&p, ReturnChoice::Strongest, &mut out);
        assert_eq!(out.len(), 4);
        let mut bytes = p.encode();
        bytes[1204] = 0x3A;
        let odd = DataPacket::decode(&bytes).unwrap();
        assert_eq!(
            odd.check_mode(Model::Vlp16),
            Err(PacketError::ReturnMode(0x3A))
        );
        // An early HDL-32E leaves the byte 0: strongest.
        bytes[1204] = 0;
        let early = DataPacket::decode(&bytes).unwrap();
        assert!(early.check_mode(Model::Hdl32e).is_ok() && early.check_mode(Model::Vlp16).is_err());
    }
}
