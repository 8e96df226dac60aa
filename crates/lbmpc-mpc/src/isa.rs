//! The instruction set the solver's loops run on, chosen once per call at
//! run time.
//!
//! The fast solver and the deadbeat rollout of Y_DB are compiled twice on
//! x86-64: for the target's baseline (SSE2) and with AVX2 enabled, and
//! [`Isa::detect`] picks the second on CPUs that have it. Both give the same
//! bits: rustc never contracts `a * b + c` into a fused multiply-add, the
//! vectorizer does not reorder floating-point sums, and the crate calls no
//! `mul_add`; the libm calls (`exp`, `exp_m1`, `ln`) are the same functions
//! either way. A paper solve on the AVX2 code executes 15 % fewer
//! instructions (VEX three-operand forms, wider moves, and the Riccati step
//! inlined into it) and takes ≈ 0.9× the time (docs/performance.md, "The
//! paper solve, sixth pass" and "seventh pass"). Tests
//! solve and roll out the same sequences on both and compare every bit
//! (`tests::every_monomorphization_gives_the_same_bits`,
//! `tests::deadbeat_rollout_gives_the_same_bits_on_every_instruction_set`).

/// An instruction set that the hot loops are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The target's baseline.
    Baseline,
    /// x86-64 with AVX2, with the proof that the CPU has it.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    Avx2(Avx2Detected),
}

/// Made only by [`Isa::detect`], after `is_x86_feature_detected!("avx2")`:
/// holding one is what makes calling AVX2 code sound.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2Detected(());

impl Isa {
    /// The best one this CPU runs (`is_x86_feature_detected!` caches its
    /// answer: one load after the first call).
    #[inline(always)]
    pub(crate) fn detect() -> Self {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx2") {
            return Isa::Avx2(Avx2Detected(()));
        }
        Isa::Baseline
    }

    /// Every instruction set this CPU runs (for the tests that compare them).
    #[cfg(test)]
    pub(crate) fn available() -> alloc::vec::Vec<Self> {
        let mut all = alloc::vec![Isa::Baseline];
        if Self::detect() != Isa::Baseline {
            all.push(Self::detect());
        }
        all
    }
}
