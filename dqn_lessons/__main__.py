"""Command line: ``python -m dqn_lessons {reproduce,verify,report,train,exercises,site} ...``
(``--help`` for each).

    python -m dqn_lessons reproduce --seeds 10 --out results/paper      # the full grid
    python -m dqn_lessons reproduce --suite beyond --seeds 10           # lesson 10's grid
    python -m dqn_lessons verify results/paper --sample 2               # re-run, compare
    python -m dqn_lessons report results/paper                          # table + figures
    python -m dqn_lessons train --config norm8 --seed 3                 # one run
    python -m dqn_lessons exercises --out exercises                     # the learner's edition
    python -m dqn_lessons site --out _site                              # the course site
"""

from __future__ import annotations

if __name__ == "__main__":  # before anything loads torch (experiments.pin_numeric_paths says why)
    from dqn_lessons.experiments import pin_numeric_paths

    pin_numeric_paths()

import argparse  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

from .config import PAPER_CONFIGS  # noqa: E402
from .experiments import KNOWN_CONFIGS, SUITES  # noqa: E402


def _command_line(argv: list[str]) -> str:
    return "python -m dqn_lessons " + " ".join(shlex.quote(a) for a in argv)


def _config_names(text: str) -> list[str]:
    names = [n for n in text.replace(",", " ").split() if n]
    unknown = [n for n in names if n not in KNOWN_CONFIGS]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown config(s) {', '.join(unknown)}; known: {', '.join(KNOWN_CONFIGS)}"
        )
    return names


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an int >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an int >= 0, got {value}")
    return value


