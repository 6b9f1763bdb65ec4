"""Regenerate the figures, tables and measured numbers of the README and docs/, from the registry
(tools/figures/registry.toml: name -> command, outputs, expected time, where it is cited).

    python tools/figures/make_figures.py --list
    python tools/figures/make_figures.py                    # every entry that is not long
    python tools/figures/make_figures.py --long             # and the full-stack ones too
    python tools/figures/make_figures.py --only thesis,layout_classes
    python tools/figures/make_figures.py --quick            # small versions, a smoke test
    python tools/figures/make_figures.py --check            # the registry only: scripts exist

Run from anywhere after `source scripts/env.sh`. Each entry runs in its own work folder
(--out/<name>, default runs/figures/<name>) with its log (make_figures.log); a full run copies
the entry's `publish` files into docs/ (a batch study in the work folder resumes, so a second
run only publishes). --quick writes into runs/figures-quick/<name> and publishes into
runs/figures-quick/<name>/published/<path>, never into docs/. Entries of kind "numbers" print
their figures into the log: the document that quotes them is edited by hand from there.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
REGISTRY = os.path.join(ROOT, "tools", "figures", "registry.toml")
KINDS = ("figure", "table", "numbers")


class RegistryError(ValueError):
    pass


@dataclass
class Entry:
    name: str
    what: str
    kind: str
    script: str
    command: str
    minutes: float
    quick: str | None = None
    publish: dict[str, str] = field(default_factory=dict)
    long: bool = False
    cited_in: list[str] = field(default_factory=list)
    cited_as: str = ""

    def run_command(self, quick: bool, out: str) -> str:
        return (self.quick if quick else self.command).replace("{out}", shlex.quote(out))


_FIELDS = {"what": str, "kind": str, "script": str, "command": str, "minutes": (int, float), "quick": str,
           "publish": dict, "long": bool, "cited_in": list, "cited_as": str}
_REQUIRED = ("what", "kind", "script", "command", "minutes")


def load(path: str = REGISTRY) -> list[Entry]:
    """The registry's entries; a missing field, an unknown key or a wrong type is a RegistryError
    naming the entry and the key."""
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise RegistryError(f"{path}: {e}") from None
    out = []
    for name, d in data.items():
        if not isinstance(d, dict):
            raise RegistryError(f"{path}: '{name}' must be a table")
        for k, v in d.items():
            if k not in _FIELDS:
                raise RegistryError(f"{path}: [{name}] unknown key '{k}' (known: {', '.join(_FIELDS)})")
            if not isinstance(v, _FIELDS[k]) or isinstance(v, bool) and _FIELDS[k] is not bool:
                raise RegistryError(f"{path}: [{name}] {k} has the wrong type")
        missing = [k for k in _REQUIRED if k not in d]
        if missing:
            raise RegistryError(f"{path}: [{name}] needs {', '.join(missing)}")
        if d["kind"] not in KINDS:
            raise RegistryError(f"{path}: [{name}] kind must be one of {', '.join(KINDS)}")
        if d["kind"] == "figure" and not d.get("publish"):
            raise RegistryError(f"{path}: [{name}] a figure needs publish")
        out.append(Entry(name=name, **d))
    return out


def _module_file(mod: str) -> str | None:
    try:
        spec = importlib.util.find_spec(mod)
    except (ImportError, ValueError):
        return None
    return spec.origin if spec and spec.origin else None


def command_problems(e: Entry, root: str = ROOT) -> list[str]:
    """What is wrong with an entry's commands: the script it names does not exist, or a command
    does not run it (python PATH, python -m MODULE, epuck-mas, a CMake target built from the
    script's folder, make -C DIR TARGET)."""
    bad = []
    if not os.path.exists(os.path.join(root, e.script)):
        bad.append(f"{e.name}: script {e.script} does not exist")
    for label, cmd in (("command", e.command), ("quick", e.quick)):
        if cmd is None:
            continue
        words = shlex.split(cmd.replace("\\\n", " "), comments=False)
        runs = False
        for i, w in enumerate(words):
            nxt = words[i + 1] if i + 1 < len(words) else ""
            if w in ("python", "python3") and nxt == "-m" and i + 2 < len(words):
                f = _module_file(words[i + 2])
                if f is None:
                    bad.append(f"{e.name}: {label} runs module {words[i + 2]}, which is not importable")
                elif os.path.abspath(f) == os.path.abspath(os.path.join(root, e.script)) or (
                        f.endswith("__main__.py") and os.path.dirname(os.path.abspath(f)) == os.path.dirname(
                            os.path.abspath(os.path.join(root, e.script)))):
                    runs = True
            elif w in ("python", "python3") and nxt.endswith(".py"):
                if not os.path.exists(os.path.join(root, nxt)):
                    bad.append(f"{e.name}: {label} runs {nxt}, which does not exist")
                runs = runs or nxt == e.script
            elif w == "epuck-mas":
                runs = runs or e.script.startswith("tools/mas/mas_cli/") or e.script.startswith("sim/batch/batch_sim/")
            elif w.startswith("build/"):
                target = os.path.basename(w)
                cmake = os.path.join(root, os.path.dirname(e.script), "CMakeLists.txt")
                parent = os.path.join(root, os.path.dirname(os.path.dirname(e.script)), "CMakeLists.txt")
                text = "".join(open(p, encoding="utf-8").read() for p in (cmake, parent) if os.path.exists(p))
                if f"add_executable({target} " not in text:
                    bad.append(f"{e.name}: {label} runs {w}, but no add_executable({target} ...) beside {e.script}")
                else:
                    runs = True
            elif w == "make" and nxt == "-C" and i + 3 < len(words):
                mk = os.path.join(root, words[i + 2], "Makefile")
                target = words[i + 3]
                if not os.path.exists(mk) or not re.search(rf"^{re.escape(target)}:", open(mk).read(), re.M):
                    bad.append(f"{e.name}: {label} runs make target {target}, not in {words[i + 2]}/Makefile")
                else:
                    runs = runs or e.script.startswith(words[i + 2].rstrip("/") + "/")
        if not runs:
            bad.append(f"{e.name}: {label} does not run its script {e.script}")
    return bad


def _select(entries: list[Entry], a) -> list[Entry]:
    if a.only:
        names = [n.strip() for n in a.only.split(",") if n.strip()]
        known = {e.name for e in entries}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise RegistryError(f"--only: unknown {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        return [e for e in entries if e.name in names]
    return [e for e in entries if a.long or not e.long]


def run_entry(e: Entry, quick: bool, out_root: str, root: str = ROOT) -> tuple[bool, float, str]:
    """Run one entry; returns (ok, wall seconds, message)."""
    out = os.path.join(out_root, e.name)
    os.makedirs(out, exist_ok=True)
    rel = os.path.relpath(out, root)          # the command as a user types it, no machine's path
    cmd = e.run_command(quick, out if rel.startswith("..") else rel)
    log_path = os.path.join(out, "make_figures.log")
    t0 = time.monotonic()
    with open(log_path, "w", encoding="utf-8") as log:
        log.write(f"$ {cmd}\n")
        log.flush()
        proc = subprocess.Popen(["bash", "-c", cmd], cwd=root, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        for line in proc.stdout:
            log.write(line)
            log.flush()
        rc = proc.wait()
    wall = time.monotonic() - t0
    if rc != 0:
        return False, wall, f"exit status {rc}; log {log_path}"
    missing = [src for src in e.publish if not os.path.exists(os.path.join(out, src))]
    if missing:
        return False, wall, f"did not write {', '.join(missing)}; log {log_path}"
    for src, dst in e.publish.items():
        target = os.path.join(out, "published", dst) if quick else os.path.join(root, dst)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(os.path.join(out, src), target)
    where = "published " + ", ".join(e.publish.values()) if e.publish and not quick else f"log {log_path}"
    return True, wall, where


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--list", action="store_true", help="list the registry and exit")
    ap.add_argument("--check", action="store_true", help="check the registry's scripts and commands, and exit")
    ap.add_argument("--only", metavar="NAME[,NAME]", help="these entries (long ones included)")
    ap.add_argument("--long", action="store_true", help="include the long, full-stack entries")
    ap.add_argument("--quick", action="store_true", help="small versions (entries without one are skipped)")
    ap.add_argument("--out", help="work folder (default runs/figures, or runs/figures-quick with --quick)")
    ap.add_argument("--registry", default=REGISTRY, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    try:
        entries = load(a.registry)
        chosen = _select(entries, a)
    except RegistryError as e:
        print(f"make_figures: {e}", file=sys.stderr)
        return 2
    if a.list:
        for e in entries:
            print(f"{e.name:22} {e.kind:8} {e.minutes:>5g} min{' long' if e.long else '     '}  "
                  f"{e.what}\n{'':22} $ {e.command.splitlines()[0]}"
                  + "".join(f"\n{'':22} -> {d}" for d in e.publish.values()))
        return 0
    if a.check:
        bad = [p for e in entries for p in command_problems(e)]
        for p in bad:
            print(p)
        print(f"{len(entries)} entries, {len(bad)} problems")
        return 1 if bad else 0
    out_root = os.path.abspath(a.out or os.path.join(ROOT, "runs", "figures-quick" if a.quick else "figures"))
    todo = [e for e in chosen if not a.quick or e.quick]
    for e in chosen:
        if a.quick and not e.quick:
            print(f"{e.name}: no quick version, skipped")
    expected = sum(e.minutes for e in todo)
    print(f"{len(todo)} entries into {out_root}" + ("" if a.quick else f", about {expected:g} min expected"),
          flush=True)
    failed = []
    for e in todo:
        print(f"{e.name}: {e.what} ...", flush=True)
        ok, wall, msg = run_entry(e, a.quick, out_root)
        print(f"{e.name}: {'ok' if ok else 'FAILED'} in {wall / 60:.1f} min"
              + ("" if a.quick else f" (expected {e.minutes:g})") + f"; {msg}", flush=True)
        if not ok:
            failed.append(e.name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
