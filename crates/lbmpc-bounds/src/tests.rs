//! Paper values (docs/spec.md §6 "Paper check"), the full report and error naming.

use faer::Mat;
use lbmpc_plant::{InputError, NoiseModel, mat_from_rows};

use crate::{BoundsError, Constants, EwSettings, TheoremInputs, theorem_report};

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    mat_from_rows("M", &rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>()).unwrap()
}

/// The paper's simulation (section "Simulation"). cos(π/4) and sin(π/4) round
/// to 0.7071067811865476 and 0.7071067811865475, the values of docs/spec.md §8.
pub(crate) fn paper_inputs() -> TheoremInputs {
    let (c, s) = (std::f64::consts::FRAC_PI_4.cos(), std::f64::consts::FRAC_PI_4.sin());
    TheoremInputs {
        a: mat(&[&[c, s], &[-s, c]]),
        b: mat(&[&[1.0, 0.2], &[-0.3, 1.0]]),
        kappa: 1,
        u_max: 6.0,
        c: 3.0,
        q: 1.0,
        r: mat(&[&[0.1, 0.0], &[0.0, 0.1]]),
        horizon: 5,
        c_mpc: 200.0,
        c_db: 100.0,
        c3: 50.0,
        noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(),
        xi: None,
    }
}

fn assert_rel(what: &str, got: f64, want: f64, rtol: f64) {
    assert!((got - want).abs() <= rtol * want.abs(), "{what}: got {got}, want {want} (rtol {rtol})");
}

#[test]
#[allow(clippy::approx_constant)] // the literals of docs/spec.md §8 are the point of this test
fn paper_matrix_is_the_config_one() {
    let a = paper_inputs().a;
    let want = [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]];
    for (i, row) in want.iter().enumerate() {
        for (j, &w) in row.iter().enumerate() {
            assert_eq!(a[(i, j)].to_bits(), f64::to_bits(w), "A[{i},{j}]");
        }
    }
}

#[test]
fn paper_constants_match_spec_values() {
    let k = Constants::new(&paper_inputs()).unwrap();
    // docs/spec.md §6 paper check, printed to 6–7 significant digits: 1e-5 relative.
    assert_rel("sigma_min", k.sigma_min, 0.980776, 1e-5);
    assert_rel("p", k.p, 0.0527427, 1e-5);
    assert_rel("gamma", k.gamma, 1.107038, 1e-5);
    assert_rel("m2_sq", k.m2_sq, 0.413421, 1e-5);
    assert_rel("q2", k.q2, 17.71261, 1e-5);
    // q2 = 4γ c_MPC/c_3 = 16γ dominates; the smallest element is 1/(2γ).
    assert_rel("q3_max", k.q3_max, 16.0 * k.gamma, 1e-14);
    assert_rel("q3_min", k.q3_min, 0.5 / k.gamma, 1e-14);
    assert_rel("L", k.l, 1.0 + 0.1 * k.gain_norm * k.gain_norm, 1e-14);
    // The paper's example does NOT satisfy its own sufficient condition.
    let iss = k.condition_iss();
    assert_rel("condition_iss.lhs", iss.lhs, 5.7590, 1e-5);
    assert!(!iss.holds);
    // N = 5 > 1 + γ² ≈ 2.2255: the horizon lemma holds, with n_min = 3.
    let h = k.horizon_lemma();
    assert_rel("horizon bound", h.bound, 2.225533, 1e-6);
    assert_eq!(h.n_min, Some(3));
    assert!(h.holds);
}

#[test]
fn horizon_lemma_is_strict_at_the_boundary() {
    // Q = 1, R tiny, p → 0: γ → 1, so 1 + γ² → 2 and N = 2 fails (strict), N = 3 holds.
    let inputs = TheoremInputs { u_max: 60.0, r: mat(&[&[1e-300, 0.0], &[0.0, 1e-300]]), ..paper_inputs() };
    let k = Constants::new(&TheoremInputs { horizon: 2, ..inputs.clone() }).unwrap();
    assert_rel("gamma", k.gamma, 1.0, 1e-15);
    assert_eq!(k.horizon_lemma().n_min, Some(3));
    assert!(!k.horizon_lemma().holds);
    assert!(Constants::new(&TheoremInputs { horizon: 3, ..inputs }).unwrap().horizon_lemma().holds);
}

