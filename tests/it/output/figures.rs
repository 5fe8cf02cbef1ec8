//! Whole-tool tests of `jam figures`: synthetic run tables written with arrow's Parquet writer
//! (a compression branch p = K(φ − φ_c)⁺, a decompression with hysteresis, a triaxial stage),
//! rendered, and the PNG/SVG files checked for size, content and the labels a reader needs.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use jam::figures::{self, FigureError};
use parquet::arrow::ArrowWriter;

/// Bulk modulus-like stiffness of the synthetic branch p = K(φ − φ_c)⁺ (Pa).
const K_PA: f64 = 1.0e6;
/// Jamming point of the compression branch.
const PHI_C_COMPRESS: f64 = 0.64;
/// Unjamming point of the decompression branch (hysteresis).
const PHI_C_DECOMPRESS: f64 = 0.635;
/// Records per stage.
const N: usize = 61;

/// A fresh, empty folder under cargo's per-test temp dir.
fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("figures")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_parquet(path: &Path, columns: Vec<(&str, ArrayRef)>) {
    let batch = RecordBatch::try_from_iter(columns).unwrap();
    let mut writer =
        ArrowWriter::try_new(File::create(path).unwrap(), batch.schema(), None).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
}

fn f64s(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}
fn opt_f64s(v: Vec<Option<f64>>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

/// The synthetic series, row by row: (stage, kind, phi, eps_a_stage).
fn rows() -> Vec<(u32, &'static str, f64, f64)> {
    let mut out = Vec::new();
    for i in 0..N {
        out.push((0, "compress", 0.55 + 0.15 * i as f64 / (N - 1) as f64, 0.0));
    }
    for i in 0..N {
        out.push((
            1,
            "decompress",
            0.70 - 0.15 * i as f64 / (N - 1) as f64,
            0.0,
        ));
    }
    for i in 0..N {
        out.push((2, "triaxial", 0.66, 0.10 * i as f64 / (N - 1) as f64));
    }
    out
}

/// Mean stress of the synthetic packing (Pa): p = K(φ − φ_c)⁺, φ_c per branch; the triaxial
/// stage is held at 50 kPa.
fn pressure_pa(stage: u32, phi: f64) -> f64 {
    match stage {
        0 => K_PA * (phi - PHI_C_COMPRESS).max(0.0),
        1 => K_PA * (phi - PHI_C_DECOMPRESS).max(0.0),
        _ => 50.0e3,
    }
}

/// Which optional column groups to leave out.
#[derive(Default, Clone, Copy)]
struct Omit {
    energy_ratio: bool,
    percolation: bool,
    stage: bool,
}

fn write_series(dir: &Path, omit: Omit) {
    let rows = rows();
    let n = rows.len();
    let phi_c = |s: u32| {
        if s == 1 {
            PHI_C_DECOMPRESS
        } else {
            PHI_C_COMPRESS
        }
    };
    let jammed = |s: u32, phi: f64| s == 2 || phi > phi_c(s);
    let p: Vec<f64> = rows.iter().map(|r| pressure_pa(r.0, r.2)).collect();
    // Deviator of the triaxial stage: q = 30 kPa tanh(ε_a / 1 %), zero elsewhere.
    let q: Vec<f64> = rows
        .iter()
        .map(|r| {
            if r.0 == 2 {
                30.0e3 * (r.3 / 0.01).tanh()
            } else {
                0.0
            }
        })
        .collect();
    let coord_cr: Vec<f64> = rows
        .iter()
        .map(|r| {
            if jammed(r.0, r.2) {
                6.0 + 8.0 * (r.2 - phi_c(r.0)).max(0.0).sqrt()
            } else {
                5.0 * (r.2 / phi_c(r.0)).powi(8)
            }
        })
        .collect();
    let coord_mech: Vec<Option<f64>> = rows
        .iter()
        .zip(&coord_cr)
        .map(|(r, c)| jammed(r.0, r.2).then_some(c + 0.3))
        .collect();
    let energy_ratio: Vec<Option<f64>> = rows
        .iter()
        .map(|r| {
            if jammed(r.0, r.2) {
                Some(1e-6)
            } else if r.0 == 1 && r.2 < 0.56 {
                None // e_pot = 0: null by the spec
            } else {
                Some(1e2)
            }
        })
        .collect();
    let w2: Vec<Option<f64>> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            if i % N == 0 {
                None // an increment never spans a stage boundary
            } else if r.0 == 0 && jammed(0, r.2) {
                Some(0.3)
            } else if r.0 == 1 && (r.2 - PHI_C_DECOMPRESS).abs() < 0.005 {
                Some(-0.3)
            } else {
                Some(0.01)
            }
        })
        .collect();
    let perc = |scale: f64| -> Vec<f64> {
        rows.iter()
            .map(|r| {
                if jammed(r.0, r.2) {
                    1.0
                } else {
                    scale * (r.2 - 0.5) * 5.0
                }
            })
            .collect()
    };
    let mut columns: Vec<(&str, ArrayRef)> = vec![
        (
            "step",
            Arc::new(UInt64Array::from(
                (0..n as u64).map(|s| 100 * s).collect::<Vec<_>>(),
            )),
        ),
        ("time", f64s((0..n).map(|s| s as f64 * 1e-3).collect())),
        (
            "stage_kind",
            Arc::new(StringArray::from(
                rows.iter().map(|r| r.1).collect::<Vec<_>>(),
            )),
        ),
        ("phi", f64s(rows.iter().map(|r| r.2).collect())),
        ("p", f64s(p)),
        ("q", f64s(q)),
        ("eps_a_stage", f64s(rows.iter().map(|r| r.3).collect())),
        ("gamma_stage", f64s(vec![0.0; n])),
        ("cycle", opt_f64s(vec![None; n])),
        ("coord_cr", f64s(coord_cr.clone())),
        (
            "coord_star",
            f64s(coord_cr.iter().map(|c| c + 0.5).collect()),
        ),
        ("coord_mech", opt_f64s(coord_mech)),
        ("coord_iso", f64s(vec![6.0; n])),
        ("w2_micro_norm", opt_f64s(w2)),
        // Elastic energy of the synthetic packing: zero where unjammed, growing with p.
        (
            "e_pot",
            f64s(rows.iter().map(|r| 1e-9 * pressure_pa(r.0, r.2)).collect()),
        ),
    ];
    if !omit.stage {
        columns.push((
            "stage",
            Arc::new(UInt32Array::from(
                rows.iter().map(|r| r.0).collect::<Vec<_>>(),
            )),
        ));
    }
    if !omit.energy_ratio {
        columns.push(("energy_ratio", opt_f64s(energy_ratio)));
    }
    if !omit.percolation {
        for (k, scale) in [("1", 1.0), ("1p5", 0.6)] {
            for (d, ds) in [("x", 1.0), ("y", 0.9), ("z", 0.8)] {
                let name: &'static str = Box::leak(format!("perc_k{k}_{d}").into_boxed_str());
                columns.push((name, f64s(perc(scale * ds))));
                let wrap: &'static str = Box::leak(format!("perc_k{k}_wrap_{d}").into_boxed_str());
                let w: Vec<bool> = rows.iter().map(|r| jammed(r.0, r.2)).collect();
                columns.push((wrap, Arc::new(BooleanArray::from(w))));
            }
        }
    }
    write_parquet(&dir.join("series.parquet"), columns);
}

