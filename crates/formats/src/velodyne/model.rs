//! The Velodyne sensors dsgrid reads and simulates, one table per model: each laser's
//! elevation, azimuth offset and vertical offset of its origin, the firing timing of a
//! data block, the distance unit and the product id a packet carries.
//!
//! All three send the same 1,206-byte data packet of 12 blocks × 32 channels; they differ
//! in what a block holds and when its channels fire:
//!
//! | model | lasers | a block holds | channel c fires after the block's start | block period | unit | product |
//! |---|---|---|---|---|---|---|
//! | VLP-16 | 16 | two firing sequences of the 16 lasers | 55.296 µs · ⌊c/16⌋ + 2.304 µs · (c mod 16) | 110.592 µs | 2 mm | 0x22 |
//! | HDL-32E | 32 | one firing of the 32 lasers | 1.152 µs · c | 46.080 µs | 2 mm | 0x21 |
//! | VLP-32C | 32 | one firing, lasers in pairs | 2.304 µs · ⌊c/2⌋ | 55.296 µs | 4 mm | 0x28 |
//!
//! (VLP-16 user manual 63-9243 §9; HDL-32E user manual 63-9113 and application note 63-9277;
//! VLP-32C user manual 63-9325.) A dual-return packet pairs its blocks, so it covers half the
//! firings of a single-return one and is sent twice as often.
//!
//! A laser's origin sits on the sensor's axis at its vertical offset: a return at distance
//! d, elevation ω and clockwise azimuth α (the block's, advanced by the rotation up to the
//! channel's firing, minus the laser's azimuth offset) is at
//! (d cos ω cos α, −d cos ω sin α, d sin ω + vertical offset) in the sensor frame (x forward,
//! y left, z up). The HDL-32E's offsets are its manual's; the VLP-16's and VLP-32C's follow
//! from the distance f of the beams' common focal point behind the lens, offset = f·tan(−ω)
//! (f = 41.91 mm and 42.4 mm; for the VLP-16 this is the manual's +11.2 mm at −15° …
//! −11.2 mm at +15°), as velodyne_decoder computes them.

/// A Velodyne model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Model {
    /// VLP-16 (Puck): 16 lasers, −15° … +15° in 2° steps.
    #[default]
    Vlp16,
    /// HDL-32E: 32 lasers, −30.67° … +10.67° in 1.33° steps.
    Hdl32e,
    /// VLP-32C (Ultra Puck): 32 lasers, −25° … +15°, denser near the horizon.
    Vlp32c,
}

/// One laser of a model, by laser id (its channel within a firing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Laser {
    /// Elevation, degrees (positive up).
    pub elevation_deg: f32,
    /// Azimuth offset, degrees: subtracted from the firing's clockwise azimuth.
    pub azimuth_offset_deg: f32,
    /// Height of the laser's origin above the sensor's origin, metres.
    pub vertical_offset_m: f32,
}

/// Laser ids in firing order with their elevations and the focal distance f: vertical
/// offsets f·tan(−ω).
const fn focal(elevation_deg: f32, azimuth_offset_deg: f32, f_m: f64) -> Laser {
    // tan by its series is not const; the offsets are exact to 0.01 mm with tan(x) ≈
    // x + x³/3 + 2x⁵/15 + 17x⁷/315 + 62x⁹/2835 for |x| ≤ 25° (error < 2·10⁻⁵ relative).
    let x = -(elevation_deg as f64) * std::f64::consts::PI / 180.0;
    let x2 = x * x;
    let tan = x
        * (1.0
            + x2 / 3.0
            + 2.0 * x2 * x2 / 15.0
            + 17.0 * x2 * x2 * x2 / 315.0
            + 62.0 * x2 * x2 * x2 * x2 / 2835.0);
    Laser {
        elevation_deg,
        azimuth_offset_deg,
        vertical_offset_m: (f_m * tan) as f32,
    }
}

/// Laser `e` of a model with its documented vertical offset in millimetres.
const fn documented(elevation_deg: f32, offset_mm: f32) -> Laser {
    Laser {
        elevation_deg,
        azimuth_offset_deg: 0.0,
        vertical_offset_m: offset_mm / 1000.0,
    }
}

/// The VLP-16's focal distance, metres.
const VLP16_FOCAL_M: f64 = 41.91e-3;
/// The VLP-32C's focal distance, metres.
const VLP32C_FOCAL_M: f64 = 42.4e-3;

/// The VLP-16's lasers (manual Table 9-1).
pub const VLP16_LASERS: [Laser; 16] = {
    let mut out = [documented(0.0, 0.0); 16];
    let mut k = 0;
    while k < 16 {
        out[k] = focal(vlp16::ELEVATIONS_DEG[k], 0.0, VLP16_FOCAL_M);
        k += 1;
    }
    out
};

