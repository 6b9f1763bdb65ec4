"""The measured link as a HIL link profile file (sim/hil_stub/hil_stub/robot/profiles.py)."""
from __future__ import annotations

import math
import statistics
import time

from .results import UART, _pct
from .robot import LinkFigures


def link_profile(lf: LinkFigures, device: str):
    """A HIL link profile (sim/hil_stub/hil_stub/robot/profiles.py) from what was measured:
    latency from the proximity round trips (2 + 16 bytes on the wire), jitter from their
    spread (two packet latencies per round trip), throughput from the polled images. Packet
    and buffer sizes cannot be seen from here: the bluetooth profile's are kept."""
    from hil_stub.robot.profiles import PROFILES, LinkProfile
    if len(lf.rtts) < 5 or not lf.image_times:
        return None
    med = statistics.median(lf.rtts)
    latency = max(0.0, (med - 18 / UART) / 2)
    spread = (_pct(lf.rtts, 0.84) - _pct(lf.rtts, 0.16)) / 2
    jitter = spread / math.sqrt(2)
    t_img = statistics.median(lf.image_times)
    radio = t_img - 2 / UART - 2 * latency
    thr = min(UART, lf.image_bytes / radio) if radio > lf.image_bytes / UART else UART
    bt = PROFILES["bluetooth"]
    src = (f"measured by epuck-mas doctor on {device}, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC: "
           f"median round trip {med * 1e3:.1f} ms over {len(lf.rtts)} proximity polls, {t_img:.3f} s per "
           f"{lf.image_bytes}-byte image; packet and buffer sizes from the bluetooth profile (not measurable)")
    return LinkProfile("measured", throughput=round(thr, 1), latency_ms=round(latency * 1e3, 2),
                       jitter_ms=round(jitter * 1e3, 2), packet_bytes=bt.packet_bytes,
                       buffer_bytes=bt.buffer_bytes, source=src)


def write_profile(prof, path: str) -> None:
    import tomli_w
    from hil_stub.robot.profiles import load_profile
    body = {k: getattr(prof, k) for k in ("throughput", "latency_ms", "jitter_ms", "packet_bytes",
                                          "buffer_bytes", "source")}
    with open(path, "w", encoding="utf-8") as f:
        f.write("# HIL link profile: python -m hil_stub --link-profile " + path + "\n" + tomli_w.dumps(body))
    load_profile(path)                       # what the HIL will load: fail here, not there
