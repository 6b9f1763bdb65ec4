"""The live view (`epuck-mas sim --view`): a Foxglove WebSocket client, speaking the protocol the
Foxglove app speaks (subprotocol foxglove.sdk.v1 or foxglove.websocket.v1, advertise ->
subscribe -> binary message frames, protobuf well-known schemas decoded with the schema the
server advertises), checks that the map, the poses and the status arrive with real content."""
import base64
import contextlib
import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from websockets.sync.client import connect

from cli_helpers import REPO, SMALL_WORLD, cli_env, run_cli
from mas_cli import view
from mas_protocol import bus, zsession

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]   # what the Foxglove app offers


class FoxgloveClient:
    """Subscribes to every channel the server advertises and keeps each topic's messages,
    decoded (JSON, or protobuf from the advertised FileDescriptorSet) to plain dicts."""

    def __init__(self, url: str):
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(url, subprotocols=SUBPROTOCOLS, open_timeout=20))
        self.channels: dict[int, dict] = {}
        self.messages: dict[str, list] = {}
        self.server_info = None
        self._classes: dict[str, type] = {}
        self._cv = threading.Condition()
        self._sub = 0
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    self._on_text(json.loads(frame))
                elif frame[0] == 0x01:      # message data: opcode, u32 subscription, u64 time, payload
                    sub, _t = struct.unpack_from("<IQ", frame, 1)
                    ch = self.channels[sub]
                    msg = self._decode(ch, frame[13:])
                    with self._cv:
                        self.messages.setdefault(ch["topic"], []).append(msg)
                        self._cv.notify_all()
        except Exception:   # connection closed by the test or the server
            pass

    def _on_text(self, d: dict):
        if d["op"] == "serverInfo":
            self.server_info = d
        elif d["op"] == "advertise":
            subs = []
            for ch in d["channels"]:
                self._sub += 1
                self.channels[self._sub] = ch
                subs.append({"id": self._sub, "channelId": ch["id"]})
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def _decode(self, ch: dict, data: bytes):
        if ch["encoding"] == "json":
            return json.loads(data)
        assert ch["encoding"] == "protobuf", ch
        cls = self._classes.get(ch["schemaName"])
        if cls is None:
            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(ch["schema"]))
            pool = descriptor_pool.DescriptorPool()
            for f in fds.file:
                pool.Add(f)
            cls = self._classes[ch["schemaName"]] = message_factory.GetMessageClass(
                pool.FindMessageTypeByName(ch["schemaName"]))
        return json_format.MessageToDict(cls.FromString(data), preserving_proto_field_name=True)

    def schema_of(self, topic: str) -> str | None:
        return next((c["schemaName"] for c in self.channels.values() if c["topic"] == topic), None)

    def wait(self, topic: str, ok=lambda m: True, timeout: float = 60.0):
        """The latest message on topic for which ok(message) holds; fails after timeout."""
        end = time.monotonic() + timeout
        with self._cv:
            while True:
                for m in reversed(self.messages.get(topic, [])):
                    if ok(m):
                        return m
                left = end - time.monotonic()
                assert left > 0, (f"no matching message on {topic} within {timeout} s; topics "
                                  f"{sorted(self.messages)}; last: {str(self.messages.get(topic, [])[-1:])[:800]}")
                self._cv.wait(min(left, 0.5))

    def close(self):
        self._stack.close()
        self._thread.join(timeout=5)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _grid(msg: dict) -> tuple[list[str], np.ndarray]:
    """Field names and cells (rows along z, columns along x, fields) of a decoded foxglove.Grid."""
    data = np.frombuffer(base64.b64decode(msg["data"]), np.uint8)
    names = [f["name"] for f in sorted(msg["fields"], key=lambda f: f.get("offset", 0))]
    return names, data.reshape(-1, msg["column_count"], msg["cell_stride"])


def _robot(status: dict, rid: int) -> dict:
    return next(r for r in status["robots"] if r["id"] == rid)


def _start_viewer(endpoint: str, *extra: str) -> tuple[subprocess.Popen, str, list[str]]:
    """The viewer process, its URL once ready, and its output (read on as it comes)."""
    proc = subprocess.Popen([sys.executable, "-u", "-m", "mas_cli.view", "--connect", endpoint, "--port", "0",
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=cli_env())
    lines = []
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"viewer ready (ws://\S+)", line)
        if m:
            threading.Thread(target=lambda: [lines.append(x) for x in proc.stdout], daemon=True).start()
            return proc, m.group(1), lines
    raise AssertionError(f"the viewer did not start: {''.join(lines)}")


