"""Clock offset (protocol/bus.md, "Clock offset"): the estimate's arithmetic, staleness and
drift, and a real exchange over Zenoh against a responder whose clock runs 2.5 s ahead."""
from __future__ import annotations

import logging
import socket
import time

import pytest

from mas_protocol import bus, clock_offset as co, zsession
from mas_protocol.rejects import RejectCounter


def test_offset_and_delay_of_one_exchange():
    # Remote 2.5 s ahead, 10 ms each way, 1 ms in the responder.
    s = co.sample(t1=100.0, t2=102.51, t3=102.511, t4=100.021)
    assert s.offset == pytest.approx(2.5)
    assert s.delay == pytest.approx(0.020)


def test_asymmetric_path_error_is_within_half_the_round_trip():
    s = co.sample(t1=0.0, t2=2.5 + 0.030, t3=2.5 + 0.030, t4=0.040)   # 30 ms out, 10 ms back
    assert abs(s.offset - 2.5) <= s.delay / 2 + 1e-12


def test_estimate_is_the_lowest_round_trip_of_the_window():
    e = co.OffsetEstimator(window=3)
    e.add(co.Sample(2.7, 0.4, 1.0))
    e.add(co.Sample(2.501, 0.002, 2.0))
    e.add(co.Sample(2.3, 0.3, 3.0))
    assert e.offset(3.0) == pytest.approx(2.501)
    e.add(co.Sample(2.4, 0.2, 4.0))     # pushes 2.7 out; 2.501 still the best
    e.add(co.Sample(2.45, 0.1, 5.0))    # pushes 2.501 out
    assert e.offset(5.0) == pytest.approx(2.45)


def test_offset_is_unknown_without_a_recent_reply():
    e = co.OffsetEstimator(max_age_s=10.0)
    assert e.offset(0.0) is None and e.status(0.0) == "unknown"
    e.add(co.Sample(1.0, 0.001, 5.0))
    assert e.status(14.9) == "ok"
    assert e.offset(15.1) is None and e.status(15.1) == "unknown"


def test_a_clock_that_runs_away_is_drifting_and_jitter_is_not():
    steady, running = co.OffsetEstimator(window=2), co.OffsetEstimator(window=2)
    for k in range(60):
        t = float(k)
        steady.add(co.Sample(2.5 + (0.002 if k % 2 else -0.002), 0.004, t))
        running.add(co.Sample(2.5 + 0.005 * t, 0.002, t))   # 5 ms/s: someone slews a clock
    assert steady.status(59.0) == "ok" and steady.drift() == 0.0
    assert running.status(59.0) == "drifting"
    assert running.drift() == pytest.approx(0.005, rel=0.1)


@pytest.mark.parametrize("payload, reason", [
    (b"", "bad_size"),
    (b"R\x01\xff\xff" + bytes(12), "bad_kind"),
    (b"C\x02\xff\xff" + bytes(12), "bad_version"),
    (b"C\x01\xff\xff" + bytes(11), "bad_size"),
    (b"C\x01\xff\xff" + bytes(4) + b"\x00" * 6 + b"\xf8\x7f", "bad_value"),
])
def test_bad_requests_are_rejected_with_a_reason(payload, reason):
    with pytest.raises(bus.DecodeError) as e:
        co.ClockRequest.decode(payload)
    assert e.value.reason == reason


def test_a_reply_sent_before_it_was_received_is_rejected():
    b = co.ClockReply(1, 2, 10.0, 20.0, 20.0).encode()
    bad = b[:24] + co.struct.pack("<d", 19.0) + b[32:]
    with pytest.raises(bus.DecodeError) as e:
        co.ClockReply.decode(bad)
    assert e.value.reason == "bad_value"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Skewed:
    def __init__(self, skew: float):
        self.skew = skew

    def now(self) -> float:
        return time.time() + self.skew


def test_measure_offset_against_a_skewed_responder_over_zenoh():
    ep = f"tcp/127.0.0.1:{_port()}"
    rejects = RejectCounter(logging.getLogger("test"), 0.0)
    server = zsession.open_rendezvous(ep)
    try:
        responder = co.ClockResponder(server, "t", _Skewed(2.5), rejects=rejects)
        client = zsession.open_client(ep)
        try:
            r = None
            for _ in range(20):   # the client's route to the queryable takes a moment
                r = co.measure_offset(client, "t", count=8, timeout=1.0, clock=time.time)
                if r.ok:
                    break
            assert r.ok, r.error
            assert abs(r.offset - 2.5) <= r.uncertainty + 0.002
            deadline = time.monotonic() + 10.0    # it counts an answer after sending it
            while responder.answered < len(r.samples) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert responder.answered >= len(r.samples)
            # A bad request is counted, not answered.
            assert list(client.get(co.key_clock("t"), payload=b"C\x07", timeout=0.5)) == []
            deadline = time.monotonic() + 10.0    # the responder counts it on its own thread
            while rejects.snapshot().get("bad_version") != 1 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert rejects.snapshot().get("bad_version") == 1
            # Nobody on the key: a result that says so, no exception.
            none = co.measure_offset(client, "t", role="bridge", count=2, timeout=0.2)
            assert not none.ok and none.sent == 2 and "no clock reply" in none.error
        finally:
            client.close()
    finally:
        server.close()
