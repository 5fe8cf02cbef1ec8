//! Neighbour search: a cell list binned in fractional coordinates, feeding a Verlet list with a
//! skin, rebuilt only when some pair could have come within reach.
//!
//! Owns: the reference state of the last build, the bins, the build of the sorted pair list.
//! May not touch: the contact history (it hands the new list to the store's merge).

use super::cell::Cell;
use super::contact::store::{Contact, ContactStore};
use super::error::EngineError;
use super::particles::Particles;
use crate::math::{Matrix, PairImage, Vector};
use rayon::prelude::*;

/// Verlet list state.
///
/// Rule. A pair (i, j) is listed when `|l| < r_i + r_j + skin` at the build (subscript b). Since
/// the build, with `l = H (s_j + image − s_i)`, a branch vector has changed by
/// `Δl = H (Δs_j − Δs_i) + (H − H_b) H_b⁻¹ l_b`: each particle's own motion measured in the
/// present cell, plus the cell's deformation since the build applied to the branch vector at
/// the build. So `|l| ≥ (1 − ε) |l_b| − 2 max_k |H Δs_k|` with `ε = ‖H H_b⁻¹ − I‖` (an upper
/// bound of the spectral norm, [`strain_norm`]), which grows with `|l_b|` while ε < 1: no pair
/// that was not listed (`|l_b| ≥ r_i + r_j + skin`; another image of a listed pair, or a
/// sphere's own image, lies further still) can touch while the approach bound
/// `A = 2 max_k |H Δs_k| + ε (d_max + skin)` stays below the skin, and a listed pair is never
/// closer than `|l_b| − A`. The list is rebuilt when A exceeds the skin. (A bound that counts the
/// affine motion of the whole cell, `2 max_k |H s_k − H_b s_b,k| + Σ_c |ΔH e_c|`, is also safe
/// but grows with the strain times the cell's size, not one pair's reach: under compression
/// or shear it rebuilds the list several times as often.)
///
/// Binning in fractional coordinates is correct for tilted cells: a real distance d changes
/// fractional coordinate a by at most `d / w_a` (w_a the perpendicular width), so with
/// `n_a = ⌊w_a / cutoff⌋` bins per axis every pair within the cut-off `d_max + skin` lies in
/// adjacent bins; and since the cut-off is below half of every width, the rounded fractional
/// difference picks the one image within reach. Nothing depends on the size ratio beyond the
/// cut-off using the largest diameter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Neighbors {
    /// Skin (m).
    pub skin_m: f64,
    /// Largest diameter (m).
    pub d_max_m: f64,
    /// Fractional coordinates at the last build (wrapped).
    pub s_ref: Vec<Vector>,
    /// Cell matrix at the last build.
    pub h_ref: Matrix,
    /// Number of builds so far.
    pub builds: u64,
    /// The largest approach bound (`2 max_k |H Δs_k| + ε (d_max + skin)`, m) of the steps since the
    /// last build, when every step since was measured: no listed pair has come closer than
    /// its distance at the build minus this. `None` when unknown (before a build after a
    /// restore); the force pass then screens every listed pair.
    approach_max_m: Option<f64>,
    bin_start: Vec<u32>,
    bin_items: Vec<u32>,
    bin_of: Vec<u32>,
    pairs: Vec<(u32, u32, PairImage)>,
    scratch: Vec<Contact>,
}

impl Neighbors {
    /// An empty list (built at the first [`Neighbors::update`]).
    pub fn new(skin_m: f64, d_max_m: f64) -> Neighbors {
        Neighbors {
            skin_m,
            d_max_m,
            builds: 0,
            ..Neighbors::default()
        }
    }

    /// Whether a pair could have come within reach since the last build.
    pub fn needs_rebuild(&self, p: &Particles, cell: &Cell) -> bool {
        if self.s_ref.len() != p.len() {
            return true;
        }
        let h = cell.h;
        let max_disp =
            p.s.par_iter()
                .zip(self.s_ref.par_iter())
                .with_min_len(4096)
                .map(|(s, sb)| (h * (s - sb)).norm())
                .reduce(|| 0.0, f64::max);
        self.approach_bound_m(max_disp, cell) > self.skin_m
    }

