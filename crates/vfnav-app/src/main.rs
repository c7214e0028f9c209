//! The `vfnav` binary: parse the command line, run it, and turn an error into one clear line
//! and a non-zero exit.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = vfnav_app::cli::Cli::parse();
    match vfnav_app::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            #[allow(clippy::print_stderr)]
            {
                eprintln!("error: {}", vfnav_app::cli::error_line(&e));
            }
            ExitCode::FAILURE
        }
    }
}