def test_viewer_republishes_the_bus_and_counts_bad_payloads():
    """Bus payloads made with the project's codecs over a real Zenoh session: the map arrives as
    a foxglove.Grid of the map's size with its cells, the pose in metres in the arena frame, the
    camera target, the escape and the camera-off event in the robot's status; junk and unknown
    robots are counted by reason and the viewer keeps serving."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    server = zsession.open_rendezvous(endpoint)
    proc, url, lines = _start_viewer(endpoint, "--robots", "1,2")
    client = None
    try:
        client = FoxgloveClient(url)
        assert client.wait("/status", timeout=20)["viewer"]["rejected"] == {}
        occ = np.full((60, 90), 127, np.uint8)
        occ[10:20, 30:40] = 254          # an obstacle: x 10..20 cm, z 30..40 cm
        occ[0:5, :] = 0                  # free along the x = 0 wall
        visits = np.zeros_like(occ)
        visits[0:5, :] = 3
        t0 = time.time()
        m = bus.MapMsg(7, t0, 60, 90, 1.0, 0.0, 0.0, 2, 0.0833, 70, occ, visits)
        pose = bus.Pose(1, 1, 0.0, t0, 15.0, 12.0, 1.5707964, True)
        obs = bus.Observation(1, 1, t0, [bus.ObsEntry(bus.SENSOR_CAMERA, 0, 16.0, 70.0),
                                         bus.ObsEntry(bus.SENSOR_PROX, 2, 5.0, 5.0)])
        hb = bus.Heartbeat(1, 1, t0, bus.ROLE_AGENT, bus.STATE_RUNNING, 1000)
        tel = bus.Telemetry(1, 1, t0, 1.0, 1.0, 0.0, 1.57, 100, 100, bus.MODE_PLANNER, bus.LINK_UP, 0,
                            10, 3, 1, 4, 2, 12.5)
        junk = [("mas/pose/1", b"\x00junk"), ("mas/map", m.encode()[:60]), ("mas/telemetry/1", bytes([ord("T"), bus.VERSION + 1, 1, 0])),
                ("mas/pose/9", bus.Pose(9, 1, 0.0, t0, 1.0, 1.0, 0.0, True).encode()),
                ("mas/pose/2", pose.encode())]      # robot 1's pose on robot 2's key
        end = time.monotonic() + 60
        grid = None
        while grid is None:
            for key, payload in [("mas/map", m.encode()), ("mas/pose/1", pose.encode()),
                                 ("mas/heartbeat/agent/1", hb.encode()), ("mas/telemetry/1", tel.encode()), *junk]:
                server.put(key, payload)
            try:
                grid = client.wait("/map/occupancy", timeout=0.5)
            except AssertionError:
                assert time.monotonic() < end, "no map in 60 s"
        # The viewer's subscriptions are known to the bus now: one-shot messages reach it.
        # an agent's events on its own key (and camera off on the run key, as older agent hosts sent it)
        server.put("mas/event/agent/1", bus.Event(1, 1, t0, 3.0, 0.08, bus.EVENT_ESCAPE, "stuck: no new cells").encode())
        server.put("mas/event", bus.Event(1, 1, t0, 3.0, 0.08, bus.EVENT_CAMERA_OFF, "no camera frames").encode())
        server.put("mas/obs/1", obs.encode())
        names, cells = _grid(grid)
        assert grid["frame_id"] == "arena" and grid["column_count"] == 60 and cells.shape[0] == 90
        assert names == ["occupancy", "explored", "visits"]
        assert abs(grid["cell_size"]["x"] - 0.01) < 1e-9
        occ_fg = cells[:, :, 0].T        # back to the bus layout (rows along x)
        assert np.array_equal(occ_fg, occ)
        assert cells[35, 15, 1] == 1 and cells[50, 30, 1] == 0 and cells[50, 2, 1] == 1   # explored
        assert cells[50, 2, 2] == 3

        body = client.wait("/robots", lambda u: any(e["id"] == "robot_1" for e in u.get("entities", [])))
        ent = next(e for e in body["entities"] if e["id"] == "robot_1")
        pos = ent["cylinders"][0]["pose"]["position"]
        assert abs(pos["x"] - 0.15) < 1e-6 and abs(pos["y"] - 0.12) < 1e-6
        p = client.wait("/robots/1/pose")["pose"]
        assert abs(p["position"]["x"] - 0.15) < 1e-6
        assert abs(p["orientation"]["z"] - np.sin(np.pi / 4)) < 1e-5    # heading 90 deg: a yaw about +z
        assert client.schema_of("/robots") == "foxglove.SceneUpdate"
        assert client.schema_of("/map/occupancy") == "foxglove.Grid"

        det = client.wait("/detections", lambda u: u["entities"][0].get("spheres"), timeout=20)
        spheres = det["entities"][0]["spheres"]
        assert len(spheres) == 1 and abs(spheres[0]["pose"]["position"]["y"] - 0.70) < 1e-6
        trail = client.wait("/robots/trails", lambda u: u.get("entities"), timeout=20)["entities"][0]
        assert trail["id"] == "trail_1" and abs(trail["lines"][0]["points"][0]["x"] - 0.15) < 1e-6
        log = client.wait("/events", lambda e: "escape" in e["message"], timeout=20)
        assert log["name"] == "robot 1" and "stuck: no new cells" in log["message"]

        def complete(s):
            r = _robot(s, 1)
            return r.get("mode") and r["heartbeat"] == "running" and s["viewer"]["rejected"].get("unknown_robot")
        status = client.wait("/status", complete, timeout=30)
        r1 = _robot(status, 1)
        assert r1["mode"] == "planner" and r1["link"] == "up" and r1["link_errors"] == 2
        assert r1["escapes"] == 1 and r1["last_escape"] == "stuck: no new cells"
        assert r1["camera"] == "off: no camera frames"
        assert status["explored_fraction"] == pytest.approx(0.0833, abs=1e-6) and status["map_step"] == 70
        rej = status["viewer"]["rejected"]
        assert rej["bad_kind"] >= 1 and rej["bad_size"] >= 1 and rej["bad_version"] >= 1
        assert rej["unknown_robot"] >= 1 and rej["bad_value"] >= 1
        assert [x["id"] for x in status["robots"]] == [1, 2]    # robot 9 is not shown
        assert proc.poll() is None
    finally:
        if client:
            client.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        server.close()
    end = time.monotonic() + 10
    while not any("viewer stopped" in x for x in lines) and time.monotonic() < end:
        time.sleep(0.1)
    out = "".join(lines)
    assert proc.returncode == 0, out
    assert "viewer stopped" in out and "rejected {" in out, out


def test_viewer_port_in_use_is_a_clear_error():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "mas_cli.view", "--connect", "tcp/127.0.0.1:9",
                            "--port", str(port)], capture_output=True, text=True, env=cli_env(), timeout=60)
    assert r.returncode == 1
    assert f"cannot serve on 127.0.0.1:{port}" in r.stderr and "--view-port" in r.stderr


@pytest.mark.slow
def test_sim_view_port_in_use_fails_the_start_with_the_reason(tmp_path):
    """`sim --view` on a port something else holds: no mission, the viewer's own reason and the
    option to change, nothing left running."""
    from procs import wait_none_with
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = run_cli("sim", "--robots", "1", "--world", SMALL_WORLD, "--time-scale", "1", "--quiet",
                    "--run-dir", str(tmp_path / "run"), "--view", "--view-port", str(port), timeout=180)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "viewer exited with status 1 before it was ready" in r.stderr
    assert f"cannot serve on 127.0.0.1:{port}" in r.stderr and "--view-port" in r.stderr
    assert "Traceback" not in r.stderr
    assert wait_none_with(str(tmp_path / "run")) == []


def test_view_flags_on_sim_and_lab():
    from mas_cli.__main__ import build_parser
    for argv in (["sim", "--view"], ["lab", "lab.toml", "--view", "--view-port", "9000"]):
        a = build_parser().parse_args(argv)
        assert a.view and a.view_port == (9000 if argv[0] == "lab" else 8765)
    assert not build_parser().parse_args(["sim"]).view


def test_layout_shows_the_viewer_topics():
    """The shipped layout: a 3D panel with the map and robots, a coverage plot, the status as raw
    messages, and every topic it names is one the viewer publishes."""
    with open(view.LAYOUT, encoding="utf-8") as f:
        layout = json.load(f)
    panels = layout["configById"]
    three_d = next(v for k, v in panels.items() if k.startswith("3D!"))
    assert {"/map/occupancy", "/robots", "/robots/trails", "/detections"} <= set(three_d["topics"])
    plot = next(v for k, v in panels.items() if k.startswith("Plot!"))
    assert plot["paths"][0]["value"] == "/map/coverage.explored_fraction"
    assert next(v for k, v in panels.items() if k.startswith("RawMessages!"))["topicPath"] == "/status"
    published = {"/map/occupancy", "/map/coverage", "/robots", "/robots/trails", "/detections", "/tf",
                 "/status", "/events"}
    named = set(three_d["topics"]) | {plot["paths"][0]["value"].split(".")[0]} | {
        v.get("topicPath") or v.get("topicToRender") for k, v in panels.items() if not k[:3] in ("3D!", "Plo")}
    assert named <= published, named - published
    for doc in view.__doc__, :
        for topic in published:
            assert topic in doc


@pytest.mark.slow
def test_sim_view_serves_the_live_mission(tmp_path):
    """`epuck-mas sim --view` with one robot on the small arena: the Foxglove client sees the map
    at the world's size (60 x 90 cells of 1 cm) filling in, the robot's trail starting where the
    world placed it (15, 12) cm, the robot's heartbeat, mode and camera in the status; Ctrl-C
    stops the viewer with the mission."""
    run_dir = tmp_path / "run"
    argv = [sys.executable, "-m", "mas_cli", "sim", "--robots", "1", "--world", SMALL_WORLD, "--time-scale", "1",
            "--completion", "0.55", "--time-limit", "300", "--run-dir", str(run_dir), "--quiet",
            "--view", "--view-port", "0"]
    env = cli_env()
    env.pop("MAS_TIME_ORIGIN", None)
    proc = subprocess.Popen(argv, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out: list[str] = []
    client = None
    try:
        client = FoxgloveClient(_live_view_url(proc, out))
        grid = client.wait("/map/occupancy", timeout=120)
        names, cells = _grid(grid)
        assert grid["column_count"] == 60 and cells.shape[:2] == (90, 60)
        assert abs(grid["cell_size"]["x"] - 0.01) < 1e-9 and names[:2] == ["occupancy", "explored"]
        trail = client.wait("/robots/trails", lambda u: u.get("entities"), timeout=120)["entities"][0]
        first = trail["lines"][0]["points"][0]
        assert abs(first["x"] - 0.15) < 0.02 and abs(first["y"] - 0.12) < 0.02, first
        status = client.wait("/status", lambda s: _robot(s, 1).get("mode") and _robot(s, 1)["heartbeat"] == "running"
                             and "server/0" in s["components"], timeout=120)
        r1 = _robot(status, 1)
        assert 0 <= r1["x_cm"] <= 60 and 0 <= r1["z_cm"] <= 90 and r1["link"] == "up"
        assert r1["camera"] in ("on", "no frames yet") or r1["camera"].startswith(("idle", "off: ")), r1
        # The map fills in: explored cells around the robot, and the coverage plot rises.
        grid = client.wait("/map/occupancy", lambda g: _grid(g)[1][:, :, 1].sum() > 50, timeout=120)
        cov = client.wait("/map/coverage", lambda c: c["explored_fraction"] > 0.0, timeout=60)
        assert cov["explored_fraction"] <= 1.0
        assert status["viewer"]["rejected"] == {}
        pids = _pids(run_dir)
        assert "viewer" in pids
        layout = json.loads((run_dir / "foxglove-layout.json").read_text())   # placed for the small arena
        cam = next(v for k, v in layout["configById"].items() if k.startswith("3D!"))["cameraState"]
        assert cam["targetOffset"][:2] == [0.3, 0.45] and f"layout {run_dir / 'foxglove-layout.json'}" in "".join(out)
        _frozen_viewer_does_not_hold_the_bus(run_dir, pids["viewer"], client)
    finally:
        if client:
            client.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=90)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    text = "".join(out)
    assert "viewer" in pids and not _alive(pids["viewer"]), text[-3000:]
    log = (run_dir / "logs" / "viewer.log").read_text()
    assert "viewer stopped" in log, log[-2000:]


@pytest.mark.slow
def test_sim_view_on_the_secure_bus(tmp_path):
    """`sim --view --zenoh-config DIR` (mutual TLS, access rules; epuck-mas certs): the viewer
    joins with its own certificate, not a plain endpoint, and serves the map and the robot."""
    certs = tmp_path / "certs"
    r = run_cli("certs", "--out", str(certs), "--robots", "1", "--port", str(_free_port()),
                "--listen-host", "127.0.0.1", timeout=120)
    assert r.returncode == 0, r.stderr
    run_dir = tmp_path / "run"
    argv = [sys.executable, "-m", "mas_cli", "sim", "--robots", "1", "--world", SMALL_WORLD, "--time-scale", "1",
            "--time-limit", "300", "--run-dir", str(run_dir), "--quiet", "--view", "--view-port", "0",
            "--zenoh-config", str(certs)]
    proc = subprocess.Popen(argv, cwd=REPO, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, client = [], None
    try:
        client = FoxgloveClient(_live_view_url(proc, out))
        grid = client.wait("/map/occupancy", timeout=120)
        assert grid["column_count"] == 60
        body = client.wait("/robots", lambda u: any(e["id"] == "robot_1" for e in u.get("entities", [])), timeout=60)
        pos = next(e for e in body["entities"] if e["id"] == "robot_1")["cylinders"][0]["pose"]["position"]
        assert 0 < pos["x"] < 0.6 and 0 < pos["y"] < 0.9
        pids = _pids(run_dir)
        cmdline = open(f"/proc/{pids['viewer']}/cmdline", "rb").read().split(b"\0")
        assert str(certs / "viewer.json5").encode() in cmdline and b"--connect" not in cmdline, cmdline
    finally:
        if client:
            client.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=90)


def _pids(run_dir, timeout: float = 120.0) -> dict:
    """pids.json, which the tool writes once every component is up."""
    end = time.monotonic() + timeout
    while True:
        try:
            return json.loads((run_dir / "pids.json").read_text())
        except (FileNotFoundError, ValueError):
            assert time.monotonic() < end, "no pids.json"
            time.sleep(0.2)


def _live_view_url(proc: subprocess.Popen, out: list[str]) -> str:
    """The URL the tool prints for --view; the rest of its output is collected in `out`."""
    for line in proc.stdout:
        out.append(line)
        m = re.search(r"live view: open (ws://\S+) in Foxglove", line)
        if m:
            threading.Thread(target=lambda: [out.append(x) for x in proc.stdout], daemon=True).start()
            return m.group(1)
    raise AssertionError("".join(out))


@pytest.mark.slow
def test_lab_view_shows_a_camera_off_robot(tmp_path):
    """`epuck-mas lab --view` against one HIL robot whose camera cannot fit its polled link
    (the agent host says so on the bus): the status names the reason, with the robot's link up,
    its heartbeat and its mocap tracking; the pose is the HIL's robot in the arena."""
    from test_lab import POLL, _Hil
    hil = _Hil(tmp_path)
    poll = tmp_path / "poll.toml"
    poll.write_text(POLL)
    argv = [sys.executable, "-m", "mas_cli", "lab", str(hil.lab_file(tmp_path)), "--run-dir", str(tmp_path / "run"),
            "--agent-config", str(poll), "--allow-no-camera", "--time-limit", "40", "--quiet", "--view",
            "--view-port", "0"]
    proc = subprocess.Popen(argv, cwd=REPO, env=cli_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out, client = [], None
    try:
        client = FoxgloveClient(_live_view_url(proc, out))
        status = client.wait("/status", lambda s: _robot(s, 1)["camera"].startswith("off: ")
                             and _robot(s, 1).get("tracking") == "ok", timeout=120)
        r1 = _robot(status, 1)
        assert "image strips cannot fit" in r1["camera"], r1
        assert r1["heartbeat"] in ("running", "degraded") and r1["link"] == "up" and r1["tracking_rate_hz"] > 0, r1
        assert 0 < r1["x_cm"] < 120 and 0 < r1["z_cm"] < 240, r1
        log = client.wait("/events", lambda e: "camera off" in e["message"], timeout=30)
        assert log["name"] == "robot 1"
    finally:
        if client:
            client.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=90)
        finally:
            hil.stop()
    assert "viewer stopped" in (tmp_path / "run" / "logs" / "viewer.log").read_text()


