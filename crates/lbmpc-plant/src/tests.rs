use faer::Mat;
use proptest::prelude::*;

use crate::{InputError, Lifted, LinearPlant, assumption2, mat_from_rows, reachability_index};

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    mat_from_rows("M", &rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>()).unwrap()
}

fn paper_plant() -> LinearPlant {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    LinearPlant::new(mat(&[&[c, c], &[-c, c]]), mat(&[&[1.0, 0.2], &[-0.3, 1.0]])).unwrap()
}

proptest! {
    /// The lifted step equals κ single steps, for random systems, inputs and noise.
    #[test]
    fn lifted_step_equals_kappa_single_steps(
        n in 1usize..4, m in 1usize..3, kappa in 1usize..5,
        seed in proptest::collection::vec(-1.0f64..1.0, 200),
    ) {
        let mut it = seed.iter().copied().cycle();
        let a = Mat::from_fn(n, n, |_, _| it.next().unwrap());
        let b = Mat::from_fn(n, m, |_, _| it.next().unwrap());
        let x0: Vec<f64> = (0..n).map(|_| 5.0 * it.next().unwrap()).collect();
        let u: Vec<f64> = (0..kappa * m).map(|_| 3.0 * it.next().unwrap()).collect();
        let w: Vec<f64> = (0..kappa * n).map(|_| it.next().unwrap()).collect();
        let plant = LinearPlant::new(a, b).unwrap();
        let mut x = x0.clone();
        let mut next = vec![0.0; n];
        for i in 0..kappa {
            plant.step(&x, &u[i * m..(i + 1) * m], &w[i * n..(i + 1) * n], &mut next).unwrap();
            x.copy_from_slice(&next);
        }
        let lifted = plant.lift(kappa).unwrap();
        let mut xl = vec![0.0; n];
        lifted.step(&x0, &u, &w, &mut xl).unwrap();
        for (p, q) in x.iter().zip(&xl) {
            prop_assert!((p - q).abs() <= 1e-12 * (1.0 + p.abs()), "{p} vs {q}");
        }
    }
}

#[test]
fn reachability_index_of_known_systems() {
    // 3-state chain with one input: κ = 3.
    let chain = mat(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[0.0, 0.0, 0.0]]);
    let b1 = mat(&[&[0.0], &[0.0], &[1.0]]);
    assert_eq!(reachability_index(chain.as_ref(), b1.as_ref()).unwrap(), Some(3));
    // Paper system: B is invertible, κ = 1.
    let p = paper_plant();
    assert_eq!(reachability_index(p.a(), p.b()).unwrap(), Some(1));
    // Uncontrollable: a decoupled state with no input.
    let a = mat(&[&[1.0, 0.0], &[0.0, 1.0]]);
    let b = mat(&[&[1.0], &[0.0]]);
    assert_eq!(reachability_index(a.as_ref(), b.as_ref()).unwrap(), None);
    // Scalar integrator.
    assert_eq!(reachability_index(mat(&[&[1.0]]).as_ref(), mat(&[&[1.0]]).as_ref()).unwrap(), Some(1));
}

#[test]
fn lifting_block_order_is_dynamics_consistent() {
    let a = mat(&[&[2.0]]);
    let b = mat(&[&[1.0]]);
    let l = Lifted::new(a.as_ref(), b.as_ref(), 3).unwrap();
    // R_3 = [A²B, AB, B] = [4, 2, 1], A³ = 8.
    assert_eq!((l.r_b()[(0, 0)], l.r_b()[(0, 1)], l.r_b()[(0, 2)]), (4.0, 2.0, 1.0));
    assert_eq!(l.a_pow()[(0, 0)], 8.0);
    assert_eq!((l.r_i()[(0, 0)], l.r_i()[(0, 2)]), (4.0, 1.0));
}

#[test]
fn assumption2_on_the_paper_system() {
    let p = paper_plant();
    let r = assumption2(p.a(), p.b(), 1).unwrap();
    assert!(r.holds, "{r:?}");
    assert!((r.a_norm - 1.0).abs() < 1e-12);
    // docs/spec.md §6: σ_min(R*) ≈ 0.980776.
    assert!((r.sigma_min - 0.980776).abs() < 1e-6, "{}", r.sigma_min);
    // An unstable A is reported, not rejected.
    let r = assumption2(mat(&[&[1.5]]).as_ref(), mat(&[&[1.0]]).as_ref(), 1).unwrap();
    assert!(!r.a_norm_ok && r.full_rank && !r.holds);
    assert_eq!(
        r.warning().unwrap(),
        "Assumption 2 fails: ‖A‖₂ = 1.500000 > 1; the paper's guarantees do not cover this system (docs/spec.md §6)"
    );
    assert_eq!(assumption2(p.a(), p.b(), 1).unwrap().warning(), None);
}

#[test]
fn the_warning_names_a_rank_deficient_lifting_with_its_rank() {
    // B = e₁ and a diagonal A: R_1 = [e₁] has rank 1 < n = 2, and so has every R_κ.
    let a = mat(&[&[0.5, 0.0], &[0.0, 0.5]]);
    let b = mat(&[&[1.0], &[0.0]]);
    let r = assumption2(a.as_ref(), b.as_ref(), 2).unwrap();
    assert!(r.a_norm_ok && !r.full_rank && (r.rank, r.n) == (1, 2), "{r:?}");
    let w = r.warning().unwrap();
    assert!(w.starts_with("Assumption 2 fails: rank R_κ(A,B) = 1 < n = 2 at κ = 2 (σ_min = "), "{w}");
    assert!(!w.contains('\n'));
}

