"""Polling waits for the tests: a condition that another thread or process makes true."""

from __future__ import annotations

import time


def wait_until(predicate, timeout_s: float, period_s: float = 0.005):
    """Poll ``predicate`` every ``period_s`` until its value is truthy or ``timeout_s`` passed;
    its last value (falsy after the timeout)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(period_s)


def wait_for(predicate, timeout_s: float, period_s: float = 0.005) -> bool:
    """Poll ``predicate`` until true or ``timeout_s`` passed; whether it came true."""
    return bool(wait_until(predicate, timeout_s, period_s))
