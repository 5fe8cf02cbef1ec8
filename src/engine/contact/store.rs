//! The contact store: every candidate pair of the Verlet list as one flat, sorted array, each
//! entry carrying its tangential spring history and the forces of the current step.
//!
//! The entries are sorted by `(i, j)` with `i < j`; each pair has exactly one image within
//! reach (the cell is at least 4 largest diameters wide), stored with it. When the neighbour
//! list is rebuilt, the new sorted list is merged with the old one and the history of every
//! pair present in both is carried over. A per-particle adjacency (CSR, contacts in ascending
//! order) lets each particle sum its forces in a fixed order, so the sums are bit-identical
//! whatever the number of threads.
//!
//! Owns: pairs, history, per-contact forces, the contact reductions (stress, energy, servo
//! stiffness). May not touch: particle state (it only reads it).

use super::linear_spring::LinearSpring;
use crate::engine::damping::Damping;
use crate::engine::particles::Particles;
use crate::math::{Image, Matrix, Vector};
use rayon::prelude::*;

/// Contacts are processed in chunks of this many; partial sums are combined in chunk order.
pub const CHUNK: usize = 2048;

/// One candidate pair and, if touching, its contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// First particle, `i < j`.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Image shift of j in cell vectors, relative to the unwrapped fractional coordinates of
    /// the last neighbour build.
    pub image: Image,
    /// Tangential spring history: elastic tangential force on j (N).
    pub ft: Vector,
    /// Elastic normal force `k_n δ` (N), 0 if not touching.
    pub fn_elastic: f64,
    /// Normal dashpot force on j (N).
    pub f_viscous: Vector,
    /// Branch vector `l = x_j + H image − x_i` (m).
    pub branch: Vector,
    /// Overlap `δ = r_i + r_j − |l|` (m), negative when apart.
    pub overlap_m: f64,
    /// On the Coulomb limit.
    pub sliding: bool,
    /// Elastic force on j `f_n n̂ + f_t` (N), 0 if not touching: computed once by the force
    /// pass so that the per-particle assembly needs no square root.
    pub f_elastic: Vector,
    /// `n̂ × f_t` (N), 0 if not touching: the torque of the tangential force is `−r (n̂ × f_t)`
    /// on both particles.
    pub n_cross_ft: Vector,
}

impl Contact {
    /// Whether the two spheres overlap.
    #[inline]
    pub fn touching(&self) -> bool {
        self.overlap_m > 0.0
    }

    /// Recomputes [`Contact::f_elastic`] and [`Contact::n_cross_ft`] from the branch vector and
    /// the forces, exactly as the force pass does (e.g. after reading a checkpoint).
    pub fn refresh_derived(&mut self) {
        let d = self.branch.norm();
        if self.touching() && d > 0.0 {
            let n = self.branch / d;
            self.f_elastic = n * self.fn_elastic + self.ft;
            self.n_cross_ft = n.cross(&self.ft);
        } else {
            self.f_elastic = Vector::zeros();
            self.n_cross_ft = Vector::zeros();
        }
    }

    /// Elastic force on j (N): `f_n n̂ + f_t`.
    #[inline]
    pub fn elastic_force(&self) -> Vector {
        let d = self.branch.norm();
        if d > 0.0 && self.touching() {
            self.branch * (self.fn_elastic / d) + self.ft
        } else {
            Vector::zeros()
        }
    }
}

/// Sums over a chunk of contacts, combined in chunk order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSums {
    /// `Σ f ⊗ l` of the elastic forces (N m), not divided by V, not symmetrised.
    pub fl: Matrix,
    /// Elastic energy `Σ f_n²/2k_n + |f_t|²/2k_s` (J).
    pub e_pot_j: f64,
    /// Number of touching contacts.
    pub n_touching: usize,
    /// `Σ k_n |l|²` over touching contacts (N m), for the servo stiffness.
    pub kn_l2: f64,
    /// Largest `δ / min(r_i, r_j)`.
    pub max_overlap_ratio: f64,
}

impl Default for ContactSums {
    fn default() -> Self {
        ContactSums {
            fl: Matrix::zeros(),
            e_pot_j: 0.0,
            n_touching: 0,
            kn_l2: 0.0,
            max_overlap_ratio: 0.0,
        }
    }
}

impl ContactSums {
    fn add(&mut self, o: &ContactSums) {
        self.fl += o.fl;
        self.e_pot_j += o.e_pot_j;
        self.n_touching += o.n_touching;
        self.kn_l2 += o.kn_l2;
        self.max_overlap_ratio = self.max_overlap_ratio.max(o.max_overlap_ratio);
    }
}

