//! Progress bars on a terminal for steps that run longer than a second, and
//! the time of each phase in the log.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Draws [`cellmarch_field::Progress`] as an indicatif bar, once a phase has run a second.
pub struct TerminalProgress {
    state: Mutex<Option<(ProgressBar, Instant, bool)>>,
}

const DELAY: Duration = Duration::from_secs(1);

/// When the process started (the first call, which `main` makes first).
pub(crate) fn process_start() -> Instant {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    *START.get_or_init(Instant::now)
}

impl TerminalProgress {
    /// No phase yet.
    pub fn new() -> Self {
        Self {
            state: Mutex::new(None),
        }
    }
}

impl cellmarch_field::Progress for TerminalProgress {
    fn start(&self, phase: &str, total: u64) {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        let style = ProgressStyle::with_template("{msg:32} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style.progress_chars("=> "));
        bar.set_message(phase.to_string());
        log::info!("{phase}: {total} steps");
        *self.state.lock().unwrap_or_else(|e| e.into_inner()) = Some((bar, Instant::now(), false));
    }

    fn advance(&self, units: u64) {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((bar, started, shown)) = state.as_mut() {
            bar.inc(units);
            if !*shown && started.elapsed() > DELAY {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                *shown = true;
            }
        }
    }

    fn finish(&self) {
        if let Some((bar, started, _)) = self.state.lock().unwrap_or_else(|e| e.into_inner()).take() {
            bar.finish_and_clear();
            log::info!("{} done in {:.2} s", bar.message(), started.elapsed().as_secs_f64());
        }
    }
}

/// Runs `f`, logging how long it took (at `RUST_LOG=info`) as the phase `what`.
pub(crate) fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let started = Instant::now();
    let out = f();
    log::info!("{what}: {:.1} ms", started.elapsed().as_secs_f64() * 1e3);
    out
}
