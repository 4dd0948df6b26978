"""The command line of the qzs package: ``qzs COMMAND [OPTIONS]`` (or ``python -m qzs``).

Parsing only: each command has its own subparser and ``--help``, and one call into the
module that answers it. Every command takes ``--fmu PATH``, ``--set NAME=VALUE``
(repeatable) and ``--out DIR``. A subpackage adds its commands through a module with
``register(subparsers)`` listed in ``COMMAND_MODULES``; a listed module that is not
there (yet) is skipped.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from . import sweep as qs

# Modules of subpackages that add commands: each has register(subparsers), which adds
# its subparsers (with add_common_options on each) and sets `func` on them.
COMMAND_MODULES = ("qzs.vibration.cli",)

EXAMPLES = """\
examples:
  qzs run scenarios.csv --out target/report            a scenario table in, results out
  qzs design --mass 50 --drop-height 0.3 0.6 --stroke-limit 0.3
  qzs montecarlo --samples 10000 --param b0=normal:3366.69:67 --param energy=uniform:1800:2200
  qzs optimize --mass 50 --drop-height 0.3 0.6 --stroke-limit 0.3
  qzs scale --mass 50 --drop-height 0.5 --run

Each command has its own --help, which opens with an example.
"""


class Formatter(argparse.RawDescriptionHelpFormatter):
    pass


def add_common_options(p: argparse.ArgumentParser, set_help: str | None = None) -> None:
    """--fmu, --set and --out: every command's."""
    p.add_argument("--fmu", default=None, metavar="PATH",
                   help="the FMU (default: $QZS_FMU if set, else target/fmu/QzsIsolator.fmu, "
                        "else scripts/paper's target/fmu/host-only/QzsIsolator.fmu)")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE",
                   help=set_help or "hold an FMU parameter at VALUE in every run, e.g. --set friction_model=1; "
                                    "repeatable (default: none, the FMU's start values)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="the folder the results go to (default: target/report/ of the checkout)")


def add_sweep_options(p: argparse.ArgumentParser) -> None:
    """How the runs are spread: Dask, the backend, the integrator tolerance, progress."""
    g = p.add_argument_group("running the sweep")
    g.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: none, a "
                        "LocalCluster is started and closed)")
    g.add_argument("--workers", type=int, default=2, metavar="N",
                   help="LocalCluster workers (default: 2); ignored with --scheduler")
    g.add_argument("--threads", action="store_true",
                   help="LocalCluster workers as threads of this process instead of processes "
                        "(default: off, worker processes); starts faster, suits small sweeps")
    g.add_argument("--batch-size", type=int, default=None, metavar="N",
                   help="scenarios per Dask task (default: native, about 4 tasks per worker thread, at most 20000; "
                        "fmpy, about 8 tasks per worker thread, at most 500)")
    g.add_argument("--backend", choices=qs.BACKENDS, default="native",
                   help="how each task runs its scenarios: native, one call of the batch runner over the FMU's C "
                        "API per task (qzs/batch.py, batch/); fmpy, an fmpy FMU2Slave per worker, row by "
                        "row (the baseline; the same results, bit for bit) (default: native)")
    g.add_argument("--batch-lib", default=None, metavar="PATH",
                   help="the batch runner's library for --backend native, shipped to the workers (default: "
                        "$QZS_BATCH_LIB if set, else target/release/libqzs_batch.so, built with cargo if missing)")
    g.add_argument("--tolerance", type=float, default=None, metavar="TOL",
                   help="relative tolerance of the FMU's integrator, unless a row has its own "
                        "(default: the FMU's DefaultExperiment, 1e-8)")
    g.add_argument("--progress", action="store_true",
                   help="a tqdm progress bar even when stderr is no terminal (default: only on a terminal)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar (default: only on a terminal)")


def _doc(module, example):
    """A command's description: its example first, then the module's text."""
    return f"example:\n  {example}\n\n{module.HELP}"


