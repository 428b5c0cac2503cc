//! Seeds of independent random streams. Every random draw of dsgrid comes from a generator
//! seeded by [`stream`]: a SplitMix64 hash of the run's seed and the parts that identify the
//! draw (its purpose, frame or cycle, column, cell or block). A draw's value then depends only
//! on what it is for, never on the thread count or the order work is scheduled in. The
//! simulator and the fusion library share this one definition.

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a well-mixed 64-bit hash.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of the stream identified by `parts` under `seed`.
pub fn stream(seed: u64, parts: &[u64]) -> u64 {
    parts.iter().fold(mix(seed), |h, &p| mix(h ^ p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values_and_distinct_streams() {
        // SplitMix64 seeded with 0: the first output is mix(0) (reference value of the
        // published generator, whose state advances by the golden gamma before mixing).
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(stream(7, &[]), mix(7));
        assert_eq!(stream(7, &[1, 2]), mix(mix(mix(7) ^ 1) ^ 2));
        // The parts are ordered: (1, 2) and (2, 1) are different streams.
        assert_ne!(stream(7, &[1, 2]), stream(7, &[2, 1]));
        assert_ne!(stream(7, &[1]), stream(8, &[1]));
    }
}
