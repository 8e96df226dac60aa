//! The problem P_N(x, Â, B̂) on the lifted estimated model, and Y_DB.

use alloc::vec::Vec;
use alloc::{format, vec};

use faer::MatRef;
use lbmpc_deadbeat::DeadbeatLaw;
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;
use lbmpc_plant::matrix::{check_finite_mat, check_finite_vec, check_len, mat_from_slice};
use lbmpc_plant::{Lifted, RowMajor};

use crate::cost::{CostValue, EXP_DIRECT_LIMIT, MpcCost, scaled_exp, scaled_exp_with};
use crate::dense::{Dims, Dynamic, with_dims};
use crate::error::{MpcError, Result};
use crate::isa::Isa;
use lbmpc_plant::matrix::{mat_vec, mat_vec_add, norm2_unscaled};

/// The scale e^{−2h}/Q of the solver's objective J̃ = e^{−2h}·J/Q, with
/// h ≈ max|x̂_i| so that the scaled objective is O(1) even when J overflows
/// f64; dividing by Q keeps it O(1) for any weight Q (a Q near f64's range
/// would otherwise overflow the gradient). In J̃ the state terms have
/// weight 1 and the input terms e^{−2h}/Q.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scale {
    /// h.
    pub(crate) h: f64,
    /// e^{−h}.
    pub(crate) eh: f64,
    /// e^{−2h}/Q (with eh² for e^{−2h}, so cost, gradient and Hessian use
    /// the same value): the weight of the input terms ûᵀRû in J̃.
    pub(crate) e2h: f64,
    /// ln Q.
    ln_q: f64,
}

impl Scale {
    /// The scale for h and the cost's state weight Q (exact for Q = 1:
    /// e^{−2h}/1 and + ln 1 change no bit).
    #[inline(always)]
    pub(crate) fn new(h: f64, cost: &MpcCost) -> Self {
        let eh = (-h).exp();
        Self { h, eh, e2h: eh * eh / cost.q(), ln_q: cost.ln_q() }
    }