/// One fired row per detector the brief names, one not-fired row (null value), one fired
/// triaxial row located in ε_a of the stage (%).
fn write_transitions(dir: &Path) {
    let t: Vec<(u32, &str, bool, &str, Option<f64>)> = vec![
        (0, "stress", true, "phi", Some(PHI_C_COMPRESS)),
        (0, "w2_micro", true, "phi", Some(0.6425)),
        (0, "coord_cr_6", true, "phi", Some(0.6401)),
        (0, "percolation_k1", true, "phi", Some(0.6395)),
        (1, "stress", true, "phi", Some(PHI_C_DECOMPRESS)),
        (1, "energy_ratio", false, "phi", None),
        (2, "q_peak", true, "eps_a_stage", Some(2.0)),
    ];
    write_parquet(
        &dir.join("transitions.parquet"),
        vec![
            (
                "stage",
                Arc::new(UInt32Array::from(t.iter().map(|r| r.0).collect::<Vec<_>>())),
            ),
            (
                "detector",
                Arc::new(StringArray::from(t.iter().map(|r| r.1).collect::<Vec<_>>())),
            ),
            (
                "fired",
                Arc::new(BooleanArray::from(
                    t.iter().map(|r| r.2).collect::<Vec<_>>(),
                )),
            ),
            (
                "ambiguous",
                Arc::new(BooleanArray::from(vec![false; t.len()])),
            ),
            (
                "coordinate",
                Arc::new(StringArray::from(t.iter().map(|r| r.3).collect::<Vec<_>>())),
            ),
            ("value", opt_f64s(t.iter().map(|r| r.4).collect())),
            (
                "step",
                Arc::new(UInt64Array::from(vec![Some(1u64); t.len()])),
            ),
            ("time", opt_f64s(vec![Some(0.1); t.len()])),
        ],
    );
}

fn write_run(dir: &Path, omit: Omit) {
    std::fs::create_dir_all(dir).unwrap();
    write_series(dir, omit);
    write_transitions(dir);
}

/// Decoded RGB(A) pixels and size of a PNG.
fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let pixels = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, pixels)
}

const EXPECTED: [&str; 11] = [
    "p_phi",
    "energy_ratio_phi",
    "e_pot_phi",
    "coordination_phi",
    "w2_micro_phi",
    "percolation_phi",
    "coordination_eps_a",
    "w2_micro_eps_a",
    "percolation_eps_a",
    "q_eps_a",
    "q_p",
];

#[test]
fn every_figure_is_written_as_png_and_svg_next_to_the_run() {
    let run = temp_dir("full").join("run_000");
    write_run(&run, Omit::default());
    let files = figures::render(&run, None).unwrap();
    let mut expected: Vec<PathBuf> = EXPECTED
        .iter()
        .flat_map(|s| ["png", "svg"].map(|e| run.join("figures").join(format!("{s}.{e}"))))
        .collect();
    let mut got = files.clone();
    expected.sort();
    got.sort();
    assert_eq!(got, expected);
    for f in &files {
        assert!(f.is_file(), "{} missing", f.display());
    }
    // No cyclic stage: no q-against-cycle figure.
    assert!(!run.join("figures/q_cycle.png").exists());
}

