//! Seeded random streams: every random draw of the fusion crate comes from a generator
//! seeded by [`stream`] ([`dsgrid_io::seed`]), a SplitMix64 hash of (seed, purpose, cycle, cell or block), so
//! results never depend on the thread count or on the order work is scheduled in.

pub use dsgrid_io::seed::stream;

/// Standard normal samples by the ziggurat method of Marsaglia & Tsang (2000), 256 layers,
/// in `f32`. One 32-bit word makes a sample: the layer index from bits 0–7, a signed 24-bit
/// abscissa from bits 8–31 (separate bits: Doornik 2005 shows that sharing them correlates
/// the two; 24 bits are what an `f32` holds), so one 64-bit draw makes two samples
/// ([`Ziggurat::sample_pair`], [`Ziggurat::fill`]). With 256 layers 98.5 % of words are
/// accepted by the rectangle test alone (97.2 % with 128), and the rest — a wedge test
/// with an exponential, or the tail — costs tens of times more. The motion models draw
/// millions of samples per cycle, so this is several times cheaper than the `f64` ziggurat
/// behind `rand_distr::StandardNormal`.
pub struct Ziggurat {
    k: [u32; LAYERS],
    w: [f32; LAYERS],
    f: [f32; LAYERS],
}

/// Layers of the ziggurat (the base strip with the tail, then rectangles).
const LAYERS: usize = 256;
/// Where the tail begins (Marsaglia & Tsang's r for 256 layers).
const R: f64 = 3.654_152_885_361_009;
/// The area of each layer under exp(−x²/2): r·f(r) plus the tail beyond r.
const V: f64 = 4.928_673_233_974_658e-3;

/// Samples per run of [`Ziggurat::fill`]'s two passes (twice the bits of the `u64` that
/// notes which pairs were rejected).
pub const FILL_RUN: usize = 128;

