#!/usr/bin/env bash
# jam side by side with LAMMPS. jam writes one Toyoura packing (10,000 spheres,
# mu = 0.25) as a LAMMPS data file; both codes run (a) isotropic compression at a constant true
# strain rate through jamming to p d50/kn = 1e-4 and (b) constant-volume triaxial shear for a
# fixed number of steps, with the same kn, ks, mu, viscous normal damping (gamma_n per unit
# effective mass), time step, skin, step counts and record interval. LAMMPS runs serial
# (`lmp -in`), jam with 1 and with 2 threads. Then jam alone: 1 vs 2 threads on 50,000 spheres,
# three rounds. Prints the table of particle-steps/s and the p-phi agreement checks, with jam's
# pressure in LAMMPS's definition (elastic + dashpot): the phi's are judged on the one packing
# (PASS/FAIL, exit 1 on FAIL), dp/dphi and the pressures only reported (one realisation scatters
# by 10-13 %); their 5 % is judged on an ensemble's paired means. The full comparison then runs
# two more rounds of LAMMPS and jam (one thread each, one right after the other) and prints each
# round's ratio with the median of the three: on a shared VM the host's speed drifts by tens of
# percent within minutes, so one pair of runs minutes apart is not enough. Last, three rounds in
# which LAMMPS and jam start at the same moment, one on each core (--together 3), so that both
# see the same host: each code runs all of its time beside the other (LAMMPS, once jam has ended,
# beside jam's compression again).
# At each record both codes compute the same observables (phi and the pair stress, dashpot
# included: LAMMPS's thermo line); a third one-thread jam run takes a full criteria record
# instead (Engine::record_into, what a .jam run's criteria read), printed as its own row
# ("jam, full records"). --full-record: every jam run takes full records.
#
#   bench/lammps-compare.sh            # the full comparison (10 to 18 min on 2 cores)
#   bench/lammps-compare.sh --smoke    # 1,000 spheres, a few hundred steps; jam only if no lmp
#   bench/lammps-compare.sh --ensemble 40  # the compression for seeds 1..40 in both codes (LAMMPS
#                                          # on one core while jam runs the next seed on the
#                                          # other): the p-phi checks on the paired means over
#                                          # the seeds (about 28 min); series kept in WORK/seed-k/
#   bench/lammps-compare.sh --ensemble 40 --reanalyse   # the same checks from those series again
#
# Extra arguments go to the harness (bench/src/bin/lammps_compare.rs), e.g. --n 20000, --no-lammps,
# --scaling-n 0. Work files (packing.data, in.compare, log.lammps, *.csv): target/lammps-compare.
set -euo pipefail
cd "$(dirname "$0")/.."
smoke=0
for a in "$@"; do [ "$a" = "--smoke" ] && smoke=1; done
extra=()
if ! command -v lmp >/dev/null 2>&1; then
    if [ "$smoke" = 1 ]; then
        echo "lammps-compare: no lmp on PATH; smoke runs jam only"
        extra+=(--no-lammps)
    else
        bench/lammps/install.sh
    fi
fi
ensemble=0
for a in "$@"; do [ "$a" = "--ensemble" ] && ensemble=1; done
if [ "$smoke" = 0 ] && [ "$ensemble" = 0 ]; then extra+=(--scaling-n 50000 --scaling-steps 400 --rounds 3 --together 3); fi
cargo build -p jam-bench --release --locked --quiet --bin lammps_compare
echo "machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; lmp: $(command -v lmp || echo none)"
export OMP_NUM_THREADS=1
exec target/release/lammps_compare --work target/lammps-compare "${extra[@]}" "$@"
