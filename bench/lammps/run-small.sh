#!/usr/bin/env bash
# Smoke run of the LAMMPS side of the comparison: jam writes a Toyoura packing (N = 2000 by
# default, phi0 = 0.5), LAMMPS compresses it isotropically for a few thousand steps with
# in.compress, writes it back, and jam reads LAMMPS's write_data output.
#   bench/lammps/run-small.sh [N] [steps] [erate_per_s]
set -euo pipefail
cd "$(dirname "$0")/../.."
N="${1:-2000}"; STEPS="${2:-20000}"; ERATE="${3:-2000}"
WORK="target/lammps-bench"  # under target/: ignored by git; mkdir -p "$WORK"
bench/lammps/install.sh
JAM_BENCH_DATA="$PWD/$WORK/packing.data" JAM_BENCH_N="$N" \
    cargo test --quiet --test engine write_bench_packing -- --ignored >/dev/null
( cd "$WORK" && lmp -in ../../bench/lammps/in.compress -var data packing.data \
    -var steps "$STEPS" -var erate "$ERATE" -var out compressed.data -log log.lammps ) \
    | grep -E 'jam-bench|^Loop time|CPU use|^ +[0-9]+ ' || true
# LAMMPS prints no "Performance:" line in units si: particle-steps/s from the loop time.
awk -v n="$N" '/^Loop time of/ { t = $4; s = $9 } END { if (s > 0) printf "lammps: %d particles x %d steps in %.3f s = %.3e particle-steps/s\n", n, s, t, n * s / t }' "$WORK/log.lammps"
JAM_BENCH_READ="$PWD/$WORK/compressed.data" \
    cargo test --quiet --test engine read_lammps_output -- --ignored --nocapture | grep 'jam read'
