//! Lemma `lemma_BMSB`: a Monte Carlo estimate of p_PE for a given c_PE,
//!
//! $$p_{\mathrm{PE}} \approx \min_{x,\zeta,s,\theta}\ \mathbb{P}\big(|\zeta^\top[(x+w);(\pi_s(x+w,\theta)+v)]|^2 \ge c_{\mathrm{PE}}\big),$$
//!
//! with $w \sim w_t$ (one step of the noise, n components), $v \sim U([-C,C]^{\kappa m})$,
//! $\zeta \in \mathcal{S}^{n+\kappa m-1}$, $s \in \{\mathrm{MPC}, \mathrm{DB}\}$ and θ
//! arbitrary. The minimum runs over sampled cases: every state of the
//! configured scales, both modes, θ cycling through θ*, θ̂_0, and θ* plus a
//! random perturbation of spectral norm 0.1 and 1, and five direction
//! families per case — uniform on the sphere, state-only $[a; 0]$,
//! input-only $[0; b]$, and two *adversarial* ones $\zeta \propto [J^\top b; b]$
//! with $J = \partial\pi_s/\partial x$ (central differences), which cancel
//! the first-order effect of w: b the top left singular vector of J, and b a
//! random unit vector orthogonal to $\pi_s(x,\theta)$.
//!
//! The sample minimum of many noisy frequencies is biased low, and a finite
//! search is biased high relative to the true infimum; the worst case found
//! is therefore re-estimated with 4× as many independent draws, and the
//! reported $\hat p_{\mathrm{PE}}$ is the smaller of the two numbers.

use faer::Mat;
use lbmpc_deadbeat::DeadbeatLaw;
use lbmpc_mpc::{FastSolver, MpcProblem, MpcSolver};
use lbmpc_plant::Noise;
use lbmpc_plant::matrix::{norm2, singular_values};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use serde_json::Value;

use crate::check::model::{Mode, TrueModel};
use crate::check::report::{CheckItem, Verdict, Worst, context, num};
use crate::check::sampling::{item, perturbation, sample_seed, states, unit_vector};
use crate::check::settings::CheckSettings;
use crate::error::Result;

/// Where the (c_PE, p_PE) pair used by the estimation-bound check came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PeSource {
    /// Both given in [`CheckSettings`].
    Settings,
    /// c_PE given, p_PE estimated (item `bmsb`).
    EstimatedP,
    /// c_PE chosen on the grid and p_PE estimated (item `bmsb`).
    Estimated,
}

/// The excitation constants of Lemma `lemma_BMSB` as used downstream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeConstants {
    /// c_PE.
    pub c_pe: f64,
    /// p_PE (0 if none was observed).
    pub p_pe: f64,
    /// Their origin.
    pub source: PeSource,
}

const THETA_KINDS: [&str; 4] = ["theta_star", "theta_0", "theta_star_plus_0.1", "theta_star_plus_1"];
const ZETA_KINDS: [&str; 5] = ["uniform", "state_only", "input_only", "adversarial_top", "adversarial_orthogonal"];

/// π_s(·, θ) for one (mode, θ): the deadbeat law or an MPC solve.
struct Law {
    mode: Mode,
    deadbeat: DeadbeatLaw,
    problem: MpcProblem,
    solver: FastSolver,
    failures: usize,
}

impl Law {
    fn eval(&mut self, y: &[f64], u: &mut [f64]) -> Result<()> {
        match self.mode {
            Mode::Deadbeat => self.deadbeat.input_unchecked(y, u),
            Mode::Mpc => {
                let info = self.solver.solve(&self.problem, y)?;
                self.failures += usize::from(!info.status.is_ok());
                u.copy_from_slice(self.solver.first_input(&self.problem));
            }
        }
        Ok(())
    }
}

/// One case: a state, a law and its directions.
struct Case {
    state_index: usize,
    state_seed: u64,
    x: Vec<f64>,
    mode: Mode,
    theta_kind: usize,
    theta: Mat<f64>,
    zetas: Vec<(usize, Vec<f64>)>,
}

