//! Per-stage compute time of the tick pipeline (wall clock), and the table that sets it
//! beside the paper's Table 2 processing times.
//!
//! These are the only numbers of a run that are not deterministic; `Summary::deterministic_json`
//! leaves them out.

use handover_core::TickRecord;
use serde::{Deserialize, Serialize};

/// Median, 99th percentile and maximum of a set of durations (µs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimingStats {
    /// Median (µs).
    pub median_us: f64,
    /// 99th percentile, nearest rank (µs).
    pub p99_us: f64,
    /// Maximum (µs).
    pub max_us: f64,
}

impl TimingStats {
    /// Statistics of `values_ns` (nanoseconds); all zero for an empty set.
    pub fn from_ns(values_ns: &mut [u64]) -> Self {
        if values_ns.is_empty() {
            return Self::default();
        }
        values_ns.sort_unstable();
        let n = values_ns.len();
        let rank = |p: f64| values_ns[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Self {
            median_us: rank(0.5) as f64 * 1e-3,
            p99_us: rank(0.99) as f64 * 1e-3,
            max_us: values_ns[n - 1] as f64 * 1e-3,
        }
    }
}

/// Per-stage compute time of a run (the paper's Table 2 "processing times").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageTimings {
    /// Virtual sensor views.
    pub sensors: TimingStats,
    /// Duplex fusion (paper: 5 ms).
    pub fusion: TimingStats,
    /// Hand target and body capsules.
    pub human: TimingStats,
    /// Controller: following + avoidance + limits + SSM (paper: < 1 ms + 10 ms).
    pub control: TimingStats,
    /// Servo integration.
    pub servo: TimingStats,
}

impl StageTimings {
    /// Statistics over the ticks of one or more runs.
    pub fn from_ticks<'a>(ticks: impl IntoIterator<Item = &'a TickRecord>) -> Self {
        let (mut s, mut f, mut h, mut c, mut v) = (vec![], vec![], vec![], vec![], vec![]);
        for t in ticks {
            s.push(t.stage_times.sensors_ns);
            f.push(t.stage_times.fusion_ns);
            h.push(t.stage_times.human_ns);
            c.push(t.stage_times.control_ns);
            v.push(t.stage_times.servo_ns);
        }
        Self {
            sensors: TimingStats::from_ns(&mut s),
            fusion: TimingStats::from_ns(&mut f),
            human: TimingStats::from_ns(&mut h),
            control: TimingStats::from_ns(&mut c),
            servo: TimingStats::from_ns(&mut v),
        }
    }
}

/// One processing stage of the paper's Table 2, with our measured times beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    /// Stage name ("duplex Kinect fusion").
    pub stage: String,
    /// The paper's time (ms), when the paper gives one for this stage.
    pub paper_ms: Option<f64>,
    /// How the paper states it ("5 ms", "< 1 ms"), or empty.
    pub paper_text: String,
    /// Our median time per tick (µs).
    pub ours_median_us: f64,
    /// Our 99th percentile (µs).
    pub ours_p99_us: f64,
    /// Our worst case (µs).
    pub ours_max_us: f64,
}

impl StageTimings {
    /// The rows of the timing table, in tick order, next to the paper's Table 2 (Melchiorre et
    /// al. 2018): fusion 5 ms; hand following < 1 ms plus collision avoidance 10 ms, which our
    /// controller does in one stage, so the paper's two rows face one row of ours.
    pub fn table_rows(&self) -> Vec<TimingRow> {
        let rows: [(&str, Option<f64>, &str, TimingStats); 5] = [
            ("virtual sensors", None, "", self.sensors),
            ("duplex Kinect fusion", Some(5.0), "5 ms", self.fusion),
            ("human model (hand target, capsules)", None, "", self.human),
            (
                "controller: hand following + collision avoidance",
                Some(11.0),
                "< 1 ms (following) + 10 ms (avoidance)",
                self.control,
            ),
            ("servo model", None, "", self.servo),
        ];
        rows.into_iter()
            .map(|(stage, paper_ms, paper_text, s)| TimingRow {
                stage: stage.to_owned(),
                paper_ms,
                paper_text: paper_text.to_owned(),
                ours_median_us: s.median_us,
                ours_p99_us: s.p99_us,
                ours_max_us: s.max_us,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_statistics() {
        let mut ns = vec![5_000u64, 1_000, 3_000, 2_000, 4_000];
        let st = TimingStats::from_ns(&mut ns);
        assert_eq!((st.median_us, st.p99_us, st.max_us), (3.0, 5.0, 5.0));
        assert_eq!(TimingStats::from_ns(&mut []), TimingStats::default());
    }

    #[test]
    fn table_rows_carry_the_papers_numbers() {
        let mut t = StageTimings::default();
        t.fusion.median_us = 2.5;
        let rows = t.table_rows();
        assert_eq!(rows.len(), 5);
        assert_eq!(rows[1].paper_ms, Some(5.0));
        assert_eq!(rows[1].ours_median_us, 2.5);
        assert_eq!(rows[3].paper_text, "< 1 ms (following) + 10 ms (avoidance)");
    }
}
