//! The linear spring–dashpot contact law with an incremental, Coulomb-capped tangential spring.
//!
//! For a contact with unit normal `n̂` (from i to j), overlap `δ > 0` and relative velocity
//! `v_rel` of j's contact point with respect to i's:
//! - normal: elastic `f_n = k_n δ ≥ 0`, dashpot `−c (v_rel · n̂)`, both acting on j along `n̂`;
//! - tangential: the history force `f_t` (on j) is first rotated onto the current tangent plane
//!   (normal component removed, magnitude kept), then incremented by `−k_s v_t Δt` with
//!   `v_t = v_rel − (v_rel · n̂) n̂`, then capped at `|f_t| ≤ μ f_n` (elastic f_n). The contact is
//!   sliding when `|f_t| ≥ (1 − 10⁻⁹) μ f_n`.
//!
//! Owns: the force of one contact from its geometry and history. May not touch: anything else.

use crate::math::Vector;

/// Relative tolerance of the sliding flag on the Coulomb limit.
pub const SLIDING_TOLERANCE: f64 = 1e-9;

/// How the tangential history follows the contact plane and what caps it: jam's own law, or
/// the conventions of LAMMPS's pair `gran/hooke/history` (for side-by-side runs only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Conventions {
    /// jam: the history is rotated onto the new tangent plane keeping its magnitude, and
    /// capped at μ times the elastic normal force.
    #[default]
    Jam,
    /// LAMMPS `gran/hooke/history`: the history is projected onto the new tangent plane (its
    /// normal component dropped, magnitude not restored), and capped at μ times the magnitude
    /// of the total normal force, dashpot included.
    Lammps,
}

/// Coefficients of the law for one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSpring {
    /// Normal stiffness k_n (N/m).
    pub kn_n_per_m: f64,
    /// Tangential stiffness k_s (N/m).
    pub ks_n_per_m: f64,
    /// Coulomb coefficient μ.
    pub friction: f64,
    /// History rotation and Coulomb limit conventions.
    pub conventions: Conventions,
}

/// The force of one contact, on j (the opposite acts on i).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Elastic normal force magnitude `k_n δ` (N).
    pub fn_elastic: f64,
    /// Elastic tangential force on j after rotation, increment and cap (N); the new history.
    pub ft: Vector,
    /// Normal dashpot force on j (N).
    pub f_viscous: Vector,
    /// Whether `f_t` sits on the Coulomb limit.
    pub sliding: bool,
}

impl LinearSpring {
    /// Evaluates the law. `n` unit normal from i to j, `overlap_m > 0`, `v_rel` relative
    /// velocity of the contact points (m/s), `ft_prev` the history, `dashpot` the normal
    /// dashpot coefficient (N s/m), `dt_s` the step.
    #[inline(always)]
    pub fn force(
        &self,
        n: &Vector,
        overlap_m: f64,
        v_rel: &Vector,
        ft_prev: &Vector,
        dashpot: f64,
        dt_s: f64,
    ) -> ContactForce {
        let fn_elastic = self.kn_n_per_m * overlap_m;
        let vn = v_rel.dot(n);
        let f_viscous = n * (-dashpot * vn);
        if self.friction == 0.0 || self.ks_n_per_m == 0.0 {
            return ContactForce {
                fn_elastic,
                ft: Vector::zeros(),
                f_viscous,
                sliding: false,
            };
        }
        let (ft_rot, normal_for_limit) = match self.conventions {
            Conventions::Jam => (rotate_onto_plane(ft_prev, n), fn_elastic),
            Conventions::Lammps => (
                ft_prev - n * ft_prev.dot(n),
                (fn_elastic - dashpot * vn).abs(),
            ),
        };
        let v_t = v_rel - n * vn;
        let mut ft = ft_rot - v_t * (self.ks_n_per_m * dt_s);
        let limit = self.friction * normal_for_limit;
        let mag = ft.norm();
        // The Coulomb cap without a branch: the scale is `min(1, μ f_n / |f_t|)`, which is 1
        // for a sticking contact and also when `|f_t| = 0` (`x/0` is ∞ or NaN, and
        // `f64::min` returns the other operand for NaN).
        ft *= (limit / mag).min(1.0);
        // A capped force has |f_t| = limit to round-off (far inside the tolerance), so the
        // magnitude before the cap decides.
        let sliding = mag >= (1.0 - SLIDING_TOLERANCE) * limit;
        ContactForce {
            fn_elastic,
            ft,
            f_viscous,
            sliding,
        }
    }
}

