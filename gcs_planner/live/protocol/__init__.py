"""Sans-IO MAVLink conversation with each vehicle (see `vehicle.py` for the sequence)."""
