//! Particle size distributions (PSD): the forms of the `.jam` `psd` key, their analytical
//! moments and mass-passing curves, and seeded sampling of diameters.
//!
//! Owns: the PSD forms, reading a sieve table from CSV, and sampling. May not touch: positions,
//! cells, the engine.

use super::error::SampleError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Truncation of the lognormal distribution, in standard deviations of ln d on each side.
pub const LOGNORMAL_TRUNCATION_SIGMAS: f64 = 3.0;

/// Upper bound (excluded) of the lognormal σ of ln d: at σ = 2 the ±3σ truncation spans
/// diameters over a factor e^12 ≈ 1.6e5, beyond what one cell list and one time step serve.
pub const LOGNORMAL_SIGMA_MAX: f64 = 2.0;

/// A particle size distribution. Diameters in metres.
///
/// Conventions (say them once, because sand people think by mass and simulations count by
/// number):
/// - `Mono`, `Uniform`, `Bidisperse` and `Lognormal` are distributions **by number**: they give
///   the probability that one particle drawn at random has a given diameter.
/// - `Table` is a sieve curve **by mass** (percentage of the sample's mass passing each sieve),
///   as a laboratory grading is. Between two sieve sizes the percentage passing is interpolated
///   **linearly in the diameter d**, i.e. the mass density per unit diameter is constant in each
///   sieve interval. Sampling draws particles by number, so the mass density `m(d)` is converted
///   to the number density `n(d) ∝ m(d) / d³` (a particle of diameter d has mass ∝ d³). Reading
///   the table as a number distribution would make the sample far too coarse by mass (the tests
///   show by how much).
/// - `Lognormal { median_m, sigma }`: ln d is normal by number with mean `ln median_m` and
///   standard deviation `sigma`, **truncated at ±3σ** (so `d ∈ [median e^{-3σ}, median e^{3σ}]`);
///   all moments and curves below include the truncation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Psd {
    /// All particles of diameter `d_m`.
    Mono {
        /// Diameter (m).
        d_m: f64,
    },
    /// Diameter uniform **by number** on `[dmin_m, dmax_m]` (not uniform by mass or volume).
    Uniform {
        /// Smallest diameter (m).
        dmin_m: f64,
        /// Largest diameter (m).
        dmax_m: f64,
    },
    /// Two sizes; `number_fraction_small` of the particles (by number) are small. Sampling gives
    /// exactly `round(number_fraction_small · N)` small particles.
    Bidisperse {
        /// Small diameter (m).
        d_small_m: f64,
        /// Large diameter (m).
        d_large_m: f64,
        /// Fraction of the particles, by number, that are small, in [0, 1].
        number_fraction_small: f64,
    },
    /// Lognormal by number: ln d ~ N(ln `median_m`, `sigma`²), truncated at ±3σ.
    Lognormal {
        /// Number-median diameter (m).
        median_m: f64,
        /// Standard deviation of ln d (dimensionless), > 0.
        sigma: f64,
    },
    /// A sieve curve: `(diameter_m, percent_passing_by_mass)` rows with increasing diameters,
    /// percentages non-decreasing from 0 to 100; linear in d between rows.
    Table {
        /// `(diameter_m, percent_passing_by_mass)`.
        rows: Vec<(f64, f64)>,
    },
}