impl Ziggurat {
    fn build() -> Ziggurat {
        // Abscissae are signed 24-bit integers: |hz| < 2²³.
        let m1 = 8_388_608.0f64;
        let (v, top) = (V, LAYERS - 1);
        let mut dn = R;
        let mut tn = dn;
        let q = v / (-0.5 * dn * dn).exp();
        let mut k = [0u32; LAYERS];
        let mut w = [0f32; LAYERS];
        let mut f = [0f32; LAYERS];
        k[0] = ((dn / q) * m1) as u32;
        k[1] = 0;
        w[0] = (q / m1) as f32;
        w[top] = (dn / m1) as f32;
        f[0] = 1.0;
        f[top] = (-0.5 * dn * dn).exp() as f32;
        for i in (1..top).rev() {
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

    /// Fills `out` with independent N(0, 1) samples, two from each 64-bit draw (the low
    /// half first) as [`Ziggurat::sample_pair`] makes them, in two passes over each run of
    /// [`FILL_RUN`] samples: first every word's rectangle test and value with no branch,
    /// noting the pairs with a rejected word; then the rest of the method for each
    /// rejected word, in order, drawing its further words after the run's. The first pass
    /// keeps a copy of the generator in registers (a branch to the rejection path in
    /// every sample's loop makes it live in memory, one store and load per draw). Each
    /// sample still comes from its own words, so the samples are independent and exactly
    /// the ziggurat's; the order the words are used in differs from `sample_pair`'s.
    pub fn fill<G: rand::RngCore + Clone>(&self, rng: &mut G, out: &mut [f32]) {
        for run in out.chunks_mut(FILL_RUN) {
            let mut words = [0u64; FILL_RUN / 2];
            // Bit j set: pair j holds a rejected word.
            let mut rejected = 0u64;
            let mut g = rng.clone();
            let len = run.len();
            let pairs = run.chunks_exact_mut(2).zip(words.iter_mut()).zip(0..);
            for ((pair, word), j) in pairs {
                let bits = g.next_u64();
                *word = bits;
                let (h1, h2) = (bits as u32, (bits >> 32) as u32);
                pair[0] = self.value(h1);
                pair[1] = self.value(h2);
                let ok = self.accepts(h1) & self.accepts(h2);
                rejected |= u64::from(!ok) << j;
            }
            if len % 2 == 1 {
                // The last sample of an odd run: the low half of one more draw.
                let bits = g.next_u64() as u32;
                words[len / 2] = u64::from(bits);
                run[len - 1] = self.value(bits);
                rejected |= u64::from(!self.accepts(bits)) << (len / 2);
            }
            *rng = g;
            while rejected != 0 {
                let j = rejected.trailing_zeros() as usize;
                rejected &= rejected - 1;
                let bits = words[j];
                let halves = [bits as u32, (bits >> 32) as u32];
                for (v, h) in run[2 * j..].iter_mut().zip(halves) {
                    if !self.accepts(h) {
                        *v = self.slow(h, rng);
                    }
                }
            }
        }
    }

    /// Whether word `h` falls inside its layer's rectangle.
    #[inline(always)]
    fn accepts(&self, h: u32) -> bool {
        let (iz, hz) = Self::split(h);
        hz.unsigned_abs() < self.k[iz]
    }

    /// A word's abscissa times its layer's width: its sample where the rectangle test
    /// accepts it.
    #[inline(always)]
    fn value(&self, h: u32) -> f32 {
        let (iz, hz) = Self::split(h);
        hz as f32 * self.w[iz]
    }

    /// Layer index and abscissa of a word.
    #[inline(always)]
    fn split(h: u32) -> (usize, i32) {
        ((h & 255) as usize, (h as i32) >> 8)
    }

    /// The sample of word `h` if it falls inside its layer's rectangle (98.5 %).
    #[inline(always)]
    fn fast(&self, h: u32) -> Option<f32> {
        self.accepts(h).then(|| self.value(h))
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
    use rand::{RngCore, SeedableRng};

    #[test]
    fn ziggurat_samples_are_standard_normal() {
        let z = Ziggurat::get();
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        let n = 2_000_000;
        // A third of the samples one by one, a third in pairs, a third by `fill` in runs
        // of several lengths; neighbours uncorrelated.
        let mut samples = Vec::with_capacity(n);
        while samples.len() < n / 3 {
            samples.push(z.sample(&mut rng));
        }
        while samples.len() < 2 * n / 3 {
            let (a, b) = z.sample_pair(&mut rng);
            samples.push(a);
            samples.push(b);
        }
        for len in [1, 2, 3, 127, 128, 129, 200, 255, 256, 1000]
            .into_iter()
            .cycle()
        {
            let at = samples.len();
            if at + len > n {
                break;
            }
            samples.resize(at + len, f32::NAN);
            z.fill(&mut rng, &mut samples[at..]);
        }
        while samples.len() < n {
            samples.push(z.sample(&mut rng));
        }
        assert!(samples.iter().all(|x| x.is_finite()));
        for part in [&samples[n / 3..2 * n / 3], &samples[2 * n / 3..]] {
            let cross: f64 = part
                .windows(2)
                .map(|w| f64::from(w[0]) * f64::from(w[1]))
                .sum();
            let m = (part.len() - 1) as f64;
            assert!(
                (cross / m).abs() < 4.0 / m.sqrt(),
                "neighbour correlation {}",
                cross / m
            );
        }
        let mut samples = samples.into_iter();
        let (mut s1, mut s2, mut s4) = (0.0f64, 0.0f64, 0.0f64);
        let (mut tail, mut beyond_r) = (0usize, 0usize);
        let mut bins = [0usize; 8];
        for _ in 0..n {
            let x = f64::from(samples.next().unwrap());
            s1 += x;
            s2 += x * x;
            s4 += x.powi(4);
            if x.abs() > 3.0 {
                tail += 1;
            }
            if x.abs() > 3.7 {
                beyond_r += 1;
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
        // P(|x| > 3.7) = 2.156·10⁻⁴: the tail beyond R = 3.654 (a sixth of its sd).
        let expected = 2.156e-4 * nf;
        assert!(
            (beyond_r as f64 - expected).abs() < 5.0 * expected.sqrt(),
            "beyond 3.7: {beyond_r} vs {expected}"
        );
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

    /// A run of one or two samples is drawn in the same order as `sample` and
    /// `sample_pair` draw, so `fill` gives the same values bit for bit, rejected words
    /// included (1.5 % of them: over 20,000 seeds ≈ 600).
    #[test]
    fn fill_continues_a_rejected_word_as_the_ziggurat_does() {
        let z = Ziggurat::get();
        let mut rejected = 0;
        for seed in 0..20_000 {
            let mut a = rand::rngs::SmallRng::seed_from_u64(seed);
            let mut b = a.clone();
            let mut one = [0f32; 1];
            z.fill(&mut a, &mut one);
            assert_eq!(one[0].to_bits(), z.sample(&mut b).to_bits(), "seed {seed}");
            let mut probe = a.clone();
            let bits = probe.next_u64();
            rejected +=
                usize::from(!z.accepts(bits as u32)) + usize::from(!z.accepts((bits >> 32) as u32));
            let mut two = [0f32; 2];
            z.fill(&mut a, &mut two);
            let (x, y) = z.sample_pair(&mut b);
            assert_eq!(
                [two[0].to_bits(), two[1].to_bits()],
                [x.to_bits(), y.to_bits()]
            );
            assert_eq!(
                a.next_u64(),
                b.next_u64(),
                "seed {seed}: the same words used"
            );
        }
        assert!((450..750).contains(&rejected), "{rejected} rejected words");
    }

    /// `fill` over runs of several lengths (odd ones, one longer than a run) against the
    /// method written out: the run's words first, two samples each (the last odd sample
    /// from the low half of one more), then each rejected word's continuation in order.
    #[test]
    fn fill_is_the_ziggurat_over_a_run_and_its_rejected_words() {
        let z = Ziggurat::get();
        let reference = |rng: &mut rand::rngs::SmallRng, n: usize| {
            let mut out = Vec::new();
            for run in (0..n).step_by(FILL_RUN).map(|at| FILL_RUN.min(n - at)) {
                let halves: Vec<u32> = (0..run.div_ceil(2))
                    .map(|_| rng.next_u64())
                    .flat_map(|b| [b as u32, (b >> 32) as u32])
                    .take(run)
                    .collect();
                let fast: Vec<Option<f32>> = halves.iter().map(|&h| z.fast(h)).collect();
                for (h, v) in halves.into_iter().zip(fast) {
                    out.push(v.unwrap_or_else(|| z.slow(h, rng)));
                }
            }
            out
        };
        let mut rejected_beyond_the_first_pair = 0;
        for seed in 0..300 {
            for n in [3, 5, 64, 127, 128, 129, 301] {
                let mut a = rand::rngs::SmallRng::seed_from_u64(seed);
                let mut b = a.clone();
                let mut got = vec![f32::NAN; n];
                z.fill(&mut a, &mut got);
                let mut probe = b.clone();
                rejected_beyond_the_first_pair += (0..n.div_ceil(2))
                    .map(|_| probe.next_u64())
                    .flat_map(|w| [w as u32, (w >> 32) as u32])
                    .take(n)
                    .skip(2)
                    .filter(|&h| !z.accepts(h))
                    .count();
                let want = reference(&mut b, n);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "seed {seed}, {n} samples");
                assert_eq!(
                    a.next_u64(),
                    b.next_u64(),
                    "seed {seed}, {n}: the same words used"
                );
            }
        }
        assert!(rejected_beyond_the_first_pair > 1000);
    }

    /// The tables describe the ziggurat: every layer of width x_i between heights f_i and
    /// f_{i−1} (f_0 = 1) has the area V of the base strip with its tail, f_i = exp(−x_i²/2),
    /// and a layer's rectangle test accepts |abscissa| below x_{i−1}/x_i of the range.
    #[test]
    fn the_tables_are_layers_of_equal_area_under_the_density() {
        let z = Ziggurat::get();
        let m1 = 8_388_608.0f64;
        let x = |i: usize| f64::from(z.w[i]) * m1;
        let f = |i: usize| f64::from(z.f[i]);
        let density = |x: f64| (-0.5 * x * x).exp();
        assert!((x(LAYERS - 1) - R).abs() < 1e-6 * R);
        let tail = (std::f64::consts::PI / 2.0).sqrt() * (1.0 - crate::math::erf(R / 2f64.sqrt()));
        assert!(
            // erf's own error is below 1.5·10⁻⁷.
            (R * density(R) + tail - V).abs() < 3e-7,
            "base strip {}",
            R * density(R) + tail
        );
        for i in 1..LAYERS {
            assert!(
                (f(i) - density(x(i))).abs() < 1e-6,
                "layer {i}: f {} vs {}",
                f(i),
                density(x(i))
            );
            let area = x(i) * (f(i - 1) - f(i));
            assert!((area - V).abs() < 3e-4 * V, "layer {i}: area {area} vs {V}");
            if i >= 2 {
                let k = f64::from(z.k[i]);
                assert!((k - x(i - 1) / x(i) * m1).abs() <= 2.0, "layer {i}: k {k}");
            }
        }
    }
}