def _run(args):
    from .studies import run

    return run.cmd_run(args) or 0


def _design(args):
    from .studies import design

    return design.cmd_design(args)


def _montecarlo(args):
    from .studies import montecarlo

    return montecarlo.cmd_montecarlo(args)


def _optimize(args):
    from .studies import optimize

    return optimize.cmd_optimize(args)


def _scale(args):
    from . import scale

    scale.cmd_scale(args)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import scale
    from .studies import design, montecarlo, optimize, question, run

    ap = argparse.ArgumentParser(
        prog="qzs", formatter_class=Formatter,
        description="Studies of the QzsIsolator FMU (an impact isolator with quasi-zero stiffness and Coulomb "
                    "friction): sweeps, design, robustness, optimisation and payload scaling.",
        epilog=EXAMPLES)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="a scenario table in, the result table out (optionally a plot)",
                       formatter_class=Formatter, description=_doc(run, run.EXAMPLE))
    p.add_argument("scenarios", metavar="SCENARIOS",
                   help="scenario table, .csv or .parquet: columns are FMU parameters or a_base, plus scenario, "
                        "stop_time (s), tolerance, pulse_peak (m/s2, signed, + down), pulse_duration (s)")
    add_common_options(p, set_help="hold an FMU parameter at VALUE in every row (a column of the table with "
                                   "that name is replaced), e.g. --set friction_model=1; repeatable (default: none)")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet",
                   help="the result table's format: DIR/run.parquet or DIR/run.csv (default: parquet)")
    p.add_argument("--stop-time", type=float, default=None, metavar="S",
                   help="stop time of a row without its own stop_time, s (default: the FMU's DefaultExperiment, 2 s)")
    p.add_argument("--plot", nargs="?", const="summary", default=None, metavar="X:Y[,X:Y...]",
                   help="also write DIR/run.png: without a value (or 'summary') a summary (x_max, x_min, "
                        "a_body_peak, x_offset against the first varying scenario column); with X:Y pairs one "
                        "panel of column Y against column X each ('row' = row number). Rows out of the valid "
                        "range are red crosses (default: no plot)")
    add_sweep_options(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("design", help="the best friction design for a payload, impact cases and a stroke limit",
                       formatter_class=Formatter, description=_doc(design, design.EXAMPLE))
    question.add_question_options(p)
    add_common_options(p, set_help=question.SET_HELP)
    add_sweep_options(p)
    p.set_defaults(func=_design)

    p = sub.add_parser("montecarlo", help="robustness: distributions of parameters in, quantiles of peak "
                                          "acceleration, stroke and base force out",
                       formatter_class=Formatter, description=_doc(montecarlo, montecarlo.EXAMPLE))
    montecarlo.add_options(p)
    add_common_options(p)
    add_sweep_options(p)
    p.set_defaults(func=_montecarlo)

    p = sub.add_parser("optimize", help="the design question by differential evolution within the bounds, "
                                        "against the grid's optimum",
                       formatter_class=Formatter, description=_doc(optimize, optimize.EXAMPLE))
    question.add_question_options(p)
    optimize.add_options(p)
    add_common_options(p, set_help=question.SET_HELP)
    add_sweep_options(p)
    p.set_defaults(func=_optimize)

    p = sub.add_parser("scale", help="the paper's design scaled to another payload by dynamic similarity",
                       formatter_class=Formatter, description=_doc(scale, scale.EXAMPLE))
    scale.add_options(p)
    add_common_options(p, set_help="hold an FMU parameter at VALUE in the printed start values (and both "
                                   "designs of --run), over the scaled values; repeatable (default: none)")
    p.set_defaults(func=_scale)

    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is not None and name.startswith(e.name):  # the module itself is absent
                continue
            raise
        module.register(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    from .studies.question import UsageError

    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as e:  # the question cannot be asked of this FMU, or a bad range
        ap.exit(2, f"qzs {args.cmd}: error: {e}\n")


if __name__ == "__main__":
    sys.exit(main())
