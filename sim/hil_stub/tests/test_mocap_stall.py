"""A mocap client that stops reading must not stall the world: the wire servers' sends run on
their own thread (AsyncSink) and, when they block, late frames are dropped and counted."""
import threading
import time

from hil_stub.tracking.sinks import AsyncSink


class BlockingSink:
    """Stands in for a wire server whose only client stopped reading (sendall blocks)."""

    def __init__(self):
        self.release = threading.Event()
        self.sent = []

    def add(self, names):
        self.names = names

    def send(self, frame, stamp):
        self.release.wait()
        self.sent.append(stamp)


def test_sends_never_block_the_caller_and_old_frames_are_dropped():
    inner = BlockingSink()
    sink = AsyncSink(inner, maxlen=10)
    sink.add(["epuck1"])
    t0 = time.monotonic()
    for i in range(100):
        sink.send([("epuck1", (0, 0, 0), (0, 0, 0, 1), True)], float(i))
    assert time.monotonic() - t0 < 0.1
    assert sink.dropped >= 89
    inner.release.set()
    deadline = time.monotonic() + 2
    while len(inner.sent) < 11 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert inner.sent[-10:] == [float(i) for i in range(90, 100)]   # the newest survive, in order
    sink.stop()


def test_stub_streams_through_async_sinks(make_stub):
    st = make_stub(vrpn_port=0)
    assert all(isinstance(s, AsyncSink) for s in st.sinks) and st.sinks
