//! Latency statistics without allocation on the hot path: a fixed histogram of
//! microseconds (1 µs bins up to 10 ms, 100 µs bins up to 1 s, one overflow bin), exact
//! maximum.

use serde::{Deserialize, Serialize};

const FINE_BINS: usize = 10_000; // 0..10 ms at 1 µs
const COARSE_BINS: usize = 9_900; // 10 ms..1 s at 100 µs
const COARSE_US: u64 = 100;

/// A histogram of durations in microseconds.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Box<[u32]>,
    overflow: u64,
    count: u64,
    max_us: f64,
}

/// Percentiles of a [`Histogram`] (µs); all `None` without samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    /// Number of samples.
    pub count: u64,
    /// Median (µs, to the bin: 1 µs below 10 ms, 100 µs above).
    pub p50: Option<f64>,
    /// 99th percentile (µs, nearest rank, to the bin).
    pub p99: Option<f64>,
    /// Largest sample (µs, exact).
    pub max: Option<f64>,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins once, here).
    pub fn new() -> Self {
        Self {
            bins: vec![0u32; FINE_BINS + COARSE_BINS].into_boxed_slice(),
            overflow: 0,
            count: 0,
            max_us: 0.0,
        }
    }

    /// Adds one sample (µs; negative values count as 0). Does not allocate.
    pub fn record_us(&mut self, us: f64) {
        let us = if us.is_finite() {
            us.max(0.0)
        } else {
            f64::MAX
        };
        let u = us as u64;
        let bin = if u < FINE_BINS as u64 {
            Some(u as usize)
        } else {
            let c = (u - FINE_BINS as u64) / COARSE_US;
            (c < COARSE_BINS as u64).then_some(FINE_BINS + c as usize)
        };
        match bin {
            Some(b) => self.bins[b] = self.bins[b].saturating_add(1),
            None => self.overflow += 1,
        }
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The lower edge (µs) of the bin holding the nearest-rank `q` quantile (0 < q ≤ 1);
    /// the maximum when it falls in the overflow bin.
    pub fn quantile_us(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (i, n) in self.bins.iter().enumerate() {
            seen += u64::from(*n);
            if seen >= rank {
                let lower = if i < FINE_BINS {
                    i as f64
                } else {
                    (FINE_BINS as u64 + (i - FINE_BINS) as u64 * COARSE_US) as f64
                };
                return Some(lower.min(self.max_us));
            }
        }
        Some(self.max_us)
    }

    /// p50, p99 and max.
    pub fn percentiles(&self) -> Percentiles {
        Percentiles {
            count: self.count,
            p50: self.quantile_us(0.5),
            p99: self.quantile_us(0.99),
            max: (self.count > 0).then_some(self.max_us),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_a_sorted_reference() {
        let mut h = Histogram::new();
        let mut xs: Vec<f64> = (0..1000)
            .map(|i| ((i * 7919) % 1000) as f64 * 3.0)
            .collect();
        for x in &xs {
            h.record_us(*x);
        }
        xs.sort_by(f64::total_cmp);
        let nearest_rank = |q: f64| xs[((q * xs.len() as f64).ceil() as usize).max(1) - 1];
        assert_eq!(h.quantile_us(0.5), Some(nearest_rank(0.5)));
        assert_eq!(h.quantile_us(0.99), Some(nearest_rank(0.99)));
        assert_eq!(h.percentiles().max, Some(2997.0));
        assert_eq!(h.count(), 1000);
    }

    #[test]
    fn coarse_and_overflow_bins() {
        let mut h = Histogram::new();
        h.record_us(25_050.0);
        assert_eq!(h.quantile_us(1.0), Some(25_000.0));
        h.record_us(5e6);
        assert_eq!(h.quantile_us(1.0), Some(5e6));
        assert_eq!(Histogram::new().percentiles().p50, None);
    }
}
