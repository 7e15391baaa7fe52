"""The rig's driver: a lifecycle node bridging the Arduino (motors, ADC) and the force
amplifier to ROS 2.

Default graph names (node ``driver`` in namespace ``/tdcr``; all remappable):

* publication ``tendon_tensions`` (sensor_msgs/JointState: names ``tendon_1``, ``tendon_2``,
  ``effort`` in N, header stamp at measurement; sensor-data QoS) at ``sensor_rate_hz``;
* subscription ``motor_commands`` (std_msgs/Float64MultiArray, ``data = [duty_1, duty_2]`` in
  [-1, 1], positive pulls the tendon; reliable QoS), forwarded to the Arduino every cycle;
* service ``~/tare`` (std_srvs/Trigger): amplifier offsets := mean of the last
  ``tare_samples`` raw samples;
* ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): link state, rates, errors.

Lifecycle: ``on_configure`` opens the serial link (``serial_for_url``: a device, a pty path,
``socket://...``), waits for the firmware's HELLO after the board's reset and configures it,
then starts the I/O thread, which sends RELEASE every cycle until activation; ``on_activate``
starts publishing and forwarding commands; ``on_deactivate``, ``on_cleanup`` and
``on_shutdown`` command RELEASE first, then stop and close. ``autostart`` (default true)
configures and activates by itself, retrying configure with backoff while the device is away.

Safety (the safe state is RELEASE: motors coasting, duty 0): the driver commands RELEASE when
the newest command is older than ``command_timeout_s``, when the force reading is older than
``stale_reading_s``, and releases one motor whose tension is above ``tension_limit_n`` (an
error on /diagnostics until it falls below 90 % of the limit). NaN/inf or out-of-range
commands are rejected and counted; the previous command stays (and times out). The firmware
adds its own watchdog (``watchdog_ms``) for a host that dies.

Faults (device unplugged, TCP link dropped, garbage, a silent device): the I/O thread closes
the link, reports ERROR on /diagnostics and reopens it with exponential backoff; reopening
resets the Uno, so it waits for HELLO again and resumes by itself.
"""

from __future__ import annotations

import math
import threading
import time

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from tdcr_model.nodes.diagnostics import DIAGNOSTICS_TOPIC, diagnostics
from tdcr_model.nodes.runner import spin
from tdcr_model.ros_convert import TENDON_NAMES, joint_state_from_tensions

from .. import protocol as p
from ..amplifier import AdcAmplifier, ChannelCalibration, PmxAmplifier, PmxError
from ..device_clock import DeviceClock
from ..links import Backoff, Link, LinkError

HELLO_REQUEST_PERIOD_S = 0.25   # protocol.md: HELLO_REQUEST every 250 ms until HELLO
OVER_LIMIT_CLEAR_FRACTION = 0.9  # an over-limit release clears below 90 % of the limit
RATE_WINDOW_S = 1.0


class LinkState:
    DISCONNECTED = "disconnected"
    HANDSHAKE = "handshake"
    CONNECTED = "connected"


class HandshakeError(LinkError):
    """No (valid) HELLO from the firmware in time."""


def _descriptor(description, *, read_only=False, lo=None, hi=None, integer=False):
    d = ParameterDescriptor(description=description, read_only=read_only)
    if lo is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    return d


