#!/usr/bin/env bash
# The main job: until the YADE coupling lands (scripts/hysteresis.py), a standalone demo:
# a water drop spreading on a wetting wall, written to out/demo (history.csv, summary.json,
# VTK frames for ParaView).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh
cargo build --release -p lbm-server
./target/release/lbm-server run scenes/demo.toml --out out/demo "$@"
