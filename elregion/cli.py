"""The ``elregion`` command line.

Exit codes: 0 success; 2 bad input (one line on stderr, no output file written); 3 the run
diverged (results up to the divergence are still written); 130 interrupted (Ctrl-C);
1 an internal error (a bug: rerun with ``ELREGION_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from elregion.exceptions import ElregionError
from elregion.parsing import number, number_list, whole_number

__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_INTERRUPTED", "main"]

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_robot_options(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group("robot")
    which = group.add_mutually_exclusive_group()
    which.add_argument("--urdf", metavar="PATH", help="URDF file of a fixed-base robot")
    which.add_argument("--robot", metavar="NAME",
                       help="bundled (exo2dof) or example-robot-data robot name (ur5, panda, ...)")
    group.add_argument("--frame", metavar="NAME", help="task frame (default: the tool frame)")
    group.add_argument("--task", choices=("position", "pose"),
                       help="task space (default: pose for 6 or more joints, else position)")


def _load_robot(args: argparse.Namespace, default: str = "exo2dof"):
    from elregion.robot import Robot

    if args.urdf:
        return Robot.from_urdf(args.urdf, frame=args.frame, task=args.task)
    return Robot.from_name(args.robot or default, frame=args.frame, task=args.task)


def _cmd_singularities(args: argparse.Namespace) -> int:
    from elregion.discovery import find_singular_sets
    from elregion.io import check_output_path, write_json

    check_output_path(args.json, what="--json")
    check_output_path(args.plot, what="--plot")
    robot = _load_robot(args)
    report = find_singular_sets(robot, measure=args.measure, samples=args.samples, seed=args.seed)
    if args.json != "-":
        print(report.table())
    if args.json:
        write_json(args.json, report.to_json())
    if args.plot:
        from elregion.viz.singularity_plot import plot_singularity_slice

        plot_singularity_slice(robot, report, args.plot)
    return 0


def _cmd_fuzzy_surface(args: argparse.Namespace) -> int:
    from elregion.io import check_output_path
    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    check_output_path(args.out, what="--out")
    plot_fuzzy_surface(args.system, args.out)
    return 0


def _add_scenario_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="scenario file (default: the bundled exoskeleton, configs/exo2dof.yaml)")
    p.add_argument("--preset", metavar="NAME",
                   help="preset of the config file (default: 'default' when it has one)")
    _add_robot_options(p)
    run = p.add_argument_group("run")
    run.add_argument("--duration", type=_finite_float, metavar="S", help="run length [s]")
    run.add_argument("--dt", type=_finite_float, metavar="S", help="control period [s]")
    run.add_argument("--q0", type=_float_list, metavar="a,b,...",
                     help="initial joint positions [rad]")
    run.add_argument("--mass-error", type=_finite_float, metavar="F",
                     help="relative mass error of the controller's model (0.2 = 20 %% heavier)")
    run.add_argument("--seed", type=_int, metavar="N", help="seed of the sensor noise")


def _scenario_from_args(args: argparse.Namespace):
    """The scenario of the command line: config file and preset, then the options over them."""
    from elregion.config import ConfigError, Scenario, apply_overrides, load_scenario

    if args.config or not (args.urdf or args.robot):
        scenario, preset = load_scenario(args.config, args.preset)
    else:
        if args.preset:
            raise ConfigError("--preset needs --config (presets live in config files)")
        scenario, preset = Scenario(), "base"
    over: dict = {}
    if args.urdf:
        over.update(urdf=str(args.urdf), robot=None)
    if args.robot:
        over.update(robot=args.robot, urdf=None)
    for key in ("frame", "task", "duration", "dt", "seed"):
        if getattr(args, key, None) is not None:
            over[key] = getattr(args, key)
    if getattr(args, "controller", None):
        over["controller"] = args.controller
    if args.q0 is not None:
        over["q0"] = args.q0
    if args.mass_error is not None:
        over["mass_error"] = args.mass_error
    if over:
        scenario = apply_overrides(scenario, over)
    return scenario, preset


def _status(message: str, quiet: bool) -> None:
    """One line of what a slow step after the run is doing (on a terminal only)."""
    if not quiet and sys.stderr.isatty():
        print(message, file=sys.stderr, flush=True)


def _run_one(scenario, preset: str, quiet: bool, label: str, *, meshes: bool = False,
             cache=None):
    from elregion.assembly import build
    from elregion.progress import Progress
    from elregion.sim import simulate

    setup = build(scenario, preset, cache=cache)
    if meshes:  # the HTML needs them: a missing mesh is bad input, found before the run
        setup.robot.visual_model()
    with Progress(label, int(round(scenario.duration / scenario.dt)), enabled=not quiet,
                  unit="sample", check=_Interrupts.check) as progress:
        result = simulate(setup, progress=progress)
    return setup, result


def _cmd_simulate(args: argparse.Namespace) -> int:
    from elregion.io import check_output_path, write_json

    check_output_path(args.json, what="--json")
    check_output_path(args.out, what="--out")
    check_output_path(args.html, what="--html")
    check_output_path(args.plots, what="--plots", directory=True)
    scenario, preset = _scenario_from_args(args)
    setup, result = _run_one(scenario, preset, args.quiet,
                             f"simulate {scenario.controller}", meshes=bool(args.html))
    metrics = result.metrics()
    report = {
        "robot": result.robot,
        "controller": result.controller,
        "preset": preset,
        "duration_s": float(result.t[-1]) if len(result.t) else 0.0,
        "dt_s": scenario.dt,
        "seed": scenario.seed,
        "metrics": metrics,
    }
    if args.json:
        write_json(args.json, report)
    if args.json != "-" and not args.quiet:
        print(_metrics_text(report))
    if args.out:
        from elregion.runfile import save_result

        save_result(result, args.out)
    if args.plots:
        from elregion.viz.plots import plot_run

        _status(f"elregion simulate: writing plots to {args.plots}", args.quiet)
        plot_run(result, args.plots)
    if args.html:
        from elregion.viz.export import export_result_html

        _status(f"elregion simulate: writing the animation to {args.html}", args.quiet)
        export_result_html(setup, result, args.html)
    if result.diverged:
        print(f"elregion simulate: the run diverged at t = {result.diverged_at:.4g} s; results "
              "up to that point were written", file=sys.stderr)
        return EXIT_DIVERGED
    return 0


def _metrics_text(report: dict) -> str:
    m = report["metrics"]

    def fmt(v, scale=1.0, unit=""):
        return "n/a" if v is None else f"{v * scale:.4g}{unit}"

    lines = [
        f"{report['robot']} · {report['controller']} · preset {report['preset']} · "
        f"{report['duration_s']:.4g} s at {1 / report['dt_s']:.4g} Hz",
        f"  task RMSE after 5 s      {fmt(m['task_rmse_m'], 1e3, ' mm')}",
        f"  task max error after 5 s {fmt(m['task_max_error_m'], 1e3, ' mm')}",
        *([f"  orientation RMSE / max   {fmt(m['orientation_rmse_rad'], 1, ' rad')} / "
           f"{fmt(m['orientation_max_error_rad'], 1, ' rad')}"]
          if m.get("orientation_rmse_rad") is not None else []),
        f"  max |torque| applied     {fmt(m['max_abs_torque_nm'], 1, ' N·m')} "
        f"(commanded {fmt(m['max_abs_commanded_torque_nm'], 1, ' N·m')})",
        f"  effort ∫|τ|² dt          {fmt(m['effort_nm2s'], 1, ' N²m²s')} "
        f"(minus gravity {fmt(m['effort_minus_gravity_nm2s'], 1, '')})",
        f"  time in singular regions {fmt(m['time_in_singular_region_s'], 1, ' s')}, "
        f"first out at {fmt(m['exit_singular_region_s'], 1, ' s')}",
        f"  min singularity measure  {fmt(m['min_singularity_measure'])}",
        f"  diverged                 {'yes' if m['diverged'] else 'no'}",
    ]
    return "\n".join(lines)


def _cmd_compare(args: argparse.Namespace) -> int:
    import dataclasses

    from elregion.assembly import DiscoveryCache
    from elregion.config import scenario_to_dict
    from elregion.exceptions import InvalidParameter
    from elregion.io import check_output_path, write_json
    from elregion.registry import available_controllers, controller_spec

    check_output_path(args.json, what="--json")
    names = [c for c in args.controllers.split(",") if c]
    if not names:
        raise InvalidParameter("--controllers", args.controllers,
                               f"a comma-separated list of {', '.join(available_controllers())}")
    for name in names:
        controller_spec(name)  # an unknown name is refused before any run
    scenario, preset = _scenario_from_args(args)
    cache = DiscoveryCache()  # one search of the singular sets for every controller
    results = []
    for name in names:
        sc = dataclasses.replace(scenario, controller=name)
        _, result = _run_one(sc, preset, args.quiet, f"compare {name}", cache=cache)
        results.append({"controller": name, "metrics": result.metrics()})
    data = {"scenario": {"preset": preset, **scenario_to_dict(scenario)}, "results": results}
    if args.json:
        write_json(args.json, data)
    if args.json != "-":
        print(_compare_table(scenario, preset, results))
    return EXIT_DIVERGED if any(r["metrics"]["diverged"] for r in results) else 0


def _compare_table(scenario, preset: str, results: list[dict]) -> str:
    cols = [("controller", None), ("RMSE mm", ("task_rmse_m", 1e3)),
            ("max err mm", ("task_max_error_m", 1e3)),
            *([("rot RMSE rad", ("orientation_rmse_rad", 1))]
              if any(r["metrics"].get("orientation_rmse_rad") is not None for r in results)
              else []),
            ("max|τ| N·m", ("max_abs_torque_nm", 1)),
            ("cmd|τ| N·m", ("max_abs_commanded_torque_nm", 1)),
            ("effort", ("effort_nm2s", 1)), ("effort−G", ("effort_minus_gravity_nm2s", 1)),
            ("in region s", ("time_in_singular_region_s", 1)),
            ("exit s", ("exit_singular_region_s", 1)), ("diverged", ("diverged", None))]
    rows = [[c for c, _ in cols]]
    for r in results:
        row = [r["controller"]]
        for _, spec in cols[1:]:
            assert spec is not None  # only the first column has none
            key, scale = spec
            v = r["metrics"][key]
            if isinstance(v, bool):
                row.append("yes" if v else "no")
            elif v is None:
                row.append("-")
            else:
                row.append(f"{v * scale:.4g}")
        rows.append(row)
    widths = [max(len(row[i]) for row in rows) for i in range(len(cols))]
    out = [f"{scenario.robot or scenario.urdf} · preset {preset} · {scenario.duration:g} s · "
           f"mass error {scenario.mass_error:+.0%}"]
    for i, row in enumerate(rows):
        out.append("  ".join(c.rjust(w) if j else c.ljust(w) for j, (c, w) in
                             enumerate(zip(row, widths))))
        if i == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join(out)


def _cmd_plot(args: argparse.Namespace) -> int:
    from elregion.io import check_output_path
    from elregion.runfile import load_result
    from elregion.viz.plots import plot_run

    check_output_path(args.plots, what="--plots", directory=True)
    result = load_result(args.run)
    for path in plot_run(result, args.plots):
        print(path)
    return 0


_positive_int = whole_number(1)
_int = whole_number()
_finite_float = number()
_float_list = number_list()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = _Parser(prog="elregion", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True

    from elregion.registry import BUILTIN_CONTROLLERS, available_controllers

    sim = sub.add_parser("simulate", help="run one closed-loop simulation")
    _add_scenario_options(sim)
    sim.add_argument("--controller", choices=available_controllers(), metavar="NAME",
                     help="a registered controller: "
                          f"{', '.join(available_controllers())} (default: afrbc)")
    out = sim.add_argument_group("output")
    out.add_argument("--json", metavar="FILE|-", help="write the metrics as JSON ('-': stdout)")
    out.add_argument("--out", metavar="FILE.npz", help="save the whole run (NPZ)")
    out.add_argument("--html", metavar="FILE", help="self-contained Meshcat HTML animation")
    out.add_argument("--plots", metavar="DIR", help="write the paper's figures as PNGs")
    out.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    sim.set_defaults(func=_cmd_simulate)

    cmp_ = sub.add_parser("compare", help="run several controllers on one scenario")
    _add_scenario_options(cmp_)
    cmp_.add_argument("--controllers", default=",".join(BUILTIN_CONTROLLERS),
                      metavar="a,b,...",
                      help=f"controllers to compare (default: {','.join(BUILTIN_CONTROLLERS)})")
    cmp_.add_argument("--json", metavar="FILE|-", help="write the results as JSON ('-': stdout)")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bars")
    cmp_.set_defaults(func=_cmd_compare)

    from elregion import bench, sweep

    sweep.add_parser(sub)
    bench.add_parser(sub)

    plot = sub.add_parser("plot", help="redraw the figures of a saved run (.npz)")
    plot.add_argument("run", metavar="FILE.npz", help="a run saved with simulate --out")
    plot.add_argument("--plots", metavar="DIR", default="plots", help="output folder")
    plot.set_defaults(func=_cmd_plot)

    sing = sub.add_parser("singularities", help="find and classify a robot's singular sets")
    _add_robot_options(sing)
    sing.add_argument("--measure", choices=("abs_det", "sigma_min", "manipulability"),
                      help="singularity measure (default: abs_det for square J, else sigma_min)")
    sing.add_argument("--samples", type=_positive_int, help="random start configurations")
    sing.add_argument("--seed", type=_int, default=0, help="seed of the start configurations")
    sing.add_argument("--json", metavar="FILE|-", help="write the report as JSON ('-': stdout)")
    sing.add_argument("--plot", metavar="FILE.png", help="draw s(q) over a 2-D joint slice")
    sing.set_defaults(func=_cmd_singularities)

    fz = sub.add_parser("fuzzy-surface", help="draw a fuzzy tuner's input-output surface")
    fz.add_argument("--system", required=True, choices=("table_i", "table_ii", "kp", "kx"))
    fz.add_argument("--out", required=True, metavar="FILE.png", help="PNG to write")
    fz.set_defaults(func=_cmd_fuzzy_surface)
    return parser


class _Interrupts:
    """Remember a Ctrl-C, so that a library which swallows KeyboardInterrupt cannot lose it.

    Some imports guard themselves with ``except BaseException`` (trimesh, reached through
    yourdfpy); a Ctrl-C that lands there would be ignored and the run would go on to exit 0.
    The handler records it; the progress callback and the end of :func:`main` act on it.
    """

    seen = False

    @classmethod
    def handler(cls, signum, frame) -> None:  # noqa: ARG003 - the signal module's signature
        cls.seen = True
        raise KeyboardInterrupt

    @classmethod
    def check(cls) -> None:
        """Raise KeyboardInterrupt if a Ctrl-C was seen (and perhaps swallowed)."""
        if cls.seen:
            raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    import signal
    import threading

    _Interrupts.seen = False
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _Interrupts.handler)
    try:
        parser = build_parser()  # imports NumPy and Pinocchio: Ctrl-C may come here
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("elregion: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        code = int(args.func(args))
        _Interrupts.check()  # a Ctrl-C some library swallowed still ends as an interruption
        return code
    except ElregionError as e:
        print(f"elregion {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"elregion {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # a bug: say so in one line unless asked for the traceback
        if os.environ.get("ELREGION_DEBUG"):
            raise
        print(
            f"elregion {args.command}: internal error: {type(e).__name__}: {e} "
            "(rerun with ELREGION_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
