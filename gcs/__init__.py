"""A MAVLink ground-station library and command line (issue 5 onward)."""