#[test]
fn pngs_have_paper_size_and_carry_the_drawn_curves() {
    let run = temp_dir("pixels").join("run_000");
    write_run(&run, Omit::default());
    figures::render(&run, None).unwrap();
    for stem in EXPECTED {
        let (w, h, pixels) = decode_png(&run.join("figures").join(format!("{stem}.png")));
        // 1200 wide; 900 high with a legend strip of up to three rows, taller with more.
        assert!(w == 1200 && (900..1400).contains(&h), "{stem}: {w} × {h}");
        let non_white = pixels.iter().filter(|p| p.iter().any(|&c| c < 230)).count();
        let share = non_white as f64 / pixels.len() as f64;
        // Axes, ticks, text and 3-px curves cover a few per cent of a 1200×900 figure; a blank
        // or text-only image covers far less, a flooded one far more.
        assert!(
            (0.01..0.5).contains(&share),
            "{stem}: non-white share {share}"
        );
        // The curves themselves: pixels of the first three curve colours above the legend
        // strip (y < 760 px). A 3-px line across the plot covers ~2000 px; markers, axes and
        // text use other colours, so a figure whose data were not drawn has none.
        const CURVE_COLOURS: [[u8; 3]; 3] = [[0, 114, 178], [213, 94, 0], [0, 158, 115]];
        let curve_pixels = pixels
            .iter()
            .enumerate()
            .filter(|(i, p)| (*i as u32 / w) < 760 && CURVE_COLOURS.contains(p))
            .count();
        // The title is text drawn with the embedded font: dark pixels in the top 45 rows.
        let title_ink = pixels
            .iter()
            .take(45 * w as usize)
            .filter(|p| p.iter().all(|&c| c < 100))
            .count();
        assert!(title_ink > 300, "{stem}: title has {title_ink} dark pixels");
        assert!(
            curve_pixels > 1000,
            "{stem}: only {curve_pixels} pixels of curve colours in the plot"
        );
    }
}

/// Whether a legend entry `detector, where_` is in the SVG, on one line or wrapped after the
/// comma.
fn legend_has(svg: &str, detector: &str, where_: &str) -> bool {
    let lines: Vec<&str> = svg.lines().map(str::trim).collect();
    let entry = format!("{detector}, {where_}");
    lines
        .iter()
        .any(|l| *l == entry || l.starts_with(&format!("{entry} (")))
        || lines
            .windows(4)
            .any(|w| w[0] == format!("{detector},") && w.iter().any(|l| l.starts_with(where_)))
}

#[test]
fn svgs_carry_axis_labels_legends_and_transition_labels() {
    let run = temp_dir("svg").join("run_000");
    write_run(&run, Omit::default());
    figures::render(&run, None).unwrap();
    let svg = |stem: &str| {
        std::fs::read_to_string(run.join("figures").join(format!("{stem}.svg"))).unwrap()
    };
    let p_phi = svg("p_phi");
    for text in [
        "solid fraction φ",
        "mean stress p (kPa)",
        "stage 1: compress",
        "stage 2: decompress",
    ] {
        assert!(p_phi.contains(text), "p_phi.svg lacks `{text}`");
    }
    for (detector, where_) in [
        ("stress", "stage 1: φ = 0.6400"),
        ("stress", "stage 2: φ = 0.6350"),
        ("w2_micro", "stage 1: φ = 0.6425"),
        ("coord_cr_6", "stage 1: φ = 0.6401"),
        ("percolation_k1", "stage 1: φ = 0.6395"),
    ] {
        assert!(
            legend_has(&p_phi, detector, where_),
            "p_phi.svg lacks the legend entry `{detector}, {where_}`"
        );
    }
    // Each line is numbered above the data, 1 to 5 in order of φ, and the legend repeats the
    // numbers: every number is a text of its own twice.
    let texts: Vec<&str> = p_phi.lines().map(str::trim).collect();
    for tag in ["1", "2", "3", "4", "5"] {
        let n = texts.iter().filter(|t| **t == tag).count();
        assert!(n >= 2, "p_phi.svg has the tag `{tag}` {n} times");
    }
    assert!(!texts.contains(&"6"), "only five transitions on p–φ");
    // The not-fired energy_ratio row and the triaxial q_peak (another coordinate) are not on p–φ.
    assert!(!p_phi.contains("energy_ratio, stage"));
    assert!(!p_phi.contains("q_peak"));
    let q = svg("q_eps_a");
    for text in [
        "axial strain of the stage ε_a (%)",
        "q, p (kPa)",
        "q, stage 3",
        "p, stage 3",
    ] {
        assert!(q.contains(text), "q_eps_a.svg lacks `{text}`");
    }
    assert!(legend_has(&q, "q_peak", "stage 3: ε_a = 2.0000 %"));
    assert!(
        svg("energy_ratio_phi").contains("10⁻⁶"),
        "log axis has decade labels"
    );
    let perc = svg("percolation_phi");
    assert!(
        perc.contains("f ≥ 1·f_avg") && perc.contains("f ≥ 1.5·f_avg"),
        "one panel per k"
    );
    assert!(svg("w2_micro_phi").contains("W2_micro / Σ|δf||δl|"));
    // Readable at paper size: every text of every figure has a font size of at least 18 px.
    for stem in EXPECTED {
        let text = svg(stem);
        let sizes: Vec<f64> = text
            .split("font-size=\"")
            .skip(1)
            .map(|rest| rest[..rest.find('"').unwrap()].parse().unwrap())
            .collect();
        assert!(sizes.len() > 10, "{stem}: only {} texts", sizes.len());
        let smallest = sizes.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(smallest >= 18.0, "{stem}: a text of {smallest} px");
        assert!(
            text.contains("font-family=\"DejaVu Sans, sans-serif\""),
            "{stem}"
        );
    }
    // Coloured by quantity, dashed by stage: a grouped legend, one entry each.
    let coordination: Vec<String> = svg("coordination_phi")
        .lines()
        .map(|l| l.trim().to_string())
        .collect();
    for entry in ["Z_iso", "C^r", "stage 1: compress", "stage 2: decompress"] {
        assert!(
            coordination.iter().any(|l| l == entry),
            "coordination lacks `{entry}`"
        );
    }
    assert!(!coordination.iter().any(|l| l.starts_with("Z_iso, stage")));
}

