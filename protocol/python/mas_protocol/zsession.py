"""Open Zenoh sessions the same way in every Python component (protocol/bus.md, "Sessions").

Defaults: multicast scouting off; the state server listens on tcp/127.0.0.1:7447, everyone
else connects to it. A Zenoh JSON5 config file, when given, is the base and the endpoint
arguments are applied on top of it.
"""
from __future__ import annotations

import json
import os

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DEFAULT_PREFIX = "mas"


def make_config(config_file: str | None = None, *, mode: str | None = None,
                listen: list[str] | None = None, connect: list[str] | None = None) -> zenoh.Config:
    if config_file:
        if not os.path.isfile(config_file):
            raise FileNotFoundError(f"Zenoh config file not found: {config_file}")
        cfg = zenoh.Config.from_file(config_file)
    else:
        cfg = zenoh.Config()
        cfg.insert_json5("scouting/multicast/enabled", "false")
    if mode:
        cfg.insert_json5("mode", json.dumps(mode))
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return cfg


def open_session(config_file: str | None = None, *, mode: str | None = None,
                 listen: list[str] | None = None, connect: list[str] | None = None) -> zenoh.Session:
    """Open a session; raises with a clear message when the endpoint cannot be used."""
    return zenoh.open(make_config(config_file, mode=mode, listen=listen, connect=connect))


def open_rendezvous(endpoint: str = DEFAULT_ENDPOINT, config_file: str | None = None) -> zenoh.Session:
    """The state server's session: a peer that listens for everyone else."""
    return open_session(config_file, mode="peer", listen=None if config_file else [endpoint])


def open_client(endpoint: str = DEFAULT_ENDPOINT, config_file: str | None = None) -> zenoh.Session:
    """Any other component's session: connects to the rendezvous endpoint."""
    return open_session(config_file, mode="client" if not config_file else None,
                        connect=None if config_file else [endpoint])


def key(prefix: str, *parts: object) -> str:
    return "/".join([prefix, *(str(p) for p in parts)])
