"""The controller screen's paired comparison (host/agent_host/bench/controller_screen.py): runs
pair by class, layout and N, an incomplete run counts 0, and scipy gives the signed-rank p."""
import importlib.util
import os

_PATH = os.path.join(os.path.dirname(__file__), "..", "..", "..", "host", "agent_host", "bench", "controller_screen.py")
_spec = importlib.util.spec_from_file_location("controller_screen", _PATH)
screen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(screen)


def _run(cls, k, n, var, eff):
    return {"cls": cls, "k": k, "n": n, "var": var, "eff": eff}


def test_pairs_by_layout_and_n_and_reports_the_signed_rank_p():
    rows = []
    for k in range(1, 9):
        rows.append(_run("maze", k, 3, "base", 0.5))
        rows.append(_run("maze", k, 3, "new", 0.5 + 0.01 * k))      # faster every time
    rows.append(_run("maze", 9, 3, "base", 0.6))                     # no partner: left out
    rows.append(_run("rooms", 1, 1, "base", 0.7))
    rows.append(_run("rooms", 1, 1, "new", 0.0))                     # incomplete: counts 0
    lines = screen.pair_lines(rows, "base")
    maze = next(x for x in lines if " maze " in x)
    assert "pairs   8" in maze and "difference +0.045" in maze and "faster in 8, slower in 0" in maze
    assert "Wilcoxon p 0.00781" in maze                               # exact: 2 / 2^8
    rooms = next(x for x in lines if " rooms " in x)
    assert "pairs   1" in rooms and "-0.700" in rooms and rooms.endswith("Wilcoxon p -")
    total = next(x for x in lines if " all " in x)
    assert "pairs   9" in total and "faster in 8, slower in 1" in total
    assert screen.pair_lines([_run("maze", 1, 1, "base", 0.5)], "base") == []
