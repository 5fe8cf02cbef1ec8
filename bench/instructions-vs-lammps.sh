#!/usr/bin/env bash
# Instructions per particle-step of jam and of LAMMPS on the same packing, counted by callgrind
# (exact and repeatable, where the wall time of this VM scatters by +-30 %). Both codes read
# the same LAMMPS data file of 10,000 Toyoura spheres (mu = 0.25; the packings that
# the step_profile binary caches) with the same kn, ks, friction, normal dashpot (zeta = 0.3
# of critical for the median pair), time step (0.1 sqrt(m_min/kn)) and skin (0.3 d_min), one
# thread (LAMMPS's input is written by jam: `step_profile --lammps-input`), and run two workloads:
#   dense: the packing generated at phi = 0.62 (about half the listed pairs touching), isotropic
#          compression at 1e-6 strain per step;
#   loose: the packing at phi = 0.59 (about 10 % touching), constant-volume triaxial compression
#          at 1e-6 axial strain per step (the shear phase of bench/lammps-compare.sh).
# Each code runs 0 and STEPS steps; the difference, over N x STEPS, is the cost of a step
# without the setup. Also printed: the force kernel alone per listed pair (jam:
# ContactStore::compute_forces; LAMMPS: PairGranHookeHistory::compute), inclusive.
#
#   bench/instructions-vs-lammps.sh [STEPS]      # default 200 steps; about 3 min on 2 cores
#
# Notes: neither code rebuilds its neighbour list within the 200 steps (the build at the start
# is in the 0-step run and so subtracted); jam takes a full record every 100 steps, LAMMPS a
# thermo line. callgrind counts `rep stos` (both codes' memsets) one per iteration, which
# inflates LAMMPS's per-step zeroing of forces and torques more than jam's.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-200}
command -v lmp >/dev/null 2>&1 || bench/lammps/install.sh
if ! command -v valgrind >/dev/null 2>&1; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends valgrind
fi
cargo build -p jam-bench --release --locked --quiet --bin step_profile
bin=target/release/step_profile
work=target/instructions-vs-lammps
mkdir -p "$work"
# The packings (generated once and cached by step_profile).
$bin 10000 0 >/dev/null
$bin 10000 0 0.59 shear >/dev/null

# Total instructions of a callgrind run, and the inclusive count of one function.
total() { sed -n 's/^summary: *//p' "$1"; }
# (awk reads to the end: an early exit would end callgrind_annotate by SIGPIPE, which pipefail
# reports as a failure.)
inclusive() {
    callgrind_annotate --inclusive=yes --threshold=100 "$1" 2>/dev/null |
        awk -v f="$2" '!done && index($0, f) { gsub(",", "", $1); print $1; done = 1 }'
}

printf '| workload | code | listed pairs | instructions per particle-step | force kernel per listed pair |\n'
printf '| --- | --- | --- | --- | --- |\n'
for kind in dense loose; do
    if [ "$kind" = dense ]; then jargs=""; else jargs="0.59 shear"; fi
    for s in 0 "$steps"; do
        # LAMMPS's input of the same workload, written by jam
        # (jam_bench::workload::profile_lammps_input).
        # shellcheck disable=SC2086
        $bin 10000 "$s" $jargs --lammps-input "$work/in.$kind.$s"
        valgrind --tool=callgrind --callgrind-out-file="$work/lammps.$kind.$s.out" \
            lmp -in "$work/in.$kind.$s" -log "$work/log.$kind.$s" -screen none \
            >"$work/lammps.$kind.$s.txt" 2>&1 &
        # shellcheck disable=SC2086
        valgrind --tool=callgrind --callgrind-out-file="$work/jam.$kind.$s.out" \
            $bin 10000 "$s" $jargs >"$work/jam.$kind.$s.txt" 2>&1
        wait $! || { echo "LAMMPS failed: see $work/lammps.$kind.$s.txt" >&2; exit 1; }
    done
    pairs_l=$(sed -n 's/^Total # of neighbors = //p' "$work/log.$kind.$steps")
    pairs_j=$(sed -n 's/.* \([0-9]*\) listed pairs.*/\1/p' "$work/jam.$kind.$steps.txt")
    builds_l=$(sed -n 's/^Neighbor list builds = //p' "$work/log.$kind.$steps")
    for code in lammps jam; do
        a=$(total "$work/$code.$kind.0.out") b=$(total "$work/$code.$kind.$steps.out")
        if [ "$code" = lammps ]; then
            f="PairGranHookeHistory::compute"; pairs=$pairs_l
        else
            f="ContactStore::compute_forces ["; pairs=$pairs_j
        fi
        fa=$(inclusive "$work/$code.$kind.0.out" "$f") fb=$(inclusive "$work/$code.$kind.$steps.out" "$f")
        python3 -c "
n, s = 10000, $steps
print(f'| $kind | $code | {$pairs} | {($b - $a) / (n * s):.0f} | {(${fb:-0} - ${fa:-0}) / ($pairs * s):.0f} |')"
    done
    echo "($kind: LAMMPS neighbour builds in the $steps steps: $builds_l; jam: $(sed -n 's/.*, \([0-9]*\) neighbour builds.*/\1/p' "$work/jam.$kind.$steps.txt") in all, the first at the start)" >&2
done