/// The HDL-32E's lasers (manual's laser table and vertical offsets, mm).
pub const HDL32E_LASERS: [Laser; 32] = [
    documented(-30.67, 17.17),
    documented(-9.33, 4.76),
    documented(-29.33, 16.27),
    documented(-8.00, 4.07),
    documented(-28.00, 15.40),
    documented(-6.67, 3.38),
    documented(-26.67, 14.54),
    documented(-5.33, 2.70),
    documented(-25.33, 13.71),
    documented(-4.00, 2.02),
    documented(-24.00, 12.89),
    documented(-2.67, 1.35),
    documented(-22.67, 12.09),
    documented(-1.33, 0.67),
    documented(-21.33, 11.31),
    documented(0.00, 0.00),
    documented(-20.00, 10.54),
    documented(1.33, -0.67),
    documented(-18.67, 9.78),
    documented(2.67, -1.35),
    documented(-17.33, 9.04),
    documented(4.00, -2.02),
    documented(-16.00, 8.30),
    documented(5.33, -2.70),
    documented(-14.67, 7.58),
    documented(6.67, -3.38),
    documented(-13.33, 6.86),
    documented(8.00, -4.07),
    documented(-12.00, 6.15),
    documented(9.33, -4.76),
    documented(-10.67, 5.45),
    documented(10.67, -5.45),
];

/// The VLP-32C's lasers (manual's laser table: elevation, azimuth offset).
pub const VLP32C_LASERS: [Laser; 32] = {
    const TABLE: [(f32, f32); 32] = [
        (-25.0, -1.4),
        (-1.0, 4.2),
        (-1.667, -1.4),
        (-15.639, 1.4),
        (-11.31, -1.4),
        (0.0, 1.4),
        (-0.667, -4.2),
        (-8.843, 1.4),
        (-7.254, -1.4),
        (0.333, 4.2),
        (-0.333, -1.4),
        (-6.148, 1.4),
        (-5.333, -4.2),
        (1.333, 1.4),
        (0.667, -4.2),
        (-4.0, 1.4),
        (-4.667, -1.4),
        (1.667, 4.2),
        (1.0, -1.4),
        (-3.667, 4.2),
        (-3.333, -4.2),
        (3.333, 1.4),
        (2.333, -1.4),
        (-2.667, 1.4),
        (-3.0, -1.4),
        (7.0, 1.4),
        (4.667, -1.4),
        (-2.333, 4.2),
        (-2.0, -4.2),
        (15.0, 1.4),
        (10.333, -1.4),
        (-1.333, 1.4),
    ];
    let mut out = [documented(0.0, 0.0); 32];
    let mut k = 0;
    while k < 32 {
        out[k] = focal(TABLE[k].0, TABLE[k].1, VLP32C_FOCAL_M);
        k += 1;
    }
    out
};

/// The VLP-16's constants the simulator's firing is built from.
pub mod vlp16 {
    /// Number of lasers.
    pub const LASERS: usize = 16;
    /// Elevation of each laser id in firing order, degrees (VLP-16 manual, Table 9-1).
    pub const ELEVATIONS_DEG: [f32; LASERS] = [
        -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0,
        15.0,
    ];
    /// Time between two lasers of one firing sequence, seconds.
    pub const LASER_INTERVAL_S: f64 = 2.304e-6;
    /// Period of one 16-laser firing sequence (two per data block), seconds.
    pub const FIRING_CYCLE_S: f64 = 55.296e-6;
}

impl Model {
    /// Every model, in the order the detection tries them.
    pub const ALL: [Model; 3] = [Model::Vlp16, Model::Hdl32e, Model::Vlp32c];

