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
}
