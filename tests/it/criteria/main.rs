//! The jamming criteria and their detectors on hand-built and simulated series, and Table 3.

#[path = "../../common/mod.rs"]
mod common;

mod detect_properties;
mod detect_synthetic;
mod quantities;
mod table3;
