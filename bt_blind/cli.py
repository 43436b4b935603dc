"""The ``bt-blind`` command line: run, validate, show, behaviours, schema (docs/cli.md).

Exit codes (a contract other tools script against): 0 the tree succeeded;
1 it failed or ran out of (rig) time; 2 invalid input (tree, scene, config,
arguments); 3 hardware or simulator fault; 130 interrupted (Ctrl-C), after
the rig was stopped safely and logs were flushed.

Adding a subcommand from another module: write ``register(subparsers)`` in
that module (add a parser with ``subparsers.add_parser(...)`` and
``set_defaults(func=handler)``, where ``handler(args) -> int`` returns the exit
code and raises :class:`~bt_blind.errors.BtBlindError` for user mistakes),
then add the module's name to :data:`SUBCOMMAND_MODULES` below.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import sys
import threading
from collections.abc import Mapping, Sequence
from typing import Any, TextIO

from bt_blind import __version__
from bt_blind.errors import (
    EXIT_INVALID,
    BtBlindError,
    ConfigError,
    HardwareError,
    TreeLoadErrors,
    UsageError,
)
from bt_blind.rigs import RigKind
from bt_blind.supervise import is_supervised, supervise, wants_supervisor
from hardware.errors import HardwareInputError

__all__ = ["main", "build_parser", "SUBCOMMAND_MODULES", "parse_sets", "run_observers"]

#: Modules with a ``register(subparsers)`` function, one line each (replay, experiment, check-rig...).
SUBCOMMAND_MODULES: list[str] = [
    "bt_blind.cli_experiment",
    "bt_blind.cli_replay",
    "bt_blind.cli_plot",
    "bt_blind.cli_rig",
    "bt_blind.cli_emulate",
    "bt_blind.cli_calibrate",
    "bt_blind.cli_trees",
]


# --------------------------------------------------------------------------- helpers


def parse_sets(items: Sequence[str] | None) -> dict[str, str]:
    """``--set K=V`` arguments as a dict (values stay text; the loader parses them by type)."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"--set expects KEY=VALUE, got {item!r}")
        out[key] = value
    return out


#: The slowest ``--speed-scale``: the motions' timeouts (10x the planned time) still hold.
MIN_SPEED_SCALE = 0.1


def calibrated_guards(
    config: str, declared: Mapping[str, Any], overrides: Mapping[str, str]
) -> dict[str, str]:
    """The rig config's calibrated F/T guards (``ft.guards``, from ``bt-blind calibrate
    ft --write``) for the params the tree declares and ``--set`` does not give."""
    from bt_blind.rigs import located
    from hardware.rig_config import load_rig_config

    try:
        guards = load_rig_config(config).ft.guards
    except HardwareInputError as e:
        raise located(e, ConfigError) from None
    return {k: str(v) for k, v in guards.items() if k in declared and k not in overrides}


def _print_errors(e: BtBlindError, err: TextIO) -> None:
    if isinstance(e, TreeLoadErrors):
        for item in e.errors:
            print(str(item), file=err)
        n = len(e.errors)
        print(f"bt-blind: {n} error{'s' if n != 1 else ''}", file=err)
    else:
        print(f"bt-blind: error: {e}", file=err)


def run_observers(args: argparse.Namespace, out: TextIO) -> list[Any]:
    """The observers of ``bt-blind run``: the viewer (``--viz``, ``--step``, ``--break``),
    the tick log (``--log``) and the video (``--record``)."""
    from bt_blind.ticklog import TickLogger
    from bt_blind.viz import make_observer

    observers: list[Any] = []
    mode = args.viz
    if mode is None:
        mode = "live" if out.isatty() else "none"
    if mode != "none" or getattr(args, "step", False) or getattr(args, "breakpoints", None):
        obs = make_observer(
            mode,
            None,
            step=bool(getattr(args, "step", False)),
            breakpoints=tuple(getattr(args, "breakpoints", None) or ()),
        )
        if obs is not None:
            observers.append(obs)
    if args.log:
        timing = next((o.timing for o in observers if getattr(o, "timing", None)), None)
        observers.append(TickLogger(args.log, timing=timing))
    if getattr(args, "record", None):
        from bt_blind.record import VideoRecorder, check_record_args

        rig = RigKind.SIM if args.rig == RigKind.REAL and args.dry_run else args.rig
        check_record_args(args.record, args.fps, rig)
        observers.append(VideoRecorder(args.record, args.fps))
    return observers


