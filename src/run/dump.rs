//! Particle dumps of a run: a record turned into a [`Frame`] of the fields a `dump` asked for,
//! with the contact counts and rattler flags computed by the criteria, and the frames handed
//! to the particle tables.
//!
//! Owns: which record values go into a frame. May not touch: physics (the engine and the
//! criteria compute it) or the tables' format ([`crate::output::particles`]).

use crate::criteria::coordination::contact_counts;
use crate::criteria::rattlers::rattler_flags;
use crate::engine::record::Record;
use crate::output::frame::{ContactRow, Frame};
use crate::output::particles::ParticleTablesWriter;
use crate::output::{OutputError, Provenance};
use crate::program::{DumpField, DumpRule};
use std::path::Path;

/// The frame of `fields` of a record. `record` is the dump's index, `stage` the stage's.
pub fn frame_of(rec: &Record, record: u32, stage: u32, fields: &[DumpField]) -> Frame {
    let n = rec.positions.len();
    let mut fr = Frame::empty(record, rec.step, rec.time_s, stage, rec.cell, n);
    let has = |f: DumpField| fields.contains(&f);
    let counts = (has(DumpField::Contacts) || has(DumpField::Rattler))
        .then(|| contact_counts(n, &rec.contacts));
    if has(DumpField::Position) {
        let h = rec.cell;
        let unwrapped =
            rec.positions.iter().zip(&rec.wraps).map(|(x, w)| {
                x + h * crate::math::Vector::new(w[0] as f64, w[1] as f64, w[2] as f64)
            });
        fr.position = Some(unwrapped.collect());
    }
    let copy = |f: DumpField, v: &Vec<_>| has(f).then(|| v.clone());
    fr.wrapped = copy(DumpField::Wrapped, &rec.positions);
    fr.velocity = copy(DumpField::Velocity, &rec.velocities);
    fr.spin = copy(DumpField::Spin, &rec.spins);
    fr.force = copy(DumpField::Force, &rec.contact_force);
    fr.radius = has(DumpField::Radius).then(|| rec.radii.clone());
    fr.mass = has(DumpField::Mass).then(|| rec.masses.clone());
    if has(DumpField::Rattler) {
        fr.rattler = counts.as_deref().map(rattler_flags);
    }
    if has(DumpField::Contacts) {
        fr.contacts = counts;
    }
    if has(DumpField::Network) {
        fr.network = Some(rec.contacts.iter().map(contact_row).collect());
    }
    fr
}

fn contact_row(c: &crate::engine::record::ContactRecord) -> ContactRow {
    ContactRow {
        i: c.i,
        j: c.j,
        branch: c.branch,
        fn_n: c.normal_force_n,
        ft_n: c.tangential_force,
        sliding: c.sliding,
    }
}

/// A run's dumps in progress: the rule, the tables, and the next dump's index.
pub struct Dumper {
    rule: DumpRule,
    writer: ParticleTablesWriter,
    next: u32,
}

impl Dumper {
    /// Starts the particle tables of a run in its folder `dir`.
    pub fn create(
        rule: &DumpRule,
        dir: &Path,
        provenance: &Provenance,
    ) -> Result<Self, OutputError> {
        Ok(Dumper {
            rule: rule.clone(),
            writer: ParticleTablesWriter::create(dir, provenance)?,
            next: 0,
        })
    }

    /// The rule.
    pub fn rule(&self) -> &DumpRule {
        &self.rule
    }

    /// Writes a record of stage `stage` as the next dump.
    pub fn push(&mut self, rec: &Record, stage: u32) -> Result<(), OutputError> {
        let fr = frame_of(rec, self.next, stage, &self.rule.fields);
        self.writer.push(&fr)?;
        self.next += 1;
        Ok(())
    }

    /// Closes the tables (they appear in the run folder).
    pub fn finish(self) -> Result<(), OutputError> {
        self.writer.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::record::ContactRecord;
    use crate::math::{Matrix, Vector};

    /// Two particles in a sheared cell, particle 1 wrapped once along −a and once along +c,
    /// touching across the boundary; particle 2 alone.
    fn record() -> Record {
        let mut r = Record::empty();
        r.step = 42;
        r.cell = Matrix::new(1.0, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        r.positions = vec![
            Vector::new(0.1, 0.5, 0.5),
            Vector::new(0.95, 0.5, 0.5),
            Vector::new(0.5, 0.1, 0.1),
        ];
        r.wraps = vec![[0, 0, 0], [-1, 0, 1], [0, 0, 0]];
        r.velocities = vec![Vector::zeros(); 3];
        r.spins = vec![Vector::zeros(); 3];
        r.radii = vec![0.1; 3];
        r.masses = vec![1.0; 3];
        r.contact_force = vec![Vector::zeros(); 3];
        r.contacts = vec![ContactRecord {
            i: 0,
            j: 1,
            image: [-1, 0, 0],
            branch: Vector::new(-0.15, 0.0, 0.0),
            overlap_m: 0.05,
            normal_force_n: 1.0,
            tangential_force: Vector::new(0.0, 0.2, 0.0),
            force: Vector::new(-1.0, 0.2, 0.0),
            sliding: true,
        }];
        r
    }

    #[test]
    fn a_frame_unwraps_by_the_image_counts_and_flags_rattlers() {
        let fr = frame_of(&record(), 7, 2, &DumpField::ALL);
        assert_eq!((fr.record, fr.step, fr.stage, fr.n), (7, 42, 2, 3));
        // x + H·(−1, 0, 1) = (0.95 − 1 + 0.25, 0.5, 0.5 + 1).
        let u = fr.position.as_ref().unwrap()[1];
        assert!((u - Vector::new(0.2, 0.5, 1.5)).norm() < 1e-15, "{u}");
        assert_eq!(fr.position.as_ref().unwrap()[0], Vector::new(0.1, 0.5, 0.5));
        assert_eq!(fr.contacts, Some(vec![1, 1, 0]));
        assert_eq!(fr.rattler, Some(vec![true, true, true]));
        let c = fr.network.as_ref().unwrap()[0];
        assert_eq!((c.i, c.j, c.fn_n, c.sliding), (0, 1, 1.0, true));
    }

    #[test]
    fn a_frame_holds_only_the_fields_asked_for() {
        let fr = frame_of(&record(), 0, 0, &[DumpField::Wrapped, DumpField::Rattler]);
        assert!(fr.wrapped.is_some() && fr.rattler.is_some());
        assert!(fr.position.is_none() && fr.contacts.is_none() && fr.network.is_none());
        assert!(fr.radius.is_none() && fr.velocity.is_none());
    }
}
