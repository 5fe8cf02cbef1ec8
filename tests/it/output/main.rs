//! What a run writes and what reads it back: tables, exports, figures, the paper smoke runs.

#[path = "../../common/mod.rs"]
mod common;

mod export;
mod figures;
mod paper_smoke;
mod run;
mod tables;