# --------------------------------------------------------------------------- run


def _cmd_run(args: argparse.Namespace) -> int:
    from bt_blind.loader import load_tree
    from bt_blind.rigs import make_rig, scene_of
    from bt_blind.runner import Runner

    out = sys.stdout
    simulated = args.rig == RigKind.SIM or (args.rig == RigKind.REAL and args.dry_run)
    if not simulated:
        for flag, given in (
            ("--scene", args.scene),
            ("--object", args.object),
            ("--gui", args.gui),
        ):
            if given:
                raise UsageError(
                    f"{flag} applies to --rig sim or a --dry-run (this run uses --rig {args.rig})"
                )
    if args.rig == RigKind.NULL and args.config:
        raise UsageError("--config applies to --rig sim or real (this run uses --rig null)")
    if not MIN_SPEED_SCALE <= args.speed_scale <= 1.0:
        raise UsageError(
            f"--speed-scale must be in [{MIN_SPEED_SCALE:g}, 1] (got {args.speed_scale:g}): "
            "the trees' motion timeouts allow motions up to ten times slower"
        )
    if args.speed_scale != 1.0 and (args.no_safety or args.rig == RigKind.NULL):
        raise UsageError("--speed-scale works through the safety layer (not with --no-safety)")
    if args.rig != RigKind.REAL and args.dry_run:
        raise UsageError("--dry-run applies to --rig real (the other rigs never move a robot)")
    if args.no_safety:
        if args.rig != RigKind.SIM:
            raise UsageError(
                f"--no-safety applies to --rig sim only (this run uses --rig {args.rig}): "
                "the robot always runs behind its safety envelope"
            )
        if args.config:
            raise UsageError("--no-safety and --config: a config gives the envelope's limits")
        print(
            "bt-blind: warning: --no-safety: no safety envelope checks this run's motions; "
            "the real robot would refuse some of them, and its results are not comparable "
            "to published ones",
            file=sys.stderr,
            flush=True,
        )
    overrides = parse_sets(args.set)
    tree = load_tree(args.tree, overrides)
    if args.rig == RigKind.REAL and args.config:
        calibrated = calibrated_guards(args.config, tree.param_decls, overrides)
        if calibrated:
            tree = load_tree(args.tree, {**overrides, **calibrated})
            print(
                "bt-blind: F/T guards from the config's calibration (its ft.guards): "
                + ", ".join(f"{k}={v}" for k, v in calibrated.items()),
                file=sys.stderr,
                flush=True,
            )
    scene = scene_of(args.scene, args.object) if simulated else None
    if getattr(args, "breakpoints", None):
        # A --break typo is a usage error before any rig starts.
        from bt_blind.viz.base import resolve_breakpoints
        from bt_blind.viz.model import TreeTracker

        resolve_breakpoints(TreeTracker(tree.root, tree, tree.nodes).spec, args.breakpoints)
    observers = run_observers(args, out)
    rig = make_rig(
        args.rig,
        scene=scene,
        gui=args.gui,
        config=args.config,
        seed=args.seed,
        dry_run=args.dry_run,
        safety=not args.no_safety,
    )
    if args.speed_scale != 1.0 and getattr(rig, "arm", None) is not None:
        rig.arm.speed_scale = args.speed_scale
    runner: Runner | None = None
    fault: HardwareError | None = None
    try:
        runner = Runner(tree, rig, rate_hz=args.rate, max_time=args.max_time, observers=observers)
        result = runner.run()
    except HardwareError as exc:  # the arm is stopped; its result still goes out with --json
        fault = exc
    finally:
        rig.close()
    if fault is not None:
        if args.json and runner is not None and runner.result is not None:
            print(json.dumps(runner.result.to_json()), file=out, flush=True)
        raise fault
    if args.json:
        print(json.dumps(result.to_json()), file=out, flush=True)
    else:
        rtf = f", {result.real_time_factor:.0f}x real time" if result.real_time_factor else ""
        objects = ""
        if result.objects_total is not None:
            objects = f", {result.objects_in_bin}/{result.objects_total} objects in the bin"
        reason = f": {result.reason}" if result.reason else ""
        print(
            f"{result.status}{reason} ({result.ticks} ticks, {result.rig_time_s:.2f} s rig time, "
            f"{result.wall_time_s:.2f} s wall{rtf}{objects})",
            file=out,
            flush=True,
        )
    return result.exit_code


# --------------------------------------------------------------------------- validate / show


