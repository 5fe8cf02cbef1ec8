//! LAMMPS data files and extended XYZ: hand-written `write_data`-style files with known
//! contents, bit-for-bit round trips, the triclinic box → H mapping, and clear errors.

use jam::engine::sample::{
    format_lammps_data, format_xyz, generate, parse_lammps_data, read_lammps_data,
    write_lammps_data, write_xyz, Packing, Psd, SampleError,
};
use jam::math::{Matrix, Vector};

/// As LAMMPS `write_data` writes it for atom_style sphere (units si), with a `Masses` section,
/// comments, the Velocities section before Atoms, atoms out of id order, image flags, a box
/// origin away from 0 and one atom outside the box.
const WITH_FLAGS_AND_VELOCITIES: &str = "\
LAMMPS data file via write_data, version 2 Aug 2023, timestep = 1000, units = si

3 atoms
1 atom types

-0.001 0.002 xlo xhi
0 0.003 ylo yhi
0.001 0.004 zlo zhi

Masses

1 1.0   # ignored for spheres

Velocities

2 0.5 -0.25 0.125 10 20 30
3 0 0 0 0 0 0
1 1e-3 2e-3 3e-3 0 0 0

Atoms # sphere

3 1 0.0002 2650 0.0015 0.0005 0.0035 0 0 1
1 1 0.0004 2500 0 0.001 0.002 -1 0 0
2 1 0.0003 2650 0.0025 0.0031 0.0015 0 1 0   # x, y beyond xhi, yhi: wrapped
";

#[test]
fn reads_a_write_data_file_with_image_flags_and_velocities() {
    let p = parse_lammps_data(WITH_FLAGS_AND_VELOCITIES, "hand.data").unwrap();
    // Cell: lx = 0.003, ly = 0.003, lz = 0.003, no tilt.
    assert_eq!(
        p.cell,
        Matrix::from_diagonal(&Vector::new(0.003, 0.003, 0.003))
    );
    // Ordered by id; radius = diameter / 2; density kept.
    assert_eq!(p.radii, vec![0.0002, 0.00015, 0.0001]);
    assert_eq!(p.density_kg_per_m3, vec![2500.0, 2650.0, 2650.0]);
    // Positions relative to the origin (-0.001, 0, 0.001).
    let expect = [
        Vector::new(0.001, 0.001, 0.001),
        Vector::new(0.0035 - 0.003, 0.0031 - 0.003, 0.0005),
        Vector::new(0.0025, 0.0005, 0.0025),
    ];
    for (got, want) in p.positions.iter().zip(&expect) {
        assert!((got - want).norm() < 1e-18, "{got:?} vs {want:?}");
    }
    let v = p.velocities.as_ref().unwrap();
    assert_eq!(v[0], Vector::new(1e-3, 2e-3, 3e-3));
    assert_eq!(v[1], Vector::new(0.5, -0.25, 0.125));
    assert_eq!(v[2], Vector::zeros());
    // The solid fraction the physicist would compute by hand.
    let vs: f64 = [0.0002f64, 0.00015, 0.0001]
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    assert!((p.solid_fraction() / (vs / 2.7e-8) - 1.0).abs() < 1e-12);
}

#[test]
fn reads_a_file_without_image_flags_or_velocities() {
    let text = "LAMMPS data file\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 2 ylo yhi\n0 3 zlo zhi\n\nAtoms # sphere\n\n1 1 0.2 1000 0.5 0.5 0.5\n2 1 0.4 1000 0.5 1.5 2.5\n";
    let p = parse_lammps_data(text, "plain.data").unwrap();
    assert!(p.velocities.is_none());
    assert_eq!(p.cell, Matrix::from_diagonal(&Vector::new(1.0, 2.0, 3.0)));
    assert_eq!(p.positions[1], Vector::new(0.5, 1.5, 2.5));
    assert_eq!(p.radii, vec![0.1, 0.2]);
}

