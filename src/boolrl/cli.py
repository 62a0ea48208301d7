"""``python -m boolrl <command>``: the library's command line.

Conventions every command follows: ``--help``; ``--json`` prints exactly one JSON object
on stdout (progress bars and messages go to stderr); ``--seed`` fixes every random choice.

Adding a command: write ``_add_<name>(subparsers)`` that builds its parser and sets
``func=_cmd_<name>``, write ``_cmd_<name>(args) -> int`` (import heavy modules inside it),
and append ``_add_<name>`` to :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from .checks import Checks
from .conventions import CONVENTIONS
from .errors import BoolrlError, ExperimentError, OutputError
from .outputs import claim_out_dir, output_set, write_file

__all__ = ["main", "build_parser", "COMMANDS"]

_check = Checks(BoolrlError)


def _argument(convert: Callable[[str], Any], check: Callable[[Any, str], Any]) -> Callable[[str], Any]:
    """An argparse type: ``convert`` the text, then ``check`` it with the library's own check.

    A refusal becomes argparse's one-line ``argument --NAME: the value must be ..., got ...``
    and exit status 2, in the words the library uses for the same problem.
    """

    def parse(text: str) -> Any:
        try:
            value = convert(text)
        except ValueError:
            value = text  # not a number at all: the check refuses it in its own words
        try:
            return check(value, "the value")
        except BoolrlError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


#: ``--seed``: a non-negative integer (numpy's SeedSequence refuses negative ones).
_seed = _argument(int, lambda v, name: _check.seed(v, name, allow_none=False))

#: ``--slip``, ``--epsilon``: a probability in [0, 1].
_probability = _argument(float, _check.probability)

#: ``--alpha``: a step size in (0, 1].
_step_size = _argument(float, lambda v, name: _check.probability(v, name, open_low=True))

#: ``--vmax``: a finite number (the library checks that it is optimistic).
_real = _argument(float, _check.real)

#: ``--tol``: the values criterion's tolerance, in (0, 1) (the library checks where it applies).
_tolerance = _argument(float, lambda v, name: _check.real(v, name, minimum=0, maximum=1, open_low=True,
                                                          open_high=True))


def _add_tol(p: argparse.ArgumentParser, what: str) -> None:
    """``--tol``: the values criterion's tolerance (ours 1e-3, the authors' code 1e-5)."""
    p.add_argument("--tol", type=_tolerance, default=None, metavar="TOL",
                   help=f"{what}the values criterion's tolerance in a deterministic world, in (0, 1) (default 1e-3, "
                        "ours; the authors' code uses 1e-5); only with --solved-when values and slip 0; recorded in "
                        "the output when given")


def _add_learner_settings(p: argparse.ArgumentParser, what: str) -> None:
    """``--epsilon`` and ``--alpha``: the learners' settings (the paper states neither)."""
    p.add_argument("--epsilon", type=_probability, default=0.5,
                   help=f"exploration rate of {what}'s learners, in [0, 1] (default 0.5, ours; the authors' code "
                        "uses 1); recorded in the output when not the default")
    p.add_argument("--alpha", type=_step_size, default=1.0,
                   help=f"step size of {what}'s learners, in (0, 1] (default 1, as in the authors' code; with slips "
                        "the first of the decaying steps); recorded in the output when not the default")


def _add_common(p: argparse.ArgumentParser, *, seed: int = 0) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout (progress goes to stderr)")
    p.add_argument("--seed", type=_seed, default=seed, help=f"random seed, a non-negative integer (default {seed})")


#: Upper bounds of the size options: large enough for any experiment of the paper's kind
#: (it uses 25 runs x 50 tasks, 1000 episodes), small enough that a typo such as
#: ``--runs 1000000000`` is refused at once instead of failing after minutes.
LIMITS = {"runs": 1000, "tasks": 2000, "episodes": 100_000, "samples": 10_000_000, "repeats": 100,
          "zeroshot_tasks": 2000, "jobs": 64}


