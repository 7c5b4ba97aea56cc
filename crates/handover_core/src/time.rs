//! Time: integer nanoseconds for data, ticks for the simulator.

/// The Kinect v2 skeleton rate and the paper's control rate (Δt_k = 1/30 s), in Hz.
pub const TICK_RATE_HZ: u32 = 30;

/// A time of validity in integer nanoseconds, on the clock of whoever produced the data
/// (the simulation clock starts at 0).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
)]
pub struct TimeNs(pub i64);

impl TimeNs {
    /// From seconds, rounded to the nearest nanosecond.
    pub fn from_secs_f64(secs: f64) -> Self {
        Self((secs * 1e9).round() as i64)
    }

    /// In seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// The time of tick `tick` at `rate_hz`, computed as `tick × 1e9 / rate_hz` without
    /// accumulating rounding error.
    pub fn of_tick(tick: u64, rate_hz: f64) -> Self {
        Self::from_secs_f64(tick as f64 / rate_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_round_trip() {
        assert_eq!(TimeNs::from_secs_f64(1.5).0, 1_500_000_000);
        assert_eq!(TimeNs(250_000_000).as_secs_f64(), 0.25);
        assert_eq!(TimeNs::of_tick(30, 30.0), TimeNs(1_000_000_000));
    }
}
