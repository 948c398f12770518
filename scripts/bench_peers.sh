#!/usr/bin/env bash
# Our engines and lbmpy side by side on this machine, one after another in one run (absolute
# times on shared machines drift: compare within a run only). Writes one JSON object per
# line to $1 (default out/peers.jsonl) and prints them:
#   1. the static drop of ../shared/peers/lbmpy_laplace.py (64^3, R = 14, W = 5, density
#      ratio 1000) for $STEPS steps: our CPU engine (D3Q19/D3Q7) and lbmpy (D3Q19/D3Q15, its
#      closest to ours): MLUPS over the run and the Laplace error;
#   2. throughput of the all-fluid 64^3 box: our CPU engine, our WGSL path on lavapipe,
#      lbmpy --bench-only.
# lbmpy 2.0 is installed into $LBMPY_VENV (default .venv-lbmpy) on first use.
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${STEPS:-6000}
THREADS=${THREADS:-2}
VENV=${LBMPY_VENV:-.venv-lbmpy}
PEER=${PEER:-../shared/peers/lbmpy_laplace.py}
out=${1:-out/peers.jsonl}
mkdir -p "$(dirname "$out")"
: > "$out"
cargo build --release -q -p lbm-server
bin=target/release/lbm-server
if [ ! -x "$VENV/bin/python" ]; then
    echo "== installing lbmpy 2.0 into $VENV" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q lbmpy==2.0
fi
run() { echo "== $*" >&2; "$@" | tail -n 1 | tee -a "$out"; }
echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2), load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
run "$bin" --threads "$THREADS" bench --backend cpu --laplace --sizes 64 --lattices D3Q19/D3Q7 --steps "$STEPS" --json
run env OMP_NUM_THREADS="$THREADS" "$VENV/bin/python" "$PEER" --hydro-stencil D3Q19 --phase-stencil D3Q15 --steps "$STEPS"
# Throughput: the engines' own benchmarks print pretty JSON; keep it on one line.
for b in cpu gpu; do
    steps=400; [ "$b" = gpu ] && steps=60
    echo "== $bin --threads $THREADS bench --backend $b --sizes 64 --lattices D3Q19/D3Q7 --steps $steps --json" >&2
    "$bin" --threads "$THREADS" bench --backend "$b" --sizes 64 --lattices D3Q19/D3Q7 --steps "$steps" --json | python3 -c 'import json,sys; print(json.dumps(json.load(sys.stdin)))' | tee -a "$out"
done
run env OMP_NUM_THREADS="$THREADS" "$VENV/bin/python" "$PEER" --hydro-stencil D3Q19 --phase-stencil D3Q15 --bench-only 400
