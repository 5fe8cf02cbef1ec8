//! Stress servo: strain rate from the stress error and a stiffness estimated from the contacts.
//!
//! `ε̇ = g (σ_target − σ) / (K Δt)`, capped at `|ε̇| ≤ ε̇_max`, with
//! `K = (1/V) Σ_c k_n |l^c|² / 3` (Pa): the affine isotropic stiffness of the contact network
//! (under an isotropic strain ε each contact's normal force changes by `k_n |l| ε`, so
//! `Δp = (1/3V) Σ k_n |l|² ε`). Thus one step closes the fraction g of the error if the packing
//! responded affinely and at once; it responds softer and with a delay, so g is small
//! (default 0.02). With no contacts (K = 0) the rate is the cap, towards the target.

/// Stiffness estimate `K = Σ k_n |l|² / (3V)` (Pa).
#[inline]
pub fn stiffness_pa(sum_kn_l2: f64, volume_m3: f64) -> f64 {
    sum_kn_l2 / (3.0 * volume_m3)
}

/// Compressive strain rate for a stress error `σ_target − σ` (Pa).
#[inline]
pub fn rate(error_pa: f64, stiffness_pa: f64, gain: f64, dt_s: f64, max_rate_per_s: f64) -> f64 {
    let r = if stiffness_pa > 0.0 {
        gain * error_pa / (stiffness_pa * dt_s)
    } else {
        max_rate_per_s * error_pa.signum()
    };
    r.clamp(-max_rate_per_s, max_rate_per_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_is_gain_times_strain_error_per_step_and_capped() {
        // Error 100 Pa on K = 1e6 Pa: strain error 1e-4, g = 0.1, Δt = 1e-3 s → 1e-2 /s.
        assert!((rate(100.0, 1e6, 0.1, 1e-3, 1.0) - 1e-2).abs() < 1e-15);
        assert_eq!(rate(-1e9, 1e6, 0.1, 1e-3, 0.5), -0.5);
        assert_eq!(rate(3.0, 0.0, 0.1, 1e-3, 0.5), 0.5);
    }
}
