//! The contact store: every candidate pair of the Verlet list as one flat, sorted array, each
//! entry carrying its tangential spring history, and the per-particle force sums of the
//! current step.
//!
//! Owns: pairs, history, the contact forces of the current step, their per-particle sums, the
//! contact reductions (stress, energy, servo stiffness) and the reach ladder. May not touch:
//! particle state (it only reads it).

use super::lanes::{self, BlockState, View};
use super::linear_spring::LinearSpring;
use crate::engine::damping::Damping;
use crate::engine::particles::Particles;
use crate::math::lanes::F4;
use crate::math::{is_diagonal, mat_vec, Matrix, PairImage, Vector};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Particles per block of the force pass; the contact reductions are summed per block and
/// combined in block order.
pub const BLOCK: usize = 1024;

/// A run of blocks with fewer listed pairs than this is one task (its blocks in turn): below
/// it, handing work to another thread costs more than it saves. Scheduling only: the work per
/// block, and so every number, is the same.
const MIN_CONTACTS_PER_TASK: usize = 16_384;

/// One candidate pair and, if touching, its contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// First particle, `i < j`.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Image shift of j in cell vectors, relative to the unwrapped fractional coordinates of
    /// the last neighbour build.
    pub image: PairImage,
    /// The spheres overlapped at the last force pass.
    pub touching: bool,
    /// On the Coulomb limit at the last force pass.
    pub sliding: bool,
    /// Tangential spring history: elastic tangential force on j (N); zero when apart.
    pub ft: Vector,
}

/// Most particles the store can index: a [`PairKey`] keeps i in 27 bits.
pub const MAX_PARTICLES: usize = 1 << 27;

/// The screen's entry of one listed pair, 8 bytes beside its 40-byte [`Contact`]: i with the
/// image code in its top 5 bits, j with the touching flag in its top bit. The force pass reads
/// it for every listed pair and the contact itself (history, flags) only for the pairs not
/// clearly apart, so that a loose packing streams 8 bytes per pair apart instead of 40.
///
/// Derived from the contacts by `ContactStore::build_index`; the force pass keeps its touching
/// flag equal to the contact's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairKey {
    i_image: u32,
    j_touching: u32,
}

/// The image shift of each code `(x + 1) 9 + (y + 1) 3 + (z + 1)`, as the force pass adds it
/// (32 entries, one per value of 5 bits, so that a lookup needs no bounds check; codes 27–31
/// are never made).
const IMAGE_OF_CODE: [[f64; 3]; 32] = {
    let mut t = [[0.0; 3]; 32];
    let mut code = 0;
    while code < 27 {
        t[code] = [
            (code / 9) as f64 - 1.0,
            (code / 3 % 3) as f64 - 1.0,
            (code % 3) as f64 - 1.0,
        ];
        code += 1;
    }
    t
};

impl PairKey {
    const INDEX_BITS: u32 = 27;
    const INDEX_MASK: u32 = (1 << Self::INDEX_BITS) - 1;
    const TOUCHING: u32 = 1 << 31;

    /// The key of a contact (indices below [`MAX_PARTICLES`], image components −1, 0 or 1:
    /// the store's invariants, checked).
    pub fn of(c: &Contact) -> PairKey {
        assert!(
            (c.i as usize) < MAX_PARTICLES && (c.j as usize) < MAX_PARTICLES,
            "contact ({}, {}) beyond {MAX_PARTICLES} particles",
            c.i,
            c.j
        );
        assert!(
            c.image.iter().all(|x| (-1..=1).contains(x)),
            "pair image {:?} beyond one cell",
            c.image
        );
        let code = image_code(&c.image) as u32;
        PairKey {
            i_image: c.i | code << Self::INDEX_BITS,
            j_touching: c.j | if c.touching { Self::TOUCHING } else { 0 },
        }
    }

    /// First particle.
    #[inline(always)]
    pub fn i(self) -> usize {
        (self.i_image & Self::INDEX_MASK) as usize
    }

    /// Second particle.
    #[inline(always)]
    pub fn j(self) -> usize {
        (self.j_touching & !Self::TOUCHING) as usize
    }

    /// The contact's touching flag.
    #[inline(always)]
    pub fn touching(self) -> bool {
        self.j_touching & Self::TOUCHING != 0
    }

    #[inline(always)]
    pub(super) fn set_touching(&mut self, touching: bool) {
        self.j_touching =
            self.j_touching & !Self::TOUCHING | if touching { Self::TOUCHING } else { 0 };
    }

    /// The image code, an index of [`image_shifts`].
    #[inline(always)]
    pub fn image_code(self) -> usize {
        (self.i_image >> Self::INDEX_BITS) as usize
    }
}

/// The code of an image (components −1, 0 or 1): `(x + 1) 9 + (y + 1) 3 + (z + 1)`.
fn image_code(image: &PairImage) -> usize {
    image.iter().fold(0, |acc, &x| acc * 3 + (x + 1) as usize)
}

/// The Cartesian shift `H img` of every image code (m): what the branch vector adds to
/// `x_j − x_i` for a pair across the cell's faces.
pub fn image_shifts(h: &Matrix) -> [Vector; 32] {
    std::array::from_fn(|code| image_shift(h, code))
}

/// The Cartesian shift `H img` of one image code (m), the entry `code` of [`image_shifts`].
#[inline]
fn image_shift(h: &Matrix, code: usize) -> Vector {
    let [x, y, z] = IMAGE_OF_CODE[code];
    h * Vector::new(x, y, z)
}

/// A particle's Cartesian position `x = H s` (m) and its radius (m), as the force pass reads
/// them: one 32-byte record.
pub type PositionRadius = [f64; 4];

/// A particle's Cartesian position `x = H s` as the force pass forms it: three products when
/// H is diagonal (`diagonal`, which the caller takes from [`is_diagonal`] once), the matrix
/// product otherwise (see [`mat_vec`]). Every place that forms an `x` the pass reads
/// ([`positions_into`], the drift, [`Contact::geometry`]) calls it, so they agree bit for bit.
#[inline(always)]
pub fn position(h: &Matrix, diagonal: bool, s: Vector) -> Vector {
    if diagonal {
        mat_vec::<true>(h, s)
    } else {
        mat_vec::<false>(h, s)
    }
}