#[test]
fn p_phi_curve_is_the_pressure_in_kpa_at_the_column_phi() {
    let run_dir = temp_dir("values").join("run_000");
    write_run(&run_dir, Omit::default());
    let mut notes = Vec::new();
    let run = figures::run::Run::read(&run_dir, &mut notes).unwrap();
    assert!(notes.is_empty(), "{notes:?}");
    let fig = figures::plots::pressure_phi(&run, &mut notes)
        .unwrap()
        .unwrap();
    let compress = &fig.panels[0].curves[0];
    assert_eq!(compress.label, "stage 1: compress");
    let pts: Vec<(f64, f64)> = compress.segments.concat();
    assert_eq!(pts.len(), N);
    // Last compression record: φ = 0.70, p = K (0.70 − 0.64) = 60 kPa.
    let (phi, p_kpa) = pts[N - 1];
    assert!((phi - 0.70).abs() < 1e-12);
    assert!((p_kpa - 60.0).abs() < 1e-9, "p = {p_kpa} kPa");
    // Every point below φ_c is unjammed: p = 0.
    assert!(pts
        .iter()
        .filter(|q| q.0 < PHI_C_COMPRESS - 1e-12)
        .all(|q| q.1 == 0.0));
    // Markers sit at the fired values, one per fired φ row (5 of 7 rows).
    let xs: Vec<f64> = fig.panels[0].markers.iter().map(|m| m.x).collect();
    assert_eq!(xs, vec![0.64, 0.6425, 0.6401, 0.6395, 0.635]);
    // The triaxial figure's x axis is ε_a in %: the last record is 10 %.
    let q = figures::plots::deviator(&run, figures::coordinate::Coordinate::EpsAStage, &mut notes)
        .unwrap()
        .unwrap();
    let last = *q.panels[0].curves[0].segments.concat().last().unwrap();
    assert!((last.0 - 10.0).abs() < 1e-9 && (last.1 - 30.0 * 10f64.tanh()).abs() < 1e-9);
}

#[test]
fn missing_optional_columns_skip_their_figures_with_a_note() {
    let run = temp_dir("partial").join("run_000");
    write_run(
        &run,
        Omit {
            energy_ratio: true,
            percolation: true,
            ..Omit::default()
        },
    );
    let (report, failures) = figures::render_report(&run, None).unwrap();
    assert!(failures.is_empty());
    let stems: Vec<String> = report
        .files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(!stems
        .iter()
        .any(|s| s.starts_with("energy_ratio") || s.starts_with("percolation")));
    assert!(stems.contains(&"p_phi".to_string()) && stems.contains(&"q_eps_a".to_string()));
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("energy_ratio_phi skipped")),
        "{:?}",
        report.notes
    );
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("percolation_phi skipped")),
        "{:?}",
        report.notes
    );
}

#[test]
fn missing_transition_table_draws_without_lines() {
    let run = temp_dir("no_transitions").join("run_000");
    std::fs::create_dir_all(&run).unwrap();
    write_series(&run, Omit::default());
    let (report, failures) = figures::render_report(&run, None).unwrap();
    assert!(failures.is_empty());
    assert_eq!(report.files.len(), 2 * EXPECTED.len());
    assert!(report
        .notes
        .iter()
        .any(|n| n.contains("transitions.parquet: missing")));
    let svg = std::fs::read_to_string(run.join("figures/p_phi.svg")).unwrap();
    assert!(!svg.contains("stress, stage"));
}

#[test]
fn bad_input_is_a_clear_error_never_a_panic() {
    let root = temp_dir("bad");
    // Nothing there.
    let e = figures::render(&root.join("nope"), None).unwrap_err();
    assert!(matches!(e, FigureError::NotFound(_)), "{e}");
    // A folder with no run.
    let e = figures::render(&root, None).unwrap_err();
    assert!(e.to_string().contains("no run found"), "{e}");
    // A run whose series lacks `stage`, and one whose series is not Parquet.
    let no_stage = root.join("exp/run_a");
    std::fs::create_dir_all(&no_stage).unwrap();
    write_series(
        &no_stage,
        Omit {
            stage: true,
            ..Omit::default()
        },
    );
    let garbage = root.join("exp/run_b");
    std::fs::create_dir_all(&garbage).unwrap();
    std::fs::write(garbage.join("series.parquet"), b"not a parquet file").unwrap();
    let good = root.join("exp/run_c");
    write_run(&good, Omit::default());
    let e = figures::render(&root, None).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("2 run(s) failed"), "{msg}");
    assert!(msg.contains("column `stage`: missing"), "{msg}");
    assert!(msg.contains("cannot read Parquet"), "{msg}");
    // The good run of the same batch was still drawn.
    assert!(good.join("figures/p_phi.png").is_file());
}

