"""Per-exchange overhead of the LAMMPS <-> lbm-server coupling (lbmdem.lammps.couple) and of
the C interface (protocol/capi/examples/bench.c), on scripts/bench_coupling.py's scenes:

    python3 scripts/bench_coupling_lammps.py [--grains 100,1000,3750] [--exchanges 50] [--c-bench EXE]

Fixed dry grains of radius 2 lu on a cubic lattice (tests/yade/common.py, bench_lattice), an exchange
every timestep, and a timestep so small that no exchange does an LBM step (checked): what is
timed is the coupling, not the fluid. LAMMPS: gather (atom order by tag and the state reads),
IPC (the Bridge.exchange call minus the server's wall time), server (server_wall_s), apply
(external forces and torques). With --c-bench (the compiled bench.c), the same scene through
liblbmdem_c: IPC and server only (a C code has no conversion to pay). Medians over the
exchanges after 5 warm-up ones. Runs with Debian's python3 (python3-lammps).
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "yade"))
import common  # noqa: E402  (the fluid scene text of the e2e scripts)
from lbmdem.lammps import couple, granular_box, open_lammps  # noqa: E402

DX = common.DX
R = common.BENCH_R_LU * DX
WARMUP = 5


def bench_lammps(n, exchanges):
    side, _, spheres = common.bench_lattice(n)
    scene = common.fluid((side * DX,) * 3)
    lmp = open_lammps(["-log", "none", "-screen", "none"])
    granular_box(lmp, (side * DX,) * 3)
    lmp.commands_string(f"""
pair_style gran/hooke/history 60 18 0 0 0.5 0
pair_coeff * *
neighbor {R!r} bin
""")
    for (x, y, z), _ in spheres:
        lmp.command(f"create_atoms 1 single {x!r} {y!r} {z!r}")
    lmp.commands_string(f"set type 1 diameter {2 * R!r}\nset type 1 density 2600")
    c = couple(lmp, scene, substeps=1)
    # The whole run within a quarter of an LBM step: the fluid target rounds to step 0.
    lmp.command(f"timestep {c.bridge.dt / (4.0 * (WARMUP + exchanges))!r}")
    rows = []
    tm = c.timing
    for _ in range(WARMUP + exchanges):
        before = dict(tm)
        c.run(1)
        info = c.last
        rows.append({"lbm_steps": info["lbm_steps"], "gather": tm["gather_s"] - before["gather_s"],
                     "ipc": tm["exchange_s"] - before["exchange_s"] - (tm["server_s"] - before["server_s"]),
                     "server": tm["server_s"] - before["server_s"], "apply": tm["apply_s"] - before["apply_s"]})
    c.close()
    lmp.close()
    kept = [r for r in rows[WARMUP:] if r["lbm_steps"] == 0]
    return side, len(kept), {k: 1e3 * statistics.median(r[k] for r in kept) for k in ("gather", "ipc", "server", "apply")}


def bench_c(exe, n, exchanges):
    side, _, spheres = common.bench_lattice(n)
    with tempfile.TemporaryDirectory() as d:
        scene = os.path.join(d, "scene.toml")
        with open(scene, "w") as f:
            f.write(common.fluid((side * DX,) * 3))
        grains = os.path.join(d, "grains.txt")
        with open(grains, "w") as f:
            for (x, y, z), r in spheres:
                f.write(f"{x!r} {y!r} {z!r} {r!r}\n")
        out = subprocess.run([exe, scene, grains, str(WARMUP), str(exchanges)], capture_output=True, text=True, check=True)
    # bench.c prints "ipc_ms server_ms zero_step_exchanges".
    ipc, server, kept = out.stdout.split()
    return float(ipc), float(server), int(kept)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", default="100,1000,3750")
    ap.add_argument("--exchanges", type=int, default=50)
    ap.add_argument("--c-bench", default=None, help="the compiled protocol/capi/examples/bench.c")
    args = ap.parse_args()
    rows = []
    for n in (int(s) for s in args.grains.split(",") if s.strip()):
        side, kept, m = bench_lammps(n, args.exchanges)
        c = bench_c(args.c_bench, n, args.exchanges) if args.c_bench else None
        print(f"bench_coupling_lammps: {n} grains, box {side}^3, {kept}/{args.exchanges} LAMMPS exchanges with 0 LBM steps"
              + (f", {c[2]}/{args.exchanges} C" if c else ""), flush=True)
        rows.append((n, m, c))
    print()
    print("| grains | LAMMPS gather ms | IPC ms | server ms | apply ms | DEM side ms | C IPC ms | C server ms |")
    print("|---|---|---|---|---|---|---|---|")
    for n, m, c in rows:
        dem = m["gather"] + m["ipc"] + m["apply"]
        cc = f"{c[0]:.3f} | {c[1]:.3f}" if c else "- | -"
        print(f"| {n:,} | {m['gather']:.3f} | {m['ipc']:.3f} | {m['server']:.3f} | {m['apply']:.3f} | {dem:.3f} | {cc} |")


main()
