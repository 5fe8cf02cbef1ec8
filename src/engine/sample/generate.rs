//! Overlap-free generation of a packing at a solid fraction φ0 in a cubic periodic cell.
//!
//! Owns: the generation algorithm. May not touch: the engine (the result is a [`Packing`]).

use super::cell_list::for_each_pair_within;
use super::error::SampleError;
use super::overlap::max_overlap_m;
use super::psd::Psd;
use super::Packing;
use crate::math::{Matrix, Vector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Upper bound (exclusive) on φ0: the densest sphere packing, π/√18 ≈ 0.7405, rounded down.
pub const PHI0_MAX: f64 = 0.74;
/// Solid fraction of the random sequential insertion (when φ0 is larger).
pub const PHI_INSERTION: f64 = 0.25;
/// Relative radius inflation used during overlap removal (see the module docs).
const INFLATION: f64 = 1e-6;
/// FIRE iterations allowed for one growth step before the step is halved.
const MAX_ITERATIONS_PER_STEP: usize = 4000;
/// Smallest relative growth step in φ before giving up.
const MIN_PHI_STEP: f64 = 2e-4;

/// What the generation did, for reports and tests.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerationStats {
    /// Solid fraction of the insertion phase.
    pub phi_insertion: f64,
    /// Accepted growth steps.
    pub growth_steps: usize,
    /// Growth steps that were rejected (overlaps not removed in time) and retried smaller.
    pub rejected_steps: usize,
    /// FIRE iterations over all steps, rejected ones included.
    pub fire_iterations: usize,
    /// Smallest relative surface gap `min (|l| − r_i − r_j) / r_min` found by the final check of
    /// the pairs closer than the Verlet cutoff (≥ 0).
    pub min_relative_gap: f64,
}

/// Generate `n` spheres of the size distribution `psd` and material density
/// `density_kg_per_m3`, without overlap, at solid fraction `phi0` in a cubic periodic cell
/// (see the module docs for the algorithm). Deterministic for `seed`.
pub fn generate(
    n: usize,
    psd: &Psd,
    density_kg_per_m3: f64,
    phi0: f64,
    seed: u64,
) -> Result<Packing, SampleError> {
    generate_with_stats(n, psd, density_kg_per_m3, phi0, seed).map(|(p, _)| p)
}

