#!/usr/bin/env bash
# A/B timing of two builds of the step_profile binary (bench/src/bin/step_profile.rs) on a noisy machine: RUNS back-to-back
# pairs on one core (the order within a pair alternates), and the median and quartiles of the
# per-pair ratio B/A of the step loops' wall times. On the VMs of docs/performance.md one
# binary's wall time scatters by +-30 % from run to run, and two runs at the same moment on the
# two cores by +-15 %; a pair run back to back on one core sees about the same machine.
#
#   cargo build -p jam-bench --release --bin step_profile && cp target/release/step_profile /tmp/a
#   (change, rebuild) && cp target/release/step_profile /tmp/b
#   bench/ab-pairs.sh 16 "10000 300 0.59 shear" /tmp/a /tmp/b
#
# With AB_CONCURRENT=1 each pair runs A and B at the same moment, one on each of cores 0 and 1
# (they swap cores from pair to pair): both then see the same host, at the price of sharing
# its memory bandwidth, which weighs a memory-bound phase more than it does alone.
#
# Both binaries must print the same state hash (first line) for the comparison to be one of
# speed alone; the script checks it (AB_DIFFERENT_STATES=1 lets a change that alters the
# round-off, and so the trajectory, be timed: then check its physics some other way).
set -euo pipefail
if [ $# -ne 4 ]; then
    echo "usage: $0 RUNS \"STEP_PROFILE ARGS\" BIN_A BIN_B" >&2
    exit 2
fi
runs=$1 args=$2 a=$3 b=$4
core="taskset -c 0"
command -v taskset >/dev/null 2>&1 || core=""
one() { $core "$1" $args; }
ha=$(one "$a" | sed -n 1p)
hb=$(one "$b" | sed -n 1p)
if [ "$ha" != "$hb" ]; then
    if [ "${AB_DIFFERENT_STATES:-0}" != 1 ]; then
        echo "the two binaries end in different states: A '$ha', B '$hb'" >&2
        echo "(AB_DIFFERENT_STATES=1 times them anyway, for a change that alters round-off)" >&2
        exit 1
    fi
    echo "note: different end states (A '$ha', B '$hb'): AB_DIFFERENT_STATES=1"
fi
echo "$ha (both); $runs pairs of: step_profile $args"
both() { # $1 on core $3, $2 on core $4, at once; prints the two step-loop times
    local fa fb
    fa=$(mktemp) fb=$(mktemp)
    taskset -c "$3" "$1" $args >"$fa" &
    taskset -c "$4" "$2" $args >"$fb" &
    wait
    echo "$(sed -n 2p "$fa" | awk '{print $1}') $(sed -n 2p "$fb" | awk '{print $1}')"
    rm -f "$fa" "$fb"
}
for r in $(seq "$runs"); do
    if [ "${AB_CONCURRENT:-0}" = 1 ]; then
        if [ $((r % 2)) = 0 ]; then
            both "$a" "$b" 0 1
        else
            both "$a" "$b" 1 0
        fi
        continue
    fi
    if [ $((r % 2)) = 0 ]; then
        ta=$(one "$a" | sed -n 2p | awk '{print $1}')
        tb=$(one "$b" | sed -n 2p | awk '{print $1}')
    else
        tb=$(one "$b" | sed -n 2p | awk '{print $1}')
        ta=$(one "$a" | sed -n 2p | awk '{print $1}')
    fi
    echo "$ta $tb"
done | awk '{ r[NR] = $2 / $1; sa += $1; sb += $2; printf "pair %2d: A %.3f s, B %.3f s, B/A %.3f\n", NR, $1, $2, $2 / $1 }
END {
    n = NR
    for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (r[j] < r[i]) { t = r[i]; r[i] = r[j]; r[j] = t }
    printf "B/A: median %.3f, quartiles %.3f %.3f, ratio of the sums %.3f (%d pairs)\n", r[int((n + 1) / 2)], r[int(n / 4) + 1], r[int(3 * n / 4)], sb / sa, n
}'
