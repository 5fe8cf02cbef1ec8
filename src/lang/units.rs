//! Units: the table of every unit the language knows, its physical dimension and its factor to
//! SI, and the conversion of a written quantity to an SI number.
//!
//! Owns: the unit table. May not touch: which key expects which dimension (that is the
//! compiler's key table in [`crate::program::compile`](mod@crate::program::compile)).
//!
//! Factors that are powers of ten are applied to the decimal text before it is read as a
//! floating-point number, so `0.2 mm` is exactly the double nearest 0.0002 (not
//! `0.2 × 0.001`, which is not), and golden files show the values a user expects.

use serde::Serialize;

/// A physical dimension, as far as the language needs to tell them apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Dimension {
    /// A pure number (solid fraction, friction coefficient, strain, count).
    Dimensionless,
    /// m.
    Length,
    /// Pa.
    Stress,
    /// N/m (contact stiffness).
    Stiffness,
    /// kg/m³.
    Density,
    /// m/s.
    Velocity,
    /// 1/s (strain rate).
    StrainRate,
    /// s.
    Time,
    /// rad/s (angular frequency).
    AngularFrequency,
    /// J.
    Energy,
}

impl Dimension {
    /// How a user names the dimension.
    pub fn describe(self) -> &'static str {
        match self {
            Dimension::Dimensionless => "a plain number",
            Dimension::Length => "a length",
            Dimension::Stress => "a stress",
            Dimension::Stiffness => "a stiffness",
            Dimension::Density => "a density",
            Dimension::Velocity => "a velocity",
            Dimension::StrainRate => "a strain rate",
            Dimension::Time => "a time",
            Dimension::AngularFrequency => "an angular frequency",
            Dimension::Energy => "an energy",
        }
    }

    /// The units of this dimension, for "expected …" messages.
    pub fn unit_names(self) -> Vec<&'static str> {
        UNITS
            .iter()
            .filter(|u| u.dimension == self)
            .map(|u| u.name)
            .collect()
    }
}

/// One entry of the unit table.
#[derive(Clone, Copy, Debug)]
pub struct Unit {
    /// The unit as written.
    pub name: &'static str,
    /// What it measures.
    pub dimension: Dimension,
    /// Power of ten of its factor to SI.
    pub exp10: i32,
    /// A further factor that is not a power of ten (2π for `Hz` → rad/s), else 1.
    pub factor: f64,
}

const fn u(name: &'static str, dimension: Dimension, exp10: i32) -> Unit {
    Unit {
        name,
        dimension,
        exp10,
        factor: 1.0,
    }
}

/// Every unit the language knows.
pub const UNITS: &[Unit] = &[
    u("m", Dimension::Length, 0),
    u("cm", Dimension::Length, -2),
    u("mm", Dimension::Length, -3),
    u("um", Dimension::Length, -6),
    u("µm", Dimension::Length, -6),
    u("Pa", Dimension::Stress, 0),
    u("kPa", Dimension::Stress, 3),
    u("MPa", Dimension::Stress, 6),
    u("GPa", Dimension::Stress, 9),
    u("N/m", Dimension::Stiffness, 0),
    u("kN/m", Dimension::Stiffness, 3),
    u("MN/m", Dimension::Stiffness, 6),
    u("kg/m^3", Dimension::Density, 0),
    u("kg/m3", Dimension::Density, 0),
    u("g/cm^3", Dimension::Density, 3),
    u("g/cm3", Dimension::Density, 3),
    u("m/s", Dimension::Velocity, 0),
    u("mm/s", Dimension::Velocity, -3),
    u("/s", Dimension::StrainRate, 0),
    u("s", Dimension::Time, 0),
    u("ms", Dimension::Time, -3),
    u("us", Dimension::Time, -6),
    u("µs", Dimension::Time, -6),
    u("rad/s", Dimension::AngularFrequency, 0),
    // A frequency f in Hz is the angular frequency 2π f.
    Unit {
        name: "Hz",
        dimension: Dimension::AngularFrequency,
        exp10: 0,
        factor: 2.0 * std::f64::consts::PI,
    },
    u("J", Dimension::Energy, 0),
    u("%", Dimension::Dimensionless, -2),
];

/// The unit named `name` (case-sensitive: `mPa` is not `MPa`).
pub fn lookup(name: &str) -> Option<&'static Unit> {
    UNITS.iter().find(|u| u.name == name)
}

/// The closest known unit, for "did you mean" (case-insensitive match first).
pub fn suggest(name: &str) -> Option<&'static str> {
    UNITS
        .iter()
        .find(|u| u.name.eq_ignore_ascii_case(name))
        .map(|u| u.name)
        .or_else(|| super::diagnostic::closest(name, UNITS.iter().map(|u| u.name)))
}