def _frozen_viewer_does_not_hold_the_bus(run_dir, viewer_pid: int, client: FoxgloveClient) -> None:
    """The viewer stopped (SIGSTOP) for 10 wall s: the state server still publishes its map at its
    rate and the agent's telemetry flows (seen by a bus client of the test), and the viewer serves
    again once continued. (Reliable BLOCK keys it subscribes to, obs and event, would wait on it
    only once the socket buffers between it and the state server are full; by hand, a viewer
    stopped for two minutes did not slow a mission.)"""
    log = (run_dir / "logs" / "viewer.log").read_text()
    endpoint = re.search(r"--connect (\S+)", log).group(1)
    seen = {"map": [], "telemetry": []}
    session = zsession.open_client(endpoint)
    subs = [session.declare_subscriber("mas/map", lambda s: seen["map"].append(bus.decode(s.payload.to_bytes()).stamp)),
            session.declare_subscriber("mas/telemetry/*", lambda s: seen["telemetry"].append(time.monotonic()))]
    before = client.wait("/status")["viewer"]["received"]["map"]
    os.kill(viewer_pid, signal.SIGSTOP)
    try:
        time.sleep(10)
        maps, tel = list(seen["map"]), len(seen["telemetry"])
    finally:
        os.kill(viewer_pid, signal.SIGCONT)
        for sub in subs:
            sub.undeclare()
        session.close()
    span = maps[-1] - maps[0]            # mission seconds
    assert span > 5 and (len(maps) - 1) / span > 8.0, f"{len(maps)} maps over {span:.1f} mission s"
    assert tel >= 40, f"{tel} telemetry samples in 10 s"
    client.wait("/status", lambda s: s["viewer"]["received"]["map"] > before + 20, timeout=60)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_an_agent_event_must_come_on_its_robots_key():
    """Robot 2 cannot put an escape in robot 1's row, nor a run event, through event/agent/2."""
    state = view.LiveState("mas", [1, 2])
    state.on_sample("mas/event/agent/2", bus.Event(1, 0, 1.0, 1.0, 0.1, bus.EVENT_ESCAPE, "forged").encode())
    state.on_sample("mas/event/agent/2", bus.Event(2, 1, 1.0, 1.0, 0.1, bus.EVENT_ABORT, "forged").encode())
    state.on_sample("mas/event/agent/2", bus.Event(2, 2, 1.0, 1.0, 0.1, bus.EVENT_ESCAPE, "stuck").encode())
    assert state.rejects.snapshot() == {"bad_value": 2}
    assert state.robots[2].escapes == 1 and state.robots[2].last_escape == "stuck"
    assert 1 not in state.robots or state.robots[1].escapes == 0
    assert state.run_event is None


