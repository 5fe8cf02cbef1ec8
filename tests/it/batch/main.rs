//! Runs end to end: planning, running, sweeps, settling, resuming, interrupting, status.

mod dry_run;
mod fire;
mod interrupt;
mod overlap;
mod reach_row;
mod resume;
mod run;
mod safety;
mod settle;
mod status;
mod sweep;
mod threads;
