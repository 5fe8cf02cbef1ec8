//! Checkpoints: the full state as bytes, restored bit for bit.
//!
//! Format: the magic `JAMCKPT\0`, a little-endian `u32` version (4), then one `State` in
//! bincode with fixed-width little-endian integers (the encoding of the progress
//! checkpoints): material, parameters, time step, step, time, control and its start time, the
//! servo's pending deformation and integrals, the cell (H, H at the run start, L), every
//! particle array, the neighbour reference state, every contact with its history and flags
//! (touching, sliding), the contact sums of the last step, and each particle's id in the
//! packing the engine was built from (its spatial order). Floats keep their IEEE-754 bits, so a
//! resumed run is bit-identical to an uninterrupted one. The block index is rebuilt from the
//! sorted contacts, which is deterministic. The engine uses no random numbers, so there is no
//! RNG state to keep. A restore checks every length against the particle count and every
//! index and image, so damaged bytes are an error, never a panic.
//!
//! Owns: the byte format. May not touch: anything beyond reading and rebuilding the state.

use std::borrow::Cow;

use bincode::Options;
use serde::{Deserialize, Serialize};

use super::cell::Cell;
use super::contact::store::{Contact, ContactStore, ContactSums, MAX_PARTICLES};
use super::control::CellControl;
use super::error::EngineError;
use super::material::Material;
use super::neighbors::Neighbors;
use super::params::EngineParams;
use super::particles::Particles;
use super::servo::Deformation;
use super::Engine;
use crate::math::{Image, Matrix, PairImage, Vector};

const MAGIC: &[u8; 8] = b"JAMCKPT\0";
const VERSION: u32 = 4;
/// The magic and the version.
const HEAD_BYTES: usize = MAGIC.len() + 4;

/// Everything a checkpoint holds, in the order it is written; borrowed from the engine when
/// saving, owned when restoring.
#[derive(Serialize, Deserialize)]
struct State<'a> {
    material: Material,
    params: EngineParams,
    dt_s: f64,
    step: u64,
    time_s: f64,
    control: CellControl,
    control_start_s: f64,
    deformation: Deformation,
    servo_integral_pa_steps: [f64; 3],
    h: Matrix,
    h_run_start: Matrix,
    l: Matrix,
    particles: Cow<'a, Particles>,
    neighbors: SavedNeighbors<'a>,
    contacts: Vec<SavedContact>,
    sums: ContactSums,
    solid_volume_m3: f64,
    ids: Cow<'a, [u32]>,
}

/// The neighbour list's reference state (the list itself is rebuilt).
#[derive(Serialize, Deserialize)]
struct SavedNeighbors<'a> {
    skin_m: f64,
    d_max_m: f64,
    s_ref: Cow<'a, [Vector]>,
    h_ref: Matrix,
    builds: u64,
}

/// A contact with its image as `i32`, the type of the other images (the store's `i16` is an
/// in-memory economy).
#[derive(Serialize, Deserialize)]
struct SavedContact {
    i: u32,
    j: u32,
    image: Image,
    ft: Vector,
    touching: bool,
    sliding: bool,
}

/// bincode with fixed-width little-endian integers, reading at most `limit_bytes`.
fn encoding(limit_bytes: u64) -> impl Options {
    bincode::options()
        .with_fixint_encoding()
        .with_little_endian()
        .with_limit(limit_bytes)
        .allow_trailing_bytes()
}

fn corrupt(what: String) -> EngineError {
    EngineError::Checkpoint(what)
}

