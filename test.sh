#!/usr/bin/env bash
# Run the project's checks: set up the venv, lint with ruff, run pytest over tests/.
#
#   ./test.sh                      # everything
#   ./test.sh tests/msgs -k pub    # extra arguments go to pytest
#
# Each run gets its own ROS 2 domain (random ROS_DOMAIN_ID in 100-199), discovery limited to
# this host, and ROS logs in a temporary folder (kept and printed when something failed).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"
PER_TEST_TIMEOUT_S="${TDCR_TEST_TIMEOUT_S:-300}"

VENV="$(realpath -m "${TDCR_VENV:-$ROOT/.venv}")"
# shellcheck source=scripts/venv_env.sh
source scripts/venv_env.sh
scripts/setup_venv.sh
scripts/system_deps.sh

export ROS_DOMAIN_ID="$((100 + RANDOM % 100))"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
ROS_TMP="$(mktemp -d "${TMPDIR:-/tmp}/tdcr-test.XXXXXX")"
export ROS_LOG_DIR="$ROS_TMP/log" ROS_HOME="$ROS_TMP/home"
# Generated ROS message classes check field types and ranges on assignment (off by default).
export ROS_PYTHON_CHECK_FIELDS=1
export PYTHONUNBUFFERED=1

status=0
lint_targets=()
for d in src tests bench; do
    if [[ -d "$d" ]]; then lint_targets+=("$d"); fi
done
echo "== ruff check ${lint_targets[*]}"
"$VENV/bin/ruff" check "${lint_targets[@]}" || status=1

echo "== pytest (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, timeout ${PER_TEST_TIMEOUT_S} s per test)"
pytest_status=0
"$VENV/bin/python" -m pytest --timeout="$PER_TEST_TIMEOUT_S" "$@" || pytest_status=$?
if [[ "$pytest_status" == 5 ]]; then
    echo "test.sh: pytest collected no tests: counted as a failure" >&2
    status=1
elif [[ "$pytest_status" != 0 ]]; then
    status=1
fi

if [[ "$status" == 0 ]]; then
    rm -rf "$ROS_TMP"
    echo "== all checks passed"
else
    echo "test.sh: FAILED (ROS logs kept in $ROS_TMP)" >&2
fi
exit "$status"