def _count(name: str) -> Callable[[str], int]:
    """An argparse type: an integer in [1, LIMITS[name]]."""
    return _argument(int, lambda v, what: _check.integer(v, what, minimum=1, maximum=LIMITS[name]))


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C (output sets removed)."""


class _StdoutFailed(Exception):
    """Writing to stdout failed (a closed pipe, a full device): handled once, in :func:`main`."""


def _print(text: str) -> None:
    """Print one line on stdout, flushed now so a failure is seen here and not at exit."""
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except OSError as exc:  # BrokenPipeError included
        raise _StdoutFailed(exc) from None


def _emit(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        _print(json.dumps(result))
    else:
        width = max(len(k) for k in result)
        _print("\n".join(f"{key:<{width}}  {value}" for key, value in result.items()))


# bench --------------------------------------------------------------------------------
def _add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="measure the learners' speed against a straightforward implementation",
        description=(
            "Goal-oriented Q-learning and Q-learning on the 40-goal Four Rooms (slip 0, epsilon 1, "
            "alpha 1, a random task): the batched learners against a naive one (dicts of numpy rows, "
            "a Python loop over goals) doing the same transitions with the same seeds."
        ),
    )
    _add_common(p)
    p.add_argument("--runs", type=_count("runs"), default=25, help=f"runs learned in lockstep (default 25, at most {LIMITS['runs']:,})")
    p.add_argument("--samples", type=_count("samples"), default=5000, help=f"transitions per run (default 5000, at most {LIMITS['samples']:,})")
    p.add_argument("--repeats", type=_count("repeats"), default=3, help="timings of the fast learner, median taken (default 3)")
    p.add_argument("--engine", choices=("auto", "numpy", "numba"), default="auto",
                   help="the fast learners' engine (default auto: numba when installed)")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_all

    result = run_all(seed=args.seed, runs=args.runs, samples=args.samples, repeats=args.repeats, engine=args.engine)
    _emit(result, args.json)
    return 0


def _progress(args: argparse.Namespace) -> bool | None:
    return False if args.quiet else None  # None: a bar on stderr when it is a terminal


def _add_out(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", help="also write CSV tables and PNG figures into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


# lifelong -----------------------------------------------------------------------------
def _add_lifelong(sub: Any) -> None:
    p = sub.add_parser(
        "lifelong",
        help="Algorithm 1 (or the MaxQInit baseline) over a task distribution",
        description=(
            "Lifelong agents on the 40-goal Four Rooms. For each task the compose agent (Algorithm 1) "
            "composes it zero-shot from its library when it can, and otherwise learns it with goal-oriented "
            "Q-learning; the maxqinit agent learns every task with Q-learning from the max of its earlier Q "
            "tables. Prints per run: which tasks were learned, the samples spent on each, and the expression "
            "(composed) or skill name (learned)."
        ),
    )
    _add_common(p)
    p.add_argument("--distribution", choices=("best", "sampled", "worst"), default="sampled",
                   help="task distribution (default sampled)")
    p.add_argument("--runs", type=_count("runs"), default=25, help=f"independent lifetimes (default 25, at most {LIMITS['runs']:,})")
    p.add_argument("--tasks", type=_count("tasks"), default=50, help=f"tasks per lifetime (default 50, at most {LIMITS['tasks']:,})")
    p.add_argument("--agent", choices=("compose", "mask", "maxqinit"), default="compose",
                   help="compose: Algorithm 1 (default); mask: Algorithm 1 with the goal-set view's coverage "
                        "test (beyond the paper); maxqinit: the baseline on the same tasks")
    p.add_argument("--slip", type=_probability, default=0.0, help="slip probability (default 0)")
    p.add_argument("--solved-when", choices=("values", "policy"), default="values",
                   help="when a learned task counts as solved: values = every value within 1e-3 of the exact "
                        "planner (default; with slips: greedy policy as good as the planner's within 0.01), "
                        "policy = the greedy policy picks an optimal action in every state (the paper states "
                        "no rule; see boolrl.lifelong.default_stop)")
    _add_tol(p, "")
    p.add_argument("--few-shot", action="store_true",
                   help="start learning from the library's best composition instead of zeros (beyond the paper)")
    _add_learner_settings(p, "the agent")
    p.add_argument("--start", choices=("zeros", "max", "optimistic"), default="zeros",
                   help="where learning a task starts: zeros (default); max = compose/mask agents: the max over the "
                        "library's EVFs, MaxQInit for EVFs (beyond the paper); optimistic = compose/mask agents: "
                        "every entry at r_MAX (an optimistic start, beyond the paper); maxqinit agent: MaxQInit "
                        "as Abel et al. (2018) publish it, --vmax for the first --optimistic-tasks tasks, then the max")
    p.add_argument("--convention", choices=CONVENTIONS, default="paper",
                   help="reward convention: paper (default; goal reward 1, gamma 0.95) or authors (their code's: "
                        "step -0.1, goal 2, wrong-goal penalty, gamma 1)")
    p.add_argument("--optimistic-tasks", type=_argument(int, lambda v, name: _check.integer(
                       v, name, minimum=0, maximum=LIMITS["tasks"])), default=20, metavar="M",
                   help="with --start optimistic: tasks that start from --vmax (default 20, the authors' code)")
    p.add_argument("--vmax", type=_real, default=None,
                   help="with --start optimistic: the optimistic value (default r_MAX = 1, the largest return a task "
                        "pays)")
    _add_out(p)
    p.set_defaults(func=_cmd_lifelong)


def _run_and_write(args: argparse.Namespace, compute: Callable[[], dict], write: Callable[[Any, dict], None],
                   summary: Callable[[dict], dict]) -> int:
    """The shape of every experiment command: refuse a bad --out before any work (and hold
    the folder, so that a second run to it is refused at once), compute, write the files as
    one set (boolrl.outputs), then print the JSON or a summary. If only the files could not
    be written, the result is still printed before the error."""
    if not args.out:
        _emit(compute() if args.json else summary(compute()), args.json)
        return 0
    with claim_out_dir(args.out):
        result = compute()
        try:
            with output_set(args.out) as out:
                write(out, result)
        except OutputError:
            _emit(result if args.json else summary(result), args.json)
            raise
    _emit(result if args.json else summary(result), args.json)
    return 0


def _cmd_lifelong(args: argparse.Namespace) -> int:
    from .experiments import lifelong_result, summarise_lifelong, write_lifelong_csv

    def write(out: Any, result: dict) -> None:
        series = {f"{args.agent}-{args.distribution}": result}
        write_lifelong_csv(out / "lifelong.csv", series)
        _lifelong_png(out / "lifelong.png", series)

    return _run_and_write(args, lambda: lifelong_result(
        distribution=args.distribution, runs=args.runs, tasks=args.tasks, agent=args.agent, slip=args.slip,
        few_shot=args.few_shot, seed=args.seed, solved_when=args.solved_when, epsilon=args.epsilon, alpha=args.alpha,
        start=args.start, optimistic_tasks=args.optimistic_tasks, vmax=args.vmax, tol=args.tol,
        convention=args.convention, progress=_progress(args)),
        write, summarise_lifelong)


def _lifelong_png(path: Any, series: dict) -> None:
    import numpy as np

    from . import plotting

    samples = {k: np.array([r["samples"] for r in v["runs"]]) for k, v in series.items()}
    write_file(path, plotting.to_png(plotting.figure3(samples), dpi=120))


# zeroshot -----------------------------------------------------------------------------
def _add_zeroshot(sub: Any) -> None:
    p = sub.add_parser(
        "zeroshot",
        help="Figure 2: composed vs optimal returns of random tasks after the six base tasks",
        description=(
            "Learns the six base tasks (with slips: takes them from the exact planner), then writes random "
            "tasks as sums of products of them and composes their value functions zero-shot. Prints, per task, "
            "the expression and the exact expected discounted returns (averaged over start states) of the "
            "optimal and the composed policy, plus Monte Carlo estimates from --episodes random starts."
        ),
    )
    _add_common(p)
    p.add_argument("--tasks", type=_count("zeroshot_tasks"), default=50, help=f"random tasks (default 50, at most {LIMITS['zeroshot_tasks']:,})")
    p.add_argument("--slip", type=_probability, default=0.0, help="slip probability (default 0)")
    p.add_argument("--episodes", type=_count("episodes"), default=1000, help=f"Monte Carlo episodes per task (default 1000, at most {LIMITS['episodes']:,})")
    _add_out(p)
    p.set_defaults(func=_cmd_zeroshot)


def _cmd_zeroshot(args: argparse.Namespace) -> int:
    from .experiments import write_zeroshot_csv, zeroshot_result

    def write(out: Any, result: dict) -> None:
        from . import plotting

        write_zeroshot_csv(out / "zeroshot.csv", [result])
        ax = plotting.figure2([r["optimal"] for r in result["tasks"]], [r["composed"] for r in result["tasks"]],
                              title=f"slip {args.slip:g}")
        write_file(out / "zeroshot.png", plotting.to_png(ax.figure, dpi=120))

    def summary(result: dict) -> dict:
        gaps = [r["optimal"] - r["composed"] for r in result["tasks"]]
        return {"tasks": len(gaps), "max_gap": max(gaps), "mean_gap": sum(gaps) / len(gaps)}

    return _run_and_write(args, lambda: zeroshot_result(tasks=args.tasks, slip=args.slip, seed=args.seed,
                                                        episodes=args.episodes, progress=_progress(args)),
                          write, summary)


# reproduce ----------------------------------------------------------------------------
def _add_reproduce(sub: Any) -> None:
    p = sub.add_parser(
        "reproduce",
        help="both of the paper's figures at its scale (CSV + PNG)",
        description=(
            "Figure 3 (samples per task over 25 lifetimes of 50 tasks, for D_best, D_sampled, D_worst and the "
            "MaxQInit baseline on D_sampled's and on D_worst's tasks), once per device for 'solved' "
            "(figure3_values.csv/.png, figure3_policy.csv/.png), and Figure 2 (50 zero-shot tasks at slips "
            "0, 0.1, 0.2, 0.3; figure2.csv/.png), written to --out as one set. The series run in parallel "
            "processes (--jobs); the results are those of a serial run, bit for bit. --epsilon and --alpha set "
            "Figure 3's learners; when either is not the default the set also holds settings.json."
        ),
    )
    _add_common(p)
    p.add_argument("--out", metavar="DIR", default="boolrl-figures", help="output folder (default boolrl-figures)")
    p.add_argument("--runs", type=_count("runs"), default=25, help="lifetimes per series (default 25, the paper's)")
    p.add_argument("--tasks", type=_count("tasks"), default=50, help=f"tasks per lifetime (default 50, at most {LIMITS['tasks']:,})")
    p.add_argument("--zeroshot-tasks", type=_count("zeroshot_tasks"), default=50, help="random tasks of Figure 2 (default 50)")
    p.add_argument("--episodes", type=_count("episodes"), default=1000, help=f"Monte Carlo episodes per task (default 1000, at most {LIMITS['episodes']:,})")
    p.add_argument("--solved-when", choices=("values", "policy", "both"), default="both",
                   help="the device(s) for 'solved' in Figure 3 (default both: one CSV and PNG each)")
    _add_tol(p, "Figure 3's ")
    p.add_argument("--jobs", type=_count("jobs"), default=None,
                   help="processes to run the series in (default: one per core); results do not depend on it")
    _add_learner_settings(p, "Figure 3")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .experiments import reproduce

    def started(pids: list[int]) -> None:  # a marker that the work has begun (the tests wait for it)
        if not args.quiet:
            workers = f" in worker processes {', '.join(map(str, pids))}" if pids else ""
            print(f"boolrl reproduce: computing{workers}", file=sys.stderr, flush=True)

    devices = ("values", "policy") if args.solved_when == "both" else (args.solved_when,)
    try:  # reproduce() claims --out before any work
        summary = reproduce(args.out, runs=args.runs, tasks=args.tasks, zeroshot_tasks=args.zeroshot_tasks,
                            episodes=args.episodes, seed=args.seed, devices=devices, epsilon=args.epsilon,
                            alpha=args.alpha, tol=args.tol, jobs=args.jobs, progress=_progress(args),
                            started=started)
    except OutputError as err:
        if getattr(err, "result", None) is not None:  # only the files failed: the numbers are not lost
            _print(json.dumps(err.result) if args.json else json.dumps(err.result, indent=2))
        raise
    _print(json.dumps(summary) if args.json else json.dumps(summary, indent=2))
    return 0


# sweep --------------------------------------------------------------------------------
#: ``--slip`` of a sweep: a probability in [0, 1) (at slip 1 no move goes where it was meant to).
_slip_below_one = _argument(float, lambda v, name: _check.probability(v, name, open_high=True))


def _add_sweep(sub: Any) -> None:
    from .sweep import DEFAULTS, SERIES

    p = sub.add_parser(
        "sweep",
        help="the verdict map: lifelong series over a grid of settings, resumable, locally or on Dask",
        description=(
            "Runs every series (--series) for --runs lifetimes in every setting of the grid --epsilon x "
            "--solved-when x --slip x --tasks. Each lifetime of a series in a setting is one job, written into "
            "--out as soon as it finishes: a rerun with the same --out runs only the missing jobs (flags not "
            "given are the folder's; flags that differ from the folder's are refused). The finished folder is "
            "one result set: sweep.json (plan, totals, verdict table), sweep.csv (samples per task) and a "
            "manifest. Jobs run in local processes (--jobs) or on an existing Dask scheduler (--scheduler, "
            "needs boolrl[sweep]); the files do not depend on where they ran. --report prints the verdict "
            "table of a finished --out as Markdown."
        ),
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout (progress goes to stderr)")
    p.add_argument("--out", metavar="DIR", required=True, help="the sweep's folder (new, or a sweep to resume)")
    p.add_argument("--epsilon", type=_probability, nargs="+", metavar="E",
                   help=f"exploration rates of the learners (default {' '.join(map(str, DEFAULTS['epsilon']))})")
    p.add_argument("--solved-when", choices=("values", "policy"), nargs="+",
                   help="devices for 'solved' (default values; see boolrl.lifelong.default_stop)")
    p.add_argument("--tol", type=_tolerance, default=None, metavar="TOL",
                   help="the values criterion's tolerance in a deterministic world, in (0, 1) (default 1e-3, ours; "
                        "the authors' code uses 1e-5); only when every setting is --solved-when values at --slip 0; "
                        "recorded in sweep.json when not the default")
    p.add_argument("--slip", type=_slip_below_one, nargs="+", metavar="P", help="slip probabilities in [0, 1) (default 0)")
    p.add_argument("--tasks", type=_count("tasks"), nargs="+", metavar="N",
                   help=f"lifetime lengths in tasks (default {DEFAULTS['tasks'][0]}, at most {LIMITS['tasks']:,})")
    p.add_argument("--runs", type=_count("runs"), metavar="N",
                   help=f"lifetimes per setting and series (default {DEFAULTS['runs']}, at most {LIMITS['runs']:,})")
    p.add_argument("--series", choices=list(SERIES), nargs="+", metavar="NAME",
                   help=f"series to run, of {', '.join(repr(n) for n in SERIES)} (default Figure 3's: "
                        f"{', '.join(repr(n) for n in DEFAULTS['series'])})")
    p.add_argument("--seed", type=_seed, help=f"random seed, a non-negative integer (default {DEFAULTS['seed']})")
    p.add_argument("--convention", choices=CONVENTIONS, default=None,
                   help="reward convention of every job: paper (default; goal reward 1, gamma 0.95) or authors "
                        "(their code's: step -0.1, goal 2, wrong-goal penalty, gamma 1); recorded in sweep.json "
                        "when not the default")
    engine = p.add_mutually_exclusive_group()
    engine.add_argument("--jobs", type=_count("jobs"), default=None,
                        help="local worker processes (default: one per core); results do not depend on it")
    engine.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run the jobs on this existing Dask scheduler's workers (needs boolrl[sweep])")
    p.add_argument("--report", action="store_true",
                   help="compute nothing: print the verdict table of the finished sweep in --out as Markdown")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep

    plan = sweep.resolve_plan(args.out, epsilon=args.epsilon, solved_when=args.solved_when, slip=args.slip,
                              tasks=args.tasks, runs=args.runs, series=args.series, seed=args.seed, tol=args.tol,
                              convention=args.convention)
    if args.report:
        if args.scheduler is not None or args.jobs is not None:
            raise ExperimentError("--report computes nothing: it takes no --jobs or --scheduler")
        _print(sweep.report(args.out, plan).rstrip("\n"))
        return 0

    def started(to_run: int, done_before: int) -> None:
        if not args.quiet:
            where = f"on the Dask scheduler {args.scheduler}" if args.scheduler else "in local processes"
            print(f"boolrl sweep: {to_run} jobs to run {where} ({done_before} done before)", file=sys.stderr,
                  flush=True)

    executor = sweep.dask_executor(args.scheduler) if args.scheduler else sweep.local_executor(args.jobs)
    try:
        with executor as pool:
            summary = sweep.sweep(args.out, plan, executor=pool, progress=_progress(args), started=started)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: say that the work done is not lost
        print(f"boolrl sweep: the jobs that finished are kept in {args.out}; rerun the same command to resume",
              file=sys.stderr)
        raise
    _print(json.dumps(summary) if args.json else json.dumps(summary, indent=2))
    return 0


# course, workbook, book (the teaching layer, boolrl.book: imported inside the commands) ------
_BOOK_HELP = "the book's folder of chapters (default: the checkout's book/; required when boolrl is installed)"


def _add_folder_command(sub: Any, name: str, help_text: str, description: str) -> None:
    """A command that writes a folder from the book's chapters (``boolrl.book.course.write_<name>``)."""
    p = sub.add_parser(name, help=help_text, description=description)
    p.add_argument("dir", metavar="DIR", help="the folder to write (absent or empty unless --force)")
    p.add_argument("--book", metavar="PATH", help=_BOOK_HELP)
    p.add_argument("--force", action="store_true", help="write into a non-empty DIR, overwriting files")
    p.set_defaults(func=_cmd_folder)


