"""The FCC side of GCS links: the mission protocol, telemetry, commands, parameters."""
