//! The host memory a fit may take: a fit that would need more than the machine
//! has available is refused up front with the estimate, before it allocates,
//! instead of by the kernel's out-of-memory killer.

use sysinfo::{MemoryRefreshKind, RefreshKind, System};

use crate::FieldError;

/// Bytes of memory available to a new allocation now (RAM not in use, page
/// cache included), as the operating system reports it, and no more than the
/// process's control group has left under its limit where one is set
/// (containers, CI); `u64::MAX` where nothing is reported.
pub fn available_memory() -> u64 {
    let refresh = RefreshKind::nothing().with_memory(MemoryRefreshKind::nothing().with_ram());
    let system = System::new_with_specifics(refresh);
    let total = system.total_memory();
    let host = match system.available_memory() {
        0 => return u64::MAX,
        bytes => bytes,
    };
    // A limit below the machine's memory, less what the group's processes
    // hold (not its page cache, which the kernel reclaims first).
    let limits = if total > 0 { system.cgroup_limits() } else { None };
    let group = match limits {
        Some(limits) if limits.total_memory < total => limits.total_memory.saturating_sub(limits.rss),
        _ => u64::MAX,
    };
    host.min(group)
}

/// Refuses `what` where `needed` bytes exceed the available memory
/// ([`available_memory`]), with [`FieldError::TooLarge`] naming both.
pub fn check_available(what: impl FnOnce() -> String, needed: u64) -> Result<(), FieldError> {
    let limit = available_memory();
    if needed > limit {
        return Err(FieldError::TooLarge {
            what: what(),
            needed,
            limit,
        });
    }
    Ok(())
}

/// The most resident memory this process has held so far (its high-water mark,
/// `VmHWM`), where the operating system reports it (Linux).
pub fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}

/// `bytes` for people: "3.2 GB".
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match b {
        _ if b >= 1e12 => format!("{:.1} TB", b / 1e12),
        _ if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        _ if b >= 1e6 => format!("{:.1} MB", b / 1e6),
        _ => format!("{bytes} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_machine_reports_its_memory_and_absurd_requests_are_refused() {
        let available = available_memory();
        assert!(available > 1 << 20, "{available}");
        assert!(check_available(|| "a little".into(), 1 << 10).is_ok());
        let err = check_available(|| "everything".into(), u64::MAX).unwrap_err();
        assert!(err.to_string().contains("everything"), "{err}");
        assert_eq!(human(3_200_000_000), "3.2 GB");
    }

    #[test]
    fn the_peak_grows_with_what_was_touched() {
        if !cfg!(target_os = "linux") {
            return;
        }
        let before = peak_memory().expect("Linux reports VmHWM");
        let touched = vec![1u8; 64 << 20];
        let after = peak_memory().expect("reported before");
        assert!(after >= before && after >= touched.len() as u64, "{before} -> {after}");
    }
}
