//! Strain-rate control: compressive rates to deformation factors, boundary velocities, and the
//! constant-volume closure.

use crate::engine::control::AxisControl;

/// Factor `f = 1 − Δt ε̇` of a compressive rate ε̇ (compression positive).
#[inline]
pub fn factor(rate_per_s: f64, dt_s: f64) -> f64 {
    1.0 - dt_s * rate_per_s
}

/// Compressive strain rate of a boundary moving inwards at v: `ε̇ = v / H_aa`.
#[inline]
pub fn boundary_rate(velocity_m_per_s: f64, length_m: f64) -> f64 {
    velocity_m_per_s / length_m
}

/// Sets the factors of the `ConstantVolume` axes to `(Π_others f)^(−1/n_cv)` so that the
/// product of the three factors, hence V for a triangular H, is one to round-off.
pub fn constant_volume(axes: &[AxisControl; 3], factors: &mut [f64; 3]) {
    let is_cv = |a: usize| matches!(axes[a], AxisControl::ConstantVolume);
    let n_cv = (0..3).filter(|&a| is_cv(a)).count();
    if n_cv == 0 {
        return;
    }
    let others: f64 = (0..3).filter(|&a| !is_cv(a)).map(|a| factors[a]).product();
    let f = if n_cv == 1 {
        1.0 / others
    } else {
        1.0 / others.sqrt()
    };
    for (a, fa) in factors.iter_mut().enumerate() {
        if is_cv(a) {
            *fa = f;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_volume_closure_makes_the_product_one() {
        let axes = [
            AxisControl::ConstantVolume,
            AxisControl::ConstantVolume,
            AxisControl::StrainRate { rate_per_s: 3.0 },
        ];
        let mut f = [1.0, 1.0, factor(3.0, 1e-4)];
        constant_volume(&axes, &mut f);
        assert!((f[0] * f[1] * f[2] - 1.0).abs() < 2e-16);
        // Laterals extend by sqrt: f_x = (1 − 3e-4)^(−1/2).
        assert!((f[0] - (1.0f64 - 3e-4).powf(-0.5)).abs() < 1e-16);
    }
}
