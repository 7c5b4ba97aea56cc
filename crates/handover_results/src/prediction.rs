//! How well the predictive mode's online reach prediction did: its endpoint and arrival
//! time at fixed fractions of each reach against the truth, and the tables of
//! `prediction.csv` and the report.

use serde::{Deserialize, Serialize};

/// The fractions of the reach duration T at which the prediction is judged.
pub const PREDICTION_FRACTIONS: [f64; 3] = [0.25, 0.50, 0.75];

/// The prediction available at one fraction of a reach, against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PredictionSample {
    /// Fraction of the reach duration T after the onset (0.25, 0.5, 0.75).
    pub fraction: f64,
    /// |predicted − true endpoint| of the minimum-jerk fit alone (m); `None` when there was
    /// no prediction yet.
    pub endpoint_error_m: Option<f64>,
    /// |predicted − true endpoint| with the meeting spheres as a prior (m).
    pub endpoint_with_prior_error_m: Option<f64>,
    /// Predicted − true arrival time (s; negative = predicted early).
    pub arrival_error_s: Option<f64>,
    /// True when the predicted meeting sphere is the test's.
    pub meeting_sphere_correct: Option<bool>,
    /// The confidence of the predicted meeting sphere (0–1).
    pub confidence: Option<f64>,
    /// The predictor's own σ (m) of the endpoint with the spheres as a prior
    /// (`ReachPrediction::endpoint_sigma_m`): how wrong it said it may be.
    #[serde(default)]
    pub endpoint_sigma_m: Option<f64>,
}

/// The prediction of one run at each of [`PREDICTION_FRACTIONS`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionCheck {
    /// One sample per fraction.
    pub samples: Vec<PredictionSample>,
}

/// One row of the prediction table: a set at a fraction, over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRow {
    /// The set.
    pub set: String,
    /// Fraction of T.
    pub fraction: f64,
    /// Runs with a prediction at that fraction / runs.
    pub predicted: usize,
    /// Runs.
    pub runs: usize,
    /// Median and largest endpoint error of the fit alone (m).
    pub endpoint_median_m: Option<f64>,
    /// See `endpoint_median_m`.
    pub endpoint_max_m: Option<f64>,
    /// Median and largest endpoint error with the spheres as a prior (m).
    pub with_prior_median_m: Option<f64>,
    /// See `with_prior_median_m`.
    pub with_prior_max_m: Option<f64>,
    /// Median and largest |arrival error| (s).
    pub arrival_median_abs_s: Option<f64>,
    /// See `arrival_median_abs_s`.
    pub arrival_max_abs_s: Option<f64>,
    /// Share of predictions naming the right meeting sphere.
    pub sphere_correct_share: Option<f64>,
    /// Share of predictions whose endpoint with the spheres as a prior is within twice its
    /// own σ (`endpoint_sigma_m`) of the true endpoint.
    #[serde(default)]
    pub with_prior_within_2_sigma_share: Option<f64>,
}

/// The median of `v` (the mean of the two middle values for an even count), `None` when
/// empty. NaN sorts last (`f64::total_cmp`).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn max(v: &[f64]) -> Option<f64> {
    v.iter().copied().reduce(f64::max)
}

/// The table over `checks` (set name, check) per set (in first-seen order) and fraction.
pub fn prediction_table<'a>(
    checks: impl IntoIterator<Item = (&'a str, &'a PredictionCheck)>,
) -> Vec<PredictionRow> {
    let checks: Vec<(&str, &PredictionCheck)> = checks.into_iter().collect();
    let mut sets: Vec<&str> = Vec::new();
    for (s, _) in &checks {
        if !sets.contains(s) {
            sets.push(s);
        }
    }
    let mut rows = Vec::new();
    for set in sets {
        for (i, fraction) in PREDICTION_FRACTIONS.iter().enumerate() {
            let samples: Vec<&PredictionSample> = checks
                .iter()
                .filter(|(s, _)| *s == set)
                .filter_map(|(_, c)| c.samples.get(i))
                .collect();
            let pick = |f: &dyn Fn(&PredictionSample) -> Option<f64>| -> Vec<f64> {
                samples.iter().filter_map(|s| f(s)).collect()
            };
            let end = pick(&|s| s.endpoint_error_m);
            let prior = pick(&|s| s.endpoint_with_prior_error_m);
            let arr = pick(&|s| s.arrival_error_s.map(f64::abs));
            let within: Vec<bool> = samples
                .iter()
                .filter_map(|s| Some(s.endpoint_with_prior_error_m? <= 2.0 * s.endpoint_sigma_m?))
                .collect();
            let share = |v: &[bool]| {
                (!v.is_empty()).then(|| v.iter().filter(|c| **c).count() as f64 / v.len() as f64)
            };
            let correct: Vec<bool> = samples
                .iter()
                .filter_map(|s| s.meeting_sphere_correct)
                .collect();
            rows.push(PredictionRow {
                set: set.to_owned(),
                fraction: *fraction,
                predicted: end.len(),
                runs: samples.len(),
                endpoint_median_m: median(end.clone()),
                endpoint_max_m: max(&end),
                with_prior_median_m: median(prior.clone()),
                with_prior_max_m: max(&prior),
                arrival_median_abs_s: median(arr.clone()),
                arrival_max_abs_s: max(&arr),
                sphere_correct_share: share(&correct),
                with_prior_within_2_sigma_share: share(&within),
            });
        }
    }
    rows
}