def _positive(text: str) -> int:
    value = _non_negative(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an int >= 1, got {value}")
    return value


def _seed_list(text: str) -> list[int]:
    """``"10,11"`` or ``"10-13"`` (or a mix, ``"0,10-12"``) → the seeds, each an int >= 0."""
    seeds: list[int] = []
    for part in (p for p in text.replace(",", " ").split() if p):
        first, dash, last = part.partition("-")
        if not dash:
            seeds.append(_non_negative(part))
            continue
        low, high = _non_negative(first), _non_negative(last)
        if high < low:
            raise argparse.ArgumentTypeError(
                f"expected a range low-high with low <= high, got {part!r}"
            )
        seeds.extend(range(low, high + 1))
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(
            f"expected distinct seeds such as 10,11 or 10-13, got {text!r}"
        )
    return seeds


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m dqn_lessons",
        description="Reproduce the comparison of 'Experience Diversity in Deep Q Networks'.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    rep = commands.add_parser(
        "reproduce",
        help="train every (config, seed) under the protocol; resumes an interrupted grid",
        description="Train each config for each seed under lesson 08's protocol (1000 scored "
        "episodes from ε ≤ ε_min + 0.01), one result file per run; finished runs are skipped.",
    )
    rep.add_argument(
        "--suite",
        choices=list(SUITES),
        default="paper",
        help="the default configs and folder: 'paper' (Table 1, results/paper) or 'beyond' "
        "(lesson 10: Acrobot, MountainCar, LunarLander × 8 memories, results/beyond) or "
        "'slow_per' (lesson 10's follow-up: LunarLander's uniform and prioritized replay at a "
        "quarter of the learning rate, results/slow_per)",
    )
    rep.add_argument(
        "--configs",
        type=_config_names,
        default=None,
        help=f"configs, comma- or space-separated (default: the suite's; Table 1's are "
        f"{','.join(PAPER_CONFIGS)}; known: {','.join(KNOWN_CONFIGS)})",
    )
    rep.add_argument("--seeds", type=_positive, default=10, help="seeds 0 .. N-1 (default 10)")
    rep.add_argument("--first-seed", type=_non_negative, default=0, help="first seed (default 0)")
    rep.add_argument(
        "--out",
        type=Path,
        default=None,
        help="results folder (default results/<suite>)",
    )
    rep.add_argument(
        "--workers", type=_positive, default=None, help="worker processes (default: one per core)"
    )
    rep.add_argument(
        "--seeds-per-task",
        type=_positive,
        default=10,
        help="seeds trained in one task by train_many; their files are written when the "
        "task ends (default 10)",
    )
    rep.add_argument(
        "--slots",
        type=_positive,
        default=None,
        help="at most N of a task's seeds train at once; when one finishes, the task's next "
        "seed takes its slot, so a group does not run its last seeds nearly alone (default: "
        "all of the task's seeds at once). A seed's numbers do not depend on it.",
    )
    rep.add_argument("--quick", action="store_true", help="tiny budgets (a smoke run)")
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.add_argument(
        "--force",
        action="store_true",
        help="rerun runs whose files exist (each file is replaced atomically)",
    )
    rep.add_argument(
        "--allow-dirty",
        action="store_true",
        help="run even if the working tree has uncommitted changes (the files "
        "record git_clean=false)",
    )

    ver = commands.add_parser(
        "verify",
        help="re-run stored runs from their files and check the scores match exactly",
        description="Re-run (config, seed) pairs of a results folder from the config stored in "
        "each file and compare the scores exactly; exit 1 on any mismatch. A full-length run "
        "takes minutes (results/paper/README.md says how long).",
    )
    ver.add_argument("results", type=Path, help="the results folder")
    ver.add_argument(
        "--configs",
        type=lambda t: [n for n in t.replace(",", " ").split() if n],
        default=None,
        help="configs to check (default: all in the folder)",
    )
    ver.add_argument(
        "--sample",
        type=_positive,
        default=None,
        help="check the first N seeds of each config (default: all)",
    )
    ver.add_argument(
        "--seeds",
        type=_seed_list,
        default=None,
        help="check these seeds of each config, e.g. 10,11 or 10-13 (default: all)",
    )
    ver.add_argument(
        "--workers",
        type=_positive,
        default=1,
        help="worker processes, one config per task (default 1)",
    )

    report = commands.add_parser(
        "report",
        help="summary table and figures of a results folder",
        description="Read a results folder, print the summary table (means with 95 % "
        "bootstrap CIs, IQM, differences against cl1) and write it with the figures into it.",
    )
    report.add_argument("results", type=Path, help="the results folder")
    report.add_argument(
        "--out",
        type=Path,
        default=None,
        help="where to write table.md and figures (default: the results folder)",
    )
    report.add_argument("--baseline", default="cl1", help="the config compared against")

    one = commands.add_parser(
        "train",
        help="train one config for one seed under the protocol",
        description="Train one (config, seed) under lesson 08's protocol and print its score.",
    )
    one.add_argument(
        "--config",
        required=True,
        type=lambda t: _config_names(t)[0],
        help=f"one of {', '.join(KNOWN_CONFIGS)}",
    )
    one.add_argument("--seed", type=_non_negative, default=0, help="the seed (default 0)")
    one.add_argument(
        "--out", type=Path, default=None, help="also write the result file into this results folder"
    )
    one.add_argument("--quick", action="store_true", help="tiny budgets (a smoke run)")

    ex = commands.add_parser(  # dqn_lessons/editions.py
        "exercises",
        help="write the learner's edition (solutions cleared) of the notebooks",
        description="Copy every notebook of the teacher's edition with each region from "
        "'### BEGIN SOLUTION' to '### END SOLUTION' replaced by nbgrader's stub "
        "(# YOUR CODE HERE / raise NotImplementedError()) and outputs cleared.",
    )
    ex.add_argument(
        "--out",
        type=Path,
        required=True,
        help="the learner's edition's folder (the course commits it as exercises)",
    )
    ex.add_argument(
        "--src",
        type=Path,
        default=Path("notebooks"),
        help="the teacher's edition's folder (default notebooks)",
    )
    site = commands.add_parser(  # dqn_lessons/site.py
        "site",
        help="build the course site: every lesson rendered to HTML from its executed copy",
        description="Render the site with Sphinx and MyST-NB from the executed copies (full "
        "budget unless --quick), executing nothing unless asked: a copy is fresh while the "
        "lesson's code cells (and, for the lessons that read them, the shipped results) are "
        "unchanged; a stale copy is rendered with a note naming its commit. --refresh executes "
        "the stale and missing lessons first, --force all of them. Open OUT/html/index.html.",
    )
    site.add_argument(
        "--out", type=Path, default=Path("_site"), help="the site's folder (default _site)"
    )
    site.add_argument(
        "--src", type=Path, default=Path("notebooks"), help="the lessons (default notebooks)"
    )
    site.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="executed lessons (default site/executed, or build/site-executions-quick with "
        "--quick)",
    )
    site.add_argument(
        "--quick", action="store_true", help="quick mode (tiny budgets; copies under build/)"
    )
    site.add_argument(
        "--refresh",
        action="store_true",
        help="execute the lessons whose executed copy is stale or missing, then render",
    )
    site.add_argument(
        "--force", action="store_true", help="execute every lesson again, even if unchanged"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    if args.command == "reproduce":
        return _reproduce(args, _command_line(argv))
    if args.command == "report":
        return _report(args)
    if args.command == "verify":
        return _verify(args)
    if args.command == "site":
        from .site import site_command

        return site_command(args, _command_line(argv))
    if args.command == "exercises":
        from .editions import exercises_command

        return exercises_command(args)
    return _train_one(args, _command_line(argv))


def _reproduce(args, command: str) -> int:
    from .experiments import default_executor, git_state, present_runs, run_grid

    if args.configs is None:
        args.configs = SUITES[args.suite]
    if args.out is None:
        args.out = Path("results") / args.suite
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    total = len(args.configs) * len(seeds)
    present = present_runs(args.configs, seeds, args.out)
    if present == total and not args.force:
        print(
            f"{present} of {total} runs present in {args.out}, nothing to do; `--force` "
            f"reruns, `python -m dqn_lessons verify {args.out}` checks"
        )
        return 0
    commit, clean = git_state(exclude=args.out)
    if clean is False and not args.allow_dirty:
        print(
            f"error: the working tree of commit {commit[:12]} has uncommitted changes (the "
            f"results folder aside): shipped results must come from a commit. Commit first, "
            f"or pass --allow-dirty (the files then record git_clean=false).",
            file=sys.stderr,
        )
        return 2
    todo = total if args.force else total - present
    print(
        f"{present} of {total} runs present in {args.out}; running {todo}"
        + (" (--force: rerunning all)" if args.force else "")
    )
    executor = default_executor(args.workers)
    try:
        run_grid(
            args.configs,
            seeds,
            args.out,
            executor=executor,
            progress=not args.no_progress,
            quick=args.quick,
            seeds_per_task=args.seeds_per_task,
            slots=args.slots,
            command=command,
            force=args.force,
            on_group=lambda line: print(line, flush=True),
        )
    finally:
        executor.shutdown(cancel_futures=True)
    print(f"wrote {todo} result files; {total} of {total} runs present in {args.out}")
    return 0


def _verify(args) -> int:
    import time

    from .experiments import default_executor, verify_runs

    start = time.perf_counter()
    executor = default_executor(args.workers) if args.workers > 1 else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            checked = verify_runs(
                args.results,
                configs=args.configs,
                sample=args.sample,
                executor=executor,
                seeds=args.seeds,
            )
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    for v in checked:
        commit = (v.meta.get("git_commit") or "unknown")[:12]
        clean = {True: "clean", False: "DIRTY tree", None: "tree state not recorded"}[
            v.meta.get("git_clean")
        ]
        print(f"{v.name:>14s} seed {v.seed:<3d} {v.detail}  [made at {commit}, {clean}]")
    mismatches = sum(not v.match for v in checked)
    print(
        f"{len(checked) - mismatches} of {len(checked)} runs match exactly "
        f"({time.perf_counter() - start:.0f} s)"
    )
    return 1 if mismatches else 0


def _report(args) -> int:
    from .experiments import load_results
    from .report import write_report

    try:
        with warnings.catch_warnings():  # unreadable files are printed below, by name
            warnings.simplefilter("ignore")
            results = load_results(args.results)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for path, reason in results.errors.items():
        print(f"skipped {path}: {reason}", file=sys.stderr)
    if not results:
        print(f"error: no readable result files in {args.results}", file=sys.stderr)
        return 2
    out = args.out or args.results
    try:
        table = write_report(results, out, baseline=args.baseline)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table)
    print(f"\nwrote {out / 'table.md'} and the figures beside it")
    return 0


def _train_one(args, command: str) -> int:
    from .batched import train_many
    from .experiments import protocol_config, quick_config, save_result

    prepare = quick_config if args.quick else protocol_config
    # the grid's engine, so that this run equals the grid's run of the same config and seed
    result = train_many(prepare(KNOWN_CONFIGS[args.config]), [args.seed], progress=True)[0]
    scored, window = result.scored, result.config.score_last_episodes
    if len(scored) == 0:
        print(f"{args.config} seed {args.seed}: no scored episode within {result.steps} steps")
    else:
        counted = min(window, len(scored)) if window else len(scored)
        which = f"the last {counted} of {len(scored)}" if window else f"{len(scored)}"
        print(
            f"{args.config} seed {args.seed}: score {result.score:.1f} over {which} "
            f"scored episodes ({result.steps} steps, {result.seconds:.0f} s)"
        )
    if args.out is not None:
        print(f"wrote {save_result(result, args.out, command)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
