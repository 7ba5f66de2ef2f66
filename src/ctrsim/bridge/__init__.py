"""The scheme flown by autopilots over MAVLink (SPEC R24): the bridge
(ctrsim.bridge.mavlink) and a small MAVLink vehicle for tests and demos
(ctrsim.bridge.fake_vehicle). Both need the `mavlink` extra."""
