#!/usr/bin/env bash
# Checks that the README's main job compiles jam once on a fresh clone: clones this checkout's
# HEAD into a temporary folder, runs `cargo build --release` as the first command would, then the
# second command's `cargo run --release`, and fails if the second compiled anything.
#
#   bench/builds-once.sh            (a full release build: several minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
git clone -q . "$tmp/jam"
cd "$tmp/jam"
cargo build --release --locked 2>&1 | tail -n 1
second=$(cargo run --release --locked -- --version 2>&1)
echo "$second"
if grep -q Compiling <<<"$second"; then
    echo "FAIL: the second cargo command compiled again" >&2
    exit 1
fi
echo "PASS: one build"