/// Fills `out` with `[H s_k, r_k]` for every particle ([`position`]); blocks in parallel, the
/// same numbers on any number of threads.
pub fn positions_into(h: &Matrix, s: &[Vector], r: &[f64], out: &mut Vec<PositionRadius>) {
    fn fill<const DIAGONAL: bool>(h: &Matrix, s: &[Vector], r: &[f64], out: &mut [PositionRadius]) {
        out.par_chunks_mut(BLOCK)
            .zip(s.par_chunks(BLOCK).zip(r.par_chunks(BLOCK)))
            .for_each(|(out, (s, r))| {
                for ((o, s), r) in out.iter_mut().zip(s).zip(r) {
                    let x = position(h, DIAGONAL, *s);
                    *o = [x.x, x.y, x.z, *r];
                }
            });
    }
    let n = s.len().min(r.len());
    out.resize(n, [0.0; 4]);
    if is_diagonal(h) {
        fill::<true>(h, &s[..n], &r[..n], out);
    } else {
        fill::<false>(h, &s[..n], &r[..n], out);
    }
}

/// Branch vector `l = (x_j − x_i) + H img` (m) from the two particles' records and the pair's
/// image shift: the force pass's expression, which [`Contact::geometry`] shares.
#[inline(always)]
pub fn branch_from_positions(xi: &PositionRadius, xj: &PositionRadius, shift: &Vector) -> Vector {
    Vector::new(
        (xj[0] - xi[0]) + shift.x,
        (xj[1] - xi[1]) + shift.y,
        (xj[2] - xi[2]) + shift.z,
    )
}

const _: () = assert!(std::mem::size_of::<PairKey>() == 8);

/// The geometry of a pair at the current positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Branch vector `l = (x_j − x_i) + H image` with `x = H s` (m).
    pub branch: Vector,
    /// `|l|` (m).
    pub dist_m: f64,
    /// Overlap `δ = r_i + r_j − |l|` (m), negative when apart.
    pub overlap_m: f64,
}

// The entry the store keeps per listed pair (see the module doc): 40 bytes; the force pass
// streams its 8-byte key and reads the entry only for the pairs not clearly apart.
const _: () = assert!(std::mem::size_of::<Contact>() == 40);

impl Contact {
    /// Whether the two spheres overlapped at the last force pass.
    #[inline]
    pub fn touching(&self) -> bool {
        self.touching
    }

    /// Marks the pair apart: no force and no history (kept zero while apart, so only a
    /// separation writes).
    #[inline(always)]
    pub(super) fn separate(&mut self) {
        if self.touching {
            self.ft = Vector::zeros();
            self.touching = false;
            self.sliding = false;
        }
    }

    /// Branch vector, distance and overlap from fractional positions `s` and radii `r`: the
    /// expressions of the force pass (positions `x = H s` by [`position`], then
    /// [`branch_from_positions`]), so a record recomputes its numbers bit for bit.
    #[inline]
    pub fn geometry(&self, h: &Matrix, s: &[Vector], r: &[f64]) -> Geometry {
        let (i, j) = (self.i as usize, self.j as usize);
        let diagonal = is_diagonal(h);
        let at = |k: usize| -> PositionRadius {
            let x = position(h, diagonal, s[k]);
            [x.x, x.y, x.z, r[k]]
        };
        let shift = image_shift(h, image_code(&self.image));
        let branch = branch_from_positions(&at(i), &at(j), &shift);
        let dist_m = branch.norm_squared().sqrt();
        Geometry {
            branch,
            dist_m,
            overlap_m: r[i] + r[j] - dist_m,
        }
    }
}

/// Sums over a chunk of contacts, combined in chunk order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Whether the contact velocity includes the affine part `L l` (jam); LAMMPS's
    /// `fix deform remap x` leaves it out (side-by-side runs only).
    pub affine_contact_velocity: bool,
    /// How far each sphere and the cell have moved since the neighbour build, when known (a
    /// step's pass). The pass then screens only the pairs whose gap could have closed
    /// ([`ContactStore`]'s reach ladder); `None` screens every pair. The same numbers either
    /// way.
    pub reach: Option<Reach<'a>>,
    /// The Verlet skin (m): the ladder's rungs are a fraction of it.
    pub skin_m: f64,
    /// The pass sums `Σ f ⊗ l`, the elastic energy and `Σ k_n |l|²` too. Without it those
    /// three of its [`ContactSums`] are zero, and [`ContactStore::elastic_sums`] forms them
    /// afterwards, with the same numbers, when they are asked for: a step whose stress
    /// nobody reads (a strain-controlled stage between two records) does not pay for them,
    /// as LAMMPS computes its virial on the steps of a thermo line alone.
    pub elastic_sums: bool,
}

/// What the reach ladder knows of the motion since the neighbour build (subscript b):
/// enough to bound how much closer any listed pair has come (`engine::neighbors`).
#[derive(Clone, Copy, Debug)]
pub struct Reach<'a> {
    /// The largest approach bound `2 max_k |H Δs_k| + ε (d_max + skin)` of the steps since
    /// the build ([`crate::engine::neighbors::Neighbors::approach_max_m`]), m: bounds the
    /// gaps at the build from the gaps now.
    pub approach_max_m: f64,
    /// The fractional coordinates s_b of the build, for `d_k = |H (s_k − s_b,k)|`.
    pub s_ref: &'a [Vector],
    /// `ε (d_max + skin)` now (m): how much the cell's strain since the build has moved a
    /// listed pair's spheres towards each other at most.
    pub strain_term_m: f64,
    /// This step's drift found some sphere beyond its allowance
    /// ([`ContactStore::ladder_allowances_m`]): the list must be made again.
    pub beyond_allowance: bool,
}

/// One particle's share of the contact forces of the last force pass, summed in ascending
/// contact order: one 72-byte record, so that the scatter of a contact adds into one place
/// per particle (one bounds check, one base address, one or two cache lines).
///
/// The nine numbers are `[F_e, F_v, T]`: the resultant of the elastic contact forces
/// `Σ ±(f_n n̂ + f_t)` (N), that of the normal dashpot forces (N) and the torque of the
/// tangential forces `Σ −r (n̂ × f_t)` (N m). A contact's share is added as two four-lane rows
/// (numbers 0–3 and 4–7) and one scalar (number 8) (`ParticleSum::add`): each lane is still
/// the sum of its component, added in the same order as nine scalar sums would be.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleSum(pub [f64; 9]);

impl ParticleSum {
    /// Resultant of the elastic contact forces (N).
    #[inline(always)]
    pub fn elastic(&self) -> Vector {
        Vector::new(self.0[0], self.0[1], self.0[2])
    }

    /// Resultant of the normal dashpot forces (N).
    #[inline(always)]
    pub fn viscous(&self) -> Vector {
        Vector::new(self.0[3], self.0[4], self.0[5])
    }