class DriverNode(LifecycleNode):
    """Lifecycle driver of the tendon rig (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("driver", namespace=kwargs.pop("namespace", "tdcr"), **kwargs)
        self._declare_parameters()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._lock = threading.RLock()           # link, amplifier, state below
        self._link: Link | None = None
        self._pmx: PmxAmplifier | None = None
        self._amplifier = None
        self._decoder = p.Decoder()
        self._device_clock = DeviceClock()
        self._seq = p.SequenceCounter()
        self._io_thread: threading.Thread | None = None
        self._pmx_thread: threading.Thread | None = None
        self._stop_io = threading.Event()
        self._active = False
        self.link_state = LinkState.DISCONNECTED
        self._link_error = "not configured"
        self._hello: p.Hello | None = None
        self._device_status: p.Status | None = None
        self._command = (0.0, 0.0)
        self._command_time = -math.inf           # time.monotonic() of the newest command
        self._last_reading_time = -math.inf
        self._last_rx_time = -math.inf
        self._tensions = (math.nan, math.nan)
        self._over_limit = [False, False]
        self._sent_duties = (0, 0)
        self._rates = {"readings": [], "commands_in": [], "frames_out": []}
        self._stats = {"rejected_commands": 0, "command_timeouts": 0, "over_limit_events": 0,
                       "stale_readings": 0, "reconnects": 0, "link_failures": 0,
                       "device_resets": 0, "pmx_errors": 0, "released_cycles": 0}
        self._was_timed_out = True
        self._was_stale = True

        self._io_group = MutuallyExclusiveCallbackGroup()
        self._diag_group = MutuallyExclusiveCallbackGroup()
        self._lifecycle_group = MutuallyExclusiveCallbackGroup()  # autostart may wait for HELLO
        self._pub_tensions = self.create_lifecycle_publisher(
            JointState, "tendon_tensions", qos_profile_sensor_data)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               QoSProfile(depth=10))
        self.create_subscription(Float64MultiArray, "motor_commands", self._on_command,
                                 QoSProfile(depth=10), callback_group=self._io_group)
        self.create_service(Trigger, "~/tare", self._on_tare, callback_group=self._io_group)
        self.create_timer(self._param("diagnostics_period_s"), self._publish_diagnostics,
                          callback_group=self._diag_group)
        self._autostart_backoff = Backoff(self._param("reconnect.initial_delay_s"),
                                          self._param("reconnect.max_delay_s"))
        self._autostart_timer = None
        self._spent_timers: list = []
        if self._param("autostart"):
            self._autostart_timer = self.create_timer(0.0, self._autostart,
                                                      callback_group=self._lifecycle_group)

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        d = self.declare_parameter
        d("port", "/dev/ttyACM0", _descriptor(
            "serial_for_url URL of the Arduino: /dev/ttyACM0, a pty path, socket://host:port",
            read_only=True))
        d("baudrate", p.BAUD_RATE, _descriptor("serial speed (baud)", read_only=True,
                                               lo=1200, hi=2000000, integer=True))
        d("autostart", True, _descriptor(
            "configure and activate at start-up (no `ros2 lifecycle` needed)", read_only=True))
        d("sensor_rate_hz", 100.0, _descriptor(
            "rate of the ADC frames, of tendon_tensions and of commands to the board (Hz)",
            read_only=True, lo=1.0, hi=1000.0))
        d("watchdog_ms", 200, _descriptor(
            "firmware watchdog: releases the motors without a valid command (ms)",
            read_only=True, lo=10, hi=10000, integer=True))
        d("command_timeout_s", 0.15, _descriptor(
            "a motor command older than this is replaced by RELEASE (s)", lo=0.01, hi=10.0))
        d("stale_reading_s", 0.1, _descriptor(
            "a force reading older than this makes the driver command RELEASE (s)",
            lo=0.01, hi=10.0))
        d("tension_limit_n", 45.0, _descriptor(
            "hard per-tendon tension limit: above it that motor is released (N)",
            lo=0.1, hi=50.0))
        d("motor_polarity", [1, 1], _descriptor(
            "per motor +1/-1: sign that makes a positive duty pull its tendon", read_only=True))
        d("hello_timeout_s", 5.0, _descriptor(
            "longest wait for the firmware's HELLO after opening the port (s)", read_only=True,
            lo=0.1, hi=60.0))
        d("silence_timeout_s", 0.5, _descriptor(
            "no valid frame for this long: the link is closed and reopened (s)", read_only=True,
            lo=0.05, hi=60.0))
        d("reconnect.initial_delay_s", 0.1, _descriptor(
            "first reconnect delay, doubled after each failure (s)", read_only=True,
            lo=0.01, hi=10.0))
        d("reconnect.max_delay_s", 1.0, _descriptor("longest reconnect delay (s)", read_only=True,
                                                    lo=0.01, hi=60.0))
        d("amplifier", "adc", _descriptor(
            "force amplifier wiring: adc (PMX analog outputs into the Arduino ADC) or pmx "
            "(PMX over Ethernet, ASCII on TCP port 55000)", read_only=True))
        d("adc.offset_counts", [102.0, 102.0], _descriptor(
            "per-channel ADC reading at zero tension (counts)"))
        d("adc.gain_n_per_count", [1.0 / 18.0, 1.0 / 18.0], _descriptor(
            "per-channel tension per ADC count (N/count)"))
        d("pmx.url", "socket://192.168.1.100:55000", _descriptor(
            "serial_for_url URL of the PMX command interface", read_only=True))
        d("pmx.value_query", "MSV?", _descriptor(
            "PMX command answered by both channels' measured values (see the PMX manual)",
            read_only=True))
        d("pmx.setup_commands", [""], _descriptor(
            "PMX commands sent after connecting, each answered 0 (empty strings skipped)",
            read_only=True))
        d("pmx.timeout_s", 0.2, _descriptor("PMX answer timeout (s)", read_only=True,
                                            lo=0.01, hi=10.0))
        d("pmx.offset", [0.0, 0.0], _descriptor("per-channel PMX value at zero tension"))
        d("pmx.gain_n_per_unit", [1.0, 1.0], _descriptor(
            "per-channel tension per PMX unit (N/unit)"))
        d("tare_samples", 50, _descriptor("samples averaged by ~/tare (-)", read_only=True,
                                          lo=1, hi=10000, integer=True))
        d("diagnostics_period_s", 0.1, _descriptor("period of /diagnostics (s)", read_only=True,
                                                   lo=0.02, hi=60.0))

    def _param(self, name):
        return self.get_parameter(name).value

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate live changes; a new calibration applies to the amplifier at once."""
        new = {prm.name: prm.value for prm in params}
        kind = self._param("amplifier")
        for prefix, off_key, gain_key in (("adc", "adc.offset_counts", "adc.gain_n_per_count"),
                                          ("pmx", "pmx.offset", "pmx.gain_n_per_unit")):
            if off_key not in new and gain_key not in new:
                continue
            try:
                cal = _calibration(new.get(off_key, self._param(off_key)),
                                   new.get(gain_key, self._param(gain_key)), prefix)
            except (ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=f"{prefix}: {exc}")
            with self._lock:
                if self._amplifier is not None and kind == prefix:
                    self._amplifier.calibration = tuple(cal)
        if "amplifier" in new and new["amplifier"] not in ("adc", "pmx"):
            return SetParametersResult(successful=False,
                                       reason="amplifier must be 'adc' or 'pmx'")
        return SetParametersResult(successful=True)

    def _make_amplifier(self):
        kind = self._param("amplifier")
        samples = self._param("tare_samples")
        if kind == "adc":
            cal = _calibration(self._param("adc.offset_counts"),
                               self._param("adc.gain_n_per_count"), "adc")
            return AdcAmplifier(cal, samples), None
        if kind == "pmx":
            cal = _calibration(self._param("pmx.offset"), self._param("pmx.gain_n_per_unit"),
                               "pmx")
            pmx = PmxAmplifier(self._param("pmx.url"), self._param("pmx.value_query"),
                               [c for c in self._param("pmx.setup_commands") if c],
                               self._param("pmx.timeout_s"), cal, samples)
            return pmx, pmx
        raise ValueError(f"amplifier must be 'adc' or 'pmx', got {kind!r}")

    # ------------------------------------------------------------------ lifecycle
    def _autostart(self) -> None:
        """One-shot timer: configure + activate; on failure, again after a backoff delay."""
        self._autostart_timer.cancel()
        for timer in self._spent_timers:   # destroyed here, never inside their own callback
            self.destroy_timer(timer)
        self._spent_timers = [self._autostart_timer]
        if self._state_label() == "unconfigured":
            self.trigger_configure()
        if self._state_label() == "inactive":
            self.trigger_activate()
        if self._state_label() == "unconfigured":
            delay = self._autostart_backoff.failed()
            self._autostart_timer = self.create_timer(delay, self._autostart,
                                                      callback_group=self._lifecycle_group)
        else:
            self._autostart_backoff.succeeded()

    def _state_label(self) -> str:
        try:
            return self._state_machine.current_state[1]
        except AttributeError:  # pragma: no cover - rclpy internals changed
            return "unknown"

    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            amplifier, pmx = self._make_amplifier()
        except ValueError as exc:
            self.get_logger().error(f"configure: {exc}")
            return TransitionCallbackReturn.FAILURE
        link = Link(self._param("port"), self._param("baudrate"), read_timeout_s=0.005)
        with self._lock:
            self._amplifier, self._pmx, self._link = amplifier, pmx, link
        try:
            self._connect()
        except LinkError as exc:
            self._set_link_down(str(exc))
            self.get_logger().warn(f"configure failed: {exc}", throttle_duration_sec=5.0)
            link.close()
            return TransitionCallbackReturn.FAILURE
        if pmx is not None:
            try:
                pmx.open()
            except PmxError as exc:
                self.get_logger().warn(f"PMX not reachable yet ({exc}); retrying in the "
                                       "background")
        self._stop_io.clear()
        self._io_thread = threading.Thread(target=self._io_loop, name="driver-io", daemon=True)
        self._io_thread.start()
        if pmx is not None:
            self._pmx_thread = threading.Thread(target=self._pmx_loop, name="driver-pmx",
                                                daemon=True)
            self._pmx_thread.start()
        h = self._hello
        self.get_logger().info(
            f"configured: {link.url}, firmware {'.'.join(map(str, h.firmware_version))}, "
            f"protocol {h.protocol_version}, amplifier {amplifier.kind}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        with self._lock:
            self._command_time = -math.inf   # commands from before activation do not count
            self._active = True
        self.get_logger().info("active: forwarding motor_commands, publishing tendon_tensions")
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self._deactivate_io()
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._release_and_close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self._release_and_close()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self._release_and_close()
        return TransitionCallbackReturn.SUCCESS

    def _deactivate_io(self) -> None:
        with self._lock:
            self._active = False
            self._command = (0.0, 0.0)
            self._send_release()

    def _release_and_close(self) -> None:
        """RELEASE first, then stop the threads and close the links."""
        self._deactivate_io()
        self._stop_io.set()
        for t in (self._io_thread, self._pmx_thread):
            if t is not None and t is not threading.current_thread():
                t.join(timeout=2.0)
        self._io_thread = self._pmx_thread = None
        with self._lock:
            self._send_release()
            if self._link is not None:
                self._link.close()
            if self._pmx is not None:
                self._pmx.close()
            self.link_state = LinkState.DISCONNECTED
            self._link_error = "closed"

    def shutdown_hardware(self) -> None:
        """For main(): the process ends, so leave the motors released."""
        self._release_and_close()

    # ------------------------------------------------------------------ link
    def _connect(self) -> None:
        """Open the port, wait for HELLO (the board resets on open) and configure it."""
        link = self._link
        with self._lock:
            self.link_state = LinkState.HANDSHAKE
        link.open()
        self._decoder.reset()
        self._device_clock.reset()
        deadline = time.monotonic() + self._param("hello_timeout_s")
        next_request = time.monotonic()
        hello = None
        while hello is None:
            now = time.monotonic()
            if now > deadline:
                raise HandshakeError(f"no HELLO from {link.url} within "
                                     f"{self._param('hello_timeout_s')} s")
            if self._stop_io.is_set() and self._io_thread is not None:
                raise HandshakeError("stopping")
            if now >= next_request:
                link.write(p.encode(p.HelloRequest(), self._seq.next()))
                next_request = now + HELLO_REQUEST_PERIOD_S
            for frame in self._decoder.feed(link.read()):
                if isinstance(frame.message, p.Hello):
                    hello = frame.message
        if hello.protocol_version != p.PROTOCOL_VERSION:
            link.close()
            raise HandshakeError(f"firmware speaks protocol {hello.protocol_version}, this "
                                 f"driver {p.PROTOCOL_VERSION}")
        period_ms = max(1, round(1000.0 / self._param("sensor_rate_hz")))
        link.write(p.encode(p.Configure(period_ms, self._param("watchdog_ms")),
                            self._seq.next()))
        link.write(p.encode(p.Release(), self._seq.next()))
        with self._lock:
            self._hello = hello
            self.link_state = LinkState.CONNECTED
            self._link_error = ""
            now = time.monotonic()
            self._last_rx_time = now
            self._last_reading_time = now if self._pmx is None else self._last_reading_time
            if self._amplifier is not None:
                self._amplifier.forget_samples()

    def _set_link_down(self, reason: str) -> None:
        with self._lock:
            if self.link_state == LinkState.CONNECTED:
                self._stats["link_failures"] += 1
            self.link_state = LinkState.DISCONNECTED
            self._link_error = reason
            self._tensions = (math.nan, math.nan)

    def _send_release(self) -> None:
        link = self._link
        if link is None or not link.is_open:
            return
        try:
            link.write(p.encode(p.Release(), self._seq.next()))
            self._sent_duties = (0, 0)
        except LinkError:
            pass  # the link is down: the firmware's watchdog (or no power) releases

    # ------------------------------------------------------------------ I/O thread
    def _io_loop(self) -> None:
        backoff = Backoff(self._param("reconnect.initial_delay_s"),
                          self._param("reconnect.max_delay_s"))
        period_s = 1.0 / self._param("sensor_rate_hz")
        silence_s = self._param("silence_timeout_s")
        next_command = time.monotonic()
        while not self._stop_io.is_set():
            if self.link_state != LinkState.CONNECTED:
                delay = backoff.failed()
                if self._stop_io.wait(delay):
                    break
                try:
                    self._connect()
                except LinkError as exc:
                    self._set_link_down(str(exc))
                    self._link.close()
                    continue
                backoff.succeeded()
                with self._lock:
                    self._stats["reconnects"] += 1
                self.get_logger().info(f"link to {self._link.url} restored")
                next_command = time.monotonic()
                continue
            try:
                data = self._link.read()
                now = time.monotonic()
                if data:
                    self._handle_bytes(data, now)
                if now - self._last_rx_time > silence_s:
                    raise LinkError(f"device silent for more than {silence_s} s")
                if now >= next_command:
                    self._send_cycle_command(now)
                    next_command = max(next_command + period_s, now - period_s)
            except LinkError as exc:
                self.get_logger().error(f"link lost: {exc}", throttle_duration_sec=2.0)
                self._set_link_down(str(exc))
                self._link.close()

    def _handle_bytes(self, data: bytes, now: float) -> None:
        read_ns = self.get_clock().now().nanoseconds   # when these bytes were read
        for frame in self._decoder.feed(data):
            msg = frame.message
            self._last_rx_time = now
            if isinstance(msg, p.AdcReading):
                # measurement time: the sample's device time mapped to the node's clock
                stamp_ns = self._device_clock.to_host_ns(msg.device_time_us, read_ns)
                if self._pmx is None:
                    self._new_reading((msg.counts_1, msg.counts_2), now, stamp_ns)
            elif isinstance(msg, p.Status):
                with self._lock:
                    self._device_status = msg
            elif isinstance(msg, p.Hello):   # the board reset behind our back: configure it
                self._device_clock.reset()
                with self._lock:
                    self._stats["device_resets"] += 1
                period_ms = max(1, round(1000.0 / self._param("sensor_rate_hz")))
                self._link.write(p.encode(p.Configure(period_ms, self._param("watchdog_ms")),
                                          self._seq.next()))

    def _new_reading(self, raw, now: float, stamp_ns: int) -> None:
        limit = self._param("tension_limit_n")
        with self._lock:
            tensions = self._amplifier.raw_to_tensions_n(raw)
            self._tensions = tensions
            self._last_reading_time = now
            self._rates["readings"].append(now)
            for k, t in enumerate(tensions):
                if t > limit and not self._over_limit[k]:
                    self._over_limit[k] = True
                    self._stats["over_limit_events"] += 1
                    self.get_logger().error(
                        f"{TENDON_NAMES[k]}: {t:.2f} N above the limit {limit} N: released")
                elif self._over_limit[k] and t < OVER_LIMIT_CLEAR_FRACTION * limit:
                    self._over_limit[k] = False
            over = any(self._over_limit)
            active = self._active
        if over:
            self._send_cycle_command(now)    # release now, not at the next cycle
        if active:
            sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
            try:
                msg = joint_state_from_tensions(*tensions, Time(sec=sec, nanosec=nsec))
            except ValueError as exc:  # never a NaN reading on the topic
                self.get_logger().error(f"reading not published: {exc}",
                                        throttle_duration_sec=1.0)
                return
            self._pub_tensions.publish(msg)

    def _send_cycle_command(self, now: float) -> None:
        """One command per cycle: the newest command if it is fresh, else RELEASE."""
        with self._lock:
            duties = self._safe_duties(now)
            link = self._link
            polarity = self._param("motor_polarity")
            if duties == (0.0, 0.0):
                frame = p.encode(p.Release(), self._seq.next())
                counts = (0, 0)
                self._stats["released_cycles"] += 1
            else:
                counts = tuple(int(s) * p.duty_to_counts(d)
                               for s, d in zip(polarity, duties, strict=True))
                frame = p.encode(p.MotorCommand(*counts), self._seq.next())
            link.write(frame)
            self._sent_duties = counts
            self._rates["frames_out"].append(now)

    def _safe_duties(self, now: float) -> tuple[float, float]:
        if not self._active:
            return (0.0, 0.0)
        timed_out = now - self._command_time > self._param("command_timeout_s")
        if timed_out and not self._was_timed_out and self._command_time > -math.inf:
            self._stats["command_timeouts"] += 1
        self._was_timed_out = timed_out
        stale = now - self._last_reading_time > self._param("stale_reading_s")
        if stale and not self._was_stale:
            self._stats["stale_readings"] += 1
        self._was_stale = stale
        if timed_out or stale:
            return (0.0, 0.0)
        return tuple(0.0 if self._over_limit[k] else self._command[k] for k in range(2))

    # ------------------------------------------------------------------ PMX thread
    def _pmx_loop(self) -> None:
        period_s = 1.0 / self._param("sensor_rate_hz")
        backoff = Backoff(self._param("reconnect.initial_delay_s"),
                          self._param("reconnect.max_delay_s"))
        pmx = self._pmx
        next_poll = time.monotonic()
        while not self._stop_io.is_set():
            if not pmx.is_open:
                if self._stop_io.wait(backoff.failed()):
                    break
                try:
                    pmx.open()
                    backoff.succeeded()
                except PmxError as exc:
                    with self._lock:
                        self._stats["pmx_errors"] += 1
                    self.get_logger().warn(f"PMX: {exc}", throttle_duration_sec=5.0)
                continue
            wait = next_poll - time.monotonic()
            if wait > 0 and self._stop_io.wait(wait):
                break
            next_poll = max(next_poll + period_s, time.monotonic() - period_s)
            sent_ns = self.get_clock().now().nanoseconds
            try:
                raw = pmx.read_raw()
            except PmxError as exc:
                with self._lock:
                    self._stats["pmx_errors"] += 1
                self.get_logger().warn(f"PMX: {exc}", throttle_duration_sec=5.0)
                continue
            # measurement time: the middle of the query's round trip
            stamp_ns = (sent_ns + self.get_clock().now().nanoseconds) // 2
            self._new_reading(raw, time.monotonic(), stamp_ns)

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg: Float64MultiArray) -> None:
        data = list(msg.data)
        problem = None
        if len(data) != 2:
            problem = f"needs 2 duties, got {len(data)}"
        elif not all(math.isfinite(v) for v in data):
            problem = f"not finite: {data}"
        elif not all(-1.0 <= v <= 1.0 for v in data):
            problem = f"outside [-1, 1]: {data}"
        if problem:
            with self._lock:
                self._stats["rejected_commands"] += 1
            self.get_logger().warn(f"motor_commands rejected ({problem}); previous command "
                                   "kept", throttle_duration_sec=2.0)
            return
        now = time.monotonic()
        with self._lock:
            self._command = (float(data[0]), float(data[1]))
            self._command_time = now
            self._rates["commands_in"].append(now)

    def _on_tare(self, request, response):
        with self._lock:
            if self._amplifier is None:
                response.success, response.message = False, "not configured"
                return response
            if time.monotonic() - self._last_reading_time > self._param("stale_reading_s"):
                response.success, response.message = False, "no fresh force readings"
                return response
            result = self._amplifier.tare()
        response.success, response.message = result.success, result.message
        if result.success:
            self.get_logger().info(result.message)
        return response

    # ------------------------------------------------------------------ diagnostics
    def _rate(self, key: str, now: float) -> float:
        times = self._rates[key]
        while times and now - times[0] > RATE_WINDOW_S:
            times.pop(0)
        return len(times) / RATE_WINDOW_S

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        with self._lock:
            s = dict(self._stats)
            dec = self._decoder.stats
            dev = self._device_status
            state = self.link_state
            values = {
                "lifecycle state": self._state_label(),
                "link state": state,
                "port": self._param("port"),
                "link error": self._link_error,
                "amplifier": self._param("amplifier"),
                "reading rate (Hz)": f"{self._rate('readings', now):.1f}",
                "command rate in (Hz)": f"{self._rate('commands_in', now):.1f}",
                "frames to device (Hz)": f"{self._rate('frames_out', now):.1f}",
                "tension_1 (N)": f"{self._tensions[0]:.3f}",
                "tension_2 (N)": f"{self._tensions[1]:.3f}",
                "sent duty_1 (counts)": self._sent_duties[0],
                "sent duty_2 (counts)": self._sent_duties[1],
                "crc errors (host)": dec.crc_errors,
                "bad headers (host)": dec.bad_headers,
                "garbage bytes (host)": dec.garbage_bytes,
                "lost frames (host)": dec.sequence_gaps,
                "crc errors (device)": dev.crc_errors if dev else "",
                "watchdog trips (device)": dev.watchdog_trips if dev else "",
                "device status flags": f"0x{int(dev.flags):02x}" if dev else "",
                "over limit": ",".join(n for n, o in zip(TENDON_NAMES, self._over_limit,
                                                         strict=True) if o),
                **{k.replace("_", " "): v for k, v in s.items()},
            }
            fault = dev is not None and bool(dev.flags & p.StatusFlag.DRIVER_FAULT)
            lifecycle = values["lifecycle state"]
            if lifecycle == "unconfigured" and self._link_error in ("not configured",
                                                                    "closed"):
                level, message = DiagnosticStatus.WARN, "unconfigured: link closed"
            elif state != LinkState.CONNECTED:
                level, message = DiagnosticStatus.ERROR, f"link {state}: {self._link_error}"
            elif any(self._over_limit):
                level, message = DiagnosticStatus.ERROR, "tension above the limit: released"
            elif fault:
                level, message = DiagnosticStatus.ERROR, "motor driver fault"
            elif self._active and self._was_timed_out and self._command_time > -math.inf:
                level, message = DiagnosticStatus.WARN, "motor commands timed out: released"
            elif self._active and self._was_stale:
                level, message = DiagnosticStatus.WARN, "stale force reading: released"
            else:
                level, message = DiagnosticStatus.OK, "ok"
        self._pub_diag.publish(diagnostics(self, "rig", str(values["port"]), level, message,
                                           values))


def _calibration(offsets, gains, prefix) -> list[ChannelCalibration]:
    """Per-channel calibration from the parameters (ValueError naming what is wrong)."""
    if len(offsets) != 2 or len(gains) != 2:
        raise ValueError(f"{prefix} offsets and gains need 2 values each, got "
                         f"{len(offsets)} and {len(gains)}")
    return [ChannelCalibration(float(o), float(g)) for o, g in zip(offsets, gains, strict=True)]


def main(args=None) -> None:
    rclpy.init(args=args)
    node = DriverNode()
    # two threads: the link's reader and the command cycle never wait for each other's
    # callbacks; the motors are released and the link closed when it stops
    spin(node, on_stop=node.shutdown_hardware, executor=MultiThreadedExecutor(num_threads=2))


if __name__ == "__main__":  # pragma: no cover
    main()
