//! The unbalanced-force ratio: the quasi-static check of a packing.
//!
//! Owns: `unbalanced_force = ⟨|F^p|⟩_p / ⟨|f^c|⟩_c`, the mean magnitude of the resultant contact
//! force on a particle (over all particles, rattlers included) over the mean contact force
//! magnitude. Near 0 in static equilibrium; of order 1 in a collisional flow. May not touch: the
//! record.

use crate::engine::record::ContactRecord;
use crate::math::Vector;

/// Mean resultant contact force over mean contact force; `None` with no contacts or when every
/// contact force vanishes.
pub fn unbalanced_force(contact_force: &[Vector], contacts: &[ContactRecord]) -> Option<f64> {
    if contacts.is_empty() || contact_force.is_empty() {
        return None;
    }
    let mean_contact = contacts.iter().map(|c| c.force.norm()).sum::<f64>() / contacts.len() as f64;
    if mean_contact.is_nan() || mean_contact <= 0.0 {
        return None;
    }
    let mean_resultant =
        contact_force.iter().map(|f| f.norm()).sum::<f64>() / contact_force.len() as f64;
    Some(mean_resultant / mean_contact)
}