#[test]
fn experiment_folder_with_out_dir_keeps_runs_apart() {
    let exp = temp_dir("experiment").join("quickstart");
    write_run(&exp.join("run_a"), Omit::default());
    write_run(
        &exp.join("run_b"),
        Omit {
            percolation: true,
            ..Omit::default()
        },
    );
    let out = temp_dir("experiment_out");
    let files = figures::render(&exp, Some(&out)).unwrap();
    assert!(out.join("run_a/p_phi.png").is_file() && out.join("run_b/p_phi.svg").is_file());
    assert!(out.join("run_a/percolation_phi.png").is_file());
    assert!(!out.join("run_b/percolation_phi.png").exists());
    // Both runs' figures, and the experiment's two overlays (p–φ, q–ε_a) in `out/figures/`.
    assert_eq!(
        files.len(),
        2 * EXPECTED.len() + 2 * (EXPECTED.len() - 2) + 4
    );
    assert!(out.join("figures/overlay_p_phi.png").is_file());
    assert!(files.iter().all(|f| f.starts_with(&out)));
    // Nothing was written next to the runs.
    assert!(!exp.join("run_a/figures").exists());
}

#[test]
fn same_tables_give_the_same_bytes() {
    let run = temp_dir("determinism").join("run_000");
    write_run(&run, Omit::default());
    let out_a = temp_dir("determinism_a");
    let out_b = temp_dir("determinism_b");
    let a = figures::render(&run, Some(&out_a)).unwrap();
    let b = figures::render(&run, Some(&out_b)).unwrap();
    assert_eq!(a.len(), b.len());
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(
            std::fs::read(fa).unwrap(),
            std::fs::read(fb).unwrap(),
            "{}",
            fa.display()
        );
    }
}

/// A consolidation then a cyclic stage, written as the output engineer may write it: zstd
/// compression, dictionary-encoded `stage_kind`, Int64 `step`, and only some columns.
fn write_cyclic_run(dir: &Path) {
    use arrow_array::types::Int32Type;
    use arrow_array::{DictionaryArray, Int64Array};
    use parquet::basic::{Compression, ZstdLevel};
    use parquet::file::properties::WriterProperties;

    std::fs::create_dir_all(dir).unwrap();
    let n_consolidate = 21;
    let n_cyclic = 201;
    let mut stage = Vec::new();
    let mut kind = Vec::new();
    let mut phi = Vec::new();
    let mut q = Vec::new();
    let mut eps_a = Vec::new();
    let mut cycle = Vec::new();
    for i in 0..n_consolidate {
        stage.push(0u32);
        kind.push("consolidate");
        phi.push(0.60 + 0.05 * i as f64 / (n_consolidate - 1) as f64);
        q.push(0.0);
        eps_a.push(0.0);
        cycle.push(None);
    }
    for i in 0..n_cyclic {
        // Five load cycles of amplitude 20 kPa; the strain amplitude grows as the sample
        // softens (liquefaction), 0.1 % → 1 %.
        let n = 5.0 * i as f64 / (n_cyclic - 1) as f64;
        let s = (2.0 * std::f64::consts::PI * n).sin();
        stage.push(1);
        kind.push("cyclic");
        phi.push(0.65);
        q.push(20.0e3 * s);
        eps_a.push((0.001 + 0.0018 * n) * s);
        cycle.push(Some(n));
    }
    let rows = stage.len();
    let kinds: DictionaryArray<Int32Type> = kind.into_iter().collect();
    let batch = RecordBatch::try_from_iter(vec![
        (
            "step",
            Arc::new(Int64Array::from((0..rows as i64).collect::<Vec<_>>())) as ArrayRef,
        ),
        ("stage", Arc::new(UInt32Array::from(stage))),
        ("stage_kind", Arc::new(kinds)),
        ("phi", f64s(phi)),
        ("p", f64s(vec![50.0e3; rows])),
        ("q", f64s(q)),
        ("eps_a_stage", f64s(eps_a)),
        ("cycle", opt_f64s(cycle)),
        ("coord_cr", f64s(vec![6.5; rows])),
        ("coord_iso", f64s(vec![4.2; rows])),
    ])
    .unwrap();
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).unwrap()))
        .set_max_row_group_row_count(Some(64)) // several row groups: the reader must concatenate them
        .build();
    let file = File::create(dir.join("series.parquet")).unwrap();
    let mut writer = ArrowWriter::try_new(file, batch.schema(), Some(props)).unwrap();
    writer.write(&batch).unwrap();
    writer.close().unwrap();
    write_parquet(
        &dir.join("transitions.parquet"),
        vec![
            ("stage", Arc::new(UInt32Array::from(vec![1u32, 1]))),
            (
                "detector",
                Arc::new(StringArray::from(vec!["stress", "w2_micro"])),
            ),
            ("fired", Arc::new(BooleanArray::from(vec![true, false]))),
            ("ambiguous", Arc::new(BooleanArray::from(vec![true, false]))),
            (
                "coordinate",
                Arc::new(StringArray::from(vec!["cycle", "cycle"])),
            ),
            ("value", opt_f64s(vec![Some(3.25), None])),
        ],
    );
}

