//! Checkpoints: the full state as a compact little-endian byte stream, restored bit for bit.
//!
//! Format: the magic `JAMCKPT\0`, a `u32` version (3), then in order: material, parameters,
//! time step, step, time, control and its start time, the servo's pending deformation and integrals, the
//! cell (H, H at the run start, L), every particle array, the neighbour reference state, every
//! contact with its history and flags (touching, sliding), the contact sums of the last step,
//! and each particle's id in the packing the engine was built from (its spatial order). All
//! floats are stored as their IEEE-754 bits, so a resumed run is bit-identical to an
//! uninterrupted one. The block index is rebuilt from the sorted contacts, which is
//! deterministic. The engine uses no random numbers, so there is no RNG state to keep.
//!
//! Owns: the byte format. May not touch: anything beyond reading and rebuilding the state.

use super::cell::Cell;
use super::contact::store::{Contact, ContactStore, ContactSums, MAX_PARTICLES};
use super::control::{AxisControl, CellControl};
use super::damping::Damping;
use super::error::EngineError;
use super::material::Material;
use super::neighbors::Neighbors;
use super::params::{EngineParams, TimeStep};
use super::particles::Particles;
use super::servo::Deformation;
use super::Engine;
use crate::math::{Image, Matrix, PairImage, Vector};

const MAGIC: &[u8; 8] = b"JAMCKPT\0";
const VERSION: u32 = 3;

struct Writer(Vec<u8>);

