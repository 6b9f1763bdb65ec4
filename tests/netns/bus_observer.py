"""Runs on a host of a spread mission and prints, per telemetry sample, how far its stamp is
from this host's mission clock: `telemetry <robot> <stamp - now>` (s). Ready line: `observer ready`."""
import sys
import threading

from mas_protocol import bus, zsession
from mas_protocol.clock import MissionClock


def main() -> None:
    endpoint = sys.argv[1]
    clock = MissionClock()
    s = zsession.open_client(endpoint)

    def on_tel(sample):
        try:
            t = bus.decode(sample.payload.to_bytes(), "telemetry")
        except bus.DecodeError as e:
            print(f"rejected {e.reason}", flush=True)
            return
        print(f"telemetry {t.robot_id} {t.stamp - clock.now():+.4f}", flush=True)

    sub = s.declare_subscriber("mas/telemetry/*", on_tel)
    print("observer ready", flush=True)
    done = threading.Event()
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    finally:
        sub.undeclare()
        s.close()


if __name__ == "__main__":
    main()