#[test]
fn cyclic_stage_gets_q_against_strain_and_cycle_from_a_zstd_table() {
    let run_dir = temp_dir("cyclic").join("run_000");
    write_cyclic_run(&run_dir);
    let (report, failures) = figures::render_report(&run_dir, None).unwrap();
    assert!(failures.is_empty(), "{failures:?}");
    let stems: Vec<String> = report
        .files
        .iter()
        .filter(|f| f.extension().unwrap() == "png")
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        stems,
        [
            "p_phi",
            "coordination_phi",
            "coordination_cycle",
            "q_eps_a",
            "q_cycle",
            "q_p"
        ]
    );
    // energy_ratio, w2_micro_norm and perc_* are absent: those figures are skipped, each noted.
    for skipped in [
        "energy_ratio_phi",
        "w2_micro_phi",
        "w2_micro_cycle",
        "percolation_phi",
        "percolation_cycle",
    ] {
        assert!(
            report
                .notes
                .iter()
                .any(|n| n.contains(&format!("{skipped} skipped"))),
            "{skipped}: {:?}",
            report.notes
        );
    }
    let q_cycle = std::fs::read_to_string(run_dir.join("figures/q_cycle.svg")).unwrap();
    assert!(q_cycle.contains("cycle N = ωt/2π"));
    assert!(
        legend_has(&q_cycle, "stress", "stage 2: N = 3.2500") && q_cycle.contains("(ambiguous)"),
        "fired row drawn, flagged"
    );
    assert!(
        !q_cycle.contains("w2_micro, stage"),
        "not-fired row not drawn"
    );
    // The q–ε_a loops: ε_a in %, the last cycle reaching ±1 %, q within ±20 kPa.
    let mut notes = Vec::new();
    let run = figures::run::Run::read(&run_dir, &mut notes).unwrap();
    assert_eq!(run.series.rows, 222);
    let fig =
        figures::plots::deviator(&run, figures::coordinate::Coordinate::EpsAStage, &mut notes)
            .unwrap()
            .unwrap();
    let pts = fig.panels[0].curves[0].segments.concat();
    let max_eps = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    let max_q = pts.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    assert!((0.95..=1.0).contains(&max_eps), "max |ε_a| = {max_eps} %");
    assert!((19.9..=20.0).contains(&max_q), "max |q| = {max_q} kPa");
    let (w, h, _) = decode_png(&run_dir.join("figures/q_cycle.png"));
    assert_eq!((w, h), (1200, 900));
}

#[test]
fn a_column_of_the_wrong_type_is_named_in_the_error() {
    let run = temp_dir("wrong_type").join("run_000");
    std::fs::create_dir_all(&run).unwrap();
    write_parquet(
        &run.join("series.parquet"),
        vec![
            ("stage", Arc::new(UInt32Array::from(vec![0u32, 0]))),
            (
                "stage_kind",
                Arc::new(StringArray::from(vec!["compress", "compress"])),
            ),
            ("phi", Arc::new(StringArray::from(vec!["0.6", "0.7"]))),
            ("p", f64s(vec![0.0, 1.0])),
        ],
    );
    let msg = figures::render(&run, None).unwrap_err().to_string();
    assert!(
        msg.contains("column `phi`: expected a number, found a string"),
        "{msg}"
    );
}

#[test]
fn shear_and_unknown_stages_and_a_file_path() {
    let run = temp_dir("shear").join("run_000");
    std::fs::create_dir_all(&run).unwrap();
    let n = 41;
    let gamma: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 / (n - 1) as f64).collect();
    let mut stage = vec![0u32; n];
    let mut kind = vec!["shear"; n];
    stage.push(1);
    kind.push("stir"); // not a kind of the spec
    let mut g = gamma.clone();
    g.push(0.0);
    let rows = n + 1;
    write_parquet(
        &run.join("series.parquet"),
        vec![
            ("stage", Arc::new(UInt32Array::from(stage)) as ArrayRef),
            ("stage_kind", Arc::new(StringArray::from(kind))),
            ("phi", f64s(vec![0.64; rows])),
            ("p", f64s(vec![1.0e3; rows])),
            ("gamma_stage", f64s(g)),
            (
                "coord_cr",
                f64s((0..rows).map(|i| 6.0 - 0.01 * i as f64).collect()),
            ),
        ],
    );
    // The path may name the run's series.parquet itself.
    let (report, failures) = figures::render_report(&run.join("series.parquet"), None).unwrap();
    assert!(failures.is_empty());
    let stems: Vec<String> = report
        .files
        .iter()
        .filter(|f| f.extension().unwrap() == "svg")
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    // Simple shear: coordination against γ; no deviator figure (only triaxial/cyclic have one).
    assert_eq!(stems, ["p_phi", "coordination_gamma"]);
    assert!(
        !run.join("figures/q_p.png").exists(),
        "no stress path without a triaxial or cyclic stage"
    );
    let svg = std::fs::read_to_string(run.join("figures/coordination_gamma.svg")).unwrap();
    assert!(svg.contains("shear strain of the stage γ"));
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("stage 1 has unknown kind `stir`")),
        "{:?}",
        report.notes
    );
}

#[test]
fn log_p_leaves_out_the_unjammed_records_with_a_note() {
    let run = temp_dir("log_p").join("run_000");
    write_run(&run, Omit::default());
    let options = figures::RenderOptions { log_p: true };
    let (report, failures) = figures::render_report_with(&run, None, &options).unwrap();
    assert!(failures.is_empty(), "{failures:?}");
    let unjammed = rows()
        .iter()
        .filter(|r| pressure_pa(r.0, r.2) <= 0.0)
        .count();
    assert!(unjammed > 10, "the synthetic run has unjammed records");
    let note = format!("p_phi: {unjammed} record(s) with p ≤ 0 left out of the log-p axis");
    assert!(
        report.notes.iter().any(|n| n.ends_with(&note)),
        "{:?}",
        report.notes
    );
    let svg = std::fs::read_to_string(run.join("figures/p_phi.svg")).unwrap();
    assert!(svg.contains("Mean stress p against φ, log p (paper Figs 5, 10)"));
    // Decade labels on the p axis: 10 kPa and 100 kPa bracket the synthetic 1–65 kPa.
    assert!(svg.contains("10¹"), "log axis has decade labels");
    // The default stays linear, without the note.
    let (linear, _) = figures::render_report(&run, None).unwrap();
    assert!(!linear.notes.iter().any(|n| n.contains("log-p")));
    let svg = std::fs::read_to_string(run.join("figures/p_phi.svg")).unwrap();
    assert!(svg.contains("Mean stress p against φ (paper Figs 5, 10)"));
    assert!(!svg.contains("10¹"));
}

