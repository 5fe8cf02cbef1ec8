//! Rattlers and the non-rattler fraction (paper §2.4, Bi et al.'s `f_NR = 0.83` criterion).
//!
//! Owns: `n_rattlers = N − N_4` and `f_NR = N_4 / N`, a rattler being a particle with fewer
//! than 4 contacts (the paper's 3D definition). May not touch: the record.

/// The rattler columns of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rattlers {
    /// `N − N_4`: particles with fewer than 4 contacts.
    pub n_rattlers: u64,
    /// `f_NR = N_4 / N` (0 for an empty sample).
    pub nonrattler_fraction: f64,
}

/// Whether a particle of `z` contacts is a rattler (fewer than 4, the paper's 3D definition).
pub fn is_rattler(z: u32) -> bool {
    z < 4
}

/// The rattler flag of every particle, from the contact counts `z_i`.
pub fn rattler_flags(counts: &[u32]) -> Vec<bool> {
    counts.iter().map(|&z| is_rattler(z)).collect()
}

/// Rattler counts from the contact counts `z_i` (see
/// [`super::coordination::contact_counts`]).
pub fn rattlers(counts: &[u32]) -> Rattlers {
    let n = counts.len();
    let n4 = counts.iter().filter(|&&z| !is_rattler(z)).count();
    Rattlers {
        n_rattlers: (n - n4) as u64,
        nonrattler_fraction: if n == 0 { 0.0 } else { n4 as f64 / n as f64 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_of_five_are_rattlers() {
        let r = rattlers(&[4, 3, 0, 6, 1]);
        assert_eq!(r.n_rattlers, 3);
        assert_eq!(r.nonrattler_fraction, 0.4);
        assert_eq!(
            rattler_flags(&[4, 3, 0, 6, 1]),
            [false, true, true, false, true]
        );
    }
}
