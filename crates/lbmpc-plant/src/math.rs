//! The `f64` functions that `core` lacks, for the `no_std` build.
//!
//! With the `std` feature (the default) nothing here is used: an inherent
//! method of `f64` takes precedence over a trait method of the same name, so
//! `x.sqrt()` is std's `sqrt` and std builds compute exactly what they did
//! before. Without `std`, `f64` has no `sqrt`, `exp`, `ln`, … and the same
//! calls resolve to [`Float`], implemented with [libm](https://docs.rs/libm)
//! (a port of musl's libm). `sqrt` is correctly rounded in both builds;
//! `exp`, `ln`, `exp_m1` and `ln_1p` may differ from the platform's libm
//! (glibc on Linux) in the last bit, and [`Float::powi`] multiplies in the
//! same order as compiler-rt's `__powidf2`, so a no_std result agrees with
//! the std result to a few units in the last place per operation, not bit
//! for bit (docs/architecture.md, "no_std cores").
//!
//! Files that call these functions import the trait only without `std`:
//! `#[cfg(not(feature = "std"))] use lbmpc_plant::math::Float as _;`.

/// `f64` math through libm for `no_std` builds; see the [module docs](self).
pub trait Float: Sized {
    /// √x.
    fn sqrt(self) -> Self;
    /// eˣ.
    fn exp(self) -> Self;
    /// eˣ − 1, accurate near 0.
    fn exp_m1(self) -> Self;
    /// ln x.
    fn ln(self) -> Self;
    /// ln(1 + x), accurate near 0.
    fn ln_1p(self) -> Self;
    /// √(x² + y²) without overflow.
    fn hypot(self, other: Self) -> Self;
    /// xⁿ by repeated squaring.
    fn powi(self, n: i32) -> Self;
    /// self·a + b with one rounding (IEEE 754 fusedMultiplyAdd).
    fn mul_add(self, a: Self, b: Self) -> Self;
}

impl Float for f64 {
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    fn exp_m1(self) -> f64 {
        libm::expm1(self)
    }
    fn ln(self) -> f64 {
        libm::log(self)
    }
    fn ln_1p(self) -> f64 {
        libm::log1p(self)
    }
    fn hypot(self, other: f64) -> f64 {
        libm::hypot(self, other)
    }
    fn mul_add(self, a: f64, b: f64) -> f64 {
        libm::fma(self, a, b)
    }
    fn powi(self, n: i32) -> f64 {
        // compiler-rt's __powidf2, which std's powi calls for a run-time n.
        let (mut base, mut e, mut r) = (self, n.unsigned_abs(), 1.0);
        loop {
            if e & 1 != 0 {
                r *= base;
            }
            e /= 2;
            if e == 0 {
                break;
            }
            base *= base;
        }
        if n < 0 { 1.0 / r } else { r }
    }
}

#[cfg(test)]
mod tests {
    use super::Float;

    #[test]
    fn libm_functions_agree_with_std_to_a_few_ulps() {
        let ulps = |a: f64, b: f64| (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE));
        for &x in &[1e-300, 1e-8, 0.3, 1.0, 2.5, 30.0, 354.0, 700.0] {
            assert!(ulps(Float::sqrt(x), x.sqrt()) == 0.0, "sqrt({x})");
            assert!(ulps(Float::exp(x), x.exp()) <= 2.0, "exp({x})");
            assert!(ulps(Float::exp_m1(x), x.exp_m1()) <= 2.0, "exp_m1({x})");
            assert!(ulps(Float::ln(x), x.ln()) <= 2.0, "ln({x})");
            assert!(ulps(Float::ln_1p(x), x.ln_1p()) <= 2.0, "ln_1p({x})");
            assert!(ulps(Float::hypot(x, 0.5 * x), x.hypot(0.5 * x)) <= 2.0, "hypot({x})");
        }
        for n in [-3, -1, 0, 1, 2, 3, 7] {
            assert!(ulps(Float::powi(1.7_f64, n), 1.7_f64.powi(n)) <= 2.0, "powi(1.7, {n})");
        }
    }
}
