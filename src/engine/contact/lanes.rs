//! The force pass of one block of contacts, with the contact law evaluated in SIMD lanes.
//!
//! Owns: the evaluation of one block's contacts. May not touch: particle state (read only),
//! other blocks' particles (their shares go to the cross-block buffer).

use super::linear_spring::{Conventions, SLIDING_TOLERANCE};
use super::store::{
    branch_from_positions, Contact, ContactOut, ContactSums, ForceInputs, PairKey, ParticleSum,
    PositionRadius,
};
use crate::math::lanes::{F4, M4, W};
use crate::math::Vector;

/// Contacts per screen–law–scatter round: the buffers (about 30 arrays of this length) stay
/// in the L1 cache.
const CHUNK: usize = 64;
const _: () = assert!(CHUNK.is_multiple_of(W));

/// The particle attributes the force pass reads, as slices of one common length n, and how
/// to screen the listed pairs.
pub(super) struct View<'a> {
    /// Few listed pairs touch (a loose or flowing packing, [`SPARSE_BELOW`]): the screen skips
    /// a pair that is apart with a branch, which the predictor then gets right almost always;
    /// otherwise it copies every pair without a branch. Both screens give the same numbers.
    pub sparse: bool,
    /// Cartesian positions `x = H s` and radii, one record per particle.
    pub x: &'a [PositionRadius],
    /// `H img` of each image code ([`super::store::image_shifts`]).
    pub shift: &'a [Vector; 32],
    /// Fluctuating velocities (m/s).
    pub v: &'a [Vector],
    /// Spins (rad/s).
    pub w: &'a [Vector],
    /// Radii (m).
    pub r: &'a [f64],
}

/// Below this fraction of listed pairs touching at the last pass, the screen branches on
/// "apart" ([`View::sparse`]). Measured on 10,000 Toyoura spheres, one thread: with 8 % of the
/// pairs touching the branching screen is about 30 % faster than the branchless one, in a dense
/// packing (about half touching) about as much slower.
pub(super) const SPARSE_BELOW: f64 = 0.2;

/// The mutable state of one block: its contacts, the cross-block buffer beside them and its
/// particles' sums (indices from `first`).
pub(super) struct BlockState<'a> {
    /// The screen's entries of the block's contacts (read for every pair; their touching flag
    /// kept equal to the contact's).
    pub keys: &'a mut [PairKey],
    /// The block's contacts (its particles as i): read and written only for the pairs that
    /// are not clearly apart, or that separate.
    pub contacts: &'a mut [Contact],
    /// Their normal dashpot coefficients (N s/m).
    pub dashpots: &'a [f64],
    /// The block's cross-block shares (its region of the store's buffer).
    pub shares: Shares<'a>,
    /// The sums of the block's particles (elastic and dashpot resultants, torques).
    pub sums: &'a mut [ParticleSum],
    /// The block's contacts that may touch (indices into `contacts`, ascending), when the
    /// store's reach ladder knows them; every other listed pair is apart, not flagged
    /// touching, and its share zero, so the pass need not read it. `None`: every contact.
    pub active: Option<&'a [u32]>,
    /// When the blocks run one after the other, in order, on one thread: the sums of the
    /// particles beyond the block (from its end on), into which its pairs that cross add
    /// their shares at once, in contact order: the gather's sums, formed without the buffer
    /// (`ContactStore::compute_forces`). `None`: the shares go to `shares`.
    pub incoming: Option<Incoming<'a>>,
}

/// The incoming sums of the particles beyond a block ([`BlockState::incoming`]), and beside
/// each whether a share was added to it in this pass: the particle's block then adds only
/// the sums that were (the others are `+0`, and adding `+0` changes no sum, none being `−0`).
pub(super) struct Incoming<'a> {
    /// The sums, from the block's end on.
    pub sums: &'a mut [ParticleSum],
    /// Beside `sums`: a share was added to it.
    pub added: &'a mut [bool],
}

/// One block's region of the cross-block buffer: the shares for later blocks of its pairs that
/// cross, each at its slot. The store orders a region by target particle (then contact), so
/// that the gather, which adds each particle's incoming shares in contact order, reads every
/// region front to back instead of one share here and one there.
pub(super) struct Shares<'a> {
    /// Each block contact's slot in `out` and `live` (meaningful for the pairs that cross).
    pub slot: &'a [u32],
    /// Cross-block shares, one per crossing pair. Invariant (set up by
    /// `ContactStore::build_index`, kept by the pass): the share of a pair that is not
    /// touching is zero, so that the sparse screen need not write pairs that stay apart.
    pub out: &'a mut [ContactOut],
    /// 1 where the pair touches (its share in `out` is then the one to gather), else 0: a
    /// byte per pair, so that the gather of a sparse pass reads the shares of the touching
    /// pairs alone. Kept with `out`.
    pub live: &'a mut [u8],
}

impl<'a> Shares<'a> {
    /// Splits at contact `nc` and share `ns`: the shares of the first blocks (their `nc`
    /// contacts' slots and their regions' `ns` shares) and those of the rest.
    pub(super) fn split_at(self, nc: usize, ns: usize) -> (Shares<'a>, Shares<'a>) {
        let (q0, q1) = self.slot.split_at(nc);
        let (o0, o1) = self.out.split_at_mut(ns);
        let (l0, l1) = self.live.split_at_mut(ns);
        (
            Shares {
                slot: q0,
                out: o0,
                live: l0,
            },
            Shares {
                slot: q1,
                out: o1,
                live: l1,
            },
        )
    }

    /// Contact k's share is zero (it does not touch).
    #[inline(always)]
    fn clear(&mut self, k: usize) {
        let at = self.slot[k] as usize;
        self.out[at] = ContactOut::default();
        self.live[at] = 0;
    }

    /// Contact k's share is `o` (it touches).
    #[inline(always)]
    fn set(&mut self, k: usize, o: ContactOut) {
        let at = self.slot[k] as usize;
        self.out[at] = o;
        self.live[at] = 1;
    }
}