impl Psd {
    /// Check the parameters; every other method assumes a valid PSD.
    pub fn validate(&self) -> Result<(), SampleError> {
        let bad = |m: String| Err(SampleError::InvalidPsd(m));
        let positive = |name: &str, v: f64| -> Result<(), SampleError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SampleError::InvalidPsd(format!(
                    "{name} must be a positive finite length in m, got {v}"
                )))
            }
        };
        match self {
            Psd::Mono { d_m } => positive("mono diameter", *d_m),
            Psd::Uniform { dmin_m, dmax_m } => {
                positive("uniform dmin", *dmin_m)?;
                positive("uniform dmax", *dmax_m)?;
                if dmin_m > dmax_m {
                    return bad(format!(
                        "uniform needs dmin <= dmax, got dmin = {dmin_m} m > dmax = {dmax_m} m"
                    ));
                }
                Ok(())
            }
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small,
            } => {
                positive("bidisperse small diameter", *d_small_m)?;
                positive("bidisperse large diameter", *d_large_m)?;
                if d_small_m > d_large_m {
                    return bad(format!(
                        "bidisperse needs d_small <= d_large, got {d_small_m} m > {d_large_m} m"
                    ));
                }
                if !(0.0..=1.0).contains(number_fraction_small) {
                    return bad(format!(
                        "bidisperse number fraction of small particles must be in [0, 1], got {number_fraction_small}"
                    ));
                }
                Ok(())
            }
            Psd::Lognormal { median_m, sigma } => {
                positive("lognormal median", *median_m)?;
                if !(sigma.is_finite() && *sigma > 0.0 && *sigma < LOGNORMAL_SIGMA_MAX) {
                    return bad(format!(
                        "lognormal sigma (of ln d) must be in (0, {LOGNORMAL_SIGMA_MAX}), got {sigma}; use mono for sigma = 0"
                    ));
                }
                Ok(())
            }
            Psd::Table { rows } => validate_table(rows),
        }
    }

    /// Read a sieve table from a CSV file: `#` comments, a header line whose first column names
    /// the diameter unit by its ending (`diameter_mm`, `diameter_um` or `diameter_m`) and whose
    /// second is the percentage passing by mass, then one `diameter,percent` row per sieve (a
    /// further column is ignored). The one reader of size tables, the compiler's included.
    /// Errors name the file and line.
    pub fn from_table_csv(path: &Path) -> Result<Psd, SampleError> {
        let name = path.display().to_string();
        let text =
            crate::input_file::read_text(path, crate::input_file::MAX_TABLE_BYTES, "a size table")
                .map_err(|message| SampleError::Io {
                    path: name.clone(),
                    message,
                })?;
        Psd::parse_table_csv(&text, &name)
    }

    /// Parse the text of a sieve-table CSV (see [`Psd::from_table_csv`]); `source` names it in
    /// errors.
    pub fn parse_table_csv(text: &str, source: &str) -> Result<Psd, SampleError> {
        // Decimal exponent of the unit: the text `0.180` in mm is parsed as `0.180e-3`, so it
        // becomes the double nearest to 1.8e-4 m (a multiplication would add a rounding).
        let mut unit_exponent: Option<i32> = None;
        let mut rows = Vec::new();
        let mut last_line = 0;
        for (k, raw) in text.lines().enumerate() {
            let line_no = k + 1;
            last_line = line_no;
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            match unit_exponent {
                None => unit_exponent = Some(header_unit_exponent(cols[0], source, line_no)?),
                Some(_) if cols.len() < 2 => {
                    return Err(SampleError::parse(
                        source,
                        line_no,
                        format!(
                            "expected 2 comma-separated columns (diameter, percent passing by mass), found {}",
                            cols.len()
                        ),
                    ));
                }
                Some(unit) => {
                    let num = |s: &str, what: &str| -> Result<f64, SampleError> {
                        s.parse::<f64>().map_err(|_| {
                            SampleError::parse(
                                source,
                                line_no,
                                format!("expected a number for the {what}, found `{s}`"),
                            )
                        })
                    };
                    num(cols[0], "diameter")?;
                    // Shift the decimal exponent of the text itself (`1.5e2` → `1.5e-1`).
                    let (mantissa, exponent) = match cols[0].split_once(['e', 'E']) {
                        Some((m, e)) => (m, e.parse::<i32>().unwrap_or(0)),
                        None => (cols[0], 0),
                    };
                    let d = num(&format!("{mantissa}e{}", exponent + unit), "diameter")?;
                    let p = num(cols[1], "percent passing")?;
                    rows.push((d, p));
                    // Check as we go so that the error names the offending line.
                    if let Err(SampleError::InvalidPsd(m)) = validate_rows_so_far(&rows) {
                        return Err(SampleError::parse(source, line_no, m));
                    }
                }
            }
        }
        if unit_exponent.is_none() {
            return Err(SampleError::parse(
                source,
                last_line.max(1),
                "expected a header `diameter_mm,percent_passing_by_mass` and rows, found none",
            ));
        }
        let psd = Psd::Table { rows };
        psd.validate().map_err(|e| match e {
            SampleError::InvalidPsd(m) => SampleError::parse(source, last_line.max(1), m),
            other => other,
        })?;
        Ok(psd)
    }

    /// Smallest diameter the distribution can produce (m).
    pub fn min_diameter(&self) -> f64 {
        match self {
            Psd::Mono { d_m } => *d_m,
            Psd::Uniform { dmin_m, .. } => *dmin_m,
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small,
            } => {
                if *number_fraction_small > 0.0 {
                    *d_small_m
                } else {
                    *d_large_m
                }
            }
            Psd::Lognormal { median_m, sigma } => {
                median_m * (-LOGNORMAL_TRUNCATION_SIGMAS * sigma).exp()
            }
            Psd::Table { rows } => table_bins(rows)
                .find(|b| b.mass_fraction > 0.0)
                .map(|b| b.d_lo)
                .unwrap_or(rows[0].0),
        }
    }

    /// Largest diameter the distribution can produce (m).
    pub fn max_diameter(&self) -> f64 {
        match self {
            Psd::Mono { d_m } => *d_m,
            Psd::Uniform { dmax_m, .. } => *dmax_m,
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small,
            } => {
                if *number_fraction_small < 1.0 {
                    *d_large_m
                } else {
                    *d_small_m
                }
            }
            Psd::Lognormal { median_m, sigma } => {
                median_m * (LOGNORMAL_TRUNCATION_SIGMAS * sigma).exp()
            }
            Psd::Table { rows } => table_bins(rows)
                .filter(|b| b.mass_fraction > 0.0)
                .last()
                .map(|b| b.d_hi)
                .unwrap_or(rows[rows.len() - 1].0),
        }
    }

    /// Analytical number moment `⟨d^k⟩` (m^k): the mean of `d^k` over particles counted by
    /// number. `k = 1` is the number-mean diameter; `⟨d²⟩ − ⟨d⟩²` the number variance.
    pub fn number_moment(&self, k: i32) -> f64 {
        let kf = k as f64;
        match self {
            Psd::Mono { d_m } => d_m.powi(k),
            Psd::Uniform { dmin_m, dmax_m } => {
                let (a, b) = (*dmin_m, *dmax_m);
                if b == a {
                    a.powi(k)
                } else {
                    power_integral(a, b, kf) / (b - a)
                }
            }
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small: f,
            } => f * d_small_m.powi(k) + (1.0 - f) * d_large_m.powi(k),
            Psd::Lognormal { median_m, sigma } => {
                // ∫_{-t}^{t} e^{k(μ+σz)} φ(z) dz = e^{kμ + k²σ²/2} [Φ(t − kσ) − Φ(−t − kσ)].
                let t = LOGNORMAL_TRUNCATION_SIGMAS;
                let norm = std_normal_cdf(t) - std_normal_cdf(-t);
                let mu = median_m.ln();
                (kf * mu + 0.5 * kf * kf * sigma * sigma).exp()
                    * (std_normal_cdf(t - kf * sigma) - std_normal_cdf(-t - kf * sigma))
                    / norm
            }
            Psd::Table { rows } => {
                // n(d) ∝ w_b d⁻³ in bin b, w_b = mass fraction / bin width.
                let (mut num, mut den) = (0.0, 0.0);
                for b in table_bins(rows) {
                    if b.mass_fraction > 0.0 {
                        let w = b.mass_fraction / (b.d_hi - b.d_lo);
                        num += w * power_integral(b.d_lo, b.d_hi, kf - 3.0);
                        den += w * power_integral(b.d_lo, b.d_hi, -3.0);
                    }
                }
                num / den
            }
        }
    }

    /// Fraction (0..1) of the total particle mass carried by particles of diameter ≤ `d_m`: the
    /// sieve curve of the distribution (for `Table`, the table itself, linear in d).
    pub fn mass_fraction_passing(&self, d_m: f64) -> f64 {
        match self {
            Psd::Mono { d_m: d0 } => {
                if d_m >= *d0 {
                    1.0
                } else {
                    0.0
                }
            }
            Psd::Uniform { dmin_m, dmax_m } => {
                let (a, b) = (*dmin_m, *dmax_m);
                if d_m >= b {
                    1.0
                } else if d_m < a {
                    0.0
                } else {
                    (d_m.powi(4) - a.powi(4)) / (b.powi(4) - a.powi(4))
                }
            }
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small: f,
            } => {
                if d_m >= *d_large_m {
                    1.0
                } else if d_m >= *d_small_m {
                    let ms = f * d_small_m.powi(3);
                    ms / (ms + (1.0 - f) * d_large_m.powi(3))
                } else {
                    0.0
                }
            }
            Psd::Lognormal { median_m, sigma } => {
                // By mass, ln d is N(μ + 3σ², σ²) (Hatch–Choate), truncated where the number
                // distribution is: in the number variable z, the mass density is φ(z − 3σ).
                let t = LOGNORMAL_TRUNCATION_SIGMAS;
                let z = ((d_m.ln() - median_m.ln()) / sigma).clamp(-t, t);
                let s3 = 3.0 * sigma;
                let lo = std_normal_cdf(-t - s3);
                (std_normal_cdf(z - s3) - lo) / (std_normal_cdf(t - s3) - lo)
            }
            Psd::Table { rows } => {
                let n = rows.len();
                if d_m <= rows[0].0 {
                    return rows[0].1 / 100.0;
                }
                if d_m >= rows[n - 1].0 {
                    return rows[n - 1].1 / 100.0;
                }
                let k = rows.partition_point(|r| r.0 <= d_m) - 1;
                let ((d0, p0), (d1, p1)) = (rows[k], rows[k + 1]);
                (p0 + (p1 - p0) * (d_m - d0) / (d1 - d0)) / 100.0
            }
        }
    }

    /// Mass-median diameter D50 (m): half of the mass is in particles smaller than it. Used by
    /// the inertial number. For a bidisperse mixture it is the smallest size at which the mass
    /// passing reaches 50 %.
    pub fn d50_by_mass(&self) -> f64 {
        match self {
            Psd::Mono { d_m } => *d_m,
            Psd::Uniform { dmin_m, dmax_m } => (0.5 * (dmin_m.powi(4) + dmax_m.powi(4))).powf(0.25),
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                ..
            } => {
                if self.mass_fraction_passing(*d_small_m) >= 0.5 {
                    *d_small_m
                } else {
                    *d_large_m
                }
            }
            Psd::Lognormal { .. } => {
                // Monotone in d: bisection on ln d to round-off.
                let (mut lo, mut hi) = (self.min_diameter().ln(), self.max_diameter().ln());
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if self.mass_fraction_passing(mid.exp()) < 0.5 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                (0.5 * (lo + hi)).exp()
            }
            Psd::Table { rows } => {
                let k = rows.partition_point(|r| r.1 < 50.0);
                if k == 0 {
                    return rows[0].0;
                }
                let ((d0, p0), (d1, p1)) = (rows[k - 1], rows[k]);
                d0 + (d1 - d0) * (50.0 - p0) / (p1 - p0)
            }
        }
    }

    /// Draw `n` diameters (m) by number, deterministically from `seed` (ChaCha8 seeded by
    /// `seed_from_u64`): the same `(psd, n, seed)` gives the same diameters bit for bit.
    pub fn sample_diameters(&self, n: usize, seed: u64) -> Result<Vec<f64>, SampleError> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = match self {
            Psd::Mono { d_m } => vec![*d_m; n],
            Psd::Uniform { dmin_m, dmax_m } => (0..n)
                .map(|_| dmin_m + (dmax_m - dmin_m) * rng.gen::<f64>())
                .collect(),
            Psd::Bidisperse {
                d_small_m,
                d_large_m,
                number_fraction_small,
            } => {
                let n_small = (number_fraction_small * n as f64).round() as usize;
                let mut d: Vec<f64> = (0..n)
                    .map(|k| if k < n_small { *d_small_m } else { *d_large_m })
                    .collect();
                // Fisher–Yates, so the list reads as a random sample.
                for k in (1..n).rev() {
                    let j = rng.gen_range(0..=k);
                    d.swap(k, j);
                }
                d
            }
            Psd::Lognormal { median_m, sigma } => {
                let mu = median_m.ln();
                let mut out = Vec::with_capacity(n);
                while out.len() < n {
                    // Box–Muller (cosine branch only); reject beyond the truncation.
                    let u1 = 1.0 - rng.gen::<f64>(); // (0, 1]
                    let u2 = rng.gen::<f64>();
                    let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                    if z.abs() <= LOGNORMAL_TRUNCATION_SIGMAS {
                        out.push((mu + sigma * z).exp());
                    }
                }
                out
            }
            Psd::Table { rows } => {
                // Number weight of each sieve interval: ∫ w d⁻³ dd, w = mass fraction / width.
                let bins: Vec<TableBin> =
                    table_bins(rows).filter(|b| b.mass_fraction > 0.0).collect();
                let mut cumulative = Vec::with_capacity(bins.len());
                let mut total = 0.0;
                for b in &bins {
                    total +=
                        b.mass_fraction / (b.d_hi - b.d_lo) * power_integral(b.d_lo, b.d_hi, -3.0);
                    cumulative.push(total);
                }
                (0..n)
                    .map(|_| {
                        let u = rng.gen::<f64>() * total;
                        let k = cumulative.partition_point(|c| *c <= u).min(bins.len() - 1);
                        let (a, b) = (bins[k].d_lo, bins[k].d_hi);
                        // Inverse CDF of the density ∝ d⁻³ on [a, b].
                        let v = rng.gen::<f64>();
                        let (ia, ib) = (a.powi(-2), b.powi(-2));
                        (ia - v * (ia - ib)).powf(-0.5).clamp(a, b)
                    })
                    .collect()
            }
        };
        Ok(d)
    }
}