/// Counts of $|\zeta^\top z|^2 \ge c_k$ for each direction and level, from `draws` draws.
fn frequencies(
    law: &mut Law,
    model: &TrueModel<'_>,
    case: &Case,
    levels: &[f64],
    draws: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Vec<usize>>> {
    let (n, km) = (model.n(), model.input_dim());
    let c = model.inputs.c;
    let (mut w, mut y, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; km]);
    let mut z = vec![0.0; n + km];
    let mut counts = vec![vec![0usize; levels.len()]; case.zetas.len()];
    law.solver.reset();
    for _ in 0..draws {
        model.inputs.noise.sample(rng, &mut w);
        for i in 0..n {
            y[i] = case.x[i] + w[i];
        }
        law.eval(&y, &mut u)?;
        z[..n].copy_from_slice(&y);
        for j in 0..km {
            z[n + j] = u[j] + c * (2.0 * rng.random::<f64>() - 1.0);
        }
        for (counts, (_, zeta)) in counts.iter_mut().zip(&case.zetas) {
            let p: f64 = zeta.iter().zip(&z).map(|(a, b)| a * b).sum();
            for (cnt, &level) in counts.iter_mut().zip(levels) {
                *cnt += usize::from(p * p >= level);
            }
        }
    }
    Ok(counts)
}

/// The directions of a case (see the module docs).
fn directions(law: &mut Law, x: &[f64], km: usize, rng: &mut ChaCha8Rng) -> Result<Vec<(usize, Vec<f64>)>> {
    let n = x.len();
    let join = |a: &[f64], b: &[f64]| -> Vec<f64> {
        let v: Vec<f64> = a.iter().chain(b).copied().collect();
        let s = norm2(&v);
        v.into_iter().map(|e| e / s).collect()
    };
    let mut out = vec![(0, unit_vector(rng, n + km))];
    out.push((1, join(&unit_vector(rng, n), &vec![0.0; km])));
    out.push((2, join(&vec![0.0; n], &unit_vector(rng, km))));

    // J = ∂π/∂x by central differences (κm × n, column j = ∂π/∂x_j).
    let h = 1e-6 * norm2(x).max(1.0);
    let (mut up, mut dn, mut y) = (vec![0.0; km], vec![0.0; km], x.to_vec());
    law.solver.reset();
    let mut jac = Mat::<f64>::zeros(km, n);
    for j in 0..n {
        y[j] = x[j] + h;
        law.eval(&y, &mut up)?;
        y[j] = x[j] - h;
        law.eval(&y, &mut dn)?;
        y[j] = x[j];
        for i in 0..km {
            jac[(i, j)] = (up[i] - dn[i]) / (2.0 * h);
        }
    }
    let jt_b = |b: &[f64]| -> Vec<f64> { (0..n).map(|j| (0..km).map(|i| jac[(i, j)] * b[i]).sum()).collect() };
    // b = top left singular vector of J (maximizes |Jᵀb|); fall back to a random b if J = 0.
    let top = if singular_values(jac.as_ref()).first().copied().unwrap_or(0.0) > 0.0 {
        jac.thin_svd().ok().map(|svd| (0..km).map(|i| svd.U()[(i, 0)]).collect::<Vec<f64>>())
    } else {
        None
    };
    let b = top.unwrap_or_else(|| unit_vector(rng, km));
    out.push((3, join(&jt_b(&b), &b)));
    if km >= 2 {
        let mut pi = vec![0.0; km];
        law.solver.reset();
        law.eval(x, &mut pi)?;
        let mut b = unit_vector(rng, km);
        let pn = norm2(&pi);
        if pn > 0.0 {
            let d: f64 = b.iter().zip(&pi).map(|(a, c)| a * c).sum::<f64>() / (pn * pn);
            b.iter_mut().zip(&pi).for_each(|(bi, pi)| *bi -= d * pi);
            let bn = norm2(&b);
            if bn > 1e-12 {
                b.iter_mut().for_each(|bi| *bi /= bn);
                out.push((4, join(&jt_b(&b), &b)));
            }
        }
    }
    Ok(out)
}

