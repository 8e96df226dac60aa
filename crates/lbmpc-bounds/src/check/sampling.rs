//! Seeds and random draws of the numerical checks.

use faer::Mat;
use lbmpc_plant::matrix::{norm2, spectral_norm};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::check::settings::CheckSettings;

/// Item numbers used in [`sample_seed`]: one RNG stream family per item.
pub(crate) mod item {
    pub(crate) const TEMP2: u64 = 1;
    pub(crate) const LYAPUNOV: u64 = 2;
    pub(crate) const LIPSCHITZ_DB: u64 = 3;
    pub(crate) const LIPSCHITZ_MPC: u64 = 4;
    pub(crate) const BMSB: u64 = 5;
    pub(crate) const BMSB_RECHECK: u64 = 6;
    // 7 and 8 seeded the episodes of `non_asymp_bound` and `slya1` before
    // those became the closed loop's episodes (crate::Episodes).
    pub(crate) const SLYA1_DRAWS: u64 = 9;
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of sample `index` of check item `item` under the master `seed`:
/// SplitMix64 applied to the three numbers in turn. The sample's draws come
/// from `ChaCha8Rng::seed_from_u64(sample_seed(seed, item, index))`, so any
/// reported worst case can be regenerated alone.
///
/// Item numbers: 1 `temp2`, 2 `sandwich`/`decrease_db`/`decrease_mpc`,
/// 3 `lipschitz_db`, 4 `lipschitz_mpc`, 5 `bmsb` (6: its re-estimate),
/// 9 the noise draws of `slya1` (one sample = one point). The closed-loop
/// episodes of `non_asymp_bound` and `slya1` are not seeded here: episode e
/// has the noise and excitation streams of the closed loop's episode e
/// under the master seed ([`Episodes`](crate::Episodes)).
pub fn sample_seed(seed: u64, item: u64, index: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ item) ^ index)
}

/// A uniformly random unit vector of length `n` (normalized Gaussian).
pub(crate) fn unit_vector(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    loop {
        let v: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
        let norm = norm2(&v);
        if norm > 1e-12 {
            return v.into_iter().map(|x| x / norm).collect();
        }
    }
}

/// A random n×(n+m) perturbation with spectral norm exactly `eps` (up to
/// round-off): a Gaussian matrix rescaled.
pub(crate) fn perturbation(rng: &mut ChaCha8Rng, n: usize, nm: usize, eps: f64) -> Mat<f64> {
    loop {
        let g = Mat::from_fn(n, nm, |_, _| StandardNormal.sample(rng));
        let s = spectral_norm(g.as_ref());
        if s > 1e-12 {
            return Mat::from_fn(n, nm, |i, j| g[(i, j)] * (eps / s));
        }
    }
}

/// One sampled state: `x = scale · (uniform direction)`, with the sample's
/// RNG positioned after the direction draw (for the item's further draws).
pub(crate) struct StateSample {
    pub(crate) index: usize,
    pub(crate) seed: u64,
    pub(crate) scale: f64,
    pub(crate) x: Vec<f64>,
    pub(crate) rng: ChaCha8Rng,
}

/// The states of `item`: for each scale in order, `settings.samples`
/// directions; sample index = scale index · samples + j.
pub(crate) fn states(settings: &CheckSettings, item: u64, n: usize) -> impl Iterator<Item = StateSample> + '_ {
    settings.scales.iter().enumerate().flat_map(move |(si, &scale)| {
        (0..settings.samples).map(move |j| {
            let index = si * settings.samples + j;
            let seed = sample_seed(settings.seed, item, index as u64);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let x = unit_vector(&mut rng, n).into_iter().map(|v| v * scale).collect();
            StateSample { index, seed, scale, x, rng }
        })
    })
}

/// ln(e^r − 1) for r ≥ 0 without overflow (−∞ at r = 0).
pub(crate) fn ln_expm1(r: f64) -> f64 {
    if r > 30.0 { r + (-(-r).exp()).ln_1p() } else { r.exp_m1().ln() }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // scales are copied, not computed
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_across_items_and_indices_and_are_stable() {
        let s = sample_seed(1, 2, 3);
        assert_eq!(s, sample_seed(1, 2, 3));
        assert_ne!(s, sample_seed(1, 3, 2));
        assert_ne!(s, sample_seed(2, 2, 3));
        assert_ne!(sample_seed(1, 2, 4), s);
    }

    #[test]
    fn states_have_the_requested_norms() {
        let settings = CheckSettings { samples: 3, scales: vec![0.5, 400.0], ..CheckSettings::default() };
        let xs: Vec<_> = states(&settings, item::TEMP2, 3).collect();
        assert_eq!(xs.len(), 6);
        for s in &xs {
            assert!((norm2(&s.x) - s.scale).abs() <= 1e-12 * s.scale, "{:?}", s.x);
        }
        assert_eq!(xs[4].index, 4);
        assert_eq!(xs[4].scale, 400.0);
    }

    #[test]
    fn ln_expm1_is_accurate_on_both_branches() {
        for r in [1e-8_f64, 0.3, 5.0, 29.0, 31.0, 800.0] {
            let want = if r < 700.0 { r.exp_m1().ln() } else { r };
            assert!((ln_expm1(r) - want).abs() <= 1e-12 * want.abs().max(1.0), "{r}");
        }
        assert_eq!(ln_expm1(0.0), f64::NEG_INFINITY);
    }
}
