//! The engine against physics: collisions, energy, guards, invariances, jamming, servos, and the samples it starts from.

mod checkpoint;
mod collision;
mod energy;
mod guards;
mod invariance;
mod jamming;
mod sample_generate;
mod sample_lammps;
mod sample_psd;
mod servo;
