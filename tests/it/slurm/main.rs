//! Slurm job arrays: the plan, the scripts, a local cluster.

mod injection;
mod local;
mod plan;
