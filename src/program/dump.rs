//! The `dump` rule: when a run writes its particles' states, and which of them.
//!
//! Owns: the [`DumpRule`] and the field names of the language. May not touch: how the states
//! are taken (the run layer) or written (the output layer).

use super::RecordRule;
use serde::{Deserialize, Serialize};

/// One quantity per particle (or, for [`DumpField::Network`], per contact) a dump can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DumpField {
    /// Unwrapped centre `x + H·n` (m), continuous in time: columns `x, y, z`.
    Position,
    /// Centre wrapped into the cell (m): columns `xw, yw, zw`.
    Wrapped,
    /// Radius (m).
    Radius,
    /// Mass after density scaling (kg).
    Mass,
    /// Velocity fluctuation about the affine field `L x` (m/s): `vx, vy, vz`.
    Velocity,
    /// Angular velocity ω (rad/s): `wx, wy, wz`.
    Spin,
    /// Resultant contact force (N): `fx, fy, fz`.
    Force,
    /// Contact count `z_i`.
    Contacts,
    /// Rattler flag (`z_i < 4`, the paper's 3D definition).
    Rattler,
    /// The contact network (`contacts.parquet`): pair, branch vector, forces, sliding flag.
    Network,
}

impl DumpField {
    /// Every field, in the order of the columns.
    pub const ALL: [DumpField; 10] = [
        DumpField::Position,
        DumpField::Wrapped,
        DumpField::Radius,
        DumpField::Mass,
        DumpField::Velocity,
        DumpField::Spin,
        DumpField::Force,
        DumpField::Contacts,
        DumpField::Rattler,
        DumpField::Network,
    ];

    /// The field's name in a `.jam` file.
    pub fn name(self) -> &'static str {
        match self {
            DumpField::Position => "position",
            DumpField::Wrapped => "wrapped",
            DumpField::Radius => "radius",
            DumpField::Mass => "mass",
            DumpField::Velocity => "velocity",
            DumpField::Spin => "spin",
            DumpField::Force => "force",
            DumpField::Contacts => "contacts",
            DumpField::Rattler => "rattler",
            DumpField::Network => "network",
        }
    }

    /// The field of a name, if it is one.
    pub fn from_name(name: &str) -> Option<DumpField> {
        DumpField::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Every name, comma separated (for messages).
    pub fn names() -> String {
        DumpField::ALL.map(DumpField::name).join(", ")
    }
}

/// `dump every …`: the spacing (as a [`RecordRule`]) and the fields, sorted, each once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DumpRule {
    /// When to take a dump, counted like the records.
    pub every: RecordRule,
    /// What each dump holds.
    pub fields: Vec<DumpField>,
}

impl DumpRule {
    /// Whether the dump holds `field`.
    pub fn has(&self, field: DumpField) -> bool {
        self.fields.contains(&field)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_is_found_by_its_name() {
        for f in DumpField::ALL {
            assert_eq!(DumpField::from_name(f.name()), Some(f));
        }
        assert_eq!(DumpField::from_name("positions"), None);
        assert!(DumpField::names().starts_with("position, wrapped, radius"));
    }
}
