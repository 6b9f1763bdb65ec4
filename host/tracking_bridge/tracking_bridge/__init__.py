"""Tracking bridge: motion-capture streams (VRPN, NatNet, replay) onto the bus as arena-frame
poses and per-body tracking status (protocol/bus.md, protocol/frames.md)."""
__version__ = "0.1.0"
