//! Velocity-Verlet integration of the fluctuating velocities and spins.
//!
//! The equations are `ds/dt = H⁻¹ v'` (the affine motion is carried by H), `dv'/dt = F/m`,
//! `dω/dt = T/I`. A step is a half kick `v' += F Δt/2m` with the forces of the previous step,
//! a drift `s += H⁻¹ v' Δt` (and `u_na += v' Δt`), then — after the cell deformation and the
//! new contact forces — a second half kick. Velocity-dependent forces (dashpots, local damping,
//! drag) use the half-step velocities, as LAMMPS does.
//!
//! Owns: the per-particle update and the per-particle force assembly (damping, drag; the
//! contact sums come from the store in a fixed order). May not touch: the cell or contact history.

use super::contact::store::{position, ContactStore, ParticleSum, PositionRadius};
use super::damping::{self, Damping};
use super::particles::Particles;
use crate::math::lanes::F4;
use crate::math::{is_diagonal, mat_vec, Matrix, Vector};
use rayon::prelude::*;

/// Particles per parallel task (each a plain loop over its slices); results are the same on
/// any number of threads.
const CHUNK: usize = 1024;

/// At least this many chunks per rayon task (scheduling only; results are the same).
const MIN_CHUNKS_PER_TASK: usize = 4;

/// A branch-free test that every number of a pass is finite: it sums `0 x`, which is 0 for a
/// finite x and NaN for an infinite or NaN one (and NaN stays NaN in a sum; the product
/// cannot overflow as a sum of the coordinates could). The per-number `is_finite` it
/// replaces was two compares and a branch per coordinate.
#[derive(Clone, Copy, Debug, Default)]
struct NotFinite(f64);

impl NotFinite {
    #[inline(always)]
    fn add(&mut self, x: &Vector) {
        self.0 += (0.0 * x.x + 0.0 * x.y) + 0.0 * x.z;
    }

    /// Adds a particle's `|H' (s − s_b)|²`, which is finite exactly when its new s is (s_b and
    /// H' are finite, H' invertible), short of an overflow of the square itself (|s| ≳ 1e150, a
    /// runaway that this then reports as one): one product and one sum instead of three each.
    #[inline(always)]
    fn add_square(&mut self, d2: f64) {
        self.0 += 0.0 * d2;
    }

    /// Every number added was finite.
    #[inline(always)]
    fn none(self) -> bool {
        self.0 == 0.0
    }
}

/// What the drift reports for the neighbour list and the stability check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// Largest `|H' (s − s_b)|` over the particles (m): each particle's own motion since the
    /// last neighbour build, measured in `H'`, the cell after this step's deformation (the
    /// cell's deformation is the other term of the approach bound,
    /// [`super::neighbors::Neighbors`]). Infinite when the reference state does not match the
    /// particles.
    pub max_displacement_m: f64,
    /// Every new s is finite.
    pub finite: bool,
    /// Some sphere's `|H' (s − s_b)|` exceeds its reach-ladder allowance (or there were no
    /// allowances to check): the contact store must make its list of active pairs again
    /// ([`super::contact::store::Reach::beyond_allowance`]).
    pub beyond_allowance: bool,
    /// The pass wrote the force pass's records `[H' s, r]` of the new s into the buffer it
    /// was given (it does when it measures displacements, which takes `H' s` already).
    pub positions_written: bool,
}

/// What the drift measures each displacement against: the coordinates s_b of the last
/// neighbour build (empty before the first), and the reach ladder's allowances
/// (`contact::store::ContactStore::ladder_allowances_m`; empty when there are none).
#[derive(Clone, Copy, Debug)]
pub struct BuildRef<'a> {
    /// s_b.
    pub s_ref: &'a [Vector],
    /// `T_k` (m).
    pub allowance_m: &'a [f64],
}

