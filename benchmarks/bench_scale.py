"""How the exact planners and the learner scale with the world: time and peak memory.

    python benchmarks/bench_scale.py                 # the full table (a few minutes)
    python benchmarks/bench_scale.py --quick         # small cases only (CI runs this, ~20 s)
    python benchmarks/bench_scale.py --json out.json # also write the rows (chapter 7 plots them)
    python benchmarks/bench_scale.py --src OLD/src   # measure another checkout of boolrl

Each case runs in a fresh Python process, so its peak resident memory (``ru_maxrss``) is
its own, and ``tracemalloc`` gives the peak of the call's own allocations ("alloc": numpy
arrays are traced; the interpreter, numba and imported modules are not); a case is also
given an address-space cap (``--cap-gb``, default 8) so a request
that cannot fit ends as "MemoryError" in the table instead of swapping the machine.
Worlds are open n × n maps (a wall around them); "G" is the number of goals: 40 cells
spread over the map, or every cell. ``goql`` learns 20,000 samples of one random task
(its memory is what matters here; its speed is measured by ``bench_learning.py``).
"alloc/table" is the call's peak allocation as a multiple of its result table: (S, A) for
``solve_q``, (S, G, A) for ``solve_evf`` and ``goql``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

CASE = r"""
import json, resource, sys, time
cap = int(sys.argv[5]) * 2**30
resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
what, n, goals = sys.argv[1], int(sys.argv[2]), sys.argv[3]
out = {"what": what, "n": n, "S": n * n}
try:
    import numpy as np
    import boolrl
    layout = "\n".join(["#" * (n + 2)] + ["#" + "." * n + "#" for _ in range(n)] + ["#" * (n + 2)])
    cells = [(r, c) for r in range(1, n + 1) for c in range(1, n + 1)]
    if goals == "all":
        chosen = cells
    else:
        idx = np.linspace(0, len(cells) - 1, int(goals)).round().astype(int)
        chosen = [cells[i] for i in sorted(set(idx.tolist()))]
    env = boolrl.FourRooms(layout=layout, goals=chosen, slip_prob=float(sys.argv[4]))
    out["G"] = env.n_goals
    task = boolrl.Task(np.random.default_rng(0).random(env.n_goals) < 0.5)
    if what == "goql":  # compile first (numba's compiler memory is not the learner's)
        boolrl.goql(boolrl.FourRooms(), boolrl.Task.full(40), seed=0, stop=boolrl.Budget(samples=200))
    import tracemalloc
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    tracemalloc.start()
    t0 = time.perf_counter()
    if what == "solve_q":
        boolrl.solve_q(env, task)
        table = env.n_states * env.model.n_actions * 8
    elif what == "solve_evf":
        boolrl.solve_evf(env, task)
        table = env.n_states * env.n_goals * env.model.n_actions * 8
    elif what == "goql":
        boolrl.goql(env, task, seed=0, stop=boolrl.Budget(samples=20_000))
        table = env.n_states * env.n_goals * env.model.n_actions * 8
    out["seconds"] = round(time.perf_counter() - t0, 2)
    traced = tracemalloc.get_traced_memory()[1]  # numpy's arrays are traced: the call's own allocations
    tracemalloc.stop()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    out["peak_mb"] = round(peak / 2**20, 1)
    out["table_mb"] = round(table / 2**20, 2)
    out["traced_mb"] = round(traced / 2**20, 1)
    out["traced_over_table"] = round(traced / table, 2)
except MemoryError:
    out["error"] = "MemoryError"
except Exception as exc:  # a boolrl refusal (PlanningError ...) is a result too
    out["error"] = f"{type(exc).__name__}: {str(exc)[:80]}"
print(json.dumps(out))
"""

QUICK = [("solve_q", 20, "40"), ("solve_evf", 20, "40"), ("solve_evf", 20, "all"), ("goql", 20, "40")]
FULL = [("solve_q", n, "40") for n in (10, 20, 40, 80, 120)] + \
       [("solve_evf", n, "40") for n in (10, 20, 40, 80)] + \
       [("solve_evf", n, "all") for n in (10, 20, 40)] + \
       [("goql", n, "40") for n in (10, 20, 40, 80)]


def run_case(what: str, n: int, goals: str, *, slip: float, cap_gb: int, src: str | None) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    if src:
        env["PYTHONPATH"] = str(Path(src).absolute())
    done = subprocess.run([sys.executable, "-c", CASE, what, str(n), goals, str(slip), str(cap_gb)],
                          capture_output=True, text=True, env=env, timeout=1800)
    lines = done.stdout.strip().splitlines()
    if not lines:
        return {"what": what, "n": n, "S": n * n, "error": (done.stderr.strip().splitlines() or ["crashed"])[-1][:80]}
    return json.loads(lines[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small cases only")
    ap.add_argument("--slip", type=float, default=0.1, help="slip probability (default 0.1: 4 successors per move)")
    ap.add_argument("--cap-gb", type=int, default=8, help="address-space cap per case (default 8)")
    ap.add_argument("--src", help="the src/ folder of the boolrl to measure (default: the installed one)")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = ap.parse_args()
    rows = []
    print(f"{'what':<10} {'n×n':>8} {'S':>6} {'G':>6} {'seconds':>8} {'peak MB':>8} {'table MB':>9} "
          f"{'alloc MB':>9} {'alloc/table':>11}")
    for what, n, goals in QUICK if args.quick else FULL:
        r = run_case(what, n, goals, slip=args.slip, cap_gb=args.cap_gb, src=args.src)
        rows.append(r)
        if "error" in r:
            print(f"{what:<10} {f'{n}×{n}':>8} {r['S']:>6} {goals:>6}  {r['error']}")
        else:
            print(f"{what:<10} {f'{n}×{n}':>8} {r['S']:>6} {r['G']:>6} {r['seconds']:>8} {r['peak_mb']:>8} "
                  f"{r['table_mb']:>9} {r['traced_mb']:>9} {r['traced_over_table']:>11}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"slip_prob": args.slip, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