/// Removes the normal component of `f` and rescales it to its old magnitude.
#[inline(always)]
pub fn rotate_onto_plane(f: &Vector, n: &Vector) -> Vector {
    let mag2 = f.norm_squared();
    if mag2 == 0.0 {
        return Vector::zeros();
    }
    let p = f - n * f.dot(n);
    let pm2 = p.norm_squared();
    if pm2 == 0.0 {
        Vector::zeros()
    } else {
        // |f| / |p| with one square root.
        p * (mag2 / pm2).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: LinearSpring = LinearSpring {
        kn_n_per_m: 1.0e5,
        ks_n_per_m: 5.0e4,
        friction: 0.5,
        conventions: Conventions::Jam,
    };

    /// A sphere pressed with `f_n = k_n δ = 100 N` and moved tangentially by steps of
    /// `u = v Δt`: it sticks with `f_t = k_s u` below `μ f_n = 50 N` (u < 1 mm), and slides at
    /// exactly `μ f_n` beyond.
    #[test]
    fn sticks_below_coulomb_and_slides_at_it() {
        let n = Vector::new(0.0, 0.0, 1.0);
        let dt = 1e-4;
        let v = Vector::new(0.1, 0.0, 0.0); // 1e-5 m per step
        let mut ft = Vector::zeros();
        for step in 1..=200 {
            let c = LAW.force(&n, 1e-3, &v, &ft, 0.0, dt);
            ft = c.ft;
            let u = step as f64 * 1e-5;
            if u < 0.99e-3 {
                // f_t on j opposes the motion of j: −k_s u.
                assert!((ft.x + LAW.ks_n_per_m * u).abs() < 1e-9 * LAW.ks_n_per_m * u);
                assert!(!c.sliding, "sliding at u = {u}");
            } else if u > 1.01e-3 {
                assert!((ft.norm() - 50.0).abs() < 1e-12);
                assert!(c.sliding);
            }
            assert!((c.fn_elastic - 100.0).abs() < 1e-9);
        }
        // Reversing the motion unloads elastically from the limit: −50 + k_s · 1e-5 = −49.5.
        let c = LAW.force(&n, 1e-3, &(-v), &ft, 0.0, dt);
        assert!((c.ft.x + 49.5).abs() < 1e-9 && !c.sliding);
    }

    /// LAMMPS's conventions: a history tilted by θ out of the new tangent plane keeps only its
    /// projection, |f_t| cos θ, and the cap is μ |k_n δ − c v_n| (dashpot included).
    #[test]
    fn lammps_conventions_project_the_history_and_cap_on_the_total_normal_force() {
        let law = LinearSpring {
            conventions: Conventions::Lammps,
            ..LAW
        };
        let theta: f64 = 0.1;
        let n = Vector::new(theta.sin(), 0.0, theta.cos());
        let ft = Vector::new(3.0, 0.0, 0.0);
        // No motion: only the projection acts; far below the cap (μ k_n δ = 50 N).
        let c = law.force(&n, 1e-3, &Vector::zeros(), &ft, 0.0, 1e-5);
        assert!((c.ft.norm() - 3.0 * theta.cos()).abs() < 1e-12);
        assert!(c.ft.dot(&n).abs() < 1e-15);
        // Approaching at v_n = −100 m/s with c = 0.5 N s/m: total normal force 100 + 50 N, cap
        // μ · 150 = 75 N; a history of 60 N stays (jam's elastic cap would make it 50 N).
        let n = Vector::new(0.0, 0.0, 1.0);
        let big = Vector::new(60.0, 0.0, 0.0);
        let v = Vector::new(0.0, 0.0, -100.0);
        let c = law.force(&n, 1e-3, &v, &big, 0.5, 1e-5);
        assert!((c.ft.x - 60.0).abs() < 1e-12 && !c.sliding);
        let c = LAW.force(&n, 1e-3, &v, &big, 0.5, 1e-5);
        assert!((c.ft.x - 50.0).abs() < 1e-12 && c.sliding);
    }

    #[test]
    fn history_is_rotated_with_the_contact_keeping_its_magnitude() {
        let ft = Vector::new(3.0, 0.0, 0.0);
        let theta: f64 = 0.1;
        let n = Vector::new(theta.sin(), 0.0, theta.cos());
        let r = rotate_onto_plane(&ft, &n);
        assert!(r.dot(&n).abs() < 1e-15);
        assert!((r.norm() - 3.0).abs() < 1e-14);
    }

    #[test]
    fn dashpot_opposes_the_normal_relative_velocity() {
        let n = Vector::new(1.0, 0.0, 0.0);
        let c = LAW.force(
            &n,
            1e-4,
            &Vector::new(-2.0, 0.0, 0.0),
            &Vector::zeros(),
            3.0,
            1e-5,
        );
        // Approaching (v_n = −2 m/s) gives a repulsive dashpot force 6 N on j.
        assert!((c.f_viscous.x - 6.0).abs() < 1e-15);
    }
}