/// Where the drift pass takes the force of its first half kick from.
#[derive(Clone, Copy)]
pub enum Kick<'a> {
    /// The forces `f`, `t` that the last step's [`assemble_and_kick`] stored.
    Stored,
    /// The last step's second half kick was deferred ([`super::Engine::advance`]): the pass
    /// assembles those forces from the last force pass's contact sums (the drift's `sums`),
    /// damping and drag, and does that half kick first, with the same expressions as
    /// [`assemble_and_kick`] (the same bits). It leaves each sum zero once read, as the next
    /// force pass starts them ([`ContactStore::put_particle_sums`]), so that pass need not
    /// write them all once more.
    Deferred {
        /// The damping in force.
        damping: &'a Damping,
        /// k_n (N/m), for the background drag rate.
        kn_n_per_m: f64,
    },
}

/// The first half kick and the drift of a step: `v' += F Δt/2m`, `ω += T Δt/2I`,
/// `s += H⁻¹ v' Δt`, `u_na += v' Δt`. Also measures, in the same pass, each particle's
/// displacement since the last neighbour build, `|H' (s − s_b)|` (`h_next` the cell H' after
/// this step's deformation, `s_ref` the coordinates s_b of the build), reduced by a maximum (exact
/// in any order). With [`Kick::Deferred`] the last step's second half kick comes first, in the
/// same pass: the velocities, spins and masses are read and written once instead of twice, and
/// the forces are not stored (the per-particle passes stream their arrays from beyond the L2
/// cache at 10,000 spheres, so this is about a third of their memory traffic). Each
/// displacement is also compared with its sphere's reach-ladder allowance
/// ([`BuildRef::allowance_m`]; none when it is empty).
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    p: &mut Particles,
    kick: Kick<'_>,
    sums: &mut [ParticleSum],
    h_inv: &Matrix,
    dt_s: f64,
    h_next: &Matrix,
    build: BuildRef<'_>,
    positions: &mut Vec<PositionRadius>,
) -> Drift {
    // A rectangular cell (every stage but simple shear) has exact zeros off the diagonal of H
    // and H⁻¹; its products are then taken as three, not nine (see `mat_vec`).
    let diagonal = is_diagonal(h_inv) && is_diagonal(h_next);
    match (matches!(kick, Kick::Deferred { .. }), diagonal) {
        (false, false) => {
            drift_pass::<false, false>(p, kick, sums, h_inv, dt_s, h_next, build, positions)
        }
        (false, true) => {
            drift_pass::<false, true>(p, kick, sums, h_inv, dt_s, h_next, build, positions)
        }
        (true, false) => {
            drift_pass::<true, false>(p, kick, sums, h_inv, dt_s, h_next, build, positions)
        }
        (true, true) => {
            drift_pass::<true, true>(p, kick, sums, h_inv, dt_s, h_next, build, positions)
        }
    }
}