def test_state_without_a_robot_list_is_bounded():
    """A viewer joining a bus on its own (no --robots) shows the robots it hears, up to
    MAX_ROBOTS; more are unknown_robot. A trail stays within TRAIL_POINTS and keeps its ends."""
    state = view.LiveState("mas")
    for rid in range(1, view.MAX_ROBOTS + 6):
        state.on_sample(f"mas/pose/{rid}", bus.Pose(rid, 1, 0.0, 1.0, 10.0, 10.0, 0.0, True).encode())
    assert len(state.robots) == view.MAX_ROBOTS
    assert state.rejects.snapshot() == {"unknown_robot": 5}
    for i in range(3 * view.TRAIL_POINTS):
        state.on_sample("mas/pose/1", bus.Pose(1, i, 0.0, 1.0 + i, 10.0 + i, 10.0, 0.0, True).encode())
    trail = state.trails()[1]
    assert len(trail) <= view.TRAIL_POINTS
    assert trail[0] == (10.0, 10.0) and trail[-1][0] == pytest.approx(10.0 + 3 * view.TRAIL_POINTS - 1)
    state.on_sample("mas/pose/1", bus.Pose(1, 0, 0.0, 1.0, 500.0, 10.0, 0.0, False).encode())
    assert state.trails()[1][-1] != (500.0, 10.0)       # a pose without tracking is not drawn
    assert state.status(0.0)["robots"][0]["tracking_valid"] is False