def _cmd_validate(args: argparse.Namespace) -> int:
    from bt_blind.loader import load_tree

    overrides = parse_sets(args.set)
    failed = 0
    for source in args.trees:
        try:
            tree = load_tree(source, overrides)
        except TreeLoadErrors as e:
            failed += 1
            for item in e.errors:
                print(str(item), file=sys.stderr)
            continue
        extra = f", {len(tree.includes)} included files" if tree.includes else ""
        print(
            f"ok: {tree.path} ({tree.name}: {len(tree.nodes)} nodes, {len(tree.keys)} keys{extra})"
        )
    if failed:
        print(f"bt-blind: {failed} of {len(args.trees)} trees have errors", file=sys.stderr)
        return EXIT_INVALID
    return 0


def _short(v: Any) -> str:
    s = (
        repr(v)
        if isinstance(v, str)
        else json.dumps(v, default=repr)
        if isinstance(v, (list, dict))
        else str(v)
    )
    return s if len(s) <= 30 else s[:27] + "..."


def _label(info: Any) -> str:
    name = info.path.rsplit("/", 1)[-1]
    bits = []
    if info.kind == "behaviour":
        bits.append(info.type_name)
    else:
        bits.append(info.kind)
    args = [f"{k}={_short(v)}" for k, v in info.params.items() if v is not None]
    args += [f"{k}->{v}" for k, v in info.ports.items()]
    if info.subtree:
        bits.append(f"subtree {info.subtree}")
    label = f"{name}  [{', '.join(bits)}]"
    if args:
        label += "  " + " ".join(args)
    return label


def render_text(tree: Any, ascii_only: bool = False) -> str:
    """The tree as indented text: name, kind or behaviour, params and port keys per node."""
    tee, last, pipe, blank = (
        ("|-- ", "`-- ", "|   ", "    ") if ascii_only else ("├── ", "└── ", "│   ", "    ")
    )
    by_path = {n.path: n for n in tree.nodes}
    children: dict[str, list[str]] = {}
    for n in tree.nodes:
        if "/" in n.path:
            children.setdefault(n.path.rsplit("/", 1)[0], []).append(n.path)
    lines = [_label(tree.nodes[0])]

    def walk(path: str, prefix: str) -> None:
        kids = children.get(path, [])
        for i, k in enumerate(kids):
            end = i == len(kids) - 1
            lines.append(prefix + (last if end else tee) + _label(by_path[k]))
            walk(k, prefix + (blank if end else pipe))

    walk(tree.nodes[0].path, "")
    return "\n".join(lines)


def render_dot(tree: Any) -> str:
    """The tree as a Graphviz digraph (composites as boxes, decorators as ellipses)."""
    ids = {n.path: f"n{i}" for i, n in enumerate(tree.nodes)}
    out = [f'digraph "{tree.name}" {{', "  node [fontname=Helvetica];"]
    for n in tree.nodes:
        shape = (
            "box"
            if n.kind in ("sequence", "selector", "parallel")
            else ("ellipse" if n.kind != "behaviour" else "box, style=rounded")
        )
        label = (
            n.path.rsplit("/", 1)[-1] + "\\n" + (n.type_name if n.kind == "behaviour" else n.kind)
        )
        label = label.replace('"', '\\"')
        out.append(f'  {ids[n.path]} [label="{label}", shape={shape}];')
    for n in tree.nodes:
        if "/" in n.path:
            out.append(f"  {ids[n.path.rsplit('/', 1)[0]]} -> {ids[n.path]};")
    out.append("}")
    return "\n".join(out)


def _cmd_show(args: argparse.Namespace) -> int:
    from bt_blind.loader import load_tree

    tree = load_tree(args.tree, parse_sets(args.set))
    if args.format == "dot":
        print(render_dot(tree))
    elif args.format == "btcpp":
        from bt_blind.btcpp import to_btcpp_xml

        print(to_btcpp_xml(tree), end="")
    else:
        print(render_text(tree, ascii_only=args.format == "ascii"))
    return 0


# --------------------------------------------------------------------------- behaviours / schema