/// [`generate`], also returning what the generation did.
///
/// Random sequential insertion stalls near φ ≈ 0.38 for equal spheres (and the Toyoura grading
/// is not much better), so the generator works in two phases, as the language spec says:
///
/// 1. **Insertion.** The diameters are drawn from the PSD (by number, seeded), sorted largest
///    first, and inserted one by one at uniformly random positions of a cube sized for
///    φ_ins = min(φ0, 0.25), rejecting any overlap (cell list of bins ≥ d_max).
/// 2. **Growth with overlap removal.** All radii grow by a common factor s in that fixed cube
///    (equivalent to an affine shrink of the cell), in adaptive steps of φ (first +10 %, larger
///    after easy steps, halved after failed ones). After each step the overlaps are removed by a
///    FIRE minimisation (Bitzek et al., PRL 97, 170201, 2006) of the frictionless harmonic
///    overlap energy `E = ½ Σ δ_ij²` with unit masses, using Verlet lists with a skin. During
///    the minimisation the radii are inflated by a relative margin η = 1e-6 and the step counts
///    as converged when the largest inflated overlap is below `η·r_min`; deflating then leaves
///    every true gap strictly positive (≥ η(r_i + r_j − r_min) > 0).
///
/// At φ0 the cube is rescaled to the side `L = (Σ V_p / φ0)^{1/3}` exactly, so φ = φ0 up to
/// round-off, the positions are wrapped into `[0, L)³` and velocities are absent (at rest).
/// Everything is sequential and seeded: the same input gives the same packing bit for bit.
pub fn generate_with_stats(
    n: usize,
    psd: &Psd,
    density_kg_per_m3: f64,
    phi0: f64,
    seed: u64,
) -> Result<(Packing, GenerationStats), SampleError> {
    if n == 0 {
        return Err(SampleError::Generation(
            "a sample needs at least one particle".into(),
        ));
    }
    if !(density_kg_per_m3.is_finite() && density_kg_per_m3 > 0.0) {
        return Err(SampleError::Generation(format!(
            "density must be positive, got {density_kg_per_m3} kg/m^3"
        )));
    }
    if !(phi0 > 0.0 && phi0 < PHI0_MAX) {
        return Err(SampleError::Generation(format!(
            "phi0 must be in (0, {PHI0_MAX}) (the densest sphere packing is 0.7405), got {phi0}"
        )));
    }
    psd.validate()?;
    let mut radii: Vec<f64> = psd
        .sample_diameters(n, seed)?
        .into_iter()
        .map(|d| 0.5 * d)
        .collect();
    radii.sort_by(|a, b| b.total_cmp(a)); // largest first
    let r_max = radii[0];
    let r_min = radii[n - 1];
    let volume_solid: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let side_final = (volume_solid / phi0).cbrt();
    if side_final < 4.0 * r_max {
        return Err(SampleError::Generation(format!(
            "{n} particles at phi0 = {phi0} fill a cube of side {side_final:.3e} m, less than twice the largest diameter {:.3e} m: a periodic cell that small lets a sphere touch two images of another; use more particles",
            2.0 * r_max
        )));
    }

    let phi_ins = phi0.min(PHI_INSERTION);
    let side = (volume_solid / phi_ins).cbrt();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1); // the PSD sampler uses stream 0 of the same seed
    let mut x = insert(&radii, side, &mut rng)?;

    let mut stats = GenerationStats {
        phi_insertion: phi_ins,
        growth_steps: 0,
        rejected_steps: 0,
        fire_iterations: 0,
        min_relative_gap: 0.0,
    };
    let cell_ins = Matrix::identity() * side;
    let mut phi = phi_ins;
    let mut step = 0.10; // relative increase of φ per growth step
    while phi < phi0 {
        let phi_next = (phi * (1.0 + step)).min(phi0);
        let scale = (phi_next / phi_ins).cbrt() * (1.0 + INFLATION);
        let grown: Vec<f64> = radii.iter().map(|r| r * scale).collect();
        let tolerance = INFLATION * r_min * scale;
        let mut trial = x.clone();
        let outcome = remove_overlaps(&cell_ins, &mut trial, &grown, tolerance);
        stats.fire_iterations += outcome.iterations;
        if outcome.converged {
            x = trial;
            phi = phi_next;
            stats.growth_steps += 1;
            if outcome.iterations < MAX_ITERATIONS_PER_STEP / 8 {
                step = (step * 1.5).min(0.25);
            }
        } else {
            stats.rejected_steps += 1;
            step *= 0.5;
            if step < MIN_PHI_STEP {
                return Err(SampleError::Generation(format!(
                    "could not remove the overlaps beyond phi = {phi:.4} on the way to phi0 = {phi0}: the frictionless packing is close to jamming there (about 0.64 for equal spheres, higher for wide size distributions); use a lower phi0 and compress the sample in the engine"
                )));
            }
        }
    }

    // Exact rescale to φ0 (side_final = (Σ V_p / φ0)^⅓) and wrap into the cell.
    let c = side_final / side;
    let positions: Vec<Vector> = x
        .iter()
        .map(|p| {
            (p * c).map(|v| {
                let w = v - side_final * (v / side_final).floor();
                if w >= side_final || w < 0.0 {
                    0.0
                } else {
                    w
                }
            })
        })
        .collect();
    let packing = Packing {
        cell: Matrix::identity() * side_final,
        positions,
        radii,
        density_kg_per_m3: vec![density_kg_per_m3; n],
        velocities: None,
    };
    let overlap = max_overlap_m(&packing);
    if overlap > 0.0 {
        return Err(SampleError::Generation(format!(
            "internal check failed: an overlap of {overlap:.3e} m remained after generation; please report this with the seed"
        )));
    }
    let mut min_gap = f64::INFINITY;
    for_each_pair_within(
        &packing.cell,
        &packing.positions,
        2.0 * r_max + r_min,
        |i, j, _, l| {
            min_gap = min_gap.min(l.norm() - packing.radii[i] - packing.radii[j]);
        },
    );
    stats.min_relative_gap = if min_gap.is_finite() {
        min_gap / r_min
    } else {
        f64::INFINITY
    };
    Ok((packing, stats))
}

