//! The short human summary `jam check` prints for a compiled program.

use crate::program::{
    AxisControl, CellControl, MaterialChange, Program, RecordRule, SampleSpec, Stage, StageKind,
    StopAtom,
};
use std::fmt::Write;

/// `text` with every control character but the newline and the tab written as an escape
/// (`\u{1b}`), so that a name from a file cannot move the terminal's cursor or recolour it.
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\n' | '\t' => c.to_string(),
            c if c.is_control() => c.escape_unicode().to_string(),
            c => c.to_string(),
        })
        .collect()
}

/// Several lines: experiment, runs, sample, each stage with its control and stop, record rule;
/// control characters escaped ([`printable`]).
pub fn summary(p: &Program) -> String {
    printable(&summary_raw(p))
}

fn summary_raw(p: &Program) -> String {
    let mut s = String::new();
    let n = p.runs.len();
    let _ = writeln!(s, "{}: \"{}\"", p.source_file, p.experiment);
    let ids: Vec<&str> = p.runs.iter().map(|r| r.id.as_str()).take(4).collect();
    let more = if n > 4 { ", …" } else { "" };
    let _ = writeln!(
        s,
        "  {n} run{} ({}{more})",
        if n == 1 { "" } else { "s" },
        ids.join("; ")
    );
    let Some(run) = p.runs.first() else {
        return s;
    };
    let sample = match &run.sample {
        SampleSpec::Generate {
            particles, phi0, ..
        } => format!("{particles} particles generated at phi0 = {phi0}"),
        SampleSpec::FromSave { file, label } => format!("from {file} save \"{label}\""),
        SampleSpec::FromLammps { path } => format!("from LAMMPS file {path}"),
    };
    let m = &run.material;
    let _ = writeln!(
        s,
        "  sample: {sample}; kn = {:e} N/m, ks = {:e} N/m, friction = {}",
        m.kn_n_per_m, m.ks_n_per_m, m.friction
    );
    for (i, st) in run.stages.iter().enumerate() {
        let _ = writeln!(s, "  {}. {}", i + 1, stage_line(st));
    }
    let _ = writeln!(s, "  record every {}", record_text(&run.record));
    if let Some(d) = &run.dump {
        let fields: Vec<&str> = d.fields.iter().map(|f| f.name()).collect();
        let _ = writeln!(
            s,
            "  dump every {}: {}",
            record_text(&d.every),
            fields.join(", ")
        );
    }
    s
}

fn stage_line(st: &Stage) -> String {
    let mut line = st.kind.name().to_string();
    match st.kind {
        StageKind::Set => {
            if let Some(c) = &st.material_change {
                let _ = match c {
                    MaterialChange::Friction { value } => write!(line, " friction = {value}"),
                    MaterialChange::Kn { n_per_m } => write!(line, " kn = {n_per_m:e} N/m"),
                    MaterialChange::Ks { n_per_m } => write!(line, " ks = {n_per_m:e} N/m"),
                    MaterialChange::Damping { damping: d } => write!(
                        line,
                        " damping = local {}, viscous {}, background {}",
                        d.local, d.viscous, d.background
                    ),
                };
            }
            return line;
        }
        StageKind::Save => {
            let _ = write!(line, " \"{}\"", st.save_label.as_deref().unwrap_or(""));
            return line;
        }
        StageKind::Quench => return line,
        StageKind::Minimize | StageKind::FindPhiJ => {
            if let Some(f) = &st.fire {
                if let (Some(p), Some(tol)) = (f.p_target, f.phi_tol) {
                    let _ = write!(line, " p d/kn = {p:e}, tol = {tol:e},");
                }
                let _ = write!(line, " ftol = {:e}, max {} FIRE steps", f.ftol, f.max_steps);
            }
            return line;
        }
        _ => {}
    }
    let _ = write!(line, " [{}]", control_text(&st.control));
    if let Some(stop) = &st.stop {
        let atoms: Vec<String> = stop.any.iter().map(atom_text).collect();
        let _ = write!(line, " until {}", atoms.join(" or "));
    }
    if let Some(m) = &st.max_bound {
        let _ = write!(line, " (max |{}| = {:.4})", m.quantity, m.value);
    }
    line
}

/// A stop condition as the user wrote it, its value followed by the unit of its quantity
/// (`p > 100000 Pa`, `time = 0.5 s`; numbers such as φ or a strain stand alone).
fn atom_text(atom: &StopAtom) -> String {
    let quantity = match atom {
        StopAtom::Reach { quantity, .. } | StopAtom::Compare { quantity, .. } => quantity,
        _ => return atom.to_string(),
    };
    match crate::output::series::column_unit(quantity) {
        Some(unit) if unit != "1" => format!("{atom} {unit}"),
        _ => atom.to_string(),
    }
}

fn axis_text(a: &AxisControl) -> String {
    match a {
        AxisControl::Fixed => "fixed".into(),
        AxisControl::StrainRate { rate_per_s } => format!("rate {rate_per_s} /s"),
        AxisControl::Velocity { velocity_m_per_s } => format!("edge {velocity_m_per_s} m/s"),
        AxisControl::StressServo {
            target_pa,
            max_rate_per_s,
        } => format!("servo to {target_pa} Pa (≤ {max_rate_per_s} /s)"),
        AxisControl::HoldMeanStress { .. } => "servo holding p".into(),
        AxisControl::ConstantVolume => "constant volume".into(),
        AxisControl::CyclicDeviator {
            amplitude_pa,
            omega_rad_per_s,
            gain,
            max_rate_per_s,
        } => format!(
            "q = {amplitude_pa} Pa · sin({omega_rad_per_s:.4} rad/s · t) \
             (gain {gain}, ≤ {max_rate_per_s} /s)"
        ),
    }
}

fn control_text(c: &CellControl) -> String {
    let [x, y, z] = &c.axes;
    let mut t = if x == y && y == z {
        format!("xyz: {}", axis_text(x))
    } else if x == y {
        format!("xy: {}; z: {}", axis_text(x), axis_text(z))
    } else {
        format!(
            "x: {}; y: {}; z: {}",
            axis_text(x),
            axis_text(y),
            axis_text(z)
        )
    };
    if c.shear_xz_rate_per_s != 0.0 {
        let _ = write!(t, "; shear xz {} /s", c.shear_xz_rate_per_s);
    }
    t
}

fn record_text(r: &RecordRule) -> String {
    match r {
        RecordRule::Steps { n } => format!("{n} steps"),
        RecordRule::Phi { dphi } => format!("{dphi} in phi"),
        RecordRule::Strain { dstrain } => format!("{dstrain} strain"),
        RecordRule::Cycles { dcycles } => format!("{dcycles} cycles"),
        RecordRule::Time { dt_s } => format!("{dt_s} s"),
    }
}