#[test]
fn titles_name_their_paper_figures() {
    let run_dir = temp_dir("titles").join("run_000");
    write_cyclic_run(&run_dir);
    figures::render(&run_dir, None).unwrap();
    let q_cycle = std::fs::read_to_string(run_dir.join("figures/q_cycle.svg")).unwrap();
    assert!(q_cycle.contains("q and p against the cycle count (paper Fig. 19)"));
    assert!(
        !q_cycle.contains("Stress–strain"),
        "no stress–strain title over cycles"
    );
    let q_eps = std::fs::read_to_string(run_dir.join("figures/q_eps_a.svg")).unwrap();
    assert!(q_eps.contains("Stress–strain: q and p (paper Figs 15, 18, 22, 24, 25)"));
}

#[test]
fn stress_path_marks_the_transitions_at_their_records() {
    let run_dir = temp_dir("q_p").join("run_000");
    write_run(&run_dir, Omit::default());
    let mut notes = Vec::new();
    let run = figures::run::Run::read(&run_dir, &mut notes).unwrap();
    let fig = figures::stress_path::stress_path(&run, &mut notes)
        .unwrap()
        .unwrap();
    assert_eq!(fig.stem, "q_p");
    let panel = &fig.panels[0];
    assert_eq!(panel.x_label, "mean stress p (kPa)");
    assert_eq!(panel.y_label, "deviator stress q (kPa)");
    // One path: the triaxial stage, at p = 50 kPa, q from 0 to 30 tanh(10) kPa.
    assert_eq!(panel.curves.len(), 1);
    assert_eq!(panel.curves[0].label, "stage 3: triaxial");
    let pts = panel.curves[0].segments.concat();
    assert_eq!(pts.len(), N);
    assert!(pts.iter().all(|p| (p.0 - 50.0).abs() < 1e-9));
    // q_peak fired at ε_a = 2 % of stage 3: the record at ε_a = 2 %, q = 30 tanh(2) kPa.
    assert_eq!(panel.points.len(), 1, "only the triaxial transition");
    let point = &panel.points[0];
    assert_eq!(point.label, "q_peak, stage 3: ε_a = 2.0000 %");
    assert!((point.at.0 - 50.0).abs() < 1e-9);
    assert!(
        (point.at.1 - 30.0 * 2f64.tanh()).abs() < 1e-9,
        "{:?}",
        point.at
    );
    // Drawn: PNG and SVG, the point's legend entry in the SVG.
    figures::render(&run_dir, None).unwrap();
    let svg = std::fs::read_to_string(run_dir.join("figures/q_p.svg")).unwrap();
    assert!(svg.contains("q_peak, stage 3: ε_a = 2.0000 %"));
    let (w, h, pixels) = decode_png(&run_dir.join("figures/q_p.png"));
    assert_eq!((w, h), (1200, 900));
    assert!(pixels.contains(&[90, 90, 90]), "the q_peak dot is drawn");
}

#[test]
fn potential_energy_figure_is_the_e_pot_column_against_phi() {
    let run_dir = temp_dir("e_pot").join("run_000");
    write_run(&run_dir, Omit::default());
    let mut notes = Vec::new();
    let run = figures::run::Run::read(&run_dir, &mut notes).unwrap();
    let fig = figures::plots::potential_energy_phi(&run, &mut notes)
        .unwrap()
        .unwrap();
    assert_eq!(fig.stem, "e_pot_phi");
    let panel = &fig.panels[0];
    assert_eq!(
        panel.title,
        "Potential energy E_pot against φ (paper Figs 8, 13)"
    );
    assert_eq!(panel.y_label, "potential energy E_pot (J)");
    // Last compression record: E_pot = 1e-9 J/Pa × 60 kPa.
    let last = *panel.curves[0].segments.concat().last().unwrap();
    assert!((last.0 - 0.70).abs() < 1e-12 && (last.1 - 6e-5).abs() < 1e-15);
    figures::render(&run_dir, None).unwrap();
    let (w, h, pixels) = decode_png(&run_dir.join("figures/e_pot_phi.png"));
    assert!(w == 1200 && h >= 900);
    assert!(pixels.iter().filter(|p| **p == [0, 114, 178]).count() > 1000);
    let svg = std::fs::read_to_string(run_dir.join("figures/e_pot_phi.svg")).unwrap();
    assert!(svg.contains("potential energy E_pot (J)"));
}

