//! What the drawings read from the runs they are given: the input check, the tick of an
//! event, which run shows a test, and points as plain arrays. No number about a run is
//! computed here; the events come from [`handover_results::RunMetrics`].

use std::path::Path;

use handover_core::{Point3, Sphere, TickRecord, Workspace};
use handover_results::RunResult;

use crate::ReportError;

/// A point as `[x, y, z]` (m).
pub(crate) fn xyz(p: &Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// True when the run was replayed at the recording's original speed (factor 1).
pub(crate) fn is_original_speed(run: &RunResult) -> bool {
    (run.speed_factor - 1.0).abs() < 1e-9
}

/// Index of the tick whose time is nearest to `t_s` (ticks in time order, not empty).
pub(crate) fn nearest_tick(ticks: &[TickRecord], t_s: f64) -> usize {
    let i = ticks.partition_point(|r| r.t_s < t_s);
    if i == 0 {
        0
    } else if i >= ticks.len() {
        ticks.len() - 1
    } else if (ticks[i].t_s - t_s).abs() < (t_s - ticks[i - 1].t_s).abs() {
        i
    } else {
        i - 1
    }
}

/// The tick nearest to an event time of the run's metrics, if the event happened.
pub(crate) fn event_tick(run: &RunResult, t_s: Option<f64>) -> Option<usize> {
    t_s.filter(|_| !run.ticks.is_empty())
        .map(|t| nearest_tick(&run.ticks, t))
}

/// The tick nearest to the hand-over (`metrics.hand_over_time_s`), if there was one.
pub(crate) fn hand_over_tick(run: &RunResult) -> Option<usize> {
    event_tick(run, run.metrics.hand_over_time_s)
}

/// T of the run (s), kept away from zero for dividing by it.
pub(crate) fn reach_duration_s(run: &RunResult) -> f64 {
    run.metrics.reach_duration_s.max(1e-9)
}

/// Checks what every drawing needs: a valid workspace, at least one run, no run without
/// ticks. Errors name `path`, the file about to be written.
pub(crate) fn check_input(
    path: &Path,
    workspace: &Workspace,
    runs: &[&RunResult],
) -> Result<(), ReportError> {
    workspace
        .validate()
        .map_err(|e| ReportError::invalid(path, e.to_string()))?;
    if runs.is_empty() {
        return Err(ReportError::invalid(path, "no runs"));
    }
    if let Some(r) = runs.iter().find(|r| r.ticks.is_empty()) {
        return Err(ReportError::invalid(
            path,
            format!("run {:?} has no ticks", r.name),
        ));
    }
    Ok(())
}

/// A test as the figures key it: by its name (`RunResult::test`), so that two tests at one
/// meeting point keep their own panels, curves and files; ordered by the 1-based index
/// within its set (`RunResult::test_index`), then by name.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct TestKey {
    /// 1-based index of the test within its set (its colour).
    pub(crate) index: usize,
    /// The test's name.
    pub(crate) name: String,
}

impl TestKey {
    /// The key of `run`'s test.
    pub(crate) fn of(run: &RunResult) -> Self {
        Self {
            index: run.test_index,
            name: run.test.clone(),
        }
    }

    /// True when `run` belongs to this test.
    pub(crate) fn has(&self, run: &RunResult) -> bool {
        run.test == self.name && run.test_index == self.index
    }

    /// How the figures name the test: `test <index>` when its name is `test<index>` (the
    /// default scenario's), else `test <index>: <name>`.
    pub(crate) fn title(&self) -> String {
        if self.name == format!("test{}", self.index) {
            format!("test {}", self.index)
        } else {
            format!("test {}: {}", self.index, self.name)
        }
    }

    /// The test's name as a file-name stem: ASCII letters, digits, `_`, `-` and `.` kept,
    /// any other character replaced by `_`; `test<index>` when the name is empty.
    pub(crate) fn file_stem(&self) -> String {
        let stem: String = self
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if stem.trim_matches('.').is_empty() {
            format!("test{}", self.index)
        } else {
            stem
        }
    }
}

/// Tests present in `runs` ([`TestKey`]s), sorted by index, then name.
pub(crate) fn tests_in(runs: &[&RunResult]) -> Vec<TestKey> {
    let mut t: Vec<TestKey> = runs.iter().map(|r| TestKey::of(r)).collect();
    t.sort_unstable();
    t.dedup();
    t
}

/// The file stem of each test of `tests`, in order: [`TestKey::file_stem`], with `_<index>`
/// appended (and then a counter) where two stems would coincide.
pub(crate) fn file_stems(tests: &[TestKey]) -> Vec<String> {
    let mut seen = std::collections::BTreeSet::new();
    tests
        .iter()
        .map(|t| {
            let base = t.file_stem();
            let mut stem = base.clone();
            let mut k = 0;
            while !seen.insert(stem.clone()) {
                k += 1;
                stem = if k == 1 {
                    format!("{base}_{}", t.index)
                } else {
                    format!("{base}_{}_{k}", t.index)
                };
            }
            stem
        })
        .collect()
}

