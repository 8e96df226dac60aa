//! The paper problem and the closed-loop states the `paper_closed_loop`
//! bench visits, shared with `examples/solve_hash.rs`.

use faer::Mat;
use lbmpc_mpc::{FastSolver, MpcCost, MpcProblem, MpcSolver};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The paper problem: n = m = 2, κ = 1, N = 5, box 3.
pub fn paper_problem() -> MpcProblem {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
    let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap())
        .unwrap()
}

/// A closed-loop trajectory of the paper system under MPC with N(0, 0.5²)
/// noise, restarted inside the ball whenever it leaves |x| ≤ 2.7.
pub fn closed_loop_states(problem: &MpcProblem, count: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let (a, b) = ([[c, c], [-c, c]], [[1.0, 0.2], [-0.3, 1.0]]);
    let mut solver = FastSolver::default();
    let mut x = [1.0, -1.0];
    let mut states = Vec::with_capacity(count);
    while states.len() < count {
        states.push(x);
        solver.solve(problem, &x).unwrap();
        let u = solver.first_input(problem).to_vec();
        let mut next = [0.0; 2];
        for (i, v) in next.iter_mut().enumerate() {
            let w: f64 = StandardNormal.sample(&mut rng);
            *v = a[i][0] * x[0] + a[i][1] * x[1] + b[i][0] * u[0] + b[i][1] * u[1] + 0.5 * w;
        }
        if next[0].hypot(next[1]) > 2.7 {
            next = [rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)];
        }
        x = next;
    }
    states
}