    /// How much a listed pair's distance may have shrunk since the build (m),
    /// `A = 2 max_k |H Δs_k| + ε (d_max + skin)` with `ε = ‖H H_b⁻¹ − I‖` (module doc): the
    /// list is rebuilt when it exceeds the skin. Infinite when the build's cell cannot be
    /// inverted (never for a cell that passed [`Cell::check_size`]).
    fn approach_bound_m(&self, max_displacement_m: f64, cell: &Cell) -> f64 {
        2.0 * max_displacement_m + self.strain_term_m(cell)
    }

    /// `ε (d_max + skin)` with `ε = ‖H H_b⁻¹ − I‖` (m): how much the cell's deformation since
    /// the build has brought a listed pair's spheres closer at most (module doc). Infinite
    /// when the build's cell cannot be inverted (never for a cell that passed
    /// [`Cell::check_size`]).
    pub fn strain_term_m(&self, cell: &Cell) -> f64 {
        let Some(h_ref_inv) = self.h_ref.try_inverse() else {
            return f64::INFINITY;
        };
        strain_norm(&(cell.h * h_ref_inv - Matrix::identity())) * (self.d_max_m + self.skin_m)
    }

    /// Rebuilds the list if the approach bound `2 max_displacement_m + ε (d_max + skin)`
    /// exceeds the skin (the largest `|H Δs|` since the build measured by the drift,
    /// [`super::integrator::Drift`]); returns whether it did.
    pub fn update_after_drift(
        &mut self,
        max_displacement_m: f64,
        p: &mut Particles,
        cell: &Cell,
        store: &mut ContactStore,
    ) -> Result<bool, EngineError> {
        let bound = self.approach_bound_m(max_displacement_m, cell);
        if self.s_ref.len() == p.len() && bound <= self.skin_m {
            self.approach_max_m = self.approach_max_m.map(|m| m.max(bound));
            return Ok(false);
        }
        self.rebuild(p, cell, store)?;
        Ok(true)
    }

    /// Rebuilds the list if needed; returns whether it did.
    pub fn update(
        &mut self,
        p: &mut Particles,
        cell: &Cell,
        store: &mut ContactStore,
    ) -> Result<bool, EngineError> {
        if !self.needs_rebuild(p, cell) {
            return Ok(false);
        }
        self.rebuild(p, cell, store)?;
        Ok(true)
    }

