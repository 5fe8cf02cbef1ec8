//! The natural coordinate of a path stage, the x axis its figures are drawn against
//! (`criteria.md`, Detectors): φ for isotropic stages, ε_a of the stage (%) for triaxial stages,
//! γ of the stage for simple shear, the cycle count for cyclic stages.

/// An x axis a stage's quantities are drawn against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Coordinate {
    /// Solid fraction φ (column `phi`).
    Phi,
    /// Axial strain since the start of the stage, in % (column `eps_a_stage` × 100).
    EpsAStage,
    /// Simple-shear strain since the start of the stage (column `gamma_stage`).
    GammaStage,
    /// Cycle count `ω t / 2π` of a cyclic stage (column `cycle`).
    Cycle,
}

impl Coordinate {
    /// The natural coordinate of a stage of this kind; `None` for a kind the spec does not know.
    pub fn of_stage_kind(kind: &str) -> Option<Coordinate> {
        match kind {
            "compress" | "decompress" | "relax" | "consolidate" => Some(Coordinate::Phi),
            "triaxial" => Some(Coordinate::EpsAStage),
            "shear" => Some(Coordinate::GammaStage),
            "cyclic" => Some(Coordinate::Cycle),
            _ => None,
        }
    }

    /// The `coordinate` string of a transition row located in this coordinate.
    pub fn transition_name(self) -> &'static str {
        match self {
            Coordinate::Phi => "phi",
            Coordinate::EpsAStage => "eps_a_stage",
            Coordinate::GammaStage => "gamma_stage",
            Coordinate::Cycle => "cycle",
        }
    }

    /// The coordinate a transition row's `coordinate` string names.
    pub fn from_transition_name(name: &str) -> Option<Coordinate> {
        [
            Coordinate::Phi,
            Coordinate::EpsAStage,
            Coordinate::GammaStage,
            Coordinate::Cycle,
        ]
        .into_iter()
        .find(|c| c.transition_name() == name)
    }

    /// The time-series column holding it.
    pub fn column(self) -> &'static str {
        self.transition_name()
    }

    /// Factor from the column's value to the axis value (strain → %).
    pub fn column_scale(self) -> f64 {
        match self {
            Coordinate::EpsAStage => 100.0,
            _ => 1.0,
        }
    }

    /// The axis label, with units.
    pub fn axis_label(self) -> &'static str {
        match self {
            Coordinate::Phi => "solid fraction φ",
            Coordinate::EpsAStage => "axial strain of the stage ε_a (%)",
            Coordinate::GammaStage => "shear strain of the stage γ",
            Coordinate::Cycle => "cycle N = ωt/2π",
        }
    }

    /// The short symbol used in legend entries (`stress: φ = 0.639`).
    pub fn symbol(self) -> &'static str {
        match self {
            Coordinate::Phi => "φ",
            Coordinate::EpsAStage => "ε_a",
            Coordinate::GammaStage => "γ",
            Coordinate::Cycle => "N",
        }
    }

    /// The suffix of figure file names drawn against it.
    pub fn file_suffix(self) -> &'static str {
        match self {
            Coordinate::Phi => "phi",
            Coordinate::EpsAStage => "eps_a",
            Coordinate::GammaStage => "gamma",
            Coordinate::Cycle => "cycle",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stage_kind_of_the_spec_has_its_coordinate() {
        for k in ["compress", "decompress", "relax", "consolidate"] {
            assert_eq!(Coordinate::of_stage_kind(k), Some(Coordinate::Phi));
        }
        assert_eq!(
            Coordinate::of_stage_kind("triaxial"),
            Some(Coordinate::EpsAStage)
        );
        assert_eq!(
            Coordinate::of_stage_kind("shear"),
            Some(Coordinate::GammaStage)
        );
        assert_eq!(Coordinate::of_stage_kind("cyclic"), Some(Coordinate::Cycle));
        assert_eq!(Coordinate::of_stage_kind("stir"), None);
    }

    #[test]
    fn transition_names_round_trip() {
        for c in [
            Coordinate::Phi,
            Coordinate::EpsAStage,
            Coordinate::GammaStage,
            Coordinate::Cycle,
        ] {
            assert_eq!(
                Coordinate::from_transition_name(c.transition_name()),
                Some(c)
            );
        }
        assert_eq!(Coordinate::EpsAStage.column_scale(), 100.0);
    }
}
