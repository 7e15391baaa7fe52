"""The Arduino sketch: its protocol constants agree with protocol.py, and it builds for the
Uno with Debian's AVR toolchain within the Uno's flash and RAM (skipped where the toolchain
is not installed: apt-get install --no-install-recommends gcc-avr avr-libc arduino-core-avr)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from support.processes import ROOT

from tdcr_driver import protocol as p

FIRMWARE = ROOT / "src" / "tdcr_driver" / "firmware"
SKETCH = FIRMWARE / "tdcr_rig" / "tdcr_rig.ino"
UNO_FLASH_BYTES = 32256     # 32 KiB less the 512-byte Optiboot bootloader
UNO_RAM_BYTES = 2048
STACK_RESERVE_BYTES = 512   # left free for the stack and Serial/Wire buffers at run time


def _defines() -> dict[str, int]:
    out = {}
    for name, value in re.findall(r"^#define (\w+) (0x[0-9A-Fa-f]+|\d+)\b", SKETCH.read_text(),
                                  re.M):
        out[name] = int(value, 0)
    return out


def test_sketch_constants_match_the_protocol_module():
    d = _defines()
    assert bytes([d["SYNC_0"], d["SYNC_1"]]) == p.SYNC
    assert d["PROTOCOL_VERSION"] == p.PROTOCOL_VERSION
    assert (d["HEADER_SIZE"], d["MAX_PAYLOAD"], d["DUTY_MAX"]) == (
        p.HEADER_SIZE, p.MAX_PAYLOAD, p.DUTY_MAX)
    for name in ("HELLO_REQUEST", "MOTOR_COMMAND", "RELEASE", "CONFIGURE", "HELLO", "STATUS",
                 "ADC"):
        assert d[f"T_{name}"] == p.MessageType[name], name
    for flag in p.StatusFlag:
        assert d[f"F_{flag.name}"] == flag.value, flag.name
    assert d["DEFAULT_WATCHDOG_MS"] == 200 and d["DEFAULT_SAMPLE_PERIOD_MS"] == 10


@pytest.mark.skipif(shutil.which("avr-gcc") is None
                    or not Path("/usr/share/arduino/hardware/arduino/avr/cores").is_dir(),
                    reason="AVR toolchain / Arduino core not installed")
def test_firmware_builds_and_fits_the_uno(tmp_path):
    run = subprocess.run([str(FIRMWARE / "build.sh"), str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert (tmp_path / "tdcr_rig.hex").is_file()
    flash = int(re.search(r"Program:\s+(\d+) bytes", run.stdout).group(1))
    ram = int(re.search(r"Data:\s+(\d+) bytes", run.stdout).group(1))
    print(f"firmware: flash {flash} B of {UNO_FLASH_BYTES}, static RAM {ram} B of "
          f"{UNO_RAM_BYTES}")
    assert flash <= UNO_FLASH_BYTES
    assert ram <= UNO_RAM_BYTES - STACK_RESERVE_BYTES
