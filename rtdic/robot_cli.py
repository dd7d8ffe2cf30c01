"""The ``rtdic robot`` and ``rtdic drive`` commands (driving a robot; :mod:`rtdic.robot_io`)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from rtdic.errors import RtdicError

#: Exit status of ``rtdic drive`` when the safety layer stopped the run.
EXIT_SAFETY_STOP = 3


def _say(text: str) -> None:
    print(f"rtdic robot: {text}", file=sys.stderr, flush=True)


def _period(exp, wanted: float | None, name: str | None = None) -> float:  # noqa: ANN001
    if wanted is not None:
        return float(wanted)
    periods = {c.period for n, c in exp.controllers.items() if name is None or n == name}
    if len(periods) != 1:
        raise RtdicError(f"the controllers' periods differ ({sorted(periods)} s): give the "
                         "robot's cycle with --period")
    return periods.pop()


def _faults(specs: list[str] | None) -> list[tuple[str, float]]:
    from rtdic.robot_io.sim_robot import FAULTS

    out = []
    for spec in specs or ():
        kind, _, at = spec.partition("@")
        try:
            t = float(at)
        except ValueError:
            t = -1.0
        if kind not in FAULTS or not t >= 0:
            raise RtdicError(f"--fault must be KIND@T with KIND in {FAULTS} and T >= 0 [s], "
                             f"got {spec!r}")
        out.append((kind, t))
    return out


def cmd_robot(args: argparse.Namespace) -> int:
    """``rtdic robot CONFIG``: serve the config's plant for one session."""
    from rtdic.experiments.experiment import load_experiment
    from rtdic.experiments.output.results import Results
    from rtdic.experiments.output.runfolder import prepare_output
    from rtdic.robot_io.serve import RobotOptions, new_token, open_socket, serve, warm_up

    exp = load_experiment(args.config, args.set or ())
    out = Path(args.out) if args.out else None
    if out is not None:
        prepare_output(out)
    options = RobotOptions(clock=args.clock, period=_period(exp, args.period),
                           window=args.window, wait=args.wait, faults=_faults(args.fault))
    sock = open_socket(args.host, args.port, args.allow_remote, _say)
    setup = None
    if args.clock == "realtime" and not args.no_realtime:  # a robot's control box is RT too
        from rtdic.robot_io.timing import enter_realtime

        setup = enter_realtime(args.priority, args.cpu, lock_memory=True)
        for what, why in setup.refused.items():
            _say(f"the OS refused {what}: {why}")
    host, port = sock.getsockname()[:2]
    token = new_token(args.token_file)
    _say(f"serving {exp.name} ({exp.plant.robot.name}, engine "
         f"{exp.plant.engine_info.get('engine', 'pinocchio')}) on udp://{host}:{port}, clock "
         f"{options.clock}, period {options.period * 1e3:g} ms, joints "
         f"{','.join(exp.plant.robot.joint_names)}")
    _say(f"token {token}" + (f" (also in {args.token_file})" if args.token_file else ""))
    warm_up(exp.plant, exp.trajectory, exp.impedance, options.period, exp.q0, exp.v0)
    _say("ready")
    try:
        served = serve(exp.plant, exp.trajectory, exp.impedance, exp.duration, exp.q0, exp.v0,
                       sock, token, options, _say)
    finally:
        sock.close()
    _say(f"session ended: {served.log.reason or 'finished'}; "
         + json.dumps({**served.counts, "overruns": served.overruns}))
    if out is not None:
        Results(exp, {"robot": served.log}).save(out, figures=not args.no_plots)
        _say(f"the plant's log: {out}")
    return 0


def cmd_drive(args: argparse.Namespace) -> int:
    """``rtdic drive CONFIG --robot HOST:PORT``: one controller against the robot."""
    from rtdic.controllers.safety import SafeController
    from rtdic.experiments.experiment import load_experiment
    from rtdic.experiments.output.results import Results
    from rtdic.experiments.output.runfolder import prepare_output
    from rtdic.robot_io import DriveOptions, drive
    from rtdic.robot_io.record import drive_log

    exp = load_experiment(args.config, args.set or ())
    names = list(exp.controllers)
    name = args.controller or (names[0] if len(names) == 1 else None)
    if name is None or name not in exp.controllers:
        raise RtdicError(f"choose the controller with --controller (the file has {names})"
                         if name is None else f"unknown controller {name!r}; the file has "
                         f"{names}")
    ctrl = exp.controllers[name]
    if not isinstance(ctrl, SafeController):  # drive always runs the layer
        assert exp.safety is not None
        ctrl = SafeController(ctrl, dataclasses.replace(exp.safety, enabled=True))
    out = Path(args.out) if args.out else Path("runs") / f"{exp.name}-drive"
    prepare_output(out)
    if args.driver == "franka":
        from rtdic.robot_io.franka import FrankaDriver

        driver = FrankaDriver(args.robot, ctrl.robot, wrench_from_robot=args.franka_wrench)
    else:
        driver = _udp_driver(args)
    options = DriveOptions(connect_timeout=args.connect_timeout,
                           priority=None if args.no_realtime else args.priority, cpu=args.cpu)

    def say(text: str) -> None:
        print(f"rtdic drive: {text}", file=sys.stderr, flush=True)

    rec = drive(driver, ctrl, exp.trajectory, exp.duration, options, say, warm_q=exp.q0)
    for what, why in rec.setup.refused.items():
        say(f"the OS refused {what}: {why}")
    log = drive_log(rec, ctrl, exp.plant, exp.trajectory, exp.impedance)
    Results(exp, {name: log}).save(out, figures=not args.no_plots)
    tm = rec.timing
    print(f"run folder: {out}")
    if tm.get("cycles"):
        print(f"  {tm['cycles']} cycles ({tm['clock']}): busy p50 {tm['p50_us']:.1f} µs, p99 "
              f"{tm['p99_us']:.1f} µs, p99.9 {tm['p99_9_us']:.1f} µs, max {tm['max_us']:.1f} "
              f"µs; misses {tm['misses']} (longest run {tm['longest_miss_run']}), stale "
              f"{tm['stale_cycles']}")
        if tm.get("steal_ms"):
            print(f"  the hypervisor took {tm['steal_ms']:.0f} ms of CPU time from this machine "
                  "during the run (steal, /proc/stat): misses then are the host's")
    trip = ctrl.trip_record
    if trip is not None:
        print(f"  SAFETY STOP ({ctrl.limits.stop}) at t = {trip.t:.4f} s: {trip.reason}; "
              f"values {json.dumps(trip.values)}")
    if rec.reason:
        print(f"  ended: {rec.reason}")
    if rec.interrupted:
        raise KeyboardInterrupt
    return EXIT_SAFETY_STOP if trip is not None else 0