    /// Wraps the particles into the cell, bins them and builds the sorted pair list.
    pub fn rebuild(
        &mut self,
        p: &mut Particles,
        cell: &Cell,
        store: &mut ContactStore,
    ) -> Result<(), EngineError> {
        cell.check_size(self.d_max_m)?;
        let n = p.len();
        // Wrap into [0, 1)³ and count the wraps.
        for k in 0..n {
            for a in 0..3 {
                let fl = p.s[k][a].floor();
                if fl != 0.0 {
                    p.s[k][a] -= fl;
                    let mut wrapped = fl as i32;
                    // s = −1e-17 gives s − ⌊s⌋ = 1.0 after rounding: that is s = 0 one wrap on.
                    if p.s[k][a] >= 1.0 {
                        p.s[k][a] -= 1.0;
                        wrapped += 1;
                    }
                    p.wraps[k][a] += wrapped;
                }
            }
        }
        let cutoff = self.d_max_m + self.skin_m;
        let widths = cell.widths_m();
        let mut nb: [usize; 3] = widths.map(|w| ((w / cutoff).floor() as usize).clamp(1, 1 << 10));
        // A dilute gas needs no more bins than a few per particle: coarser bins stay correct.
        while nb[0] * nb[1] * nb[2] > 8 * n.max(4) {
            let a = (0..3).max_by_key(|&a| nb[a]).unwrap_or(0);
            nb[a] = (nb[a] / 2).max(1);
        }
        let n_bins = nb[0] * nb[1] * nb[2];
        let bin_index = |s: &Vector| -> [usize; 3] {
            [0, 1, 2].map(|a| ((s[a] * nb[a] as f64) as usize).min(nb[a] - 1))
        };
        // Counting sort of the particles into bins.
        self.bin_of.clear();
        self.bin_start.clear();
        self.bin_start.resize(n_bins + 1, 0);
        for k in 0..n {
            let b = bin_index(&p.s[k]);
            let id = (b[0] * nb[1] + b[1]) * nb[2] + b[2];
            self.bin_of.push(id as u32);
            self.bin_start[id + 1] += 1;
        }
        for b in 0..n_bins {
            self.bin_start[b + 1] += self.bin_start[b];
        }
        self.bin_items.clear();
        self.bin_items.resize(n, 0);
        let mut fill: Vec<u32> = self.bin_start[..n_bins].to_vec();
        for k in 0..n {
            let b = self.bin_of[k] as usize;
            self.bin_items[fill[b] as usize] = k as u32;
            fill[b] += 1;
        }
        // Neighbouring bins along each axis, without duplicates when there are < 3 bins.
        let offsets = |b: usize, m: usize| -> ([usize; 3], usize) {
            match m {
                1 => ([b, 0, 0], 1),
                2 => ([b, 1 - b, 0], 2),
                _ => ([(b + m - 1) % m, b, (b + 1) % m], 3),
            }
        };
        self.pairs.clear();
        let h = cell.h;
        for i in 0..n {
            let si = p.s[i];
            let b = bin_index(&si);
            let (ox, nx) = offsets(b[0], nb[0]);
            let (oy, ny) = offsets(b[1], nb[1]);
            let (oz, nz) = offsets(b[2], nb[2]);
            let start = self.pairs.len();
            for &bx in &ox[..nx] {
                for &by in &oy[..ny] {
                    for &bz in &oz[..nz] {
                        let id = (bx * nb[1] + by) * nb[2] + bz;
                        let lo = self.bin_start[id] as usize;
                        let hi = self.bin_start[id + 1] as usize;
                        for &jj in &self.bin_items[lo..hi] {
                            let j = jj as usize;
                            if j <= i {
                                continue;
                            }
                            let ds = p.s[j] - si;
                            // ds in (−1, 1) (s wrapped into [0, 1) above): −1, 0 or 1.
                            let image: PairImage = [0, 1, 2].map(|a| -nearest_image(ds[a]));
                            let img =
                                Vector::new(image[0] as f64, image[1] as f64, image[2] as f64);
                            let l = h * (ds + img);
                            let reach = p.r[i] + p.r[j] + self.skin_m;
                            if l.norm_squared() < reach * reach {
                                self.pairs.push((i as u32, jj, image));
                            }
                        }
                    }
                }
            }
            self.pairs[start..].sort_unstable_by_key(|q| q.1);
        }
        store.merge(&self.pairs, &mut self.scratch, n);
        self.s_ref.clear();
        self.s_ref.extend_from_slice(&p.s);
        self.h_ref = h;
        self.builds += 1;
        self.approach_max_m = Some(0.0);
        Ok(())
    }

    /// [`Neighbors::approach_max_m`]: how much closer than at the last build any listed pair
    /// may have come (m), or `None` when that is not known.
    pub fn approach_max_m(&self) -> Option<f64> {
        self.approach_max_m
    }
}

