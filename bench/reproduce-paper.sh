#!/usr/bin/env bash
# Reproduce the paper's Groups I–V from a clean checkout: build the release binary, run the
# quick variants (experiments/paper/quick/, four seeds each: a sweep in the files), draw the
# figures and regenerate Table 3. Prints the wall time of each step and of the whole.
#
#   bench/reproduce-paper.sh [RESULTS_DIR] [JOBS]     (defaults: results/paper-quick, all cores)
#
# Reruns reuse completed runs (jam run's cache); delete RESULTS_DIR or pass FORCE=1 to redo them.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results/paper-quick}"
jobs="${2:-0}"
force=()
if [[ "${FORCE:-0}" == 1 ]]; then force=(--force); fi

t0=$(date +%s)
cargo build --release --locked
t1=$(date +%s)
echo "build: $((t1 - t0)) s"

# One invocation: jam orders producers of saved samples before their consumers (none in the
# quick set since GIII prepares its own sample) and runs the rest in parallel.
target/release/jam run experiments/paper/quick/g*.jam --out "$out" --jobs "$jobs" \
    "${force[@]}"
t2=$(date +%s)
echo "runs: $((t2 - t1)) s"

target/release/jam figures "$out"
t3=$(date +%s)
echo "figures: $((t3 - t2)) s"

target/release/jam table "$out"
t4=$(date +%s)
echo "table: $((t4 - t3)) s (written to $out/table3.md and $out/table3.csv)"
echo "total: $((t4 - t0)) s wall (runs, figures and table: $((t4 - t1)) s) on $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
