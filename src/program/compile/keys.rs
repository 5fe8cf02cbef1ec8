//! The key tables: which keys a block takes, and what a numeric key accepts (dimensions,
//! whether a bare number will do, an example for the messages). May not touch: values.

use super::*;

pub(super) const SAMPLE_KEYS: &[&str] = &["particles", "psd", "density", "phi0", "seed"];

pub(super) const MATERIAL_KEYS: &[&str] = &[
    "kn",
    "ks",
    "friction",
    "damping",
    "timestep",
    "density_scale",
    "max_overlap",
];

pub(super) const DETECT_KEYS: &[&str] = &[
    "p_tol",
    "q_tol",
    "w2_hold",
    "w2_hold_cycles",
    "w2_noise",
    "w2_vanish",
    "persist",
    "percolation",
];

/// A detect key that was replaced by `w2_hold` and `w2_noise`: an error that says so.
pub(super) const RETIRED_W_TOL: &str = "w_tol";

pub(super) const SET_KEYS: &[&str] = &["friction", "kn", "ks", "damping"];

/// What a numeric key accepts.
#[derive(Clone, Copy)]
pub(super) struct Expect {
    pub(super) dims: &'static [Dimension],
    /// A number without a unit is accepted (dimensionless keys; omega in rad/s).
    pub(super) bare_ok: bool,
    pub(super) example: &'static str,
}

pub(super) const DIMLESS: Expect = Expect {
    dims: &[Dimension::Dimensionless],
    bare_ok: true,
    example: "0.5",
};

pub(super) const STRESS: Expect = Expect {
    dims: &[Dimension::Stress],
    bare_ok: false,
    example: "100 kPa",
};

pub(super) const STIFFNESS: Expect = Expect {
    dims: &[Dimension::Stiffness],
    bare_ok: false,
    example: "1e8 N/m",
};

pub(super) const DENSITY: Expect = Expect {
    dims: &[Dimension::Density],
    bare_ok: false,
    example: "2650 kg/m^3",
};

pub(super) const LENGTH: Expect = Expect {
    dims: &[Dimension::Length],
    bare_ok: false,
    example: "0.2 mm",
};

pub(super) const TIME: Expect = Expect {
    dims: &[Dimension::Time],
    bare_ok: false,
    example: "1 ms",
};

pub(super) const STRAIN_RATE: Expect = Expect {
    dims: &[Dimension::StrainRate],
    bare_ok: false,
    example: "5/s",
};

pub(super) const RATE: Expect = Expect {
    dims: &[Dimension::StrainRate, Dimension::Velocity],
    bare_ok: false,
    example: "5/s' or '0.025 m/s",
};

pub(super) const OMEGA: Expect = Expect {
    dims: &[Dimension::AngularFrequency],
    bare_ok: true,
    example: "10pi",
};

pub(super) const ENERGY: Expect = Expect {
    dims: &[Dimension::Energy],
    bare_ok: false,
    example: "1e-9 J",
};
