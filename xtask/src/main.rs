//! Project automation for lbmpc (matklad's xtask pattern): `cargo xtask`.
//!
//! Without arguments it prints the list of tasks.

use std::process::ExitCode;

const HELP: &str = "\
cargo xtask <TASK>

Tasks:
  help        print this message
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            ExitCode::SUCCESS
        }
        Some(other) => {
            eprintln!("unknown task {other:?}\n\n{HELP}");
            ExitCode::FAILURE
        }
    }
}