impl Engine {
    /// The full state as bytes (see the module docs for the format).
    pub fn checkpoint(&self) -> Vec<u8> {
        self.assert_settled("checkpoint");
        let nb = &self.neighbors;
        let state = State {
            material: self.material,
            params: self.params,
            dt_s: self.dt_s,
            step: self.step,
            time_s: self.time_s,
            control: self.control,
            control_start_s: self.control_start_s,
            deformation: self.deformation,
            servo_integral_pa_steps: self.servo_integral_pa_steps,
            h: self.cell.h,
            h_run_start: self.cell.h_run_start,
            l: self.cell.l,
            particles: Cow::Borrowed(&self.particles),
            neighbors: SavedNeighbors {
                skin_m: nb.skin_m,
                d_max_m: nb.d_max_m,
                s_ref: Cow::Borrowed(&nb.s_ref),
                h_ref: nb.h_ref,
                builds: nb.builds,
            },
            contacts: self.store.contacts.iter().map(saved_contact).collect(),
            sums: self.contact_sums(),
            solid_volume_m3: self.solid_volume_m3,
            ids: Cow::Borrowed(&self.ids),
        };
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        encoding(u64::MAX)
            .serialize_into(&mut bytes, &state)
            .expect("plain numbers and sized arrays always encode");
        bytes
    }

    /// Restores an engine from [`Engine::checkpoint`] bytes.
    pub fn restore(bytes: &[u8]) -> Result<Engine, EngineError> {
        let state = decode(bytes)?;
        state.material.validate()?;
        state.params.validate()?;
        state.control.validate()?;
        let n = state.particles.s.len();
        check_lengths(&state, n)?;
        let mut cell = Cell::new(state.h)?;
        cell.h_run_start = state.h_run_start;
        cell.l = state.l;
        let nb = state.neighbors;
        let mut neighbors = Neighbors::new(nb.skin_m, nb.d_max_m);
        neighbors.s_ref = nb.s_ref.into_owned();
        neighbors.h_ref = nb.h_ref;
        neighbors.builds = nb.builds;
        let mut store = ContactStore::default();
        store.contacts = state
            .contacts
            .iter()
            .map(|c| contact(c, n))
            .collect::<Result<_, _>>()?;
        store.build_index(n);
        check_ids(&state.ids, n)?;
        Ok(Engine {
            cell,
            particles: state.particles.into_owned(),
            store,
            neighbors,
            material: state.material,
            params: state.params,
            control: state.control,
            control_start_s: state.control_start_s,
            servo_integral_pa_steps: state.servo_integral_pa_steps,
            deformation: state.deformation,
            dt_s: state.dt_s,
            step: state.step,
            time_s: state.time_s,
            sums: state.sums,
            solid_volume_m3: state.solid_volume_m3,
            dashpot_rate_per_s: None,
            ids: state.ids.into_owned(),
            conventions: super::Conventions::Jam,
            kick_pending: false,
            reach_ladder: true,
            elastic_sums_every_step: true,
            elastic_sums_left: None,
            overlap_limit: super::stability::OverlapLimit::default(),
            energy_window: super::stability::EnergyWindow::default(),
        })
    }
}

/// The state in `bytes` once the magic, the version and the length are right.
fn decode(bytes: &[u8]) -> Result<State<'static>, EngineError> {
    if bytes.len() < HEAD_BYTES {
        return Err(corrupt(format!(
            "truncated at byte 0 of {} (shorter than the {HEAD_BYTES}-byte header)",
            bytes.len()
        )));
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err(corrupt("not a jam checkpoint (bad magic)".into()));
    }
    let version = u32::from_le_bytes(bytes[MAGIC.len()..HEAD_BYTES].try_into().unwrap_or([0; 4]));
    if version != VERSION {
        return Err(corrupt(format!(
            "checkpoint version {version}, this build reads {VERSION}"
        )));
    }
    let mut rest = &bytes[HEAD_BYTES..];
    let state: State = encoding(rest.len() as u64)
        .deserialize_from(&mut rest)
        .map_err(|e| decode_error(*e, bytes.len()))?;
    if !rest.is_empty() {
        return Err(corrupt(format!("{} trailing bytes", rest.len())));
    }
    Ok(state)
}

