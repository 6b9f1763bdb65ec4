"""The HIL stub's VrpnServer checked byte by byte with a raw socket (independent of our client):
cookie, descriptions, Pos_Quat framing (length 88 = 24 + 64), UDP delivery after a UDP
description with several messages per datagram, the lob callback."""
from __future__ import annotations

import socket
import struct

from hil_stub.mocap import VrpnServer
from tb_helpers import wait_for


def read_exact(sock, n):
    out = b""
    while len(out) < n:
        chunk = sock.recv(n - len(out))
        assert chunk, "server closed"
        out += chunk
    return out


def read_message(sock):
    head = read_exact(sock, 24)
    length, sec, usec, sender, mtype, _seq = struct.unpack("!iiiiii", head)
    body = read_exact(sock, (length - 24 + 7) & ~7)
    return length, sender, mtype, body[:length - 24], sec + usec * 1e-6


def handshake(sock, server):
    assert read_exact(sock, 24) == b"vrpn: ver. 07.38  0\0\0\0\0\0"
    sock.sendall(b"vrpn: ver. 07.33  0".ljust(24, b"\0"))
    senders, types = {}, {}
    while len(types) < 7:
        _length, ident, mtype, body, _t = read_message(sock)
        (n,) = struct.unpack_from("!i", body)
        name = body[4:4 + n]
        assert name.endswith(b"\0")
        (senders if mtype == -1 else types)[ident] = name[:-1].decode()
    return senders, types


def test_tcp_stream_bytes():
    with VrpnServer(port=0) as server:
        server.add_tracker("Rigid Body 1")
        with socket.create_connection(("127.0.0.1", server.port), timeout=2) as s:
            senders, types = handshake(s, server)
            assert senders == {0: "VRPN Control", 1: "Rigid Body 1"}
            pq = {v: k for k, v in types.items()}["vrpn_Tracker Pos_Quat"]
            assert wait_for(lambda: server.client_count == 1)
            server.report("Rigid Body 1", (0.5, 0.25, -1.0), (0, 0.6, 0, 0.8), t=1234.5, sensor=2)
            length, sender, mtype, body, t = read_message(s)
    assert (length, sender, mtype, t) == (88, 1, pq, 1234.5)
    assert struct.unpack("!ii3d4d", body) == (2, 2, 0.5, 0.25, -1.0, 0, 0.6, 0, 0.8)


def test_udp_delivery_packs_messages():
    with VrpnServer(port=0) as server:
        names = [f"Body {k}" for k in range(30)]
        for n in names:
            server.add_tracker(n)
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        udp.bind(("127.0.0.1", 0))
        udp.settimeout(2)
        with socket.create_connection(("127.0.0.1", server.port), timeout=2) as s:
            handshake(s, server)
            desc = b"127.0.0.1\0"
            s.sendall(struct.pack("!iiiiii", 24 + len(desc), 0, 0, udp.getsockname()[1], -3, 0)
                      + desc.ljust(16, b"\0"))
            assert wait_for(lambda: server.udp_client_count == 1)
            server.report_many([(n, (k, 0, 0), (0, 0, 0, 1), None, 0) for k, n in enumerate(names)])
            sizes = []
            while sum(sizes) < 30 * 88:
                sizes.append(len(udp.recv(65536)))
    udp.close()
    assert all(n <= 1472 and n % 88 == 0 for n in sizes)
    assert len(sizes) == 2  # 16 messages fit in 1472 bytes, then the other 14


def test_lob_makes_the_server_connect_back():
    with VrpnServer(port=0) as server:
        listener = socket.create_server(("127.0.0.1", 0))
        listener.settimeout(2)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as u:
            u.sendto(f"10.9.9.9 {listener.getsockname()[1]}".encode() + b"\0", ("127.0.0.1", server.port))
        conn, _ = listener.accept()  # the IP in the text is ignored: the datagram's source is used
        with conn:
            conn.settimeout(2)
            assert read_exact(conn, 24).startswith(b"vrpn: ver. 07.")
            conn.sendall(b"vrpn: ver. 07.38  0".ljust(24, b"\0"))
            _length, port, mtype, body, _t = read_message(conn)
            assert (mtype, port, body) == (-3, server.port, b"127.0.0.1\0")  # its UDP description
        listener.close()
