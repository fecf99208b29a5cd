//! `cellmarch`: fit, inspect and export piecewise-polynomial implicit surfaces.

mod cli;
mod commands;
mod input;
mod progress;
mod render;

use clap::Parser;

fn main() -> std::process::ExitCode {
    quiet_vulkan_loader();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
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
