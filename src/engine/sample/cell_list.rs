//! Cell list over a general periodic cell: finds every pair of particles (and periodic images)
//! closer than a cutoff in O(N).
//!
//! Works in fractional coordinates `s = H⁻¹ x`, with `n_k = ⌊w_k / cutoff⌋` bins along cell
//! vector k, where `w_k = |det H| / |a_i × a_j|` is the cell's width perpendicular to the two
//! other cell vectors. Two points closer than the cutoff then differ by at most one bin along
//! each cell vector, tilted cells included, so the 27 neighbouring bins are exact. When some
//! `n_k < 3` (few particles, small cell) it falls back to an all-pairs search over every image
//! that can lie within the cutoff.
//!
//! Owns: pair search for sample generation and overlap checks. May not touch: the engine's
//! neighbour lists (the engine keeps its own Verlet lists).

use crate::math::{Image, Matrix, Vector};

/// Width of the cell perpendicular to each pair of the other cell vectors (m).
pub fn perpendicular_widths(cell: &Matrix) -> [f64; 3] {
    let a = cell.column(0).into_owned();
    let b = cell.column(1).into_owned();
    let c = cell.column(2).into_owned();
    let v = cell.determinant().abs();
    [
        v / b.cross(&c).norm(),
        v / c.cross(&a).norm(),
        v / a.cross(&b).norm(),
    ]
}

