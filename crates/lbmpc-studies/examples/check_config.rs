//! Runs the numerical verification on one of the shipped configurations
//! (built by hand here; the CLI reads them from `configs/*.toml`) and prints
//! the report as JSON:
//!
//! `cargo run --release -p lbmpc-studies --example check_config -- [paper|integrator|rotation3|heavy_tail] [samples] [seed]`

use std::time::Instant;

use faer::Mat;
use lbmpc_bounds::{CheckSettings, TheoremInputs};
use lbmpc_plant::{NoiseModel, mat_from_rows};
use lbmpc_studies::theorem::run_checks;

fn config(name: &str) -> Result<(TheoremInputs, Vec<f64>), Box<dyn std::error::Error>> {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let rotation = mat_from_rows("A", &[vec![c, c], vec![-c, c]])?;
    let paper_b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]])?;
    let diag = |n: usize, v: f64| Mat::from_fn(n, n, |i, j| if i == j { v } else { 0.0 });
    let base = |a: Mat<f64>, b: Mat<f64>, kappa: usize, noise: NoiseModel| {
        let km = kappa * b.ncols();
        TheoremInputs {
            a,
            b,
            kappa,
            u_max: 6.0,
            c: 3.0,
            q: 1.0,
            r: diag(km, 0.1),
            horizon: 5,
            c_mpc: 200.0,
            c_db: 100.0,
            c3: 50.0,
            noise,
            xi: None,
        }
    };
    Ok(match name {
        "paper" => (base(rotation, paper_b, 1, NoiseModel::gaussian(vec![1.0; 2])?), vec![20.0, -20.0]),
        "integrator" => (base(diag(1, 1.0), diag(1, 1.0), 1, NoiseModel::gaussian(vec![1.0])?), vec![20.0]),
        "rotation3" => {
            let a = mat_from_rows("A", &[vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0]])?;
            let b = mat_from_rows("B", &[vec![0.0], vec![0.0], vec![1.0]])?;
            (base(a, b, 3, NoiseModel::gaussian(vec![1.0; 3])?), vec![10.0, -10.0, 5.0])
        }
        "heavy_tail" => (base(rotation, paper_b, 1, NoiseModel::student_t(3.0, vec![1.0; 2])?), vec![20.0, -20.0]),
        other => return Err(format!("unknown config {other:?}").into()),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper".into());
    let defaults = CheckSettings::default();
    let samples = args.next().map(|s| s.parse()).transpose()?.unwrap_or(defaults.samples);
    let seed = args.next().map(|s| s.parse()).transpose()?.unwrap_or(defaults.seed);
    let (inputs, x0) = config(&name)?;
    // ψ = 0.1, Â0 = I, B̂0 = 0 are the defaults of CheckSettings and of the configs.
    let settings = CheckSettings { samples, seed, x0: Some(x0), ..defaults };
    let start = Instant::now();
    let report = run_checks(&inputs, &settings)?;
    println!("{}", serde_json::to_string_pretty(&report)?);
    eprintln!("run_checks({name}): {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}
