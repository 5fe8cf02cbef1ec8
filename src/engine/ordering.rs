//! Spatial ordering of the particles: they are kept in the Morton (Z-curve) order of their
//! fractional positions, so that the partners of a contact sit near each other in memory and
//! the force pass reads them from cache rather than from main memory.
//!
//! The order is internal. The engine keeps, for every internal index, the particle's id in the
//! packing it was built from ([`Engine::record`] and [`Engine::to_packing`] hand everything back
//! in that order), and re-sorts after every [`REORDER_EVERY`]-th neighbour build (particles
//! drift apart from their memory neighbours only as fast as the packing rearranges). The sort
//! key is the Morton code of `s` on a 1024³ grid, ties broken by the current index, so the
//! order is a deterministic function of the state: a resumed run re-sorts exactly as the
//! uninterrupted one.
//!
//! Owns: the permutation and its application to the particles, the neighbour reference state
//! and the contacts. May not touch: the physics (a permutation changes only the order of sums).

use super::contact::store::Contact;
use super::Engine;
use crate::math::Vector;

/// Re-sort after every this many neighbour builds (the first build included).
pub const REORDER_EVERY: u64 = 8;

/// Bits per axis of the Morton grid.
const BITS: u32 = 10;

/// The Morton code of a fractional position (wrapped into [0, 1)³ first).
fn morton_key(s: &Vector) -> u64 {
    let cells = (1u64 << BITS) as f64;
    let mut key = 0u64;
    for a in 0..3 {
        let f = s[a] - s[a].floor();
        let q = ((f * cells) as u64).min((1 << BITS) - 1);
        for b in 0..BITS {
            key |= ((q >> b) & 1) << (3 * b + a as u32);
        }
    }
    key
}

/// The permutation that sorts the particles by the Morton code of `s`: entry `k` is the
/// current index of the particle that goes to index `k`.
pub fn morton_order(s: &[Vector]) -> Vec<u32> {
    let mut keyed: Vec<(u64, u32)> = s
        .iter()
        .enumerate()
        .map(|(k, x)| (morton_key(x), k as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, k)| k).collect()
}

impl Engine {
    /// Puts the particles in Morton order: permutes the particle arrays, the neighbour
    /// reference positions and the contacts (renumbered, `i < j` restored by swapping the two
    /// ends, which reverses the image and the force on j, then sorted again).
    pub(super) fn reorder_particles(&mut self) {
        let new_to_old = morton_order(&self.particles.s);
        if new_to_old.iter().enumerate().all(|(k, &o)| k as u32 == o) {
            return;
        }
        let n = new_to_old.len();
        let mut old_to_new = vec![0u32; n];
        for (k, &o) in new_to_old.iter().enumerate() {
            old_to_new[o as usize] = k as u32;
        }
        self.particles.permute(&new_to_old);
        if self.neighbors.s_ref.len() == n {
            self.neighbors.s_ref = new_to_old
                .iter()
                .map(|&o| self.neighbors.s_ref[o as usize])
                .collect();
        }
        self.ids = new_to_old.iter().map(|&o| self.ids[o as usize]).collect();
        let contacts = &mut self.store.contacts;
        for c in contacts.iter_mut() {
            let (i, j) = (old_to_new[c.i as usize], old_to_new[c.j as usize]);
            *c = if i < j {
                Contact { i, j, ..*c }
            } else {
                Contact {
                    i: j,
                    j: i,
                    image: c.image.map(|x| -x),
                    ft: -c.ft,
                    ..*c
                }
            };
        }
        contacts.sort_unstable_by_key(|c| (c.i, c.j));
        self.store.build_index(n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_order_is_a_permutation_that_follows_the_z_curve() {
        // The eight octant centres of the unit cube, listed in reverse Z order.
        let mut s = Vec::new();
        for k in (0..8).rev() {
            let c = |b: usize| if k >> b & 1 == 1 { 0.75 } else { 0.25 };
            s.push(Vector::new(c(0), c(1), c(2)));
        }
        let order = morton_order(&s);
        assert_eq!(order, vec![7, 6, 5, 4, 3, 2, 1, 0]);
        // Positions outside [0, 1) are wrapped first.
        assert_eq!(
            morton_key(&Vector::new(1.25, -0.75, 2.25)),
            morton_key(&Vector::new(0.25, 0.25, 0.25))
        );
    }
}
