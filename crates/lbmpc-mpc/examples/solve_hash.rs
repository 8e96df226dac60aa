//! Warm-started solves of the paper problem along the states of the
//! `paper_closed_loop` bench, with a hash of every result's bits: the tool
//! behind docs/performance.md's "The paper solve, second pass".
//!
//! ```sh
//! cargo run --release -p lbmpc-mpc --example solve_hash -- 20000
//! # instructions per solve: the run's total / 20000, the loop alone
//! valgrind --tool=callgrind --toggle-collect='solve_hash::run' \
//!     target/release/examples/solve_hash 20000
//! ```
//!
//! The same hash from two builds means the solver returned the same inputs,
//! values and iteration counts, bit for bit, on all these states.

use lbmpc_mpc::{FastSolver, MpcProblem, MpcSolver};
use std::hint::black_box;

#[path = "../benches/common/mod.rs"]
mod common;
use common::{closed_loop_states, paper_problem};

/// `count` solves cycling through `states`; the hash of their results.
#[inline(never)]
fn run(solver: &mut FastSolver, problem: &MpcProblem, states: &[[f64; 2]], count: usize) -> u64 {
    let mut hash: u64 = 0;
    for k in 0..count {
        let info = solver.solve(problem, black_box(&states[k % states.len()])).expect("finite state");
        hash = hash.rotate_left(5) ^ info.log_value.to_bits() ^ (info.iterations as u64);
        for v in solver.inputs() {
            hash = hash.wrapping_mul(0x100_0000_01b3) ^ v.to_bits();
        }
    }
    hash
}

fn main() {
    let count = match std::env::args().nth(1).map(|s| s.parse::<usize>()) {
        None => 20_000,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("usage: solve_hash [SOLVES ≥ 1]");
            std::process::exit(2);
        }
    };
    let problem = paper_problem();
    let states = closed_loop_states(&problem, 2000);
    let mut solver = FastSolver::default();
    println!("{count} solves, hash {:016x}", run(&mut solver, &problem, &states, count));
}