/// Call `f(i, j, image, l)` once for every unordered pair `i ≤ j` (and periodic image) whose
/// centres are closer than `cutoff`, where `l = x_j + H·image − x_i` is computed from the
/// positions as given (which need not be wrapped into the cell; the image accounts for it).
/// Pairs `i == j` occur only with a non-zero image (a particle near its own image in a tiny
/// cell), once per ± image pair. The order of the calls is deterministic.
pub fn for_each_pair_within(
    cell: &Matrix,
    positions: &[Vector],
    cutoff: f64,
    mut f: impl FnMut(usize, usize, Image, Vector),
) {
    let n = positions.len();
    if n == 0 {
        return;
    }
    let Some(h_inv) = cell.try_inverse() else {
        return;
    };
    let widths = perpendicular_widths(cell);
    let nb: [usize; 3] = std::array::from_fn(|k| {
        let m = (widths[k] / cutoff).floor();
        if m.is_finite() && m >= 1.0 {
            (m as usize).min(1 << 20)
        } else {
            0
        }
    });
    // Wrapped fractional coordinates and how many cells each point was wrapped by.
    let mut frac = Vec::with_capacity(n);
    let mut wrap = Vec::with_capacity(n);
    for x in positions {
        let s = h_inv * x;
        let w: Image = std::array::from_fn(|k| s[k].floor() as i32);
        let mut sw = Vector::new(s[0] - w[0] as f64, s[1] - w[1] as f64, s[2] - w[2] as f64);
        for k in 0..3 {
            if sw[k] >= 1.0 {
                sw[k] = 0.0;
            }
        }
        frac.push(sw);
        wrap.push(w);
    }
    let branch = |i: usize, j: usize, img: Image| -> Vector {
        let shift = cell * Vector::new(img[0] as f64, img[1] as f64, img[2] as f64);
        positions[j] + shift - positions[i]
    };
    // Image relative to the given positions, from an image relative to the wrapped ones.
    let unwrap_image = |i: usize, j: usize, img: Image| -> Image {
        std::array::from_fn(|k| img[k] - wrap[j][k] + wrap[i][k])
    };
    let cut2 = cutoff * cutoff;

    if nb.iter().any(|&m| m < 3) {
        // All pairs, every image whose fractional offset can be within the cutoff.
        let range: [i32; 3] = std::array::from_fn(|k| 1 + (cutoff / widths[k]).ceil() as i32);
        for i in 0..n {
            for j in i..n {
                let ds = frac[j] - frac[i];
                for a in -range[0]..=range[0] {
                    for b in -range[1]..=range[1] {
                        for c in -range[2]..=range[2] {
                            let img = [a, b, c];
                            if i == j && img <= [0, 0, 0] {
                                continue; // self: only images with a positive leading index
                            }
                            let df = ds + Vector::new(a as f64, b as f64, c as f64);
                            let l = cell * df;
                            if l.norm_squared() < cut2 {
                                let im = unwrap_image(i, j, img);
                                f(i, j, im, branch(i, j, im));
                            }
                        }
                    }
                }
            }
        }
        return;
    }

    // Bin the particles (counting sort: deterministic order within each bin).
    let nbins = nb[0] * nb[1] * nb[2];
    let bin_of = |s: &Vector| -> [usize; 3] {
        std::array::from_fn(|k| ((s[k] * nb[k] as f64) as usize).min(nb[k] - 1))
    };
    let flat = |b: [usize; 3]| (b[0] * nb[1] + b[1]) * nb[2] + b[2];
    let mut start = vec![0usize; nbins + 1];
    let bins: Vec<[usize; 3]> = frac.iter().map(bin_of).collect();
    for b in &bins {
        start[flat(*b) + 1] += 1;
    }
    for k in 0..nbins {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut members = vec![0usize; n];
    for (i, b) in bins.iter().enumerate() {
        let fb = flat(*b);
        members[fill[fb]] = i;
        fill[fb] += 1;
    }
    for i in 0..n {
        let bi = bins[i];
        for da in -1i32..=1 {
            for db in -1i32..=1 {
                for dc in -1i32..=1 {
                    let d = [da, db, dc];
                    let mut nbk = [0usize; 3];
                    let mut img: Image = [0; 3];
                    for k in 0..3 {
                        let t = bi[k] as i32 + d[k];
                        let m = nb[k] as i32;
                        if t < 0 {
                            nbk[k] = (t + m) as usize;
                            img[k] = -1;
                        } else if t >= m {
                            nbk[k] = (t - m) as usize;
                            img[k] = 1;
                        } else {
                            nbk[k] = t as usize;
                        }
                    }
                    let fb = flat(nbk);
                    for &j in &members[start[fb]..start[fb + 1]] {
                        if j <= i {
                            continue;
                        }
                        let df = frac[j] + Vector::new(img[0] as f64, img[1] as f64, img[2] as f64)
                            - frac[i];
                        if (cell * df).norm_squared() < cut2 {
                            let im = unwrap_image(i, j, img);
                            f(i, j, im, branch(i, j, im));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(cell: &Matrix, x: &[Vector], cutoff: f64) -> Vec<(usize, usize, Image)> {
        let mut out = Vec::new();
        for i in 0..x.len() {
            for j in i..x.len() {
                for a in -5..=5 {
                    for b in -5..=5 {
                        for c in -5..=5 {
                            if i == j && [a, b, c] <= [0, 0, 0] {
                                continue;
                            }
                            let l = x[j] + cell * Vector::new(a as f64, b as f64, c as f64) - x[i];
                            if l.norm() < cutoff {
                                out.push((i, j, [a, b, c]));
                            }
                        }
                    }
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn grid_and_fallback_find_exactly_the_brute_force_pairs_in_a_tilted_cell() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let cell = Matrix::new(5.0, 1.3, -0.8, 0.0, 4.0, 0.9, 0.0, 0.0, 6.0);
        // Positions deliberately outside the cell: images must account for it.
        let x: Vec<Vector> = (0..150)
            .map(|_| {
                cell * Vector::new(
                    rng.gen_range(-1.0..2.0),
                    rng.gen_range(-1.0..2.0),
                    rng.gen_range(-1.0..2.0),
                )
            })
            .collect();
        for cutoff in [0.6, 1.1, 2.5] {
            let mut found = Vec::new();
            for_each_pair_within(&cell, &x, cutoff, |i, j, img, l| {
                let direct =
                    x[j] + cell * Vector::new(img[0] as f64, img[1] as f64, img[2] as f64) - x[i];
                assert!((direct - l).norm() < 1e-12);
                found.push((i, j, img));
            });
            found.sort();
            assert_eq!(found, brute(&cell, &x, cutoff), "cutoff {cutoff}");
            assert!(!found.is_empty());
        }
    }
}
