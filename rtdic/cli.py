"""The ``rtdic`` command: run, check, view; sweep, montecarlo and report studies."""

from __future__ import annotations

import argparse
import difflib
import importlib.metadata
import json
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rtdic.errors import RtdicError, RunInterrupted
from rtdic.robot_cli import add_parsers as add_robot_parsers

if TYPE_CHECKING:
    from rtdic.experiments.output.results import Results


def _cmd_check(args: argparse.Namespace) -> int:
    from rtdic.experiments.experiment import load_experiment
    from rtdic.experiments.output.terminal import check_lines

    exp = load_experiment(args.config, args.set or ())
    tde = exp.tde_check()
    print("\n".join(check_lines(exp, tde)))
    stuck = [name for name, t in tde.items() if not t["converges"]]
    if stuck:
        print(f"config has TDE controllers that cannot converge (max rho >= 1): "
              f"{', '.join(stuck)}")
        return 1
    print("config OK")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from rtdic.experiments.experiment import load_experiment, warmup
    from rtdic.experiments.output import phase
    from rtdic.experiments.output.progress import RunProgress
    from rtdic.experiments.output.rescue import save_after_signal
    from rtdic.experiments.output.runfolder import clean_stale, output_path, prepare_output
    from rtdic.experiments.output.terminal import check_lines, result_lines
    from rtdic.jit.compile import mark_warm

    exp = load_experiment(args.config, args.set or ())
    names = args.controller or list(exp.controllers)
    unknown = [n for n in names if n not in exp.controllers]
    if unknown:
        raise RtdicError(f"unknown controller(s) {unknown}; the file has {list(exp.controllers)}")
    out = output_path(args.out, Path("runs") / exp.name)
    # before the simulation: a bad --out fails now, not after it
    prepare_output(out, names, replace=args.force)
    for note in clean_stale(out):
        print(f"rtdic: note: {note}", file=sys.stderr)
    # first run after an install or an edit: the controllers' kernels compile in a second
    # process while this one compiles the closed loop
    warming = warmup.start(args.config, args.set or (), names)
    tde = exp.tde_check()
    print("\n".join(check_lines(exp, tde)))
    progress = None if args.quiet else RunProgress(names)
    try:
        results = exp.run(names, progress=progress)
    except RunInterrupted as stop:
        # keep what was computed: the finished controllers and the interrupted one's samples
        partial: Results = stop.partial  # type: ignore[assignment]
        print("\ninterrupted: saving what was computed (Ctrl-C again to abandon) ...",
              file=sys.stderr, flush=True)
        partial.save(out, figures=not args.no_plots, tde_check=tde)
        done = {n: len(log.arrays["t"]) for n, log in partial.logs.items()}
        print(f"run folder (incomplete run): {out}; samples kept per controller: {done}; "
              f"not run: {partial.not_run or 'none'}", file=sys.stderr)
        raise
    try:
        phase.enter("simulated")
        if warming is not None:
            warming.join(timeout=60)
        mark_warm()
        results.save(out, figures=not args.no_plots, tde_check=tde, replace=args.force)
    except KeyboardInterrupt:  # every simulation finished: keep them (no figures), say where
        save_after_signal(results, out, tde)
        raise
    summary = json.loads((out / "summary.json").read_text())
    print(f"run folder: {out}")
    print("\n".join(result_lines(summary)))
    if args.html:
        from rtdic.viz import write_html_replay

        html = out / "replay.html"
        write_html_replay(out, html)
        print(f"  replay: {html}")
    diverged = [n for n, c in summary["controllers"].items() if c["diverged"]]
    if diverged and not args.allow_divergence:
        print(f"rtdic: {len(diverged)} controller(s) diverged: {', '.join(diverged)} (exit 1; "
              "--allow-divergence exits 0)", file=sys.stderr)
        return 1
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from rtdic.viz import serve_replay, write_html_replay

    if args.html:
        write_html_replay(args.run_dir, args.html, controller=args.controller)
        print(f"wrote {args.html}")
        return 0
    serve_replay(args.run_dir, controller=args.controller, zmq_url=args.zmq_url,
                 loops=args.loops, hold=not args.no_hold)
    return 0


