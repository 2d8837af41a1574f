"""``earlybird`` experiment list, run and report: the paper's evaluation."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from earlybird.errors import InputError
from earlybird.io.files import check_output_folder


def add_commands(sub: Any) -> None:
    """Register this module's commands on the ``earlybird`` parser."""
    experiment = sub.add_parser("experiment", help="the paper's experiments: list, run, report")
    exp_sub = experiment.add_subparsers(dest="experiment_command", required=True)
    exp_sub.add_parser("list", help="the shipped experiment definitions")
    exp_run = exp_sub.add_parser("run", help="run (or resume) an experiment")
    exp_report = exp_sub.add_parser("report", help="figures and CSV of an experiment")
    for p_ in (exp_run, exp_report):
        p_.add_argument("name", help="a shipped experiment (see list) or a definition file")
        p_.add_argument("--store", default="results/experiments.sqlite",
                        help="SQLite results store (default results/experiments.sqlite)")
        p_.add_argument("--small", action="store_true",
                        help="the quick version: <= 30 targets, 2 seeds, 5 s limits")
    exp_run.add_argument("--seeds", type=int, default=None, metavar="K",
                         help="seeds 1..K of every scenario (default: the definition's)")
    exp_run.add_argument("--workers", type=int, default=None, metavar="W",
                         help="local processes (default and at most: the cores, and no more "
                              "than the runs left)")
    exp_run.add_argument("--dask", metavar="ADDRESS", help="tcp://host:8786: run on Dask")
    exp_run.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                         help="--dask: seconds to wait for the scheduler (default 10)")
    exp_run.add_argument("--retry-failed", action="store_true",
                         help="run again the runs stored as failed (default: keep them)")
    exp_run.add_argument("--baseline", action="store_true",
                         help="also run the VRP baseline pyvrp_rounds.py (1 s per round)")
    exp_run.add_argument("--peer", metavar="PATH",
                         help="--baseline: the pyvrp_rounds.py script (default: "
                              "$EARLYBIRD_PEER)")
    exp_report.add_argument("-o", "--output", required=True, metavar="DIR")


def _cmd_experiment(args: argparse.Namespace) -> int:
    from earlybird.experiments import ResultStore, list_experiments, load_experiment

    if args.experiment_command == "list":
        for exp in list_experiments():
            n_tasks = len(exp.tasks())
            algorithms = ", ".join(a["name"] for a in exp.algorithms)
            print(f"{exp.name:<8} {n_tasks:>6} runs  {exp.title}\n{'':<16}algorithms: "
                  f"{algorithms}; seeds {exp.seeds}")
        return 0
    if args.experiment_command == "run":
        if args.workers is not None and args.workers < 1:
            raise InputError(f"--workers: must be >= 1, got {args.workers}")
        if args.seeds is not None and args.seeds < 1:
            raise InputError(f"--seeds: must be >= 1, got {args.seeds}")
        if not 0 < args.connect_timeout <= 600:
            raise InputError(f"--connect-timeout: must be in (0, 600] s, got "
                             f"{args.connect_timeout}")
        if args.dask:
            from earlybird.experiments.runner import dask_address

            args.dask = dask_address(args.dask)
        if args.baseline:
            import os

            peer = args.peer or os.environ.get("EARLYBIRD_PEER")
            if not peer or not os.path.isfile(peer):
                raise InputError(f"--peer: the baseline script pyvrp_rounds.py is needed for "
                                 f"--baseline, got {peer!r} (--peer PATH or EARLYBIRD_PEER)")
            os.environ["EARLYBIRD_PEER"] = os.path.abspath(peer)  # read by the workers
    exp = load_experiment(args.name)
    if args.small:
        exp = exp.small()
    store = ResultStore(args.store, create=args.experiment_command == "run")
    if args.experiment_command == "report":
        try:
            check_output_folder(args.output)
        except InputError:
            store.close()
            raise
    try:
        if args.experiment_command == "run":
            from earlybird.experiments.runner import pending_tasks, run_experiment

            todo = len(pending_tasks(exp, store, args.seeds, args.retry_failed, args.baseline))
            total = len(exp.tasks(args.seeds, args.baseline))
            print(f"{exp.name}: {total} runs, {total - todo} already in {args.store}, "
                  f"{todo} to run")
            try:
                done, failed = run_experiment(exp, store, seeds=args.seeds, workers=args.workers,
                                              dask=args.dask, retry_failed=args.retry_failed,
                                              with_baseline=args.baseline,
                                              connect_timeout=args.connect_timeout)
            except KeyboardInterrupt:
                print("earlybird: interrupted; finished runs are stored, run again to resume",
                      file=sys.stderr)
                return 130
            print(f"{exp.name}: {done} runs done now, {failed} failed"
                  + (" (see the store's error column; --retry-failed)" if failed else ""))
            return 1 if failed else 0
        from earlybird.experiments.report import report_experiment

        try:
            files = report_experiment(exp, store, args.output)
        except ValueError as exc:
            hint = ""
            if not args.small and store.rows(exp.small().name):
                hint = f" (the store has {exp.small().name}: add --small)"
            raise InputError(f"{exc}{hint}") from None
        for path in files:
            print(f"wrote {path}")
        return 0
    finally:
        store.close()


COMMANDS = {"experiment": _cmd_experiment}