/// The read-only inputs of the force pass.
pub struct ForceInputs<'a> {
    /// Particle state.
    pub particles: &'a Particles,
    /// Cell matrix H.
    pub h: &'a Matrix,
    /// Velocity gradient L of the last deformation step.
    pub l: &'a Matrix,
    /// Contact law.
    pub law: LinearSpring,
    /// Damping forms (for the dashpot).
    pub damping: Damping,
    /// Time step (s).
    pub dt_s: f64,
    /// LAMMPS-style normal dashpot per unit effective mass γ_n (1/s): when set, the dashpot
    /// coefficient is `c = m_eff γ_n` (pair gran/hooke/history) instead of `2 ζ sqrt(m_eff k_n)`.
    pub dashpot_rate_per_s: Option<f64>,
    /// `1 / (2 k_n)` (m/N), for the elastic energy without a division per contact.
    pub half_inv_kn: f64,
    /// `1 / (2 k_s)` (m/N), 0 when `k_s = 0` (no tangential energy then).
    pub half_inv_ks: f64,
}

/// The flat contact store with its per-particle adjacency.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactStore {
    /// All candidate pairs, sorted by `(i, j)`.
    pub contacts: Vec<Contact>,
    /// CSR offsets: particle k's entries are `adjacency[start[k]..start[k+1]]`.
    pub adjacency_start: Vec<u32>,
    /// Contact index `<< 1`, low bit set when the particle is the contact's j.
    pub adjacency: Vec<u32>,
    partials: Vec<ContactSums>,
}

impl ContactStore {
    /// Replaces the pairs by `new_pairs` (sorted by `(i, j)`), carrying the tangential history
    /// of every pair present before: a merge of two sorted lists.
    pub fn merge(&mut self, new_pairs: &[(u32, u32, Image)], scratch: &mut Vec<Contact>, n: usize) {
        scratch.clear();
        let old = &self.contacts;
        let mut k = 0;
        for &(i, j, image) in new_pairs {
            while k < old.len() && (old[k].i, old[k].j) < (i, j) {
                k += 1;
            }
            let mut c = Contact {
                i,
                j,
                image,
                ..Contact::default()
            };
            if k < old.len() && (old[k].i, old[k].j) == (i, j) {
                let o = &old[k];
                c.ft = o.ft;
                c.fn_elastic = o.fn_elastic;
                c.f_viscous = o.f_viscous;
                c.branch = o.branch;
                c.overlap_m = o.overlap_m;
                c.sliding = o.sliding;
                c.f_elastic = o.f_elastic;
                c.n_cross_ft = o.n_cross_ft;
            }
            scratch.push(c);
        }
        std::mem::swap(&mut self.contacts, scratch);
        self.build_adjacency(n);
    }

    /// Rebuilds the CSR adjacency from the sorted contacts.
    pub fn build_adjacency(&mut self, n: usize) {
        self.adjacency_start.clear();
        self.adjacency_start.resize(n + 1, 0);
        for c in &self.contacts {
            self.adjacency_start[c.i as usize + 1] += 1;
            self.adjacency_start[c.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.adjacency_start[k + 1] += self.adjacency_start[k];
        }
        self.adjacency.clear();
        self.adjacency
            .resize(self.adjacency_start[n] as usize, u32::MAX);
        let mut fill: Vec<u32> = self.adjacency_start[..n].to_vec();
        // Contacts ascend, so each particle's list ascends too.
        for (idx, c) in self.contacts.iter().enumerate() {
            let a = &mut fill[c.i as usize];
            self.adjacency[*a as usize] = (idx as u32) << 1;
            *a += 1;
            let b = &mut fill[c.j as usize];
            self.adjacency[*b as usize] = ((idx as u32) << 1) | 1;
            *b += 1;
        }
    }

    /// Computes every contact's force from the current state, in parallel over fixed chunks,
    /// and returns the sums combined in chunk order (deterministic).
    pub fn compute_forces(&mut self, inp: &ForceInputs<'_>) -> ContactSums {
        let p = inp.particles;
        self.contacts
            .par_chunks_mut(CHUNK)
            .map(|chunk| {
                let mut sums = ContactSums::default();
                let view = View::new(p);
                for c in chunk.iter_mut() {
                    evaluate(c, inp, &view, &mut sums);
                }
                sums
            })
            .collect_into_vec(&mut self.partials);
        let mut total = ContactSums::default();
        for s in &self.partials {
            total.add(s);
        }
        total
    }

    /// Number of touching contacts.
    pub fn n_touching(&self) -> usize {
        self.contacts.iter().filter(|c| c.touching()).count()
    }
}

/// The particle attributes the force pass reads, as slices of one common length n, so that
/// one index check per contact covers all of them.
struct View<'a> {
    s: &'a [Vector],
    v: &'a [Vector],
    w: &'a [Vector],
    r: &'a [f64],
    m: &'a [f64],
}

