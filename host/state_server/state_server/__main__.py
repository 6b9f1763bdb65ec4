"""Command line: `python -m state_server [options]` runs the server; `python -m state_server
report RUN_DIR` regenerates the report PNGs of a run folder.

Exit status: 0 after a clean stop (signal, completion with --exit-on-complete, time limit),
1 when the bus cannot be opened, 2 for a bad command line, configuration or run folder, 3 when
the run folder could not be written during the run (disk full, read-only: the mission was
aborted; metrics.json went to the fallback folder printed on stdout).
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
import zipfile
from pathlib import Path

from mas_protocol import zsession

from . import config as config_mod


def _robots(text: str) -> set[int]:
    try:
        ids = {int(t) for t in text.split(",") if t.strip()}
    except ValueError:
        raise argparse.ArgumentTypeError(f"robot ids must be integers, got {text!r}") from None
    if not ids or any(not 0 <= i <= 65534 for i in ids):
        raise argparse.ArgumentTypeError(f"robot ids must be 0..65534, got {text!r}")
    return ids


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m state_server",
                                 description="Shared occupancy-map server of the e-puck MAS.")
    ap.add_argument("--listen", default=zsession.DEFAULT_ENDPOINT, metavar="ENDPOINT",
                    help="Zenoh endpoint to listen on (default %(default)s)")
    ap.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config (replaces --listen)")
    ap.add_argument("--config", metavar="FILE", help="state-server TOML configuration")
    ap.add_argument("--run-dir", metavar="DIR", help="run folder (default runs/<UTC time>); an "
                    "existing one is resumed")
    ap.add_argument("--robots", type=_robots, metavar="1,2,3",
                    help="known robot ids; others are rejected as unknown_robot")
    ap.add_argument("--prefix", "--bus-prefix", dest="prefix", default=zsession.DEFAULT_PREFIX)
    ap.add_argument("--completion", type=float, metavar="FRACTION",
                    help="explored fraction that completes the run (0.75, 0.8, 0.85, 0.9)")
    ap.add_argument("--time-limit", type=float, metavar="S", help="abort after S mission seconds")
    ap.add_argument("--report-every", type=int, metavar="STEPS", help="metrics screen period")
    ap.add_argument("--exit-on-complete", action="store_true")
    ap.add_argument("--log-level", default="INFO")
    return ap


def _report_main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m state_server report")
    ap.add_argument("run_dir")
    ap.add_argument("--name", default="final", help="PNG base name (default %(default)s)")
    a = ap.parse_args(argv)
    if not Path(a.run_dir).is_dir():
        print(f"error: run folder not found: {a.run_dir}", file=sys.stderr)
        return 2
    from . import report
    from .records import RunFolderError, load_run_info
    try:
        load_run_info(a.run_dir)
        for p in report.regenerate(a.run_dir, a.name):
            print(p)
    except (FileNotFoundError, config_mod.ConfigError, RunFolderError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: cannot write the report of {a.run_dir}: {e.strerror or e}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:   # a corrupt snapshot or series
        print(f"error: {a.run_dir}: corrupt records: {e}", file=sys.stderr)
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["report"]:
        return _report_main(argv[1:])
    a = _parser().parse_args(argv)
    logging.basicConfig(level=a.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        cfg = config_mod.load(a.config)
        if a.completion is not None:
            cfg.coverage.completion = a.completion
        if a.time_limit is not None:
            cfg.server.time_limit_s = a.time_limit
        if a.report_every is not None:
            cfg.records.report_every_steps = a.report_every
        cfg.validate()
    except config_mod.ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from .service import ServerOptions, StateServer   # zenoh import only when serving
    run_dir = Path(a.run_dir) if a.run_dir else Path("runs") / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    opts = ServerOptions(endpoint=a.listen, zenoh_config=a.zenoh_config, run_dir=run_dir,
                         robots=a.robots, prefix=a.prefix, exit_on_complete=a.exit_on_complete,
                         argv=argv)
    try:
        server = StateServer(cfg, opts)
    except OSError as e:
        where = f" ({e.filename})" if e.filename and str(e.filename) != str(run_dir) else ""
        print(f"error: cannot use the run folder {run_dir}: {e.strerror or e}{where}", file=sys.stderr)
        return 2
    except (ValueError, RuntimeError) as e:
        print(f"error: cannot resume the run folder {run_dir}: {e}", file=sys.stderr)
        return 2
    try:
        server.open()
    except Exception as e:
        where = f"with the Zenoh config file {a.zenoh_config}" if a.zenoh_config else f"on {a.listen}"
        print(f"error: cannot open the Zenoh session {where}: {e}", file=sys.stderr)
        server.close()
        return 1
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: server.request_stop(signal.Signals(s).name))
    print(f"state_server ready {a.zenoh_config or a.listen}", flush=True)
    try:
        reason = server.run()
    finally:
        server.close()
    if server.disk_error is not None:
        where = f"metrics written to {server.fallback_path}" if server.fallback_path else "no metrics written"
        print(f"state_server stopped: disk error: {server.disk_error}; mission aborted; {where}", flush=True)
        return 3
    print(f"state_server stopped: {reason or 'stop'}; run folder {run_dir}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
