"""Sans-IO MAVLink conversation with each vehicle: `sequence.py` (the states and the
sequence that brings a vehicle into the search, one table), `vehicle.py` (`VehicleLink`),
`handlers.py` (what each message from the vehicle does), `fence.py` (the fence upload)."""
