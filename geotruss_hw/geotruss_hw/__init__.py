"""GeoTrussRover hardware interface: CAN protocol, module emulator and hardware bridge."""
