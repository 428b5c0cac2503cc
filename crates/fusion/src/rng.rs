//! Seeded random streams: every random draw of the fusion crate comes from a generator
//! seeded by [`stream`] ([`dsgrid_io::seed`]), a SplitMix64 hash of (seed, purpose, cycle, cell or block), so
//! results never depend on the thread count or on the order work is scheduled in.

pub use dsgrid_io::seed::stream;

/// Standard normal samples by the ziggurat method of Marsaglia & Tsang (2000), 128 layers,
/// in `f32`. One 32-bit word makes a sample: the layer index from bits 0–6, a signed 24-bit
/// abscissa from bits 8–31 (separate bits: Doornik 2005 shows that sharing them correlates
/// the two; 24 bits are what an `f32` holds), so one 64-bit draw makes two samples
/// ([`Ziggurat::sample_pair`]). The motion model draws two per particle and cycle —
/// millions per cycle — so this is several times cheaper than the `f64` ziggurat behind
/// `rand_distr::StandardNormal`.
pub struct Ziggurat {
    k: [u32; 128],
    w: [f32; 128],
    f: [f32; 128],
}

const R: f64 = 3.442_619_855_899;

impl Ziggurat {
    fn build() -> Ziggurat {
        // Abscissae are signed 24-bit integers: |hz| < 2²³.
        let m1 = 8_388_608.0f64;
        let v = 9.912_563_035_262_17e-3;
        let mut dn = R;
        let mut tn = dn;
        let q = v / (-0.5 * dn * dn).exp();
        let mut k = [0u32; 128];
        let mut w = [0f32; 128];
        let mut f = [0f32; 128];
        k[0] = ((dn / q) * m1) as u32;
        k[1] = 0;
        w[0] = (q / m1) as f32;
        w[127] = (dn / m1) as f32;
        f[0] = 1.0;
        f[127] = (-0.5 * dn * dn).exp() as f32;
        for i in (1..=126).rev() {
            dn = (-2.0 * (v / dn + (-0.5 * dn * dn).exp()).ln()).sqrt();
            k[i + 1] = ((dn / tn) * m1) as u32;
            tn = dn;
            f[i] = (-0.5 * dn * dn).exp() as f32;
            w[i] = (dn / m1) as f32;
        }
        Ziggurat { k, w, f }
    }

    /// The shared tables.
    pub fn get() -> &'static Ziggurat {
        static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
        TABLES.get_or_init(Ziggurat::build)
    }

    /// One N(0, 1) sample (from the low half of one 64-bit draw, more on rejection).
    #[inline(always)]
    pub fn sample<G: rand::RngCore + ?Sized>(&self, rng: &mut G) -> f32 {
        let h = rng.next_u64() as u32;
        self.fast(h).unwrap_or_else(|| self.slow(h, rng))
    }

    /// Two independent N(0, 1) samples from one 64-bit draw (more on rejection).
    #[inline(always)]
    pub fn sample_pair<G: rand::RngCore + ?Sized>(&self, rng: &mut G) -> (f32, f32) {
        let bits = rng.next_u64();
        let (h1, h2) = (bits as u32, (bits >> 32) as u32);
        let a = self.fast(h1).unwrap_or_else(|| self.slow(h1, rng));
        let b = self.fast(h2).unwrap_or_else(|| self.slow(h2, rng));
        (a, b)
    }

    /// Layer index and abscissa of a word.
    #[inline(always)]
    fn split(h: u32) -> (usize, i32) {
        ((h & 127) as usize, (h as i32) >> 8)
    }

    /// The sample of word `h` if it falls inside its layer's rectangle (≈ 99 %).
    #[inline(always)]
    fn fast(&self, h: u32) -> Option<f32> {
        let (iz, hz) = Self::split(h);
        (hz.unsigned_abs() < self.k[iz]).then(|| hz as f32 * self.w[iz])
    }

    /// The rest of the method for a word `h` that missed the rectangle: the base strip's
    /// tail, or the wedge test, drawing new words until one is accepted.
    #[cold]
    fn slow<G: rand::RngCore + ?Sized>(&self, mut h: u32, rng: &mut G) -> f32 {
        loop {
            let (iz, hz) = Self::split(h);
            if hz.unsigned_abs() < self.k[iz] {
                return hz as f32 * self.w[iz];
            }
            let x = hz as f32 * self.w[iz];
            if iz == 0 {
                // The base strip's tail beyond R.
                loop {
                    let u1 = unit(rng.next_u64());
                    let u2 = unit(rng.next_u64());
                    let xt = -u1.ln() / R;
                    let y = -u2.ln();
                    if y + y >= xt * xt {
                        let t = (R + xt) as f32;
                        return if hz > 0 { t } else { -t };
                    }
                }
            }
            let u = unit(rng.next_u64()) as f32;
            if self.f[iz] + u * (self.f[iz - 1] - self.f[iz]) < (-0.5 * x * x).exp() {
                return x;
            }
            h = rng.next_u64() as u32;
        }
    }
}

/// A uniform in (0, 1] from 53 bits.
fn unit(bits: u64) -> f64 {
    ((bits >> 11) as f64 + 1.0) / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn ziggurat_samples_are_standard_normal() {
        let z = Ziggurat::get();
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        let n = 2_000_000;
        // Half the samples one by one, half in pairs; the pairs' halves uncorrelated.
        let mut samples = Vec::with_capacity(n);
        let mut cross = 0.0f64;
        while samples.len() < n / 2 {
            samples.push(z.sample(&mut rng));
        }
        while samples.len() < n {
            let (a, b) = z.sample_pair(&mut rng);
            cross += f64::from(a) * f64::from(b);
            samples.push(a);
            samples.push(b);
        }
        let pairs = (n / 4) as f64;
        assert!(
            (cross / pairs).abs() < 4.0 / pairs.sqrt(),
            "pair correlation {}",
            cross / pairs
        );
        let mut samples = samples.into_iter();
        let (mut s1, mut s2, mut s4) = (0.0f64, 0.0f64, 0.0f64);
        let mut tail = 0usize;
        let mut bins = [0usize; 8];
        for _ in 0..n {
            let x = f64::from(samples.next().unwrap());
            s1 += x;
            s2 += x * x;
            s4 += x.powi(4);
            if x.abs() > 3.0 {
                tail += 1;
            }
            if (0.0..4.0).contains(&x) {
                bins[(x * 2.0) as usize] += 1;
            }
        }
        let nf = n as f64;
        let (m, v, k) = (s1 / nf, s2 / nf, s4 / nf);
        assert!(m.abs() < 0.003, "mean {m}");
        assert!((v - 1.0).abs() < 0.005, "variance {v}");
        assert!((k - 3.0).abs() < 0.03, "fourth moment {k}");
        // P(|x| > 3) = 0.0027.
        assert!((tail as f64 / nf - 0.0027).abs() < 0.0003, "tail {tail}");
        // Half-unit bins on [0, 4) against Φ differences (via erf).
        let phi = |x: f64| 0.5 * (1.0 + crate::math::erf(x / 2f64.sqrt()));
        for (i, &c) in bins.iter().enumerate() {
            let p = phi((i as f64 + 1.0) / 2.0) - phi(i as f64 / 2.0);
            let got = c as f64 / nf;
            assert!(
                (got - p).abs() < 4.0 * (p / nf).sqrt() + 1e-4,
                "bin {i}: {got} vs {p}"
            );
        }
    }
}
