//! Overlap checks of a packing: the largest overlap by an O(N) cell-list search, and the
//! smallest gap by an independent O(N²) search over all pairs and images (for small N, to check
//! the first).
//!
//! Owns: geometric checks of a [`Packing`]. May not touch: the packing itself.

use super::cell_list::for_each_pair_within;
use super::Packing;
use crate::math::Vector;

/// Largest overlap `max(0, r_i + r_j − |l|)` over all pairs and periodic images (m), by a cell
/// list: O(N). Zero means no two spheres overlap (touching counts as no overlap).
pub fn max_overlap_m(packing: &Packing) -> f64 {
    let r_max = packing.radii.iter().cloned().fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    for_each_pair_within(
        &packing.cell,
        &packing.positions,
        2.0 * r_max,
        |i, j, _img, l| {
            let ov = packing.radii[i] + packing.radii[j] - l.norm();
            worst = worst.max(ov);
        },
    );
    worst
}

/// The pair `(i, j, δ / min(r_i, r_j))` with the largest relative overlap, over all pairs and
/// periodic images, by a cell list: O(N); `None` if no two spheres overlap. Coincident centres
/// give a ratio of at least 2. `None` also for a cell narrower than four largest diameters
/// (the engine refuses it with its own message; its images would make the search unbounded).
pub fn deepest_overlap(packing: &Packing) -> Option<(usize, usize, f64)> {
    let r_max = packing.radii.iter().cloned().fold(0.0, f64::max);
    let h = &packing.cell;
    let (a, b, c) = (h.column(0), h.column(1), h.column(2));
    let volume = a.dot(&b.cross(&c)).abs();
    let narrowest = [b.cross(&c), c.cross(&a), a.cross(&b)]
        .iter()
        .map(|n| volume / n.norm())
        .fold(f64::INFINITY, f64::min);
    if !(r_max.is_finite() && narrowest.is_finite() && narrowest >= 8.0 * r_max) {
        return None;
    }
    let mut worst: Option<(usize, usize, f64)> = None;
    // At least 2 r_max (every overlap); at most 50³ cells, however small the spheres.
    let cutoff = f64::max(2.0 * r_max, narrowest / 50.0);
    for_each_pair_within(
        &packing.cell,
        &packing.positions,
        cutoff,
        |i, j, _img, l| {
            let (ri, rj) = (packing.radii[i], packing.radii[j]);
            let ratio = (ri + rj - l.norm()) / ri.min(rj);
            if ratio > 0.0 && worst.is_none_or(|w| ratio > w.2) {
                worst = Some((i.min(j), i.max(j), ratio));
            }
        },
    );
    worst
}

/// Smallest surface gap `|l| − r_i − r_j` over all pairs `i < j` and their periodic images
/// within two cells, and over each particle and its own images (m), by brute force: O(N²),
/// independent of the cell list. Negative means an overlap. Needs at least 2 particles (or one
/// with its images); returns +∞ for an empty packing.
pub fn min_gap_brute_force_m(packing: &Packing) -> f64 {
    let h = &packing.cell;
    let Some(h_inv) = h.try_inverse() else {
        return f64::NEG_INFINITY;
    };
    let x = &packing.positions;
    let r = &packing.radii;
    let mut gap = f64::INFINITY;
    for i in 0..x.len() {
        for j in i..x.len() {
            let ds = h_inv * (x[j] - x[i]);
            let ds = ds.map(|c| c - c.round());
            for a in -2..=2 {
                for b in -2..=2 {
                    for c in -2..=2 {
                        if i == j && (a, b, c) == (0, 0, 0) {
                            continue;
                        }
                        let l = h * (ds + Vector::new(a as f64, b as f64, c as f64));
                        gap = gap.min(l.norm() - r[i] - r[j]);
                    }
                }
            }
        }
    }
    gap
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Matrix;

    fn two(cell: Matrix, a: Vector, b: Vector, r: f64) -> Packing {
        Packing {
            cell,
            positions: vec![a, b],
            radii: vec![r, r],
            density_kg_per_m3: vec![1.0, 1.0],
            velocities: None,
        }
    }

    #[test]
    fn deepest_overlap_names_the_pair_and_its_ratio() {
        // Radii 0.25 m, centres 0.4 m apart through the boundary: δ = 0.1 m = 40 % of r.
        let p = two(
            Matrix::identity() * 10.0,
            Vector::new(0.1, 5.0, 5.0),
            Vector::new(9.7, 5.0, 5.0),
            0.25,
        );
        let (i, j, ratio) = deepest_overlap(&p).unwrap();
        assert_eq!((i, j), (0, 1));
        assert!((ratio - 0.4).abs() < 1e-12, "{ratio}");
        // Coincident centres: δ = 2r, ratio 2.
        let c = Vector::new(3.0, 3.0, 3.0);
        let q = two(Matrix::identity() * 10.0, c, c, 0.25);
        assert!((deepest_overlap(&q).unwrap().2 - 2.0).abs() < 1e-12);
        // Apart: none.
        let f = two(
            Matrix::identity() * 10.0,
            c,
            c + Vector::new(1.0, 0.0, 0.0),
            0.25,
        );
        assert_eq!(deepest_overlap(&f), None);
    }

    #[test]
    fn hand_built_overlap_across_the_boundary_is_measured_exactly() {
        // Centres at x = 0.1 and 9.7 in a 10 m cube: 0.4 m apart through the boundary; radii
        // 0.25 → overlap 0.1 m, gap −0.1 m.
        let p = two(
            Matrix::identity() * 10.0,
            Vector::new(0.1, 5.0, 5.0),
            Vector::new(9.7, 5.0, 5.0),
            0.25,
        );
        assert!((max_overlap_m(&p) - 0.1).abs() < 1e-12);
        assert!((min_gap_brute_force_m(&p) + 0.1).abs() < 1e-12);
        // Move one away: gap 5 − 0.5 = 4.5 m (nearest image is direct), no overlap.
        let q = two(
            Matrix::identity() * 10.0,
            Vector::new(2.5, 5.0, 5.0),
            Vector::new(7.5, 5.0, 5.0),
            0.25,
        );
        assert_eq!(max_overlap_m(&q), 0.0);
        assert!((min_gap_brute_force_m(&q) - 4.5).abs() < 1e-12);
    }

    #[test]
    fn overlap_through_a_tilted_cell_image() {
        // Cell vectors a = (4,0,0), b = (1.5,4,0), c = (0,0,4); particle 2 sits at x₁ + b − (0,0.3,0)…
        // minus b it is 0.3 m below particle 1 in y and 0 in x: overlap 2·0.2 − 0.3 = 0.1 m.
        let cell = Matrix::new(4.0, 1.5, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 4.0);
        let a = Vector::new(1.0, 0.5, 2.0);
        let b = a + cell.column(1) - Vector::new(0.0, 0.3, 0.0);
        let p = two(cell, a, b, 0.2);
        assert!((max_overlap_m(&p) - 0.1).abs() < 1e-12);
        assert!((min_gap_brute_force_m(&p) + 0.1).abs() < 1e-12);
    }
}