/// A bincode error in words: a read past the end (or past the limit) is a truncation.
fn decode_error(e: bincode::ErrorKind, n_bytes: usize) -> EngineError {
    use bincode::ErrorKind as K;
    match e {
        K::SizeLimit => corrupt(format!(
            "truncated: the state runs past its {n_bytes} bytes"
        )),
        K::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => corrupt(format!(
            "truncated: the state runs past its {n_bytes} bytes"
        )),
        K::InvalidTagEncoding(t) => corrupt(format!("unknown variant tag {t}")),
        e => corrupt(format!("cannot decode the state ({e})")),
    }
}

/// Every per-particle array has `n` entries, and `n` is one the engine can hold.
fn check_lengths(state: &State<'_>, n: usize) -> Result<(), EngineError> {
    if n > MAX_PARTICLES {
        return Err(corrupt(format!(
            "{n} particles, beyond the engine's {MAX_PARTICLES}"
        )));
    }
    let p = &state.particles;
    let lengths = [
        ("wraps", p.wraps.len()),
        ("v", p.v.len()),
        ("w", p.w.len()),
        ("f", p.f.len()),
        ("t", p.t.len()),
        ("f_contact", p.f_contact.len()),
        ("u_nonaffine", p.u_nonaffine.len()),
        ("r", p.r.len()),
        ("m", p.m.len()),
        ("inv_m", p.inv_m.len()),
        ("inv_i", p.inv_i.len()),
        ("s_ref", state.neighbors.s_ref.len()),
        ("ids", state.ids.len()),
    ];
    match lengths.iter().find(|(_, len)| *len != n) {
        Some((name, len)) => Err(corrupt(format!(
            "array {name} of {len} entries where {n} were expected"
        ))),
        None => Ok(()),
    }
}

/// Each id in `0..n` exactly once.
fn check_ids(ids: &[u32], n: usize) -> Result<(), EngineError> {
    let mut seen = vec![false; n];
    for &id in ids {
        let k = id as usize;
        if k >= n || std::mem::replace(&mut seen[k], true) {
            return Err(corrupt(format!(
                "particle id {id} repeated or out of range for {n} particles"
            )));
        }
    }
    Ok(())
}

fn saved_contact(c: &Contact) -> SavedContact {
    SavedContact {
        i: c.i,
        j: c.j,
        image: c.image.map(i32::from),
        ft: c.ft,
        touching: c.touching,
        sliding: c.sliding,
    }
}

/// A saved contact back in the store's type, its pair ordered and within `n` particles.
fn contact(c: &SavedContact, n: usize) -> Result<Contact, EngineError> {
    if c.i >= c.j || c.j as usize >= n {
        return Err(corrupt(format!(
            "contact ({}, {}) out of range for {n} particles",
            c.i, c.j
        )));
    }
    Ok(Contact {
        i: c.i,
        j: c.j,
        image: pair_image(c.image)?,
        ft: c.ft,
        touching: c.touching,
        sliding: c.sliding,
    })
}

/// A saved pair image (written as i32, the format of the other images) back in the store's
/// type; a component beyond ±1 is not one the neighbour list makes.
fn pair_image(image: Image) -> Result<PairImage, EngineError> {
    // (a range test: `x.abs()` overflows for i32::MIN)
    if image.iter().any(|x| !(-1..=1).contains(x)) {
        return Err(corrupt(format!(
            "pair image {image:?} beyond one cell vector"
        )));
    }
    Ok(image.map(|x| x as i16))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_images_beyond_one_cell_vector_are_refused() {
        assert_eq!(pair_image([-1, 0, 1]).unwrap(), [-1, 0, 1]);
        for bad in [
            [2, 0, 0],
            [0, -2, 0],
            [0, 0, i32::MIN],
            [i32::MAX, 0, 0],
            [65_536, 0, 0],
        ] {
            assert!(pair_image(bad).is_err(), "{bad:?}");
        }
    }
}