#[test]
fn paper_report_states_the_facts() {
    let r = theorem_report(&paper_inputs(), &EwSettings { samples: 20_000, seed: 3 }).unwrap();
    assert!(r.assumptions.holds && r.thresholds_ok);
    assert!(!r.condition_iss.holds);
    let ew = &r.condition_iss_with_ew;
    assert!(ew.noise_sub_gaussian && ew.ew_expectation_finite && ew.ew_samples == 20_000 && ew.ew_seed == 3);
    // Ē_w ≈ 67 (see ew.rs), so the Ē_w variant is far worse than the condition as stated.
    let lhs = ew.lhs.unwrap();
    assert!(lhs > r.condition_iss.lhs && !ew.holds, "{lhs}");
    let c = &r.corollary;
    assert!(!c.c_mpc_is_2c3, "c_MPC = 200 = 4 c_3");
    assert!(!c.u_max_ok && !c.lambda_max_r_ok && !c.horizon_ok && !c.holds, "{c:?}");
    assert_rel("xi", c.xi.unwrap(), 0.5 * c.xi_max, 1e-15);
    assert_eq!(c.horizon_min, Some(18));
}

#[test]
fn a_config_meeting_the_corollary_satisfies_condition_iss() {
    // Tiny excitation and noise ⇒ Ē_w ≈ 0 ⇒ ξ_max = (√2−1)/2; pick ξ = 0.05 and
    // meet all four requirements.
    let xi = 0.05;
    let base = TheoremInputs {
        c: 1e-6,
        noise: NoiseModel::gaussian(vec![1e-7, 1e-7]).unwrap(),
        c_mpc: 100.0,
        c_db: 40.0,
        c3: 50.0,
        xi: Some(xi),
        ..paper_inputs()
    };
    let k = Constants::new(&base).unwrap();
    let u_max = crate::u_max_min(base.c, k.sigma_min, xi);
    let lam = crate::lambda_max_r_max(base.q, k.gain_norm, xi);
    let horizon = crate::horizon_bound(xi).and_then(crate::smallest_integer_above).unwrap() as usize;
    let inputs = TheoremInputs { u_max, r: mat(&[&[lam, 0.0], &[0.0, lam]]), horizon, ..base };
    let r = theorem_report(&inputs, &EwSettings { samples: 1000, seed: 1 }).unwrap();
    assert!(r.corollary.holds, "{:?}", r.corollary);
    assert!(r.condition_iss.holds, "{:?}", r.condition_iss);
    assert!(r.gamma <= 1.0 + xi + 1e-12, "the proof's γ ≤ 1 + ξ: {}", r.gamma);
}

#[test]
fn rank_deficient_models_are_not_reachable_errors() {
    let inputs = TheoremInputs { b: mat(&[&[1.0, 2.0], &[2.0, 4.0]]), ..paper_inputs() };
    let e = Constants::new(&inputs).unwrap_err();
    assert!(matches!(e, BoundsError::NotReachable { kappa: 1, .. }), "{e}");
    assert!(e.to_string().contains("kappa = 1"), "{e}");
}

#[test]
fn bad_theorem_inputs_are_named() {
    let base = paper_inputs();
    let cases: Vec<(TheoremInputs, &str)> = vec![
        (TheoremInputs { q: 0.0, ..base.clone() }, "q = 0 is invalid: must be finite and > 0"),
        (TheoremInputs { q: f64::NAN, ..base.clone() }, "q = NaN is invalid: must be finite and > 0"),
        (TheoremInputs { horizon: 1, ..base.clone() }, "horizon = 1 is invalid: the horizon N must be ≥ 2"),
        (TheoremInputs { c: 6.0, ..base.clone() }, "c = 6 is invalid: must be in (0, u_max) = (0, 6)"),
        (TheoremInputs { c: 0.0, ..base.clone() }, "c = 0 is invalid: must be in (0, u_max) = (0, 6)"),
        (TheoremInputs { u_max: f64::INFINITY, ..base.clone() }, "u_max = inf is invalid: must be finite and > 0"),
        (TheoremInputs { c_mpc: -1.0, ..base.clone() }, "c_mpc = -1 is invalid: must be finite and > 0"),
        (TheoremInputs { c3: 0.0, ..base.clone() }, "c3 = 0 is invalid: must be finite and > 0"),
        (TheoremInputs { xi: Some(0.0), ..base.clone() }, "xi = 0 is invalid: must be in (0, 0.20710678118654752)"),
        (TheoremInputs { r: mat(&[&[0.1]]), ..base.clone() }, "R has shape 1×1, expected 2×2 (κm × κm, κm ≥ 1)"),
        (
            TheoremInputs { r: mat(&[&[0.1, 0.2], &[0.0, 0.1]]), ..base.clone() },
            "R is not symmetric positive definite: R[1,0] = 0 but R[0,1] = 0.2",
        ),
        (
            TheoremInputs { r: mat(&[&[0.1, 0.0], &[0.0, -0.1]]), ..base.clone() },
            "R is not symmetric positive definite: smallest eigenvalue = -0.1",
        ),
        (
            TheoremInputs { noise: NoiseModel::gaussian(vec![1.0]).unwrap(), ..base.clone() },
            "noise dimension = 1 is invalid: must equal the state dimension n = 2",
        ),
    ];
    for (inputs, want) in cases {
        let e = Constants::new(&inputs).unwrap_err();
        assert_eq!(e.to_string(), want);
    }
    let mut a = base.a.clone();
    a[(0, 1)] = f64::NAN;
    let e = Constants::new(&TheoremInputs { a, ..base.clone() }).unwrap_err();
    assert!(matches!(e, BoundsError::Input(_)) && e.to_string().contains("A[0,1] = NaN"), "{e}");
    let e = theorem_report(&base, &EwSettings { samples: 0, seed: 1 }).unwrap_err();
    assert!(e.to_string().starts_with("samples = 0 is invalid"), "{e}");
    let e = Constants::new(&TheoremInputs { kappa: 0, ..base }).unwrap_err();
    assert!(e.to_string().contains("kappa"), "{e}");
}