/// Structure-of-arrays buffers of one chunk's hot contacts: inputs, then the law's outputs.
struct Buffers {
    /// Index of the contact in the block's slice.
    idx: [u32; CHUNK],
    /// Its particles.
    pi: [u32; CHUNK],
    pj: [u32; CHUNK],
    lx: [f64; CHUNK],
    ly: [f64; CHUNK],
    lz: [f64; CHUNK],
    d2: [f64; CHUNK],
    ri: [f64; CHUNK],
    rj: [f64; CHUNK],
    /// `v_j − v_i`.
    dvx: [f64; CHUNK],
    dvy: [f64; CHUNK],
    dvz: [f64; CHUNK],
    /// `ω_i r_i + ω_j r_j`.
    wrx: [f64; CHUNK],
    wry: [f64; CHUNK],
    wrz: [f64; CHUNK],
    /// History on input, new history on output.
    ftx: [f64; CHUNK],
    fty: [f64; CHUNK],
    ftz: [f64; CHUNK],
    dashpot: [f64; CHUNK],
    /// Outputs: touching, sliding (0 or 1).
    touching: [u8; CHUNK],
    sliding: [u8; CHUNK],
    /// Elastic force on j, `f_n n̂ + f_t`.
    fex: [f64; CHUNK],
    fey: [f64; CHUNK],
    fez: [f64; CHUNK],
    /// Dashpot force on j.
    fvx: [f64; CHUNK],
    fvy: [f64; CHUNK],
    fvz: [f64; CHUNK],
    /// `r_i (n̂ × f_t)` (the torque of the tangential force on i is minus it) and
    /// `−r_j (n̂ × f_t)` (the torque on j).
    tix: [f64; CHUNK],
    tiy: [f64; CHUNK],
    tiz: [f64; CHUNK],
    qjx: [f64; CHUNK],
    qjy: [f64; CHUNK],
    qjz: [f64; CHUNK],
    /// `f_n² / 2k_n`, `|f_t|² / 2k_s`, `k_n |l|²`, `δ`.
    e_n: [f64; CHUNK],
    e_t: [f64; CHUNK],
    kn_l2: [f64; CHUNK],
    overlap: [f64; CHUNK],
}

impl Buffers {
    fn new() -> Buffers {
        let z = [0.0; CHUNK];
        Buffers {
            idx: [0; CHUNK],
            pi: [0; CHUNK],
            pj: [0; CHUNK],
            lx: z,
            ly: z,
            lz: z,
            d2: z,
            ri: z,
            rj: z,
            dvx: z,
            dvy: z,
            dvz: z,
            wrx: z,
            wry: z,
            wrz: z,
            ftx: z,
            fty: z,
            ftz: z,
            dashpot: z,
            touching: [0; CHUNK],
            sliding: [0; CHUNK],
            fex: z,
            fey: z,
            fez: z,
            fvx: z,
            fvy: z,
            fvz: z,
            tix: z,
            tiy: z,
            tiz: z,
            qjx: z,
            qjy: z,
            qjz: z,
            e_n: z,
            e_t: z,
            kn_l2: z,
            overlap: z,
        }
    }
}

/// Evaluates the contacts of the block whose first particle is `first`, adds their forces to
/// the block's particles (and leaves the shares of particles beyond the block in `out`), and
/// returns the block's reductions.
///
/// A block's contacts are taken [`CHUNK`] at a time, in three phases:
/// 1. **screen** (one contact at a time): from the pair's 8-byte key and the two particles'
///    32-byte records `[x, r]` (`x = H s`, formed once a pass), the branch vector
///    `l = (x_j − x_i) + H img` and `|l|²`; a pair clearly apart is passed by (its 40-byte
///    contact is not read unless it separates now), any other is *hot*: `l`, `|l|²` and the
///    radii go into structure-of-arrays buffers, then a second loop over the hot pairs alone
///    adds `v_j − v_i`, `r_i ω_i + r_j ω_j`, the history `f_t` and the dashpot coefficient (so
///    a loose packing, where most listed pairs are apart, does not fetch them for every pair);
/// 2. **law** (all hot contacts at once): the contact law of [`super::linear_spring`] as one loop
///    over those buffers, without a branch, so that the compiler runs it in vector lanes (four
///    contacts per AVX2 instruction where the processor has it, chosen at run time);
/// 3. **scatter** (one contact at a time, in ascending contact order): the new history and
///    flags, the forces on the block's own particles, the cross-block shares and the
///    reductions.
///
/// Every expression of phase 2 is the one of the scalar law (`LinearSpring::force`,
/// `rotate_onto_plane`), operation for operation: IEEE arithmetic is exact per lane and Rust
/// never fuses a multiply and an add, so the lanes give the scalar law's numbers bit for bit,
/// on any processor (with or without AVX2). Phase 3 sums in contact order, as before: the
/// result does not depend on the number of threads either.
pub(super) fn block_pass(
    st: BlockState<'_>,
    first: usize,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) -> ContactSums {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above), the only requirement of a
            // `target_feature` function.
            return unsafe {
                if inp.elastic_sums {
                    block_pass_avx2::<true>(st, first, inp, view)
                } else {
                    block_pass_avx2::<false>(st, first, inp, view)
                }
            };
        }
    }
    if inp.elastic_sums {
        block_pass_any::<true>(st, first, inp, view)
    } else {
        block_pass_any::<false>(st, first, inp, view)
    }
}

/// [`block_pass`] compiled for AVX2 (four f64 lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_pass_avx2<const SUMS: bool>(
    st: BlockState<'_>,
    first: usize,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) -> ContactSums {
    block_pass_any::<SUMS>(st, first, inp, view)
}