/// [`kick_drift`], compiled with and without the deferred half kick (`DEFERRED`, which says
/// whether `kick` is [`Kick::Deferred`]), for a general and a rectangular cell (`DIAGONAL`).
#[allow(clippy::too_many_arguments)]
fn drift_pass<const DEFERRED: bool, const DIAGONAL: bool>(
    p: &mut Particles,
    kick: Kick<'_>,
    sums: &mut [ParticleSum],
    h_inv: &Matrix,
    dt_s: f64,
    h_next: &Matrix,
    build: BuildRef<'_>,
    positions: &mut Vec<PositionRadius>,
) -> Drift {
    let half = 0.5 * dt_s;
    let BuildRef { s_ref, allowance_m } = build;
    let with_ref = s_ref.len() == p.len();
    let Particles {
        s,
        v,
        w,
        f,
        t,
        m,
        inv_m,
        inv_i,
        u_nonaffine,
        r,
        ..
    } = p;
    let n = s.len();
    // The force pass's records, written where the displacements are measured (by
    // `position`, as the force pass would form them).
    positions.resize(n, [0.0; 4]);
    let r = &r[..n];
    let (inv_m, inv_i) = (&inv_m[..n], &inv_i[..n]);
    // The forces: stored by the last step, or assembled here from its contact sums.
    let (f, t) = if DEFERRED {
        (&[][..], &[][..])
    } else {
        (&f[..n], &t[..n])
    };
    let no_damping = Damping::default();
    let (damping, kn_n_per_m, m) = match kick {
        Kick::Deferred {
            damping,
            kn_n_per_m,
        } => (damping, kn_n_per_m, &m[..n]),
        Kick::Stored => (&no_damping, 0.0, &[][..]),
    };
    // One sum per particle in either case (so that the chunks below line up); only a
    // deferred kick reads them.
    let sums = &mut sums[..n];
    let s_ref = if with_ref { &s_ref[..n] } else { &[][..] };
    let check = with_ref && allowance_m.len() == n;
    let allowance_m = if check { &allowance_m[..n] } else { &[][..] };
    let step = DriftStep {
        h_inv,
        h_next,
        dt_s,
        half,
        damping,
        kn_n_per_m,
        next_diagonal: is_diagonal(h_next),
    };
    let (max_displacement2, finite, beyond) = s
        .par_chunks_mut(CHUNK)
        .zip(v.par_chunks_mut(CHUNK))
        .zip(w.par_chunks_mut(CHUNK))
        .zip(u_nonaffine.par_chunks_mut(CHUNK))
        .zip(positions.par_chunks_mut(CHUNK))
        .zip(sums.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(MIN_CHUNKS_PER_TASK)
        .map(|(b, (((((s, v), w), u), x), sums))| {
            let first = b * CHUNK;
            let len = s.len();
            let range = first..first + len;
            let (v, w, u) = (&mut v[..len], &mut w[..len], &mut u[..len]);
            let (inv_m, inv_i) = (&inv_m[range.clone()], &inv_i[range.clone()]);
            let (f, t) = if DEFERRED {
                (&[][..], &[][..])
            } else {
                (&f[range.clone()], &t[range.clone()])
            };
            // The contact sums and masses of the deferred kick (empty without one).
            let (sums, m) = if DEFERRED {
                (sums, &m[range.clone()])
            } else {
                (&mut [][..], &[][..])
            };
            let chunk = DriftChunk {
                s,
                v,
                w,
                u,
                inv_m,
                inv_i,
                f,
                t,
                sums: (sums, m),
                s_ref: if with_ref {
                    &s_ref[range.clone()]
                } else {
                    &[][..]
                },
                allowance_m: if check {
                    &allowance_m[range.clone()]
                } else {
                    &[][..]
                },
                x,
                r: &r[range.clone()],
            };
            drift_chunk::<DEFERRED, DIAGONAL>(chunk, &step)
        })
        .reduce(
            || (0.0, true, false),
            |a, b| (a.0.max(b.0), a.1 && b.1, a.2 || b.2),
        );
    Drift {
        max_displacement_m: if with_ref {
            max_displacement2.sqrt()
        } else {
            f64::INFINITY
        },
        finite,
        beyond_allowance: beyond || !check,
        positions_written: with_ref,
    }
}

/// One chunk's slices for [`drift_chunk`] (all of the chunk's length; `f`, `t` empty with a
/// deferred kick, the sums and masses empty without one, `s_ref` empty without a reference).
struct DriftChunk<'a> {
    s: &'a mut [Vector],
    v: &'a mut [Vector],
    w: &'a mut [Vector],
    u: &'a mut [Vector],
    inv_m: &'a [f64],
    inv_i: &'a [f64],
    f: &'a [Vector],
    t: &'a [Vector],
    /// The contact sums (left zero once read) and the masses of the deferred kick.
    sums: (&'a mut [ParticleSum], &'a [f64]),
    s_ref: &'a [Vector],
    /// The reach ladder's allowances (empty: none to check).
    allowance_m: &'a [f64],
    /// The force pass's records `[H' s, r]`, written with a reference, and the radii.
    x: &'a mut [PositionRadius],
    r: &'a [f64],
}