    /// The manual's name ("VLP-16", "HDL-32E", "VLP-32C").
    pub fn name(self) -> &'static str {
        match self {
            Model::Vlp16 => "VLP-16",
            Model::Hdl32e => "HDL-32E",
            Model::Vlp32c => "VLP-32C",
        }
    }

    /// The model a name denotes (case and hyphens ignored: "vlp16", "HDL-32E").
    pub fn parse(name: &str) -> Option<Model> {
        let key: String = name
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .map(|c| c.to_ascii_lowercase())
            .collect();
        Model::ALL
            .into_iter()
            .find(|m| m.name().replace('-', "").to_ascii_lowercase() == key)
    }

    /// The product-id byte its packets carry.
    pub fn product_id(self) -> u8 {
        match self {
            Model::Vlp16 => 0x22,
            Model::Hdl32e => 0x21,
            Model::Vlp32c => 0x28,
        }
    }

    /// The model whose product id this is.
    pub fn from_product_id(id: u8) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.product_id() == id)
    }

    /// Its lasers by laser id.
    pub fn lasers(self) -> &'static [Laser] {
        match self {
            Model::Vlp16 => &VLP16_LASERS,
            Model::Hdl32e => &HDL32E_LASERS,
            Model::Vlp32c => &VLP32C_LASERS,
        }
    }

    /// Firing sequences per data block: 2 for the VLP-16 (channels 16–31 fire the lasers
    /// again), 1 for the 32-laser models.
    pub fn sequences_per_block(self) -> usize {
        32 / self.lasers().len()
    }

    /// Time from a block's first firing to channel `c`'s, µs.
    pub fn firing_us(self, c: usize) -> f64 {
        match self {
            Model::Vlp16 => {
                1e6 * (vlp16::FIRING_CYCLE_S * (c / 16) as f64
                    + vlp16::LASER_INTERVAL_S * (c % 16) as f64)
            }
            Model::Hdl32e => 1.152 * c as f64,
            Model::Vlp32c => 2.304 * (c / 2) as f64,
        }
    }

    /// Time between two blocks' first firings (single return), µs.
    pub fn block_us(self) -> f64 {
        match self {
            Model::Vlp16 => 2e6 * vlp16::FIRING_CYCLE_S,
            Model::Hdl32e => 46.08,
            Model::Vlp32c => 55.296,
        }
    }

    /// Time between two data packets, µs: 12 blocks, or 6 pairs of a dual-return packet.
    pub fn packet_us(self, dual: bool) -> f64 {
        self.block_us() * if dual { 6.0 } else { 12.0 }
    }

    /// Distance unit of a channel, metres.
    pub fn distance_unit_m(self) -> f64 {
        match self {
            Model::Vlp32c => 0.004,
            _ => 0.002,
        }
    }

    /// Ring of each laser id: its rank by elevation, 0 the lowest.
    pub fn ring(self, laser: usize) -> u16 {
        let lasers = self.lasers();
        let e = lasers[laser].elevation_deg;
        lasers
            .iter()
            .enumerate()
            .filter(|(k, l)| l.elevation_deg < e || (l.elevation_deg == e && *k < laser))
            .count() as u16
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_of_the_manuals() {
        // VLP-16: the manual's vertical offsets, +11.2 mm at −15° to −11.2 mm at +15°.
        let v = Model::Vlp16.lasers();
        assert!(
            (v[0].vertical_offset_m - 0.0112).abs() < 0.0001,
            "{:?}",
            v[0]
        );
        assert!((v[15].vertical_offset_m + 0.0112).abs() < 0.0001);
        assert!((v[1].vertical_offset_m + 0.04191 * 1f32.to_radians().tan()).abs() < 1e-6);
        // The const tangent agrees with the library's over the VLP-32C's range.
        for l in Model::Vlp32c.lasers() {
            let exact = 0.0424 * (-l.elevation_deg).to_radians().tan();
            assert!((l.vertical_offset_m - exact).abs() < 2e-7, "{l:?}");
        }
        // Rings: the VLP-16's are (elevation + 15) / 2; every model's are a permutation.
        for (k, e) in vlp16::ELEVATIONS_DEG.iter().enumerate() {
            assert_eq!(Model::Vlp16.ring(k), ((e + 15.0) / 2.0) as u16);
        }
        for m in Model::ALL {
            let mut rings: Vec<u16> = (0..m.lasers().len()).map(|k| m.ring(k)).collect();
            rings.sort_unstable();
            assert_eq!(
                rings,
                (0..m.lasers().len() as u16).collect::<Vec<_>>(),
                "{m}"
            );
        }
        assert_eq!(Model::Hdl32e.ring(0), 0);
        assert_eq!(Model::Hdl32e.ring(31), 31);
        assert_eq!(Model::Vlp32c.ring(0), 0);
        assert_eq!(Model::Vlp32c.ring(29), 31);
        // Timing: the last channel of a block, and packet periods (VLP-16 1327.1 µs).
        assert!((Model::Vlp16.firing_us(31) - (55.296 + 15.0 * 2.304)).abs() < 1e-9);
        assert!((Model::Hdl32e.firing_us(31) - 35.712).abs() < 1e-9);
        assert!((Model::Vlp32c.firing_us(31) - 34.56).abs() < 1e-9);
        assert!((Model::Vlp16.packet_us(false) - 1327.104).abs() < 1e-9);
        assert!((Model::Hdl32e.packet_us(false) - 552.96).abs() < 1e-9);
        assert_eq!(Model::Vlp16.sequences_per_block(), 2);
        assert_eq!(Model::Vlp32c.sequences_per_block(), 1);
        // Names and ids.
        assert_eq!(Model::parse("hdl32e"), Some(Model::Hdl32e));
        assert_eq!(Model::parse("VLP-32C"), Some(Model::Vlp32c));
        assert_eq!(Model::parse("VLP-64"), None);
        assert_eq!(Model::from_product_id(0x28), Some(Model::Vlp32c));
        assert_eq!(Model::from_product_id(0x24), None);
        assert_eq!(Model::Vlp32c.distance_unit_m(), 0.004);
    }
}
