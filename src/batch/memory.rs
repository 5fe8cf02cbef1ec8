//! Memory a run needs, estimated from its number of spheres N before anything is allocated,
//! and the check against what the machine has available (`MemAvailable` of `/proc/meminfo`).
//!
//! The estimate is `FIXED_BYTES + N × BYTES_PER_PARTICLE`. The per-sphere figure covers the
//! particle arrays (positions, velocities, forces, radii, masses), the cell list, and the
//! contact store at a dense packing's coordination (about 6 to 7 contacts per sphere, 12
//! neighbour pairs, each with its tangential spring), with a margin: the peak resident size of
//! `jam run` generating 20 000 spheres up to φ ≈ 0.64 was 22.9 MB, about 1.1 kB a sphere with
//! everything fixed included.
//!
//! Owns: the estimate and the check. May not touch: the engine (it reads only the plan).

use super::estimate::sample_size;
use super::PlannedRun;

/// Resident bytes per sphere of a running engine, contact store included (with a margin of
/// about 1.5 over the measured growth).
pub const BYTES_PER_PARTICLE: f64 = 1500.0;
/// Resident bytes of a run whatever its size: the binary, thread stacks, the series buffer.
pub const FIXED_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// The estimated resident size of a run of `particles` spheres (bytes).
pub fn estimate_bytes(particles: f64) -> f64 {
    FIXED_BYTES + particles * BYTES_PER_PARTICLE
}

/// N of every run of a plan, in its order: its own sample's, or its producer's for a run that
/// starts from a save; `None` where it is known only once a file is read (a LAMMPS file).
pub fn plan_particles(plan: &[PlannedRun]) -> Vec<Option<f64>> {
    let mut out: Vec<Option<f64>> = Vec::with_capacity(plan.len());
    for r in plan {
        let n = sample_size(&r.run).map(|s| s.particles).or_else(|| {
            let dep = r.run.depends_on.as_ref()?;
            let stem = crate::run::experiment_stem(&dep.file);
            plan.iter()
                .zip(&out)
                .find(|(p, _)| p.experiment == stem && p.run.id == dep.run_id)
                .and_then(|(_, n)| *n)
        });
        out.push(n);
    }
    out
}

/// `MemAvailable` of `/proc/meminfo` (bytes); `None` where there is none (not Linux).
pub fn available_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

fn parse_mem_available(meminfo: &str) -> Option<f64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Bytes as `1.2 GiB`, `340 MiB`.
pub fn describe_bytes(bytes: f64) -> String {
    const GIB: f64 = 1024.0 * 1024.0 * 1024.0;
    if bytes >= GIB {
        format!("{:.1} GiB", bytes / GIB)
    } else {
        format!("{:.0} MiB", bytes / (1024.0 * 1024.0))
    }
}

/// `Err` with the estimate and the memory available when a run of `particles` spheres would
/// not fit in `available` bytes.
pub fn check_fits(particles: f64, available: Option<f64>) -> Result<(), String> {
    let need = estimate_bytes(particles);
    match available {
        Some(have) if need > have => Err(format!(
            "{particles:.0} spheres need about {} of memory (an estimate: \
             {BYTES_PER_PARTICLE:.0} bytes per sphere, contacts included), but this machine has {} available (MemAvailable); use fewer \
             particles or a machine with more memory",
            describe_bytes(need),
            describe_bytes(have)
        )),
        _ => Ok(()),
    }
}

/// `~1.2 GiB (N = 300000)` for the dry run, with the memory available.
pub fn describe_n(particles: f64) -> String {
    let have = available_bytes()
        .map(|a| format!(", {} available", describe_bytes(a)))
        .unwrap_or_default();
    format!(
        "~{} (N = {particles:.0}{have})",
        describe_bytes(estimate_bytes(particles))
    )
}

/// Every run of `plan` that would not fit in the memory available, one line each; `Ok` when
/// all fit (or the sizes or the memory are unknown).
pub fn check_plan(plan: &[PlannedRun]) -> Result<(), String> {
    let available = available_bytes();
    let mut lines = String::new();
    for (r, n) in plan.iter().zip(plan_particles(plan)) {
        if let Some(Err(e)) = n.map(|n| check_fits(n, available)) {
            lines.push_str(&format!("error: {}/{}: {e}\n", r.experiment, r.run.id));
        }
    }
    if lines.is_empty() {
        Ok(())
    } else {
        Err(lines + "nothing was run\n")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mem_available_is_read_in_kib() {
        let text = "MemTotal:       32000000 kB\nMemFree:  100 kB\nMemAvailable:   2048 kB\n";
        assert_eq!(parse_mem_available(text), Some(2048.0 * 1024.0));
        assert_eq!(parse_mem_available("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn a_run_that_does_not_fit_is_refused_with_both_figures() {
        // 1e8 spheres: far beyond 16 GiB.
        let e = check_fits(1e8, Some(16.0 * 1024.0 * 1024.0 * 1024.0)).unwrap_err();
        let need = describe_bytes(estimate_bytes(1e8));
        assert!(e.contains(&need) && e.contains("16.0 GiB available"), "{e}");
        assert!(check_fits(300.0, Some(16.0 * 1024.0 * 1024.0 * 1024.0)).is_ok());
        assert!(check_fits(1e8, None).is_ok());
    }
}