/// What every chunk of a drift pass shares.
struct DriftStep<'a> {
    h_inv: &'a Matrix,
    h_next: &'a Matrix,
    dt_s: f64,
    half: f64,
    damping: &'a Damping,
    kn_n_per_m: f64,
    /// H' has zeros off its diagonal (for [`position`]).
    next_diagonal: bool,
}

/// The drift pass over one chunk, compiled for AVX2 where the processor has it (the same
/// expressions, and so the same bits: AVX2 brings no fused multiply-add, and Rust fuses none;
/// its three-operand instructions save the register copies of the baseline build).
/// Returns the chunk's largest squared displacement, whether every new s is finite and
/// whether a displacement exceeds its allowance.
fn drift_chunk<const DEFERRED: bool, const DIAGONAL: bool>(
    c: DriftChunk<'_>,
    step: &DriftStep<'_>,
) -> (f64, bool, bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above), the only requirement of a
            // `target_feature` function.
            return unsafe { drift_chunk_avx2::<DEFERRED, DIAGONAL>(c, step) };
        }
    }
    drift_chunk_any::<DEFERRED, DIAGONAL>(c, step)
}

/// [`drift_chunk`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn drift_chunk_avx2<const DEFERRED: bool, const DIAGONAL: bool>(
    c: DriftChunk<'_>,
    step: &DriftStep<'_>,
) -> (f64, bool, bool) {
    drift_chunk_any::<DEFERRED, DIAGONAL>(c, step)
}

/// [`drift_chunk`] for the baseline instruction set.
#[inline(always)]
fn drift_chunk_any<const DEFERRED: bool, const DIAGONAL: bool>(
    c: DriftChunk<'_>,
    step: &DriftStep<'_>,
) -> (f64, bool, bool) {
    let DriftChunk {
        s,
        v,
        w,
        u,
        inv_m,
        inv_i,
        f,
        t,
        sums: (sums, m),
        s_ref,
        allowance_m,
        x,
        r,
    } = c;
    let DriftStep {
        h_inv,
        h_next,
        dt_s,
        half,
        damping,
        kn_n_per_m,
        next_diagonal,
    } = *step;
    let len = s.len();
    let (v, w, u, inv_m, inv_i, x, r) = (
        &mut v[..len],
        &mut w[..len],
        &mut u[..len],
        &inv_m[..len],
        &inv_i[..len],
        &mut x[..len],
        &r[..len],
    );
    let with_ref = s_ref.len() == len;
    if DEFERRED && DIAGONAL && next_diagonal && with_ref && damping.background_drag == 0.0 {
        // The common case (every stage but simple shear, no drag), with each vector in one
        // four-lane register.
        return drift_lanes(
            (s, v, w, u),
            (inv_m, inv_i, sums, s_ref, allowance_m, r),
            x,
            (h_inv, h_next),
            dt_s,
            half,
            damping.local_alpha,
        );
    }
    let mut max_d2 = 0.0f64;
    let mut not_finite = NotFinite::default();
    let check = allowance_m.len() == len;
    let mut beyond = false;
    for k in 0..len {
        // (in registers through both kicks and the drift)
        let (mut vk, mut wk) = (v[k], w[k]);
        let (fk, tk) = if DEFERRED {
            // The last step's second half kick, as `assemble_and_kick` does it. (A
            // force or velocity that is not finite makes s so below, in this pass: the
            // finite check of s covers them.)
            let fk_tk = half_kick_from_sums(
                &sums[k],
                (&mut vk, &mut wk),
                (&m[k], inv_m[k], inv_i[k]),
                damping,
                kn_n_per_m,
                half,
            );
            sums[k] = ParticleSum::default();
            fk_tk
        } else {
            (f[k], t[k])
        };
        vk += fk * (inv_m[k] * half);
        wk += tk * (inv_i[k] * half);
        (v[k], w[k]) = (vk, wk);
        s[k] += mat_vec::<DIAGONAL>(h_inv, vk * dt_s);
        u[k] += vk * dt_s;
        // Squared: the square root of the maximum is the maximum of the roots, exactly.
        if with_ref {
            // x = H' s, as the force pass forms it, into its record.
            let xk = position(h_next, DIAGONAL || next_diagonal, s[k]);
            x[k] = [xk.x, xk.y, xk.z, r[k]];
            let d2 = position(h_next, DIAGONAL || next_diagonal, s[k] - s_ref[k]).norm_squared();
            // A compare, not `f64::max`, whose NaN rule is a chain of four dependent
            // instructions per particle; a NaN here comes from a non-finite s, which
            // `not_finite` reports.
            if d2 > max_d2 {
                max_d2 = d2;
            }
            if check {
                beyond |= d2 > allowance_m[k] * allowance_m[k];
            }
        }
        not_finite.add(&s[k]);
    }
    (max_d2, not_finite.none(), beyond)
}

