#!/usr/bin/env bash
# Installs what lbm-server needs on a fresh Debian 12 machine (idempotent; root or sudo).
#   mesa-vulkan-drivers + libvulkan1: Vulkan on the CPU (lavapipe) when there is no GPU
#   python3-matplotlib: plots in docs/ (optional for the solver itself)
set -euo pipefail
need=()
for pkg in mesa-vulkan-drivers libvulkan1 python3-matplotlib python3-numpy; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq "${need[@]}"
fi
command -v cargo >/dev/null || { echo "setup: cargo not found; install Rust (https://rustup.rs) first" >&2; exit 1; }
