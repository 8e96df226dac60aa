//! What, besides the executable, decides the bits of a run: the machine's
//! SIMD level and its math library.
//!
//! Every operation lbmpc itself performs is an unfused IEEE 754 operation in
//! a fixed order, so one executable on one machine gives the same bytes for
//! any thread count. Across machines two things can still change the last
//! bits (docs/architecture.md, "Reproducibility across machines"):
//!
//! - the platform's libm picks its `exp`, `exp_m1`, `ln` by CPU at run time
//!   (glibc runs FMA-compiled variants where the CPU has FMA; about 1 in
//!   1 000 of their results differs from the other variants' by an ulp);
//! - faer picks its SIMD kernels (AVX-512, AVX2 + FMA, or scalar) at run
//!   time, so its Cholesky factors and SVDs differ in the last bits too.
//!
//! [`platform`] names both, so that `lbmpc merge` can refuse to combine
//! shards that ran where the bits differ.

use std::sync::OnceLock;

use faer::Mat;

/// The CPU features the run-time dispatch looks at, the OS and architecture,
/// and a digest of the math results this machine gives: for example
/// `x86_64-linux avx2,fma math 1a2b3c4d5e6f7a8b`. Two machines with the
/// same string give the same bits to the executable (up to inputs the probe
/// does not try: a digest that agrees makes it very likely, not certain);
/// computed once per process (one to two milliseconds).
pub fn platform() -> &'static str {
    static PLATFORM: OnceLock<String> = OnceLock::new();
    PLATFORM.get_or_init(|| {
        let features = simd_features();
        let features = if features.is_empty() { "scalar".to_owned() } else { features.join(",") };
        format!("{}-{} {features} math {:016x}", std::env::consts::ARCH, std::env::consts::OS, math_digest())
    })
}

/// The distinct platforms among `recorded`, each once, in their order (what
/// a merge reports: more than one means the outputs match no single
/// machine's run).
pub fn distinct<'a>(recorded: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for p in recorded {
        if !seen.iter().any(|s| s == p) {
            seen.push(p.to_owned());
        }
    }
    seen
}

/// The features that glibc's and faer's run-time dispatch choose by.
#[allow(unused_mut)] // empty outside x86
fn simd_features() -> Vec<&'static str> {
    let mut found = Vec::new();
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            found.push("avx512f");
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            found.push("avx2");
        }
        if std::arch::is_x86_feature_detected!("fma") {
            found.push("fma");
        }
    }
    found
}

/// Points of the math probe per function: at about one differing result
/// in 1 000 (glibc's FMA against its SSE2 variants), 16 384 points miss a
/// difference with probability below e⁻¹⁶.
const PROBE_POINTS: usize = 16_384;

/// FNV-1a over the bits of what the run-time-dispatched code computes here:
/// `exp`, `exp_m1`, `ln`, `ln_1p` on a fixed grid (the functions the
/// controller and the noise samplers call), and faer's Cholesky solve and
/// SVD of fixed matrices (the estimator's and the deadbeat gain's kernels).
fn math_digest() -> u64 {
    let mut h = Fnv::new();
    for k in 0..PROBE_POINTS {
        // Irregularly spaced points in (0, 8) (a grid jittered by an integer
        // hash, so no math function decides the points): the stage norms
        // |x̂| and the noise samplers' arguments live there.
        let jitter = ((k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 11) as f64 / (1u64 << 53) as f64;
        let x = 8.0 * (k as f64 + jitter) / PROBE_POINTS as f64;
        let x = std::hint::black_box(x);
        for v in [x.exp_m1(), (-x).exp(), x.ln(), x.ln_1p()] {
            h.add(v.to_bits());
        }
    }
    for d in 2..=8 {
        let a = Mat::from_fn(d, d, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let spd = Mat::from_fn(d, d, |i, j| {
            (0..d).map(|l| a[(i, l)] * a[(j, l)]).sum::<f64>() + if i == j { 0.5 } else { 0.0 }
        });
        let rhs = Mat::from_fn(d, 2, |i, j| 1.0 + (i + 2 * j) as f64 / 3.0);
        if let Ok(llt) = spd.llt(faer::Side::Lower) {
            let x = faer::linalg::solvers::Solve::solve(&llt, rhs.as_ref());
            (0..d).for_each(|i| (0..2).for_each(|j| h.add(x[(i, j)].to_bits())));
        }
        if let Ok(s) = a.svd() {
            (0..d).for_each(|i| h.add(s.S()[i].to_bits()));
        }
    }
    h.finish()
}

/// The 64-bit FNV-1a hash (of this module's probe and of the executable in
/// [`crate::shard::code_version`]).
pub(crate) struct Fnv(u64);

impl Fnv {
    pub(crate) fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    pub(crate) fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn add(&mut self, word: u64) {
        self.bytes(&word.to_le_bytes());
    }
    pub(crate) fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_platform_names_the_machine_and_is_stable() {
        let p = platform();
        assert!(p.starts_with(&format!("{}-{} ", std::env::consts::ARCH, std::env::consts::OS)), "{p}");
        let digest = p.rsplit(' ').next().unwrap();
        assert_eq!(digest.len(), 16, "{p}");
        // The probe itself is deterministic: a second evaluation agrees.
        assert_eq!(format!("{:016x}", math_digest()), digest);
    }
}