/// The drift's helpers on [`F4`]: a 3-vector in four lanes (the fourth 0, never read), so
/// that each of its operations is one vector instruction; every lane's arithmetic is the
/// scalar one, so the numbers are the same bit for bit.
impl F4 {
    #[inline(always)]
    fn of3(v: &Vector) -> F4 {
        F4([v.x, v.y, v.z, 0.0])
    }

    /// `x` in the three lanes of a 3-vector.
    #[inline(always)]
    fn splat3(x: f64) -> F4 {
        F4([x, x, x, 0.0])
    }

    /// The diagonal of `h` (for `mat_vec::<true>`).
    #[inline(always)]
    fn diagonal3(h: &Matrix) -> F4 {
        F4([h[(0, 0)], h[(1, 1)], h[(2, 2)], 0.0])
    }

    #[inline(always)]
    fn vector3(self) -> Vector {
        Vector::new(self.0[0], self.0[1], self.0[2])
    }

    /// `|self|²` of the 3-vector as nalgebra's `norm_squared` forms it: `(x² + y²) + z²`.
    #[inline(always)]
    fn norm3_squared(self) -> f64 {
        let [x, y, z, _] = self.0;
        (x * x + y * y) + z * z
    }

    /// Cundall's local damping of this force against the velocity `v`, as
    /// [`damping::local`] does it for a non-zero α.
    #[inline(always)]
    fn damped(self, v: F4, alpha: f64) -> F4 {
        self.zip(v, |f, v| f - alpha * f.abs() * damping::sign(v))
    }
}

/// The state a lane drift updates: `s`, `v'`, `ω`, `u_na`.
type LaneState<'a> = (
    &'a mut [Vector],
    &'a mut [Vector],
    &'a mut [Vector],
    &'a mut [Vector],
);

/// What it reads: `1/m`, `1/I`, the contact sums, the build's coordinates s_b, the ladder's
/// allowances (empty: none) and the radii.
type LaneInputs<'a> = (
    &'a [f64],
    &'a [f64],
    &'a mut [ParticleSum],
    &'a [Vector],
    &'a [f64],
    &'a [f64],
);

/// [`drift_chunk_any`] for a deferred kick, a rectangular cell before and after the step, a
/// reference and no drag: the same expressions in the same order (`half_kick_from_sums`,
/// both kicks, `mat_vec::<true>`, `position`, the displacement and the finite check), with
/// each 3-vector in one [`F4`].
#[inline(always)]
fn drift_lanes(
    state: LaneState<'_>,
    inputs: LaneInputs<'_>,
    x: &mut [PositionRadius],
    h: (&Matrix, &Matrix),
    dt_s: f64,
    half: f64,
    alpha: f64,
) -> (f64, bool, bool) {
    // The loop for each case of the two choices that hold for the whole pass (local damping or
    // none, the ladder's allowances or none), so that it tests neither per particle.
    let (allowance_m, s) = (inputs.4, &state.0);
    let check = allowance_m.len() == s.len();
    match (alpha != 0.0, check) {
        (false, false) => drift_lanes_for::<false, false>(state, inputs, x, h, dt_s, half, alpha),
        (false, true) => drift_lanes_for::<false, true>(state, inputs, x, h, dt_s, half, alpha),
        (true, false) => drift_lanes_for::<true, false>(state, inputs, x, h, dt_s, half, alpha),
        (true, true) => drift_lanes_for::<true, true>(state, inputs, x, h, dt_s, half, alpha),
    }
}

