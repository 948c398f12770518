#!/usr/bin/env bash
# The test suite: unit tests, the CPU engine and the WGSL kernels (on lavapipe where there is
# no GPU) against the f64 oracle, the physics validations and the YADE end-to-end runs. The
# validations run on LBM_BACKEND (default auto: a hardware GPU if there is one, else the
# native CPU engine). Before them: the module graph, rustfmt, clippy and ruff.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build_plugin.sh    # the lbmdem module for YADE (maturin), installed and import-checked
source scripts/env.sh
python3 scripts/module_graph.py --check   # no import cycles between source files (docs/model.md)
if cargo fmt --version >/dev/null 2>&1; then
    cargo fmt --all -- --check || { echo "test.sh: run cargo fmt --all (rustfmt.toml)" >&2; exit 1; }
else
    echo "test.sh: rustfmt is not installed; formatting not checked" >&2
fi
if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --release --workspace --all-targets --quiet -- -D warnings \
        || { echo "test.sh: clippy found warnings (lints in Cargo.toml [workspace.lints])" >&2; exit 1; }
else
    echo "test.sh: clippy is not installed; lints not checked" >&2
fi
# The Python (scripts/, tests/yade/, the lbmdem package): ruff with ruff.toml, from PyPI into
# the build venv that scripts/build_plugin.sh made.
.venv-build/bin/python -m pip install -q --disable-pip-version-check 'ruff==0.17.8'
.venv-build/bin/ruff check --quiet $(git ls-files '*.py') || { echo "test.sh: ruff check failed (ruff.toml)" >&2; exit 1; }
cargo test --release --workspace "$@"
