//! The export formats on a hand-built triclinic cell of four particles at known positions,
//! read back with jam's LAMMPS reader and with minimal readers of the other formats written
//! from their specifications (extended XYZ: `Lattice` is the three cell vectors in order).

use super::*;
use crate::engine::sample::parse_lammps_data;
use crate::math::{Matrix, Vector};
use crate::output::frame::ContactRow;

/// H upper triangular with all three tilts (a = (2, 0, 0) mm, b = (0.3, 1.5, 0) mm,
/// c = (−0.2, 0.1, 1) mm), four spheres inside it.
fn frame() -> Frame {
    let mm = 1e-3;
    let cell = Matrix::new(2.0, 0.3, -0.2, 0.0, 1.5, 0.1, 0.0, 0.0, 1.0) * mm;
    let wrapped = vec![
        Vector::new(0.1, 0.2, 0.3) * mm,
        Vector::new(1.9, 1.4, 0.9) * mm,
        Vector::new(1.0, 0.75, 0.5) * mm,
        Vector::new(0.5, 1.0, 0.125) * mm,
    ];
    let mut fr = Frame::empty(3, 1200, 2.5e-3, 1, cell, 4);
    // Particle 1 has crossed the cell once along a: its unwrapped centre is x + a.
    let mut position = wrapped.clone();
    position[1] += cell.column(0).into_owned();
    fr.position = Some(position);
    fr.wrapped = Some(wrapped);
    fr.radius = Some(vec![0.1 * mm, 0.14 * mm, 0.1 * mm, 0.14 * mm]);
    let rho = 2650.0;
    let m = |r: f64| rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    fr.mass = Some(fr.radius.as_ref().unwrap().iter().map(|&r| m(r)).collect());
    fr.velocity = Some(vec![Vector::new(1e-3, -2e-3, 0.0); 4]);
    fr.spin = Some(vec![Vector::new(0.0, 0.0, 5.0); 4]);
    fr.force = Some(vec![Vector::new(1e-2, 0.0, -1e-2); 4]);
    fr.contacts = Some(vec![1, 1, 0, 0]);
    fr.rattler = Some(vec![true, true, true, true]);
    fr.network = Some(vec![ContactRow {
        i: 0,
        j: 1,
        branch: Vector::new(-0.2, -0.2, 0.0) * mm,
        fn_n: 3.0,
        ft_n: Vector::new(0.0, 0.0, 4.0),
        sliding: true,
    }]);
    fr
}

#[test]
fn lammps_data_reads_back_bit_for_bit_through_jams_reader() {
    let fr = frame();
    let text = lammps_data::format_frame(&fr).unwrap();
    assert!(text.contains("0.0003 -0.0002 0.0001 xy xz yz"), "{text}");
    let p = parse_lammps_data(&text, "export.data").unwrap();
    assert_eq!(p.cell, fr.cell);
    assert_eq!(&p.positions, fr.wrapped.as_ref().unwrap());
    assert_eq!(&p.radii, fr.radius.as_ref().unwrap());
    assert_eq!(p.velocities.as_ref(), fr.velocity.as_ref());
    for rho in &p.density_kg_per_m3 {
        assert!((rho - 2650.0).abs() < 1e-9, "{rho}");
    }
}

#[test]
fn lammps_data_needs_radii_masses_and_an_upper_triangular_cell() {
    let mut fr = frame();
    fr.mass = None;
    let e = lammps_data::format_frame(&fr).unwrap_err().to_string();
    assert!(e.contains("`mass`"), "{e}");
    let mut fr = frame();
    fr.cell[(2, 0)] = 1e-5;
    assert!(lammps_data::format_frame(&fr).is_err());
    assert!(lammps_dump::format_frame(&fr).is_err());
}

/// The extended-XYZ reader of the spec: the `Lattice` numbers and the named columns.
fn read_xyz(text: &str) -> (usize, [f64; 9], Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let n: usize = lines.next().unwrap().trim().parse().unwrap();
    let comment = lines.next().unwrap();
    let lat = comment.split("Lattice=\"").nth(1).unwrap();
    let lat: Vec<f64> = lat
        .split('"')
        .next()
        .unwrap()
        .split(' ')
        .map(|t| t.parse().unwrap())
        .collect();
    let props = comment
        .split("Properties=")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    let props: Vec<String> = props.split(':').map(str::to_string).collect();
    let rows = lines
        .take(n)
        .map(|l| l.split(' ').map(str::to_string).collect())
        .collect();
    (n, lat.try_into().unwrap(), props, rows)
}

