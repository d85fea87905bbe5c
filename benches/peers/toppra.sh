#!/usr/bin/env bash
# Runs toppra 0.6 (PyPI; the authors' implementation of Pham & Pham 2018)
# on the problem of robodraw's TOPP-RA benchmark — 1,000 grid points of a
# 7-joint iiwa path, joint velocity, acceleration and torque limits,
# collocation — and prints its duration and solve times next to ours.
#
#   bash benches/peers/toppra.sh
#
# Makes a throwaway venv under /tmp (pip install toppra; numpy and scipy
# come as wheels) and a temporary JSON written by the release example
# `toppra_export` (which also times ours, min and median of 200 runs).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
. "$root/benches/peers/venv.sh"
venv="$(peer_venv "${TOPPRA_VENV:-/tmp/toppra-venv}" toppra toppra)"
out="$(mktemp /tmp/robodraw-toppra.XXXXXX.json)"
trap 'rm -f "$out"' EXIT
cd "$root"
cargo run --release --quiet -p robodraw-runtime --example toppra_export -- "$out"
echo "toppra $("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("toppra"))'), $(uptime | sed 's/.*load/load/')"
"$venv/bin/python" "$root/benches/peers/toppra_peer.py" "$out"
