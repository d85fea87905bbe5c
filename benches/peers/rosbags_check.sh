#!/usr/bin/env bash
# Reads the ROS 2 hand-off bag of a job with the `rosbags` Python library
# (an independent rosbag2/CDR implementation) and checks every field
# against the plan and the CSV. `ros2 bag info` itself needs a ROS 2
# installation, which this machine cannot install; rosbags stands in.
#
#   bash benches/peers/rosbags_check.sh [JOB]      (default jobs/rabbit.toml)
#
# Makes a throwaway venv under /tmp (pip install rosbags) and a temporary
# export folder; builds and runs the release binary.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
job="${1:-$root/jobs/rabbit.toml}"
. "$root/benches/peers/venv.sh"
venv="$(peer_venv "${ROSBAGS_VENV:-/tmp/rosbags-venv}" rosbags rosbags)"
out="$(mktemp -d /tmp/robodraw-handoff.XXXXXX)"
trap 'rm -rf "$out"' EXIT
cd "$root"
cargo run --release --quiet -- export "$job" --stage check --out "$out" >/dev/null
echo "rosbags $("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("rosbags"))')"
"$venv/bin/python" "$root/benches/peers/rosbags_check.py" "$out"
