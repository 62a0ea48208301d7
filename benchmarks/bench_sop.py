"""Time sum of products + minimisation, and measure composed-vs-optimal gaps under slips.

    python benchmarks/bench_sop.py            # both parts
    python benchmarks/bench_sop.py --sop      # timings only (a few seconds)
    python benchmarks/bench_sop.py --gaps     # slips only (~1 min on two cores)

Part 1: for 6, 10 and 40 random learned tasks on the 40-goal world and random expressible
targets (a random subset of the goals' signature classes), the median time of ``sop`` (which
includes the minimisation) and of ``compose`` over the tasks, and for 6 tasks the same
problems through ``sympy.logic.SOPform`` with every absent signature a don't-care.

Part 2 (the paper's Figure 2 setting): 50 random tasks, composed from the six exact base
EVFs by ``sop``, in worlds with slip 0, 0.1, 0.2, 0.3: the largest |composed − exact| EVF
difference, and the gap between the optimal return and the composed greedy policy's exact
return (max over start states and tasks, and mean over both).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import sympy
from sympy.logic import SOPform
from sympy.logic.boolalg import And, Or

from boolrl import FourRooms, Task, base_tasks, compose, evaluate, solve_evf, solve_q, sop
from boolrl.minimise import EXACT_LIMIT, signatures


def size(e) -> tuple[int, int]:
    terms = e.args if isinstance(e, Or) else (e,)
    return len(terms), sum(len(t.args) if isinstance(t, And) else 1 for t in terms)


def bench_sop(rng: np.random.Generator, trials: int = 20) -> None:
    print(f"sum of products on 40 goals, {trials} random (library, expressible target) pairs each;"
          f" exact prime implicants up to {EXACT_LIMIT} learned tasks, greedy above")
    print(f"{'learned':>8} {'sop ms (median)':>16} {'sop ms (max)':>13} {'compose ms':>11}"
          f" {'products':>9} {'literals':>9} {'SOPform ms':>11} {'SOPform prod/lit':>17}")
    for n in (6, 10, 40):
        t_sop, t_comp, sizes, t_ref, ref_sizes = [], [], [], [], []
        for _ in range(trials):
            learned = {f"T{i}": Task(rng.random(40) < 0.5) for i in range(n)}
            sig = signatures(40, learned)
            chosen = {s for s in set(sig) if rng.random() < 0.5}
            target = Task([s in chosen for s in sig])
            t0 = time.perf_counter()
            expr = sop(target, learned)
            t1 = time.perf_counter()
            assert compose(expr, learned) == target
            t2 = time.perf_counter()
            t_sop.append(t1 - t0)
            t_comp.append(t2 - t1)
            sizes.append(size(expr))
            if n <= 6:
                syms = [sympy.Symbol(k) for k in learned]
                bits = lambda s: [(s >> i) & 1 for i in range(n)]  # noqa: E731
                present = set(sig)
                t0 = time.perf_counter()
                ref = SOPform(syms, [bits(s) for s in sorted(chosen)],
                              [bits(s) for s in range(2 ** n) if s not in present])
                t_ref.append(time.perf_counter() - t0)
                ref_sizes.append(size(ref))
        prod = statistics.mean(p for p, _ in sizes)
        lit = statistics.mean(x for _, x in sizes)
        ref = (f"{1e3 * statistics.median(t_ref):>11.1f} "
               f"{statistics.mean(p for p, _ in ref_sizes):>8.1f}/{statistics.mean(x for _, x in ref_sizes):<8.1f}"
               if t_ref else f"{'(too slow)':>11} {'':>17}")
        print(f"{n:>8} {1e3 * statistics.median(t_sop):>16.1f} {1e3 * max(t_sop):>13.1f}"
              f" {1e3 * statistics.median(t_comp):>11.1f} {prod:>9.1f} {lit:>9.1f} {ref}")
    print("(SOPform with all don't-cares took ~0.5 s at 8 tasks and ~52 s at 10 in one run; not timed here)")


def bench_gaps(rng: np.random.Generator, n_tasks: int = 50) -> None:
    bases = dict(zip("abcdef", base_tasks(40)))
    targets = [Task(rng.random(40) < 0.5) for _ in range(n_tasks)]
    print(f"\ncomposed vs optimal over {n_tasks} random tasks (six exact base EVFs, sop expressions)")
    print(f"{'slip':>5} {'max |EVF diff|':>15} {'max return gap':>15} {'mean return gap':>16}"
          f" {'tasks with gap>1e-9':>20} {'mean optimal V':>15}")
    for slip in (0.0, 0.1, 0.2, 0.3):
        env = FourRooms(slip_prob=slip)
        evfs = {k: solve_evf(env, t) for k, t in bases.items()}
        worst_evf, gaps, opt_means, n_gap = 0.0, [], [], 0
        for task in targets:
            composed = compose(sop(task, bases), evfs)
            worst_evf = max(worst_evf, float(np.abs(composed.values - solve_evf(env, task).values).max()))
            optimal = solve_q(env, task).max(axis=1)
            gap = optimal - evaluate(env, task, composed.policy())
            gaps.append(gap)
            opt_means.append(optimal.mean())
            n_gap += bool(gap.max() > 1e-9)
        g = np.array(gaps)
        print(f"{slip:>5} {worst_evf:>15.2e} {g.max():>15.3e} {g.mean():>16.3e} {n_gap:>20} {np.mean(opt_means):>15.4f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sop", action="store_true", help="only the sum-of-products timings")
    p.add_argument("--gaps", action="store_true", help="only the slip gaps")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    both = not (args.sop or args.gaps)
    if args.sop or both:
        bench_sop(rng)
    if args.gaps or both:
        bench_gaps(rng)


if __name__ == "__main__":
    main()
