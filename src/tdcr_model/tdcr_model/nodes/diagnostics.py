"""``/diagnostics`` of the stack's nodes: one DiagnosticArray per report, with one status named
``<node's full name>: <what>``, its level and message, and key-value pairs (values as text)."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["DIAGNOSTICS_TOPIC", "diagnostics"]

#: The topic every node reports on (absolute: one aggregator for the whole graph).
DIAGNOSTICS_TOPIC = "/diagnostics"


def diagnostics(node, what: str, hardware_id: str, level, message: str,
                values: Mapping[str, object], stamp=None) -> DiagnosticArray:
    """The report of ``node``: ``level`` a DiagnosticStatus level (OK, WARN, ERROR, STALE),
    ``stamp`` a Time message (default: the node's clock now)."""
    status = DiagnosticStatus(name=f"{node.get_fully_qualified_name()}: {what}",
                              hardware_id=hardware_id, level=level, message=message)
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
    return array
