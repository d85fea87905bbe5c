//! The `robodraw` command line.
//!
//! Exit codes: 0 ok, 1 a stage failed, 2 a bad job file or bad usage, 3 the
//! environment (the cache or an output folder cannot be used). Human
//! progress goes to stderr (hidden when stderr is not a terminal); `--json`
//! writes JSON lines to stdout.

mod cli;
mod pad;
mod robot_cmd;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::main()
}
