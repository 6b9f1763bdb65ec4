"""Command line: python -m tracking_bridge --source URL ... --body NAME=ROBOT_ID ... (see
--help and README.md). Prints "tracking_bridge ready" once the first pose is published."""
from __future__ import annotations

import logging
import signal
import sys
import time

from .config import ConfigError, from_args


def main(argv: list[str] | None = None) -> int:
    try:
        cfg = from_args(argv)
    except ConfigError as e:
        print(f"tracking_bridge: configuration error: {e}", file=sys.stderr)
        return 2
    logging.basicConfig(level=cfg.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from mas_protocol import zsession

    from .bridge import Bridge
    from .sources import SourceUrlError

    # A plain flag: a handler taking an Event's lock deadlocks when a second signal interrupts
    # the first handler inside that lock.
    stopping: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopping.append(1))
    try:
        session = zsession.open_client(cfg.connect or zsession.DEFAULT_ENDPOINT, cfg.zenoh_config)
    except Exception as e:  # zenoh raises its own error type for unusable endpoints/configs
        where = (f" with the Zenoh config file {cfg.zenoh_config}" if cfg.zenoh_config
                 else f" on {cfg.connect or zsession.DEFAULT_ENDPOINT}")
        print(f"tracking_bridge: cannot open the Zenoh session{where}: {e}", file=sys.stderr)
        return 3
    try:
        try:
            bridge = Bridge(cfg, session)
        except (SourceUrlError, OSError, ValueError) as e:
            print(f"tracking_bridge: {e}", file=sys.stderr)
            return 2
        bridge.start()
        logging.getLogger("tracking_bridge").info(
            "bridging %s -> %s/pose/{%s}", ", ".join(cfg.sources), cfg.prefix,
            ",".join(map(str, bridge.bodies.robots())))
        while not stopping:
            if bridge.first_pose.wait(0.1):
                print("tracking_bridge ready", flush=True)
                break
        while not stopping:
            time.sleep(0.1)
        bridge.stop()
        logging.getLogger("tracking_bridge").info("stopped: %s", bridge.stats())
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
