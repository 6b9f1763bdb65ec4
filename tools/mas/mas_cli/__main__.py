"""`epuck-mas` command line: sim, lab, flash, report."""
from __future__ import annotations

import argparse
import sys


def _cmd_flash(args: argparse.Namespace) -> int:
    from .flash import FlashOptions, assign_ids, flash_many
    from .hexfile import HexError, build_rows, parse_hex

    if args.attempts < 1:
        print("epuck-mas flash: --attempts must be at least 1", file=sys.stderr)
        return 2
    lab = None
    if args.lab:
        from .components import load_lab_file
        try:
            lab = load_lab_file(args.lab)["robots"]
        except (OSError, ValueError) as e:
            print(f"epuck-mas flash: {args.lab}: {e}", file=sys.stderr)
            return 2
    try:
        ids = None if args.robot_id is None else [int(x) for x in args.robot_id.split(",")]
    except ValueError:
        print(f"epuck-mas flash: --robot-id: expected integers separated by commas, got {args.robot_id!r}",
              file=sys.stderr)
        return 2
    try:
        by_device = assign_ids(args.device, ids, args.same_id, lab)
    except ValueError as e:
        print(f"epuck-mas flash: {e}", file=sys.stderr)
        return 2
    try:
        with open(args.hex, encoding="ascii", errors="strict") as f:
            img = parse_hex(f.read())
        rows = {d: build_rows(img, robot_id=i) for d, i in by_device.items()}
    except (OSError, UnicodeDecodeError, HexError) as e:
        print(f"epuck-mas flash: {args.hex}: {e}", file=sys.stderr)
        return 2
    lo, hi = img.used_pcs()
    n = len(next(iter(rows.values())))
    print(f"{args.hex}: program 0x{lo:05X}..0x{hi:05X}, {n} rows"
          + (f", {img.dropped_bytes} config/EEPROM bytes not flashed" if img.dropped_bytes else ""))
    opts = FlashOptions(reset_command=not args.no_reset, reset_wait_s=args.reset_wait,
                        attempts=args.attempts, success_light_s=args.success_light)
    results = flash_many(list(by_device), rows, opts, show_progress=not args.quiet)
    bad = {d: r for d, r in results.items() if r != "ok"}
    for d, r in results.items():
        print(f"{d}: {f'flashed, robot id {by_device[d]}' if r == 'ok' else 'FAILED: ' + r}")
    return 1 if bad else 0


def _cmd_report(args: argparse.Namespace) -> int:
    try:
        from state_server.config import ConfigError
        from state_server.records import RunFolderError, load_run_info
        from state_server.report import regenerate
    except ImportError as e:
        print(f"epuck-mas report: the state server's report module is not available: {e}", file=sys.stderr)
        return 2
    import os
    import zipfile
    if not os.path.isdir(args.run_dir):
        print(f"epuck-mas report: {args.run_dir}: no such folder", file=sys.stderr)
        return 2
    try:
        load_run_info(args.run_dir)          # a corrupt run.json is an error, not an empty report
        paths = regenerate(args.run_dir)
    except RunFolderError as e:
        print(f"epuck-mas report: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ConfigError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        print(f"epuck-mas report: {args.run_dir}: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"epuck-mas report: {args.run_dir}: cannot write the report: {e.strerror or e}", file=sys.stderr)
        return 2
    for p in paths:
        print(p)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="epuck-mas", description=(
        "The e-puck multi-agent exploration system: run a simulated mission (sim), run real robots "
        "(lab), parametric studies (batch), flash firmware (flash), check robots before a mission (doctor), "
        "regenerate a run's report (report)."))
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    from . import mission
    mission.add_sim_parser(sub)
    mission.add_lab_parser(sub)

    b = sub.add_parser("batch", help="parametric studies in the batch simulator (no ptys, no bus)",
                       description="Run a grid of configurations x seeds in the batch simulator, which "
                       "steps the HIL world models, the state server's map engine and the agent host's "
                       "controller library in lockstep, over world files and generated layouts, on local "
                       "processes or a Dask cluster; writes one file per run (an interrupted study resumes), "
                       "runs.csv, summary.json (completion rate, Kaplan-Meier median and restricted mean with "
                       "runs stopped at the limit as censored, Table 3 over completed runs, fits) and plots.")
    from batch_sim.__main__ import add_arguments, run as run_batch
    add_arguments(b)
    b.set_defaults(func=run_batch)

    f = sub.add_parser("flash", help="upload an Intel HEX to e-pucks over their serial links",
                       description="Upload an Intel HEX to one or more e-pucks with the stock Tiny "
                       "bootloader protocol. Refuses images that would overwrite the bootloader.")
    f.add_argument("hex", help="Intel HEX file (INHX32) built for the dsPIC30F6014A")
    f.add_argument("device", nargs="*", help="serial device of each robot (RFCOMM tty such as /dev/rfcomm0, or a pty); "
                   "with --lab: some of the lab file's devices (default all)")
    ids = f.add_mutually_exclusive_group()
    ids.add_argument("--robot-id", metavar="ID[,ID...]", default=None,
                     help="the robot id stored in each device's bootloader slot, one per device in order; "
                     "ids must differ")
    ids.add_argument("--lab", metavar="LAB.toml", default=None,
                     help="take each robot's id and device from a lab file's [[robots]]")
    ids.add_argument("--same-id", type=int, metavar="ID", default=None,
                     help="give every device this same id (e.g. 0); only when asked for")
    f.add_argument("--no-reset", action="store_true",
                   help="do not send R to the running firmware; reset the robot by hand instead")
    f.add_argument("--reset-wait", type=float, default=30.0, help="seconds to wait for the bootloader (default 30)")
    f.add_argument("--attempts", type=int, default=3, help="whole upload attempts per robot (default 3)")
    f.add_argument("--success-light", type=float, default=2.0, help="seconds the LED shows success (default 2)")
    f.add_argument("--quiet", action="store_true", help="no progress bars")
    f.set_defaults(func=_cmd_flash)

    from . import doctor
    doctor.add_parser(sub)

    from . import secure
    secure.add_parsers(sub)

    r = sub.add_parser("report", help="regenerate the report of a run folder",
                       description="Regenerate the plots and summary of a run folder written by sim or lab.")
    r.add_argument("run_dir", help="run folder")
    r.set_defaults(func=_cmd_report)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
