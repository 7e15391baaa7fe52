#!/usr/bin/env bash
# Create or refresh the project venv (./.venv) and install the stack into it.
#
#   scripts/setup_venv.sh          # idempotent; a few seconds when nothing changed
#   TDCR_VENV_FORCE=1 scripts/setup_venv.sh   # reinstall everything
#
# Steps, each skipped when its inputs are unchanged (hashes kept in .venv/.tdcr-state/):
#   1. python3 -m venv .venv (recreated if missing, broken, or on another Python minor version)
#   2. pip install -r requirements.txt -r requirements-dev.txt (exact pins)
#   3. pip install each src/ package (non-editable, --no-deps, --no-build-isolation against
#      the pinned packages of step 2), in dependency order; only packages whose files changed.
#
# Environment: PYTHON (interpreter for the venv, default python3), TDCR_VENV (venv path,
# default <repo>/.venv), TDCR_VENV_FORCE=1 (ignore the stored hashes).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$(realpath -m "${TDCR_VENV:-$ROOT/.venv}")"
PYTHON="${PYTHON:-python3}"
STATE="$VENV/.tdcr-state"
# Bump when this script's install logic changes, so existing venvs are refreshed.
SCHEMA=1
# Install order: interface package first, tdcr_softening after tdcr_model.
PACKAGES=(tdcr_msgs_py tdcr_model tdcr_driver tdcr_softening)

# shellcheck source=scripts/venv_env.sh
source "$ROOT/scripts/venv_env.sh"

log() { printf 'setup_venv: %s\n' "$*" >&2; }

# Hash of a list of files (contents and paths), order-independent of the caller.
hash_files() {
    (cd "$ROOT" && LC_ALL=C sort -z | xargs -0 -r sha256sum | sha256sum | cut -d' ' -f1)
}

# Files that make up one src/ package, without build products and caches.
package_files() {
    (cd "$ROOT" && find "src/$1" \
        \( -type d \( -name build -o -name '*.egg-info' -o -name __pycache__ \
                      -o -name .pytest_cache -o -name .ruff_cache \) -prune \) \
        -o -type f ! -name '*.pyc' -print0)
}

python_minor() { "$1" -c 'import sys; print("%d.%d" % sys.version_info[:2])'; }

# One setup at a time (./test.sh and ./run.sh may be started together): lock this script.
exec 9<"${BASH_SOURCE[0]}"
flock 9

# 1. The venv itself.
want_minor="$(python_minor "$PYTHON")"
if [[ ! -x "$VENV/bin/python" ]] || [[ "$(python_minor "$VENV/bin/python" 2>/dev/null)" != "$want_minor" ]]; then
    log "creating $VENV with $("$PYTHON" --version 2>&1)"
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
fi
mkdir -p "$STATE"
if [[ "${TDCR_VENV_FORCE:-0}" == 1 ]]; then
    rm -f "$STATE"/*
fi

pip_install() {
    "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -q "$@"
}

# 2. Pinned requirements. The Python version is part of the hash (wheels are per version).
req_hash="$( { printf 'schema=%s python=%s\n' "$SCHEMA" "$("$VENV/bin/python" -VV)";
               cat "$ROOT/requirements.txt" "$ROOT/requirements-dev.txt"; } | sha256sum | cut -d' ' -f1)"
changed=0
if [[ "$(cat "$STATE/requirements" 2>/dev/null)" != "$req_hash" ]]; then
    log "installing requirements.txt + requirements-dev.txt (first time: about 30 s)"
    pip_install -r "$ROOT/requirements.txt" -r "$ROOT/requirements-dev.txt"
    echo "$req_hash" > "$STATE/requirements"
    # Packages are built against these (numpy headers, rosidl generators): rebuild them all.
    rm -f "$STATE"/pkg-*
    changed=1
fi

# 3. The stack's own packages.
for pkg in "${PACKAGES[@]}"; do
    pkg_hash="$( { echo "schema=$SCHEMA req=$req_hash"; package_files "$pkg" | hash_files; } \
                 | sha256sum | cut -d' ' -f1)"
    if [[ "$(cat "$STATE/pkg-$pkg" 2>/dev/null)" != "$pkg_hash" ]]; then
        log "installing src/$pkg"
        # setuptools builds in the source tree: drop stale build products first, so files that
        # were deleted from the source are not installed from an old build/lib.
        rm -rf "$ROOT/src/$pkg/build" "$ROOT/src/$pkg"/*.egg-info
        pip_install --no-deps --no-build-isolation "$ROOT/src/$pkg"
        rm -rf "$ROOT/src/$pkg/build" "$ROOT/src/$pkg"/*.egg-info
        echo "$pkg_hash" > "$STATE/pkg-$pkg"
        changed=1
    fi
done

if [[ "$changed" == 1 ]]; then
    # --no-deps above: make sure every declared dependency is present after all.
    if ! "$VENV/bin/python" -m pip check --disable-pip-version-check >&2; then
        rm -f "$STATE"/pkg-*  # check again (and reinstall) next time
        log "pip check failed: a dependency declared in src/*/setup.py is missing"
        exit 1
    fi
fi
log "ready: $VENV"