/// Runs of one test, sorted by speed factor.
pub(crate) fn runs_of<'r>(runs: &[&'r RunResult], test: &TestKey) -> Vec<&'r RunResult> {
    let mut v: Vec<&RunResult> = runs.iter().copied().filter(|r| test.has(r)).collect();
    v.sort_by(|a, b| a.speed_factor.total_cmp(&b.speed_factor));
    v
}

/// The run shown for a test in the stills and animation: the original-speed run, else the
/// first run of that test.
pub(crate) fn showcase_run<'r>(runs: &[&'r RunResult], test: &TestKey) -> Option<&'r RunResult> {
    runs.iter()
        .copied()
        .find(|r| test.has(r) && is_original_speed(r))
        .or_else(|| runs.iter().copied().find(|r| test.has(r)))
}

/// The distinct speed factors of `runs` (× T), ascending.
pub(crate) fn speed_factors(runs: &[&RunResult]) -> Vec<f64> {
    let mut f: Vec<f64> = runs.iter().map(|r| r.speed_factor).collect();
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    f
}

/// "one speed", "two speeds", … "ten speeds", then "11 speeds": how many distinct speed
/// factors `runs` have, for titles and captions.
pub(crate) fn speeds_phrase(runs: &[&RunResult]) -> String {
    const WORDS: [&str; 10] = [
        "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    let n = speed_factors(runs).len();
    let count = match n.checked_sub(1).and_then(|i| WORDS.get(i)) {
        Some(w) => (*w).to_string(),
        None => n.to_string(),
    };
    format!("{count} speed{}", if n == 1 { "" } else { "s" })
}

/// Every sphere of the workspace: V_OS, then the meeting spheres in order.
pub(crate) fn spheres(workspace: &Workspace) -> impl Iterator<Item = &Sphere> {
    std::iter::once(&workspace.operational_sphere).chain(&workspace.meeting_spheres)
}

/// The eight corners of the table slab (`Table::bounds_m`): the bottom face, then the top
/// face, each counter-clockwise seen from above.
pub(crate) fn table_corners(workspace: &Workspace) -> [[f64; 3]; 8] {
    let (a, b) = workspace.table.bounds_m();
    [
        [a[0], a[1], a[2]],
        [b[0], a[1], a[2]],
        [b[0], b[1], a[2]],
        [a[0], b[1], a[2]],
        [a[0], a[1], b[2]],
        [b[0], a[1], b[2]],
        [b[0], b[1], b[2]],
        [a[0], b[1], b[2]],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticSpec, synthetic_run};

    #[test]
    fn event_ticks_are_the_nearest_ticks_of_the_metrics_times() {
        let ws = Workspace::default();
        let run = synthetic_run(&ws, 2, 1.0, &SyntheticSpec::quick());
        let ticks = &run.ticks;
        assert_eq!(nearest_tick(ticks, -1.0), 0);
        assert_eq!(nearest_tick(ticks, 1e9), ticks.len() - 1);
        let dt = ticks[1].t_s - ticks[0].t_s;
        assert_eq!(nearest_tick(ticks, ticks[3].t_s + 0.4 * dt), 3);
        assert_eq!(nearest_tick(ticks, ticks[3].t_s + 0.6 * dt), 4);
        let i = hand_over_tick(&run).expect("the quick run reaches the hand-over");
        assert_eq!(Some(ticks[i].t_s), run.metrics.hand_over_time_s);
        assert_eq!(event_tick(&run, None), None);
        assert_eq!(spheres(&ws).count(), 1 + ws.meeting_spheres.len());
        let (lo, hi) = ws.table.bounds_m();
        assert_eq!(table_corners(&ws)[0], lo);
        assert_eq!(table_corners(&ws)[6], hi);
    }
}

#[cfg(test)]
mod key_tests {
    use super::*;

    #[test]
    fn tests_are_keyed_and_named_by_test() {
        let key = |index: usize, name: &str| TestKey {
            index,
            name: name.into(),
        };
        assert_eq!(key(1, "kth_giver").file_stem(), "kth_giver");
        assert_eq!(key(3, "a b/ü").file_stem(), "a_b__");
        assert_eq!(key(3, "").file_stem(), "test3");
        assert_eq!(key(1, "test1").title(), "test 1");
        assert_eq!(key(2, "kth_giver").title(), "test 2: kth_giver");
        let stems = file_stems(&[key(1, "a b"), key(2, "a_b"), key(3, "test3")]);
        assert_eq!(stems, ["a_b", "a_b_2", "test3"]);
    }
}
