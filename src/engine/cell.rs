//! The periodic cell: matrix H (columns are the cell vectors), its velocity gradient L, and the
//! deformation update `H ← (I + Δt L) H`.
//!
//! Owns: H, H at the run start, L; the check that the cell stays wider than a safe multiple of
//! the largest diameter. May not touch: particles (they live in fractional coordinates, so the
//! affine motion is carried by H alone).

use super::error::EngineError;
use crate::math::{Matrix, Vector};

/// The smallest allowed cell width, in largest particle diameters. With a neighbour cut-off of
/// at most 1.5 largest diameters this keeps every pair within reach through one image only.
pub const MIN_WIDTH_IN_DIAMETERS: f64 = 4.0;

/// The periodic cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Cell matrix H (m), columns are the cell vectors; a point is `x = H s`.
    pub h: Matrix,
    /// H at the start of the run (for strains).
    pub h_run_start: Matrix,
    /// Velocity gradient L (1/s) applied during the current step: `dH/dt = L H`.
    pub l: Matrix,
}

impl Cell {
    /// A cell from its matrix. Errors if H is not finite or not right-handed.
    pub fn new(h: Matrix) -> Result<Cell, EngineError> {
        if h.iter().any(|v| !v.is_finite()) || h.determinant() <= 0.0 {
            return Err(EngineError::InvalidInput(format!(
                "cell matrix must be finite with positive determinant, got det = {}",
                h.determinant()
            )));
        }
        Ok(Cell {
            h,
            h_run_start: h,
            l: Matrix::zeros(),
        })
    }

    /// Volume `V = det H` (m³).
    pub fn volume_m3(&self) -> f64 {
        self.h.determinant()
    }

    /// `H⁻¹` (1/m). H is kept invertible by the minimum-width check.
    pub fn inverse(&self) -> Matrix {
        self.h.try_inverse().unwrap_or_else(Matrix::zeros)
    }

    /// Perpendicular widths of the cell along x, y, z: `w_a = V / |h_b × h_c|` (m), the
    /// distance between the two faces spanned by the other two cell vectors.
    pub fn widths_m(&self) -> [f64; 3] {
        let v = self.volume_m3();
        let c = |k: usize| -> Vector { self.h.column(k).into_owned() };
        [
            v / c(1).cross(&c(2)).norm(),
            v / c(2).cross(&c(0)).norm(),
            v / c(0).cross(&c(1)).norm(),
        ]
    }

    /// Errors if any width is below `MIN_WIDTH_IN_DIAMETERS × d_max`.
    pub fn check_size(&self, d_max_m: f64) -> Result<(), EngineError> {
        let min = MIN_WIDTH_IN_DIAMETERS * d_max_m;
        for (a, w) in self.widths_m().iter().enumerate() {
            if w.is_nan() || *w < min {
                return Err(EngineError::CellTooSmall {
                    axis: ['x', 'y', 'z'][a],
                    width_m: *w,
                    min_width_m: min,
                });
            }
        }
        Ok(())
    }

    /// One deformation step `H ← (D + Δt L_xz) H`: the diagonal factors `f_a = 1 + Δt L_aa`
    /// multiply the rows of H exactly (so a product of factors equal to one keeps V to
    /// round-off), and the shear rate `L_xz` adds `Δt L_xz` times row z to row x.
    /// Also records `L` (diagonal `(f_a − 1)/Δt`, and `L_xz`).
    pub fn deform(&mut self, factors: [f64; 3], l_xz_per_s: f64, dt_s: f64) {
        let old = self.h;
        for (a, fa) in factors.iter().enumerate() {
            for k in 0..3 {
                self.h[(a, k)] = fa * old[(a, k)];
            }
        }
        if l_xz_per_s != 0.0 {
            for k in 0..3 {
                self.h[(0, k)] += dt_s * l_xz_per_s * old[(2, k)];
            }
        }
        self.l = Matrix::zeros();
        for (a, fa) in factors.iter().enumerate() {
            self.l[(a, a)] = (fa - 1.0) / dt_s;
        }
        self.l[(0, 2)] = l_xz_per_s;
    }

    /// Logarithmic compressive strains `ε_a = −ln(H_aa / H_aa,0)` since the run start.
    pub fn strains(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| -(self.h[(a, a)] / self.h_run_start[(a, a)]).ln())
    }

    /// Engineering shear strain `γ = H_xz/H_zz − H_xz,0/H_zz,0` since the run start.
    pub fn shear_strain(&self) -> f64 {
        self.h[(0, 2)] / self.h[(2, 2)] - self.h_run_start[(0, 2)] / self.h_run_start[(2, 2)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_volume_factors_keep_volume_to_round_off() {
        let mut c = Cell::new(Matrix::from_diagonal(&Vector::new(1.0, 1.3, 0.7))).unwrap();
        let v0 = c.volume_m3();
        let dt: f64 = 1e-3;
        for _ in 0..100_000 {
            let fz: f64 = 1.0 - dt * 0.01;
            let fl = 1.0 / fz.sqrt();
            c.deform([fl, fl, fz], 0.0, dt);
        }
        // Axial strain 1e-3 · ... accumulated: ln(H_zz/H_zz0) = 1e5 ln(1 − 1e-5) ≈ −1.0.
        assert!(
            (c.strains()[2] - 1.000005).abs() < 1e-5,
            "{}",
            c.strains()[2]
        );
        // Round-off only: at most a few ulps per step over 1e5 steps.
        let drift = (c.volume_m3() / v0 - 1.0).abs();
        assert!(drift < 1e5 * 4.0 * f64::EPSILON, "{drift:e}");
    }

    #[test]
    fn shear_tilts_the_cell_at_the_given_rate() {
        let mut c = Cell::new(Matrix::identity() * 2.0).unwrap();
        for _ in 0..1000 {
            c.deform([1.0; 3], 0.5, 1e-3);
        }
        // γ = γ̇ t = 0.5 · 1 s.
        assert!((c.shear_strain() - 0.5).abs() < 1e-12);
        assert!((c.volume_m3() - 8.0).abs() < 1e-12);
        // The x width shrinks as the cell tilts: w_x = V/|h_y × h_z| = 2/sqrt(1+0.25).
        assert!((c.widths_m()[0] - 2.0 / 1.25f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn too_small_cell_is_an_error_naming_the_axis() {
        let c = Cell::new(Matrix::from_diagonal(&Vector::new(10.0, 3.0, 10.0))).unwrap();
        match c.check_size(1.0) {
            Err(EngineError::CellTooSmall { axis, .. }) => assert_eq!(axis, 'y'),
            other => panic!("expected CellTooSmall, got {other:?}"),
        }
    }
}