    /// Torque of the tangential forces (N m).
    #[inline(always)]
    pub fn torque(&self) -> Vector {
        Vector::new(self.0[6], self.0[7], self.0[8])
    }

    /// The rows of a share `(F_e, F_v, T)`: `[F_e, F_v,x]`, `[F_v,y, F_v,z, T_x, T_y]`, `T_z`.
    #[inline(always)]
    pub(super) fn rows(fe: &Vector, fv: &Vector, t: &Vector) -> (F4, F4, f64) {
        (
            F4([fe.x, fe.y, fe.z, fv.x]),
            F4([fv.y, fv.z, t.x, t.y]),
            t.z,
        )
    }

    /// These sums as the rows of a share ([`ParticleSum::rows`]), to be added to others.
    #[inline(always)]
    pub(super) fn as_rows(&self) -> (F4, F4, f64) {
        (F4::load(&self.0, 0), F4::load(&self.0, 4), self.0[8])
    }

    /// `self + share`, number by number, the share given as its rows ([`ParticleSum::rows`]).
    #[inline(always)]
    pub(super) fn add(&mut self, (a, b, c): (F4, F4, f64)) {
        (F4::load(&self.0, 0) + a).store(&mut self.0, 0);
        (F4::load(&self.0, 4) + b).store(&mut self.0, 4);
        self.0[8] += c;
    }

    /// `self − share`, number by number.
    #[inline(always)]
    pub(super) fn sub(&mut self, (a, b, c): (F4, F4, f64)) {
        (F4::load(&self.0, 0) - a).store(&mut self.0, 0);
        (F4::load(&self.0, 4) - b).store(&mut self.0, 4);
        self.0[8] -= c;
    }
}

/// The forces one touching contact exerts on j (the opposite on i).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ContactOut {
    /// `f_n n̂ + f_t` (N).
    pub f_elastic: Vector,
    /// Normal dashpot force (N).
    pub f_viscous: Vector,
    /// `−r_j (n̂ × f_t)`: the torque of the tangential force on j (N m).
    pub torque_j: Vector,
}

/// What the dashpot coefficients were computed with (bits of ζ, k_n, γ_n).
type DashpotKey = (u64, u64, Option<u64>);

/// The flat contact store with its block index.
///
/// The entries are sorted by `(i, j)` with `i < j`; each pair has exactly one image within
/// reach (the cell is at least 4 largest diameters wide), stored with it. When the neighbour
/// list is rebuilt, the new sorted list is merged with the old one and the history of every
/// pair present in both is carried over.
///
/// Layout for speed. An entry holds only what must persist from step to step (the pair, its
/// image, the history `f_t` and two flags: 40 bytes; the dashpot coefficients, which only
/// the touching pairs read, are an array beside it). The force pass screens every listed pair
/// by an 8-byte [`PairKey`] (i, j, image code, touching flag) and the particles' Cartesian
/// positions and radii as one 32-byte record each ([`positions_into`], formed once a pass), and
/// reads an entry only for the pairs not clearly apart. The branch vector, overlap and normal
/// force are recomputed from the positions when a record asks for them ([`Contact::geometry`],
/// the very expressions of the force pass).
///
/// The reach ladder. A step's pass does not even read the key of a pair that cannot touch: a
/// pair whose gap at the neighbour build exceeds how much closer it may have come since is
/// apart, and that is at most `d_i + d_j + ε (d_max + skin)`, with `d_k = |H Δs_k|` each
/// sphere's own motion since the build and ε the cell's strain ([`Reach`],
/// `engine::neighbors`). The pass keeps, per block, the pairs whose gap lies within the
/// allowances `T_i + T_j + E` (each a rung above the motions when the list was made), and makes
/// the list again when a sphere or the strain passes its allowance
/// (`ContactStore::climb_ladder`): a two-level skin inside the Verlet list. The pairs it
/// skips are those the screen would have found apart and left alone, so the numbers are the
/// same bit for bit.
///
/// Sums in a fixed order. The particles are split into blocks of [`BLOCK`] consecutive indices
/// (fixed, whatever the number of threads); since the contacts are sorted by `i`, the
/// contacts of a block (its particles as `i`) are one slice. The force pass walks each block's
/// slice in order and scatters `±f` into the block's own particles at once (blocks run in
/// parallel: they write disjoint ranges); a contact whose `j` lies in a later block leaves
/// `j`'s share in a buffer, which a second pass gathers per particle in ascending contact
/// order. A particle's force is thus `(Σ incoming from earlier blocks) + (Σ within its block,
/// in contact order)`: the same sums in the same order on one thread or many, so the result
/// is bit-identical whatever the thread count. With the particles in spatial order
/// (`engine::ordering`) most contacts stay inside their block. On one thread the blocks run
/// in order and a crossing share is added at once to j's incoming sum, which j's block adds
/// after its own pass (`blocks_in_order`): the same additions in the same order, without
/// the buffer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactStore {
    /// All candidate pairs, sorted by `(i, j)`.
    pub contacts: Vec<Contact>,
    /// The screen's entry of each contact ([`PairKey`]), set by
    /// [`ContactStore::build_index`].
    keys: Vec<PairKey>,
    /// `[H s, r]` of every particle at the current pass (set by the pass; not state).
    positions: Vec<PositionRadius>,
    /// Block b's contacts (those whose `i` lies in it) are
    /// `contacts[block_start[b]..block_start[b + 1]]`.
    pub block_start: Vec<usize>,
    /// CSR offsets of each particle's incoming cross-block contacts (it is `j`, and `i` lies
    /// in an earlier block): `cross[cross_start[k]..cross_start[k + 1]]`, ascending.
    pub cross_start: Vec<u32>,
    /// Slots in the cross-block buffer (`out`, `live`) of the incoming cross-block contacts.
    pub cross: Vec<u32>,
    /// The particles that have incoming cross-block contacts, ascending; block b's are
    /// `cross_targets[block_targets[b]..block_targets[b + 1]]`.
    pub cross_targets: Vec<u32>,
    /// Offsets of each block's entries in [`ContactStore::cross_targets`].
    pub block_targets: Vec<usize>,
    /// Per-particle sums of the last force pass. Sized by the pass; their values are set to
    /// zero block by block, just before the block's scatter (the block's share is then in
    /// cache), unless the drift's deferred kick left them zero (`sums_zeroed`).
    pub particle_sums: Vec<ParticleSum>,
    /// Every one of `particle_sums` is zero (the drift read them and cleared them; not state):
    /// the next pass need not write them first.
    sums_zeroed: bool,
    /// The cross-block buffer: a share per pair that crosses, block b's pairs in the region
    /// `out[out_start[b]..out_start[b + 1]]`, ordered by target then contact (`lanes::Shares`).
    out: Vec<ContactOut>,
    /// Beside `out`: 1 where the pair touched at the last pass (`lanes::Shares::live`).
    live: Vec<u8>,
    /// Each contact's slot in its block's region of `out` (`u32::MAX` for a pair inside a
    /// block).
    out_slot: Vec<u32>,
    /// Offsets of the blocks' regions in `out`.
    out_start: Vec<usize>,
    partials: Vec<ContactSums>,
    /// Normal dashpot coefficient c (N s/m) of each pair under the current damping, beside
    /// `contacts` (set by the force pass from the masses; not state).
    dashpots: Vec<f64>,
    dashpots_for: Option<DashpotKey>,
    /// Fewer than [`lanes::SPARSE_BELOW`] of the pairs touched at the last pass (chooses the
    /// screen, not the numbers).
    sparse: bool,
    /// The reach ladder ([`ContactStore::climb_ladder`]; not state, it chooses which pairs are
    /// read, not the numbers): for each contact a lower bound of its gap `|l| − r_i − r_j` at
    /// the neighbour build (m); empty until the first step's pass after a build.
    gaps: Vec<f64>,
    /// The contacts that may touch while every sphere's motion `d_k` stays within its
    /// allowance `allowance_m[k]` and the strain term within `strain_allowance_m`:
    /// block-local indices, ascending, block b's at `active[active_start[b]..active_start[b + 1]]`.
    active: Vec<u32>,
    active_start: Vec<usize>,
    /// Each sphere's allowance `T_k` (m).
    allowance_m: Vec<f64>,
    strain_allowance_m: f64,
    /// The last pass read only the ladder's active pairs.
    ladder_used: bool,
    /// Every listed pair in the order of the records ([`ContactStore::record_order`]); made
    /// at the first record after a build, cleared by [`ContactStore::build_index`].
    record_order: RecordOrder,
    /// The one-thread pass's sums of each particle's incoming cross-block shares
    /// ([`blocks_in_order`]).
    incoming: Incoming,
}

