"""Wire-level motion-capture servers of the HIL stub: native VRPN and NatNet 3.x/4.x, fed by
the caller (the world's ground truth); they serve exactly what they are told."""
from .natnet_server import NatNetServer
from .vrpn_server import VrpnServer

__all__ = ["VrpnServer", "NatNetServer"]