/// One sieve interval `[d_lo, d_hi]` of a table and the mass fraction (0..1) it holds.
#[derive(Clone, Copy, Debug)]
struct TableBin {
    d_lo: f64,
    d_hi: f64,
    mass_fraction: f64,
}

fn table_bins(rows: &[(f64, f64)]) -> impl Iterator<Item = TableBin> + '_ {
    rows.windows(2).map(|w| TableBin {
        d_lo: w[0].0,
        d_hi: w[1].0,
        mass_fraction: (w[1].1 - w[0].1) / 100.0,
    })
}

/// `∫_a^b x^p dx`.
fn power_integral(a: f64, b: f64, p: f64) -> f64 {
    if (p + 1.0).abs() < 1e-12 {
        (b / a).ln()
    } else {
        (b.powf(p + 1.0) - a.powf(p + 1.0)) / (p + 1.0)
    }
}

/// The decimal exponent of the diameter unit a header's first column names by its ending
/// (`…_mm`, `…_um` or `…_µm`, `…_m`).
fn header_unit_exponent(first: &str, source: &str, line_no: usize) -> Result<i32, SampleError> {
    let first_lower = first.to_ascii_lowercase();
    if first_lower.ends_with("_mm") {
        Ok(-3)
    } else if first_lower.ends_with("_um") || first_lower.ends_with("_µm") {
        Ok(-6)
    } else if first_lower.ends_with("_m") {
        Ok(0)
    } else {
        Err(SampleError::parse(
            source,
            line_no,
            format!(
                "the header's first column must name the diameter's unit (diameter_mm, diameter_um or diameter_m), found `{first}`; the header is e.g. `diameter_mm,percent_passing_by_mass`"
            ),
        ))
    }
}

