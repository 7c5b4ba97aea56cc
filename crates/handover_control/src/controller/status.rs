//! The status of the tick (crate docs, *Status*).

use handover_core::ControlStatus;
use nalgebra::DVector;

/// What the stages of a moving tick found, for [`decide_status`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct StatusFlags {
    /// The retreat phase (gating).
    pub retreating: bool,
    /// The `scale_speed` monitor slowed the command (SSM factor < 1).
    pub separation_limited: bool,
    /// A braking bound saturated a joint (solve).
    pub at_joint_limit: bool,
    /// σ_min < ε (damping).
    pub near_singular: bool,
    /// The tool's repulsion exceeds the threshold, or a whole-arm push does (avoidance).
    pub avoiding: bool,
    /// The TCP cap, a joint speed limit or the final check scaled the command.
    pub speed_capped: bool,
}

/// The first status that applies, in priority order: `Retreating`,
/// `SeparationLimited`, `AtJointLimit`, `NearSingularity`, `Avoiding`, `SpeedCapped`,
/// `Following` (`StaleInput`, `UncertainInput`, `OutsideOperationalSpace` and
/// `HandOverReached` are decided by the gate, and by [`zero_if_not_finite`]).
pub(super) fn decide_status(flags: &StatusFlags) -> ControlStatus {
    if flags.retreating {
        ControlStatus::Retreating
    } else if flags.separation_limited {
        ControlStatus::SeparationLimited
    } else if flags.at_joint_limit {
        ControlStatus::AtJointLimit
    } else if flags.near_singular {
        ControlStatus::NearSingularity
    } else if flags.avoiding {
        ControlStatus::Avoiding
    } else if flags.speed_capped {
        ControlStatus::SpeedCapped
    } else {
        ControlStatus::Following
    }
}

/// The last guard: a non-finite command is replaced by zero (status `StaleInput`); returns
/// true when it was.
pub(super) fn zero_if_not_finite(qd_cmd: &mut DVector<f64>) -> bool {
    let bad = qd_cmd.iter().any(|x| !x.is_finite());
    if bad {
        qd_cmd.fill(0.0);
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priority_order() {
        let all = StatusFlags {
            retreating: true,
            separation_limited: true,
            at_joint_limit: true,
            near_singular: true,
            avoiding: true,
            speed_capped: true,
        };
        let mut f = all;
        let mut seen = vec![decide_status(&f)];
        f.retreating = false;
        seen.push(decide_status(&f));
        f.separation_limited = false;
        seen.push(decide_status(&f));
        f.at_joint_limit = false;
        seen.push(decide_status(&f));
        f.near_singular = false;
        seen.push(decide_status(&f));
        f.avoiding = false;
        seen.push(decide_status(&f));
        f.speed_capped = false;
        seen.push(decide_status(&f));
        use ControlStatus as S;
        assert_eq!(
            seen,
            [
                S::Retreating,
                S::SeparationLimited,
                S::AtJointLimit,
                S::NearSingularity,
                S::Avoiding,
                S::SpeedCapped,
                S::Following
            ]
        );
        assert_eq!(decide_status(&StatusFlags::default()), S::Following);
    }

    #[test]
    fn non_finite_command_is_zeroed() {
        let mut qd = DVector::from_column_slice(&[0.1, f64::NAN, 0.2]);
        assert!(zero_if_not_finite(&mut qd));
        assert_eq!(qd.as_slice(), &[0.0; 3]);
        let mut qd = DVector::from_column_slice(&[0.1, -0.2]);
        assert!(!zero_if_not_finite(&mut qd));
        assert_eq!(qd.as_slice(), &[0.1, -0.2]);
    }
}