/// [`drift_lanes`] with local damping (`DAMPED`, α ≠ 0) or without, and with the ladder's
/// allowances to check (`CHECK`) or without.
#[inline(always)]
fn drift_lanes_for<const DAMPED: bool, const CHECK: bool>(
    (s, v, w, u): LaneState<'_>,
    (inv_m, inv_i, sums, s_ref, allowance_m, r): LaneInputs<'_>,
    x: &mut [PositionRadius],
    (h_inv, h_next): (&Matrix, &Matrix),
    dt_s: f64,
    half: f64,
    alpha: f64,
) -> (f64, bool, bool) {
    let len = s.len();
    let (v, w, u, inv_m, inv_i, sums, s_ref, x, r) = (
        &mut v[..len],
        &mut w[..len],
        &mut u[..len],
        &inv_m[..len],
        &inv_i[..len],
        &mut sums[..len],
        &s_ref[..len],
        &mut x[..len],
        &r[..len],
    );
    let (h_inv, h_next) = (F4::diagonal3(h_inv), F4::diagonal3(h_next));
    let dt = F4::splat3(dt_s);
    let mut max_d2 = 0.0f64;
    let mut not_finite = NotFinite::default();
    let allowance_m = if CHECK { &allowance_m[..len] } else { &[][..] };
    let mut beyond = false;
    for k in 0..len {
        let sum = sums[k];
        // Read: zero for the next force pass.
        sums[k] = ParticleSum::default();
        let (mut vk, mut wk) = (F4::of3(&v[k]), F4::of3(&w[k]));
        let f = F4::of3(&sum.elastic()) + F4::of3(&sum.viscous());
        let tq = F4::of3(&sum.torque());
        // `damping::local` returns the force itself for α = 0 (not `f − 0·|f|·sign`, which
        // differs for f = −0).
        let (ft, tt) = if DAMPED {
            (f.damped(vk, alpha), tq.damped(wk, alpha))
        } else {
            (f, tq)
        };
        let (cm, ci) = (F4::splat3(inv_m[k] * half), F4::splat3(inv_i[k] * half));
        // The last step's second half kick, then this step's first.
        vk = vk + ft * cm;
        wk = wk + tt * ci;
        vk = vk + ft * cm;
        wk = wk + tt * ci;
        (v[k], w[k]) = (vk.vector3(), wk.vector3());
        let vdt = vk * dt;
        let sk = F4::of3(&s[k]) + h_inv * vdt;
        s[k] = sk.vector3();
        u[k] = (F4::of3(&u[k]) + vdt).vector3();
        let xk = h_next * sk;
        let [x0, x1, x2, _] = xk.0;
        x[k] = [x0, x1, x2, r[k]];
        let d2 = (h_next * (sk - F4::of3(&s_ref[k]))).norm3_squared();
        if d2 > max_d2 {
            max_d2 = d2;
        }
        if CHECK {
            beyond |= d2 > allowance_m[k] * allowance_m[k];
        }
        not_finite.add_square(d2);
    }
    (max_d2, not_finite.none(), beyond)
}