fn validate_rows_so_far(rows: &[(f64, f64)]) -> Result<(), SampleError> {
    let bad = |m: String| Err(SampleError::InvalidPsd(m));
    let n = rows.len();
    let (d, p) = rows[n - 1];
    if !(d.is_finite() && d > 0.0) {
        return bad(format!("sieve diameter must be positive, got {d} m"));
    }
    if !(p.is_finite() && (0.0..=100.0).contains(&p)) {
        return bad(format!("percent passing must be in [0, 100], got {p}"));
    }
    if n >= 2 {
        let (d0, p0) = rows[n - 2];
        if d <= d0 {
            return bad(format!(
                "sieve diameters must increase strictly: {d} m follows {d0} m"
            ));
        }
        if p < p0 {
            return bad(format!(
                "percent passing must not decrease with diameter: {p} follows {p0}"
            ));
        }
    }
    Ok(())
}

fn validate_table(rows: &[(f64, f64)]) -> Result<(), SampleError> {
    if rows.len() < 2 {
        return Err(SampleError::InvalidPsd(format!(
            "a sieve table needs at least 2 rows, got {}",
            rows.len()
        )));
    }
    for k in 1..=rows.len() {
        validate_rows_so_far(&rows[..k])?;
    }
    let (first, last) = (rows[0].1, rows[rows.len() - 1].1);
    if first != 0.0 || last != 100.0 {
        return Err(SampleError::InvalidPsd(format!(
            "a sieve table must start at 0 % passing and end at 100 % so that the sizes are bounded; it goes from {first} % to {last} %: add the sieve sizes where it reaches 0 and 100"
        )));
    }
    Ok(())
}

