"""The figures registry (tools/figures/registry.toml) against the documents: every figure in
docs/figures and every image a README or docs page shows is made by a registered command, that
command runs a script that exists, and the documents name the command beside what it made."""
import glob
import json
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools", "figures"))

import make_figures as mf  # noqa: E402

IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")


def _documents() -> list[str]:
    docs = ["README.md"] + sorted(os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "docs", "*.md")))
    out = subprocess.run(["git", "ls-files", "*README.md"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    return docs + [p for p in out if p != "README.md"]


def _flat(text: str) -> str:
    return " ".join(text.split())


def _images(doc: str) -> list[tuple[str, int]]:
    """(repository path, line number) of each image the document shows."""
    with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
        lines = f.read().splitlines()
    out = []
    for i, line in enumerate(lines):
        for m in IMAGE.finditer(line):
            if "://" not in m.group(1):
                out.append((os.path.normpath(os.path.join(os.path.dirname(doc), m.group(1))), i))
    return out


@pytest.fixture(scope="module")
def entries():
    return mf.load()


def _published(entries) -> dict[str, "mf.Entry"]:
    return {dst: e for e in entries for dst in e.publish.values()}


def test_every_registry_command_runs_an_existing_script(entries):
    assert len({e.name for e in entries}) == len(entries)
    assert [p for e in entries for p in mf.command_problems(e)] == []


def test_every_figure_in_docs_figures_is_made_by_a_registered_command(entries):
    pngs = {os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "docs", "figures", "*.png"))}
    assert pngs, "docs/figures holds no figure"
    assert sorted(pngs - set(_published(entries))) == []


def test_every_image_the_documents_show_is_registered_with_its_command_beside_it(entries):
    published = _published(entries)
    shown = [(doc, path, line) for doc in _documents() for path, line in _images(doc)]
    assert shown
    for doc, path, line in shown:
        assert path in published, f"{doc}:{line + 1} shows {path}, which no registry entry makes"
        with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
            near = _flat("\n".join(f.read().splitlines()[max(0, line - 12):line + 6]))
        e = published[path]
        assert _flat(e.cited_as) in near or "make_figures.py --only " + e.name in near, \
            f"{doc}:{line + 1}: {path} without its command ({e.cited_as}) beside it"


def test_each_entry_is_cited_as_its_documents_write_it(entries):
    for e in entries:
        for doc in e.cited_in:
            with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
                assert _flat(e.cited_as) in _flat(f.read()), f"{e.name}: {doc} does not name `{e.cited_as}`"


def test_every_row_of_the_readme_figures_table_names_a_registered_command(entries):
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    section = text.split("\n## Figures\n", 1)[1].split("\n## ", 1)[0]
    lines = section.splitlines()
    start = next(i for i, r in enumerate(lines) if r.startswith("| what | figure | where from |"))
    rows = []
    for r in lines[start + 2:]:            # the table: header, rule, then rows up to the first other line
        if not r.startswith("| "):
            break
        rows.append(r)
    assert len(rows) > 5
    for r in rows:
        where = r.rstrip(" |").rsplit("|", 1)[1].strip()
        if where == "same":
            continue
        commands = re.findall(r"`([^`]+)`", where)
        assert commands, f"README Figures row without a command: {r}"
        assert any(e.cited_as in c or c in e.command for c in commands for e in entries), \
            f"README Figures row names no registered command: {where}"


def test_thesis_data_reproduces_the_fig32_fit_its_text_quotes():
    import thesis_study
    check = thesis_study.check_thesis_fit(thesis_study.load_thesis())
    assert check["matches_text"], check


def test_unknown_registry_key_is_refused_naming_it(tmp_path, capsys):
    bad = tmp_path / "registry.toml"
    bad.write_text('[x]\nwhat = "w"\nkind = "numbers"\nscript = "s.py"\ncommand = "python s.py"\n'
                   'minutes = 1\ncolour = "red"\n')
    with pytest.raises(mf.RegistryError, match="unknown key 'colour'"):
        mf.load(str(bad))
    assert mf.main(["--registry", str(bad), "--list"]) == 2
    assert "unknown key 'colour'" in capsys.readouterr().err


def test_a_command_whose_script_is_missing_is_reported(tmp_path):
    e = mf.Entry(name="x", what="w", kind="numbers", script="tools/figures/nope.py",
                 command="python tools/figures/nope.py", minutes=1)
    problems = mf.command_problems(e)
    assert any("does not exist" in p for p in problems)
    e = mf.Entry(name="y", what="w", kind="numbers", script="tools/figures/thesis_study.py",
                 command="python tools/mas/bench/scaling.py", minutes=1)
    assert any("does not run its script" in p for p in mf.command_problems(e))


@pytest.mark.slow
def test_a_quick_figure_is_made_end_to_end_without_touching_docs(tmp_path):
    published = os.path.join(ROOT, "docs", "figures", "batch_layouts_time_vs_agents.png")
    before = os.stat(published).st_mtime_ns
    out = tmp_path / "figs"
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "figures", "make_figures.py"), "--quick",
                        "--only", "batch_layouts", "--out", str(out)], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    png = out / "batch_layouts" / "published" / "docs" / "figures" / "batch_layouts_time_vs_agents.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.stat(published).st_mtime_ns == before
    with open(out / "batch_layouts" / "study.json", encoding="utf-8") as f:
        study = json.load(f)
    assert study["seeds"] == [1] and study["robots"] == [2, 3]
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?|unknown", study["provenance"]["commit"])
    assert "make_figures.log" in os.listdir(out / "batch_layouts")
