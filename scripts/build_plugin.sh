#!/usr/bin/env bash
# Builds the lbmdem Python module (yade-plugin/, pyo3 abi3 >= 3.11) with maturin and installs
# it for Debian's /usr/bin/python3, the interpreter YADE runs on, together with a copy of
# lbm-server in the installed package directory (where lbmdem.server_path() looks after
# $LBMDEM_SERVER). Idempotent; works as root or as a user with sudo, on a fresh Debian 12.
#
#   apt: yade, python3-venv, python3-pip (+ scripts/setup.sh's own list)
#   .venv-build/: venv from /usr/bin/python3 holding maturin (from PyPI), git-ignored
#   install: /usr/bin/python3 -m pip install --user --break-system-packages (user site
#     packages, ~/.local/lib/python3.11/site-packages, which YADE's python sees without
#     PYTHONPATH; `pip uninstall lbmdem` leaves the copied lbm-server behind)
#
# Checked at the end under `yade -n -x` by tests/yade_lbmdem_import.py. Set LBMDEM_SKIP_YADE_CHECK=1 to skip.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
PY=/usr/bin/python3

bash scripts/setup.sh yade python3-venv python3-pip
source scripts/env.sh

venv="$root/.venv-build"
if [ ! -x "$venv/bin/python" ]; then
    "$PY" -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check 'maturin>=1.9.4,<2'

cargo build --release -p lbm-server

wheels="$root/target/wheels"
rm -f "$wheels"/lbmdem-*.whl
"$venv/bin/maturin" build --release -i "$PY" -m yade-plugin/Cargo.toml --out "$wheels"
wheel=$(ls "$wheels"/lbmdem-*.whl)

"$PY" -m pip install -q --disable-pip-version-check --root-user-action=ignore --user --break-system-packages \
    --force-reinstall --no-deps "$wheel"
# From / so that no lbmdem folder in the current directory shadows the installed one.
pkgdir=$(cd / && "$PY" -c 'import os, lbmdem; print(os.path.dirname(lbmdem.__file__))')
install -m 755 target/release/lbm-server "$pkgdir/lbm-server"
echo "build_plugin: installed $(basename "$wheel") and lbm-server into $pkgdir"

if [ "${LBMDEM_SKIP_YADE_CHECK:-0}" != 1 ]; then
    # From / so that YADE imports the installed package, not yade-plugin/python/lbmdem.
    if ! log=$(cd / && env -u LBMDEM_SERVER yade -n -x "$root/tests/yade_lbmdem_import.py" 2>&1) \
        || ! grep '^lbmdem check:' <<<"$log"; then
        printf '%s\n' "$log" >&2
        echo "build_plugin: the lbmdem import check under yade failed" >&2
        exit 1
    fi
fi