/// One vocabulary: the same indefinite R is the same [`InputError`]
/// whether lbmpc-bounds or lbmpc-mpc caught it.
#[test]
fn a_bad_weight_is_one_input_error_in_every_crate() {
    let r = mat(&[&[0.1, 0.0], &[0.0, -0.1]]);
    let bounds = Constants::new(&TheoremInputs { r: r.clone(), ..paper_inputs() }).unwrap_err();
    let mpc = lbmpc_mpc::MpcCost::builder(r).build().unwrap_err();
    let (BoundsError::Input(b), lbmpc_mpc::MpcError::Input(m)) = (&bounds, &mpc) else {
        panic!("not both input errors: {bounds} / {mpc}");
    };
    assert_eq!(b, m);
    assert!(matches!(b, InputError::NotPositiveDefinite { what, .. } if what == "R"), "{b}");
    assert_eq!(bounds.to_string(), mpc.to_string());
}

#[test]
fn xi_must_lie_below_xi_max() {
    // Paper: ξ_max = 1/(1+Ē_w)² ≈ 2.2e-4, so ξ = 0.01 is inadmissible.
    let e = theorem_report(&TheoremInputs { xi: Some(0.01), ..paper_inputs() }, &EwSettings { samples: 2000, seed: 1 })
        .unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("xi = 0.01 is invalid: must be in (0, xi_max) = (0, 0.000"), "{msg}");
}

#[test]
fn student_t_noise_has_infinite_ew_and_no_admissible_xi() {
    let inputs = TheoremInputs { noise: NoiseModel::student_t(3.0, vec![1.0, 1.0]).unwrap(), ..paper_inputs() };
    let r = theorem_report(&inputs, &EwSettings { samples: 2000, seed: 1 }).unwrap();
    let ew = &r.condition_iss_with_ew;
    assert!(!ew.noise_sub_gaussian && !ew.ew_expectation_finite);
    assert_eq!(ew.lhs, None, "Ē_w = ∞ ⇒ the left side is +∞");
    assert!(!ew.holds);
    assert_eq!((r.corollary.xi, r.corollary.xi_max, r.corollary.horizon_min), (None, 0.0, None));
    assert!(!r.corollary.holds);
    // The condition as stated has no Ē_w and is unaffected.
    assert_rel("lhs", r.condition_iss.lhs, 5.7590, 1e-5);
    let e = theorem_report(&TheoremInputs { xi: Some(0.01), ..inputs }, &EwSettings { samples: 2000, seed: 1 })
        .unwrap_err();
    assert!(e.to_string().contains("xi = 0.01 is invalid: no xi is admissible"), "{e}");
}

mod premises {
    use super::mat;
    use crate::{ContractionCertificate, premises};

    /// ‖A‖₂ and ρ(A) of a real 2×2 matrix in closed form: the square root of
    /// the larger eigenvalue of AᵀA, and the larger |root| of λ² − tr·λ + det.
    fn closed_form(a: [[f64; 2]; 2]) -> (f64, f64) {
        let [[p, q], [r, s]] = a;
        let (g11, g12, g22) = (p * p + r * r, p * q + r * s, q * q + s * s);
        let norm = (0.5 * (g11 + g22) + (0.25 * (g11 - g22).powi(2) + g12 * g12).sqrt()).sqrt();
        let (tr, det) = (p + s, p * s - q * r);
        let disc = 0.25 * tr * tr - det;
        let rho = if disc >= 0.0 { (0.5 * tr).abs() + disc.sqrt() } else { det.sqrt() };
        (norm, rho)
    }