#[test]
fn tilted_box_maps_to_h_and_wraps_through_the_tilt() {
    // a = (2,0,0), b = (0.5,3,0), c = (-0.4,0.6,4).
    let text = "tilted\n1 atoms\n0 2 xlo xhi\n0 3 ylo yhi\n0 4 zlo zhi\n0.5 -0.4 0.6 xy xz yz\nAtoms # sphere\n1 1 0.1 1000 1.7 3.5 0.2 0 0 0\n";
    let p = parse_lammps_data(text, "tilted.data").unwrap();
    let h = Matrix::new(2.0, 0.5, -0.4, 0.0, 3.0, 0.6, 0.0, 0.0, 4.0);
    assert_eq!(p.cell, h);
    // (1.7, 3.5, 0.2) lies beyond the b face: s_c = 0.2/4 = 0.05, s_b = (3.5 − 0.6·0.05)/3
    // = 1.157; minus b it is (1.2, 0.5, 0.2), whose fractional coordinates are in [0, 1).
    assert!(
        (p.positions[0] - Vector::new(1.2, 0.5, 0.2)).norm() < 1e-14,
        "{:?}",
        p.positions[0]
    );
    let s = h.try_inverse().unwrap() * p.positions[0];
    assert!(s.iter().all(|&c| (0.0..1.0).contains(&c)));
}

/// Written by the Debian LAMMPS (29 Sep 2021) `write_data` after 500 steps of a compressed,
/// sheared (xy) cell of 6 spheres; LAMMPS printed `phi=0.050328576093977298 xy=0.00052000000000000006
/// lx=0.00396` for it (bench/lammps: hand-placed input, `fix deform ... remap x`).
const REAL_LAMMPS_WRITE_DATA: &str = "\
LAMMPS data file via write_data, version 29 Sep 2021, timestep = 500

6 atoms
1 atom types

2e-05 0.00398 xlo xhi
2e-05 0.00398 ylo yhi
2e-05 0.00398 zlo zhi
0.0005200000000000001 0 0 xy xz yz

Atoms # sphere

1 1 0.001 2650 0.0005678736624781552 0.0005149999999999998 0.0005398743312391056 0 0 0
2 1 0.001 2650 0.002102932100880429 0.0005145026750436335 0.0005398743312391056 0 0 0
3 1 0.0008 2650 0.0008753655392825493 0.0019990053500873696 0.0010348743312390489 0 0 0
4 1 0.0012 2650 0.0028076739776846673 0.002196508025130949 0.0029158743312391548 0 0 0
5 1 0.001 2650 0.00375498241608699 0.0031860107001745294 0.0002428743312390917 0 0 0
6 1 0.0009000000000000001 2650 0.0015236658544891086 0.002492513375218107 0.003311874331239157 0 0 0

Velocities

1 0.01 0 0.005 0 0 0
2 0.02 -0.02 0.005 0 0 0
3 0.03 -0.04 0.005 0 0 0
4 0.04 -0.06 0.005 0 0 0
5 0.05 -0.08 0.005 0 0 0
6 0.06 -0.1 0.005 0 0 0
";

#[test]
fn reads_what_lammps_write_data_wrote() {
    let p = parse_lammps_data(REAL_LAMMPS_WRITE_DATA, "lammps-2021.data").unwrap();
    assert_eq!(p.radii.len(), 6);
    let h = Matrix::new(0.00396, 0.00052, 0.0, 0.0, 0.00396, 0.0, 0.0, 0.0, 0.00396);
    assert!((p.cell - h).abs().max() < 1e-18, "{}", p.cell);
    // LAMMPS's own solid fraction of the same state.
    assert!((p.solid_fraction() / 0.050_328_576_093_977_3 - 1.0).abs() < 1e-14);
    assert_eq!(p.radii[3], 0.0006);
    assert_eq!(
        p.velocities.as_ref().unwrap()[5],
        Vector::new(0.06, -0.1, 0.005)
    );
    // Positions relative to the origin (2e-5, 2e-5, 2e-5), inside the tilted cell.
    let h_inv = p.cell.try_inverse().unwrap();
    for x in &p.positions {
        let s = h_inv * x;
        assert!(s.iter().all(|&c| (0.0..1.0).contains(&c)), "{s}");
    }
    let x0 = Vector::new(
        0.0005678736624781552,
        0.0005149999999999998,
        0.0005398743312391056,
    ) - Vector::new(2e-5, 2e-5, 2e-5);
    assert!((p.positions[0] - x0).norm() < 1e-19);
}

fn bits(p: &Packing) -> Vec<u64> {
    let mut b: Vec<u64> = p.cell.iter().map(|v| v.to_bits()).collect();
    for x in &p.positions {
        b.extend(x.iter().map(|v| v.to_bits()));
    }
    b.extend(p.radii.iter().map(|v| v.to_bits()));
    b.extend(p.density_kg_per_m3.iter().map(|v| v.to_bits()));
    if let Some(v) = &p.velocities {
        for x in v {
            b.extend(x.iter().map(|v| v.to_bits()));
        }
    }
    b
}

