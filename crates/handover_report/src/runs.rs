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

/// Tests present in `runs` (their 1-based `test_index`), sorted.
pub(crate) fn tests_in(runs: &[&RunResult]) -> Vec<usize> {
    let mut t: Vec<usize> = runs.iter().map(|r| r.test_index).collect();
    t.sort_unstable();
    t.dedup();
    t
}

/// Runs of one test, sorted by speed factor.
pub(crate) fn runs_of<'r>(runs: &[&'r RunResult], test: usize) -> Vec<&'r RunResult> {
    let mut v: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| r.test_index == test)
        .collect();
    v.sort_by(|a, b| a.speed_factor.total_cmp(&b.speed_factor));
    v
}

/// The run shown for a test in the stills and animation: the original-speed run, else the
/// first run of that test.
pub(crate) fn showcase_run<'r>(runs: &[&'r RunResult], test: usize) -> Option<&'r RunResult> {
    runs.iter()
        .copied()
        .find(|r| r.test_index == test && is_original_speed(r))
        .or_else(|| runs.iter().copied().find(|r| r.test_index == test))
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
