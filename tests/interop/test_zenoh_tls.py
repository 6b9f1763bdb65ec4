"""TLS between the Python components and the C++ agent host: a Python session listens on a
tls/ endpoint with a certificate signed by a test CA, and the C++ shim, configured by an ordinary
Zenoh JSON5 file naming that CA, connects and receives bus payloads intact."""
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