/// Per particle, the sum of the shares that earlier blocks' pairs leave for it, formed as the
/// blocks run in order on one thread ([`blocks_in_order`]) and added to the particle's sums
/// after its own block, and beside it whether a share was added in this pass. Every sum is
/// zero and every flag false between passes (each is taken as it is added), so it is not
/// state: two stores compare equal whatever it holds.
#[derive(Clone, Debug, Default)]
struct Incoming {
    sums: Vec<ParticleSum>,
    added: Vec<bool>,
}

impl PartialEq for Incoming {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The listed pairs, as contact indices, in the order of the records: a function of the
/// pairs and of the particles' numbering, both fixed between two builds of the index, so it
/// is made once per build rather than once per record (a sort of every listed pair had made a
/// record of a dense 10,000-sphere packing cost as much as two steps). Not state: two stores
/// compare equal whether or not either has made it.
#[derive(Clone, Debug, Default)]
struct RecordOrder(std::sync::OnceLock<Vec<u32>>);

impl PartialEq for RecordOrder {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The reach ladder's rung: each allowance is the motion when the list was made plus this
/// fraction of the skin, so the list is made again about this many times per life of the
/// neighbour list (whose fastest sphere moves half the skin in it), a pass over the pairs' gaps
/// each time.
const LADDER_RUNGS: f64 = 64.0;

impl ContactStore {
    /// Replaces the pairs by `new_pairs` (sorted by `(i, j)`), carrying the tangential history
    /// of every pair present before: a merge of two sorted lists.
    pub fn merge(
        &mut self,
        new_pairs: &[(u32, u32, PairImage)],
        scratch: &mut Vec<Contact>,
        n: usize,
    ) {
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
        self.build_index(n);
    }

    /// Every listed pair, as a contact index, in the records' order, made by `order` from the
    /// contacts at the first call after a build of the index and kept until the next. `order`
    /// must depend only on the contacts and on what changes no more often than the index is
    /// built (the engine's numbering of the particles changes only in a re-sort, which builds
    /// it).
    pub fn record_order(&self, order: impl FnOnce(&[Contact]) -> Vec<u32>) -> &[u32] {
        self.record_order.0.get_or_init(|| order(&self.contacts))
    }

