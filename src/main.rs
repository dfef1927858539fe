//! Command-line entry point: parse, run, map errors to exit codes (0 ok, 1 some work failed,
//! 2 bad input or usage) and print one line per error.

use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = routes2report::cli::parse();
    match routes2report::commands::run(cli) {
        Ok(code) => code,
        Err(err) => {
            let code = err
                .chain()
                .find_map(|cause| cause.downcast_ref::<routes2report::error::Error>())
                .map(|e| e.exit_code())
                .unwrap_or(1);
            if err.chain().any(|cause| {
                cause.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) {
                return ExitCode::SUCCESS;
            }
            routes2report::cli::print_error(&err);
            ExitCode::from(code)
        }
    }
}
