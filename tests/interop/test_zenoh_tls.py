"""TLS between the Python components and the C++ agent host: a Python session listens on a
tls/ endpoint with a certificate signed by a test CA, and the C++ shim, configured by an ordinary
Zenoh JSON5 file naming that CA, connects and receives bus payloads intact.

Then the secure lab bus (docs/secure-bus.md) as `epuck-mas certs` makes it: mutual TLS and the
access rules on the state server's session. A peer without a certificate, or with one from
another authority, cannot join; a peer with the wrong identity can neither publish nor read what
it may not. Every refusal is checked beside the same exchange that is allowed: the same session's
permitted publication, and the same key from the component that owns it, do arrive."""
from __future__ import annotations

import json
import shutil
import socket
import subprocess
import time

import pytest
import zenoh

from mas_protocol import bus


def _certs(d):
    if not shutil.which("openssl"):
        pytest.fail("openssl is needed to make the test certificates")

    def sh(cmd):
        subprocess.run(cmd, shell=True, check=True, cwd=d, capture_output=True)
    sh("openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 -subj /CN=mas-test-ca")
    sh("openssl req -newkey rsa:2048 -nodes -keyout srv.key -out srv.csr -subj /CN=localhost")
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    sh("openssl x509 -req -in srv.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out srv.pem -days 2 -extfile ext.cnf")


def _port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _server_config(d, port) -> zenoh.Config:
    """The Python side (as the state server would be): listens on TLS with the test certificate."""
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([f"tls/localhost:{port}"]))
    cfg.insert_json5("transport/link/tls/listen_private_key", json.dumps(str(d / "srv.key")))
    cfg.insert_json5("transport/link/tls/listen_certificate", json.dumps(str(d / "srv.pem")))
    return cfg


def _agent_config(d, port, ca):
    """An agent host's ordinary JSON5 config: a TLS client trusting `ca`."""
    path = d / "agent.json5"
    path.write_text('{ mode: "client", connect: { endpoints: ["tls/localhost:%d"] }, '
                    'scouting: { multicast: { enabled: false } }, '
                    'transport: { link: { tls: { root_ca_certificate: "%s" } } } }' % (port, ca))
    return path


def test_cpp_agent_side_receives_over_tls(cpp_peer, tmp_path):
    _certs(tmp_path)
    port = _port()
    cfg = _server_config(tmp_path, port)
    agent_cfg = _agent_config(tmp_path, port, tmp_path / "ca.pem")
    with zenoh.open(cfg) as s:
        p = cpp_peer("--config", str(agent_cfg), "sub", "mas/pose/*", "5", "15000")
        p.expect("ready")
        sent = [bus.Pose(4, i, 1.0 + i, 2.0, 3.0, 4.0, 0.5, True).encode() for i in range(5)]
        got = []
        deadline = time.monotonic() + 15
        while len(got) < 5 and time.monotonic() < deadline:
            # Until the TLS session is up, puts go nowhere: resend the next one not yet seen.
            s.put("mas/pose/4", sent[len(got)])
            try:
                line = p.line(0.5)
            except AssertionError:
                continue
            got.append(line)
        assert len(got) == 5
        for i, line in enumerate(got):
            tag, key, hexed, verdict, *_ = line.split(" ")
            assert (tag, key, verdict) == ("sample", "mas/pose/4", "ok")
            assert bytes.fromhex(hexed) == sent[i]


