"""Tracking sources picked by URL, one small backend per system behind `Source`:

  vrpn://NAME@host[:port][?transport=tcp|udp]   NAME: tracker, "A,B" for several, none = all;
                                                every URL to one host:port shares a connection
  natnet://host[:command_port][?local=IP&mode=auto|multicast|unicast&group=IP&data_port=N]
  replay://path.csv[?speed=N&loop=1]            a recording made with --record
  sim://NAME[,NAME...][?rate=Hz&radius=m&speed=m/s]  synthetic circling bodies, no server
"""
from __future__ import annotations

from urllib.parse import parse_qs, unquote

from .base import RawPose, Sink, Source

SCHEMES = ("vrpn", "natnet", "replay", "sim")
_QUERY_KEYS = {"vrpn": {"transport"}, "natnet": {"local", "mode", "group", "data_port"},
               "replay": {"speed", "loop"}, "sim": {"rate", "radius", "speed"}}


class SourceUrlError(ValueError):
    pass


def _split(url: str) -> tuple[str, str, dict[str, str]]:
    scheme, sep, rest = url.partition("://")
    if not sep or scheme not in SCHEMES:
        raise SourceUrlError(f"source {url!r}: scheme must be one of {', '.join(s + '://' for s in SCHEMES)}")
    rest, _, query = rest.partition("?")
    params: dict[str, str] = {}
    for k, v in parse_qs(query, keep_blank_values=True, strict_parsing=False).items():
        if k not in _QUERY_KEYS[scheme]:
            raise SourceUrlError(f"source {url!r}: unknown parameter {k!r} "
                                 f"(known: {', '.join(sorted(_QUERY_KEYS[scheme]))})")
        params[k] = v[-1]
    return scheme, rest, params


def _host_port(text: str, default: int, url: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = text, str(default)
    if not host:
        raise SourceUrlError(f"source {url!r}: no host")
    try:
        p = int(port)
        if not 0 < p < 65536:
            raise ValueError
    except ValueError:
        raise SourceUrlError(f"source {url!r}: bad port {port!r}") from None
    return host, p


def _number(params, key, cast, default, url):
    if key not in params:
        return default
    try:
        return cast(params[key])
    except ValueError:
        raise SourceUrlError(f"source {url!r}: {key}={params[key]!r} is not a number") from None


def open_sources(urls: list[str], rejects) -> list[Source]:
    """Sources for the URLs; VRPN URLs naming the same server and transport share one
    connection. Raises SourceUrlError with the offending URL."""
    from .natnet import NatNetSource
    from .replay import ReplaySource
    from .synthetic import SyntheticSource
    from .vrpn import TRANSPORTS, VrpnSource

    out: list[Source] = []
    vrpn: dict[tuple, list] = {}
    for url in urls:
        scheme, rest, params = _split(url)
        if scheme == "vrpn":
            names_part, at, where = rest.rpartition("@")
            host, port = _host_port(where, 3883, url)
            transport = params.get("transport", "tcp")
            if transport not in TRANSPORTS:
                raise SourceUrlError(f"source {url!r}: transport must be one of {TRANSPORTS}")
            names = [unquote(n) for n in names_part.split(",") if n] if at else []
            group = vrpn.setdefault((host, port, transport), [url, set(), False])
            group[1].update(names)
            group[2] = group[2] or not names  # a URL without a name asks for every tracker
        elif scheme == "natnet":
            host, port = _host_port(rest, 1510, url)
            mode = params.get("mode", "auto")
            try:
                out.append(NatNetSource(url, rejects, host, port, local=params.get("local"),
                                        mode=mode, group=params.get("group"),
                                        data_port=_number(params, "data_port", int, None, url)))
            except ValueError as e:
                raise SourceUrlError(f"source {url!r}: {e}") from None
        elif scheme == "sim":
            try:
                out.append(SyntheticSource(url, rejects, [unquote(n) for n in rest.split(",") if n],
                                           rate=_number(params, "rate", float, 100.0, url),
                                           radius=_number(params, "radius", float, 0.3, url),
                                           speed=_number(params, "speed", float, 0.2, url)))
            except ValueError as e:
                raise SourceUrlError(f"source {url!r}: {e}") from None
        else:
            path = unquote(rest)
            if not path:
                raise SourceUrlError(f"source {url!r}: no file")
            try:
                out.append(ReplaySource(url, rejects, path, speed=_number(params, "speed", float, 1.0, url),
                                        loop=params.get("loop", "0") in ("1", "true", "yes")))
            except (OSError, ValueError) as e:
                raise SourceUrlError(f"source {url!r}: {e}") from None
    for (host, port, transport), (url, names, everything) in vrpn.items():
        out.append(VrpnSource(url, rejects, host, port, None if everything else names, transport))
    return out


__all__ = ["RawPose", "Sink", "Source", "SourceUrlError", "open_sources", "SCHEMES"]
