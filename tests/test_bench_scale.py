"""The scale benchmark runs (its small cases) in CI: every case completes, none falls back to
an error, and the sparse path's memory stays a small multiple of the table it returns.
(Times are printed by the script, never asserted.)"""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_scale_quick_cases_complete(tmp_path):
    out = tmp_path / "scale.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_scale.py"), "--quick", "--json", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    rows = json.loads(out.read_text())["rows"]
    assert {r["what"] for r in rows} == {"solve_q", "solve_evf", "goql"}
    for r in rows:
        assert "error" not in r, r
        assert r["peak_mb"] > 0 and r["table_mb"] > 0
    goql = next(r for r in rows if r["what"] == "goql")
    assert goql["traced_over_table"] < 5  # the learner holds about two tables, not G·S·S arrays


def test_the_committed_scale_table_covers_the_issue_targets():
    """book/_data/scale.json is what chapter 7 plots: the large cases must be there, solved."""
    rows = json.loads((ROOT / "book" / "_data" / "scale.json").read_text())["rows"]
    by = {(r["what"], r["n"], r.get("G")): r for r in rows if "error" not in r}
    assert by[("solve_evf", 80, 40)]["peak_mb"] < 2048      # 80 x 80 open map, 40 goals
    assert by[("solve_evf", 40, 1600)]["peak_mb"] < 4096    # 40 x 40, every cell a goal
    assert by[("solve_q", 120, 40)]["peak_mb"] < 2048       # 120 x 120
