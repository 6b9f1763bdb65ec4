"""Linux network namespaces joined by veth pairs on one bridge, so a test can spread the
mission's processes over "machines" (docs/multi-machine.md): a hub namespace holds the bridge,
every host namespace one veth to it with an address 10.77.0.<n>/24. Nothing is added to the
test's own namespace. Names are unique per instance; close() removes everything, and the
processes still inside the namespaces are killed by pid first."""
from __future__ import annotations

import os
import secrets
import signal
import subprocess
import time

SUBNET = "10.77.0"


class NetnsUnavailable(RuntimeError):
    """The kernel or the user cannot make network namespaces here (an OS-dependent skip)."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip() or r.returncode}")
    return r


def probe() -> None:
    """Raise NetnsUnavailable unless namespaces, veth pairs and a bridge can be made here."""
    if os.geteuid() != 0:
        raise NetnsUnavailable("needs root (ip netns add)")
    try:
        subprocess.run(["ip", "-V"], capture_output=True, check=True, timeout=10)
    except (OSError, subprocess.SubprocessError) as e:
        raise NetnsUnavailable(f"iproute2 `ip` not usable: {e}") from None
    net = Net()
    try:
        net.add_host("probe")
    except RuntimeError as e:
        raise NetnsUnavailable(f"the kernel refuses network namespaces or veth pairs: {e}") from None
    finally:
        net.close()


class Net:
    def __init__(self) -> None:
        self.tag = secrets.token_hex(3)                   # 6 hex: veth names stay <= 15 chars
        self.hub = f"mas{self.tag}-hub"
        self.hosts: dict[str, str] = {}                   # host -> namespace
        self.addr: dict[str, str] = {}                    # host -> IPv4 address
        self._hub_end: dict[str, str] = {}                # host -> its veth end in the hub
        self._made: list[str] = []
        _ip("netns", "add", self.hub)
        self._made.append(self.hub)
        _ip("-n", self.hub, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.hub, "link", "set", "br0", "up")

    def add_host(self, name: str) -> str:
        """A namespace `mas<tag>-<name>` with lo and eth0 up on the bridge; returns its address."""
        ns = f"mas{self.tag}-{name}"
        n = len(self.hosts) + 1
        a, b = f"v{self.tag}{n}h", f"v{self.tag}{n}n"
        _ip("netns", "add", ns)
        self._made.append(ns)
        _ip("link", "add", a, "netns", self.hub, "type", "veth", "peer", "name", b, "netns", ns)
        _ip("-n", self.hub, "link", "set", a, "master", "br0", "up")
        _ip("-n", ns, "link", "set", b, "name", "eth0")
        _ip("-n", ns, "addr", "add", f"{SUBNET}.{n}/24", "dev", "eth0")
        _ip("-n", ns, "link", "set", "eth0", "up")
        _ip("-n", ns, "link", "set", "lo", "up")
        self.hosts[name], self.addr[name], self._hub_end[name] = ns, f"{SUBNET}.{n}", a
        return self.addr[name]

    def wrap(self, host: str, argv: list[str]) -> list[str]:
        """argv run inside the host's namespace (`ip netns exec` execs it: same pid)."""
        return ["ip", "netns", "exec", self.hosts[host], *argv]

    def partition(self, host: str) -> None:
        """Cut the host off the bridge (its cable pulled: no carrier, packets go nowhere)."""
        _ip("-n", self.hub, "link", "set", self._hub_end[host], "down")

    def heal(self, host: str) -> None:
        _ip("-n", self.hub, "link", "set", self._hub_end[host], "up")

    def _pids(self, ns: str) -> list[int]:
        r = _ip("netns", "pids", ns, check=False)
        return [int(p) for p in r.stdout.split() if p.isdigit()]

    def close(self) -> None:
        """Kill what still runs inside (by pid), then delete every namespace made. Idempotent."""
        for ns in reversed(self._made):
            for sig in (signal.SIGTERM, signal.SIGKILL):
                pids = self._pids(ns)
                for pid in pids:
                    try:
                        os.kill(pid, sig)
                    except ProcessLookupError:
                        pass
                if not pids:
                    break
                time.sleep(1.0)
            _ip("netns", "del", ns, check=False)
        self._made.clear()
