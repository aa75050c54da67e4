//! A small deterministic pseudo-random generator, so that a run is repeated exactly from a `u64`
//! seed without a dependency: xoshiro256** (Blackman and Vigna, 2018) seeded through splitmix64,
//! with the generator's jump to split one seed into independent, non-overlapping streams (one per
//! wind component, one for the measurement noise, …).

/// xoshiro256**: 256 bits of state, period 2²⁵⁶ − 1; [`Rng::jump`] advances it by 2¹²⁸ draws.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    state: [u64; 4],
}

/// One step of splitmix64 (Vigna): advances `state` and returns the mixed output. Used to spread a
/// seed over the 256-bit state, as the xoshiro authors recommend.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// The generator for `seed` (any value, 0 included: splitmix64 never yields the all-zero state
    /// from four consecutive outputs).
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let state = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Rng { state }
    }

    /// Stream `stream` of `seed`: the generator of `seed` jumped `stream` times, so streams of one
    /// seed never overlap (each is 2¹²⁸ draws long).
    pub fn stream(seed: u64, stream: u32) -> Self {
        let mut rng = Rng::new(seed);
        for _ in 0..stream {
            rng.jump();
        }
        rng
    }

    /// The generator's 256 bits, to continue its stream later ([`Rng::from_state`]).
    pub fn state(&self) -> [u64; 4] {
        self.state
    }

    /// The generator at `state` (as [`Rng::state`] gave it); `None` for the all-zero state, which
    /// xoshiro never reaches.
    pub fn from_state(state: [u64; 4]) -> Option<Self> {
        (state != [0; 4]).then_some(Rng { state })
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.state;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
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

    /// Uniform on `[−1, 1)` (random states and perturbations in tests and studies).
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }

    /// Standard normal deviate by the Box–Muller transform (one of the pair; the other is dropped
    /// so that the generator has no hidden cache and a clone repeats exactly).
    pub fn normal(&mut self) -> f64 {
        // 1 − U lies in (0, 1], so the logarithm is finite.
        let radius = (-2.0 * (1.0 - self.uniform()).ln()).sqrt();
        radius * (std::f64::consts::TAU * self.uniform()).cos()
    }

    /// Advances the state by 2¹²⁸ draws (the authors' jump polynomial).
    pub fn jump(&mut self) {
        const JUMP: [u64; 4] = [
            0x180e_c6d3_3cfd_0aba,
            0xd5a6_1266_f0c9_392c,
            0xa958_2618_e03f_c9aa,
            0x39ab_dc45_29b1_661c,
        ];
        let mut jumped = [0u64; 4];
        for word in JUMP {
            for bit in 0..64 {
                if word & (1u64 << bit) != 0 {
                    for (j, s) in jumped.iter_mut().zip(self.state) {
                        *j ^= s;
                    }
                }
                self.next_u64();
            }
        }
        self.state = jumped;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_published_outputs_for_seed_0() {
        let mut state = 0;
        assert_eq!(splitmix64(&mut state), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(&mut state), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(splitmix64(&mut state), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn xoshiro256starstar_matches_the_published_outputs_for_state_1234() {
        let mut rng = Rng {
            state: [1, 2, 3, 4],
        };
        let expected = [11520, 0, 1_509_978_240, 1_215_971_899_390_074_240];
        for e in expected {
            assert_eq!(rng.next_u64(), e);
        }
    }

    #[test]
    fn streams_are_repeatable_and_distinct() {
        let draw = |mut rng: Rng| -> Vec<u64> { (0..8).map(|_| rng.next_u64()).collect() };
        assert_eq!(draw(Rng::stream(7, 2)), draw(Rng::stream(7, 2)));
        assert_ne!(draw(Rng::stream(7, 0)), draw(Rng::stream(7, 1)));
        assert_ne!(draw(Rng::stream(7, 1)), draw(Rng::stream(8, 1)));
    }

    /// Moments of 200 000 draws; the bounds are about 5 standard errors of each estimate.
    #[test]
    fn uniform_and_normal_have_the_right_moments() {
        let n = 200_000;
        let mut rng = Rng::new(42);
        let u: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean_u = u.iter().sum::<f64>() / n as f64;
        assert!((mean_u - 0.5).abs() < 5.0 * (1.0 / 12.0f64).sqrt() / (n as f64).sqrt());

        let z: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let kurt = z.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
        let se = 1.0 / (n as f64).sqrt();
        assert!(mean.abs() < 5.0 * se, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 2f64.sqrt() * se, "variance {var}");
        // Kurtosis 3 of a Gaussian (its estimate has standard error ≈ sqrt(24/n)).
        assert!(
            (kurt - 3.0).abs() < 5.0 * 24f64.sqrt() * se,
            "kurtosis {kurt}"
        );
    }
}
