//! A seeded random stream that is stable across crate versions.
//!
//! `rand` documents that `StdRng`'s algorithm and the sampling routines of `rand_distr` may change
//! between releases, which would silently move every golden trajectory. This generator is
//! xoshiro256++ seeded through SplitMix64, with the two distributions we need written out here, so
//! a seed means the same stream for as long as this file does.

/// xoshiro256++ (Blackman and Vigna, 2019).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StableRng {
    s: [u64; 4],
}

fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl StableRng {
    /// The stream of `seed`, its state spread from the seed by SplitMix64 (as the xoshiro authors advise).
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut x = seed;
        StableRng {
            s: [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)],
        }
    }

    /// A generator for an independent sub-stream, derived from this one's seed material and a tag,
    /// without consuming from this stream.
    pub fn fork(&self, tag: u64) -> Self {
        let mut x = self.s[0] ^ self.s[3].rotate_left(17) ^ tag.wrapping_mul(0xD6E8_FEB8_6659_FD93);
        StableRng {
            s: [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)],
        }
    }

    /// The generator's whole state, to save and restore a stream exactly.
    pub fn state(&self) -> [u64; 4] {
        self.s
    }

    /// A generator continuing from a state returned by [`StableRng::state`].
    pub fn from_state(s: [u64; 4]) -> Self {
        StableRng { s }
    }

    /// The next 64 uniformly distributed bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = (s[0].wrapping_add(s[3])).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on `[lo, hi)`.
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal by Box-Muller (one value per call; two uniforms consumed).
    pub fn standard_normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]: keeps ln finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A uniformly chosen index in `0..n` (`n > 0`), by rejection, so every index is equally likely.
    pub fn index(&mut self, n: usize) -> usize {
        let n = n as u64;
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next_u64();
            if x < zone {
                return (x % n) as usize;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pins the stream: if this moves, every seeded trajectory moves with it.
    #[test]
    fn stream_is_pinned() {
        let mut r = StableRng::seed_from_u64(42);
        let first: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(first, [PINNED[0], PINNED[1], PINNED[2]]);
    }

    // xoshiro256++ seeded by SplitMix64(42); the same three values came from an independent
    // Python transcription of the reference algorithms when this generator was written.
    const PINNED: [u64; 3] = [0xd076_4d4f_4476_689f, 0x519e_4174_576f_3791, 0xfbe0_7cfb_0c24_ed8c];

    #[test]
    fn standard_normal_moments() {
        let mut r = StableRng::seed_from_u64(7);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.standard_normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "mean {mean} var {var}");
    }
}