def _cmd_behaviours(args: argparse.Namespace) -> int:
    from bt_blind.registry import Registry

    reg = Registry.default()
    names = [n for n in reg.names() if n in reg]
    if args.names:
        for n in args.names:
            reg.get(n)  # RegistryError with a did-you-mean
        names = list(args.names)
    for p in reg.problems:
        print(f"warning: {p}", file=sys.stderr)
    if args.json:
        doc = {"behaviours": [reg.describe(n) for n in names], "problems": list(reg.problems)}
        print(json.dumps(doc, indent=2))
        return 0
    for n in names:
        d = reg.describe(n)
        print(f"{n} - {d['doc']}")
        for pname, p in d["params"].items():
            default = " (required)" if p["required"] else f" = {_short(p['default'])}"
            doc = f"  {p['doc']}" if p["doc"] else ""
            print(f"    param  {pname}: {p['type']}{default}{doc}")
        for section in ("inputs", "outputs"):
            for port, v in d[section].items():
                doc = f"  {v['doc']}" if v["doc"] else ""
                print(f"    {section[:-1]:<6} {port}: {v['type']} (key '{v['key']}'){doc}")
        if d["needs"]:
            print(f"    needs  {', '.join(d['needs'])}")
        if "steps" in d:
            print(f"    steps  {d['steps']}")
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from bt_blind.schema import tree_schema

    text = json.dumps(tree_schema(), indent=2)
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text + "\n")
        except OSError as e:
            raise UsageError(f"--output: cannot write {args.output}: {e.strerror or e}") from None
    else:
        print(text)
    return 0


# --------------------------------------------------------------------------- parser


def _positive_float(name: str) -> Any:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} expects a number, got {text!r}") from None
        if not v > 0 or v == float("inf"):
            raise argparse.ArgumentTypeError(f"{name} must be a positive number, got {text!r}")
        return v

    return parse