/// An upper bound of the spectral norm of `a` (the largest factor by which it stretches a
/// vector): the smaller of the Frobenius norm and `√(‖a‖₁ ‖a‖_∞)` (largest column and row sums
/// of magnitudes). Exact for a diagonal matrix (the rectangular cells of every control but
/// simple shear): the largest `|a_cc|`.
pub fn strain_norm(a: &Matrix) -> f64 {
    let col = (0..3)
        .map(|c| a.column(c).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let row = (0..3)
        .map(|r| a.row(r).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    a.norm().min((col * row).sqrt())
}

/// `x.round() as i16` (halves away from zero), without a call of libm's `round` for the
/// fractional differences of the neighbour build, which lie in (−1, 1): there it is 0 below
/// one half in magnitude and ±1 from one half on. Same result for every input (NaN gives 0,
/// as the cast of `round` does; larger magnitudes go to `round`). The baseline x86-64 build
/// has no rounding instruction, and these calls were 37 % of a build's instructions.
#[inline(always)]
fn nearest_image(x: f64) -> i16 {
    if x >= 0.5 {
        if x < 1.5 {
            1
        } else {
            x.round() as i16
        }
    } else if x <= -0.5 {
        if x > -1.5 {
            -1
        } else {
            x.round() as i16
        }
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The build's nearest image is `round` (halves away from zero) for every input: the
    /// halves and their neighbours one ulp away, the ends of (−1, 1), zeros, NaN, infinities
    /// and values far out, and a million uniform ones in (−2, 2).
    #[test]
    fn nearest_image_is_round_for_every_input() {
        let round = |x: f64| x.round() as i16;
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
        ];
        for edge in [0.5f64, 1.0, 1.5, 2.5] {
            for x in [edge, -edge] {
                xs.extend([x, x.next_up(), x.next_down()]);
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        xs.extend((0..1_000_000).map(|_| rng.gen_range(-2.0..2.0)));
        for x in xs {
            assert_eq!(nearest_image(x), round(x), "x = {x:e}");
        }
    }

    /// Brute force over all pairs and all 27 images, in a tilted cell with size ratio 4.
    #[test]
    fn finds_exactly_the_brute_force_pairs_in_a_tilted_polydisperse_cell() {
        let mut h = Matrix::from_diagonal(&Vector::new(9.0, 8.5, 10.0));
        h[(0, 2)] = 3.7; // tilted by simple shear
        assert!(compare_with_brute_force(h, 300) > 100);
    }

    /// A dilute cell, where the bin count is capped at 8 per particle (coarser bins).
    #[test]
    fn finds_exactly_the_brute_force_pairs_in_a_dilute_cell() {
        let h = Matrix::from_diagonal(&Vector::new(30.0, 25.0, 28.0));
        // 30·25·28 / 2.1³ gives 2002 bins > 8 · 200: the cap halves them.
        assert!(compare_with_brute_force(h, 200) > 0);
    }

    /// The strain norm is never below the spectral norm (the largest singular value, from
    /// nalgebra's SVD) and never above the Frobenius norm, and it is the largest |a_cc| of a
    /// diagonal matrix.
    #[test]
    fn strain_norm_bounds_the_spectral_norm_and_is_exact_when_diagonal() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..10_000 {
            let a = Matrix::from_fn(|_, _| rng.gen_range(-1.0..1.0));
            let sigma_max = a.svd(false, false).singular_values.max();
            let e = strain_norm(&a);
            assert!(e >= sigma_max * (1.0 - 1e-14), "{e} < {sigma_max} for {a}");
            assert!(e <= a.norm());
        }
        let d = Matrix::from_diagonal(&Vector::new(-0.03, 0.01, 0.02));
        assert_eq!(strain_norm(&d), 0.03);
    }

    /// Isotropic compression by a factor 1 − e and no motion of the particles: the worst pair
    /// (diameters summing to d_max, at the reach d_max + skin at the build) closes to
    /// (1 − e)(d_max + skin), which touches at e = skin / (d_max + skin) exactly; the list is
    /// kept just below that strain and rebuilt just above it. (The earlier bound,
    /// 2 max |Δx| + Σ_c |ΔH e_c|, counted the whole cell and rebuilt this 10-wide cell at
    /// e = 0.1 / 42, twenty times as early.)
    #[test]
    fn compression_rebuilds_the_list_at_the_strain_where_the_worst_pair_could_touch() {
        let (skin, d_max) = (0.1, 2.0);
        let h = Matrix::from_diagonal(&Vector::new(10.0, 10.0, 10.0));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut p = Particles::default();
        for _ in 0..50 {
            p.s.push(Vector::new(rng.gen(), rng.gen(), rng.gen()));
            p.wraps.push([0; 3]);
            p.r.push(1.0);
        }
        let mut nb = Neighbors::new(skin, d_max);
        nb.rebuild(&mut p, &Cell::new(h).unwrap(), &mut ContactStore::default())
            .unwrap();
        let e_touch = skin / (d_max + skin);
        let kept = Cell::new(h * (1.0 - e_touch * (1.0 - 1e-9))).unwrap();
        let rebuilt = Cell::new(h * (1.0 - e_touch * (1.0 + 1e-9))).unwrap();
        assert!(!nb.needs_rebuild(&p, &kept));
        assert!(nb.needs_rebuild(&p, &rebuilt));
        // The bound is the pair's own approach: a pair at the reach along x closes by e·reach.
        let reach = d_max + skin;
        let closed = (1.0 - e_touch) * reach;
        assert!((closed - d_max).abs() < 1e-12);
    }

    /// The rule of the module doc, checked by brute force: in a tilted polydisperse cell,
    /// random deformations of the cell and random motions of the particles, scaled so that
    /// the approach bound is just below the skin (so the list is kept), leave no pair touching
    /// (over all 27 images) that is not listed with that image, and bring no listed pair
    /// closer than its distance at the build minus the bound.
    #[test]
    fn while_the_list_is_kept_every_touching_pair_is_listed() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let mut h0 = Matrix::from_diagonal(&Vector::new(9.0, 8.5, 10.0));
        h0[(0, 2)] = 2.1;
        let n = 300;
        let (skin, d_max) = (0.3, 2.0);
        let mut p = Particles::default();
        for k in 0..n {
            p.s.push(Vector::new(rng.gen(), rng.gen(), rng.gen()));
            p.wraps.push([0; 3]);
            p.r.push(if k % 10 == 0 {
                1.0
            } else {
                0.25 + 0.5 * rng.gen::<f64>()
            });
        }
        // Spheres 0 and 1, both of the largest size, just beyond reach of each other along
        // `axis`: not listed, and the pair the adversarial trials below drive together.
        let axis = Vector::new(0.3, -0.5, 0.8).normalize();
        let reach = d_max + skin;
        p.r[1] = 1.0;
        p.s[1] = p.s[0] + h0.try_inverse().unwrap() * (axis * (reach + 1e-9));
        let mut nb = Neighbors::new(skin, d_max);
        let mut store = ContactStore::default();
        nb.rebuild(&mut p, &Cell::new(h0).unwrap(), &mut store)
            .unwrap();
        let listed: std::collections::HashMap<(u32, u32), (PairImage, f64)> = store
            .contacts
            .iter()
            .map(|c| {
                let (i, j) = (c.i as usize, c.j as usize);
                let img = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
                ((c.i, c.j), (c.image, (h0 * (p.s[j] + img - p.s[i])).norm()))
            })
            .collect();
        assert!(!listed.contains_key(&(0, 1)));
        let s0 = p.s.clone();
        let mut closest_gap_of_unlisted = f64::INFINITY;
        for trial in 0..42 {
            // Half of the approach bound from the cell, half from the particles (or all of it
            // from one of them).
            let share = [0.5, 1.0, 0.0][trial % 3];
            let strain = share * 0.999 * skin / reach;
            let move_m = (1.0 - share) * 0.999 * skin / 2.0;
            // The last three trials are adversarial: a uniaxial compression along spheres 0
            // and 1's axis (strain norm = strain), and the two moved towards each other.
            let adversarial = trial >= 39;
            let dh = if adversarial {
                -(axis * axis.transpose()) * strain
            } else {
                let dh = Matrix::from_fn(|_, _| rng.gen_range(-1.0..1.0));
                dh * (strain / strain_norm(&dh).max(1e-300))
            };
            let h = (Matrix::identity() + dh) * h0;
            let cell = Cell::new(h).unwrap();
            let h_inv = h.try_inverse().unwrap();
            for (s, s0) in p.s.iter_mut().zip(&s0) {
                let dir = Vector::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 1.0);
                *s = s0 + h_inv * (dir.normalize() * move_m * rng.gen::<f64>().sqrt());
            }
            if adversarial {
                p.s[0] = s0[0] + h_inv * (axis * move_m);
                p.s[1] = s0[1] - h_inv * (axis * move_m);
            }
            assert!(!nb.needs_rebuild(&p, &cell), "trial {trial}");
            let bound = 2.0 * move_m + share * 0.999 * skin;
            for i in 0..n {
                for j in i + 1..n {
                    for img in (0..27).map(|c| [c % 3 - 1, c / 3 % 3 - 1, c / 9 - 1]) {
                        let imf = Vector::new(img[0] as f64, img[1] as f64, img[2] as f64);
                        let d = (h * (p.s[j] + imf - p.s[i])).norm();
                        let gap = d - (p.r[i] + p.r[j]);
                        match listed.get(&(i as u32, j as u32)) {
                            Some(&(image, d_b))
                                if image == [img[0] as i16, img[1] as i16, img[2] as i16] =>
                            {
                                assert!(d >= d_b - bound - 1e-12, "pair {i} {j} trial {trial}");
                            }
                            _ => {
                                assert!(gap > 0.0, "unlisted pair {i} {j} {img:?} touches");
                                closest_gap_of_unlisted = closest_gap_of_unlisted.min(gap);
                            }
                        }
                    }
                }
            }
        }
        // The adversarial trials bring spheres 0 and 1 to (1 − strain) reach − 2 move, a gap
        // of a thousandth of the skin: the bound leaves nothing to spare.
        assert!(
            closest_gap_of_unlisted < 1.01e-3 * skin,
            "{closest_gap_of_unlisted}"
        );
        assert!(
            closest_gap_of_unlisted > 0.99e-3 * skin,
            "{closest_gap_of_unlisted}"
        );
        // A little further (bound 1.001 skin), the adversarial pair touches unlisted: the
        // list must be, and is, rebuilt there.
        for share in [0.5, 1.0, 0.0] {
            let strain = share * 1.001 * skin / reach;
            let move_m = (1.0 - share) * 1.001 * skin / 2.0;
            let h = (Matrix::identity() - (axis * axis.transpose()) * strain) * h0;
            let h_inv = h.try_inverse().unwrap();
            p.s.copy_from_slice(&s0);
            p.s[0] = s0[0] + h_inv * (axis * move_m);
            p.s[1] = s0[1] - h_inv * (axis * move_m);
            let gap = (h * (p.s[1] - p.s[0])).norm() - d_max;
            assert!(gap < 0.0, "share {share}: gap {gap}");
            assert!(
                nb.needs_rebuild(&p, &Cell::new(h).unwrap()),
                "share {share}"
            );
        }
    }

    fn compare_with_brute_force(h: Matrix, n: usize) -> usize {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let cell = Cell::new(h).unwrap();
        let mut p = Particles::default();
        for k in 0..n {
            p.s.push(Vector::new(rng.gen(), rng.gen(), rng.gen()));
            p.wraps.push([0; 3]);
            p.r.push(if k % 10 == 0 { 1.0 } else { 0.25 });
        }
        let skin = 0.1;
        let mut nb = Neighbors::new(skin, 2.0);
        let mut store = ContactStore::default();
        nb.rebuild(&mut p, &cell, &mut store).unwrap();
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                for ix in -1..=1 {
                    for iy in -1..=1 {
                        for iz in -1..=1 {
                            let img = Vector::new(ix as f64, iy as f64, iz as f64);
                            let l = h * (p.s[j] + img - p.s[i]);
                            if l.norm() < p.r[i] + p.r[j] + skin {
                                brute.push((i as u32, j as u32, [ix, iy, iz]));
                            }
                        }
                    }
                }
            }
        }
        let listed: Vec<_> = store.contacts.iter().map(|c| (c.i, c.j, c.image)).collect();
        assert_eq!(listed, brute);
        brute.len()
    }
}
