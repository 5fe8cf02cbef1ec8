//! Four f64 lanes: the one small SIMD type of the engine's hot loops.
//!
//! [`F4`] holds four numbers that one vector instruction handles together (one AVX2 register);
//! [`M4`] four conditions. Every operation is the scalar one, lane by lane, written as a loop
//! over the four lanes that the compiler turns into vector instructions: IEEE arithmetic is
//! exact per lane and Rust never fuses a multiply and an add, so code written with these types
//! gives the numbers of the same expressions written on scalars, bit for bit.
//!
//! Two uses, each with its own helpers beside its loop: the contact law takes four *contacts*
//! per operation (`engine::contact::lanes`, one component of each contact's vectors per
//! `F4`), and the drift takes one particle's *3-vector* per operation (`engine::integrator`,
//! the fourth lane 0 and never read).
//!
//! This module owns only the arithmetic; it knows nothing of particles or contacts.

/// Lanes of one vector operation: four f64 (one AVX2 register).
pub const W: usize = 4;

/// W numbers handled together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F4(pub [f64; W]);

/// W conditions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M4(pub [bool; W]);

impl F4 {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f64) -> F4 {
        F4([x; W])
    }

    /// The W numbers of `a` from index `at` on.
    #[inline(always)]
    pub fn load<const N: usize>(a: &[f64; N], at: usize) -> F4 {
        F4(std::array::from_fn(|l| a[at + l]))
    }

    /// Writes the W numbers into `a` from index `at` on.
    #[inline(always)]
    pub fn store<const N: usize>(self, a: &mut [f64; N], at: usize) {
        a[at..at + W].copy_from_slice(&self.0);
    }

    /// `f` of each lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> F4 {
        F4(std::array::from_fn(|l| f(self.0[l])))
    }

    /// `f` of each pair of lanes.
    #[inline(always)]
    pub fn zip(self, o: F4, f: impl Fn(f64, f64) -> f64) -> F4 {
        F4(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    /// The condition `f` of each pair of lanes.
    #[inline(always)]
    pub fn test(self, o: F4, f: impl Fn(f64, f64) -> bool) -> M4 {
        M4(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    pub fn abs(self) -> F4 {
        self.map(f64::abs)
    }

    /// `f64::min` lane by lane (the other operand where one is NaN).
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        self.zip(o, f64::min)
    }
}

impl M4 {
    #[inline(always)]
    pub fn and(self, o: M4) -> M4 {
        M4(std::array::from_fn(|l| self.0[l] && o.0[l]))
    }

    /// `a` where the condition holds, `b` elsewhere.
    #[inline(always)]
    pub fn select(self, a: F4, b: F4) -> F4 {
        F4(std::array::from_fn(
            |l| if self.0[l] { a.0[l] } else { b.0[l] },
        ))
    }

    /// Writes the conditions as 0 or 1 into `a` from index `at` on.
    #[inline(always)]
    pub fn store<const N: usize>(self, a: &mut [u8; N], at: usize) {
        for l in 0..W {
            a[at + l] = self.0[l] as u8;
        }
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane is the scalar operation, bit for bit, including signed zeros, NaN's
    /// propagation through `min` and subnormals.
    #[test]
    fn every_lane_is_the_scalar_operation() {
        let a = [1.0 / 3.0, -0.0, f64::MIN_POSITIVE / 3.0, f64::NAN];
        let b = [7.0e-300, 0.0, -2.5, 1.5];
        let (fa, fb) = (F4(a), F4(b));
        let bits = |x: F4| x.0.map(f64::to_bits);
        let lanes =
            |f: fn(f64, f64) -> f64| std::array::from_fn::<u64, W, _>(|l| f(a[l], b[l]).to_bits());
        assert_eq!(bits(fa + fb), lanes(|x, y| x + y));
        assert_eq!(bits(fa - fb), lanes(|x, y| x - y));
        assert_eq!(bits(fa * fb), lanes(|x, y| x * y));
        assert_eq!(bits(fa / fb), lanes(|x, y| x / y));
        assert_eq!(bits(fa.min(fb)), lanes(f64::min));
        assert_eq!(bits(fa.sqrt()), a.map(|x| x.sqrt().to_bits()));
        assert_eq!(bits(fa.abs()), a.map(|x| x.abs().to_bits()));
        // min takes the number where one operand is NaN.
        assert_eq!(fa.min(fb).0[3], 1.5);
        let m = fa.test(fb, |x, y| x > y);
        assert_eq!(m, M4([true, false, true, false]));
        assert_eq!(
            bits(m.select(fa, fb)),
            [a[0], b[1], a[2], b[3]].map(f64::to_bits)
        );
        assert_eq!(m.and(M4([false; W])), M4([false; W]));
        let mut buf = [9.0; 6];
        fa.store(&mut buf, 2);
        assert_eq!(bits(F4::load(&buf, 2)), bits(fa));
        assert_eq!(buf[..2], [9.0, 9.0]);
        let mut flags = [7u8; 5];
        m.store(&mut flags, 1);
        assert_eq!(flags, [7, 1, 0, 1, 0]);
    }
}