/// Random sequential insertion, in the given order, into a cube of side `side`.
fn insert(radii: &[f64], side: f64, rng: &mut ChaCha8Rng) -> Result<Vec<Vector>, SampleError> {
    let n = radii.len();
    let d_max = 2.0 * radii[0];
    let nb = ((side / d_max).floor() as usize).clamp(1, 1 << 10);
    let use_grid = nb >= 3;
    let nb = if use_grid { nb } else { 1 };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nb * nb * nb];
    let bin_index = |p: &Vector| -> [usize; 3] {
        std::array::from_fn(|k| ((p[k] / side * nb as f64) as usize).min(nb - 1))
    };
    let flat = |b: [usize; 3]| (b[0] * nb + b[1]) * nb + b[2];
    let min_image = |d: Vector| d.map(|c| c - side * (c / side).round());
    let mut x: Vec<Vector> = Vec::with_capacity(n);
    const MAX_ATTEMPTS: usize = 1_000_000;
    for (i, &ri) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..MAX_ATTEMPTS {
            let p = Vector::new(
                side * rng.gen::<f64>(),
                side * rng.gen::<f64>(),
                side * rng.gen::<f64>(),
            );
            let b = bin_index(&p);
            let free = |j: u32| {
                let j = j as usize;
                let reach = ri + radii[j];
                min_image(x[j] - p).norm_squared() >= reach * reach
            };
            let ok = if use_grid {
                let mut ok = true;
                'search: for da in [nb - 1, 0, 1] {
                    for db in [nb - 1, 0, 1] {
                        for dc in [nb - 1, 0, 1] {
                            let nbk = [(b[0] + da) % nb, (b[1] + db) % nb, (b[2] + dc) % nb];
                            if !bins[flat(nbk)].iter().all(|&j| free(j)) {
                                ok = false;
                                break 'search;
                            }
                        }
                    }
                }
                ok
            } else {
                (0..i as u32).all(free)
            };
            if ok {
                bins[flat(b)].push(i as u32);
                x.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(SampleError::Generation(format!(
                "random insertion stalled at particle {i} of {n} (phi = {PHI_INSERTION}) after {MAX_ATTEMPTS} attempts; this should not happen below phi = 0.3, please report the size distribution"
            )));
        }
    }
    Ok(x)
}

struct Outcome {
    converged: bool,
    iterations: usize,
}

/// A Verlet list: pairs `(i, j, H·image)` closer than `R_i + R_j + skin` at build time.
struct VerletList {
    pairs: Vec<(u32, u32, Vector)>,
    built_at: Vec<Vector>,
    skin: f64,
}

impl VerletList {
    fn build(cell: &Matrix, x: &[Vector], radii: &[f64], skin: f64) -> Self {
        let r_max = radii.iter().cloned().fold(0.0, f64::max);
        let mut pairs = Vec::new();
        for_each_pair_within(cell, x, 2.0 * r_max + skin, |i, j, img, l| {
            let reach = radii[i] + radii[j] + skin;
            if l.norm_squared() < reach * reach {
                let shift = cell * Vector::new(img[0] as f64, img[1] as f64, img[2] as f64);
                pairs.push((i as u32, j as u32, shift));
            }
        });
        VerletList {
            pairs,
            built_at: x.to_vec(),
            skin,
        }
    }

    /// Whether some particle moved more than half the skin since the build.
    fn stale(&self, x: &[Vector]) -> bool {
        let limit = 0.25 * self.skin * self.skin;
        x.iter()
            .zip(&self.built_at)
            .any(|(a, b)| (a - b).norm_squared() > limit)
    }
}

/// Harmonic overlap forces `F = δ n` (unit stiffness) into `f`; returns the largest overlap.
fn overlap_forces(list: &VerletList, x: &[Vector], radii: &[f64], f: &mut [Vector]) -> f64 {
    f.iter_mut().for_each(|v| *v = Vector::zeros());
    let mut worst: f64 = 0.0;
    for &(i, j, shift) in &list.pairs {
        let (i, j) = (i as usize, j as usize);
        let l = x[j] + shift - x[i];
        let reach = radii[i] + radii[j];
        let d2 = l.norm_squared();
        if d2 < reach * reach {
            let d = d2.sqrt();
            let overlap = reach - d;
            worst = worst.max(overlap);
            if d > 0.0 {
                let push = l * (overlap / d);
                f[j] += push;
                f[i] -= push;
            }
        }
    }
    worst
}