/// [`block_pass`] for the baseline instruction set. `SUMS` ([`ForceInputs::elastic_sums`]):
/// the pass also sums `Σ f ⊗ l`, the elastic energy and `Σ k_n |l|²`; without it those three
/// are left zero (the touching count and the largest overlap are summed either way).
#[inline(always)]
fn block_pass_any<const SUMS: bool>(
    mut st: BlockState<'_>,
    first: usize,
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) -> ContactSums {
    let end = first + st.sums.len();
    let mut sums = ContactSums::default();
    let mut b = Buffers::new();
    let n_contacts = st.contacts.len();
    // One round: screen at most CHUNK contacts, the law over the kept ones, their scatter.
    #[inline(always)]
    fn round<const SUMS: bool>(
        st: &mut BlockState<'_>,
        pairs: impl Iterator<Item = usize>,
        (first, end): (usize, usize),
        inp: &ForceInputs<'_>,
        view: &View<'_>,
        b: &mut Buffers,
        sums: &mut ContactSums,
    ) {
        let m = screen(
            st.keys,
            st.contacts,
            st.dashpots,
            &mut st.shares,
            pairs,
            end,
            view,
            b,
        );
        law::<SUMS>(b, m, inp);
        scatter::<SUMS>(st, b, m, first, sums);
    }
    match st.active {
        Some(active) => {
            for chunk in active.chunks(CHUNK) {
                let pairs = chunk.iter().map(|&k| k as usize);
                round::<SUMS>(&mut st, pairs, (first, end), inp, view, &mut b, &mut sums);
            }
        }
        None => {
            for start in (0..n_contacts).step_by(CHUNK) {
                let pairs = start..(start + CHUNK).min(n_contacts);
                round::<SUMS>(&mut st, pairs, (first, end), inp, view, &mut b, &mut sums);
            }
        }
    }
    sums
}

/// Phase 1 over the contacts `pairs` (at most [`CHUNK`], ascending): pairs clearly apart are
/// marked apart; the others are copied into the buffers (by [`select`], sparse or dense as
/// `view.sparse` says), then their velocities, spins and histories are fetched. Returns their
/// number.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn screen(
    keys: &mut [PairKey],
    contacts: &mut [Contact],
    dashpots: &[f64],
    shares: &mut Shares<'_>,
    pairs: impl Iterator<Item = usize>,
    end: usize,
    view: &View<'_>,
    b: &mut Buffers,
) -> usize {
    let n = view.r.len();
    let (v, w) = (&view.v[..n], &view.w[..n]);
    let m = if view.sparse {
        select::<true>(keys, contacts, shares, pairs, end, view, b)
    } else {
        select::<false>(keys, contacts, shares, pairs, end, view, b)
    };
    // The kept pairs' velocities, spins and histories (fetched only for them). One check of
    // the particles' indices, which the four reads of v and w then need not repeat, and the
    // contact's (its dashpot coefficient, in a slice of the same length, needs none).
    let dashpots = &dashpots[..contacts.len()];
    for k in 0..m.min(CHUNK) {
        let at = b.idx[k] as usize;
        let (i, j) = (b.pi[k] as usize, b.pj[k] as usize);
        if !(i < n && j < n) {
            beyond(i, j, n);
        }
        let c = &contacts[at];
        let (ri, rj) = (b.ri[k], b.rj[k]);
        let dv = v[j] - v[i];
        let wr = w[i] * ri + w[j] * rj;
        (b.dvx[k], b.dvy[k], b.dvz[k]) = (dv.x, dv.y, dv.z);
        (b.wrx[k], b.wry[k], b.wrz[k]) = (wr.x, wr.y, wr.z);
        (b.ftx[k], b.fty[k], b.ftz[k]) = (c.ft.x, c.ft.y, c.ft.z);
        b.dashpot[k] = dashpots[at];
    }
    m
}

/// The pair's branch vector and `|l|²`, its radii, and whether it is *hot* (not clearly
/// apart: by far more than the round-off of the square root). Written as a negation so that
/// a NaN distance goes on to the law.
#[inline(always)]
fn classify(c: PairKey, view: &View<'_>) -> (Vector, f64, f64, f64, bool) {
    let x = view.x;
    let (i, j) = (c.i(), c.j());
    // The store holds i < j < n (merge); one check.
    if !(i < x.len() && j < x.len()) {
        beyond(i, j, x.len());
    }
    let (xi, xj) = (&x[i], &x[j]);
    let l = branch_from_positions(xi, xj, &view.shift[c.image_code()]);
    let d2 = l.norm_squared();
    let (ri, rj) = (xi[3], xj[3]);
    let reach = ri + rj;
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let hot = !(d2 > reach * reach * (1.0 + 1e-12));
    (l, d2, ri, rj, hot)
}

/// The panic of a pair beyond the particles (a broken store, never user input).
#[cold]
#[inline(never)]
fn beyond(i: usize, j: usize, n: usize) -> ! {
    panic!("contact ({i}, {j}) beyond {n} particles")
}

/// Selection of the hot pairs among the contacts `pairs` into the buffers; returns their
/// number. Every pair is read by its [`PairKey`]; its contact only if it separates now (a
/// touching pair now clearly apart loses its force and history, and its cross-block share,
/// [`separate_now`]). The shares of the hot pairs are the scatter's: it writes a touching
/// pair's and clears that of a pair that stops touching; every other share is already zero
/// ([`BlockState::out`]), so the screen writes none.
///
/// `SPARSE` (most listed pairs apart): a pair apart is skipped by a branch the predictor gets
/// right almost always, and the loop then touches nothing but its key and the two particles'
/// records. Otherwise (a dense packing, where touching or apart is a coin toss for the
/// predictor) the selection has no branch on it: every pair is written to the buffers at
/// position m and m moves on only for the hot ones; a separation (rare in both) is a branch.
#[inline(always)]
fn select<const SPARSE: bool>(
    keys: &mut [PairKey],
    contacts: &mut [Contact],
    shares: &mut Shares<'_>,
    pairs: impl Iterator<Item = usize>,
    end: usize,
    view: &View<'_>,
    b: &mut Buffers,
) -> usize {
    let mut m = 0;
    for k in pairs {
        let pair = keys[k];
        let (l, d2, ri, rj, hot) = classify(pair, view);
        if !hot && pair.touching() {
            separate_now(k, keys, contacts, shares, end);
        }
        if SPARSE && !hot {
            continue;
        }
        b.idx[m] = k as u32;
        (b.pi[m], b.pj[m]) = (pair.i() as u32, pair.j() as u32);
        (b.lx[m], b.ly[m], b.lz[m], b.d2[m]) = (l.x, l.y, l.z, d2);
        (b.ri[m], b.rj[m]) = (ri, rj);
        // A hot pair's contact is read after the selection of the whole round: ask for its
        // line now. (In the dense selection, without a branch: a pair apart asks for contact
        // 0's, which is in the cache already.)
        prefetch(contacts, if SPARSE { k } else { k * hot as usize });
        m += hot as usize;
    }
    m
}

