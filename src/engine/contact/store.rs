//! The contact store: every candidate pair of the Verlet list as one flat, sorted array, each
//! entry carrying its tangential spring history, and the per-particle force sums of the
//! current step.
//!
//! The entries are sorted by `(i, j)` with `i < j`; each pair has exactly one image within
//! reach (the cell is at least 4 largest diameters wide), stored with it. When the neighbour
//! list is rebuilt, the new sorted list is merged with the old one and the history of every
//! pair present in both is carried over.
//!
//! Layout for speed. An entry holds only what must persist from step to step (the pair, its
//! image, the history `f_t`, two flags and its dashpot coefficient: 56 bytes); the branch
//! vector, overlap and normal force are recomputed from the positions when a record asks for
//! them ([`Contact::geometry`], the very expressions of the force pass). The force pass sums
//! each particle's force and torque in ascending contact order, so the sums are bit-identical
//! whatever the number of threads: on one thread it scatters `±f` to both particles while it
//! walks the sorted contacts (one pass, the order of contacts is each particle's order); on
//! several it writes each contact's forces to a buffer in parallel chunks, and every particle
//! then gathers its own through a CSR adjacency (contacts in ascending order), in parallel.
//!
//! Owns: pairs, history, the contact forces of the current step, their per-particle sums and
//! the contact reductions (stress, energy, servo stiffness). May not touch: particle state (it
//! only reads it).

use super::linear_spring::LinearSpring;
use crate::engine::damping::Damping;
use crate::engine::particles::Particles;
use crate::math::{Image, Matrix, Vector};
use rayon::prelude::*;

/// Contacts are processed in chunks of this many; partial sums are combined in chunk order.
pub const CHUNK: usize = 2048;

/// Below this many particles per task rayon keeps the per-particle gather serial.
const MIN_LEN: usize = 1024;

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
    /// The spheres overlapped at the last force pass.
    pub touching: bool,
    /// On the Coulomb limit at the last force pass.
    pub sliding: bool,
    /// Tangential spring history: elastic tangential force on j (N); zero when apart.
    pub ft: Vector,
    /// Normal dashpot coefficient c (N s/m) of this pair under the current damping (set by
    /// the force pass from the masses; not state).
    pub dashpot_n_s_per_m: f64,
}

/// The geometry of a pair at the current positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Branch vector `l = H (s_j + image − s_i)` (m).
    pub branch: Vector,
    /// `|l|` (m).
    pub dist_m: f64,
    /// Overlap `δ = r_i + r_j − |l|` (m), negative when apart.
    pub overlap_m: f64,
}

impl Contact {
    /// Whether the two spheres overlapped at the last force pass.
    #[inline]
    pub fn touching(&self) -> bool {
        self.touching
    }

    /// Marks the pair apart: no force and no history (kept zero while apart, so only a
    /// separation writes).
    #[inline(always)]
    fn separate(&mut self) {
        if self.touching {
            self.ft = Vector::zeros();
            self.touching = false;
            self.sliding = false;
        }
    }