def _register_core(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="run a tree on a rig",
        description="Run a tree (a file or a bundled name like clear_table) until it succeeds, "
        "fails, or --max-time seconds of rig time pass.",
    )
    p.add_argument("tree", metavar="TREE", help="tree file or bundled tree name")
    p.add_argument(
        "--rig", choices=["sim", "null", "real"], default="sim", help="rig to run on (default sim)"
    )
    p.add_argument("--scene", metavar="FILE", help="scene file (sim, --dry-run)")
    p.add_argument(
        "--object",
        action="append",
        metavar="TYPE:X,Y[,YAW_DEG]",
        help="place an object (sim, --dry-run; repeatable; replaces the scene's objects)",
    )
    p.add_argument(
        "--set", action="append", metavar="K=V", help="override a tree param (repeatable)"
    )
    p.add_argument("--seed", type=int, metavar="N", help="random seed of the scene (sim)")
    p.add_argument(
        "--max-time",
        type=_positive_float("--max-time"),
        default=600.0,
        metavar="S",
        help="stop after S seconds of rig time (default 600)",
    )
    p.add_argument(
        "--rate",
        type=_positive_float("--rate"),
        default=50.0,
        metavar="HZ",
        help="ticks per second of rig time (default 50)",
    )
    p.add_argument(
        "--viz",
        choices=["live", "plain", "none"],
        default=None,
        help="viewer: live (default on a terminal), plain (text lines), none",
    )
    p.add_argument("--log", metavar="FILE.jsonl", help="write a tick log for replay")
    p.add_argument(
        "--record",
        metavar="FILE.mp4|FILE.gif",
        help="record a headless video of the simulated run (rig time and running node as caption)",
    )
    p.add_argument(
        "--fps",
        type=float,
        default=10.0,
        metavar="N",
        help="--record: frames per second of rig time (default 10; the video plays in rig time)",
    )
    p.add_argument("--step", action="store_true", help="pause after every tick (Enter: tick, c, q)")
    p.add_argument(
        "--break",
        dest="breakpoints",
        action="append",
        metavar="NODE",
        help="pause when NODE (a name or path) starts RUNNING (repeatable)",
    )
    p.add_argument(
        "--json", action="store_true", help="print the result as one JSON line (the last line)"
    )
    p.add_argument("--gui", action="store_true", help="open the PyBullet window (sim)")
    p.add_argument(
        "--config",
        metavar="RIG.yaml",
        help="rig configuration (real); with --rig sim, the safety envelope's limits "
        "(default: the shipped configs/ur10e_airskin.yaml's)",
    )
    p.add_argument(
        "--dry-run", action="store_true", help="real rig: simulate behind the real safety checks"
    )
    p.add_argument(
        "--no-safety",
        action="store_true",
        help="sim only, for research: run without the safety envelope (loud; off by default)",
    )
    p.add_argument(
        "--speed-scale",
        type=float,
        default=1.0,
        metavar="F",
        help=f"scale every motion's speed and acceleration by F ({MIN_SPEED_SCALE:g}..1, "
        "default 1), on every rig: for a first slow trial on the robot",
    )
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("validate", help="check tree files without running them")
    p.add_argument("trees", nargs="+", metavar="TREE")
    p.add_argument("--set", action="append", metavar="K=V", help="override a tree param")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("show", help="print a tree's structure")
    p.add_argument("tree", metavar="TREE")
    p.add_argument(
        "--format",
        choices=["unicode", "ascii", "dot", "btcpp"],
        default="unicode",
        help="text (unicode, ascii), Graphviz (dot), or BehaviorTree.CPP v4 XML for Groot2 (btcpp)",
    )
    p.add_argument("--set", action="append", metavar="K=V", help="override a tree param")
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("behaviours", help="list the registered behaviours")
    p.add_argument("names", nargs="*", metavar="NAME", help="only these behaviours")
    p.add_argument("--json", action="store_true", help="as JSON")
    p.set_defaults(func=_cmd_behaviours)

    p = sub.add_parser("schema", help="print the JSON Schema of tree files")
    p.add_argument("--output", "-o", metavar="FILE", help="write to FILE instead of stdout")
    p.set_defaults(func=_cmd_schema)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with the core subcommands and every registered module's."""
    parser = argparse.ArgumentParser(
        prog="bt-blind",
        description="Behaviour trees for blind manipulation: run, check and inspect YAML task trees.",
        epilog="exit codes: 0 success, 1 tree failed or timed out, 2 invalid input, "
        "3 hardware/simulator fault, 130 interrupted",
    )
    parser.add_argument("--version", action="version", version=f"bt-blind {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _register_core(sub)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:  # listed but not installed: skip it, say so
                print(f"warning: subcommand module {name} not found", file=sys.stderr)
                continue
            raise
        module.register(sub)
    return parser


def _take_sigint() -> None:
    """Make SIGINT interrupt the run even when the process was started with it ignored.

    A non-interactive shell starts background jobs (``bt-blind run ... &``, a
    supervisor script) with SIGINT ignored, and Python then keeps ignoring it:
    ``kill -INT`` would not stop the robot. The run stops it safely on SIGINT
    (exit 130), so the CLI always takes the signal.
    """
    if (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    ):
        signal.signal(signal.SIGINT, signal.default_int_handler)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: stop as on Ctrl-C (the arm is stopped, the run ends, exit 130)."""


def _take_termination() -> None:
    """SIGTERM and SIGHUP interrupt the run as Ctrl-C does, so the arm is stopped first.

    Python's default for both ends the process at once, with the arm still moving
    until the controller's own watchdog stops it. The first signal interrupts; one
    more during the stop that follows is ignored, so the stop is not cut short.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    taken: list[int] = []

    def interrupt(signum: int, _frame: object) -> None:
        if taken:
            return
        taken.append(signum)
        if signum == signal.SIGINT:
            raise KeyboardInterrupt()
        raise Terminated(f"terminated ({signal.Signals(signum).name})")

    signals = [signal.SIGTERM, getattr(signal, "SIGHUP", None)]
    if is_supervised():
        # the child of a supervised run gets Ctrl-C from the terminal and its
        # supervisor's SIGTERM: the first of them interrupts, the other is ignored
        signals.append(signal.SIGINT)
    for sig in signals:
        if sig is not None:
            signal.signal(sig, interrupt)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (the console script exits with it)."""
    _take_sigint()
    _take_termination()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version, argparse usage errors (code 2)
        return int(e.code or 0) if isinstance(e.code, int) or e.code is None else EXIT_INVALID
    try:
        return int(args.func(args))
    except BtBlindError as e:
        _print_errors(e, sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:
        print(f"bt-blind: {e or 'interrupted'}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


def entry() -> None:
    """The ``bt-blind`` command: :func:`main`, then exit with its code.

    A run on the robot runs in a child process of the same command
    (:mod:`bt_blind.supervise`): a crash inside a driver library then still ends
    as a rig fault, exit 3, with the controller's program stopped.

    After a run that opened the real robot's drivers the process ends with
    ``os._exit`` once everything is printed and flushed: ur_rtde's threads may
    crash the interpreter's shutdown after a broken link, and the exit code that
    scripts read must stay the documented one.
    """
    argv = sys.argv[1:]
    if wants_supervisor(argv):  # a run on the robot: in a child, so a crash is a fault
        sys.exit(supervise(argv))
    code = main()
    from hardware.real_rig import ur_opened

    if ur_opened():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
