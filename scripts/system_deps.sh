#!/usr/bin/env bash
# Debian packages the tests need beyond Python: the AVR toolchain and Arduino core that build
# the rig's firmware (src/tdcr_driver/firmware), and simavr with its headers and a C compiler
# for the firmware-in-the-loop harness (src/tdcr_driver/firmware/simavr). Installed only when
# missing, and only where we may (root with apt-get, as in CI); elsewhere the firmware tests
# are skipped with a reason.
set -euo pipefail
PKGS=(gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev gcc libc6-dev pkgconf)
missing=()
for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[[ ${#missing[@]} -eq 0 ]] && exit 0
if [[ "$(id -u)" != 0 ]] || ! command -v apt-get >/dev/null; then
    echo "system_deps: missing ${missing[*]} (install them to build the firmware)" >&2
    exit 0
fi
echo "system_deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null 2>&1; then
    apt-get update -q >/dev/null 2>&1 || true
    apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null 2>&1 \
        || echo "system_deps: could not install ${missing[*]}" >&2
fi