impl Writer {
    fn f(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn i(&mut self, x: i32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn b(&mut self, x: bool) {
        self.0.push(x as u8);
    }
    fn v(&mut self, x: &Vector) {
        x.iter().for_each(|c| self.f(*c));
    }
    fn m(&mut self, x: &Matrix) {
        x.iter().for_each(|c| self.f(*c));
    }
    fn img(&mut self, x: &Image) {
        x.iter().for_each(|c| self.i(*c));
    }
    fn vs(&mut self, x: &[Vector]) {
        self.u(x.len() as u64);
        x.iter().for_each(|c| self.v(c));
    }
    fn fs(&mut self, x: &[f64]) {
        self.u(x.len() as u64);
        x.iter().for_each(|c| self.f(*c));
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], EngineError> {
        if self.at + n > self.bytes.len() {
            return Err(EngineError::Checkpoint(format!(
                "truncated at byte {} of {}",
                self.at,
                self.bytes.len()
            )));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn f(&mut self) -> Result<f64, EngineError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn u(&mut self) -> Result<u64, EngineError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn i(&mut self) -> Result<i32, EngineError> {
        Ok(i32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or([0; 4]),
        ))
    }
    fn b(&mut self) -> Result<bool, EngineError> {
        Ok(self.take(1)?[0] != 0)
    }
    fn v(&mut self) -> Result<Vector, EngineError> {
        Ok(Vector::new(self.f()?, self.f()?, self.f()?))
    }
    fn m(&mut self) -> Result<Matrix, EngineError> {
        let mut m = Matrix::zeros();
        for c in m.iter_mut() {
            *c = self.f()?;
        }
        Ok(m)
    }
    fn img(&mut self) -> Result<Image, EngineError> {
        Ok([self.i()?, self.i()?, self.i()?])
    }
    fn len(&mut self, n_expected: Option<usize>) -> Result<usize, EngineError> {
        let n = self.u()? as usize;
        if let Some(e) = n_expected {
            if n != e {
                return Err(EngineError::Checkpoint(format!(
                    "array of {n} entries where {e} were expected"
                )));
            }
        }
        if n > self.bytes.len() {
            return Err(EngineError::Checkpoint(format!("implausible length {n}")));
        }
        Ok(n)
    }
    fn vs(&mut self, n: Option<usize>) -> Result<Vec<Vector>, EngineError> {
        let n = self.len(n)?;
        (0..n).map(|_| self.v()).collect()
    }
    fn fs(&mut self, n: Option<usize>) -> Result<Vec<f64>, EngineError> {
        let n = self.len(n)?;
        (0..n).map(|_| self.f()).collect()
    }
}

fn write_axis(w: &mut Writer, a: &AxisControl) {
    let (tag, x) = match *a {
        AxisControl::StrainRate { rate_per_s } => (0, [rate_per_s, 0.0, 0.0]),
        AxisControl::BoundaryVelocity { velocity_m_per_s } => (1, [velocity_m_per_s, 0.0, 0.0]),
        AxisControl::Stress {
            target_pa,
            max_rate_per_s,
        } => (2, [target_pa, max_rate_per_s, 0.0]),
        AxisControl::ConstantVolume => (3, [0.0; 3]),
        AxisControl::CyclicDeviatoric {
            amplitude_pa,
            angular_frequency_rad_per_s,
            max_rate_per_s,
        } => (
            4,
            [amplitude_pa, angular_frequency_rad_per_s, max_rate_per_s],
        ),
    };
    w.u(tag);
    x.iter().for_each(|c| w.f(*c));
}

fn read_axis(r: &mut Reader<'_>) -> Result<AxisControl, EngineError> {
    let tag = r.u()?;
    let x = [r.f()?, r.f()?, r.f()?];
    Ok(match tag {
        0 => AxisControl::StrainRate { rate_per_s: x[0] },
        1 => AxisControl::BoundaryVelocity {
            velocity_m_per_s: x[0],
        },
        2 => AxisControl::Stress {
            target_pa: x[0],
            max_rate_per_s: x[1],
        },
        3 => AxisControl::ConstantVolume,
        4 => AxisControl::CyclicDeviatoric {
            amplitude_pa: x[0],
            angular_frequency_rad_per_s: x[1],
            max_rate_per_s: x[2],
        },
        t => {
            return Err(EngineError::Checkpoint(format!(
                "unknown axis control tag {t}"
            )))
        }
    })
}

impl Engine {
    /// The full state as bytes (see the module docs for the format).
    pub fn checkpoint(&self) -> Vec<u8> {
        self.assert_settled("checkpoint");
        let mut w = Writer(Vec::new());
        w.0.extend_from_slice(MAGIC);
        w.0.extend_from_slice(&VERSION.to_le_bytes());
        let m = &self.material;
        [m.kn_n_per_m, m.ks_n_per_m, m.friction]
            .iter()
            .for_each(|x| w.f(*x));
        let pr = &self.params;
        match pr.time_step {
            TimeStep::Auto(f) => {
                w.u(0);
                w.f(f)
            }
            TimeStep::Fixed(f) => {
                w.u(1);
                w.f(f)
            }
        }
        let d = &pr.damping;
        [
            pr.density_scale,
            d.local_alpha,
            d.contact_viscous_ratio,
            d.background_drag,
            pr.skin_fraction,
            pr.servo_gain,
        ]
        .iter()
        .for_each(|x| w.f(*x));
        w.f(self.dt_s);
        w.u(self.step);
        w.f(self.time_s);
        self.control.axes.iter().for_each(|a| write_axis(&mut w, a));
        w.f(self.control.shear_rate_xz_per_s);
        w.f(self.control_start_s);
        self.deformation.factors.iter().for_each(|x| w.f(*x));
        w.f(self.deformation.l_xz_per_s);
        w.b(self.deformation.q_target_pa.is_some());
        w.f(self.deformation.q_target_pa.unwrap_or(0.0));
        self.servo_integral_pa_steps.iter().for_each(|x| w.f(*x));
        w.m(&self.cell.h);
        w.m(&self.cell.h_run_start);
        w.m(&self.cell.l);
        let p = &self.particles;
        w.vs(&p.s);
        w.u(p.wraps.len() as u64);
        p.wraps.iter().for_each(|x| w.img(x));
        for a in [&p.v, &p.w, &p.f, &p.t, &p.f_contact, &p.u_nonaffine] {
            w.vs(a);
        }
        for a in [&p.r, &p.m, &p.inv_m, &p.inv_i] {
            w.fs(a);
        }
        let nb = &self.neighbors;
        w.f(nb.skin_m);
        w.f(nb.d_max_m);
        w.vs(&nb.s_ref);
        w.m(&nb.h_ref);
        w.u(nb.builds);
        w.u(self.store.contacts.len() as u64);
        for c in &self.store.contacts {
            w.u(c.i as u64);
            w.u(c.j as u64);
            w.img(&c.image.map(i32::from));
            w.v(&c.ft);
            w.b(c.touching);
            w.b(c.sliding);
        }
        let s = &self.contact_sums();
        w.m(&s.fl);
        w.f(s.e_pot_j);
        w.u(s.n_touching as u64);
        w.f(s.kn_l2);
        w.f(s.max_overlap_ratio);
        w.f(self.solid_volume_m3);
        self.ids.iter().for_each(|&id| w.u(id as u64));
        w.0
    }

    /// Restores an engine from [`Engine::checkpoint`] bytes.
    pub fn restore(bytes: &[u8]) -> Result<Engine, EngineError> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err(EngineError::Checkpoint(
                "not a jam checkpoint (bad magic)".into(),
            ));
        }
        let version = u32::from_le_bytes(r.take(4)?.try_into().unwrap_or([0; 4]));
        if version != VERSION {
            return Err(EngineError::Checkpoint(format!(
                "checkpoint version {version}, this build reads {VERSION}"
            )));
        }
        let material = Material {
            kn_n_per_m: r.f()?,
            ks_n_per_m: r.f()?,
            friction: r.f()?,
        };
        let time_step = match (r.u()?, r.f()?) {
            (0, f) => TimeStep::Auto(f),
            (1, f) => TimeStep::Fixed(f),
            (t, _) => {
                return Err(EngineError::Checkpoint(format!(
                    "unknown time step tag {t}"
                )))
            }
        };
        let density_scale = r.f()?;
        let damping = Damping {
            local_alpha: r.f()?,
            contact_viscous_ratio: r.f()?,
            background_drag: r.f()?,
        };
        let params = EngineParams {
            time_step,
            density_scale,
            damping,
            skin_fraction: r.f()?,
            servo_gain: r.f()?,
        };
        material.validate()?;
        params.validate()?;
        let dt_s = r.f()?;
        let step = r.u()?;
        let time_s = r.f()?;
        let axes = [read_axis(&mut r)?, read_axis(&mut r)?, read_axis(&mut r)?];
        let control = CellControl {
            axes,
            shear_rate_xz_per_s: r.f()?,
        };
        control.validate()?;
        let control_start_s = r.f()?;
        let factors = [r.f()?, r.f()?, r.f()?];
        let l_xz_per_s = r.f()?;
        let has_q = r.b()?;
        let q = r.f()?;
        let servo_integral_pa_steps = [r.f()?, r.f()?, r.f()?];
        let deformation = Deformation {
            factors,
            l_xz_per_s,
            q_target_pa: has_q.then_some(q),
        };
        let mut cell = Cell::new(r.m()?)?;
        cell.h_run_start = r.m()?;
        cell.l = r.m()?;
        let s = r.vs(None)?;
        let n = s.len();
        if n > MAX_PARTICLES {
            return Err(EngineError::Checkpoint(format!(
                "{n} particles, beyond the engine's {MAX_PARTICLES}"
            )));
        }
        let nw = r.len(Some(n))?;
        let wraps = (0..nw).map(|_| r.img()).collect::<Result<Vec<_>, _>>()?;
        let mut p = Particles {
            s,
            wraps,
            v: r.vs(Some(n))?,
            w: r.vs(Some(n))?,
            f: r.vs(Some(n))?,
            t: r.vs(Some(n))?,
            f_contact: r.vs(Some(n))?,
            u_nonaffine: r.vs(Some(n))?,
            ..Particles::default()
        };
        p.r = r.fs(Some(n))?;
        p.m = r.fs(Some(n))?;
        p.inv_m = r.fs(Some(n))?;
        p.inv_i = r.fs(Some(n))?;
        let mut neighbors = Neighbors::new(r.f()?, r.f()?);
        neighbors.s_ref = r.vs(Some(n))?;
        neighbors.h_ref = r.m()?;
        neighbors.builds = r.u()?;
        let nc = r.len(None)?;
        let mut store = ContactStore::default();
        for _ in 0..nc {
            let c = Contact {
                i: r.u()? as u32,
                j: r.u()? as u32,
                image: pair_image(r.img()?)?,
                ft: r.v()?,
                touching: r.b()?,
                sliding: r.b()?,
            };
            if c.i >= c.j || c.j as usize >= n {
                return Err(EngineError::Checkpoint(format!(
                    "contact ({}, {}) out of range for {n} particles",
                    c.i, c.j
                )));
            }
            store.contacts.push(c);
        }
        store.build_index(n);
        let sums = ContactSums {
            fl: r.m()?,
            e_pot_j: r.f()?,
            n_touching: r.u()? as usize,
            kn_l2: r.f()?,
            max_overlap_ratio: r.f()?,
        };
        let solid_volume_m3 = r.f()?;
        let mut ids = Vec::with_capacity(n);
        let mut seen = vec![false; n];
        for _ in 0..n {
            let id = r.u()? as usize;
            if id >= n || std::mem::replace(&mut seen[id], true) {
                return Err(EngineError::Checkpoint(format!(
                    "particle id {id} repeated or out of range for {n} particles"
                )));
            }
            ids.push(id as u32);
        }
        if r.at != bytes.len() {
            return Err(EngineError::Checkpoint(format!(
                "{} trailing bytes",
                bytes.len() - r.at
            )));
        }
        Ok(Engine {
            cell,
            particles: p,
            store,
            neighbors,
            material,
            params,
            control,
            control_start_s,
            servo_integral_pa_steps,
            deformation,
            dt_s,
            step,
            time_s,
            sums,
            solid_volume_m3,
            dashpot_rate_per_s: None,
            ids,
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

/// A saved pair image (written as i32, the format of the other images) back in the store's
/// type; a component beyond ±1 is not one the neighbour list makes.
fn pair_image(image: Image) -> Result<PairImage, EngineError> {
    // (a range test: `x.abs()` overflows for i32::MIN)
    if image.iter().any(|x| !(-1..=1).contains(x)) {
        return Err(EngineError::Checkpoint(format!(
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