impl<'a> View<'a> {
    fn new(p: &'a Particles) -> View<'a> {
        let n = p.len();
        View {
            s: &p.s[..n],
            v: &p.v[..n],
            w: &p.w[..n],
            r: &p.r[..n],
            m: &p.m[..n],
        }
    }
}

/// One contact: geometry, relative velocity (with the affine part `L l`), the law, the sums.
#[inline]
fn evaluate(c: &mut Contact, inp: &ForceInputs<'_>, view: &View<'_>, sums: &mut ContactSums) {
    let (i, j) = (c.i as usize, c.j as usize);
    let n = view.r.len();
    // The store holds i < j < n (merge); one check, and the slices below have length n.
    assert!(i < n && j < n, "contact ({i}, {j}) beyond {n} particles");
    let p = View {
        s: &view.s[..n],
        v: &view.v[..n],
        w: &view.w[..n],
        r: &view.r[..n],
        m: &view.m[..n],
    };
    let img = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
    let l = inp.h * (p.s[j] + img - p.s[i]);
    let dist = l.norm();
    let (ri, rj) = (p.r[i], p.r[j]);
    let overlap = ri + rj - dist;
    c.branch = l;
    c.overlap_m = overlap;
    if overlap <= 0.0 || dist == 0.0 {
        c.ft = Vector::zeros();
        c.fn_elastic = 0.0;
        c.f_viscous = Vector::zeros();
        c.sliding = false;
        c.f_elastic = Vector::zeros();
        c.n_cross_ft = Vector::zeros();
        return;
    }
    let n = l / dist;
    // NOTE: the affine relative velocity L·l across the branch vector (image shift included)
    // enters the tangential spring and the dashpot; without it both are wrong under strain.
    let v_rel = p.v[j] - p.v[i] + inp.l * l - (p.w[i] * ri + p.w[j] * rj).cross(&n);
    let m_eff = p.m[i] * p.m[j] / (p.m[i] + p.m[j]);
    let dashpot = match inp.dashpot_rate_per_s {
        Some(gamma_n) => m_eff * gamma_n,
        None => inp.damping.contact_dashpot(m_eff, inp.law.kn_n_per_m),
    };
    let f = inp.law.force(&n, overlap, &v_rel, &c.ft, dashpot, inp.dt_s);
    c.ft = f.ft;
    c.fn_elastic = f.fn_elastic;
    c.f_viscous = f.f_viscous;
    c.sliding = f.sliding;
    let fe = n * f.fn_elastic + f.ft;
    c.f_elastic = fe;
    c.n_cross_ft = n.cross(&f.ft);
    sums.fl += fe * l.transpose();
    sums.e_pot_j += f.fn_elastic * f.fn_elastic * inp.half_inv_kn;
    sums.e_pot_j += f.ft.norm_squared() * inp.half_inv_ks;
    sums.n_touching += 1;
    sums.kn_l2 += inp.law.kn_n_per_m * dist * dist;
    // The ratio δ / min(r_i, r_j) only when it may be a new maximum (a division saved).
    let r_min = ri.min(rj);
    if overlap > sums.max_overlap_ratio * r_min {
        sums.max_overlap_ratio = sums.max_overlap_ratio.max(overlap / r_min);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_carries_history_of_surviving_pairs_only() {
        let mut store = ContactStore::default();
        store.merge(
            &[(0, 1, [0; 3]), (0, 2, [0; 3]), (1, 2, [0; 3])],
            &mut Vec::new(),
            3,
        );
        store.contacts[0].ft = Vector::new(1.0, 0.0, 0.0);
        store.contacts[2].ft = Vector::new(0.0, 2.0, 0.0);
        store.merge(
            &[(0, 1, [0; 3]), (1, 2, [1, 0, 0]), (1, 3, [0; 3])],
            &mut Vec::new(),
            4,
        );
        assert_eq!(store.contacts[0].ft, Vector::new(1.0, 0.0, 0.0));
        assert_eq!(store.contacts[1].ft, Vector::new(0.0, 2.0, 0.0));
        assert_eq!(store.contacts[1].image, [1, 0, 0]);
        assert_eq!(store.contacts[2].ft, Vector::zeros());
        // Particle 1 sits in all three contacts, as j of the first and i of the others.
        let s = store.adjacency_start[1] as usize;
        assert_eq!(&store.adjacency[s..s + 3], &[1, 2, 4]);
    }
}