/// Asks the cache for the line of contact `at`, which the fetch of the hot pairs' histories
/// reads up to [`CHUNK`] pairs later: the reads of a round then wait on no line one after
/// the other. Measured in back-to-back pairs (`bench/ab-pairs.sh`, `step_profile`, 1,000–2,000
/// steps of 10,000 spheres, with over without, median of the per-pair ratios): 0.90, 0.96 and
/// 0.94 at φ0 = 0.58, 0.98 dense, 0.97 and 0.93 in shear, 1.02 at φ0 = 0.55 (where few pairs
/// are hot); a prefetch of `v_j` and `ω_j` beside it gained nothing more (1.04, 1.05, the
/// ratio of that over this). A hint only: the
/// program's state and numbers are the same without it.
#[inline(always)]
fn prefetch(contacts: &[Contact], at: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(c) = contacts.get(at) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch reads nothing and writes nothing (it only hints the cache), and
        // its address is that of a live contact.
        unsafe { _mm_prefetch::<_MM_HINT_T0>((c as *const Contact).cast::<i8>()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (contacts, at);
}

/// Pair k (second particle j), which touched, is now apart: no force, no history, and no
/// share for a later block. The scatter calls it inline, for a pair the law found apart.
#[inline(always)]
fn separate(
    k: usize,
    j: usize,
    keys: &mut [PairKey],
    contacts: &mut [Contact],
    shares: &mut Shares<'_>,
    end: usize,
) {
    contacts[k].separate();
    keys[k].set_touching(false);
    if j >= end {
        shares.clear(k);
    }
}

/// [`separate`] for a pair the screen finds clearly apart: out of the screen's loop (it is
/// rare), so that the loop keeps no pointers into the contacts and shares for it.
#[cold]
#[inline(never)]
fn separate_now(
    k: usize,
    keys: &mut [PairKey],
    contacts: &mut [Contact],
    shares: &mut Shares<'_>,
    end: usize,
) {
    separate(k, keys[k].j(), keys, contacts, shares, end);
}

/// `((a0 b0 + a1 b1) + a2 b2)`: nalgebra's order for a 3-vector dot product and for a row of
/// a 3×3 matrix times a vector.
#[inline(always)]
fn dot3(a0: F4, a1: F4, a2: F4, b0: F4, b1: F4, b2: F4) -> F4 {
    a0 * b0 + a1 * b1 + a2 * b2
}

/// Phase 2: the law for the first `m` buffered contacts, [`W`] at a time (no branch on the
/// data; the branches below are on parameters shared by all contacts; lanes past `m` compute
/// on stale inputs and are never read). The expressions are those of `store::evaluate`,
/// `LinearSpring::force` and `rotate_onto_plane`, operation for operation.
///
/// `SUMS`: the reduction terms of the elastic sums (`f_n²/2k_n`, `|f_t|²/2k_s`, `k_n |l|²`)
/// are formed too.
#[inline(always)]
fn law<const SUMS: bool>(b: &mut Buffers, m: usize, inp: &ForceInputs<'_>) {
    let lm = inp.l;
    let e = |r: usize, c: usize| F4::splat(lm[(r, c)]);
    let (l00, l01, l02) = (e(0, 0), e(0, 1), e(0, 2));
    let (l10, l11, l12) = (e(1, 0), e(1, 1), e(1, 2));
    let (l20, l21, l22) = (e(2, 0), e(2, 1), e(2, 2));
    let affine = inp.affine_contact_velocity;
    let kn = F4::splat(inp.law.kn_n_per_m);
    let ks_dt = F4::splat(inp.law.ks_n_per_m * inp.dt_s);
    let mu = F4::splat(inp.law.friction);
    let tangential = !(inp.law.friction == 0.0 || inp.law.ks_n_per_m == 0.0);
    let lammps = inp.law.conventions == Conventions::Lammps;
    let (half_inv_kn, half_inv_ks) = (F4::splat(inp.half_inv_kn), F4::splat(inp.half_inv_ks));
    let (zero, one) = (F4::splat(0.0), F4::splat(1.0));
    let sliding_from = F4::splat(1.0 - SLIDING_TOLERANCE);
    for at in (0..m.min(CHUNK)).step_by(W) {
        let (lx, ly, lz) = (
            F4::load(&b.lx, at),
            F4::load(&b.ly, at),
            F4::load(&b.lz, at),
        );
        let dist = F4::load(&b.d2, at).sqrt();
        let (ri, rj) = (F4::load(&b.ri, at), F4::load(&b.rj, at));
        let overlap = ri + rj - dist;
        let touching = overlap
            .test(zero, |a, z| a > z)
            .and(dist.test(zero, |d, z| d != z));
        let inv = one / dist;
        let (nx, ny, nz) = (lx * inv, ly * inv, lz * inv);
        // spin = (ω_i r_i + ω_j r_j) × n̂
        let (ax, ay, az) = (
            F4::load(&b.wrx, at),
            F4::load(&b.wry, at),
            F4::load(&b.wrz, at),
        );
        let (sx, sy, sz) = (ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx);
        let (mut vx, mut vy, mut vz) = (
            F4::load(&b.dvx, at),
            F4::load(&b.dvy, at),
            F4::load(&b.dvz, at),
        );
        if affine {
            vx = vx + dot3(l00, l01, l02, lx, ly, lz);
            vy = vy + dot3(l10, l11, l12, lx, ly, lz);
            vz = vz + dot3(l20, l21, l22, lx, ly, lz);
        }
        let (vx, vy, vz) = (vx - sx, vy - sy, vz - sz);
        // LinearSpring::force
        let fn_elastic = kn * overlap;
        let vn = dot3(vx, vy, vz, nx, ny, nz);
        let dashpot = F4::load(&b.dashpot, at);
        let fvs = dashpot.map(|c| -c) * vn;
        let (fvx, fvy, fvz) = (nx * fvs, ny * fvs, nz * fvs);
        let (mut ftx, mut fty, mut ftz) = (zero, zero, zero);
        let mut sliding = M4([false; W]);
        if tangential {
            let (px, py, pz) = (
                F4::load(&b.ftx, at),
                F4::load(&b.fty, at),
                F4::load(&b.ftz, at),
            );
            let pn = dot3(px, py, pz, nx, ny, nz);
            let (qx, qy, qz) = (px - nx * pn, py - ny * pn, pz - nz * pn);
            let (rx, ry, rz, normal_for_limit) = if lammps {
                (qx, qy, qz, (fn_elastic - dashpot * vn).abs())
            } else {
                // rotate_onto_plane: |f| / |p| times p, zero when f or p is zero.
                let mag2 = dot3(px, py, pz, px, py, pz);
                let pm2 = dot3(qx, qy, qz, qx, qy, qz);
                let scale = (mag2 / pm2).sqrt();
                let keep = mag2
                    .test(zero, |a, z| a != z)
                    .and(pm2.test(zero, |a, z| a != z));
                (
                    keep.select(qx * scale, zero),
                    keep.select(qy * scale, zero),
                    keep.select(qz * scale, zero),
                    fn_elastic,
                )
            };
            let (tx, ty, tz) = (vx - nx * vn, vy - ny * vn, vz - nz * vn);
            let (ux, uy, uz) = (rx - tx * ks_dt, ry - ty * ks_dt, rz - tz * ks_dt);
            let limit = mu * normal_for_limit;
            let mag = dot3(ux, uy, uz, ux, uy, uz).sqrt();
            let cap = (limit / mag).min(one);
            (ftx, fty, ftz) = (ux * cap, uy * cap, uz * cap);
            sliding = mag.test(sliding_from * limit, |a, b| a >= b);
        }
        // store::evaluate: the elastic force, n̂ × f_t and the reduction terms.
        touching.store(&mut b.touching, at);
        sliding.store(&mut b.sliding, at);
        ftx.store(&mut b.ftx, at);
        fty.store(&mut b.fty, at);
        ftz.store(&mut b.ftz, at);
        fvx.store(&mut b.fvx, at);
        fvy.store(&mut b.fvy, at);
        fvz.store(&mut b.fvz, at);
        (nx * fn_elastic + ftx).store(&mut b.fex, at);
        (ny * fn_elastic + fty).store(&mut b.fey, at);
        (nz * fn_elastic + ftz).store(&mut b.fez, at);
        let (cx, cy, cz) = (
            ny * ftz - nz * fty,
            nz * ftx - nx * ftz,
            nx * fty - ny * ftx,
        );
        (cx * ri).store(&mut b.tix, at);
        (cy * ri).store(&mut b.tiy, at);
        (cz * ri).store(&mut b.tiz, at);
        let neg = |t: f64| -t;
        (cx * rj).map(neg).store(&mut b.qjx, at);
        (cy * rj).map(neg).store(&mut b.qjy, at);
        (cz * rj).map(neg).store(&mut b.qjz, at);
        if SUMS {
            (fn_elastic * fn_elastic * half_inv_kn).store(&mut b.e_n, at);
            (dot3(ftx, fty, ftz, ftx, fty, ftz) * half_inv_ks).store(&mut b.e_t, at);
            (kn * dist * dist).store(&mut b.kn_l2, at);
        }
        overlap.store(&mut b.overlap, at);
    }
}

/// Phase 3: the results of the first `m` buffered contacts into the contacts, the block's
/// particles (or the cross-block buffer) and the reductions, in ascending contact order: the
/// expressions and the order of `store::evaluate` and of the block loop before it.
///
/// `Σ f ⊗ l` is summed a column at a time in lanes: column b gains `f_e l_b` (the first three
/// lanes; the fourth is padding), so each element still adds its contacts' products one after
/// the other, in contact order, as nine scalar sums would.
///
/// Without `SUMS` the elastic sums (`Σ f ⊗ l`, the energy, `Σ k_n |l|²`) are not added to
/// (their terms are [`block_elastic_sums`]' to form, when they are asked for).
#[inline(always)]
fn scatter<const SUMS: bool>(
    st: &mut BlockState<'_>,
    b: &Buffers,
    m: usize,
    first: usize,
    sums: &mut ContactSums,
) {
    let end = first + st.sums.len();
    let column = |c: usize| F4([sums.fl[(0, c)], sums.fl[(1, c)], sums.fl[(2, c)], 0.0]);
    let mut fl = [column(0), column(1), column(2)];
    for k in 0..m.min(CHUNK) {
        let at = b.idx[k] as usize;
        let (i, j) = (b.pi[k] as usize, b.pj[k] as usize);
        let c = &mut st.contacts[at];
        if b.touching[k] == 0 {
            if c.touching {
                // Its cross-block share, if any, was the last pass's: cleared with the rest.
                separate(at, j, st.keys, st.contacts, &mut st.shares, end);
            }
            continue;
        }
        if !c.touching {
            st.keys[at].set_touching(true);
        }
        c.ft = Vector::new(b.ftx[k], b.fty[k], b.ftz[k]);
        c.touching = true;
        c.sliding = b.sliding[k] != 0;
        // The share's rows (`ParticleSum::rows`): `[f_e, f_v,x]` (also the column factor of
        // Σ f ⊗ l, whose fourth lane is dropped), then `[f_v,y, f_v,z, t_x, t_y]` and `t_z`
        // with i's and with j's torque term.
        let a = F4([b.fex[k], b.fey[k], b.fez[k], b.fvx[k]]);
        if SUMS {
            fl[0] = fl[0] + a * F4::splat(b.lx[k]);
            fl[1] = fl[1] + a * F4::splat(b.ly[k]);
            fl[2] = fl[2] + a * F4::splat(b.lz[k]);
            sums.e_pot_j += b.e_n[k];
            sums.e_pot_j += b.e_t[k];
            sums.kn_l2 += b.kn_l2[k];
        }
        sums.n_touching += 1;
        // The ratio δ / min(r_i, r_j) only when it may be a new maximum (a division saved).
        let (overlap, r_min) = (b.overlap[k], b.ri[k].min(b.rj[k]));
        if overlap > sums.max_overlap_ratio * r_min {
            sums.max_overlap_ratio = sums.max_overlap_ratio.max(overlap / r_min);
        }
        let li = i - first;
        // i: `− (f_e, f_v, r_i (n̂ × f_t))`.
        let bi = F4([b.fvy[k], b.fvz[k], b.tix[k], b.tiy[k]]);
        st.sums[li].sub((a, bi, b.tiz[k]));
        // j: `+ (f_e, f_v, −r_j (n̂ × f_t))`, the same numbers as `− r_j (n̂ × f_t)` for the
        // torque (IEEE subtraction is the addition of the negated operand). j's share goes to j
        // when j is in the block, else to the cross-block buffer (a branch: the predictor sees
        // runs of pairs inside the block, and either side is cheaper than writing both, one into
        // a sink).
        if j < end {
            let bj = F4([b.fvy[k], b.fvz[k], b.qjx[k], b.qjy[k]]);
            st.sums[j - first].add((a, bj, b.qjz[k]));
        } else if let Some(incoming) = st.incoming.as_mut() {
            // The gather's sum of j's incoming shares, formed here in the same order.
            let bj = F4([b.fvy[k], b.fvz[k], b.qjx[k], b.qjy[k]]);
            incoming.sums[j - end].add((a, bj, b.qjz[k]));
            incoming.added[j - end] = true;
        } else {
            st.shares.set(
                at,
                ContactOut {
                    f_elastic: Vector::new(b.fex[k], b.fey[k], b.fez[k]),
                    f_viscous: Vector::new(b.fvx[k], b.fvy[k], b.fvz[k]),
                    torque_j: Vector::new(b.qjx[k], b.qjy[k], b.qjz[k]),
                },
            );
        }
    }
    if SUMS {
        for (c, col) in fl.iter().enumerate() {
            for a in 0..3 {
                sums.fl[(a, c)] = col.0[a];
            }
        }
    }
}

/// The elastic sums of one block's touching contacts, `(Σ f_e ⊗ l, Σ f_n²/2k_n + |f_t|²/2k_s,
/// Σ k_n |l|²)`, formed after its pass from the pass's records `[x, r]` (`view.x`) and the
/// contacts' new histories: the terms of [`law`] and the additions of [`scatter`], expression
/// for expression and in contact order, so that the numbers are those a pass with `SUMS`
/// returns, bit for bit. Only the touching contacts add a term, as in the scatter; a pass
/// reads every touching contact (the reach ladder keeps them active), so that the branch
/// vectors here are those the pass used.
pub(super) fn block_elastic_sums(
    keys: &[PairKey],
    contacts: &[Contact],
    inp: &ForceInputs<'_>,
    view: &View<'_>,
) -> (crate::math::Matrix, f64, f64) {
    let kn = inp.law.kn_n_per_m;
    let (half_inv_kn, half_inv_ks) = (inp.half_inv_kn, inp.half_inv_ks);
    let mut fl = crate::math::Matrix::zeros();
    let (mut e_pot_j, mut kn_l2) = (0.0, 0.0);
    for (key, c) in keys.iter().zip(contacts) {
        if !c.touching {
            continue;
        }
        let (l, d2, ri, rj, _) = classify(*key, view);
        let dist = d2.sqrt();
        let overlap = ri + rj - dist;
        let inv = 1.0 / dist;
        let (nx, ny, nz) = (l.x * inv, l.y * inv, l.z * inv);
        let fn_elastic = kn * overlap;
        let (ftx, fty, ftz) = (c.ft.x, c.ft.y, c.ft.z);
        let fe = [
            nx * fn_elastic + ftx,
            ny * fn_elastic + fty,
            nz * fn_elastic + ftz,
        ];
        let lc = [l.x, l.y, l.z];
        for (col, lb) in lc.iter().enumerate() {
            for (row, fa) in fe.iter().enumerate() {
                fl[(row, col)] += fa * lb;
            }
        }
        e_pot_j += fn_elastic * fn_elastic * half_inv_kn;
        e_pot_j += (ftx * ftx + fty * fty + ftz * ftz) * half_inv_ks;
        kn_l2 += kn * dist * dist;
    }
    (fl, e_pot_j, kn_l2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::contact::linear_spring::LinearSpring;
    use crate::engine::contact::store::{image_shifts, positions_into};
    use crate::engine::damping::Damping;
    use crate::engine::particles::Particles;
    use crate::math::Matrix;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Forces of one block as (contacts, (out, live), elastic, viscous, torque, sums).
    type Result = (
        Vec<Contact>,
        (Vec<ContactOut>, Vec<u8>),
        Vec<Vector>,
        Vec<Vector>,
        Vec<Vector>,
        ContactSums,
    );

    /// 40 spheres of radius 0.2–0.3 in a unit cell (a third of all pairs overlap), random
    /// velocities, spins and histories, every pair a contact; the block holds the first 30
    /// spheres, so pairs with j ≥ 30 cross.
    fn scene(seed: u64) -> (Particles, Vec<Contact>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = 40;
        let mut p = Particles::default();
        let rv = |rng: &mut ChaCha8Rng, a: f64| {
            Vector::new(
                rng.gen_range(-a..a),
                rng.gen_range(-a..a),
                rng.gen_range(-a..a),
            )
        };
        for _ in 0..n {
            p.s.push(rv(&mut rng, 0.5).add_scalar(0.5));
            p.v.push(rv(&mut rng, 1.0));
            p.w.push(rv(&mut rng, 10.0));
            p.r.push(rng.gen_range(0.2..0.3));
        }
        let (mut contacts, mut dashpots) = (Vec::new(), Vec::new());
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                let touching = rng.gen_bool(0.5);
                // The nearest image (so that every image code occurs, and more pairs touch).
                let d = p.s[j as usize] - p.s[i as usize];
                let image = [0, 1, 2].map(|a| -(d[a].round() as i16));
                contacts.push(Contact {
                    i,
                    j,
                    image,
                    touching,
                    sliding: touching && rng.gen_bool(0.3),
                    ft: if touching {
                        rv(&mut rng, 5.0)
                    } else {
                        Vector::zeros()
                    },
                });
                dashpots.push(rng.gen_range(0.0..2.0));
            }
        }
        // Exact zeros of the history (rotate_onto_plane's zero branches) on some contacts.
        contacts[3].ft = Vector::zeros();
        (p, contacts, dashpots)
    }

    fn inputs<'a>(
        p: &'a Particles,
        h: &'a Matrix,
        l: &'a Matrix,
        law: LinearSpring,
    ) -> ForceInputs<'a> {
        ForceInputs {
            particles: p,
            h,
            l,
            law,
            damping: Damping {
                local_alpha: 0.0,
                contact_viscous_ratio: 0.1,
                background_drag: 0.0,
            },
            dt_s: 1e-3,
            dashpot_rate_per_s: None,
            half_inv_kn: 0.5 / law.kn_n_per_m,
            half_inv_ks: 0.5 / law.ks_n_per_m,
            affine_contact_velocity: law.conventions == Conventions::Jam,
            reach: None,
            skin_m: 0.0,
            elastic_sums: true,
        }
    }

    const BLOCK_END: usize = 30;

    /// The pass of one block, by `pass`, with the sparse or the dense screen. The
    /// cross-block shares start as a previous pass left them: zero for a pair apart (the
    /// invariant), a stale value for one that touched and crosses (the pass must overwrite or
    /// clear it).
    fn run(
        p: &Particles,
        h: &Matrix,
        contacts: &[Contact],
        dashpots: &[f64],
        sparse: bool,
        active: Option<&[u32]>,
        pass: impl Fn(BlockState<'_>, &View<'_>) -> ContactSums,
    ) -> Result {
        let stale = ContactOut {
            f_elastic: Vector::new(1.0, 2.0, 3.0),
            f_viscous: Vector::new(4.0, 5.0, 6.0),
            torque_j: Vector::new(7.0, 8.0, 9.0),
        };
        let out: Vec<ContactOut> = contacts
            .iter()
            .map(|c| {
                if c.touching && c.j as usize >= BLOCK_END {
                    stale
                } else {
                    ContactOut::default()
                }
            })
            .collect();
        let mut live: Vec<u8> = out
            .iter()
            .map(|o| u8::from(*o != ContactOut::default()))
            .collect();
        let (mut c, mut out) = (contacts.to_vec(), out);
        let mut ps = vec![ParticleSum::default(); BLOCK_END];
        let mut x = Vec::new();
        positions_into(h, &p.s, &p.r, &mut x);
        let shift = image_shifts(h);
        let view = View {
            sparse,
            x: &x,
            shift: &shift,
            v: &p.v,
            w: &p.w,
            r: &p.r,
        };
        let mut keys: Vec<PairKey> = c.iter().map(PairKey::of).collect();
        // One slot per contact, in contact order (the store gives slots to crossing pairs
        // alone, ordered by target; the pass only follows the map).
        let slot: Vec<u32> = (0..c.len() as u32).collect();
        let sums = pass(
            BlockState {
                keys: &mut keys,
                contacts: &mut c,
                dashpots,
                shares: Shares {
                    slot: &slot,
                    out: &mut out,
                    live: &mut live,
                },
                sums: &mut ps,
                active,
                incoming: None,
            },
            &view,
        );
        let (e, v, t) = (
            ps.iter().map(ParticleSum::elastic).collect(),
            ps.iter().map(ParticleSum::viscous).collect(),
            ps.iter().map(ParticleSum::torque).collect(),
        );
        // The keys' touching flags still mirror the contacts'.
        assert!(keys == c.iter().map(PairKey::of).collect::<Vec<_>>());
        (c, (out, live), e, v, t, sums)
    }

    /// The reference: each contact on its own with the scalar law `LinearSpring::force`, in
    /// contact order (the force pass before the lanes).
    fn scalar(
        p: &Particles,
        contacts: &[Contact],
        dashpots: &[f64],
        inp: &ForceInputs<'_>,
    ) -> Result {
        run(p, inp.h, contacts, dashpots, false, None, |st, view| {
            let mut sums = ContactSums::default();
            for (k, c) in st.contacts.iter_mut().enumerate() {
                let (i, j) = (c.i as usize, c.j as usize);
                // This pass's share of a crossing pair: zero unless it touches.
                st.shares.out[k] = ContactOut::default();
                st.shares.live[k] = 0;
                let l = c.geometry(inp.h, &p.s, &p.r).branch;
                let d2 = l.norm_squared();
                let (ri, rj) = (view.r[i], view.r[j]);
                let dist = d2.sqrt();
                let overlap = ri + rj - dist;
                if d2 > (ri + rj) * (ri + rj) * (1.0 + 1e-12) || overlap <= 0.0 {
                    c.separate();
                    st.keys[k] = PairKey::of(c);
                    continue;
                }
                let n = l * (1.0 / dist);
                let spin = (view.w[i] * ri + view.w[j] * rj).cross(&n);
                let v_rel = if inp.affine_contact_velocity {
                    view.v[j] - view.v[i] + inp.l * l - spin
                } else {
                    view.v[j] - view.v[i] - spin
                };
                let f = inp
                    .law
                    .force(&n, overlap, &v_rel, &c.ft, dashpots[k], inp.dt_s);
                (c.ft, c.touching, c.sliding) = (f.ft, true, f.sliding);
                st.keys[k] = PairKey::of(c);
                let fe = n * f.fn_elastic + f.ft;
                sums.fl += fe * l.transpose();
                sums.e_pot_j += f.fn_elastic * f.fn_elastic * inp.half_inv_kn;
                sums.e_pot_j += f.ft.norm_squared() * inp.half_inv_ks;
                sums.n_touching += 1;
                sums.kn_l2 += inp.law.kn_n_per_m * dist * dist;
                sums.max_overlap_ratio = sums.max_overlap_ratio.max(overlap / ri.min(rj));
                let nxft = n.cross(&f.ft);
                // Each sum's nine numbers as scalars, as the pass before the lanes added them.
                let add = |sum: &mut ParticleSum, at: usize, x: Vector| {
                    for a in 0..3 {
                        sum.0[at + a] += x[a];
                    }
                };
                let sub = |sum: &mut ParticleSum, at: usize, x: Vector| {
                    for a in 0..3 {
                        sum.0[at + a] -= x[a];
                    }
                };
                sub(&mut st.sums[i], 0, fe);
                sub(&mut st.sums[i], 3, f.f_viscous);
                sub(&mut st.sums[i], 6, nxft * ri);
                if j < BLOCK_END {
                    add(&mut st.sums[j], 0, fe);
                    add(&mut st.sums[j], 3, f.f_viscous);
                    sub(&mut st.sums[j], 6, nxft * rj);
                } else {
                    st.shares.out[k] = ContactOut {
                        f_elastic: fe,
                        f_viscous: f.f_viscous,
                        torque_j: -(nxft * rj),
                    };
                    st.shares.live[k] = 1;
                }
            }
            sums
        })
    }

    /// Only the block's contacts (i in the block).
    fn block_contacts(contacts: &[Contact]) -> Vec<Contact> {
        contacts
            .iter()
            .filter(|c| (c.i as usize) < BLOCK_END)
            .copied()
            .collect()
    }

    /// The lanes give the scalar law's numbers bit for bit — forces, torques, histories,
    /// flags, cross-block shares and reductions — for both conventions, with and without
    /// friction, under a velocity gradient, on the baseline instruction set and with AVX2,
    /// with the sparse (branching) and the dense (branchless) screen, and reading only a
    /// reach ladder's list of the pairs (the touching and flagged ones and some apart).
    #[test]
    fn lanes_reproduce_the_scalar_law_bit_for_bit() {
        let h = Matrix::new(1.0, 0.02, 0.0, 0.0, 0.97, 0.01, 0.0, 0.0, 1.03);
        let lg = Matrix::new(-0.3, 0.1, 0.0, 0.05, 0.2, 0.0, 0.0, -0.1, 0.1);
        for seed in 0..4 {
            let (p, all, all_dashpots) = scene(seed);
            let contacts = block_contacts(&all);
            // The block's contacts are the first ones (the scene lists them by i).
            assert!(all[..contacts.len()] == contacts[..]);
            let dashpots = &all_dashpots[..contacts.len()];
            for (friction, conventions) in [
                (0.5, Conventions::Jam),
                (0.5, Conventions::Lammps),
                (0.0, Conventions::Jam),
            ] {
                let law = LinearSpring {
                    // soft: μ k_n δ is of the order of the histories, so some contacts slide
                    kn_n_per_m: 20.0,
                    ks_n_per_m: 14.0,
                    friction,
                    conventions,
                };
                let inp = inputs(&p, &h, &lg, law);
                let want = scalar(&p, &contacts, dashpots, &inp);
                assert!(want.5.n_touching > 50, "too few touching pairs to test");
                assert!(want.0.iter().any(|c| c.sliding) || friction == 0.0);
                for sparse in [false, true] {
                    let got = run(&p, &h, &contacts, dashpots, sparse, None, |st, view| {
                        block_pass_any::<true>(st, 0, &inp, view)
                    });
                    assert_eq!(
                        got, want,
                        "seed {seed}, mu {friction}, {conventions:?}, sparse {sparse}"
                    );
                    // Without the elastic sums: the pass leaves them zero, and
                    // `block_elastic_sums` forms them afterwards, the same numbers.
                    let lean = run(&p, &h, &contacts, dashpots, sparse, None, |st, view| {
                        let BlockState {
                            keys,
                            contacts,
                            dashpots,
                            shares,
                            sums,
                            active,
                            incoming,
                        } = st;
                        let mut s = block_pass_any::<false>(
                            BlockState {
                                keys: &mut *keys,
                                contacts: &mut *contacts,
                                dashpots,
                                shares,
                                sums,
                                active,
                                incoming,
                            },
                            0,
                            &inp,
                            view,
                        );
                        assert!(s.fl == Matrix::zeros() && s.e_pot_j == 0.0 && s.kn_l2 == 0.0);
                        (s.fl, s.e_pot_j, s.kn_l2) = block_elastic_sums(keys, contacts, &inp, view);
                        s
                    });
                    assert_eq!(
                        lean, want,
                        "formed sums, seed {seed}, mu {friction}, {conventions:?}, sparse {sparse}"
                    );
                    // The reach ladder's list: every pair that touches now or is flagged
                    // touching, plus every third pair apart (a list may hold pairs apart);
                    // the others are skipped, and must have been apart and left alone.
                    let active: Vec<u32> = (0..contacts.len())
                        .filter(|&k| {
                            let c = &contacts[k];
                            let l = c.geometry(&h, &p.s, &p.r).branch;
                            let reach = p.r[c.i as usize] + p.r[c.j as usize];
                            c.touching || l.norm() <= reach * (1.0 + 1e-9) || k % 3 == 0
                        })
                        .map(|k| k as u32)
                        .collect();
                    assert!(
                        active.len() < contacts.len() * 9 / 10,
                        "too few pairs skipped"
                    );
                    let laddered = run(
                        &p,
                        &h,
                        &contacts,
                        dashpots,
                        sparse,
                        Some(&active),
                        |st, view| block_pass_any::<true>(st, 0, &inp, view),
                    );
                    assert_eq!(
                        laddered, want,
                        "ladder, seed {seed}, mu {friction}, {conventions:?}, sparse {sparse}"
                    );
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") {
                        let avx = run(&p, &h, &contacts, dashpots, sparse, None, |st, view| {
                            // SAFETY: AVX2 is present (checked above).
                            unsafe { block_pass_avx2::<true>(st, 0, &inp, view) }
                        });
                        assert_eq!(
                            avx, want,
                            "AVX2, seed {seed}, mu {friction}, sparse {sparse}"
                        );
                    }
                }
            }
        }
    }
}
