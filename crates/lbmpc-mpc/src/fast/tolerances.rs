//! Every tolerance of the fast solver, each with the reason for its value.
//! Relative tolerances multiply the scaled objective J̃ = e^{−2h}J (which is
//! O(1)) or the box half-width b = u_max − C; the user-facing ones are in
//! [`FastSettings`](super::FastSettings).

/// Frank–Wolfe gap Σ_j (g_j û_j + b|g_j|) ≥ J − J* below which the iterate
/// is optimal to f64 precision: 1e-15·J is a few units in the last place of J.
pub(super) const GAP_TOL: f64 = 1e-15;

/// Newton decrement −gᵀd (twice the predicted decrease of a full step) below
/// which, on an unchanged active set, a step could change J only by round-off.
pub(super) const DECREMENT_TOL: f64 = 1e-15;

/// The same for the decrement predicted for the *next* step: a tenth of
/// [`DECREMENT_TOL`], so that the next iteration would stop at its top anyway.
pub(super) const NEXT_DECREMENT_TOL: f64 = 1e-16;

/// Decrease of J by a full Newton step below which the iterate stands still
/// (the same round-off level as [`GAP_TOL`]).
pub(super) const DECREASE_TOL: f64 = 1e-15;

/// Cap on ε of the ε-active set, relative to b: an input farther than
/// 1e-3·b from its bound is never moved onto it by the active-set guess.
pub(super) const ACTIVE_EPS_CAP: f64 = 1e-3;

/// Levenberg–Marquardt damping of the reduced Hessians, relative to their
/// largest diagonal entry, tried in turn when the undamped pass (the
/// quadratically convergent step, always tried first) fails: growing until
/// the Riccati pass stays definite, up to the full diagonal.
pub(super) const DAMPED_RETRIES: [f64; 4] = [1e-8, 1e-5, 1e-2, 1.0];

/// Armijo sufficient-decrease fraction of the linear prediction gᵀ(û' − û)
/// (the textbook value: almost any decrease is accepted).
pub(super) const ARMIJO: f64 = 1e-4;

/// Step halvings before the line search gives up (status `Stalled`):
/// 2⁻⁶⁰ ≈ 1e-18 of a step is below the resolution of any input.
pub(super) const MAX_HALVINGS: usize = 60;

/// Decrease / |linear prediction| of the full Newton step above which the
/// step is extrapolated: ½ for a quadratic model, 1 − e⁻¹ ≈ 0.63 for a pure
/// exponential, where Newton under-steps.
pub(super) const EXTRAPOLATE_RATIO: f64 = 0.6;

/// Doublings of an extrapolated step: 2³⁰ Newton steps cross any box.
pub(super) const MAX_DOUBLINGS: usize = 30;

/// Relative rounding error of one evaluation of J per term of its N + 1
/// terms (e^r − 1, its square and the sum each round once or twice).
pub(super) const ROUND_OFF_PER_TERM: f64 = 4.0 * f64::EPSILON;

/// Relative margin by which the exponential-free lower bound of the deadbeat
/// sequence's J must exceed the warm start's J before it decides the
/// starting point (`deadbeat_costs_more`): both logarithms of `start`'s
/// comparison round by less than 1e-12 where the bound decides (each of
/// their terms below 4000 in magnitude), three orders below it.
pub(super) const FLOOR_MARGIN: f64 = 1e-9;

/// Change of h = max_i |x̂_i| that re-centers the scale e^{−2h}: it keeps J̃
/// within e^{±2} of O(1) when the iterates move far from the start.
pub(super) const RESCALE_DRIFT: f64 = 1.0;

/// Bound on J̃(û) − J̃* (the KKT certificate, `suboptimality_bound`),
/// relative to J̃, below which a point the convergence tests stopped at is
/// certified optimal: Y_MPC within a factor 1 + 1e-10 of the optimum, five
/// orders below the 1e-5 at which the fuzz harness compares ln Y with
/// Clarabel's, and far below the resolution of any threshold test on Y.
pub(super) const KKT_TOL: f64 = 1e-10;

/// Range of J̃ in which the reported ln Y = ln J̃ + 2h + ln Q keeps f64's
/// relative precision: outside it (after a step that moved h far) the value
/// is recomputed at the returned inputs' own scale, where J̃ = O(1).
pub(super) const VALUE_RANGE: (f64, f64) = (1e-100, 1e100);