/// The second half kick of one particle from its contact sums (elastic and
/// dashpot resultants, torque): the total force and torque with Cundall's local damping against the
/// half-step velocity and spin `(v, w)` and the background drag, then `v' += F Δt/2m`,
/// `ω += T Δt/2I` (`half` = Δt/2). Returns `(F, T)`. `mass` is `(m, 1/m, 1/I)`; m is read only
/// for the drag (by reference, so that a pass does not stream the masses when there is none).
/// Both passes that do this kick ([`assemble_and_kick`], and the drift pass for a deferred
/// kick) call it, so that they give the same bits; [`drift_lanes`] writes the same
/// expressions in lanes (`tests/it/engine/invariance.rs` checks the three against each other).
#[inline(always)]
fn half_kick_from_sums(
    sums: &ParticleSum,
    (v, w): (&mut Vector, &mut Vector),
    mass: (&f64, f64, f64),
    damping: &Damping,
    kn_n_per_m: f64,
    half: f64,
) -> (Vector, Vector) {
    let (fe, fv, tq) = (sums.elastic(), sums.viscous(), sums.torque());
    let (m, inv_m, inv_i) = mass;
    let mut ft = damping::local(fe + fv, *v, damping.local_alpha);
    let mut tt = damping::local(tq, *w, damping.local_alpha);
    if damping.background_drag > 0.0 {
        let rate = damping.background_drag * (kn_n_per_m * inv_m).sqrt();
        ft -= *v * (rate * *m);
        tt -= *w * (rate / inv_i);
    }
    *v += ft * (inv_m * half);
    *w += tt * (inv_i * half);
    (ft, tt)
}