    /// Rebuilds the block index (block ranges, incoming cross-block lists) from the sorted
    /// contacts, for `n` particles.
    pub fn build_index(&mut self, n: usize) {
        self.record_order = RecordOrder::default();
        // The cross-block shares of the new pairs start at zero (the force pass keeps the
        // share of a pair that is not touching at zero).
        self.out.clear();
        self.live.clear();
        // New pairs: the ladder starts again from their gaps.
        self.gaps.clear();
        self.active.clear();
        self.active_start.clear();
        self.allowance_m.clear();
        self.keys.clear();
        self.keys.extend(self.contacts.iter().map(PairKey::of));
        let n_blocks = n.div_ceil(BLOCK).max(1);
        self.block_start.clear();
        for b in 0..=n_blocks {
            let first = (b * BLOCK) as u32;
            self.block_start
                .push(self.contacts.partition_point(|c| c.i < first));
        }
        self.cross_start.clear();
        self.cross_start.resize(n + 1, 0);
        let crosses = |c: &Contact| c.i as usize / BLOCK != c.j as usize / BLOCK;
        for c in self.contacts.iter().filter(|c| crosses(c)) {
            self.cross_start[c.j as usize + 1] += 1;
        }
        for k in 0..n {
            self.cross_start[k + 1] += self.cross_start[k];
        }
        // Each block's crossing pairs get the slots of its region of `out` in the order of
        // their targets j (then of the contacts): the gather, target after target, then reads
        // each region front to back. Each particle's incoming list is filled region after
        // region, so it ascends in contact order (the regions follow the blocks, and a
        // region's slots of one target follow its contacts) and in slot order.
        self.out_slot.clear();
        self.out_slot.resize(self.contacts.len(), u32::MAX);
        self.out_start.clear();
        self.out_start.push(0);
        self.cross.clear();
        self.cross.resize(self.cross_start[n] as usize, u32::MAX);
        let mut fill: Vec<u32> = self.cross_start[..n].to_vec();
        let mut region: Vec<(u32, u32)> = Vec::new();
        for b in 0..n_blocks {
            let range = self.block_start[b]..self.block_start[b + 1];
            region.clear();
            region.extend(
                range
                    .clone()
                    .filter(|&idx| crosses(&self.contacts[idx]))
                    .map(|idx| (self.contacts[idx].j, idx as u32)),
            );
            region.sort_unstable();
            let first = self.out_start[b];
            for (slot, &(j, idx)) in region.iter().enumerate() {
                self.out_slot[idx as usize] = slot as u32;
                let at = &mut fill[j as usize];
                self.cross[*at as usize] = (first + slot) as u32;
                *at += 1;
            }
            self.out_start.push(first + region.len());
        }
        self.cross_targets.clear();
        self.cross_targets.extend(
            (0..n as u32)
                .filter(|&k| self.cross_start[k as usize + 1] > self.cross_start[k as usize]),
        );
        self.block_targets.clear();
        for b in 0..=n_blocks {
            let first = (b * BLOCK) as u32;
            self.block_targets
                .push(self.cross_targets.partition_point(|&k| k < first));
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
        self.dashpots.clear();
        self.dashpots.extend(self.contacts.iter().map(|c| {
            let (mi, mj) = (m[c.i as usize], m[c.j as usize]);
            let m_eff = mi * mj / (mi + mj);
            match inp.dashpot_rate_per_s {
                Some(gamma_n) => m_eff * gamma_n,
                None => inp.damping.contact_dashpot(m_eff, inp.law.kn_n_per_m),
            }
        }));
        self.dashpots_for = Some(key);
    }

    /// Computes every contact's force from the current state and each particle's sums of
    /// them ([`ContactStore::particle_sums`]), and returns the contact reductions combined in
    /// block order (deterministic, the same on any number of threads).
    ///
    /// With `positions_current` the records `[H s, r]` in the store (put there by
    /// [`ContactStore::put_positions`]) are taken to be those of the particles and cell of
    /// `inp`, and not formed again. The caller vouches for that: the engine's step passes it
    /// only right after the drift that wrote them.
    pub fn compute_forces(
        &mut self,
        inp: &ForceInputs<'_>,
        positions_current: bool,
    ) -> ContactSums {
        self.refresh_dashpots(inp);
        let p = inp.particles;
        let n = p.len();
        if self.block_start.len() != n.div_ceil(BLOCK).max(1) + 1
            || self.keys.len() != self.contacts.len()
        {
            self.build_index(n);
        }
        if !(positions_current && self.positions.len() == n) {
            positions_into(inp.h, &p.s, &p.r, &mut self.positions);
        }
        let shifts = image_shifts(inp.h);
        let ladder = match inp.reach {
            Some(reach) if reach.approach_max_m.is_finite() && reach.s_ref.len() == n => {
                self.climb_ladder(&reach, inp, &shifts);
                true
            }
            _ => false,
        };
        let view = view_of(self.sparse, &self.positions[..n], &shifts, p);
        let n_blocks = self.block_start.len() - 1;
        self.particle_sums.resize(n, ParticleSum::default());
        let n_shares = self.out_start[n_blocks];
        self.out.resize(n_shares, ContactOut::default());
        self.live.resize(n_shares, 0);
        self.partials.clear();
        self.partials.resize(n_blocks, ContactSums::default());
        // Pass 1: every block in parallel, zeroing its particles' sums, then scattering within the block.
        let ps = &mut self.particle_sums;
        let index = BlockIndex {
            block_start: &self.block_start,
            active_start: &self.active_start,
            out_start: &self.out_start,
            sums_zeroed: self.sums_zeroed,
        };
        let st = Blocks {
            keys: &mut self.keys[..],
            contacts: &mut self.contacts[..],
            dashpots: &self.dashpots[..],
            shares: lanes::Shares {
                slot: &self.out_slot[..],
                out: &mut self.out[..],
                live: &mut self.live[..],
            },
            sums: &mut ps[..n],
            partials: &mut self.partials[..],
            active: ladder.then_some(&self.active[..]),
        };
        if rayon::current_num_threads() == 1 && n_blocks > 1 {
            // One thread: the blocks in order, each crossing share added at once
            // ([`blocks_in_order`]; the same numbers as the two passes below).
            self.incoming.sums.resize(n, ParticleSum::default());
            self.incoming.added.resize(n, false);
            blocks_in_order(
                &index,
                st,
                lanes::Incoming {
                    sums: &mut self.incoming.sums[..n],
                    added: &mut self.incoming.added[..n],
                },
                (&self.cross_targets, &self.block_targets),
                inp,
                &view,
            );
        } else {
            blocks(&index, 0, n_blocks, st, inp, &view);
            self.gather_cross_block_shares();
        }
        let mut total = ContactSums::default();
        for s in &self.partials {
            total.add(s);
        }
        self.sparse = (total.n_touching as f64) < lanes::SPARSE_BELOW * self.contacts.len() as f64;
        // The sums hold this pass's numbers now.
        self.sums_zeroed = false;
        self.ladder_used = ladder;
        total
    }

    /// The elastic sums of the last pass, `(Σ f ⊗ l, Σ f_n²/2k_n + |f_t|²/2k_s, Σ k_n |l|²)`,
    /// formed again from its records `[H s, r]` and the contacts' new histories, block by
    /// block and the blocks in order: the numbers that [`ContactStore::compute_forces`]
    /// returns with [`ForceInputs::elastic_sums`], bit for bit, on any number of threads.
    /// `inp` must be the last pass's (its cell, law and particles); it reads no velocity.
    pub fn elastic_sums(&self, inp: &ForceInputs<'_>) -> (Matrix, f64, f64) {
        let p = inp.particles;
        let n = p.len();
        let mut total = (Matrix::zeros(), 0.0, 0.0);
        if self.positions.len() != n || self.keys.len() != self.contacts.len() {
            // No pass since the store changed: no contact touches.
            return total;
        }
        let shifts = image_shifts(inp.h);
        let view = view_of(self.sparse, &self.positions[..n], &shifts, p);
        for b in self.block_start.windows(2) {
            let (k0, k1) = (b[0], b[1]);
            let (fl, e, kl) =
                lanes::block_elastic_sums(&self.keys[k0..k1], &self.contacts[k0..k1], inp, &view);
            // `ContactSums::add`, block by block.
            total.0 += fl;
            total.1 += e;
            total.2 += kl;
        }
        total
    }

    /// Pass 2 of a pass in parallel: each particle adds what earlier blocks left for it in the
    /// buffer of shares, in contact order (blocks in parallel; only the particles that have
    /// such shares).
    fn gather_cross_block_shares(&mut self) {
        let (out, cross, start) = (&self.out, &self.cross, &self.cross_start);
        let (targets, block_targets) = (&self.cross_targets, &self.block_targets);
        let live = &self.live;
        // Few pairs touch: a pair apart has a zero share (the pass keeps it so), and adding
        // +0 changes no sum (none is −0: they start at +0), so it is passed by on its byte in
        // `live` (a branch the predictor gets right) instead of read from the share buffer.
        let sparse = self.sparse;
        self.particle_sums
            .par_chunks_mut(BLOCK)
            .enumerate()
            .with_min_len(4)
            .for_each(|(b, ps)| {
                let first = b * BLOCK;
                for &k in &targets[block_targets[b]..block_targets[b + 1]] {
                    let k = k as usize;
                    let (mut ce, mut cv, mut ct) =
                        (Vector::zeros(), Vector::zeros(), Vector::zeros());
                    let mut added = !sparse;
                    // k's incoming shares in contact order: runs of consecutive slots, one
                    // run per earlier block, each run just after k − 1's in that block's region.
                    for &slot in &cross[start[k] as usize..start[k + 1] as usize] {
                        if sparse && live[slot as usize] == 0 {
                            continue;
                        }
                        added = true;
                        let o = &out[slot as usize];
                        ce += o.f_elastic;
                        cv += o.f_viscous;
                        // `+ (−r_j (n̂ × f_t))`: the same number as `− r_j (n̂ × f_t)` (IEEE
                        // subtraction is the addition of the negated operand).
                        ct += o.torque_j;
                    }
                    if !added {
                        // Nothing crossed into k: `+0 + x` would leave its sums as they are.
                        continue;
                    }
                    let sum = &mut ps[k - first];
                    // `ce + sum` number by number (the addition commutes exactly).
                    sum.add(ParticleSum::rows(&ce, &cv, &ct));
                }
            });
    }

    /// How many pairs the last pass read, when it used the reach ladder.
    pub fn ladder_pairs(&self) -> Option<usize> {
        self.ladder_used.then_some(self.active.len())
    }

    /// Each sphere's allowance `T_k` (m), for the drift's check of `d_k > T_k`
    /// ([`Reach::beyond_allowance`]); empty while the ladder has no list.
    pub fn ladder_allowances_m(&self) -> &[f64] {
        &self.allowance_m
    }

    /// The reach ladder. Since the neighbour build a listed pair has come at most
    /// `d_i + d_j + ε (d_max + skin)` closer (`engine::neighbors`; `d_k = |H Δs_k|`), so one
    /// whose gap `g_b = |l_b| − r_i − r_j` at the build exceeds that is apart. When the list
    /// is made, each sphere gets the allowance `T_k = d_k + skin/rungs` and the strain term
    /// `E = ε (d_max + skin) + skin/rungs`, and the active pairs are those with
    /// `g_b ≤ T_i + T_j + E` (and those flagged touching); the list holds while every
    /// `d_k ≤ T_k` (the drift checks it, [`Reach::beyond_allowance`]) and the strain term
    /// `≤ E`, and is then made again. The skipped pairs are exactly those the screen would
    /// have found apart and left alone, so the numbers are the same.
    ///
    /// `g_b` is bounded from below at the first pass with a bound after the pairs changed (a
    /// build or a reordering) as `g(t) − A(t) − ε'`: `|l_b| ≥ |l(t)| − A(t)` with A the
    /// approach bound, and ε' = 1e-9 of the reach and skin covers the round-off of the screen's
    /// own test. A NaN gap or motion stays active (it goes on to the law, as the screen sends
    /// it).
    fn climb_ladder(&mut self, reach: &Reach<'_>, inp: &ForceInputs<'_>, shifts: &[Vector; 32]) {
        let nc = self.contacts.len();
        let skin_m = inp.skin_m;
        if self.gaps.len() != nc {
            let x = &self.positions;
            let approach_m = reach.approach_max_m;
            self.gaps.clear();
            self.gaps.extend(self.keys.iter().map(|k| {
                let (xi, xj) = (&x[k.i()], &x[k.j()]);
                let l = branch_from_positions(xi, xj, &shifts[k.image_code()]);
                let reach = xi[3] + xj[3];
                l.norm() - reach - approach_m - 1e-9 * (reach + skin_m)
            }));
            self.active_start.clear();
        }
        let n = inp.particles.len();
        if self.active_start.len() == self.block_start.len()
            && self.allowance_m.len() == n
            && !reach.beyond_allowance
            && reach.strain_term_m <= self.strain_allowance_m
        {
            return;
        }
        let rung = skin_m / LADDER_RUNGS;
        let (h, s) = (inp.h, &inp.particles.s[..n]);
        let s_ref = &reach.s_ref[..n];
        self.allowance_m.clear();
        self.allowance_m.extend(
            s.iter()
                .zip(s_ref)
                .map(|(s, sb)| (h * (s - sb)).norm() + rung),
        );
        self.strain_allowance_m = reach.strain_term_m + rung;
        let (allow, e) = (&self.allowance_m, self.strain_allowance_m);
        self.active.clear();
        self.active_start.clear();
        for b in 0..self.block_start.len() - 1 {
            self.active_start.push(self.active.len());
            let first = self.block_start[b];
            for k in first..self.block_start[b + 1] {
                let key = &self.keys[k];
                let until = (allow[key.i()] + allow[key.j()]) + e;
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(self.gaps[k] > until) || key.touching() {
                    self.active.push((k - first) as u32);
                }
            }
        }
        self.active_start.push(self.active.len());
    }

    /// Takes the per-particle contact sums out of the store, `n` of them (for the drift's
    /// deferred kick, which reads each and leaves it zero).
    pub fn take_particle_sums(&mut self, n: usize) -> Vec<ParticleSum> {
        self.sums_zeroed = false;
        let mut sums = std::mem::take(&mut self.particle_sums);
        sums.resize(n, ParticleSum::default());
        sums
    }

    /// Gives the sums back ([`ContactStore::take_particle_sums`]); `zeroed`: the drift left
    /// every one of them zero (`+0` in every number, as [`ParticleSum::default`]), so that the
    /// next force pass adds to them without writing them all first. The numbers are the same
    /// either way.
    pub fn put_particle_sums(&mut self, sums: Vec<ParticleSum>, zeroed: bool) {
        self.particle_sums = sums;
        self.sums_zeroed = zeroed;
    }

    /// Takes the buffer of the records `[H s, r]` out of the store (for the drift to fill).
    pub fn take_positions(&mut self) -> Vec<PositionRadius> {
        std::mem::take(&mut self.positions)
    }

    /// Gives the buffer back ([`ContactStore::take_positions`]).
    pub fn put_positions(&mut self, positions: Vec<PositionRadius>) {
        self.positions = positions;
    }

    /// Number of touching contacts.
    pub fn n_touching(&self) -> usize {
        self.contacts.iter().filter(|c| c.touching()).count()
    }
}

/// The mutable state of a run of consecutive blocks: their contacts, the cross-block buffer
/// beside them, their particles' sums and their partial reductions.
struct Blocks<'a> {
    keys: &'a mut [PairKey],
    contacts: &'a mut [Contact],
    dashpots: &'a [f64],
    shares: lanes::Shares<'a>,
    sums: &'a mut [ParticleSum],
    partials: &'a mut [ContactSums],
    /// The reach ladder's active contacts of these blocks (`ContactStore::active`), if used.
    active: Option<&'a [u32]>,
}

/// The store's offsets of each block's part of its arrays.
struct BlockIndex<'a> {
    /// Of its contacts (`ContactStore::block_start`).
    block_start: &'a [usize],
    /// Of the ladder's active contacts (`ContactStore::active_start`; read only when it is
    /// used).
    active_start: &'a [usize],
    /// Of its region of the cross-block buffer (`ContactStore::out_start`).
    out_start: &'a [usize],
    /// The particles' sums are zero already (`ContactStore::sums_zeroed`).
    sums_zeroed: bool,
}

impl<'a> Blocks<'a> {
    /// Splits the state of blocks `b0..` into that of `b0..mid` and that of `mid..`.
    fn split(self, index: &BlockIndex<'_>, b0: usize, mid: usize) -> (Blocks<'a>, Blocks<'a>) {
        let nc = index.block_start[mid] - index.block_start[b0];
        let ns = index.out_start[mid] - index.out_start[b0];
        let np = ((mid - b0) * BLOCK).min(self.sums.len());
        let (k0, k1) = self.keys.split_at_mut(nc);
        let (c0, c1) = self.contacts.split_at_mut(nc);
        let (d0, d1) = self.dashpots.split_at(nc);
        let (h0, h1) = self.shares.split_at(nc, ns);
        let (p0, p1) = self.sums.split_at_mut(np);
        let (s0, s1) = self.partials.split_at_mut(mid - b0);
        let (a0, a1) = match self.active {
            Some(a) => {
                let (a0, a1) = a.split_at(index.active_start[mid] - index.active_start[b0]);
                (Some(a0), Some(a1))
            }
            None => (None, None),
        };
        let first = Blocks {
            keys: k0,
            contacts: c0,
            dashpots: d0,
            shares: h0,
            sums: p0,
            partials: s0,
            active: a0,
        };
        let second = Blocks {
            keys: k1,
            contacts: c1,
            dashpots: d1,
            shares: h1,
            sums: p1,
            partials: s1,
            active: a1,
        };
        (first, second)
    }
}

/// Pass 1 over blocks `b0..b1` (starting at particle `b0 * BLOCK`), split in halves with
/// `rayon::join` down to single blocks: disjoint slices, no allocation, and the same work per
/// block on any number of threads.
fn blocks(
    index: &BlockIndex<'_>,
    b0: usize,
    b1: usize,
    st: Blocks<'_>,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) {
    let block_start = index.block_start;
    if b1 - b0 > 1 && block_start[b1] - block_start[b0] < MIN_CONTACTS_PER_TASK {
        // Too little work to share: the blocks one after the other (the same work per block).
        let mut rest = st;
        for b in b0..b1 {
            let (one, others) = rest.split(index, b, b + 1);
            blocks(index, b, b + 1, one, inp, view);
            rest = others;
        }
        return;
    }
    if b1 - b0 > 1 {
        let mid = (b0 + b1) / 2;
        let (left, right) = st.split(index, b0, mid);
        rayon::join(
            || blocks(index, b0, mid, left, inp, view),
            || blocks(index, mid, b1, right, inp, view),
        );
        return;
    }
    one_block(index, b0, st, None, inp, view);
}

/// Pass 1 over block b alone (`st` holds its state): its particles' sums zeroed unless the
/// drift left them so, the block's pass, its reductions into its partial. Returns the
/// block's particles' sums; `incoming` as [`BlockState::incoming`].
fn one_block<'a>(
    index: &BlockIndex<'_>,
    b: usize,
    st: Blocks<'a>,
    incoming: Option<lanes::Incoming<'_>>,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) -> &'a mut [ParticleSum] {
    if !index.sums_zeroed {
        st.sums.fill(ParticleSum::default());
    }
    let sums = lanes::block_pass(
        BlockState {
            keys: st.keys,
            contacts: st.contacts,
            dashpots: st.dashpots,
            shares: st.shares,
            sums: &mut *st.sums,
            active: st.active,
            incoming,
        },
        b * BLOCK,
        inp,
        view,
    );
    if let Some(slot) = st.partials.first_mut() {
        *slot = sums;
    }
    st.sums
}

/// The pass's view of the `n` particles of `p`: their records `x` (`[H s, r]`, n of them), the
/// cell's image shifts, velocities, spins and radii.
fn view_of<'a>(
    sparse: bool,
    x: &'a [PositionRadius],
    shift: &'a [Vector; 32],
    p: &'a Particles,
) -> View<'a> {
    let n = x.len();
    View {
        sparse,
        x,
        shift,
        v: &p.v[..n],
        w: &p.w[..n],
        r: &p.r[..n],
    }
}

