"""Hostile-peer flood against a real state-server process: four 10 MB junk payloads, then random
junk and valid-but-hostile samples (heartbeats on random keys, observations with random sequence
numbers, junk on random robot keys) as fast as one client sends them. Prints the server's RSS
over time, the size of bus.mcap, reject counts and the recording figures from metrics.json.

    python host/state_server/bench/fuzz_memory.py [SECONDS]     (default 60)
"""
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from mas_protocol import bus, zsession  # noqa: E402

import zbus  # noqa: E402
from conftest import free_port  # noqa: E402


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> int:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    ep = f"tcp/127.0.0.1:{free_port()}"
    run = Path(tempfile.mkdtemp(prefix="fuzz-memory-")) / "run"
    p = zbus.spawn_server(ep, run, "--robots", "1,2,3")
    c = zsession.open_client(ep)
    try:
        time.sleep(2)
        start = rss_mb(p.pid)
        big = os.urandom(10 * 1024 * 1024)
        for k in range(4):
            c.put("mas/pose/1", big)
        rng = random.Random(1)
        hb = bus.Heartbeat(1, 0, 0.0, bus.ROLE_AGENT, bus.STATE_RUNNING, 5).encode()
        t0, n, peak, samples = time.monotonic(), 0, start, []
        while time.monotonic() - t0 < seconds:
            kind = rng.randrange(6)
            if kind == 0:
                c.put(f"mas/heartbeat/agent/{rng.randrange(65536)}", hb)
            elif kind == 1:
                c.put(f"mas/heartbeat/{rng.getrandbits(64):x}/{rng.getrandbits(32)}", hb)
            elif kind == 2:
                c.put(f"mas/pose/{rng.randrange(1 << 30)}", os.urandom(rng.randrange(1, 200)))
            elif kind == 3:
                c.put(f"mas/obs/{rng.randrange(4)}", os.urandom(rng.randrange(1, 4000)))
            elif kind == 4:
                c.put(f"mas/telemetry/{rng.getrandbits(40):x}", os.urandom(60))
            else:
                m = bus.Observation(1, rng.getrandbits(32), 0.0, [bus.ObsEntry(bus.SENSOR_PROX, 0, 10.0, 10.0)])
                c.put("mas/obs/1", m.encode())
            n += 1
            if n % 50000 == 0:
                r = rss_mb(p.pid)
                peak = max(peak, r)
                samples.append((round(time.monotonic() - t0), round(r, 1)))
        time.sleep(3)
        end = rss_mb(p.pid)
        print(f"{n} messages in {seconds:.0f} s; server RSS {start:.1f} MB at start, {end:.1f} MB at the "
              f"end (peak {max(peak, end):.1f}); samples (s, MB): {samples[::max(1, len(samples) // 8)]}")
        print(f"bus.mcap {os.path.getsize(run / 'bus.mcap') / 1e6:.2f} MB")
    finally:
        c.close()
        p.terminate()
        p.wait(60)
    m = json.loads((run / "metrics.json").read_text())
    print("rejects", m["rejects"])
    print("observation_seq_gaps", m["observation_seq_gaps"], "observation_seq_jumps", m["observation_seq_jumps"],
          "heartbeat_senders_evicted", m["heartbeat_senders_evicted"])
    print("recording", m["recording"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
