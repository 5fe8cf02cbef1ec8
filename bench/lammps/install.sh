#!/usr/bin/env bash
# Install LAMMPS when `lmp` is missing. Debian/Ubuntu ship it as the package `lammps` (binary
# /usr/bin/lmp, version 20220106 on Debian 12) with the GRANULAR package, which provides
# pair_style gran/hooke/history.
set -euo pipefail
if ! command -v lmp >/dev/null 2>&1; then
    if ! command -v apt-get >/dev/null 2>&1; then
        echo "install.sh: no lmp and no apt-get; install LAMMPS with the GRANULAR package by hand" >&2
        exit 1
    fi
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends lammps
fi
styles="$(lmp -h 2>/dev/null || true)"
if ! grep -q 'gran/hooke/history' <<<"$styles"; then
    echo "install.sh: $(command -v lmp) lacks pair_style gran/hooke/history (GRANULAR package)" >&2
    exit 1
fi
echo "lmp: $(command -v lmp)"
