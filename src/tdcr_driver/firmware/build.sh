#!/usr/bin/env bash
# Build the tdcr_rig sketch for the Arduino Uno (ATmega328P, 16 MHz) with Debian's AVR
# toolchain and Arduino core (apt-get install --no-install-recommends gcc-avr avr-libc
# arduino-core-avr), without the Arduino IDE:
#
#   src/tdcr_driver/firmware/build.sh [OUT_DIR]     # default: $TMPDIR/tdcr-firmware
#
# Writes OUT_DIR/tdcr_rig.elf and .hex and prints avr-size's flash/RAM use. Users with
# arduino-cli: `arduino-cli compile --fqbn arduino:avr:uno src/tdcr_driver/firmware/tdcr_rig`
# and `arduino-cli upload -p /dev/ttyACM0 --fqbn arduino:avr:uno ...`.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
OUT="${1:-${TMPDIR:-/tmp}/tdcr-firmware}"
ARDUINO="${ARDUINO_AVR:-/usr/share/arduino/hardware/arduino/avr}"
CORE="$ARDUINO/cores/arduino"
WIRE="$ARDUINO/libraries/Wire/src"
mkdir -p "$OUT/obj"

MCU=(-mmcu=atmega328p -DF_CPU=16000000L -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR)
INC=(-I"$CORE" -I"$ARDUINO/variants/standard" -I"$WIRE" -I"$WIRE/utility")
# gcc-avr 5.4's float.h lacks DECIMAL_DIG, which the core's WString.cpp uses.
COMMON=(-Os -g -w -ffunction-sections -fdata-sections -flto -DDECIMAL_DIG=__DECIMAL_DIG__)
CXXFLAGS=(-std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics)

objs=()
compile() {  # source, object
    case "$1" in
        *.c) avr-gcc -c -std=gnu11 "${COMMON[@]}" "${MCU[@]}" "${INC[@]}" "$1" -o "$2" ;;
        *.S) avr-gcc -c -x assembler-with-cpp "${COMMON[@]}" "${MCU[@]}" "${INC[@]}" "$1" -o "$2" ;;
        *) avr-g++ -c "${COMMON[@]}" "${CXXFLAGS[@]}" "${MCU[@]}" "${INC[@]}" "$1" -o "$2" ;;
    esac
    objs+=("$2")
}

cp "$HERE/tdcr_rig/tdcr_rig.ino" "$OUT/tdcr_rig.cpp"
compile "$OUT/tdcr_rig.cpp" "$OUT/obj/tdcr_rig.o"
for src in "$CORE"/*.c "$CORE"/*.cpp "$CORE"/*.S "$WIRE"/*.cpp "$WIRE"/utility/*.c; do
    compile "$src" "$OUT/obj/$(basename "$src").o"
done
avr-gcc -Os -flto -fuse-linker-plugin -Wl,--gc-sections "${MCU[@]}" "${objs[@]}" -lm \
    -o "$OUT/tdcr_rig.elf"
avr-objcopy -O ihex -R .eeprom "$OUT/tdcr_rig.elf" "$OUT/tdcr_rig.hex"
avr-size --format=avr --mcu=atmega328p "$OUT/tdcr_rig.elf"