/// Standard normal CDF Φ(x) = (1 + erf(x/√2))/2, absolute error below 1e-15.
pub fn std_normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2))
}

/// erf by the everywhere-positive series `erf x = (2/√π) e^{−x²} Σ 2ⁿ x^{2n+1} / (2n+1)!!`
/// (Abramowitz & Stegun 7.1.6), which has no cancellation; |erf x| = 1 to double precision
/// beyond |x| = 6.
fn erf(x: f64) -> f64 {
    let z = x.abs();
    if z >= 6.0 {
        return x.signum();
    }
    let mut term = z;
    let mut sum = z;
    let mut n = 0.0;
    while term > sum * 1e-17 {
        n += 1.0;
        term *= 2.0 * z * z / (2.0 * n + 1.0);
        sum += term;
    }
    let r = 2.0 / std::f64::consts::PI.sqrt() * (-z * z).exp() * sum;
    r.min(1.0).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_cdf_known_values() {
        // Φ(1) = 0.8413447460685429, Φ(−1.96) = 0.024997895148220428, Φ(3) = 0.9986501019683699.
        assert!((std_normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-15);
        assert!((std_normal_cdf(-1.96) - 0.024_997_895_148_220_428).abs() < 1e-15);
        assert!((std_normal_cdf(3.0) - 0.998_650_101_968_369_9).abs() < 1e-15);
        assert_eq!(std_normal_cdf(0.0), 0.5);
    }

    #[test]
    fn analytical_moments_of_simple_forms() {
        let u = Psd::Uniform {
            dmin_m: 1.0,
            dmax_m: 3.0,
        };
        assert!((u.number_moment(1) - 2.0).abs() < 1e-15);
        // ⟨d²⟩ = (27 − 1)/(3·2) = 13/3.
        assert!((u.number_moment(2) - 13.0 / 3.0).abs() < 1e-14);
        // Uniform D50 by mass: (1 + 81)/2 = 41 → 41^¼.
        assert!((u.d50_by_mass() - 41f64.powf(0.25)).abs() < 1e-14);
        let b = Psd::Bidisperse {
            d_small_m: 1.0,
            d_large_m: 2.0,
            number_fraction_small: 0.5,
        };
        // Mass fraction of small = 1/(1 + 8) = 1/9.
        assert!((b.mass_fraction_passing(1.5) - 1.0 / 9.0).abs() < 1e-15);
        assert_eq!(b.d50_by_mass(), 2.0);
    }

    #[test]
    fn lognormal_untruncated_limit_and_mass_median() {
        // With ±3σ truncation the mean is e^{μ+σ²/2} up to the truncated tail (< 1 %).
        let l = Psd::Lognormal {
            median_m: 2e-4,
            sigma: 0.25,
        };
        let untruncated = 2e-4 * (0.5f64 * 0.0625).exp();
        assert!((l.number_moment(1) / untruncated - 1.0).abs() < 2e-3);
        // Hatch–Choate: the mass median is median·e^{3σ²} (truncation shifts it slightly).
        let hc = 2e-4 * (3.0f64 * 0.0625).exp();
        assert!((l.d50_by_mass() / hc - 1.0).abs() < 5e-3);
        assert!((l.mass_fraction_passing(l.d50_by_mass()) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn table_conversion_of_a_single_sieve_interval() {
        // One interval [1, 2] with all the mass: n(d) ∝ d⁻³, so
        // ⟨d⟩ = ∫d⁻² / ∫d⁻³ = (1 − 1/2) / ((1 − 1/4)/2) = 4/3.
        let t = Psd::Table {
            rows: vec![(1.0, 0.0), (2.0, 100.0)],
        };
        assert!((t.number_moment(1) - 4.0 / 3.0).abs() < 1e-14);
        assert_eq!(t.d50_by_mass(), 1.5);
        assert_eq!(t.min_diameter(), 1.0);
        assert_eq!(t.max_diameter(), 2.0);
    }

    #[test]
    fn csv_errors_name_file_and_line() {
        let e = Psd::parse_table_csv(
            "# c\ndiameter_mm,percent_passing_by_mass\n0.1,0\n0.2,x\n",
            "f.csv",
        )
        .unwrap_err();
        assert_eq!(
            e,
            SampleError::parse(
                "f.csv",
                4,
                "expected a number for the percent passing, found `x`"
            )
        );
        let e = Psd::parse_table_csv(
            "diameter_mm,percent_passing_by_mass\n0.2,0\n0.1,100\n",
            "g.csv",
        )
        .unwrap_err();
        assert!(matches!(e, SampleError::Parse { line: 3, .. }), "{e}");
        let e = Psd::parse_table_csv(
            "diameter_mm,percent_passing_by_mass\n0.1,0\n0.2,90\n",
            "h.csv",
        )
        .unwrap_err();
        assert!(e.to_string().contains("end at 100 %"), "{e}");
        let t = Psd::parse_table_csv(
            "diameter_um,percent_passing_by_mass\n1e2,0\n180,100\n",
            "j.csv",
        )
        .unwrap();
        assert_eq!(
            t,
            Psd::Table {
                rows: vec![(1e-4, 0.0), (1.8e-4, 100.0)]
            }
        );
        let e = Psd::parse_table_csv("size,percent\n0.1,0\n", "i.csv").unwrap_err();
        assert!(matches!(e, SampleError::Parse { line: 1, .. }), "{e}");
    }

    #[test]
    fn invalid_parameters_are_errors() {
        assert!(Psd::Mono { d_m: -1.0 }.validate().is_err());
        assert!(Psd::Uniform {
            dmin_m: 2.0,
            dmax_m: 1.0
        }
        .validate()
        .is_err());
        assert!(Psd::Bidisperse {
            d_small_m: 1.0,
            d_large_m: 2.0,
            number_fraction_small: 1.5
        }
        .validate()
        .is_err());
        assert!(Psd::Lognormal {
            median_m: 1.0,
            sigma: 0.0
        }
        .sample_diameters(3, 1)
        .is_err());
    }
}