/// `number × 10^exp10` read from the decimal text, correctly rounded. `number` is the grammar's
/// number (`-3`, `0.025`, `6.67e7`).
pub fn scale_decimal(number: &str, exp10: i32) -> Option<f64> {
    let (mantissa, exp) = match number.find(['e', 'E']) {
        Some(i) => (&number[..i], number[i + 1..].parse::<i64>().ok()?),
        None => (number, 0),
    };
    let total = exp.checked_add(i64::from(exp10))?;
    let v: f64 = format!("{mantissa}e{total}").parse().ok()?;
    v.is_finite().then_some(v)
}

/// The SI value of `number [pi] [unit]`, and the unit's dimension (dimensionless without a
/// unit). `Err` names the unknown unit; a number too large for a double is `Err` too.
pub fn to_si(number: &str, pi: bool, unit: Option<&str>) -> Result<(f64, Dimension), String> {
    let (exp10, factor, dim) = match unit {
        None => (0, 1.0, Dimension::Dimensionless),
        Some(name) => {
            let u = lookup(name).ok_or_else(|| format!("unknown unit '{name}'"))?;
            (u.exp10, u.factor, u.dimension)
        }
    };
    let v =
        scale_decimal(number, exp10).ok_or_else(|| format!("the number {number} is too large"))?;
    let v = v * factor * if pi { std::f64::consts::PI } else { 1.0 };
    if !v.is_finite() {
        return Err(format!("the number {number} is too large"));
    }
    Ok((v, dim))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn si(n: &str, pi: bool, unit: Option<&str>) -> (f64, Dimension) {
        to_si(n, pi, unit).unwrap()
    }

    #[test]
    fn conversion_table() {
        use Dimension::*;
        // Exact decimal scaling: each value is the double nearest the decimal SI value.
        assert_eq!(si("1", false, Some("kPa")), (1000.0, Stress));
        assert_eq!(si("100", false, Some("kPa")), (1.0e5, Stress));
        assert_eq!(si("2.5", false, Some("MPa")), (2.5e6, Stress));
        assert_eq!(si("1", false, Some("GPa")), (1.0e9, Stress));
        assert_eq!(si("0.2", false, Some("mm")), (0.0002, Length));
        assert_eq!(si("1.4", false, Some("mm")), (0.0014, Length));
        assert_eq!(si("150", false, Some("um")), (0.00015, Length));
        assert_eq!(si("0.025", false, Some("m/s")), (0.025, Velocity));
        assert_eq!(si("25", false, Some("mm/s")), (0.025, Velocity));
        assert_eq!(si("5", false, Some("/s")), (5.0, StrainRate));
        assert_eq!(si("0.85", false, Some("/s")), (0.85, StrainRate));
        assert_eq!(si("15", false, Some("%")), (0.15, Dimensionless));
        assert_eq!(si("0.01", false, Some("%")), (1e-4, Dimensionless));
        assert_eq!(si("2650", false, Some("kg/m^3")), (2650.0, Density));
        assert_eq!(si("2650", false, Some("kg/m3")), (2650.0, Density));
        assert_eq!(si("2.65", false, Some("g/cm^3")), (2650.0, Density));
        assert_eq!(si("6.67e7", false, Some("N/m")), (6.67e7, Stiffness));
        assert_eq!(si("100", false, Some("kN/m")), (1e5, Stiffness));
        assert_eq!(si("1", false, Some("ms")), (1e-3, Time));
        assert_eq!(si("1e-9", false, Some("s")), (1e-9, Time));
        assert_eq!(si("-3", false, None), (-3.0, Dimensionless));
    }

    #[test]
    fn pi_and_hertz_give_angular_frequency() {
        let (w, d) = si("10", true, None);
        assert_eq!(w, 10.0 * PI);
        assert_eq!(d, Dimension::Dimensionless);
        // 5 Hz is ω = 2π·5 rad/s = 31.4159… rad/s, the same as 10pi rad/s.
        let (w, d) = si("5", false, Some("Hz"));
        assert!((w - 10.0 * PI).abs() < 1e-12);
        assert_eq!(d, Dimension::AngularFrequency);
        assert_eq!(si("10", true, Some("rad/s")).0, 10.0 * PI);
    }

    #[test]
    fn unknown_units_and_overflow_are_errors_not_panics() {
        assert!(to_si("1", false, Some("kpa")).unwrap_err().contains("kpa"));
        assert_eq!(suggest("kpa"), Some("kPa"));
        assert_eq!(suggest("KPA"), Some("kPa"));
        assert!(to_si("1e400", false, None).is_err());
        assert!(to_si("1e99999999999999999999", false, None).is_err());
        assert!(to_si("9", false, Some("GPa")).is_ok());
    }
}
