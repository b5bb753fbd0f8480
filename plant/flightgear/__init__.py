"""FlightGear output: the plant's truth as FlightGear's native FDM packets or multiplayer position messages.

``pose``: one vehicle's truth as FlightGear wants it (geodetic, Euler angles and rates, body-frame values);
``fdm`` and ``multiplayer``: pure packers of the two wire formats; ``sender``: the UDP thread that sends the latest
state at a fixed wall-clock rate. docs/flightgear.md has the formats, the flags and the ``fgfs`` command lines.
"""