/// FIRE minimisation of `½ Σ δ²` with unit masses until the largest overlap is below
/// `tolerance` (m), within [`MAX_ITERATIONS_PER_STEP`] iterations. Positions stay unwrapped.
fn remove_overlaps(cell: &Matrix, x: &mut [Vector], radii: &[f64], tolerance: f64) -> Outcome {
    const DT0: f64 = 0.05;
    const DT_MAX: f64 = 0.3;
    const N_MIN: usize = 5;
    const F_INC: f64 = 1.1;
    const F_DEC: f64 = 0.5;
    const ALPHA0: f64 = 0.1;
    const F_ALPHA: f64 = 0.99;
    let n = x.len();
    let r_min = radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let skin = 0.5 * r_min;
    let mut list = VerletList::build(cell, x, radii, skin);
    let mut f = vec![Vector::zeros(); n];
    let mut v = vec![Vector::zeros(); n];
    let (mut dt, mut alpha, mut n_pos) = (DT0, ALPHA0, 0usize);
    let mut worst = overlap_forces(&list, x, radii, &mut f);
    for it in 0..MAX_ITERATIONS_PER_STEP {
        if worst < tolerance {
            return Outcome {
                converged: true,
                iterations: it,
            };
        }
        let power: f64 = f.iter().zip(&v).map(|(a, b)| a.dot(b)).sum();
        if power > 0.0 {
            let v_norm = v.iter().map(|a| a.norm_squared()).sum::<f64>().sqrt();
            let f_norm = f.iter().map(|a| a.norm_squared()).sum::<f64>().sqrt();
            if f_norm > 0.0 {
                let mix = alpha * v_norm / f_norm;
                for (vi, fi) in v.iter_mut().zip(&f) {
                    *vi = *vi * (1.0 - alpha) + fi * mix;
                }
            }
            if n_pos > N_MIN {
                dt = (dt * F_INC).min(DT_MAX);
                alpha *= F_ALPHA;
            }
            n_pos += 1;
        } else {
            v.iter_mut().for_each(|a| *a = Vector::zeros());
            dt *= F_DEC;
            alpha = ALPHA0;
            n_pos = 0;
        }
        for ((xi, vi), fi) in x.iter_mut().zip(v.iter_mut()).zip(&f) {
            *vi += fi * dt;
            *xi += *vi * dt;
        }
        if list.stale(x) {
            list = VerletList::build(cell, x, radii, skin);
        }
        worst = overlap_forces(&list, x, radii, &mut f);
    }
    Outcome {
        converged: worst < tolerance,
        iterations: MAX_ITERATIONS_PER_STEP,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::sample::overlap::min_gap_brute_force_m;

    #[test]
    fn small_monodisperse_sample_is_overlap_free_at_phi0() {
        let psd = Psd::Mono { d_m: 1e-3 };
        let (p, stats) = generate_with_stats(200, &psd, 2650.0, 0.55, 3).unwrap();
        assert!((p.solid_fraction() - 0.55).abs() < 1e-12);
        assert!(min_gap_brute_force_m(&p) > 0.0);
        assert_eq!(max_overlap_m(&p), 0.0);
        assert!(stats.growth_steps >= 1);
        assert!(p
            .positions
            .iter()
            .all(|x| x.iter().all(|&c| (0.0..p.cell[(0, 0)]).contains(&c))));
    }

    #[test]
    fn bad_requests_are_errors() {
        let psd = Psd::Mono { d_m: 1e-3 };
        assert!(generate(100, &psd, 2650.0, 0.74, 1).is_err());
        assert!(generate(100, &psd, 2650.0, 0.0, 1).is_err());
        assert!(generate(100, &psd, -1.0, 0.5, 1).is_err());
        assert!(generate(0, &psd, 2650.0, 0.5, 1).is_err());
        let e = generate(3, &psd, 2650.0, 0.5, 1).unwrap_err();
        assert!(e.to_string().contains("use more particles"), "{e}");
    }
}
