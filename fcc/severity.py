"""How serious an event the flight logic reports is: a domain value, mapped to MAV_SEVERITY at the GCS endpoint.

The levels are syslog's (RFC 5424), the same scale MAVLink's MAV_SEVERITY was taken from.
"""

from __future__ import annotations

from enum import IntEnum


class Severity(IntEnum):
    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7
