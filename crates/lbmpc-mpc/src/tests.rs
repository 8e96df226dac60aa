use faer::Mat;

use crate::{ClarabelSolver, FastSolver, MpcCost, MpcProblem, MpcSolver, SolveStatus};

pub(crate) fn paper_problem(horizon: usize) -> MpcProblem {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
    let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::new(1.0, r, horizon, 3.0).unwrap()).unwrap()
}

#[test]
fn paper_values_small_state() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    let info = fast.solve(&problem, &[0.5, -0.3]).unwrap();
    let mut cl = ClarabelSolver::default();
    let ci = cl.solve(&problem, &[0.5, -0.3]).unwrap();
    eprintln!("fast {info:?} {:?}\nclarabel {ci:?} {:?}", fast.inputs(), cl.inputs());
    assert_eq!(info.status, SolveStatus::Solved);
    assert!((info.value() - 0.654535412).abs() < 1e-9, "{}", info.value());
    assert!((fast.inputs()[0] + 0.225499).abs() < 1e-6);
    assert!((fast.inputs()[1] - 0.457146).abs() < 1e-6);
}

#[test]
fn paper_values_large_state() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    let info = fast.solve(&problem, &[20.0, -20.0]).unwrap();
    let mut cl = ClarabelSolver::default();
    let ci = cl.solve(&problem, &[20.0, -20.0]).unwrap();
    eprintln!(
        "fast {info:?} {} {:?}\nclarabel {ci:?} {:?} {:?}",
        info.value(),
        fast.inputs(),
        cl.inputs(),
        cl.last_status
    );
    assert!((info.value() / 3.69514163e24 - 1.0).abs() < 1e-8, "{}", info.value());
}