#[test]
fn xyz_has_the_cell_vectors_and_every_column_at_full_precision() {
    let fr = frame();
    let (n, lat, props, rows) = read_xyz(&xyz::format_frame(&fr).unwrap());
    assert_eq!(n, 4);
    // a, b, c: the columns of H.
    let h = fr.cell;
    assert_eq!(
        lat,
        [
            h[(0, 0)],
            0.0,
            0.0,
            h[(0, 1)],
            h[(1, 1)],
            0.0,
            h[(0, 2)],
            h[(1, 2)],
            h[(2, 2)]
        ]
    );
    assert_eq!(
        props.join(":"),
        "species:S:1:pos:R:3:radius:R:1:mass:R:1:unwrapped:R:3:velo:R:3:omega:R:3:force:R:3:contacts:I:1:rattler:L:1"
    );
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), 1 + 3 + 1 + 1 + 3 * 4 + 2);
        let x = fr.wrapped.as_ref().unwrap()[k];
        assert_eq!(
            [num(&row[1]), num(&row[2]), num(&row[3])],
            [x[0], x[1], x[2]]
        );
        assert_eq!(num(&row[4]), fr.radius.as_ref().unwrap()[k]);
        let u = fr.position.as_ref().unwrap()[k];
        assert_eq!(
            [num(&row[6]), num(&row[7]), num(&row[8])],
            [u[0], u[1], u[2]]
        );
    }
    assert_eq!(rows[1][6].parse::<f64>().unwrap(), 1.9e-3 + 2e-3);
    assert_eq!(rows[0][19], "T");
}

#[test]
fn lammps_dump_box_is_the_bounding_box_of_the_tilted_cell() {
    // LAMMPS "Howto triclinic": xlo_bound = xlo + min(0, xy, xz, xy + xz), xhi_bound = xhi +
    // max(…), ylo_bound = ylo + min(0, yz), yhi_bound = yhi + max(0, yz). With xy = 0.3,
    // xz = −0.2, yz = 0.1 mm: x in [−0.2, 2.3], y in [0, 1.6] mm.
    let b = lammps_dump::box_bounds(&frame().cell).unwrap();
    let rows: Vec<Vec<f64>> = b
        .lines()
        .skip(1)
        .map(|l| l.split(' ').map(|t| t.parse().unwrap()).collect())
        .collect();
    assert!(b.starts_with("ITEM: BOX BOUNDS xy xz yz pp pp pp\n"));
    let close = |a: f64, b: f64| (a - b).abs() < 1e-18;
    assert!(close(rows[0][0], -0.2e-3) && close(rows[0][1], 2.3e-3) && close(rows[0][2], 0.3e-3));
    assert!(close(rows[1][0], 0.0) && close(rows[1][1], 1.6e-3) && close(rows[1][2], -0.2e-3));
    assert!(close(rows[2][0], 0.0) && close(rows[2][1], 1e-3) && close(rows[2][2], 0.1e-3));
    let ortho = lammps_dump::box_bounds(&(Matrix::identity() * 2.0)).unwrap();
    assert_eq!(ortho, "ITEM: BOX BOUNDS pp pp pp\n0 2e0\n0 2e0\n0 2e0\n");
    let text = lammps_dump::format_frame(&frame()).unwrap();
    let header = text.lines().find(|l| l.starts_with("ITEM: ATOMS")).unwrap();
    assert_eq!(
        header,
        "ITEM: ATOMS id type x y z radius mass xu yu zu vx vy vz omegax omegay omegaz fx fy fz contacts rattler"
    );
    assert_eq!(text.lines().count(), 9 + 4);
}

#[test]
fn vtk_contacts_are_lines_from_i_to_js_image_with_the_force_magnitude() {
    let fr = frame();
    let p = vtk::format_particles(&fr).unwrap();
    assert!(p.contains("POINTS 4 double\n1e-4 2e-4 3e-4\n"), "{p}");
    assert!(p.contains("CELLS 4 8\n") && p.contains("POINT_DATA 4\nSCALARS radius double 1\n"));
    let c = vtk::format_contacts(&fr).unwrap().unwrap();
    // From x_0 = (0.1, 0.2, 0.3) mm along the branch (−0.2, −0.2, 0) mm: across the boundary.
    let pts: Vec<&str> = c
        .lines()
        .skip_while(|l| !l.starts_with("POINTS"))
        .skip(1)
        .take(2)
        .collect();
    let end: Vec<f64> = pts[1].split(' ').map(|t| t.parse().unwrap()).collect();
    assert!((end[0] + 0.1e-3).abs() < 1e-18 && end[1].abs() < 1e-18 && end[2] == 3e-4);
    assert!(c.contains("CELLS 1 3\n2 0 1\nCELL_TYPES 1\n3\n"));
    // |f| = sqrt(3² + 4²) = 5 N.
    assert!(
        c.contains("SCALARS force double 1\nLOOKUP_TABLE default\n5e0\n"),
        "{c}"
    );
}

#[test]
fn several_frames_are_numbered_files_in_vtk_and_refused_in_lammps_data() {
    let dir = std::env::temp_dir().join(format!("jam-export-{}", std::process::id()));
    let (a, mut b) = (frame(), frame());
    b.record = 4;
    let files = write_export(&[a.clone(), b.clone()], Format::Vtk, &dir.join("x.vtk")).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["x.3.vtk", "x.3.contacts.vtk", "x.4.vtk", "x.4.contacts.vtk"]
    );
    let e = write_export(&[a, b], Format::LammpsData, &dir.join("x.data")).unwrap_err();
    assert!(e.to_string().contains("--record N"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