def _run_study(args: argparse.Namespace, study, default_out: Path) -> int:  # noqa: ANN001
    from rtdic.experiments.output.progress import study_progress
    from rtdic.experiments.output.runfolder import output_path
    from rtdic.experiments.studies.executors import make_executor
    from rtdic.experiments.studies.report import format_report, interrupted_study, report_study
    from rtdic.experiments.studies.study import run_study

    out = output_path(args.out, default_out)
    executor = make_executor(args.scheduler, args.jobs, args.address)
    address = getattr(executor, "address", None)
    where = executor.name + (f" at {address}" if address else "")
    if not args.quiet:
        print(f"{study.kind} of {len(study.points)} points -> {out} ({where}, "
              f"{executor.workers} worker(s))", file=sys.stderr)
    update, close = study_progress(args.quiet, study.kind)
    try:
        outcome = run_study(study, out, executor, keep_runs=args.keep_runs, progress=update)
    except KeyboardInterrupt:  # as run does: what finished is kept (and said), then 130/143
        close()
        print(f"\n{interrupted_study(out)}", file=sys.stderr)
        raise
    finally:
        close()
    for line in outcome.changed:
        print(f"rtdic: note: {line}", file=sys.stderr)
    rep = report_study(out, figures=not args.no_plots)
    print(format_report(rep))
    print(f"{outcome.computed} point(s) computed, {outcome.skipped} found done, "
          f"{outcome.failed} errored, {outcome.diverged} with a diverged controller, in "
          f"{outcome.wall_s:.1f} s")
    for f in rep.files:
        print(f"  {f}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from rtdic.experiments.studies.sweep import grid_study, parse_vary

    study = grid_study(args.config, [parse_vary(v) for v in args.vary], args.set or ())
    return _run_study(args, study, Path("runs") / (Path(args.config).stem + "_sweep"))


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    from rtdic.experiments.studies.montecarlo import montecarlo_study

    study = montecarlo_study(args.config, args.samples, args.seed, args.set or ())
    return _run_study(args, study, Path("runs") / (Path(args.config).stem + "_montecarlo"))


def _cmd_report(args: argparse.Namespace) -> int:
    from rtdic.experiments.studies.report import format_report, report_study

    for folder in args.study_dir:
        rep = report_study(folder, figures=not args.no_plots)
        print(f"{folder}:")
        print(format_report(rep))
        for f in rep.files:
            print(f"  {f}")
    return 0


def _study_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
    p.add_argument("--out", help="the study folder (rerun the command to resume it)")
    p.add_argument("--jobs", type=int,
                   help="worker processes (default: CPU count; 1: in this process)")
    p.add_argument("--scheduler", choices=("local", "dask"), default="local",
                   help="local process pool (default) or a dask.distributed cluster")
    p.add_argument("--address", help="dask scheduler tcp://HOST:PORT (default: a "
                                     "LocalCluster of --jobs workers)")
    p.add_argument("--keep-runs", action="store_true",
                   help="also keep each point's run folder (OUT/runs/KEY, no figures)")
    p.add_argument("--no-plots", action="store_true", help="skip the study's figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _limits_option(p)


def _limits_option(p: argparse.ArgumentParser) -> None:
    """``--allow-outside-limits``: ``--set initial.allow_outside_limits=true``."""
    p.add_argument("--allow-outside-limits", action="append_const", dest="set",
                   const="initial.allow_outside_limits=true",
                   help="run from an initial.q outside the URDF's joint limits (a note)")


def _cmd_robots(args: argparse.Namespace) -> int:
    from example_robot_data.robots_loader import ROBOTS

    from rtdic.model.zoo import list_robots, zoo_table

    unknown = [n for n in args.names if n not in ROBOTS]
    if unknown:
        raise RtdicError(f"unknown example robot(s) {unknown}; rtdic robots lists them all")
    print("\n".join(zoo_table(list_robots(args.names or None))))
    return 0


def _cmd_keys(args: argparse.Namespace) -> int:
    from rtdic.experiments.config.reference import render_reference, render_section
    from rtdic.experiments.config.schema import SECTIONS

    if args.section is None:
        print(render_reference(), end="")
        return 0
    name = "" if args.section in ("top", "top level") else args.section
    if name not in SECTIONS:
        names = [n or "top" for n in SECTIONS]
        near = difflib.get_close_matches(args.section, names, n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise RtdicError(f"no section {args.section!r} (sections: {', '.join(names)}){hint}")
    print(render_section(name), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rtdic``."""
    p = argparse.ArgumentParser(
        prog="rtdic", description="Robust TDE impedance control experiments (YAML in, runs out)."
    )
    try:
        version = importlib.metadata.version("rtdic")
    except importlib.metadata.PackageNotFoundError:  # a source tree that is not installed
        version = "(not installed)"
    p.add_argument("--version", action="version", version=f"rtdic {version}")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run every controller of an experiment file")
    run.add_argument("config", help="YAML experiment file")
    run.add_argument("--out", help="run folder (default runs/<name>)")
    run.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                     help="override a config value, e.g. controllers.proposed.period=0.001")
    run.add_argument("--controller", action="append", help="run only this controller")
    run.add_argument("--html", action="store_true",
                     help="also write replay.html (meshcat, every controller)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--allow-divergence", action="store_true",
                     help="exit 0 even if a controller diverged (default: exit 1)")
    _limits_option(run)
    run.add_argument("--force", action="store_true",
                     help="replace an --out run folder even if it holds other controllers")
    run.add_argument("--strict", action="store_true",
                     help="(the default now) exit 1 if a controller diverged")
    run.set_defaults(func=_cmd_run)
    chk = sub.add_parser("check", help="validate an experiment without running it")
    chk.add_argument("config")
    chk.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
    _limits_option(chk)
    chk.set_defaults(func=_cmd_check)
    view = sub.add_parser("view", help="replay a run folder in meshcat")
    view.add_argument("run_dir")
    view.add_argument("--controller", action="append",
                      help="replay only this controller (repeatable; default: every one)")
    view.add_argument("--zmq-url", help="connect to a running meshcat server")
    view.add_argument("--html", metavar="FILE", help="write a self-contained HTML replay instead")
    view.add_argument("--loops", type=int, default=None,
                      help="times to play the motion (default: until Ctrl-C)")
    view.add_argument("--no-hold", action="store_true",
                      help="exit after the last loop instead of holding the viewer up until "
                           "Ctrl-C")
    view.set_defaults(func=_cmd_view)
    swp = sub.add_parser("sweep", help="run a grid of overrides and tabulate the metrics")
    swp.add_argument("config")
    swp.add_argument("--vary", action="append", required=True, metavar="KEYS=V1,V2,...",
                     help="keys (comma-separated, '*' for every controller) and their values")
    _study_options(swp)
    swp.set_defaults(func=_cmd_sweep)
    mc = sub.add_parser("montecarlo", help="run samples of the file's uncertainty section")
    mc.add_argument("config")
    mc.add_argument("--samples", type=int, required=True, help="number of samples N")
    mc.add_argument("--seed", type=int, default=0, help="study seed S (default 0)")
    _study_options(mc)
    mc.set_defaults(func=_cmd_montecarlo)
    rep = sub.add_parser("report", help="rewrite a study folder's table and figures")
    rep.add_argument("study_dir", nargs="+")
    rep.add_argument("--no-plots", action="store_true", help="tables only")
    rep.set_defaults(func=_cmd_report)
    keys = sub.add_parser("keys", help="print the key reference of experiment files")
    keys.add_argument("section", nargs="?",
                      help="one section, e.g. plant or controllers[].sta (default: all)")
    keys.set_defaults(func=_cmd_keys)
    robots = sub.add_parser("robots", help="list the example robots and what rtdic makes of "
                                          "them (DOF, joints, default frame, task, zoo status)")
    robots.add_argument("names", nargs="*", help="only these (default: every loader)")
    robots.set_defaults(func=_cmd_robots)
    add_robot_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rtdic`` console script.

    Exit status: 0 done; 1 a controller diverged (``run --strict``); 2 a typed error (bad
    config, URDF, output folder); 130 interrupted by Ctrl-C, 143 by SIGTERM (which ``rtdic``
    treats as Ctrl-C: a run keeps what it computed, a save leaves the previous folder).
    """
    parser = build_parser()
    words = list(sys.argv[1:] if argv is None else argv)
    commands = ("run", "check", "view", "sweep", "montecarlo", "report", "keys", "robots", "robot",
                "drive")
    if words and not words[0].startswith("-") and words[0] not in commands:
        near = difflib.get_close_matches(words[0], commands, n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        parser.print_usage(sys.stderr)
        print(f"rtdic: error: unknown command {words[0]!r} (commands: {', '.join(commands)})"
              f"{hint}", file=sys.stderr)
        return 2
    args = parser.parse_args(words)
    terminated = []

    def on_sigterm(signum: int, frame: object) -> None:
        terminated.append(signum)
        raise KeyboardInterrupt

    previous = _install(signal.SIGTERM, on_sigterm)
    try:
        return int(args.func(args))
    except RtdicError as e:
        print(f"rtdic: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 143 if terminated else 130
    except BrokenPipeError:
        from rtdic.experiments.output.pipes import stdout_closed

        if not stdout_closed():
            raise
        return 128 + signal.SIGPIPE  # 141: what a shell shows for `rtdic check ... | head -1`
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)  # type: ignore[arg-type]


def _install(signum: int, handler: Callable[[int, object], None]) -> object | None:
    """Install a signal handler from the main thread; the previous one, or None elsewhere."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signum, handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