/// Takes each particle's contact force and torque (summed by the force pass in ascending
/// contact order, [`ContactStore::particle_sums`]), applies damping and drag, then does the
/// second half kick. Returns whether every new force and velocity is finite.
pub fn assemble_and_kick(
    p: &mut Particles,
    store: &ContactStore,
    damping: &Damping,
    kn_n_per_m: f64,
    dt_s: f64,
) -> bool {
    let half = 0.5 * dt_s;
    let Particles {
        v,
        w,
        f,
        t,
        f_contact,
        m,
        inv_m,
        inv_i,
        ..
    } = p;
    let n = v.len();
    let sums = &store.particle_sums;
    let sums = &sums[..n];
    let (m, inv_m, inv_i) = (&m[..n], &inv_m[..n], &inv_i[..n]);
    v.par_chunks_mut(CHUNK)
        .zip(w.par_chunks_mut(CHUNK))
        .zip(f.par_chunks_mut(CHUNK))
        .zip(t.par_chunks_mut(CHUNK))
        .zip(f_contact.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(MIN_CHUNKS_PER_TASK)
        .map(|(b, ((((v, w), f), t), fc))| {
            let first = b * CHUNK;
            let len = v.len();
            let (w, f, t, fc) = (&mut w[..len], &mut f[..len], &mut t[..len], &mut fc[..len]);
            let range = first..first + len;
            let sums = &sums[range.clone()];
            let (m, inv_m, inv_i) = (&m[range.clone()], &inv_m[range.clone()], &inv_i[range]);
            let mut not_finite = NotFinite::default();
            for k in 0..len {
                fc[k] = sums[k].elastic();
                let (mut vk, mut wk) = (v[k], w[k]);
                let (ft, tt) = half_kick_from_sums(
                    &sums[k],
                    (&mut vk, &mut wk),
                    (&m[k], inv_m[k], inv_i[k]),
                    damping,
                    kn_n_per_m,
                    half,
                );
                (v[k], w[k], f[k], t[k]) = (vk, wk, ft, tt);
                not_finite.add(&vk);
                not_finite.add(&ft);
            }
            not_finite.none()
        })
        .reduce(|| true, |a, b| a && b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// For a diagonal H the three products are the full product's numbers bit for bit, for
    /// any nonzero finite components (a zero component may differ only in its sign).
    #[test]
    fn diagonal_product_is_the_full_product() {
        let h = Matrix::new(3.1e-3, 0.0, 0.0, 0.0, 2.9e-3, 0.0, 0.0, 0.0, 5.3e-3);
        let h_inv = h.try_inverse().unwrap();
        assert!(is_diagonal(&h) && is_diagonal(&h_inv));
        assert!(!is_diagonal(&Matrix::new(
            1.0, 0.0, 1e-300, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        )));
        let mut x = 0.123_456_789_f64;
        for _ in 0..1000 {
            // A deterministic spread of signs and magnitudes (1e-12 to 1e3).
            x = (x * 7919.0).fract();
            let v = Vector::new(
                (x - 0.5) * 10f64.powi((x * 15.0) as i32 - 12),
                (0.5 - x * x) * 1e-7,
                -(x + 1e-3) * 1e2,
            );
            for m in [&h, &h_inv] {
                let (d, f) = (mat_vec::<true>(m, v), mat_vec::<false>(m, v));
                for a in 0..3 {
                    assert_eq!(d[a].to_bits(), f[a].to_bits(), "{v:?} axis {a}");
                }
            }
        }
    }

    /// The lane drift reports a particle whose new s is not finite (a NaN or an infinite force
    /// in its sums, an infinite velocity), and only then: it reads that from `|H'(s − s_b)|²`.
    #[test]
    fn lane_drift_flags_a_particle_that_is_not_finite() {
        let n = 5;
        let h = Matrix::new(2e-3, 0.0, 0.0, 0.0, 3e-3, 0.0, 0.0, 0.0, 2.5e-3);
        let h_inv = h.try_inverse().unwrap();
        let drift = |sums: &[ParticleSum], v0: Vector| {
            let mut sums = sums.to_vec();
            let mut s: Vec<Vector> = (0..n)
                .map(|k| Vector::new(0.1, 0.2, 0.3) * (k as f64 + 1.0) / 8.0)
                .collect();
            let s_ref = s.clone();
            let mut v = vec![v0; n];
            let (mut w, mut u) = (vec![Vector::zeros(); n], vec![Vector::zeros(); n]);
            let mut x = vec![[0.0; 4]; n];
            let (ones, r) = (vec![1.0; n], vec![1e-4; n]);
            let (_, finite, _) = drift_lanes(
                (&mut s, &mut v, &mut w, &mut u),
                (&ones, &ones, &mut sums, &s_ref, &[], &r),
                &mut x,
                (&h_inv, &h),
                1e-6,
                5e-7,
                0.0,
            );
            finite
        };
        let calm = vec![ParticleSum([1e-3; 9]); n];
        assert!(drift(&calm, Vector::new(1e-3, -2e-3, 0.5e-3)));
        // A huge but finite force moves s far (about 1e88), but finitely; one that moves it so
        // far that the square of the displacement overflows (about 1e190) is a runaway too.
        let mut strong = calm.clone();
        strong[2].0[1] = 1e100;
        assert!(drift(&strong, Vector::zeros()));
        strong[2].0[1] = 1e200;
        assert!(!drift(&strong, Vector::zeros()));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for component in 0..6 {
                let mut sums = calm.clone();
                sums[3].0[component] = bad;
                assert!(
                    !drift(&sums, Vector::zeros()),
                    "{bad} in component {component}"
                );
            }
            let v0 = Vector::new(0.0, bad, 0.0);
            assert!(!drift(&calm, v0), "velocity {bad}");
        }
    }

    #[test]
    fn not_finite_flags_infinities_and_nans_only() {
        let mut ok = NotFinite::default();
        for x in [
            0.0,
            -0.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -1.5e300,
        ] {
            ok.add(&Vector::new(x, -x, 1.0));
        }
        assert!(ok.none());
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for axis in 0..3 {
                let mut t = ok;
                let mut x = Vector::new(1.0, 2.0, 3.0);
                x[axis] = bad;
                t.add(&x);
                // Finite numbers after it do not hide it.
                t.add(&Vector::new(1.0, -1.0, f64::MAX));
                assert!(!t.none(), "{bad} on axis {axis} not flagged");
            }
        }
    }
}
