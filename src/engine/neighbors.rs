//! Neighbour search: a cell list binned in fractional coordinates, feeding a Verlet list with a
//! skin, rebuilt only when some pair could have come within reach.
//!
//! Rule. A pair (i, j) is listed when `|l| < r_i + r_j + skin` at the build. Between builds the
//! change of a branch vector is `Δl = Δx_j − Δx_i + ΔH·image` with `Δx = H s − H_b s_b` (affine
//! part included) and image components in {−1, 0, 1}; so the list is rebuilt as soon as
//! `2 max_k |Δx_k| + Σ_c |ΔH e_c| > skin`, i.e. when the largest displacement since the build
//! exceeds half the skin (plus the deformation of the image shifts).
//!
//! Binning in fractional coordinates is correct for tilted cells: a real distance d changes
//! fractional coordinate a by at most `d / w_a` (w_a the perpendicular width), so with
//! `n_a = ⌊w_a / cutoff⌋` bins per axis every pair within the cut-off `d_max + skin` lies in
//! adjacent bins; and since the cut-off is below half of every width, the rounded fractional
//! difference picks the one image within reach. Nothing depends on the size ratio beyond the
//! cut-off using the largest diameter.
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
    /// `H_ref s_ref`, the positions at the last build (m): derived from the two above
    /// ([`Neighbors::refresh_x_ref`]), read by the drift's displacement check every step.
    x_ref: Vec<Vector>,
    /// Number of builds so far.
    pub builds: u64,
    /// The largest approach bound (`2 max_k |Δx_k| + Σ_c |ΔH e_c|`, m) of the steps since the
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
        if self.s_ref.len() != p.len() || self.x_ref.len() != p.len() {
            return true;
        }
        let h = cell.h;
        let max_disp =
            p.s.par_iter()
                .zip(self.x_ref.par_iter())
                .with_min_len(4096)
                .map(|(s, xb)| (h * s - xb).norm())
                .reduce(|| 0.0, f64::max);
        self.approach_bound_m(max_disp, cell) > self.skin_m
    }

    /// How much a listed pair's distance may have shrunk since the build (m),
    /// `2 max_displacement_m + Σ_c |ΔH e_c|`: the list is rebuilt when it exceeds the skin.
    fn approach_bound_m(&self, max_displacement_m: f64, cell: &Cell) -> f64 {
        let dh = cell.h - self.h_ref;
        let image_term: f64 = (0..3).map(|c| dh.column(c).norm()).sum();
        2.0 * max_displacement_m + image_term
    }

    /// Rebuilds the list if `2 max_displacement_m + Σ_c |ΔH e_c|` exceeds the skin (the
    /// largest displacement since the build measured by the drift,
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
        self.refresh_x_ref();
        self.builds += 1;
        self.approach_max_m = Some(0.0);
        Ok(())
    }

    /// [`Neighbors::approach_max_m`]: how much closer than at the last build any listed pair
    /// may have come (m), or `None` when that is not known.
    pub fn approach_max_m(&self) -> Option<f64> {
        self.approach_max_m
    }

    /// Recomputes `x_ref = H_ref s_ref` after `s_ref` or `h_ref` changed (a build, a
    /// reordering, a restored checkpoint): the same products the displacement check would
    /// otherwise form at every step, so the check's numbers are the same bit for bit.
    pub fn refresh_x_ref(&mut self) {
        let h = self.h_ref;
        self.x_ref.clear();
        self.x_ref.extend(self.s_ref.iter().map(|s| h * s));
    }

    /// The positions at the last build, `H_ref s_ref` (m); empty before the first build.
    pub fn x_ref(&self) -> &[Vector] {
        &self.x_ref
    }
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