/// Pass 1 and the gather of pass 2 in one walk over the blocks, in order, on one thread: a
/// pair that crosses adds its share at once to the incoming sum of its j (`incoming`, indexed
/// by particle), in contact order, and each block's particles take their incoming sums right
/// after the block's own pass. These are the additions of the two passes, in their order,
/// so the numbers are theirs bit for bit; what it saves is the buffer of shares, written by
/// one pass and read back out of order by the other.
///
/// A target's incoming sum is added only when a share was (`lanes::Incoming::added`): in a
/// loose packing most targets' pairs are apart, and their sums need not be read. The gather of
/// a sparse pass skips an empty one likewise (that of a dense pass adds it): adding `+0` leaves
/// every sum as it is, since a sum that starts at `+0` is never `−0`.
fn blocks_in_order(
    index: &BlockIndex<'_>,
    st: Blocks<'_>,
    incoming: lanes::Incoming<'_>,
    (targets, block_targets): (&[u32], &[usize]),
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) {
    let n_blocks = index.block_start.len() - 1;
    let mut rest = st;
    for b in 0..n_blocks {
        let (one, others) = rest.split(index, b, b + 1);
        rest = others;
        let first = b * BLOCK;
        let end = first + one.sums.len();
        let beyond = lanes::Incoming {
            sums: &mut incoming.sums[end..],
            added: &mut incoming.added[end..],
        };
        let sums = one_block(index, b, one, Some(beyond), inp, view);
        for &k in &targets[block_targets[b]..block_targets[b + 1]] {
            let k = k as usize;
            // Only the sums a share was added to (the others are `+0`, and so is every one
            // left behind).
            if std::mem::take(&mut incoming.added[k]) {
                let inc = std::mem::take(&mut incoming.sums[k]);
                // `inc + sum` number by number, as the gather adds it.
                sums[k - first].add(inc.as_rows());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A key gives back its contact's particles, touching flag and image (as the shift `H img`
    /// of its code), at the ends of the index range and for all 27 images; setting the flag
    /// changes nothing else.
    #[test]
    fn pair_keys_round_trip() {
        let h = Matrix::new(2.0, 0.5, 0.0, 0.0, 3.0, 0.25, 0.0, 0.0, 5.0);
        let shifts = image_shifts(&h);
        let last = MAX_PARTICLES as u32 - 1;
        for (i, j) in [(0, 1), (0, last), (last - 1, last), (12_345, 6_789_012)] {
            for code in 0..27i16 {
                let image = [code / 9 - 1, code / 3 % 3 - 1, code % 3 - 1];
                for touching in [false, true] {
                    let c = Contact {
                        i,
                        j,
                        image,
                        touching,
                        ..Contact::default()
                    };
                    let mut key = PairKey::of(&c);
                    assert_eq!((key.i(), key.j()), (i as usize, j as usize));
                    assert_eq!(key.touching(), touching);
                    let img = Vector::new(image[0] as f64, image[1] as f64, image[2] as f64);
                    assert_eq!(shifts[key.image_code()], h * img);
                    key.set_touching(!touching);
                    assert_eq!((key.i(), key.j()), (i as usize, j as usize));
                    assert_eq!(key.touching(), !touching);
                    assert_eq!(key.image_code(), PairKey::of(&c).image_code());
                }
            }
        }
    }

    /// The branch vector `(x_j − x_i) + H img` across a face of a tilted cell is the
    /// minimum-image separation of the two centres (a hand-built pair).
    #[test]
    fn branch_vector_across_a_tilted_face() {
        let h = Matrix::new(2.0, 0.5, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0);
        // Sphere 0 near the x = 0 face, sphere 1 near x = 1 (fractional): neighbours through
        // the face, image −1 along x.
        let s = [Vector::new(0.05, 0.5, 0.5), Vector::new(0.95, 0.5, 0.5)];
        let r = [0.15, 0.1];
        let c = Contact {
            i: 0,
            j: 1,
            image: [-1, 0, 0],
            ..Contact::default()
        };
        let g = c.geometry(&h, &s, &r);
        // x_j − x_i − H e_x = H (0.9 − 1, 0, 0) = (−0.2, 0, 0) m.
        assert!((g.branch - Vector::new(-0.2, 0.0, 0.0)).norm() < 1e-15);
        assert!((g.dist_m - 0.2).abs() < 1e-15);
        assert!((g.overlap_m - 0.05).abs() < 1e-15);
    }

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
        // All four particles in block 0: one block holding the three contacts, none crossing.
        assert_eq!(store.block_start, vec![0, 3]);
        assert!(store.cross.is_empty());
    }

    /// The cross-block buffer's layout over three blocks: one slot per pair that crosses,
    /// block b's in its region, a region ordered by target then contact; and each particle's
    /// incoming list names, in ascending contact order, exactly the crossing pairs that end on
    /// it, as consecutive slots within each region.
    #[test]
    fn cross_block_slots_follow_the_targets() {
        let n = 3 * BLOCK;
        let mut pairs = Vec::new();
        // Pairs inside block 0, from block 0 to 1 and 2 (targets out of contact order), and
        // from block 1 to 2.
        for i in [3u32, 7, 700] {
            for j in [
                5u32,
                2 * BLOCK as u32 + 9,
                BLOCK as u32 + 40,
                BLOCK as u32 + 2,
            ] {
                if i < j {
                    pairs.push((i, j, [0i16; 3]));
                }
            }
        }
        for i in [BLOCK as u32 + 1, BLOCK as u32 + 500] {
            for j in [
                BLOCK as u32 + 600,
                2 * BLOCK as u32 + 9,
                2 * BLOCK as u32 + 3,
            ] {
                pairs.push((i, j, [0i16; 3]));
            }
        }
        pairs.sort();
        let mut store = ContactStore::default();
        store.merge(&pairs, &mut Vec::new(), n);
        let block = |k: u32| k as usize / BLOCK;
        let crossing: Vec<usize> = (0..store.contacts.len())
            .filter(|&a| block(store.contacts[a].i) != block(store.contacts[a].j))
            .collect();
        // 3 particles × 3 targets beyond block 0, and 2 × 2 from block 1 to block 2.
        assert_eq!(crossing.len(), 9 + 4);
        assert_eq!(store.out_start, vec![0, 9, 13, 13]);
        let slot_of =
            |a: usize| store.out_start[block(store.contacts[a].i)] + store.out_slot[a] as usize;
        let mut owner = vec![usize::MAX; crossing.len()];
        for &a in &crossing {
            owner[slot_of(a)] = a;
        }
        assert!(
            owner.iter().all(|&a| a != usize::MAX),
            "one slot per crossing pair"
        );
        for b in 0..3 {
            let region = &owner[store.out_start[b]..store.out_start[b + 1]];
            let keys: Vec<(u32, usize)> =
                region.iter().map(|&a| (store.contacts[a].j, a)).collect();
            assert!(
                keys.windows(2).all(|w| w[0] < w[1]),
                "region {b} by target: {keys:?}"
            );
        }
        for k in 0..n {
            let incoming: Vec<usize> = store.cross
                [store.cross_start[k] as usize..store.cross_start[k + 1] as usize]
                .iter()
                .map(|&slot| owner[slot as usize])
                .collect();
            let expected: Vec<usize> = crossing
                .iter()
                .copied()
                .filter(|&a| store.contacts[a].j as usize == k)
                .collect();
            assert_eq!(incoming, expected, "particle {k}");
        }
        // Particle 2 BLOCK + 9 gets three shares from block 0 and two from block 1: runs of
        // consecutive slots.
        let k = 2 * BLOCK + 9;
        let slots = &store.cross[store.cross_start[k] as usize..store.cross_start[k + 1] as usize];
        assert_eq!(slots.len(), 5);
        assert!(slots[..3].windows(2).all(|w| w[1] == w[0] + 1));
        assert_eq!(slots[4], slots[3] + 1);
    }
}
