//! `cellmarch`: fit, inspect and export piecewise-polynomial implicit surfaces.

/// `println!` that returns the write's error instead of panicking, so that a
/// closed pipe (`cellmarch info ... | head`) ends the command quietly.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// The command line's types, in their own crate so that the fuzz targets parse
/// exactly what this binary parses.
pub(crate) use cellmarch_cli as cli;
mod command_line;
mod commands;
mod input;
mod progress;
mod render;
mod view;
mod volume_report;

use clap::{CommandFactory, FromArgMatches};

fn main() -> std::process::ExitCode {
    progress::process_start();
    quiet_vulkan_loader();
    // wgpu-hal logs its probing of backends that are not there (EGL without a
    // driver, say) as errors; cellmarch says itself which adapters it passed
    // over. `RUST_LOG` shows them again.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,wgpu_hal=off")).init();
    match commands::run(parse_command_line()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if closed_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The command line, with this binary's version and description in `--help`
/// and `--version`; prints the help or the usage error and exits where asked.
fn parse_command_line() -> cli::Cli {
    let mut command = cli::Cli::command()
        .version(env!("CARGO_PKG_VERSION"))
        .about(env!("CARGO_PKG_DESCRIPTION"));
    let mut matches = command.get_matches_mut();
    cli::Cli::from_arg_matches_mut(&mut matches).unwrap_or_else(|e| e.format(&mut command).exit())
}

/// Whether `e` is a write to standard output whose reader went away.
fn closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Mesa's Vulkan loader complains on stderr when `XDG_RUNTIME_DIR` is unset
/// (harmless): point it at the temporary directory.
fn quiet_vulkan_loader() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        #[expect(
            unsafe_code,
            reason = "set before any thread starts, so nothing reads the environment concurrently"
        )]
        // SAFETY: main calls this first, while the process has a single thread.
        unsafe {
            std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
        }
    }
}