    /// Branch vector, distance and overlap from fractional positions `s` and radii `r`: the
    /// expressions of the force pass, so a record recomputes its numbers bit for bit.
    #[inline]
    pub fn geometry(&self, h: &Matrix, s: &[Vector], r: &[f64]) -> Geometry {
        let (i, j) = (self.i as usize, self.j as usize);
        let img = Vector::new(
            self.image[0] as f64,
            self.image[1] as f64,
            self.image[2] as f64,
        );
        let branch = h * (s[j] + img - s[i]);
        let dist_m = branch.norm_squared().sqrt();
        Geometry {
            branch,
            dist_m,
            overlap_m: r[i] + r[j] - dist_m,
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

/// Each particle's share of the contact forces of the last force pass, summed in ascending
/// contact order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleSums {
    /// Resultant of the elastic contact forces `Σ ±(f_n n̂ + f_t)` (N).
    pub elastic: Vec<Vector>,
    /// Resultant of the normal dashpot forces (N).
    pub viscous: Vec<Vector>,
    /// Torque of the tangential forces `Σ −r (n̂ × f_t)` (N m).
    pub torque: Vec<Vector>,
}

impl ParticleSums {
    fn reset(&mut self, n: usize) {
        for a in [&mut self.elastic, &mut self.viscous, &mut self.torque] {
            a.clear();
            a.resize(n, Vector::zeros());
        }
    }
}

/// The forces one touching contact exerts on j (the opposite on i).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ContactOut {
    /// `f_n n̂ + f_t` (N).
    f_elastic: Vector,
    /// Normal dashpot force (N).
    f_viscous: Vector,
    /// `n̂ × f_t` (N): the torque of the tangential force is `−r (n̂ × f_t)` on both.
    n_cross_ft: Vector,
}

/// What the dashpot coefficients were computed with (bits of ζ, k_n, γ_n).
type DashpotKey = (u64, u64, Option<u64>);

/// The flat contact store with its per-particle adjacency.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactStore {
    /// All candidate pairs, sorted by `(i, j)`.
    pub contacts: Vec<Contact>,
    /// CSR offsets: particle k's entries are `adjacency[start[k]..start[k+1]]`.
    pub adjacency_start: Vec<u32>,
    /// Contact index `<< 1`, low bit set when the particle is the contact's j.
    pub adjacency: Vec<u32>,
    /// Per-particle sums of the last force pass.
    pub particle_sums: ParticleSums,
    out: Vec<ContactOut>,
    partials: Vec<ContactSums>,
    dashpots_for: Option<DashpotKey>,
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
                c.touching = o.touching;
                c.sliding = o.sliding;
            }
            scratch.push(c);
        }
        std::mem::swap(&mut self.contacts, scratch);
        self.dashpots_for = None;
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
        self.dashpots_for = None;
    }

    /// Sets every pair's dashpot coefficient when the pairs, the damping or the stiffness
    /// changed since the last pass (the masses never change).
    fn refresh_dashpots(&mut self, inp: &ForceInputs<'_>) {
        let key = (
            inp.damping.contact_viscous_ratio.to_bits(),
            inp.law.kn_n_per_m.to_bits(),
            inp.dashpot_rate_per_s.map(f64::to_bits),
        );
        if self.dashpots_for == Some(key) {
            return;
        }
        let m = &inp.particles.m;
        for c in &mut self.contacts {
            let (mi, mj) = (m[c.i as usize], m[c.j as usize]);
            let m_eff = mi * mj / (mi + mj);
            c.dashpot_n_s_per_m = match inp.dashpot_rate_per_s {
                Some(gamma_n) => m_eff * gamma_n,
                None => inp.damping.contact_dashpot(m_eff, inp.law.kn_n_per_m),
            };
        }
        self.dashpots_for = Some(key);
    }

    /// Computes every contact's force from the current state and each particle's sums of
    /// them ([`ContactStore::particle_sums`]), and returns the contact reductions combined in
    /// chunk order (deterministic, the same on any number of threads).
    pub fn compute_forces(&mut self, inp: &ForceInputs<'_>) -> ContactSums {
        self.refresh_dashpots(inp);
        let p = inp.particles;
        let n = p.len();
        let view = View::new(p);
        self.particle_sums.reset(n);
        self.partials.clear();
        if rayon::current_num_threads() == 1 {
            // One pass: evaluate and scatter, contacts in ascending order.
            let ps = &mut self.particle_sums;
            let (elastic, viscous, torque) = (
                &mut ps.elastic[..n],
                &mut ps.viscous[..n],
                &mut ps.torque[..n],
            );
            for chunk in self.contacts.chunks_mut(CHUNK) {
                let mut sums = ContactSums::default();
                for c in chunk.iter_mut() {
                    if let Some(o) = evaluate(c, inp, &view, &mut sums) {
                        let (i, j) = (c.i as usize, c.j as usize);
                        elastic[j] += o.f_elastic;
                        viscous[j] += o.f_viscous;
                        elastic[i] -= o.f_elastic;
                        viscous[i] -= o.f_viscous;
                        torque[i] -= o.n_cross_ft * view.r[i];
                        torque[j] -= o.n_cross_ft * view.r[j];
                    }
                }
                self.partials.push(sums);
            }
        } else {
            // Forces per contact in parallel chunks, then each particle gathers its own.
            self.out.resize(self.contacts.len(), ContactOut::default());
            self.contacts
                .par_chunks_mut(CHUNK)
                .zip(self.out.par_chunks_mut(CHUNK))
                .map(|(chunk, out)| {
                    let mut sums = ContactSums::default();
                    for (c, o) in chunk.iter_mut().zip(out.iter_mut()) {
                        *o = evaluate(c, inp, &view, &mut sums).unwrap_or_default();
                    }
                    sums
                })
                .collect_into_vec(&mut self.partials);
            let (contacts, out) = (&self.contacts, &self.out);
            let (start, adj) = (&self.adjacency_start, &self.adjacency);
            let ps = &mut self.particle_sums;
            ps.elastic
                .par_iter_mut()
                .zip(ps.viscous.par_iter_mut())
                .zip(ps.torque.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_LEN)
                .for_each(|(k, ((fe, fv), tq))| {
                    for &e in &adj[start[k] as usize..start[k + 1] as usize] {
                        let idx = (e >> 1) as usize;
                        if !contacts[idx].touching {
                            continue;
                        }
                        let o = &out[idx];
                        if e & 1 == 1 {
                            *fe += o.f_elastic;
                            *fv += o.f_viscous;
                        } else {
                            *fe -= o.f_elastic;
                            *fv -= o.f_viscous;
                        }
                        *tq -= o.n_cross_ft * view.r[k];
                    }
                });
        }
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
}