/// The grid of c_PE levels (or the given one).
fn levels(model: &TrueModel<'_>, settings: &CheckSettings) -> Vec<f64> {
    if let Some(c) = settings.c_pe {
        return vec![c];
    }
    let min_var = model.inputs.noise.covariance_diag().into_iter().fold(f64::INFINITY, f64::min);
    let c = model.inputs.c;
    let c0 = if min_var.is_finite() { min_var.max(c * c / 3.0) } else { c * c / 3.0 };
    (-16..=4).map(|k| c0 * 2f64.powi(k)).collect()
}

/// Item `bmsb`, and the (c_PE, p_PE) it supports.
pub(crate) fn check_bmsb(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<(CheckItem, PeConstants)> {
    let (n, nm, km) = (model.n(), model.n() + model.inputs.m(), model.input_dim());
    let (a0, b0) = settings.theta0(model.inputs)?;
    let theta_star =
        Mat::from_fn(n, nm, |i, j| if j < n { model.inputs.a[(i, j)] } else { model.inputs.b[(i, j - n)] });
    let theta0 = Mat::from_fn(n, nm, |i, j| if j < n { a0[(i, j)] } else { b0[(i, j - n)] });
    let levels = levels(model, settings);
    let draws = settings.bmsb_draws;
    let mut law = Law {
        mode: Mode::Deadbeat,
        deadbeat: model.deadbeat.clone(),
        problem: MpcProblem::from_lifted(&model.lifted, model.cost()?)?,
        solver: FastSolver::default(),
        failures: 0,
    };
    let set_theta = |law: &mut Law, theta: &Mat<f64>| -> Result<()> {
        let (a, b) = (theta.as_ref().subcols(0, n), theta.as_ref().subcols(n, nm - n));
        law.deadbeat = DeadbeatLaw::from_model(a, b, model.inputs.kappa, model.radius)?;
        law.problem.set_model(a, b)?;
        Ok(())
    };

    // min over cases of the frequency, per level, and the case attaining it.
    let mut p_min = vec![f64::INFINITY; levels.len()];
    let mut arg: Vec<Option<(usize, usize)>> = vec![None; levels.len()];
    let mut cases: Vec<Case> = Vec::new();
    let mut evaluated = 0usize;
    for mut s in states(settings, item::BMSB, n) {
        for mode in [Mode::Deadbeat, Mode::Mpc] {
            let theta_kind = (s.index + usize::from(mode == Mode::Mpc)) % THETA_KINDS.len();
            let theta = match theta_kind {
                0 => theta_star.clone(),
                1 => theta0.clone(),
                k => {
                    let d = perturbation(&mut s.rng, n, nm, if k == 2 { 0.1 } else { 1.0 });
                    Mat::from_fn(n, nm, |i, j| theta_star[(i, j)] + d[(i, j)])
                }
            };
            law.mode = mode;
            set_theta(&mut law, &theta)?;
            let zetas = directions(&mut law, &s.x, km, &mut s.rng)?;
            let case =
                Case { state_index: s.index, state_seed: s.seed, x: s.x.clone(), mode, theta_kind, theta, zetas };
            let counts = frequencies(&mut law, model, &case, &levels, draws, &mut s.rng)?;
            let ci = cases.len();
            for (zi, counts) in counts.iter().enumerate() {
                evaluated += 1;
                for (k, &cnt) in counts.iter().enumerate() {
                    let f = cnt as f64 / draws as f64;
                    if f < p_min[k] {
                        p_min[k] = f;
                        arg[k] = Some((ci, zi));
                    }
                }
            }
            cases.push(case);
        }
    }

    // The level: given, or the grid point maximizing c·p̂(c).
    let k = if settings.c_pe.is_some() {
        0
    } else {
        (0..levels.len()).max_by(|&a, &b| (levels[a] * p_min[a]).total_cmp(&(levels[b] * p_min[b]))).unwrap_or(0)
    };
    let c_pe = levels[k];
    let (ci, zi) = arg[k].expect("at least one case");
    let case = &cases[ci];

    // Independent re-estimate of the worst case.
    let recheck_draws = 4 * draws;
    let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(settings.seed, item::BMSB_RECHECK, ci as u64));
    law.mode = case.mode;
    set_theta(&mut law, &case.theta)?;
    let single = Case { zetas: vec![case.zetas[zi].clone()], theta: case.theta.clone(), x: case.x.clone(), ..*case };
    let counts = frequencies(&mut law, model, &single, &[c_pe], recheck_draws, &mut rng)?;
    let p_recheck = counts[0][0] as f64 / recheck_draws as f64;
    let stderr = (p_recheck * (1.0 - p_recheck) / recheck_draws as f64).sqrt();
    let p_search = p_min[k];
    let p_est = p_search.min(p_recheck);

    let noise = &model.inputs.noise;
    let min_var = noise.covariance_diag().into_iter().fold(f64::INFINITY, f64::min);
    let assumption1 = noise.sub_gaussian_sigma().is_some() && min_var > 0.0;
    let (verdict, source, p_used) = match settings.p_pe {
        Some(p) => {
            let v = if !assumption1 {
                Verdict::NotApplicable
            } else if p_recheck >= p {
                Verdict::Holds
            } else {
                Verdict::Violated
            };
            (v, PeSource::Settings, p)
        }
        None => {
            let v = if assumption1 && p_est > 0.0 { Verdict::Holds } else { Verdict::NotApplicable };
            let src = if settings.c_pe.is_some() { PeSource::EstimatedP } else { PeSource::Estimated };
            (v, src, p_est)
        }
    };
    let (zeta_kind, zeta) = &case.zetas[zi];
    let worst = Worst {
        quantity: "P(|zeta^T [x + w; pi_s(x + w, theta) + v]|^2 >= c_PE) (independent re-estimate)".into(),
        value: p_recheck,
        bound: settings.p_pe,
        sample: case.state_index,
        sample_seed: case.state_seed,
        state: case.x.clone(),
        context: context([
            ("c_pe", num(c_pe)),
            ("p_search_min", num(p_search)),
            ("p_recheck", num(p_recheck)),
            ("p_recheck_stderr", num(stderr)),
            ("recheck_draws", num(recheck_draws as f64)),
            ("recheck_seed", Value::from(sample_seed(settings.seed, item::BMSB_RECHECK, ci as u64))),
            ("mode", Value::String(case.mode.as_str().into())),
            ("theta_kind", Value::String(THETA_KINDS[case.theta_kind].into())),
            ("zeta_kind", Value::String(ZETA_KINDS[*zeta_kind].into())),
            ("zeta", Value::Array(zeta.iter().map(|&v| num(v)).collect())),
            (
                "theta",
                Value::Array(
                    (0..n).map(|i| Value::Array((0..nm).map(|j| num(case.theta[(i, j)])).collect())).collect(),
                ),
            ),
        ]),
    };
    let c_text = match (settings.c_pe, settings.p_pe) {
        (Some(_), Some(p)) => format!("c_PE = {c_pe} and p_PE = {p} given"),
        (Some(_), None) => format!("c_PE = {c_pe} given, p_PE estimated"),
        _ => format!("c_PE = {c_pe:.6} chosen on the grid (max c p_hat(c)), p_PE estimated"),
    };
    let detail = format!(
        "{c_text}: worst case over {evaluated} (x, zeta, mode, theta) cases of {draws} draws each has frequency \
         {p_search:.4}; its independent re-estimate ({recheck_draws} draws) is {p_recheck:.4} +- {stderr:.4}; \
         p_PE estimate = {p_est:.4}{}{}",
        match settings.p_pe {
            Some(p) if p_recheck < p => format!(" < the given p_PE = {p}"),
            Some(p) => format!(" (given p_PE = {p}: the re-estimate is not below it)"),
            None if p_est > 0.0 => String::new(),
            None => ": no positive p_PE observed at this c_PE (choose a smaller c_PE)".into(),
        },
        if law.failures > 0 { format!("; {} MPC solves not certified optimal", law.failures) } else { String::new() }
    );
    let item = CheckItem {
        name: "bmsb".into(),
        label: "lemma_BMSB".into(),
        verdict,
        samples: evaluated * draws + recheck_draws,
        premise: format!(
            "Assumption 1: sub-Gaussian noise with min variance {min_var} > 0 ({})",
            if assumption1 { "holds" } else { "fails" }
        ),
        detail,
        worst: Some(worst),
    };
    Ok((item, PeConstants { c_pe, p_pe: p_used, source }))
}