def _cmd_folder(args: argparse.Namespace) -> int:
    from .book import course

    write = {"course": course.write_course, "workbook": course.write_workbook}[args.command]
    for path in write(args.dir, args.book, force=args.force):
        _print(str(path))
    if args.command == "course":
        _print("")
        _print(course.next_steps(args.dir))
    return 0


def _add_course(sub: Any) -> None:
    _add_folder_command(
        sub, "course",
        "write an nbgrader course directory: one assignment per chapter, autograded exercises",
        "Writes DIR/nbgrader_config.py and DIR/source/<chapter>/<chapter>.ipynb for every chapter. Each "
        "exercise's answer cell holds the book's solution as an nbgrader solution region; a locked record "
        "cell after its self-check records the answer, which nbgrader autograde judges in its own process "
        "(boolrl.book.grading). Prints the nbgrader commands to run next in DIR.",
    )


def _add_workbook(sub: Any) -> None:
    _add_folder_command(
        sub, "workbook",
        "copy clean, unanswered chapters to work in (reset = a new copy)",
        "Copies every chapter into DIR without the solutions and without the outputs of the exercise cells "
        "(figures stay), plus a README.txt; the committed book is never edited.",
    )


def _add_book(sub: Any) -> None:
    p = sub.add_parser(
        "book", help="the book's own chores: measure run times, estimate reading times, regenerate teaching.md's "
                             "tables, run the solutions, tidy, PDF",
        description="Maintenance of the book's notebooks (boolrl.book). `python -m boolrl.book ARGS` is the same "
                    "as `python -m boolrl book ARGS`.")
    tasks = p.add_subparsers(dest="book_command", metavar="<book command>", required=True)
    runtimes = tasks.add_parser("runtimes", help="run chapters in fresh kernels, record their run times, "
                                                 "then rewrite teaching.md's tables")
    runtimes.add_argument("chapters", nargs="*", help="chapter stems to measure (default: all)")
    runtimes.add_argument("--save", action="store_true", help="also write each executed notebook back to its file")
    runtimes.add_argument("--threads", type=int, default=None, metavar="N",
                          help="BLAS/OpenMP threads of the kernel (default: none set, a reader's default threads; "
                               "1 is how nbgrader and CI run a chapter)")
    runtimes.add_argument("--repeats", type=int, default=1, metavar="N",
                          help="fresh kernels per chapter; the median is recorded (default 1)")
    tasks.add_parser("tables", help="rewrite teaching.md's generated tables (run times, exercises)")
    tasks.add_parser("tidy", help="without running anything: drop live widget views, add alt text to the committed "
                                  "figures, and put every notebook in the form JupyterLab saves (merged streams)")
    solutions = tasks.add_parser("solutions", help="run each chapter's solutions in a fresh kernel and store "
                                                   "what they print in their (closed) solution cells")
    solutions.add_argument("chapters", nargs="*", help="chapter stems (default: all)")
    solutions.add_argument("--check", action="store_true",
                           help="write nothing; fail if a stored result differs from a fresh run's")
    reading = tasks.add_parser("reading-times", help="estimate each chapter's reading and exercise minutes from "
                                                     "its committed notebook (words, code, figures, exercise kinds)")
    mode = reading.add_mutually_exclusive_group()
    mode.add_argument("--save", action="store_true",
                      help="rewrite each chapter header's 'Reading time' line and teaching.md's tables")
    mode.add_argument("--check", action="store_true",
                      help="write nothing; fail if a header or teaching.md's table disagrees with the estimate")
    pdf = tasks.add_parser("pdf", help="write the built book as one PDF (every _toc.yml page, in order)")
    pdf.add_argument("out", metavar="PATH", type=Path, help="the PDF file to write")
    pdf.add_argument("--html", metavar="DIR", type=Path, default=None,
                     help="the built HTML book (default: the book's _build/html, from `jupyter-book build .`)")
    pdf.add_argument("--solutions", choices=("omit", "appendix"), default="omit",
                     help="leave the folded solutions out (default), or print them in an appendix")
    pdf.add_argument("--chromium", metavar="PATH", default=None,
                     help="the Chromium binary (default: $BOOLRL_CHROMIUM or chromium on PATH)")
    pdf.add_argument("--root", metavar="DIR", type=Path, default=None,
                     help="the folder of the book's _toc.yml and _config.yml (default: the checkout's root)")
    for name, task in tasks.choices.items():
        if name != "pdf":  # the PDF is made of the built site, whose root is --root
            task.add_argument("--book", metavar="PATH", help=_BOOK_HELP)
    p.set_defaults(func=_cmd_book)