/// `prediction.csv`: one row per set and fraction ([`prediction_table`]); lengths in mm,
/// times in s, shares 0–1.
pub fn prediction_csv(rows: &[PredictionRow]) -> String {
    let mut s = String::from(
        "set,fraction_of_t,predicted,runs,endpoint_median_mm,endpoint_max_mm,with_prior_median_mm,with_prior_max_mm,arrival_median_abs_s,arrival_max_abs_s,sphere_correct_share,with_prior_within_2_sigma_share\n",
    );
    let mm = |v: Option<f64>| v.map(|x| format!("{:.1}", x * 1e3)).unwrap_or_default();
    let sec = |v: Option<f64>| v.map(|x| format!("{x:.3}")).unwrap_or_default();
    let share = |v: Option<f64>| v.map(|x| format!("{x:.3}")).unwrap_or_default();
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.set,
            r.fraction,
            r.predicted,
            r.runs,
            mm(r.endpoint_median_m),
            mm(r.endpoint_max_m),
            mm(r.with_prior_median_m),
            mm(r.with_prior_max_m),
            sec(r.arrival_median_abs_s),
            sec(r.arrival_max_abs_s),
            share(r.sphere_correct_share),
            share(r.with_prior_within_2_sigma_share),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(fraction: f64, e: Option<f64>, ok: bool) -> PredictionSample {
        PredictionSample {
            fraction,
            endpoint_error_m: e,
            endpoint_with_prior_error_m: e.map(|x| x / 2.0),
            arrival_error_s: e.map(|x| -x),
            meeting_sphere_correct: e.map(|_| ok),
            confidence: e.map(|_| 0.9),
            // Within 2 σ when the error with the prior (e / 2) is at most 0.04 m.
            endpoint_sigma_m: e.map(|_| 0.01),
        }
    }

    #[test]
    fn the_table_takes_medians_and_maxima_per_set_and_fraction() {
        let a = PredictionCheck {
            samples: vec![
                sample(0.25, None, false),
                sample(0.5, Some(0.04), true),
                sample(0.75, Some(0.01), true),
            ],
        };
        let b = PredictionCheck {
            samples: vec![
                sample(0.25, Some(0.2), false),
                sample(0.5, Some(0.02), true),
                sample(0.75, Some(0.03), true),
            ],
        };
        let c = PredictionCheck {
            samples: vec![
                sample(0.25, Some(0.1), true),
                sample(0.5, Some(0.06), false),
                sample(0.75, Some(0.02), true),
            ],
        };
        let rows = prediction_table([("x", &a), ("x", &b), ("x", &c), ("y", &a)]);
        assert_eq!(rows.len(), 6);
        let r = &rows[1];
        assert_eq!(
            (r.set.as_str(), r.fraction, r.predicted, r.runs),
            ("x", 0.5, 3, 3)
        );
        assert_eq!(r.endpoint_median_m, Some(0.04));
        assert_eq!(r.endpoint_max_m, Some(0.06));
        assert_eq!(r.with_prior_median_m, Some(0.02));
        assert_eq!(r.arrival_max_abs_s, Some(0.06));
        assert!((r.sphere_correct_share.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        // Errors with the prior 0.02, 0.01, 0.03 m against 2 σ = 0.02 m: two of three.
        assert!((r.with_prior_within_2_sigma_share.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        // 25 %: two of three predicted, median of two is their mean.
        assert_eq!((rows[0].predicted, rows[0].runs), (2, 3));
        assert!((rows[0].endpoint_median_m.unwrap() - 0.15).abs() < 1e-12);
        assert_eq!(rows[3].set, "y");
        assert_eq!(rows[3].predicted, 0);
        assert_eq!(rows[3].endpoint_median_m, None);
        let csv = prediction_csv(&rows);
        assert_eq!(csv.lines().count(), 7);
        assert!(
            csv.lines()
                .nth(2)
                .unwrap()
                .starts_with("x,0.5,3,3,40.0,60.0,20.0,30.0,0.040,0.060,0.667,0.667")
        );
    }
}
