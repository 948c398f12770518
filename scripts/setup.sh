#!/usr/bin/env bash
# Installs what the workspace needs on a fresh Debian 12 machine (idempotent; root or sudo).
#   mesa-vulkan-drivers + libvulkan1: Vulkan on the CPU (lavapipe) when there is no GPU
#   python3-matplotlib: plots in docs/ (optional for the solver itself)
#   python3-dev: libpython3.11.so, which the lbmdem crate (yade-plugin) links against when
#     cargo builds the workspace (maturin's wheel build does not link it)
#   lammps + python3-lammps: LAMMPS, the second DEM engine (lbmdem.lammps,
#     scripts/capillary_pair_lammps.py, lbm-server/tests/lammps_e2e.rs)
#   gcc: the C compiler of the C interface's example (lbm-server/tests/c_api.rs)
# Extra package names given as arguments are installed too (scripts/build_plugin.sh passes
# yade, python3-venv, python3-pip).
set -euo pipefail
need=()
for pkg in mesa-vulkan-drivers libvulkan1 python3-matplotlib python3-numpy python3-dev lammps python3-lammps gcc "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq "${need[@]}"
fi
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (https://rustup.rs) first" >&2; exit 1; }
# scripts/test.sh checks formatting and lints; rustup installs both components if missing.
if command -v rustup >/dev/null && ! { cargo fmt --version && cargo clippy --version; } >/dev/null 2>&1; then
    rustup component add rustfmt clippy || echo "setup: could not add rustfmt/clippy; test.sh will skip those checks" >&2
fi