def _cmd_book(args: argparse.Namespace) -> int:
    if args.book_command == "pdf":
        from .book import pdf

        return pdf.run(args)
    if args.book_command == "solutions":
        from .book.solutions import run_command as run_solutions

        return run_solutions(args.chapters, book=args.book, check=args.check)
    if args.book_command == "reading-times":
        from .book.reading import run_command as run_reading

        return run_reading(book=args.book, save=args.save, check=args.check)
    from .book.prose import run_command

    return run_command(args.book_command, getattr(args, "chapters", ()), book=args.book,
                       save=getattr(args, "save", False), threads=getattr(args, "threads", None),
                       repeats=getattr(args, "repeats", 1))


#: Each entry adds one subcommand to the parser.
COMMANDS: list[Callable[[Any], None]] = [_add_bench, _add_lifelong, _add_zeroshot, _add_reproduce, _add_sweep,
                                          _add_course, _add_workbook, _add_book]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="boolrl",
        description="Logical composition for lifelong RL (Nangue Tasse, James & Rosman 2020): headless commands.",
    )
    sub = parser.add_subparsers(dest="command", metavar="<command>", required=True)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status.

    0 success; 2 bad input (a boolrl error, one line on stderr; argparse's errors too);
    130 Ctrl-C and 143 SIGTERM (one line; an output set is written whole or not at all);
    1 stdout could not be written (a closed pipe exits quietly, as ``head`` expects; a
    full device gets one line).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = _on_sigterm()
    try:
        return int(args.func(args) or 0)
    except BoolrlError as exc:  # boolrl's errors name the problem: show it without a traceback
        print(f"boolrl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print(f"boolrl {args.command}: terminated (SIGTERM); no output was left half-written", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:  # output sets are written whole or not at all (boolrl.outputs)
        print(f"boolrl {args.command}: interrupted; no output was left half-written", file=sys.stderr)
        return 130
    except _StdoutFailed as failed:
        exc = failed.args[0]
        _silence_stdout()
        if not isinstance(exc, BrokenPipeError):  # the reader left: nothing to say, and no one to say it to
            print(f"boolrl {args.command}: error: cannot write to stdout: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # a print() of the teaching layer (book pdf, runtimes, solutions) to a closed pipe
        if not _stdout_broken():
            raise  # another pipe (a subprocess's): a real error, with its traceback
        _silence_stdout()
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _on_sigterm():
    """Make SIGTERM raise :class:`Terminated` (main thread only); returns the previous handler."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def terminate(signum: int, frame: Any) -> None:
        raise Terminated

    return signal.signal(signal.SIGTERM, terminate)


def _stdout_broken() -> bool:
    """True when stdout cannot be flushed (its reader has gone)."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        return True
    return False


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's own flush at exit fails no more
    (the way the Python docs handle a closed pipe)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # pragma: no cover — stdout is not a file
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
