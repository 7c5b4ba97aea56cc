//! Clocks for the live loop: the pipeline's [`Clock`] trait, with a wall clock for the
//! program and a manual clock for tests (deterministic, faster than real time).

use std::sync::atomic::{AtomicI64, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use handover_core::TimeNs;
pub use handover_sim::Clock;

/// The wall clock: monotonic, counted from the UNIX epoch (read once at construction), so
/// that stamps of two processes on one machine (`handover stream` and `handover live`) can
/// be compared. Resolution 1 ns.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    start: Instant,
    start_unix: TimeNs,
}

impl WallClock {
    /// A wall clock reading the UNIX time now.
    pub fn new() -> Self {
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(0);
        Self {
            start: Instant::now(),
            start_unix: TimeNs(unix),
        }
    }

    /// Sleeps until `t` (no-op if it has passed).
    pub fn sleep_until(&self, t: TimeNs) {
        let now = self.now();
        if t.0 > now.0 {
            std::thread::sleep(std::time::Duration::from_nanos((t.0 - now.0) as u64));
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> TimeNs {
        TimeNs(self.start_unix.0 + self.start.elapsed().as_nanos() as i64)
    }
}

/// A clock that moves only when told to (tests; the "virtual time" mode of the loopback
/// tests). Shared between threads.
#[derive(Debug, Default)]
pub struct ManualClock {
    ns: AtomicI64,
}

impl ManualClock {
    /// A clock at `t`.
    pub fn at(t: TimeNs) -> Self {
        Self {
            ns: AtomicI64::new(t.0),
        }
    }

    /// Sets the time to `t`.
    pub fn set(&self, t: TimeNs) {
        self.ns.store(t.0, Ordering::SeqCst);
    }

    /// Advances the time by `dt_s` seconds.
    pub fn advance_s(&self, dt_s: f64) {
        self.ns
            .fetch_add((dt_s * 1e9).round() as i64, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now(&self) -> TimeNs {
        TimeNs(self.ns.load(Ordering::SeqCst))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_moves_only_when_told() {
        let c = ManualClock::at(TimeNs(10));
        assert_eq!(c.now(), TimeNs(10));
        c.advance_s(0.5);
        assert_eq!(c.now(), TimeNs(500_000_010));
        c.set(TimeNs(3));
        assert_eq!(c.now(), TimeNs(3));
    }

    #[test]
    fn wall_clock_is_monotonic_and_near_unix_time() {
        let c = WallClock::new();
        let a = c.now();
        let b = c.now();
        assert!(b >= a);
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        assert!((a.as_secs_f64() - unix).abs() < 1.0);
    }
}
