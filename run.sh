#!/usr/bin/env bash
# Main entry point: set up the venv, then run the simulated rig: simulator, tension controller,
# model, softening node and recorder, a demo sequence (theta_d = -pi/4 at three stiffness
# levels), a live table and a summary; it stops by itself. Extra arguments go to tdcr_rig:
#
#   ./run.sh                 # .venv/bin/tdcr_rig
#   ./run.sh --no-record     # without the rosbag2 recording (runs/tdcr_rig_<time>/)
#   ./run.sh --rig --port /dev/ttyACM0   # the real rig instead of the simulator
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$(realpath -m "${TDCR_VENV:-$ROOT/.venv}")"
# shellcheck source=scripts/venv_env.sh
source "$ROOT/scripts/venv_env.sh"
"$ROOT/scripts/setup_venv.sh"
exec "$VENV/bin/tdcr_rig" "$@"
