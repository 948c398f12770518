#!/usr/bin/env bash
# The test suite: unit tests, GPU-vs-CPU agreement and the physics validations, all through
# the real GPU code path (lavapipe on a machine without a GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build_plugin.sh    # the lbmdem module for YADE (maturin), installed and import-checked
source scripts/env.sh
cargo test --release --workspace "$@"