#[test]
fn write_then_read_is_bit_for_bit_identical() {
    let psd = Psd::Lognormal {
        median_m: 2e-4,
        sigma: 0.3,
    };
    let mut p = generate(300, &psd, 2650.0, 0.5, 4).unwrap();
    // Awkward numbers for the formatter: velocities with long mantissas and tiny magnitudes.
    p.velocities = Some(
        (0..300)
            .map(|k| {
                Vector::new(
                    1.0 / (k as f64 + 3.0),
                    -1e-300 * k as f64,
                    std::f64::consts::PI,
                )
            })
            .collect(),
    );
    let dir = std::env::temp_dir().join(format!(
        "jam-engine-sample_lammps-sample-lammps-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("round.data");
    write_lammps_data(&p, &path).unwrap();
    let q = read_lammps_data(&path).unwrap();
    assert_eq!(bits(&p), bits(&q));
    assert_eq!(p, q);

    // A tilted cell (simple shear state) too.
    let mut t = p.clone();
    t.cell[(0, 2)] = 0.3 * t.cell[(2, 2)];
    t.positions = t
        .positions
        .iter()
        .map(|x| Vector::new(x[0] + 0.3 * x[2], x[1], x[2]))
        .collect();
    let text = format_lammps_data(&t).unwrap();
    assert!(text.contains(" xy xz yz"));
    let u = parse_lammps_data(&text, "tilted-round.data").unwrap();
    assert_eq!(bits(&t), bits(&u));

    // No velocities stays none.
    p.velocities = None;
    let w = parse_lammps_data(&format_lammps_data(&p).unwrap(), "nov.data").unwrap();
    assert!(w.velocities.is_none());
    assert_eq!(bits(&p), bits(&w));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn errors_name_file_line_and_expectation() {
    let count = WITH_FLAGS_AND_VELOCITIES.replace("3 atoms", "4 atoms");
    let e = parse_lammps_data(&count, "count.data").unwrap_err();
    assert!(e.to_string().contains("the header says 4 atoms"), "{e}");
    let dup = WITH_FLAGS_AND_VELOCITIES.replace("3 1 0.0002", "1 1 0.0002");
    let e = parse_lammps_data(&dup, "dup.data").unwrap_err();
    assert!(e.to_string().contains("atom id 1 appears twice"), "{e}");
    let lj = WITH_FLAGS_AND_VELOCITIES.replace("units = si", "units = lj");
    let e = parse_lammps_data(&lj, "lj.data").unwrap_err();
    assert!(matches!(&e, SampleError::Parse { line: 1, .. }), "{e}");
    let bad = WITH_FLAGS_AND_VELOCITIES.replace("0.0015 0.0005 0.0035", "0.0015 zero 0.0035");
    let e = parse_lammps_data(&bad, "bad.data").unwrap_err();
    assert_eq!(
        e.to_string(),
        "bad.data:22: expected a number for y, found `zero`"
    );
    let missing = read_lammps_data(std::path::Path::new("/nonexistent/x.data")).unwrap_err();
    assert!(matches!(missing, SampleError::Io { .. }));
    let v = WITH_FLAGS_AND_VELOCITIES.replace("3 0 0 0 0 0 0\n", "");
    let e = parse_lammps_data(&v, "vel.data").unwrap_err();
    assert!(
        e.to_string()
            .contains("Velocities section has 2 lines for 3 atoms"),
        "{e}"
    );
}

#[test]
fn a_cell_lammps_cannot_hold_is_refused() {
    let mut p = parse_lammps_data(WITH_FLAGS_AND_VELOCITIES, "hand.data").unwrap();
    p.cell[(1, 0)] = 1e-4;
    assert!(matches!(
        format_lammps_data(&p),
        Err(SampleError::Unrepresentable(_))
    ));
}

#[test]
fn extended_xyz_has_the_ovito_header_and_one_line_per_particle() {
    let p = parse_lammps_data(WITH_FLAGS_AND_VELOCITIES, "hand.data").unwrap();
    let text = format_xyz(&p);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2 + 3);
    assert_eq!(lines[0], "3");
    assert!(
        lines[1].starts_with("Lattice=\"0.003 0 0 0 0.003 0 0 0 0.003\" "),
        "{}",
        lines[1]
    );
    assert!(lines[1].contains("Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3"));
    assert!(lines[1].contains("pbc=\"T T T\""));
    // Every particle line: species + 3 + 1 + 3 numbers, equal to the packing's.
    for (k, line) in lines[2..].iter().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(f.len(), 8);
        let num: Vec<f64> = f[1..].iter().map(|t| t.parse().unwrap()).collect();
        assert_eq!(&num[..3], p.positions[k].as_slice());
        assert_eq!(num[3], p.radii[k]);
        assert_eq!(&num[4..], p.velocities.as_ref().unwrap()[k].as_slice());
    }
    // Tilted lattice lists the cell vectors (columns of H) in order.
    let mut t = p.clone();
    t.cell[(0, 1)] = 0.001;
    let l1 = format_xyz(&t).lines().nth(1).unwrap().to_string();
    assert!(
        l1.starts_with("Lattice=\"0.003 0 0 0.001 0.003 0 0 0 0.003\""),
        "{l1}"
    );
    let dir = std::env::temp_dir().join(format!(
        "jam-engine-sample_lammps-sample-xyz-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    write_xyz(&p, &dir.join("p.xyz")).unwrap();
    assert_eq!(std::fs::read_to_string(dir.join("p.xyz")).unwrap(), text);
    std::fs::remove_dir_all(&dir).ok();
}

/// Bench helper (ignored): writes a Toyoura packing for the LAMMPS bench (`bench/lammps/run-small.sh`).
/// `JAM_BENCH_DATA=path JAM_BENCH_N=2000 cargo test --test engine write_bench_packing -- --ignored`
#[test]
#[ignore]
fn write_bench_packing() {
    let path = std::env::var("JAM_BENCH_DATA").expect("set JAM_BENCH_DATA to the output path");
    let n: usize = std::env::var("JAM_BENCH_N")
        .map(|s| s.parse().unwrap())
        .unwrap_or(2000);
    let psd = Psd::from_table_csv(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/data/toyoura_psd.csv"
    )))
    .unwrap();
    let p = generate(n, &psd, 2650.0, 0.5, 1).unwrap();
    write_lammps_data(&p, std::path::Path::new(&path)).unwrap();
    assert_eq!(read_lammps_data(std::path::Path::new(&path)).unwrap(), p);
}

/// Bench helper (ignored): reads back what LAMMPS `write_data` wrote (`JAM_BENCH_READ=path`), prints φ.
#[test]
#[ignore]
fn read_lammps_output() {
    let path = std::env::var("JAM_BENCH_READ").expect("set JAM_BENCH_READ to a LAMMPS data file");
    let p = read_lammps_data(std::path::Path::new(&path)).unwrap();
    assert!(!p.radii.is_empty() && p.solid_fraction() > 0.0 && p.solid_fraction() < 0.74);
    println!(
        "jam read {} atoms, phi = {:.6}, velocities: {}",
        p.radii.len(),
        p.solid_fraction(),
        p.velocities.is_some()
    );
}

mod round_trip_property {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Any packing in any LAMMPS-representable (upper-triangular) cell survives
        /// write → read bit for bit.
        #[test]
        fn any_packing_round_trips(
            diag in prop::array::uniform3(1e-6f64..10.0),
            tilt in prop::array::uniform3(-0.5f64..0.5),
            pts in prop::collection::vec((prop::array::uniform3(0.0f64..1.0), 1e-9f64..1e-2, 1.0f64..1e4), 1..40),
            with_v in any::<bool>(),
        ) {
            let cell = Matrix::new(
                diag[0], tilt[0] * diag[1], tilt[1] * diag[2],
                0.0, diag[1], tilt[2] * diag[2],
                0.0, 0.0, diag[2],
            );
            let p = Packing {
                cell,
                positions: pts.iter().map(|(s, _, _)| cell * Vector::new(s[0], s[1], s[2])).collect(),
                radii: pts.iter().map(|(_, r, _)| *r).collect(),
                density_kg_per_m3: pts.iter().map(|(_, _, d)| *d).collect(),
                velocities: with_v.then(|| pts.iter().map(|(s, r, _)| Vector::new(s[0] - 0.5, *r, -s[2])).collect()),
            };
            let q = parse_lammps_data(&format_lammps_data(&p).unwrap(), "prop.data").unwrap();
            prop_assert_eq!(bits(&p), bits(&q));
        }
    }
}
