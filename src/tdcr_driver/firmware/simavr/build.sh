#!/usr/bin/env bash
# Build tdcr_uno_sim, the firmware-in-the-loop harness (harness.c) against Debian's simavr
# (apt-get install --no-install-recommends simavr libsimavr-dev):
#
#   src/tdcr_driver/firmware/simavr/build.sh [OUT_DIR]     # default: $TMPDIR/tdcr-firmware
#
# Writes OUT_DIR/tdcr_uno_sim. Run it on the firmware from ../build.sh:
#   OUT_DIR/tdcr_uno_sim OUT_DIR/tdcr_rig.elf --port /tmp/ttyUNO --log /tmp/uno.log
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
OUT="${1:-${TMPDIR:-/tmp}/tdcr-firmware}"
mkdir -p "$OUT"
CFLAGS=$(pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
# the shared libsimavr.so (Debian's libsimavr2); the static one would need libelf-dev too
${CC:-cc} -O2 -Wall -Wextra -std=gnu11 $CFLAGS "$HERE/harness.c" -o "$OUT/tdcr_uno_sim" \
    -lsimavr -lutil
echo "built $OUT/tdcr_uno_sim"