    /// ln J from the scaled cost e^{−2h}J: +∞ when the rollout overflowed
    /// (h or the cost not finite), −∞ for J = 0.
    #[inline(always)]
    pub(crate) fn log_of(self, scaled: f64) -> f64 {
        if !self.h.is_finite() || !scaled.is_finite() {
            f64::INFINITY
        } else if scaled > 0.0 {
            scaled.ln() + 2.0 * self.h + self.ln_q
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// |x̂_0| and e^{|x̂_0|} − 1 (for |x̂_0| < [`EXP_DIRECT_LIMIT`], where
/// [`scaled_exp`] uses it): x̂_0 = x is the same in every cost evaluation of one solve, so the
/// solver computes these once. The stage-0 term from them has the same bits
/// as from [`scaled_exp`].
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FirstStage {
    pub(crate) r: f64,
    em1: f64,
}

impl FirstStage {
    #[inline(always)]
    pub(crate) fn of(x0: &[f64]) -> Self {
        let r = norm2_unscaled(x0);
        Self { r, em1: if r < EXP_DIRECT_LIMIT { r.exp_m1() } else { f64::NAN } }
    }

    /// σ(x̂_0) = (e^{|x̂_0|} − 1)² (NaN for |x̂_0| ≥ [`EXP_DIRECT_LIMIT`]).
    #[inline(always)]
    pub(crate) fn sigma(self) -> f64 {
        self.em1 * self.em1
    }
}

/// What a cost evaluation keeps of one stage i for the solver's
/// derivatives (`fast::derivatives`) and its re-centering of the scale: the
/// norm and the scaled pair of [`scaled_exp`] at the scale h of the
/// evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct StageCache {
    /// r = |x̂_i|.
    pub(crate) r: f64,
    /// (e^r − 1)·e^{−h}.
    pub(crate) em1: f64,
    /// e^r·e^{−h}.
    pub(crate) exp: f64,
}

/// Σ_i û_iᵀRû_i over the stage-major sequence `u` (κm = `p` inputs a stage),
/// R row-major: the input part of J, summed in the order the cost sums it.
#[inline(always)]
pub(crate) fn input_sum(p: usize, u: &[f64], r_w: &[f64]) -> f64 {
    let mut input = 0.0;
    for ui in u.chunks_exact(p) {
        for (uj, row) in ui.iter().zip(r_w.chunks_exact(p)) {
            input += uj * row.iter().zip(ui).map(|(r, v)| r * v).sum::<f64>();
        }
    }
    input
}

/// P_N(x, Â, B̂) of eq. `MPCProblem` (docs/spec.md §4) without its initial state:
///
/// ```text
/// min_{û_0..û_{N−1}} Σ_{i=0}^{N−1} [Qσ(x̂_i) + û_iᵀRû_i] + Qσ(x̂_N)
///   s.t. x̂_0 = x,  x̂_{i+1} = Â^κ x̂_i + R_κ(Â,B̂) û_i,  ‖û_i‖∞ ≤ u_max − C,
/// ```
///
/// together with the saturated deadbeat law of the same estimate, whose
/// N-step rollout gives Y_DB (eq. `eq:Y2hat`) and a feasible starting point.
/// Inputs are stage-major: û = [û_0; û_1; …], each of length κm.
///
/// [`set_model`](Self::set_model) replaces the estimate in place; after
/// construction it allocates nothing.
#[derive(Debug, Clone)]
pub struct MpcProblem {
    cost: MpcCost,
    n: usize,
    p: usize,
    /// The lifted estimate (Â^κ, R_κ(Â,B̂), R_κ(Â,I)).
    lifted: Lifted,
    /// The last rollout of [`deadbeat_cost_kept`](Self::deadbeat_cost_kept).
    pub(crate) kept: DeadbeatRollout,
    /// Â^κ (n × n).
    pub(crate) a_bar: RowMajor,
    /// R_κ(Â,B̂) (n × κm).
    pub(crate) r_bar: RowMajor,
    /// R (κm × κm).
    pub(crate) r_w: RowMajor,
    deadbeat: DeadbeatLaw,
}

/// The N-step deadbeat rollout at one state x̄ and its cost: what Y_DB
/// (eq. `eq:Y2hat`) is computed from, and the fast solver's deadbeat
/// starting point. [`MpcProblem::deadbeat_cost_kept`] keeps it in the
/// problem until the next [`MpcProblem::set_model`], so that a solve at the
/// same x̄ starts from it instead of rolling the deadbeat law out again.
#[derive(Debug, Clone, Default)]
pub(crate) struct DeadbeatRollout {
    /// The state it starts from (compared bit for bit).
    pub(crate) x0: Vec<f64>,
    /// The deadbeat inputs û_i = π_DB(x̂_i) (N·κm) and the trajectory x̂_i
    /// ((N+1)·n).
    pub(crate) u: Vec<f64>,
    pub(crate) xs: Vec<f64>,
    /// The cost's stage cache (N+1 stages, see `scaled_cost_cached`).
    pub(crate) sc: Vec<StageCache>,
    /// h = max_i |x̂_i| and the scaled cost J̃ = e^{−2h}J/Q at that scale.
    pub(crate) h: f64,
    pub(crate) jt: f64,
    /// |x̂_0| and e^{|x̂_0|} − 1 (the solver at the same x̄ reuses them).
    pub(crate) first: FirstStage,
    /// Whether the fields describe the current model.
    pub(crate) valid: bool,
}

impl DeadbeatRollout {
    fn fit(&mut self, n: usize, p: usize, horizon: usize) {
        self.x0.resize(n, 0.0);
        self.u.resize(horizon * p, 0.0);
        self.xs.resize((horizon + 1) * n, 0.0);
        self.sc.resize(horizon + 1, StageCache::default());
    }

    /// ln Y_DB.
    fn log_value(&self, cost: &MpcCost) -> f64 {
        Scale::new(self.h, cost).log_of(self.jt)
    }
}

/// The largest |x̂_i| of a trajectory ((N+1)·n, stage-major); the same
/// number the rollouts return.
#[inline(always)]
pub(crate) fn max_stage_norm(xs: &[f64], n: usize) -> f64 {
    xs.chunks_exact(n).map(norm2_unscaled).fold(0.0, f64::max)
}

impl MpcProblem {
    /// The problem for the estimate (Â, B̂) lifted over κ steps. `cost.r()`
    /// must be κm × κm.
    pub fn new(a_hat: MatRef<'_, f64>, b_hat: MatRef<'_, f64>, kappa: usize, cost: MpcCost) -> Result<Self> {
        let lifted = Lifted::new(a_hat, b_hat, kappa)?;
        Self::from_lifted(&lifted, cost)
    }

    /// The problem for an estimate given as plain row-major slices, for
    /// callers without faer (e.g. on a `no_std` target): `a_hat` is n × n
    /// and `b_hat` n × m (`a_hat[i * n + j]` = Â_ij). Build R with
    /// [`lbmpc_plant::matrix::mat_from_slice`].
    ///
    /// # Example
    /// ```
    /// use lbmpc_mpc::{FastSolver, MpcCost, MpcProblem};
    /// use lbmpc_plant::matrix::mat_from_slice;
    /// let c = core::f64::consts::FRAC_1_SQRT_2;
    /// let r = mat_from_slice("R", 2, 2, &[0.1, 0.0, 0.0, 0.1]).unwrap();
    /// let cost = MpcCost::builder(r).build().unwrap();
    /// let problem = MpcProblem::from_slices(2, &[c, c, -c, c], &[1.0, 0.2, -0.3, 1.0], 1, cost).unwrap();
    /// let mut solver = FastSolver::default();
    /// assert!(solver.solve(&problem, &[0.5, -0.3]).unwrap().status.is_ok());
    /// ```
    pub fn from_slices(n: usize, a_hat: &[f64], b_hat: &[f64], kappa: usize, cost: MpcCost) -> Result<Self> {
        if n == 0 || b_hat.len() % n != 0 {
            return Err(MpcError::Input(lbmpc_plant::InputError::Shape {
                what: "B̂".into(),
                expected: format!("n × m = a multiple of n = {n} entries, row-major"),
                got: format!("{} entries", b_hat.len()),
            }));
        }
        let a = mat_from_slice("Â", n, n, a_hat)?;
        let b = mat_from_slice("B̂", n, b_hat.len() / n, b_hat)?;
        Self::new(a.as_ref(), b.as_ref(), kappa, cost)
    }

    /// The problem for an already lifted model. Errors if the lifted model
    /// is not finite (a finite but extreme estimate whose powers Â^κ or
    /// R_κ(Â,B̂) overflow f64: there is no problem to pose).
    pub fn from_lifted(lifted: &Lifted, cost: MpcCost) -> Result<Self> {
        check_finite_mat("the lifted estimate Â^κ", lifted.a_pow())?;
        check_finite_mat("the lifted estimate R_κ(Â,B̂)", lifted.r_b())?;
        let n = lifted.a_pow().nrows();
        let p = lifted.r_b().ncols();
        if cost.r().nrows() != p {
            return Err(MpcError::Input(lbmpc_plant::InputError::Shape {
                what: "R".into(),
                expected: format!("{p}×{p} (κm × κm, it weights the lifted input)"),
                got: format!("{}×{}", cost.r().nrows(), cost.r().ncols()),
            }));
        }
        let deadbeat = DeadbeatLaw::new(lifted, cost.bound())?;
        Ok(Self {
            n,
            p,
            a_bar: RowMajor::from_mat(lifted.a_pow()),
            r_bar: RowMajor::from_mat(lifted.r_b()),
            r_w: RowMajor::from_mat(cost.r()),
            lifted: lifted.clone(),
            kept: DeadbeatRollout::default(),
            deadbeat,
            cost,
        })
    }

    /// Replaces the model by a new estimate (same n, m, κ), keeping the cost.
    /// Re-lifts, refreshes the deadbeat gain and the solver's copies in
    /// place: no allocation. On error the problem is unchanged.
    pub fn set_model(&mut self, a_hat: MatRef<'_, f64>, b_hat: MatRef<'_, f64>) -> Result<()> {
        self.lifted.set_model(a_hat, b_hat)?;
        self.kept.valid = false;
        self.deadbeat.set_model(&self.lifted)?;
        self.a_bar.copy_from_mat(self.lifted.a_pow());
        self.r_bar.copy_from_mat(self.lifted.r_b());
        Ok(())
    }

    /// The lifted estimate (Â^κ, R_κ(Â,B̂), R_κ(Â,I)) of the current model.
    pub fn lifted(&self) -> &Lifted {
        &self.lifted
    }

    /// The weights.
    pub fn cost(&self) -> &MpcCost {
        &self.cost
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Lifted input dimension κm.
    pub fn input_dim(&self) -> usize {
        self.p
    }

    /// κ.
    pub fn kappa(&self) -> usize {
        self.lifted.kappa()
    }

    /// N.
    pub fn horizon(&self) -> usize {
        self.cost.horizon()
    }

    /// The deadbeat law of this estimate.
    pub fn deadbeat(&self) -> &DeadbeatLaw {
        &self.deadbeat
    }

    /// The run-time dimensions of this problem.
    pub(crate) fn dims(&self) -> Dynamic {
        Dynamic { n: self.n, p: self.p, horizon: self.horizon() }
    }

    pub(crate) fn check_state(&self, x0: &[f64]) -> Result<()> {
        check_len("x", x0, self.n)?;
        check_finite_vec("x", x0)?;
        Ok(())
    }

    /// The exact lower bound Y_MPC(x) ≥ Qσ(x) (docs/spec.md §4, §5): the i = 0 term.
    /// A caller comparing Y_MPC against c_MPC can skip the solve when this is
    /// already ≥ c_MPC.
    pub fn lower_bound(&self, x0: &[f64]) -> Result<CostValue> {
        self.check_state(x0)?;
        Ok(CostValue { log_value: self.cost.q().ln() + crate::cost::ln_sigma(x0) })
    }

    /// Rolls the estimated model out from `x0` under `u` (N·κm) into `xs`
    /// ((N+1)·n); returns the largest |x̂_i|.
    #[inline(always)]
    pub(crate) fn rollout<D: Dims>(&self, d: D, x0: &[f64], u: &[f64], xs: &mut [f64]) -> f64 {
        let (n, p) = (d.n(), d.p());
        xs[..n].copy_from_slice(x0);
        let mut r_max = norm2_unscaled(x0);
        for i in 0..d.horizon() {
            let (head, tail) = xs.split_at_mut((i + 1) * n);
            let next = &mut tail[..n];
            mat_vec(&self.a_bar, n, n, &head[i * n..], next);
            mat_vec_add(&self.r_bar, n, p, &u[i * p..(i + 1) * p], next);
            r_max = r_max.max(norm2_unscaled(next));
        }
        r_max
    }

    /// J̃ = e^{−2h}·J(u)/Q for a rolled-out trajectory: the objective scaled
    /// so that it is O(1) when h ≈ max|x̂_i| (see [`Scale`]).
    #[inline(always)]
    pub(crate) fn scaled_cost<D: Dims>(&self, d: D, xs: &[f64], u: &[f64], scale: Scale) -> f64 {
        self.scaled_cost_cached(d, xs, u, scale, FirstStage::of(&xs[..d.n()]), None)
    }

    /// [`scaled_cost`](Self::scaled_cost) with the stage-0 quantities
    /// `first` of x̂_0 = `xs[..n]` already computed, that also stores the
    /// [`StageCache`] of every stage 0..=N in `cache` (N + 1 entries) for the
    /// solver's derivatives.
    #[inline(always)]
    pub(crate) fn scaled_cost_cached<D: Dims>(
        &self,
        d: D,
        xs: &[f64],
        u: &[f64],
        scale: Scale,
        first: FirstStage,
        mut cache: Option<&mut [StageCache]>,
    ) -> f64 {
        let (n, p, nh) = (d.n(), d.p(), d.horizon());
        let (xs, u, r_w) = (&xs[n..(nh + 1) * n], &u[..nh * p], &self.r_w[..p * p]);
        let (a, b) = scaled_exp_with(first.r, first.em1, scale.h, scale.eh);
        if let Some(c) = cache.as_deref_mut() {
            c[0] = StageCache { r: first.r, em1: a, exp: b };
        }
        // 0 + a² = a² (a² ≥ 0): the sum of the stages in order, as ever.
        let mut state = a * a;
        for (i, x) in (1..).zip(xs.chunks_exact(n)) {
            let r = norm2_unscaled(x);
            let (a, b) = scaled_exp(r, scale.h, scale.eh);
            if let Some(c) = cache.as_deref_mut() {
                c[i] = StageCache { r, em1: a, exp: b };
            }
            state += a * a;
        }
        state + scale.e2h * input_sum(p, u, r_w)
    }

    /// ln J(u) with the trajectory in `xs` (+∞ if the rollout overflows).
    #[inline(always)]
    pub(crate) fn log_cost_with<D: Dims>(&self, d: D, x0: &[f64], u: &[f64], xs: &mut [f64]) -> f64 {
        let scale = Scale::new(self.rollout(d, x0, u, xs), &self.cost);
        scale.log_of(self.scaled_cost(d, xs, u, scale))
    }

    /// The cost J(u) = Σ ℓ(x̂_i, û_i) + ℓ_f(x̂_N) of an input sequence (N·κm,
    /// stage-major) from `x0`, in log form. `u` need not be feasible.
    pub fn cost_of(&self, x0: &[f64], u: &[f64]) -> Result<CostValue> {
        self.check_state(x0)?;
        check_len("u", u, self.horizon() * self.p)?;
        check_finite_vec("u", u)?;
        let mut xs = vec![0.0; (self.horizon() + 1) * self.n];
        Ok(CostValue { log_value: self.log_cost_with(self.dims(), x0, u, &mut xs) })
    }

    /// The deadbeat input sequence: û_i = π_DB(x̂_i) along the estimated
    /// model, written into `u` (N·κm), the trajectory into `xs` ((N+1)·n).
    #[inline(always)]
    pub(crate) fn deadbeat_rollout<D: Dims>(&self, d: D, x0: &[f64], u: &mut [f64], xs: &mut [f64]) {
        xs[..d.n()].copy_from_slice(x0);
        for i in 0..d.horizon() {
            self.deadbeat_stage(d, i, u, xs);
        }
    }

    /// Stage i of [`deadbeat_rollout`](Self::deadbeat_rollout): û_i = π_DB(x̂_i)
    /// and x̂_{i+1} = Āx̂_i + R̄û_i, from x̂_i in `xs`.
    #[inline(always)]
    pub(crate) fn deadbeat_stage<D: Dims>(&self, d: D, i: usize, u: &mut [f64], xs: &mut [f64]) {
        let (n, p) = (d.n(), d.p());
        let (head, tail) = xs.split_at_mut((i + 1) * n);
        let xi = &head[i * n..];
        let ui = &mut u[i * p..(i + 1) * p];
        self.deadbeat.input_unchecked(xi, ui);
        if ui.iter().any(|v| !v.is_finite()) {
            // The predicted state overflowed (a wildly wrong estimate):
            // keep the sequence feasible; the cost is then +∞.
            ui.fill(0.0);
        }
        mat_vec(&self.a_bar, n, n, xi, &mut tail[..n]);
        mat_vec_add(&self.r_bar, n, p, ui, &mut tail[..n]);
    }

    /// The deadbeat input sequence from `x0` (N·κm, stage-major).
    pub fn deadbeat_sequence(&self, x0: &[f64]) -> Result<Vec<f64>> {
        self.check_state(x0)?;
        let mut u = vec![0.0; self.horizon() * self.p];
        let mut xs = vec![0.0; (self.horizon() + 1) * self.n];
        self.deadbeat_rollout(self.dims(), x0, &mut u, &mut xs);
        Ok(u)
    }

    /// Y_DB(θ̂, x) (eq. `eq:Y2hat`): the MPC cost along the N-step rollout of
    /// π_DB under the estimated lifted model. Always Y_MPC ≤ Y_DB.
    /// An overflowing rollout (wildly wrong estimate) has Y_DB = +∞.
    ///
    /// Allocates the rollout; a controller calls
    /// [`deadbeat_cost_kept`](Self::deadbeat_cost_kept), which does not.
    pub fn deadbeat_cost(&self, x0: &[f64]) -> Result<CostValue> {
        self.check_state(x0)?;
        let mut rollout = DeadbeatRollout::default();
        self.deadbeat_into(x0, &mut rollout);
        Ok(CostValue { log_value: rollout.log_value(&self.cost) })
    }

    /// [`deadbeat_cost`](Self::deadbeat_cost) in the problem's own buffers
    /// (no allocation after the first call), keeping the rollout until the
    /// next [`set_model`](Self::set_model): a [`FastSolver`](crate::FastSolver)
    /// solve at the same `x0` then starts from it instead of rolling the
    /// deadbeat law out again — the same numbers, so the solve's result is
    /// bit for bit the one without it — and
    /// [`kept_deadbeat_inputs`](Self::kept_deadbeat_inputs) returns its
    /// inputs. Algorithm 1 needs Y_DB at every decision and solves at the
    /// same state in about half of them.
    pub fn deadbeat_cost_kept(&mut self, x0: &[f64]) -> Result<CostValue> {
        self.check_state(x0)?;
        let mut rollout = core::mem::take(&mut self.kept);
        self.deadbeat_into(x0, &mut rollout);
        let log_value = rollout.log_value(&self.cost);
        self.kept = rollout;
        Ok(CostValue { log_value })
    }

    /// The deadbeat input sequence û_i = π_DB(x̂_i) (N·κm, stage-major) of
    /// the last [`deadbeat_cost_kept`](Self::deadbeat_cost_kept) if it was
    /// at `x0` (bit for bit) for the current model; its first block is
    /// π_DB(x0).
    pub fn kept_deadbeat_inputs(&self, x0: &[f64]) -> Option<&[f64]> {
        self.kept_at(x0).map(|r| &r.u[..])
    }

    /// The kept rollout if it is valid and starts at `x0`.
    #[inline(always)]
    pub(crate) fn kept_at(&self, x0: &[f64]) -> Option<&DeadbeatRollout> {
        let r = &self.kept;
        let same = r.valid && r.x0.len() == x0.len() && r.x0.iter().zip(x0).all(|(a, b)| a.to_bits() == b.to_bits());
        same.then_some(r)
    }

    /// The deadbeat rollout from `x0` (finite, of length n) into `out`, with
    /// its scale and scaled cost and the cost's stage cache.
    fn deadbeat_into(&self, x0: &[f64], out: &mut DeadbeatRollout) {
        self.deadbeat_into_on(x0, out, Isa::detect());
    }

    /// [`deadbeat_into`](Self::deadbeat_into) compiled for `isa` (the same
    /// bits on each, see [`crate::isa`]).
    #[inline(always)]
    pub(crate) fn deadbeat_into_on(&self, x0: &[f64], out: &mut DeadbeatRollout, isa: Isa) {
        match isa {
            Isa::Baseline => with_dims!(self.dims(), |d| self.deadbeat_into_dims(d, x0, out)),
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            // SAFETY: an `Isa::Avx2` holds the proof (made only by
            // `Isa::detect`) that this CPU has AVX2.
            #[allow(unsafe_code)]
            Isa::Avx2(_) => with_dims!(self.dims(), |d| unsafe { self.deadbeat_into_avx2(d, x0, out) }),
        }
    }

    /// [`deadbeat_into_dims`](Self::deadbeat_into_dims) compiled with AVX2
    /// enabled.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn deadbeat_into_avx2<D: Dims>(&self, d: D, x0: &[f64], out: &mut DeadbeatRollout) {
        self.deadbeat_into_dims(d, x0, out);
    }

    #[inline(always)]
    fn deadbeat_into_dims<D: Dims>(&self, d: D, x0: &[f64], out: &mut DeadbeatRollout) {
        let (n, p) = (d.n(), d.p());
        out.fit(n, p, self.horizon());
        out.x0.copy_from_slice(x0);
        self.deadbeat_rollout(d, x0, &mut out.u, &mut out.xs);
        out.h = max_stage_norm(&out.xs, n);
        out.first = FirstStage::of(x0);
        out.jt =
            self.scaled_cost_cached(d, &out.xs, &out.u, Scale::new(out.h, &self.cost), out.first, Some(&mut out.sc));
        out.valid = true;
    }
}