impl<'a> View<'a> {
    fn new(p: &'a Particles) -> View<'a> {
        let n = p.len();
        View {
            s: &p.s[..n],
            v: &p.v[..n],
            w: &p.w[..n],
            r: &p.r[..n],
        }
    }
}

/// One contact: geometry, relative velocity (with the affine part `L l`), the law, the sums.
/// Returns the forces on j when the spheres touch.
#[inline(always)]
fn evaluate(
    c: &mut Contact,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
    sums: &mut ContactSums,
) -> Option<ContactOut> {
    let (i, j) = (c.i as usize, c.j as usize);
    let n = view.r.len();
    // The store holds i < j < n (merge); one check, and the slices below have length n.
    assert!(i < n && j < n, "contact ({i}, {j}) beyond {n} particles");
    let p = View {
        s: &view.s[..n],
        v: &view.v[..n],
        w: &view.w[..n],
        r: &view.r[..n],
    };
    let img = Vector::new(c.image[0] as f64, c.image[1] as f64, c.image[2] as f64);
    let l = inp.h * (p.s[j] + img - p.s[i]);
    let d2 = l.norm_squared();
    let (ri, rj) = (p.r[i], p.r[j]);
    let reach = ri + rj;
    // Clearly apart (by far more than the round-off of the square root): no square root.
    if d2 > reach * reach * (1.0 + 1e-12) {
        c.separate();
        return None;
    }
    // The expressions of `Contact::geometry`, so a record recomputes these bit for bit.
    let dist = d2.sqrt();
    let overlap = ri + rj - dist;
    if overlap <= 0.0 || dist == 0.0 {
        c.separate();
        return None;
    }
    let n = l * (1.0 / dist);
    // NOTE: the affine relative velocity L·l across the branch vector (image shift included)
    // enters the tangential spring and the dashpot; without it both are wrong under strain.
    let v_rel = p.v[j] - p.v[i] + inp.l * l - (p.w[i] * ri + p.w[j] * rj).cross(&n);
    let f = inp
        .law
        .force(&n, overlap, &v_rel, &c.ft, c.dashpot_n_s_per_m, inp.dt_s);
    c.ft = f.ft;
    c.touching = true;
    c.sliding = f.sliding;
    let fe = n * f.fn_elastic + f.ft;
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
    Some(ContactOut {
        f_elastic: fe,
        f_viscous: f.f_viscous,
        n_cross_ft: n.cross(&f.ft),
    })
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
