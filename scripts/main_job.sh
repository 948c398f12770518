#!/usr/bin/env bash
# The main job: the paper's drying-wetting experiment at its small default size,
#   yade scripts/hysteresis.py
# after installing what it needs (apt: yade, lavapipe, matplotlib; the lbmdem module and
# lbm-server, built by scripts/build_plugin.sh). Writes out/hysteresis: hysteresis.csv,
# fig3_suction.png, fig4_pcap.png, fig5_topology.png, VTK frames (frames.csv), the server's
# history.csv / grains.csv / server.log, and a checkpoint to resume from. Extra arguments go
# to hysteresis.py (e.g. --paper, --resume out/hysteresis; --help lists them all).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build_plugin.sh
source scripts/env.sh
exec yade -n -x scripts/hysteresis.py "$@"
