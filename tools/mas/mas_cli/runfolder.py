"""The run folder as the mission tool sees it: created and checked writable before anything
starts, summary.json written there or, when the disk is full or read-only, to the fallback
folder the state server also uses (state_server.records.fallback_dir), and a start that failed
marked as such in summary.json."""
from __future__ import annotations

import json
import os
import time


class RunFolderError(RuntimeError):
    """The run folder cannot be created or written; the message says which and why."""


def create(path: str | None) -> str:
    """Create the run folder (default runs/<date-time>) and prove it is writable; returns its
    absolute path."""
    run_dir = path or os.path.join("runs", time.strftime("%Y%m%d-%H%M%S"))
    # A folder that holds a run already would have its journal resumed by the new state server
    # (its map, coverage and sequence numbers) and its records mixed with the new run's.
    if os.path.exists(os.path.join(run_dir, "run.json")) or os.path.isdir(os.path.join(run_dir, "journal")):
        raise RunFolderError(f"the run folder {run_dir} holds a run already (run.json, journal/): "
                             "give a new folder, or remove that one")
    probe = os.path.join(run_dir, f".write-test-{os.getpid()}")
    try:
        os.makedirs(run_dir, exist_ok=True)
        with open(probe, "w", encoding="utf-8") as f:
            f.write("ok\n")
        os.unlink(probe)
    except OSError as e:
        raise RunFolderError(f"cannot write the run folder {run_dir}: {e.strerror or e}") from None
    return os.path.abspath(run_dir)


def fallback_dir(run_dir: str) -> str:
    from state_server.records import fallback_dir as server_fallback
    return os.fspath(server_fallback(run_dir))


def write_json(run_dir: str, name: str, obj: dict) -> tuple[str, str | None]:
    """Write name into the run folder; if that fails, into the fallback folder. Returns the path
    written and, when the fallback was used, why the run folder could not be written."""
    text = json.dumps(obj, indent=2)
    path = os.path.join(run_dir, name)
    try:
        _write(path, text)
        return path, None
    except OSError as e:
        why = e.strerror or str(e)
    fb = fallback_dir(run_dir)
    os.makedirs(fb, exist_ok=True)
    path = os.path.join(fb, name)
    _write(path, text)
    return path, why


def _write(path: str, text: str) -> None:
    tmp = path + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def read_metrics(run_dir: str) -> tuple[dict, str | None]:
    """The state server's metrics.json: from the run folder, else from the fallback folder (a
    server that hit a disk error writes it there). ({}, None) when there is none."""
    places = [os.path.join(run_dir, "metrics.json")]
    try:
        places.append(os.path.join(fallback_dir(run_dir), "metrics.json"))
    except ImportError:
        pass
    found: list[tuple[float, str]] = []
    for p in places:
        try:
            found.append((os.stat(p).st_mtime, p))
        except OSError:
            continue
    for _, p in sorted(found, reverse=True):          # the newest first
        try:
            with open(p, encoding="utf-8") as f:
                m = json.load(f)
            if isinstance(m, dict):
                return m, p
        except (OSError, ValueError):
            continue
    return {}, None


def mark_failed(run_dir: str, error: str) -> str | None:
    """summary.json saying the mission never started, and why; returns where it was written."""
    try:
        path, _ = write_json(run_dir, "summary.json", {"result": "failed to start", "error": error})
        return path
    except OSError:
        return None
