"""Configuration: TOML file and flags (flags win), unknown keys rejected by name, bad values
explained; source URLs parsed and VRPN trackers on one server grouped into one connection."""
from __future__ import annotations

import pytest

from tracking_bridge.config import ConfigError, from_args, load_file
from tracking_bridge.sources import SourceUrlError, open_sources
from tracking_bridge.sources.vrpn import VrpnSource

GOOD = """
sources = ["vrpn://Rigid Body 1@127.0.0.1:3900"]
prefix = "lab"
[zenoh]
connect = "tcp/127.0.0.1:7500"
[frame]
preset = "sim"
arena_cm = [100, 200]
[bodies]
"Rigid Body 1" = 1
"id:4" = 2
[status]
stale_after_s = 0.25
rate_min_hz = 80
"""


def test_file_then_flags(tmp_path):
    f = tmp_path / "bridge.toml"
    f.write_text(GOOD)
    cfg = from_args(["--config", str(f), "--body", "e-puck = 3=3", "--rate-band", "50:400"])
    assert cfg.prefix == "lab" and cfg.connect == "tcp/127.0.0.1:7500"
    assert cfg.bodies == {"Rigid Body 1": 1, "id:4": 2, "e-puck = 3": 3}
    assert (cfg.stale_after_s, cfg.rate_min_hz, cfg.rate_max_hz) == (0.25, 50, 400)
    t = cfg.transform()
    assert t.offset_cm == (50, 100) and t.up_axis == "y"
    cfg = from_args(["--config", str(f), "--preset", "zup", "--offset", "1,2", "--flip"])
    t = cfg.transform()
    assert (t.up_axis, t.offset_cm, t.flip) == ("z", (1, 2), True)


@pytest.mark.parametrize("text, message", [
    ("sources = []\nprefx = 'x'", "unknown key 'prefx'"),
    ("[frame]\nupaxis = 'y'", "unknown key 'frame.upaxis'"),
    ("[status]\nstale_after = 1", "unknown key 'status.stale_after'"),
    ("[status]\nstale_after_s = 'soon'", "must be a number"),
    ("[bodies]\nA = 'one'", "must be an integer"),
    ("sources = [", "not valid TOML"),
])
def test_file_errors_name_the_key(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_file(str(f))


@pytest.mark.parametrize("argv, message", [
    ([], "no tracking source"),
    (["--source", "vrpn://A@h"], "no body mapped"),
    (["--source", "vrpn://A@h", "--body", "A"], "NAME=ROBOT_ID"),
    (["--source", "vrpn://A@h", "--body", "A=1", "--body", "B=1"], "mapped twice"),
    (["--source", "vrpn://A@h", "--body", "A=70000"], "0..65534"),
    (["--source", "vrpn://A@h", "--body", "A=1", "--arena", "120by240"], "--arena"),
    (["--source", "vrpn://A@h", "--body", "A=1", "--forward-axis", "up"], "forward_axis"),
    (["--source", "vrpn://A@h", "--body", "A=1", "--rate-band", "400:50"], "empty"),
    (["--config", "/nonexistent/bridge.toml"], "cannot read config"),
])
def test_flag_errors(argv, message):
    with pytest.raises(ConfigError, match=message):
        from_args(argv)


def test_urls(rejects, tmp_path):
    srcs = open_sources(["vrpn://Rigid%20Body%201@127.0.0.1:3900", "vrpn://e-puck 2,e-puck 3@127.0.0.1:3900",
                         "vrpn://T@127.0.0.1:3900?transport=udp", "natnet://127.0.0.1:1600?mode=unicast"],
                        rejects)
    vrpn = sorted((s for s in srcs if isinstance(s, VrpnSource)), key=lambda s: s.transport)
    assert [(s.port, s.transport, s.names) for s in vrpn] == [
        (3900, "tcp", {"Rigid Body 1", "e-puck 2", "e-puck 3"}), (3900, "udp", {"T"})]
    (nat,) = [s for s in srcs if not isinstance(s, VrpnSource)]
    assert (nat.host, nat.command_port, nat.mode) == ("127.0.0.1", 1600, "unicast")
    assert open_sources(["vrpn://h"], rejects)[0].names is None  # every tracker
    for url, message in [("ftp://x", "scheme"), ("vrpn://A@h:99999", "bad port"),
                         ("vrpn://A@h?transprt=udp", "unknown parameter 'transprt'"),
                         ("natnet://h?mode=broadcast", "mode"),
                         ("replay://" + str(tmp_path / "missing.csv"), "No such file"),
                         ("replay://x.csv?speed=fast", "not a number")]:
        with pytest.raises(SourceUrlError, match=message):
            open_sources([url], rejects)


def test_cli_reports_configuration_errors_with_exit_code_2(capsys, tmp_path):
    from tracking_bridge.__main__ import main
    f = tmp_path / "bad.toml"
    f.write_text("[bodies]\n'Rigid Body 1' = 1\n[frame]\nup = 'y'\n")
    assert main(["--config", str(f), "--source", "vrpn://x@127.0.0.1"]) == 2
    assert "unknown key 'frame.up'" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["motive_lab.toml", "hil_stub.toml"])
def test_shipped_examples_load(name):
    from pathlib import Path
    cfg = from_args(["--config", str(Path(__file__).parents[1] / "examples" / name)])
    assert cfg.sources and cfg.bodies and cfg.transform()
