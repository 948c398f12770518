#!/usr/bin/env bash
# The GPU check of issue 15, one command that writes one JSON file: the adapters, the
# throughput at 128/256/350^3 (D3Q19/D3Q7), the WGSL kernels against the f64 oracle
# (tests/gpu_vs_cpu.rs), the R = 16 lu pendular bridge, the water analysis per grid, and a
# 350^3 packed bed of 3,750 fixed grains (the paper's count and grid) timed part by part:
# fluid step, loads, one move, one water analysis (the analysis at 350^3 is timed there).
# Each part has its own time limit, 8 minutes together at most, and a part that fails or
# runs out is recorded as such while the others still run.
#
#   bash scripts/device_check.sh --prepare            # on the build machine: binaries into .device/
#   bash scripts/device_check.sh [--small] [--out FILE]
#
# The GPU machine needs no Rust toolchain: it runs .device/lbm-server and .device/gpu_vs_cpu
# (stripped release builds; $LBM_SERVER and $GPU_VS_CPU name others). Where the machine has
# no Vulkan loader, `--prepare` also fetches Debian's loader packages into .gl/ and the run
# unpacks them (carry both folders to the machine). --small runs every part at sizes lavapipe
# finishes in a few minutes: what the test suite checks (lbm-server/tests/device_check.rs).
set -uo pipefail
cd "$(dirname "$0")/.."

small=0
out=device_check.json
prepare=0
while [ $# -gt 0 ]; do
    case "$1" in
        --small) small=1 ;;
        --out) out="${2:?--out needs a file}"; shift ;;
        --prepare) prepare=1 ;;
        *) echo "device_check.sh: unknown option $1 (allowed: --prepare, --small, --out FILE)" >&2; exit 2 ;;
    esac
    shift
done

if [ "$prepare" = 1 ]; then
    set -e
    mkdir -p .device
    cargo build --release -p lbm-server --bin lbm-server
    strip -o .device/lbm-server target/release/lbm-server
    exe=$(cargo test --release -p lbm-server --test gpu_vs_cpu --no-run --message-format=json 2>/dev/null \
        | python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "gpu_vs_cpu":
        print(m["executable"])')
    [ -n "$exe" ] || { echo "device_check.sh: no gpu_vs_cpu test binary was built" >&2; exit 1; }
    strip -o .device/gpu_vs_cpu "$exe"
    if [ ! -d .gl ] && command -v apt-get >/dev/null; then
        # The loader packages (amd64), for machines that have a GPU driver but no libvulkan.
        mkdir -p .gl /tmp/amd64/partial
        o='-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64'
        # shellcheck disable=SC2086
        apt-get $o -qq update && (cd .gl && apt-get $o -qq download libvulkan1) || echo "device_check.sh: could not fetch libvulkan1 into .gl/" >&2
    fi
    du -sh .device .gl 2>/dev/null
    echo "prepared: carry .device and .gl, then run: bash scripts/device_check.sh --out \$OUT/device_check.json"
    exit 0
fi

server=${LBM_SERVER:-}
[ -n "$server" ] || for c in .device/lbm-server target/release/lbm-server; do [ -x "$c" ] && { server=$c; break; }; done
[ -n "$server" ] && [ -x "$server" ] || { echo "device_check.sh: no lbm-server (run --prepare, or set LBM_SERVER)" >&2; exit 1; }
agree=${GPU_VS_CPU:-}
[ -n "$agree" ] || { [ -x .device/gpu_vs_cpu ] && agree=.device/gpu_vs_cpu; }

# A GPU machine without a Vulkan loader: unpack the carried one.
if [ -d .gl ] && ! ldconfig -p 2>/dev/null | grep -q libvulkan.so.1; then
    for f in .gl/*.deb; do dpkg -x "$f" /; done
    ldconfig
fi
nv=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -z "${VK_DRIVER_FILES:-}" ] && [ -f "$nv" ]; then export VK_DRIVER_FILES=$nv; fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ "$small" = 1 ]; then
    sizes=24,32; steps=10; radius=4; water=24; packed="--sizes 32 --packed-grains 27 --steps 5"
    filter=(d3q19_d3q7_trt_agrees)
else
    sizes=128,256,350; steps=200; radius=16; water=64,128,256; packed="--sizes 350 --packed-grains 3750 --steps 100"
    filter=()
fi

# part NAME LIMIT_S COMMAND...: its stdout to $work/NAME.out, stderr to NAME.err, and a line
# "NAME rc seconds" to parts.txt (rc 124: out of time).
part() {
    local name=$1 limit=$2
    shift 2
    echo "[device_check $(date +%T)] $name: $*" >&2
    local t0=$SECONDS
    timeout "$limit" "$@" >"$work/$name.out" 2>"$work/$name.err"
    local rc=$?
    echo "$name $rc $((SECONDS - t0))" >>"$work/parts.txt"
    echo "[device_check $(date +%T)] $name: rc $rc, $((SECONDS - t0)) s" >&2
}

part adapters 30 "$server" info
part bench 90 "$server" bench --backend gpu --sizes "$sizes" --lattices D3Q19/D3Q7 --steps "$steps" --json
if [ -n "$agree" ]; then
    part agreement 90 "$agree" --test-threads 1 --nocapture "${filter[@]}"
else
    echo "agreement skipped: no gpu_vs_cpu test binary (run --prepare, or set GPU_VS_CPU)" >"$work/agreement.err"
    echo "agreement skipped 0" >>"$work/parts.txt"
fi
part bridge 60 "$server" bench --backend gpu --bridge "$radius" --json
part water 90 "$server" bench --water --sizes "$water" --steps "$steps" --json
# shellcheck disable=SC2086
part packed 120 "$server" bench --backend gpu --packed $packed --lattices D3Q19/D3Q7 --json

python3 - "$work" "$out" "$small" <<'EOF'
import json, os, platform, sys, time
work, out, small = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
def read(name, ext):
    p = os.path.join(work, f"{name}.{ext}")
    return open(p, errors="replace").read() if os.path.exists(p) else ""
report = {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "host": platform.node(),
          "machine": platform.machine(), "small": small, "parts": {}}
for line in open(os.path.join(work, "parts.txt")):
    name, rc, seconds = line.split()
    entry = {"status": "skipped" if rc == "skipped" else ("ok" if rc == "0" else ("out of time" if rc == "124" else f"failed (rc {rc})")),
             "seconds": float(seconds)}
    text, err = read(name, "out"), read(name, "err")
    try:
        entry["result"] = json.loads(text)
    except ValueError:
        entry["output"] = text[-20000:]
    entry["log"] = err[-8000:]
    report["parts"][name] = entry
with open(out, "w") as f:
    json.dump(report, f, indent=1)
bad = [n for n, e in report["parts"].items() if e["status"] not in ("ok", "skipped")]
print(f"device_check: wrote {out}; parts " + ", ".join(f"{n} {e['status']} ({e['seconds']:.0f} s)" for n, e in report["parts"].items()))
sys.exit(1 if bad else 0)
EOF