def test_cpp_refuses_a_server_its_ca_did_not_sign(cpp_peer, tmp_path):
    _certs(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    _certs(other)
    port = _port()
    cfg = _server_config(tmp_path, port)
    agent_cfg = _agent_config(tmp_path, port, other / "ca.pem")
    with zenoh.open(cfg):
        p = cpp_peer("--config", str(agent_cfg), "sub", "mas/pose/*", "1", "3000")
        p.proc.wait(timeout=30)
        assert p.proc.returncode != 0          # a client that cannot reach its router fails to open


# ---- the secure lab bus: mutual TLS and access control ------------------------------------

ROBOTS = [1, 2]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Certificates and configs made as `epuck-mas certs` makes them, and the state server's
    session opened from its config as the state server opens it (zsession.open_rendezvous)."""
    from mas_cli import secure
    from mas_protocol import zsession
    d = tmp_path_factory.mktemp("secure-lab")
    secure.make_certs(str(d), ROBOTS, ["localhost"], days=2)
    secure.write_configs(str(d), ROBOTS, "localhost", _port(), listen_host="127.0.0.1")
    server = zsession.open_rendezvous(config_file=str(d / "state_server.json5"))
    yield d, server
    server.close()


class Inbox:
    """Every (key, payload) a subscriber got."""

    def __init__(self, session, key):
        self.got: list[tuple[str, bytes]] = []
        self.sub = session.declare_subscriber(key, lambda s: self.got.append(
            (str(s.key_expr), bytes(s.payload.to_bytes()))))

    def has(self, key, payload) -> bool:
        return (key, payload) in self.got


def _client(d, component):
    return zenoh.open(zenoh.Config.from_file(str(d / f"{component}.json5")))


def _exchange(puts, wanted, inboxes, settle=1.0, deadline=20.0):
    """Repeat the puts [(session, key, payload)] until every (inbox, key, payload) in `wanted`
    arrived (sessions need a moment to learn each other's declarations), then once more and
    let it settle, so what was refused had every chance to arrive."""
    end = time.monotonic() + deadline
    while not all(box.has(k, v) for box, k, v in wanted):
        assert time.monotonic() < end, f"allowed exchange never arrived: {[(k, v) for b, k, v in wanted if not b.has(k, v)]}"
        for s, k, v in puts:
            s.put(k, v)
        time.sleep(0.1)
    for s, k, v in puts:
        s.put(k, v)
    time.sleep(settle)


@pytest.mark.parametrize("publisher,key,owner", [
    ("agent_host_2", "mas/obs/1", "agent_host_1"),        # another robot's observations
    ("agent_host_1", "mas/pose/1", "tracking_bridge"),    # a robot forging poses, even its own
    ("agent_host_1", "mas/event", "epuck-mas"),           # a robot forging an abort
    ("agent_host_2", "mas/event/agent/1", "agent_host_1"),  # another robot's escape or camera off
    ("tracking_bridge", "mas/obs/1", "agent_host_1"),     # the bridge forging observations
    ("viewer", "mas/event", "epuck-mas"),                 # the read-only viewer publishing
])
def test_wrong_identity_cannot_publish(lab, publisher, key, owner):
    """The state server never sees a publication from the wrong identity, while the same key
    from its owner, and the wrong identity's own key, do arrive (so the refusal can fail)."""
    d, server = lab
    own = {"agent_host_2": "mas/obs/2", "agent_host_1": "mas/obs/1", "tracking_bridge": "mas/pose/2",
           "viewer": None}[publisher]
    inbox = Inbox(server, "mas/**")
    bad, good = _client(d, publisher), _client(d, owner)
    try:
        puts = [(bad, key, b"forged"), (good, key, b"genuine")]
        wanted = [(inbox, key, b"genuine")]
        if own:
            puts.append((bad, own, b"own"))
            wanted.append((inbox, own, b"own"))
        _exchange(puts, wanted, [inbox])
        assert not inbox.has(key, b"forged"), f"{publisher} published on {key}"
    finally:
        inbox.sub.undeclare()
        bad.close()
        good.close()


def test_an_agents_escape_event_reaches_the_server_tool_and_viewer(lab):
    """Robot 1's escape event on its own key, mas/event/agent/1, reaches the state server, the
    tool and the viewer (the same event on the run key mas/event is refused: see above); robot
    2's forged one on robot 1's key reaches none of them, and robot 2 does not read it."""
    d, server = lab
    a1, a2, tool, viewer = (_client(d, c) for c in ("agent_host_1", "agent_host_2", "epuck-mas", "viewer"))
    key = bus.key_event_agent("mas", 1)
    real = bus.Event(1, 0, 10.0, 5.0, 0.2, bus.EVENT_ESCAPE, "escape 1 random_walk: stuck").encode()
    forged = bus.Event(1, 1, 10.0, 5.0, 0.2, bus.EVENT_ESCAPE, "forged by robot 2").encode()
    at_server, at_tool, at_viewer = Inbox(server, "mas/event/agent/*"), Inbox(tool, "mas/event/agent/*"), \
        Inbox(viewer, "mas/event/agent/*")
    spy = Inbox(a2, "mas/event/agent/*")
    try:
        _exchange([(a1, key, real), (a2, key, forged)],
                  [(at_server, key, real), (at_tool, key, real), (at_viewer, key, real)], [])
        for box in (at_server, at_tool, at_viewer):
            assert not box.has(key, forged)
        assert not spy.has(key, real)            # (its own forged put it hears locally)
    finally:
        for b in (at_server, at_tool, at_viewer, spy):
            b.sub.undeclare()
        for s in (a1, a2, tool, viewer):
            s.close()


def test_only_the_state_server_publishes_maps(lab):
    """A robot's map (and the bridge's) reaches neither the other robots nor the state server;
    the state server's own map reaches the robots."""
    d, server = lab
    a1, a2, br = _client(d, "agent_host_1"), _client(d, "agent_host_2"), _client(d, "tracking_bridge")
    at_a2, at_server = Inbox(a2, "mas/map"), Inbox(server, "mas/map")
    try:
        _exchange([(a1, "mas/map", b"robot map"), (br, "mas/map", b"bridge map"), (server, "mas/map", b"server map"),
                   (a1, "mas/obs/1", b"proof a1 is up")],
                  [(at_a2, "mas/map", b"server map")], [at_a2, at_server])
        assert not at_a2.has("mas/map", b"robot map") and not at_a2.has("mas/map", b"bridge map")
        assert not at_server.has("mas/map", b"robot map") and not at_server.has("mas/map", b"bridge map")
    finally:
        for b in (at_a2, at_server):
            b.sub.undeclare()
        for s in (a1, a2, br):
            s.close()


def test_only_the_state_server_acknowledges_observations_and_only_to_their_robot(lab):
    """An acknowledgement (mas/ack/obs/<id>) makes an agent host forget the observations it
    covers: robot 2's or the bridge's forged one for robot 1 reaches neither robot 1 nor the
    state server, and robot 2 does not read robot 1's; the state server's own reaches robot 1."""
    d, server = lab
    a1, a2, br = _client(d, "agent_host_1"), _client(d, "agent_host_2"), _client(d, "tracking_bridge")
    key = bus.key_obs_ack("mas", 1)
    at_a1, spy, at_server = Inbox(a1, key), Inbox(a2, key), Inbox(server, "mas/ack/**")
    try:
        _exchange([(a2, key, b"forged by robot 2"), (br, key, b"forged by the bridge"),
                   (server, key, b"server ack"), (a1, "mas/obs/1", b"proof a1 is up")],
                  [(at_a1, key, b"server ack")], [at_a1, spy, at_server])
        assert not at_a1.has(key, b"forged by robot 2") and not at_a1.has(key, b"forged by the bridge")
        assert not at_server.has(key, b"forged by robot 2") and not at_server.has(key, b"forged by the bridge")
        assert not spy.has(key, b"server ack")
    finally:
        for b in (at_a1, spy, at_server):
            b.sub.undeclare()
        for s in (a1, a2, br):
            s.close()


def test_a_robot_cannot_read_another_robots_data(lab):
    """Robot 2 subscribing to robot 1's observations and telemetry, or to everything, gets none
    of them, while the tool reads robot 1's telemetry and robot 2 its poses."""
    d, server = lab
    a1, a2, tool, br = (_client(d, c) for c in ("agent_host_1", "agent_host_2", "epuck-mas", "tracking_bridge"))
    spy_obs, spy_tel, spy_all = Inbox(a2, "mas/obs/1"), Inbox(a2, "mas/telemetry/1"), Inbox(a2, "mas/**")
    poses, tool_tel, srv = Inbox(a2, "mas/pose/*"), Inbox(tool, "mas/telemetry/*"), Inbox(server, "mas/obs/1")
    try:
        _exchange([(a1, "mas/obs/1", b"obs"), (a1, "mas/telemetry/1", b"tel"), (br, "mas/pose/1", b"pose")],
                  [(tool_tel, "mas/telemetry/1", b"tel"), (poses, "mas/pose/1", b"pose"), (srv, "mas/obs/1", b"obs")],
                  [])
        assert spy_obs.got == [] and spy_tel.got == []
        assert ("mas/obs/1", b"obs") not in spy_all.got and ("mas/telemetry/1", b"tel") not in spy_all.got
    finally:
        for s in (a1, a2, tool, br):
            s.close()


def test_a_robot_cannot_answer_for_the_state_server(lab):
    """A robot declaring the map queryable is not asked: a late joiner's get on map/current is
    answered by the state server alone."""
    d, server = lab
    a1, a2 = _client(d, "agent_host_1"), _client(d, "agent_host_2")
    real = server.declare_queryable("mas/map/current", lambda q: q.reply("mas/map/current", b"server map"))
    fake = a2.declare_queryable("mas/map/current", lambda q: q.reply("mas/map/current", b"forged map"))
    try:
        answers: list[bytes] = []
        end = time.monotonic() + 20
        while b"server map" not in answers:
            assert time.monotonic() < end, "the state server's map was never served"
            answers += [bytes(r.ok.payload.to_bytes()) for r in a1.get("mas/map/current", timeout=2.0) if r.ok]
        for _ in range(3):
            answers += [bytes(r.ok.payload.to_bytes()) for r in a1.get("mas/map/current", timeout=2.0) if r.ok]
        assert b"forged map" not in answers
    finally:
        fake.undeclare()
        real.undeclare()
        a1.close()
        a2.close()


def _strip(d, component, out_name, drop_cert=False, endpoint=None):
    """A copy of a component's config without its certificate and key, or on another endpoint."""
    text = (d / f"{component}.json5").read_text().split("\n", 1)[1]        # the // header line
    cfg = json.loads(text)
    tls = cfg["transport"]["link"]["tls"]
    if drop_cert:
        del tls["connect_private_key"], tls["connect_certificate"]
        tls["enable_mtls"] = False
    if endpoint:
        cfg["connect"]["endpoints"] = [endpoint]
    path = d / out_name
    path.write_text(json.dumps(cfg))
    return path


def test_a_peer_without_a_certificate_cannot_join(lab):
    """A TLS client that trusts the lab CA but shows no certificate, and a plain TCP client on
    the same port, are refused; the same config with robot 1's certificate joins and publishes."""
    d, server = lab
    endpoint = json.loads((d / "agent_host_1.json5").read_text().split("\n", 1)[1])["connect"]["endpoints"][0]
    no_cert = _strip(d, "agent_host_1", "no-cert.json5", drop_cert=True)
    plain = _strip(d, "agent_host_1", "plain.json5", drop_cert=True, endpoint=endpoint.replace("tls/localhost", "tcp/127.0.0.1"))
    for path in (no_cert, plain):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            zenoh.open(zenoh.Config.from_file(str(path)))
    inbox = Inbox(server, "mas/obs/1")
    ok = zenoh.open(zenoh.Config.from_file(str(d / "agent_host_1.json5")))
    try:
        _exchange([(ok, "mas/obs/1", b"with a certificate")], [(inbox, "mas/obs/1", b"with a certificate")], [], settle=0)
    finally:
        inbox.sub.undeclare()
        ok.close()


def test_a_certificate_from_another_authority_cannot_join(lab, tmp_path):
    """A certificate with robot 1's common name, signed by another CA, is refused."""
    from mas_cli import secure
    d, _ = lab
    secure.make_certs(str(tmp_path), ROBOTS, ["localhost"], days=2)
    cfg = json.loads((d / "agent_host_1.json5").read_text().split("\n", 1)[1])
    tls = cfg["transport"]["link"]["tls"]
    tls["connect_private_key"] = str(tmp_path / "agent_host_1.key")
    tls["connect_certificate"] = str(tmp_path / "agent_host_1.pem")
    path = tmp_path / "impostor.json5"
    path.write_text(json.dumps(cfg))
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(zenoh.Config.from_file(str(path)))


def test_cpp_agent_host_with_its_certificate_publishes_only_its_own_observations(lab, cpp_peer):
    """The C++ shim loads the agent's generated config (client certificate and key, mutual TLS):
    with robot 1's identity its observations on mas/obs/1 reach the state server; with robot 2's
    the same publication is refused, while robot 2's own mas/obs/2 arrives."""
    d, server = lab
    inbox = Inbox(server, "mas/obs/*")
    try:
        def publish(component, key):
            p = cpp_peer("--config", str(d / f"{component}.json5"), "pub", key, "5", "O", key.rsplit("/", 1)[1])
            assert p.expect("sent", timeout=30) == "sent 5"
            assert p.finish() == 0
        def count(key, n):
            end = time.monotonic() + 15
            while sum(k == key for k, _ in inbox.got) < n and time.monotonic() < end:
                time.sleep(0.05)
            return sum(k == key for k, _ in inbox.got)
        publish("agent_host_1", "mas/obs/1")
        assert count("mas/obs/1", 5) == 5
        inbox.got.clear()
        publish("agent_host_2", "mas/obs/1")
        publish("agent_host_2", "mas/obs/2")
        assert count("mas/obs/2", 5) == 5          # robot 2's own, published after the refused ones
        time.sleep(0.5)
        assert [k for k, _ in inbox.got if k == "mas/obs/1"] == []
    finally:
        inbox.sub.undeclare()
