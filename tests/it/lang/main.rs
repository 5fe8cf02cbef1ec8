//! The language: parsing, diagnostics, compiled programs, the editor grammar and the shipped experiments.

mod cli;
mod editor_grammar;
mod errors;
mod experiments_compile;
mod fuzz;
mod golden;
mod limits;