def _udp_driver(args: argparse.Namespace):  # noqa: ANN202
    """The UDP driver of ``--robot HOST:PORT`` with the token of ``--token``/``--token-file``."""
    from rtdic.robot_io import UdpDriver
    from rtdic.robot_io.wire import parse_address

    token = args.token
    if token is None and args.token_file:
        try:
            token = Path(args.token_file).read_text().strip()
        except OSError as e:
            raise RtdicError(f"cannot read --token-file {args.token_file}: {e.strerror}") from e
    if not token:
        raise RtdicError("give the robot's token with --token or --token-file (rtdic robot "
                         "prints it)")
    host, port = parse_address(args.robot)
    return UdpDriver(host, port, token, allow_remote=args.allow_remote)


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``robot`` and ``drive`` to ``rtdic``'s sub-commands."""
    rob = sub.add_parser("robot", help="serve the config's plant as a robot over UDP "
                                       "(docs/wire.md)")
    rob.add_argument("config")
    rob.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
    rob.add_argument("--clock", choices=("lockstep", "realtime"), default="lockstep",
                     help="lockstep: one cycle per command; realtime: the robot's own clock")
    rob.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    rob.add_argument("--port", type=int, default=0, help="UDP port (default: any free one)")
    rob.add_argument("--allow-remote", action="store_true",
                     help="allow binding a non-loopback address (warned)")
    rob.add_argument("--token-file", help="also write the per-run token here (mode 0600)")
    rob.add_argument("--period", type=float, help="the robot's cycle [s] (default: the "
                                                  "controllers' period)")
    rob.add_argument("--window", type=float, default=0.8,
                     help="realtime: the fraction of a cycle a command may take (default 0.8)")
    rob.add_argument("--wait", type=float, default=120.0,
                     help="seconds to wait for a client (default 120)")
    rob.add_argument("--out", help="also save the plant's own log as a run folder")
    rob.add_argument("--no-plots", action="store_true")
    rob.add_argument("--priority", type=int, default=90,
                     help="realtime: SCHED_FIFO priority (default 90, above drive's 80)")
    rob.add_argument("--no-realtime", action="store_true",
                     help="realtime clock on the default scheduler")
    rob.add_argument("--cpu", type=int, help="pin the robot to this CPU")
    rob.add_argument("--fault", action="append", metavar="KIND@T",
                     help="inject a fault for tests: nan, stale, reorder, garbage, die")
    rob.set_defaults(func=cmd_robot)
    drv = sub.add_parser("drive", help="run one controller against a robot in real time")
    drv.add_argument("config")
    drv.add_argument("--robot", required=True, metavar="ADDRESS",
                     help="the robot: HOST:PORT of an rtdic wire-format robot, or the IP of a "
                          "Franka's control box with --driver franka")
    drv.add_argument("--driver", choices=("udp", "franka"), default="udp",
                     help="udp: rtdic's wire format (rtdic robot, docs/wire.md); franka: an "
                          "FR3/Panda through pylibfranka (rtdic[franka], docs/franka.md)")
    drv.add_argument("--franka-wrench", action="store_true",
                     help="franka: give the law libfranka's O_F_ext_hat_K (default: F_e = 0)")
    drv.add_argument("--token", help="the robot's per-run token")
    drv.add_argument("--token-file", help="read the token from this file")
    drv.add_argument("--controller", help="the controller (required if the file has several)")
    drv.add_argument("--set", action="append", metavar="KEY.PATH=VALUE")
    drv.add_argument("--out", help="run folder (default runs/<name>-drive)")
    drv.add_argument("--no-plots", action="store_true")
    drv.add_argument("--priority", type=int, default=80, help="SCHED_FIFO priority (default 80)")
    drv.add_argument("--no-realtime", action="store_true",
                     help="keep the default scheduler (no SCHED_FIFO)")
    drv.add_argument("--cpu", type=int, help="pin the loop to this CPU")
    drv.add_argument("--connect-timeout", type=float, default=10.0,
                     help="seconds for the handshake and the first state (default 10)")
    drv.add_argument("--allow-remote", action="store_true",
                     help="allow a robot address that is not the loopback")
    drv.set_defaults(func=cmd_drive)
