//! Bounds every reader applies to the numbers it reads, so that a finite but absurd value
//! (`1e308`) is refused with a message instead of overflowing to infinity later or making a
//! later stage allocate without bound.
//!
//! | quantity | bound | why |
//! |---|---|---|
//! | a coordinate or translation (m) | `|v| ≤` [`MAX_ABS_COORDINATE_M`] = 100 m | a work cell is a few metres; 100 m leaves room for any recording frame |
//! | a timestamp (s) | `|t| ≤` [`MAX_ABS_TIME_S`] = 30 days | sensors count from their start-up; 30 days of uptime |
//! | a recording's span, last − first (s) | `≤` [`MAX_TRACK_SPAN_S`] = 1 day | resampled at 30 Hz that is 2.6 M frames (≈ 1.7 GB), the largest track a command holds |

/// Largest accepted absolute value of a coordinate, translation or offset read from a file (m).
pub const MAX_ABS_COORDINATE_M: f64 = 100.0;

/// Largest accepted absolute value of a timestamp read from a file (s): 30 days.
pub const MAX_ABS_TIME_S: f64 = 30.0 * 86_400.0;

/// Largest accepted span of a recording, last frame time − first frame time (s): 1 day.
pub const MAX_TRACK_SPAN_S: f64 = 86_400.0;

/// `x` for a message: plain below 10⁶ in magnitude, else in exponent form (`1e308`).
pub fn show(x: f64) -> String {
    if x.is_finite() && x.abs() >= 1e6 {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Checks that every value of `v` is finite and within ±[`MAX_ABS_COORDINATE_M`].
///
/// # Errors
/// A message naming `what`, the value and the bound; the caller adds the file and line.
pub fn check_coordinates_m(what: &str, v: &[f64]) -> Result<(), String> {
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(format!("{what}: {x} is not a finite number"));
    }
    if let Some(x) = v.iter().find(|x| x.abs() > MAX_ABS_COORDINATE_M) {
        return Err(format!(
            "{what}: {} m is outside ±{MAX_ABS_COORDINATE_M} m (the largest coordinate accepted)",
            show(*x)
        ));
    }
    Ok(())
}

/// Checks that a timestamp `t_s` (s) is finite and within ±[`MAX_ABS_TIME_S`].
///
/// # Errors
/// A message naming `what`, the value and the bound.
pub fn check_time_s(what: &str, t_s: f64) -> Result<(), String> {
    if !t_s.is_finite() {
        return Err(format!("{what}: {t_s} is not a finite time"));
    }
    if t_s.abs() > MAX_ABS_TIME_S {
        return Err(format!(
            "{what}: {} s is outside ±{MAX_ABS_TIME_S} s (30 days, the largest timestamp accepted)",
            show(t_s)
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_inclusive_and_refuse_extremes() {
        assert!(check_coordinates_m("p", &[100.0, -100.0, 0.0]).is_ok());
        assert!(
            check_coordinates_m("p", &[1e308])
                .unwrap_err()
                .contains("outside ±100 m")
        );
        assert!(
            check_coordinates_m("p", &[f64::NAN])
                .unwrap_err()
                .contains("not a finite")
        );
        assert!(check_time_s("t", MAX_ABS_TIME_S).is_ok());
        assert!(check_time_s("t", 1e308).unwrap_err().contains("30 days"));
        assert!(check_time_s("t", f64::INFINITY).is_err());
    }
}
