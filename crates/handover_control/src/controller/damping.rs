//! The adaptive damping of the damped least squares (inverse kinematics, eq. 5).

use handover_robot::jacobian_gram;
use nalgebra::{Matrix6, Matrix6xX};

use super::output::ControlTerms;
use crate::config::DampingConfig;

/// The damping of this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Damping {
    /// σ_min of J when below ε (exact), else a certified lower bound ≥ ε
    /// ([`sigma_min_if_below`]).
    pub sigma_min: f64,
    /// λ² of the damped least squares.
    pub lambda2: f64,
    /// σ_min < ε (status `NearSingularity`).
    pub near_singular: bool,
}

/// Adaptive damping (Nakamura & Hanafusa 1986; Maciejewski & Klein 1988) of the tip
/// Jacobian `jacobian` (6 × n, `[linear; angular]`):
///
/// ```text
/// λ² = max(λ_max² (1 − (σ_min/ε)²), λ_min²)   if σ_min < ε,    λ² = λ_min²   otherwise
/// ```
///
/// with λ_max = `max_damping`, λ_min = `min_damping`, ε = `singular_value_threshold`.
/// Writes `terms.sigma_min` and `terms.damping` (λ).
pub(super) fn adaptive_damping(
    config: &DampingConfig,
    jacobian: &Matrix6xX<f64>,
    terms: &mut ControlTerms,
) -> Damping {
    let eps = config.singular_value_threshold;
    let sigma_min = sigma_min_if_below(&jacobian_gram(jacobian), eps);
    let lambda_min2 = config.min_damping * config.min_damping;
    let lambda2 = if sigma_min < eps {
        let r = sigma_min / eps;
        (config.max_damping * config.max_damping * (1.0 - r * r)).max(lambda_min2)
    } else {
        lambda_min2
    };
    terms.sigma_min = sigma_min;
    terms.damping = lambda2.sqrt();
    Damping {
        sigma_min,
        lambda2,
        near_singular: sigma_min < eps,
    }
}

/// σ_min of `J` from `M = J Jᵀ` (6 × 6), computed exactly (symmetric eigen-decomposition)
/// only when it may be below `eps`. The cheap certificate: balance the rows,
/// `M_w = D M D` with `D = diag(1, 1, 1, w, w, w)`, `w = 0.4` m (so that linear and angular
/// rows have similar scale); since `D ⪯ I`, `λ_min(M) ≥ λ_min(M_w)`. With `L` the Cholesky
/// factor of `M_w + μ I` (μ = 1e-12), `det = Π L_ii²` and, by the AM–GM inequality on the
/// other five eigenvalues, `λ_min(M_w) ≥ det / (tr/5)⁵ − μ`. When that bound is ≥ ε² its
/// square root is returned (a certified lower bound ≥ ε: no damping, no `NearSingularity`);
/// otherwise the exact value.
pub(super) fn sigma_min_if_below(m: &Matrix6<f64>, eps: f64) -> f64 {
    const MU: f64 = 1e-12;
    const W: f64 = 0.4;
    let mut mm = *m;
    for r in 0..6 {
        for c in 0..6 {
            let wr = if r < 3 { 1.0 } else { W };
            let wc = if c < 3 { 1.0 } else { W };
            mm[(r, c)] *= wr * wc;
        }
        mm[(r, r)] += MU;
    }
    let tr = mm.trace();
    if let Some(ch) = mm.cholesky() {
        let l = ch.l_dirty();
        let mut det = 1.0;
        for d in 0..6 {
            det *= l[(d, d)] * l[(d, d)];
        }
        let bound = det / (tr / 5.0).powi(5) - MU;
        if bound.is_finite() && bound >= eps * eps {
            return bound.sqrt();
        }
    }
    m.symmetric_eigenvalues().min().max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use handover_robot::{ArmModel, PAPER_Q0_RAD, forward_kinematics, jacobian_at_tip};

    /// A 6 × 7 Jacobian with singular values `s` (on the diagonal) and a zero 7th column.
    fn diagonal_jacobian(s: [f64; 6]) -> Matrix6xX<f64> {
        let mut j = Matrix6xX::zeros(7);
        for (i, v) in s.iter().enumerate() {
            j[(i, i)] = *v;
        }
        j
    }

    #[test]
    fn damping_ramps_in_below_the_threshold() {
        let config = DampingConfig::default(); // λ_max = 0.05, λ_min = 1e-3, ε = 0.05.
        let mut terms = crate::controller::output::ControllerOutput::zeroed(7, 8).terms;
        let d = adaptive_damping(&config, &diagonal_jacobian([1.0; 6]), &mut terms);
        assert_eq!(terms.sigma_min, d.sigma_min);
        assert_relative_eq!(terms.damping, 1e-3, epsilon = 1e-15);
        assert!(!d.near_singular && d.sigma_min >= 0.05);
        assert_relative_eq!(d.lambda2, 1e-6, epsilon = 1e-18);
        // σ_min = ε/2: λ² = 0.05² (1 − 1/4) = 1.875e-3.
        let j = diagonal_jacobian([1.0, 1.0, 1.0, 1.0, 1.0, 0.025]);
        let d = adaptive_damping(&config, &j, &mut terms);
        assert!(d.near_singular);
        assert_relative_eq!(d.sigma_min, 0.025, epsilon = 1e-12);
        assert_relative_eq!(d.lambda2, 1.875e-3, epsilon = 1e-12);
        // Singular: full damping.
        let j = diagonal_jacobian([1.0, 1.0, 1.0, 1.0, 1.0, 0.0]);
        let d = adaptive_damping(&config, &j, &mut terms);
        assert_relative_eq!(d.lambda2, 2.5e-3, epsilon = 1e-12);
    }

    #[test]
    fn sigma_min_certificate_is_a_lower_bound_and_exact_below_the_threshold() {
        let model = ArmModel::iiwa14();
        let mut data = model.new_data();
        let mut checked_bound = 0;
        let mut above = 0;
        for k in 0..400 {
            // Deterministic spread of configurations, including q = 0 (singular) at k = 0.
            let q: Vec<f64> = (0..7)
                .map(|i| {
                    let x = ((k * 7 + i) as f64 * 0.618_033_988_75).fract() * 2.0 - 1.0;
                    x * 2.0 * (k.min(1) as f64)
                })
                .collect();
            forward_kinematics(&model, &mut data, &q);
            let m = jacobian_gram(jacobian_at_tip(&model, &mut data));
            let exact = m.symmetric_eigenvalues().min().max(0.0).sqrt();
            let eps = 0.05;
            let got = sigma_min_if_below(&m, eps);
            if exact < eps {
                assert!((got - exact).abs() < 1e-12, "{k}: {got} vs {exact}");
            }
            assert!(got <= exact + 1e-9, "{k}: bound {got} above exact {exact}");
            if got >= eps {
                checked_bound += 1;
            }
            if exact >= eps {
                above += 1;
            }
        }
        // The certificate avoids the eigen-decomposition in most configurations.
        assert!(
            checked_bound * 10 >= above * 9,
            "{checked_bound} of {above}"
        );
        forward_kinematics(&model, &mut data, &PAPER_Q0_RAD);
        let m = jacobian_gram(jacobian_at_tip(&model, &mut data));
        assert!(sigma_min_if_below(&m, 0.05) >= 0.05);
    }
}
