//! The profiling workload of the bench binaries: a cached Toyoura packing, the contact law and
//! run parameters of the profiles, and the same workload as LAMMPS input.
//!
//! Owns: the workload's numbers and its cache files under the workspace's `target/`.
//! May not touch: the engine beyond its public API and bench hooks.

use jam::engine::sample::{generate, read_lammps_data, write_lammps_data, Packing, Psd};
use jam::engine::{Damping, Engine, EngineParams, Material, TimeStep};

/// The Toyoura grading of the repository (`experiments/data/toyoura_psd.csv`), for examples
/// and benchmarks.
pub fn toyoura_psd() -> Result<Psd, Box<dyn std::error::Error>> {
    Ok(Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../experiments/data/toyoura_psd.csv"
    )))?)
}

/// `n` Toyoura spheres (ρ = 2650 kg/m³) generated at φ0 = 0.62 with seed 2, cached as a LAMMPS
/// data file in `target/step_profile_{n}.data` so that a profile or a memory measurement is of
/// the steps, not of the generator.
pub fn cached_toyoura_packing(n: usize) -> Result<Packing, Box<dyn std::error::Error>> {
    cached_toyoura_packing_at(n, 0.62)
}

/// [`cached_toyoura_packing`] generated at solid fraction `phi0` (cached per φ0 other than
/// 0.62 as `target/step_profile_{n}_{phi0}.data`).
pub fn cached_toyoura_packing_at(
    n: usize,
    phi0: f64,
) -> Result<Packing, Box<dyn std::error::Error>> {
    let cache = cached_toyoura_packing_path(n, phi0);
    if let Ok(p) = read_lammps_data(&cache) {
        return Ok(p);
    }
    let p = generate(n, &toyoura_psd()?, 2650.0, phi0, 2)?;
    write_lammps_data(&p, &cache)?;
    Ok(p)
}

/// Where [`cached_toyoura_packing_at`] keeps its LAMMPS data file.
pub fn cached_toyoura_packing_path(n: usize, phi0: f64) -> std::path::PathBuf {
    let name = if phi0 == 0.62 {
        format!("step_profile_{n}.data")
    } else {
        format!("step_profile_{n}_{phi0}.data")
    };
    std::path::PathBuf::from(format!("{}/../target/{name}", env!("CARGO_MANIFEST_DIR")))
}

/// Strain per step of the profiling workloads (the `step_profile` binary): volumetric per axis
/// in the isotropic compression, axial in the constant-volume triaxial one.
pub const PROFILE_STRAIN_PER_STEP: f64 = 1e-6;

/// The LAMMPS input of a profiling workload (`step_profile --lammps-input`, read by
/// `bench/instructions-vs-lammps.sh`): the packing in `data_file`, run by `e` (an engine of
/// [`profile_setup`] made from it), for `steps` steps of isotropic compression or, with
/// `shear`, constant-volume triaxial compression, at [`PROFILE_STRAIN_PER_STEP`], a thermo line
/// of the pair pressure every 100 steps.
///
/// LAMMPS's dashpot is per unit effective mass (`c = m_eff γ_n`), jam's a fraction ζ of each
/// pair's critical value (`c = 2 ζ sqrt(m_eff k_n)`): γ_n is jam's for two spheres of the
/// median mass, `γ_n = 2 ζ sqrt(k_n / m_eff)`, `m_eff = m_50 / 2`. The instruction count does
/// not depend on it; the pressures of the two runs then differ slightly.
pub fn profile_lammps_input(e: &Engine, data_file: &str, shear: bool, steps: u64) -> String {
    let mut masses = e.masses_kg().to_vec();
    masses.sort_by(f64::total_cmp);
    let m_eff_kg = masses.get(masses.len() / 2).copied().unwrap_or(0.0) / 2.0;
    let material = e.material();
    let model = crate::lammps_compare::LammpsModel {
        kn_n_per_m: material.kn_n_per_m,
        kt_n_per_m: material.ks_n_per_m,
        gamma_n_per_s: e
            .params()
            .damping
            .contact_dashpot(m_eff_kg, material.kn_n_per_m)
            / m_eff_kg,
        friction: material.friction,
        skin_m: e.skin_m(),
        dt_s: e.dt_s(),
    };
    let rate = -PROFILE_STRAIN_PER_STEP / e.dt_s();
    let deform = if shear {
        format!("fix load all deform 1 x volume y volume z trate {rate:e} remap x")
    } else {
        format!("fix load all deform 1 x trate {rate:e} y trate {rate:e} z trate {rate:e} remap x")
    };
    format!(
        "# jam step_profile, written by jam_bench::workload::profile_lammps_input
{head}compute pp all pressure NULL pair
thermo_style custom step c_pp
thermo 100
{deform}
run {steps}
",
        head = model.input_head(data_file)
    )
}

/// The contact law and run parameters of the profiling examples and benchmarks: kn = 1e5 N/m,
/// ks = kn/2, μ = 0.25, Δt = 0.1 sqrt(m_min/kn), normal dashpot ζ = 0.3.
pub fn profile_setup() -> (Material, EngineParams) {
    let material = Material {
        kn_n_per_m: 1e5,
        ks_n_per_m: 0.5e5,
        friction: 0.25,
    };
    let params = EngineParams {
        time_step: TimeStep::Auto(0.1),
        damping: Damping {
            contact_viscous_ratio: 0.3,
            ..Damping::default()
        },
        ..EngineParams::default()
    };
    (material, params)
}

#[cfg(test)]
mod tests {
    use super::*;
    use jam::engine::testing::random_gas;

    /// The LAMMPS input of a profiling workload gives LAMMPS jam's Δt and skin, and a dashpot
    /// rate γ_n whose damping ratio for two median-mass spheres, `γ_n / 2 sqrt(k_n / m_eff)`, is
    /// jam's ζ = 0.3; the deformation rate is 1e-6 strain per step.
    #[test]
    fn profile_lammps_input_carries_the_engines_law_and_step() {
        let packing = random_gas(200, 0.3, 1e-3, 0.2, 2650.0, 7).unwrap();
        let (material, params) = profile_setup();
        let e = Engine::new(&packing, material, params).unwrap();
        let text = profile_lammps_input(&e, "p.data", true, 50);
        let words = |prefix: &str| -> Vec<f64> {
            let line = text.lines().find(|l| l.starts_with(prefix)).unwrap();
            line[prefix.len()..]
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect()
        };
        let pair = words("pair_style gran/hooke/history");
        assert_eq!(pair[0], 1e5);
        assert_eq!(pair[1], 0.5e5);
        let mut m: Vec<f64> = packing
            .radii
            .iter()
            .map(|r| 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .collect();
        m.sort_by(f64::total_cmp);
        let m_eff = m[100] / 2.0;
        let zeta = pair[2] / (2.0 * (1e5 / m_eff).sqrt());
        assert!((zeta - 0.3).abs() < 1e-12, "zeta = {zeta}");
        assert_eq!(pair[4], 0.25);
        assert_eq!(words("timestep")[0], e.dt_s());
        assert_eq!(words("neighbor")[0], e.skin_m());
        let rate = words("fix load all deform 1 x volume y volume z trate")[0];
        assert!((rate * e.dt_s() + 1e-6).abs() < 1e-18, "rate = {rate}");
        assert!(text.contains("read_data p.data\n") && text.ends_with("run 50\n"));
    }
}
