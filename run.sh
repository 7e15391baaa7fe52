#!/usr/bin/env bash
# Main entry point: set up the venv, then run the model demo. Extra arguments are passed on:
#
#   ./run.sh                 # .venv/bin/tdcr-model demo
#   ./run.sh --help          # .venv/bin/tdcr-model demo --help
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$(realpath -m "${TDCR_VENV:-$ROOT/.venv}")"
# shellcheck source=scripts/venv_env.sh
source "$ROOT/scripts/venv_env.sh"
"$ROOT/scripts/setup_venv.sh"
exec "$VENV/bin/tdcr-model" demo "$@"
