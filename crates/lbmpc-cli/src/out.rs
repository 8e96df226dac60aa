//! Standard output that a closed pipe does not turn into a panic.
//!
//! `println!` panics when stdout is a pipe whose reader has gone
//! (`lbmpc evaluate … | head -1`). [`out!`] and [`outln!`] write through
//! [`write_out`] instead: a broken pipe ends the process quietly with the
//! status a shell reports for SIGPIPE (141), as `cat` or `grep` end; output
//! folders are staged, so nothing half-written is left in their place.
//! Any other write error is reported once on stderr (exit status 2).

use std::io::{ErrorKind, Write};

/// The exit status of a process ended by SIGPIPE, as a shell reports it.
pub const BROKEN_PIPE_STATUS: i32 = 128 + 13;

/// Writes `args` to stdout; see the module docs for the errors.
pub fn write_out(args: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        if e.kind() == ErrorKind::BrokenPipe {
            std::process::exit(BROKEN_PIPE_STATUS);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(2);
    }
}

/// `print!` that ends quietly on a closed pipe.
macro_rules! out {
    ($($arg:tt)*) => { $crate::out::write_out(format_args!($($arg)*)) };
}

/// `println!` that ends quietly on a closed pipe.
macro_rules! outln {
    () => { $crate::out::write_out(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::out::write_out(format_args!("{}\n", format_args!($($arg)*))) };
}

pub(crate) use {out, outln};