    fn check_2x2(a: [[f64; 2]; 2], b: &[&[f64]]) -> crate::Premises {
        let m = mat(&[&a[0], &a[1]]);
        let p = premises(m.as_ref(), mat(b).as_ref(), 2).unwrap();
        let (norm, rho) = closed_form(a);
        assert!((p.a_norm - norm).abs() <= 1e-13 * norm, "{} vs {norm}", p.a_norm);
        assert!((p.spectral_radius - rho).abs() <= 1e-13 * rho.max(1.0), "{} vs {rho}", p.spectral_radius);
        // Every induced norm is at least ρ(A), and I is a candidate.
        assert!(p.contraction_norm >= rho * (1.0 - 1e-12) && p.contraction_norm <= p.a_norm, "{p:?}");
        p
    }

    #[test]
    fn the_paper_rotation_is_contractive_as_it_stands() {
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let p = check_2x2([[c, c], [-c, c]], &[&[1.0, 0.2], &[-0.3, 1.0]]);
        assert!(p.assumption2 && p.contractive_in_some_coordinates && p.unit_circle_semisimple, "{p:?}");
        assert_eq!(p.unit_circle_eigenvalues, 2);
        assert!((p.contraction_norm - 1.0).abs() < 1e-12);
        assert_eq!((p.controllable, p.reachability_index, p.rank_r_kappa), (true, Some(1), 2));
    }

    #[test]
    fn a_stable_jordan_block_is_contractive_in_other_coordinates() {
        // ρ = 0.5 < 1 < ‖A‖₂ ≈ 2.06: Assumption 2 fails, a P with ‖·‖_P < 1 exists.
        let p = check_2x2([[0.5, 2.0], [0.0, 0.5]], &[&[0.0], &[1.0]]);
        assert!(!p.assumption2 && p.contractive_in_some_coordinates && p.unit_circle_eigenvalues == 0, "{p:?}");
        // Defective: no eigenbasis; the Stein solutions get within 10 % of ρ.
        assert_eq!(p.contraction_certificate, ContractionCertificate::Stein);
        assert!(p.contraction_norm < 0.55, "{p:?}");
    }

    #[test]
    fn a_rotation_seen_through_a_shear_has_norm_above_one_and_an_eigenbasis_of_norm_one() {
        // A = S R S⁻¹, R a rotation by 0.3 rad, S = [[1, 3], [0, 1]]: ρ = 1, semisimple.
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        // (S R)[0] = [c − 3s, s + 3c], (S R)[1] = [−s, c]; times S⁻¹ = [[1, −3], [0, 1]].
        let a = [[c - 3.0 * s, -3.0 * (c - 3.0 * s) + s + 3.0 * c], [-s, 3.0 * s + c]];
        let p = check_2x2(a, &[&[0.0], &[1.0]]);
        assert!(p.a_norm > 2.0 && !p.assumption2, "{p:?}");
        assert!(p.contractive_in_some_coordinates && p.unit_circle_semisimple && p.unit_circle_eigenvalues == 2);
        assert_eq!(p.contraction_certificate, ContractionCertificate::Eigenbasis);
        assert!((p.contraction_norm - 1.0).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn a_double_integrator_is_marginal_but_not_contractive_in_any_coordinates() {
        let p = check_2x2([[1.0, 0.1], [0.0, 1.0]], &[&[0.005], &[0.1]]);
        assert_eq!(p.unit_circle_eigenvalues, 2);
        assert!(!p.unit_circle_semisimple && !p.contractive_in_some_coordinates, "{p:?}");
        assert!(p.contraction_norm > 1.0);
    }

    #[test]
    fn an_unstable_mode_and_an_uncontrollable_pair_are_reported() {
        let p = check_2x2([[1.1, 0.0], [0.0, 0.5]], &[&[1.0], &[1.0]]);
        assert!(!p.contractive_in_some_coordinates && p.controllable && (p.contraction_norm - 1.1).abs() < 1e-12);
        let p = check_2x2([[0.5, 0.0], [0.0, 0.5]], &[&[1.0], &[0.0]]);
        assert!(p.contractive_in_some_coordinates && !p.controllable && p.reachability_index.is_none());
        assert_eq!(p.rank_r_kappa, 1);
    }
}
