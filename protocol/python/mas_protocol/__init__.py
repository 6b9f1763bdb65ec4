"""Python side of the e-puck multi-agent system's wire formats.

`bus`: Zenoh payload codec (protocol/bus.md); `serial`: e-puck serial protocol client codec
(protocol/serial.md); `vectors`: reader of the shared golden vectors; `clock`: the mission
clock; `zsession`: opening Zenoh sessions the same way in every component; `rejects`: counted,
rate-limited rejection of bad input.
"""