#[test]
fn bad_input_is_a_typed_error_naming_the_quantity() {
    let e = LinearPlant::new(mat(&[&[1.0, 0.0]]), mat(&[&[1.0]])).unwrap_err();
    assert!(matches!(&e, InputError::Shape { what, .. } if what == "A"), "{e}");
    let e = LinearPlant::new(mat(&[&[1.0]]), mat(&[&[1.0], &[2.0]])).unwrap_err();
    assert!(e.to_string().starts_with("B has shape 2×1"), "{e}");
    let e = LinearPlant::new(Mat::from_fn(1, 1, |_, _| f64::NAN), mat(&[&[1.0]])).unwrap_err();
    assert!(matches!(e, InputError::NonFinite { .. }), "{e}");
    let e = mat_from_rows("system.a", &[vec![1.0, 2.0], vec![3.0]]).unwrap_err();
    assert!(e.to_string().contains("system.a row 1"), "{e}");
    let e = Lifted::new(mat(&[&[1.0]]).as_ref(), mat(&[&[1.0]]).as_ref(), 0).unwrap_err();
    assert!(e.to_string().contains("kappa"), "{e}");
    let p = paper_plant();
    let mut out = [0.0; 2];
    let e = p.step(&[1.0, f64::INFINITY], &[0.0, 0.0], &[0.0, 0.0], &mut out).unwrap_err();
    assert!(e.to_string().contains("x[1]"), "{e}");
    assert!(p.step(&[1.0], &[0.0, 0.0], &[0.0, 0.0], &mut out).is_err());
}

/// `matrix::matmul` is the chain of fused multiply-adds its docs state, and
/// (on a CPU with FMA, where faer's small-matrix kernel computes that same
/// chain) equals faer's product bit for bit; above the small size it is
/// faer's product.
#[test]
fn small_matmul_is_the_fma_chain_and_faers_product() {
    use crate::matrix::{SMALL_MATMUL_DIM, matmul};
    use faer::linalg::matmul::matmul as faer_matmul;
    use faer::{Accum, Par};
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((seed % 7) as i32 - 3)
    };
    #[cfg(target_arch = "x86_64")]
    let fma = std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let fma = cfg!(target_arch = "aarch64");
    for (m, k, n) in [(1, 1, 1), (2, 2, 2), (2, 4, 4), (3, 3, 3), (4, 2, 2), (8, 8, 8), (5, 16, 3), (17, 17, 17)] {
        for _ in 0..50 {
            let a = Mat::from_fn(m, k, |_, _| rnd());
            let b = Mat::from_fn(k, n, |_, _| rnd());
            let mut c = Mat::<f64>::zeros(m, n);
            matmul(c.as_mut(), a.as_ref(), b.as_ref());
            let mut reference = Mat::<f64>::zeros(m, n);
            faer_matmul(reference.as_mut(), Accum::Replace, a.as_ref(), b.as_ref(), 1.0, Par::Seq);
            let small = m.max(k).max(n) <= SMALL_MATMUL_DIM;
            for i in 0..m {
                for j in 0..n {
                    if small {
                        let chain = (0..k).fold(0.0_f64, |s, l| a[(i, l)].mul_add(b[(l, j)], s));
                        assert_eq!(c[(i, j)].to_bits(), chain.to_bits(), "{m}×{k}×{n} ({i},{j})");
                    }
                    if fma || !small {
                        assert_eq!(c[(i, j)].to_bits(), reference[(i, j)].to_bits(), "{m}×{k}×{n} ({i},{j}) vs faer");
                    }
                }
            }
        }
    }
}

/// The lifting stores v + 0.0 for the products by A⁰ = I instead of
/// forming them: bit for bit what `matrix::matmul` gives for I·B and A·I,
/// −0.0 entries included, so the lifted blocks equal the fully multiplied
/// ones for every κ.
#[test]
fn lifting_skips_the_identity_products_bit_for_bit() {
    use crate::matrix::matmul;
    let a = mat_from_rows("A", &[vec![0.5, -0.0], vec![0.0, -1.25]]).unwrap();
    let b = mat_from_rows("B", &[vec![-0.0, 0.2], vec![-0.3, 0.0]]).unwrap();
    let eye = Mat::<f64>::identity(2, 2);
    for kappa in 1..=3 {
        let lifted = Lifted::new(a.as_ref(), b.as_ref(), kappa).unwrap();
        // The reference: every block a full product, A^{κ−1−k}·B with A⁰ = I.
        let mut power = eye.clone();
        for block in (0..kappa).rev() {
            let mut rb = Mat::<f64>::zeros(2, 2);
            matmul(rb.as_mut(), power.as_ref(), b.as_ref());
            for i in 0..2 {
                for j in 0..2 {
                    assert_eq!(lifted.r_b()[(i, block * 2 + j)].to_bits(), rb[(i, j)].to_bits(), "κ = {kappa}");
                    assert_eq!(lifted.r_i()[(i, block * 2 + j)].to_bits(), power[(i, j)].to_bits(), "κ = {kappa}");
                }
            }
            let mut next = Mat::<f64>::zeros(2, 2);
            matmul(next.as_mut(), a.as_ref(), power.as_ref());
            power = next;
        }
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(lifted.a_pow()[(i, j)].to_bits(), power[(i, j)].to_bits(), "κ = {kappa}");
            }
        }
    }
}

/// `+=` adds every counter (a missing field would stay 0 here).
#[test]
fn policy_stats_add_every_counter() {
    use crate::PolicyStats;
    let s = PolicyStats {
        steps: 1,
        saturated_steps: 2,
        mpc_steps: 3,
        solves: 4,
        solver_failures: 5,
        gain_updates: 6,
        gain_failures: 7,
        switches: 8,
    };
    let mut total = PolicyStats::default();
    total += &s;
    assert_eq!(total, s);
    total += &s;
    assert_eq!(total.switches + total.steps, 18);
}
