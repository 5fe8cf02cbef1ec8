//! Sweeps: turning one experiment into a grid of runs, and command-line overrides.
//!
//! Owns: [`Overrides`] and the expansion of sweep groups into run points (Cartesian product in
//! written order, the first axis varying slowest; `zip` groups pair their lists). May not
//! touch: the meaning of a value (the compiler evaluates each run's values).

/// Values given on the command line, applied on top of a `.jam` file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--set key=value`: replaces the value of a `let` variable or a `sample`/`material` key;
    /// a key that the file sweeps is no longer swept.
    pub set: Vec<(String, String)>,
    /// `--sweep key=list`: adds a sweep axis (a Cartesian factor), or replaces the file's axis
    /// of the same key.
    pub sweep: Vec<(String, String)>,
}

impl Overrides {
    /// Parses `key=value` as given to `--set` or `--sweep`.
    pub fn split_pair(text: &str) -> Result<(String, String), String> {
        match text.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => {
                Ok((k.trim().to_string(), v.trim().to_string()))
            }
            _ => Err(format!(
                "'{text}' is not of the form key=value (for example friction=0.1)"
            )),
        }
    }
}

/// One swept value of a run, read back from the run's id (`friction=0.25,q_cyc=10kPa,seed=3`).
#[derive(Clone, Debug, PartialEq)]
pub struct SweptValue {
    /// The swept key (`friction`, `q_cyc`, `seed`).
    pub key: String,
    /// The value as the id writes it (spaces removed, `/` of a unit written `_`).
    pub text: String,
    /// The written number, times π when written with `pi` (`10pi` → 31.4…), in the written unit.
    pub number: Option<f64>,
    /// The written unit (`kPa`, `m/s`), if any.
    pub unit: Option<String>,
    /// The value in SI units (`10kPa` → 1e4).
    pub si: Option<f64>,
}

/// The swept values a run id names, in order; empty for `base`. A value that is not a number
/// with a known unit keeps only its text.
pub fn swept_values(run_id: &str) -> Vec<SweptValue> {
    if run_id == "base" {
        return Vec::new();
    }
    run_id
        .split(',')
        .filter_map(|part| part.split_once('='))
        .map(|(key, text)| {
            let parsed = read_quantity(text);
            SweptValue {
                key: key.to_string(),
                text: text.to_string(),
                number: parsed.as_ref().map(|q| q.0),
                unit: parsed.as_ref().and_then(|q| q.1.clone()),
                si: parsed.map(|q| q.2),
            }
        })
        .collect()
}

/// `number [pi] [unit]` written without spaces → (written number × π?, unit, SI value).
fn read_quantity(text: &str) -> Option<(f64, Option<String>, f64)> {
    let bytes = text.as_bytes();
    let mut end = 0;
    let mut seen_exp = false;
    while end < bytes.len() {
        let c = bytes[end] as char;
        let sign_ok =
            (c == '-' || c == '+') && (end == 0 || matches!(bytes[end - 1] as char, 'e' | 'E'));
        let exp_ok = (c == 'e' || c == 'E')
            && !seen_exp
            && end > 0
            && bytes.get(end + 1).is_some_and(|n| {
                n.is_ascii_digit()
                    || ((*n == b'-' || *n == b'+')
                        && bytes.get(end + 2).is_some_and(u8::is_ascii_digit))
            });
        if c.is_ascii_digit() || c == '.' || sign_ok || exp_ok {
            seen_exp |= exp_ok;
            end += 1;
        } else {
            break;
        }
    }
    let (number, mut rest) = text.split_at(end);
    if number.is_empty() {
        return None;
    }
    let pi = rest.starts_with("pi");
    if pi {
        rest = &rest[2..];
    }
    let unit = (!rest.is_empty()).then(|| rest.replace('_', "/"));
    let (si, _) = crate::lang::units::to_si(number, pi, unit.as_deref()).ok()?;
    let written: f64 = number.parse().ok()?;
    let written = if pi {
        written * std::f64::consts::PI
    } else {
        written
    };
    Some((written, unit, si))
}

/// The points of a sweep: `groups[g][a][i]` is value i of axis a of group g; a group with
/// more than one axis is zipped (all its axes have the same length). Returns, for each point,
/// the index of the value taken on every axis (flattened in group, axis order).
pub fn expand(group_lengths: &[(usize, usize)]) -> Vec<Vec<usize>> {
    // group_lengths: (number of axes, length) per group.
    let mut points: Vec<Vec<usize>> = vec![Vec::new()];
    for &(axes, len) in group_lengths {
        let mut next = Vec::with_capacity(points.len() * len);
        for p in &points {
            for i in 0..len {
                let mut q = p.clone();
                q.extend(std::iter::repeat_n(i, axes));
                next.push(q);
            }
        }
        points = next;
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cartesian_product_in_written_order_first_axis_slowest() {
        // 4 × 4 × 2 = 32 points, as in the spec's sweep example.
        let p = expand(&[(1, 4), (1, 4), (1, 2)]);
        assert_eq!(p.len(), 32);
        assert_eq!(p[0], vec![0, 0, 0]);
        assert_eq!(p[1], vec![0, 0, 1]);
        assert_eq!(p[2], vec![0, 1, 0]);
        assert_eq!(p[31], vec![3, 3, 1]);
    }

    #[test]
    fn zip_groups_pair_values() {
        let p = expand(&[(2, 3)]);
        assert_eq!(p, vec![vec![0, 0], vec![1, 1], vec![2, 2]]);
        assert_eq!(expand(&[]), vec![Vec::<usize>::new()]);
    }

    #[test]
    fn override_pairs() {
        assert_eq!(
            Overrides::split_pair("friction=0.1").unwrap(),
            ("friction".to_string(), "0.1".to_string())
        );
        assert!(Overrides::split_pair("friction").is_err());
        assert!(Overrides::split_pair("=1").is_err());
    }

    #[test]
    fn run_ids_read_back_as_swept_values_in_si() {
        let v = swept_values("friction=0.25,q_cyc=10kPa,rate=0.5_s,omega=10pi,seed=3");
        let keys: Vec<&str> = v.iter().map(|s| s.key.as_str()).collect();
        assert_eq!(keys, ["friction", "q_cyc", "rate", "omega", "seed"]);
        assert_eq!(v[0].si, Some(0.25));
        assert_eq!(v[1].si, Some(1e4));
        assert_eq!(v[1].number, Some(10.0));
        assert_eq!(v[1].unit.as_deref(), Some("kPa"));
        assert_eq!((v[2].unit.as_deref(), v[2].si), (Some("/s"), Some(0.5)));
        assert_eq!(v[3].si, Some(10.0 * std::f64::consts::PI));
        assert_eq!(v[4].si, Some(3.0));
        assert!(swept_values("base").is_empty());
        let odd = swept_values("psd=table");
        assert_eq!((odd[0].text.as_str(), odd[0].si), ("table", None));
        assert_eq!(swept_values("kn=6.67e7N_m")[0].si, Some(6.67e7));
    }
}