#[test]
fn an_experiment_folder_gets_overlays_one_curve_per_run() {
    let exp = temp_dir("overlay").join("friction_sweep");
    let ids = [
        "friction=0.25,seed=1",
        "friction=0.25,seed=2",
        "friction=0.5,seed=1",
    ];
    for id in ids {
        write_run(&exp.join(id), Omit::default());
    }
    let (report, failures) = figures::render_report(&exp, None).unwrap();
    assert!(failures.is_empty(), "{failures:?}");
    for stem in ["overlay_p_phi", "overlay_q_eps_a"] {
        for ext in ["png", "svg"] {
            let f = exp.join("figures").join(format!("{stem}.{ext}"));
            assert!(report.files.contains(&f), "{} not written", f.display());
            assert!(
                std::fs::metadata(&f).unwrap().len() > 10_000,
                "{}",
                f.display()
            );
        }
        let svg = std::fs::read_to_string(exp.join("figures").join(format!("{stem}.svg"))).unwrap();
        for id in ids {
            assert!(svg.contains(id), "{stem}: legend lacks {id}");
        }
    }
    // No cyclic stage: no cycle overlay.
    assert!(!exp.join("figures/overlay_q_cycle.png").exists());
    // One curve per run on q–ε_a (each run has one triaxial stage), each its own colour, and
    // one legend entry per run.
    let mut notes = Vec::new();
    let runs: Vec<(String, figures::run::Run)> = ids
        .iter()
        .map(|id| {
            let run = figures::run::Run::read(&exp.join(id), &mut notes).unwrap();
            (id.to_string(), run)
        })
        .collect();
    let overlays = figures::overlay::overlays(&runs).unwrap();
    let q = overlays
        .iter()
        .find(|f| f.stem == "overlay_q_eps_a")
        .unwrap();
    let panel = &q.panels[0];
    assert_eq!(panel.curves.len(), ids.len());
    let mut colours: Vec<_> = panel.curves.iter().map(|c| c.colour).collect();
    colours.dedup();
    assert_eq!(colours.len(), ids.len(), "one colour per run");
    let legend: Vec<&str> = panel
        .legend
        .as_ref()
        .unwrap()
        .iter()
        .map(|e| e.label.as_str())
        .collect();
    assert_eq!(legend, ids);
    // p–φ: every stage of each run (three each), in the run's colour.
    let p = overlays.iter().find(|f| f.stem == "overlay_p_phi").unwrap();
    assert_eq!(p.panels[0].curves.len(), 3 * ids.len());
    // A single run gets no overlay.
    let single = temp_dir("overlay_single").join("only");
    write_run(&single.join("seed=1"), Omit::default());
    figures::render(&single, None).unwrap();
    assert!(!single.join("figures").exists());
}

/// `sample.parquet` of 100 spheres, diameters 0.1–0.3 mm, mass ∝ d³.
fn write_sample(dir: &Path) {
    let d_m: Vec<f64> = (0..100).map(|i| 1e-4 + 2e-4 * i as f64 / 99.0).collect();
    write_parquet(
        &dir.join("sample.parquet"),
        vec![
            (
                "id",
                Arc::new(UInt32Array::from((0..100).collect::<Vec<u32>>())),
            ),
            ("radius", f64s(d_m.iter().map(|d| d / 2.0).collect())),
            ("mass", f64s(d_m.iter().map(|d| 1e9 * d.powi(3)).collect())),
        ],
    );
}

#[test]
fn size_distribution_draws_the_sample_against_the_recorded_target() {
    let run_dir = temp_dir("psd").join("run_000");
    write_run(&run_dir, Omit::default());
    write_sample(&run_dir);
    std::fs::write(
        run_dir.join("run.toml"),
        r#"run_id = "run_000"
[parameters.sample]
kind = "generate"
particles = 100
[parameters.sample.psd]
kind = "table"
path = "toyoura.csv"
rows = [
  { diameter_m = 1.0e-4, percent_passing = 0.0 },
  { diameter_m = 2.0e-4, percent_passing = 40.0 },
  { diameter_m = 3.0e-4, percent_passing = 100.0 },
]
"#,
    )
    .unwrap();
    let mut notes = Vec::new();
    let run = figures::run::Run::read(&run_dir, &mut notes).unwrap();
    let fig = figures::size_distribution::size_distribution(&run, &mut notes)
        .unwrap()
        .unwrap();
    let panel = &fig.panels[0];
    assert_eq!(
        panel.title,
        "Size distribution: sample and target (paper Fig. 4)"
    );
    assert_eq!(panel.y_label, "percent passing by mass (%)");
    assert_eq!(panel.curves.len(), 2, "sample and target");
    let sample = panel.curves[0].segments.concat();
    assert_eq!(sample.len(), 100);
    assert!((sample[0].0 - 0.1).abs() < 1e-12 && (sample[99].0 - 0.3).abs() < 1e-12);
    assert!((sample[99].1 - 100.0).abs() < 1e-9);
    assert!(sample.windows(2).all(|w| w[1].1 >= w[0].1), "cumulative");
    let target = panel.curves[1].segments.concat();
    assert_eq!(target, vec![(0.1, 0.0), (0.2, 40.0), (0.3, 100.0)]);
    figures::render(&run_dir, None).unwrap();
    for ext in ["png", "svg"] {
        let f = run_dir.join(format!("figures/size_distribution.{ext}"));
        assert!(
            std::fs::metadata(&f).unwrap().len() > 10_000,
            "{}",
            f.display()
        );
    }
    let (w, h, pixels) = decode_png(&run_dir.join("figures/size_distribution.png"));
    assert_eq!((w, h), (1200, 900));
    assert!(pixels.iter().filter(|p| **p == [0, 114, 178]).count() > 1000);
    // Without run.toml the sample is drawn alone, and the note says so.
    std::fs::remove_file(run_dir.join("run.toml")).unwrap();
    let mut notes = Vec::new();
    let fig = figures::size_distribution::size_distribution(&run, &mut notes)
        .unwrap()
        .unwrap();
    assert_eq!(fig.panels[0].curves.len(), 1);
    assert!(
        notes.iter().any(
            |n| n.contains("target is not recorded") && n.contains("the sample is drawn alone")
        ),
        "{notes:?}"
    );
}
