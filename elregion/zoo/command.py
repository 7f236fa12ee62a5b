"""``elregion zoo``: the default scenario on every fixed-base arm, with several controllers.

:func:`run_zoo` lists the robots (:mod:`elregion.zoo.robots`), makes one sweep of the generic
scenario (``configs/generic.yaml``) over the grid robot × controller, runs it with
:func:`elregion.sweep.engine.run_sweep` on a Dask cluster — the sweep's engine, CSV, sidecar and
resume, unchanged — while the same cluster counts each robot's singular sets, and joins it all
into a :class:`~elregion.zoo.report.ZooReport`. :func:`cmd_zoo` is the sub-command.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from elregion.exceptions import ConfigError, InvalidOutputPath, InvalidParameter
from elregion.parsing import number, whole_number

__all__ = ["DEFAULT_CONTROLLERS", "ZooOutcome", "add_parser", "cmd_zoo", "run_case_zoo",
           "run_zoo", "zoo_definition"]

DEFAULT_CONTROLLERS = ("afrbc", "dls", "servo")

EPILOG = """\
families (--family): tracking (the default, today's zoo: the generic scenario on every arm);
singular (for every singular set the arm's discovery finds: a reference that runs up to a set
that bounds the workspace, or through one that bounds nothing, and a start inside its region;
and the arm's own home posture where example-robot-data's SRDF gives one); stress (the generic
scenario with the model 50 % or 20 % light or 50 % heavy, a payload at the tool on the MuJoCo
plant, 1-3 samples of measurement delay, 5x the sensor noise, a torque pulse); singular,stress
runs both. A family case runs 10 s unless --duration. Every case is made from the robot's own
data by fixed rules, tuned for no robot (elregion/zoo/singular.py, stress.py); a case its rules
cannot make on a robot (a set beyond the joint limits) is listed as not run, with the reason.

region_nominal (a --controllers name for singular and stress): the fixed-coefficient region law
at the setting region_tuned picks on the arm's nominal case (its tracking scenario), run
unchanged on every case; with afrbc among the controllers too, the table compares the two:
how often afrbc is as good on RMSE at no more effort over the window, and has the lower torque
rate.

robots: every name elregion knows (the bundled exo2dof, then example-robot-data's robots) is
loaded; floating-base robots (legged, humanoids, drones) are not arms and are skipped and
counted; a robot that fails to load is listed with the reason. Each loadable robot runs the
generic scenario (configs/generic.yaml: 20 s unless --duration, 20 % mass error, sensor noise,
a sinusoid clear of the singular regions) once per controller.

status (the rule of `elregion simulate --help`; the window is t >= 5 s, or a short run's second
half): diverged (a runaway state); failed_to_track when the position RMSE over the window is
above 20 mm or the orientation RMSE of a pose task above 0.2 rad; saturated when some joint's
command went over its limit at any sample, or its torque sat at the limit in more than 1 % of
the window's samples; chattering when some joint's torque moved on average more than 1 % of
its limit per sample over the window, and more than its whole range (a joint without limit is
judged on neither); ok;
failed (an error, with its message).

files (--out zoo.csv): the CSV and sidecar of `elregion sweep` (see elregion sweep --help),
with robot and controller as the swept parameters (a family's: robot, family, scenario, set,
controller, overrides — the JSON of the --set keys the run sets — reference_min_rho and
start_rho, beside every metric: min_singularity_measure and time_in_singular_region_s show
where the arm went); rerunning the same zoo on it keeps the finished rows and runs the rest.
The singular sets of each robot are searched once more for the table's "sets" column. --json
writes the table as JSON (a family's: one row per run with its labels, status and metrics).

exit codes: 0 every row produced (whatever the statuses), 2 bad input, 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM); after 130 or 143 rerun the same command to resume.

example:
  elregion zoo --duration 10 --workers 2 --out zoo.csv --json zoo.json
  elregion zoo --robots ur5,panda --controllers afrbc,dls,servo,pinv --duration 5
  elregion zoo --family singular --workers 2 --out singular.csv --json singular.json
  elregion zoo --family singular,stress --controllers afrbc,region_nominal --workers 2
"""


@dataclass(frozen=True)
class ZooOutcome:
    """What :func:`run_zoo` did.

    Attributes:
        report: The table.
        sweep: The sweep's outcome (None when no robot loads).
        definition: The sweep run (None when no robot loads).
    """

    report: Any
    sweep: Any
    definition: Any

    @property
    def complete(self) -> bool:
        """Every run has a row."""
        return self.sweep is None or self.sweep.complete


def _names(text: str | Sequence[str] | None, option: str) -> list[str]:
    items = text.split(",") if isinstance(text, str) else list(text or [])
    out: list[str] = []
    for item in (i.strip() for i in items):
        if item and item not in out:
            out.append(item)
    if text is not None and not out:
        raise InvalidParameter(option, text, "a comma-separated list of names")
    return out


def zoo_definition(robots: Sequence[str], controllers: Sequence[str],
                   duration_s: float | None = None,
                   settings: Mapping[str, Any] | None = None) -> Any:
    """The sweep of a zoo: the generic scenario over robot × controller, one sample each.

    Args:
        robots: Loadable robot names.
        controllers: Registered controller names.
        duration_s: Run length [s] (None: the generic scenario's 20 s).
        settings: Scenario keys set on the generic scenario (``--set``), dotted key → value.
    """
    from elregion.scenario.config import apply_overrides, load_scenario
    from elregion.sweep.definition import SweepDefinition
    from elregion.sweep.grid import GridParam

    scenario, preset = load_scenario("generic")
    if duration_s is not None:
        scenario = apply_overrides(scenario, {"duration": float(duration_s)})
    if settings:
        scenario = apply_overrides(scenario, dict(settings))
    grid = (GridParam("robot", "robot", tuple(robots)),
            GridParam("controller", "controller", tuple(controllers)))
    return SweepDefinition(scenario, preset, grid)


def run_zoo(robots: str | Sequence[str] | None = None,
            controllers: str | Sequence[str] = DEFAULT_CONTROLLERS, *,
            duration_s: float | None = None, out: str | os.PathLike[str] | None = None,
            workers: int | None = None, scheduler: str | None = None,
            progress: Callable[[Any], None] | None = None,
            settings: Mapping[str, Any] | None = None) -> ZooOutcome:
    """Run the zoo.

    Args:
        robots: Robot names (comma-separated or a list; case-insensitive); None: every known one.
        controllers: Controller names (comma-separated or a list).
        duration_s: Run length [s] (None: 20 s, the generic scenario's).
        out: The sweep CSV (its sidecar is ``<out>.json``), resumed if it holds this zoo;
            None: no file.
        workers: Worker processes of the local cluster (default: the usable cores, at most
            the tasks).
        scheduler: Address of an existing Dask scheduler instead.
        progress: Called with the sweep's :class:`~elregion.sweep.engine.SweepProgress`.
        settings: Scenario keys set on the generic scenario (``--set``): dotted key → value.

    Raises:
        UnknownRobot: A robot name elregion does not know.
        InvalidParameter: An unknown controller, or an empty list.
        InvalidOutputPath: ``out`` cannot be written or holds another sweep.
        SweepInterrupted: Ctrl-C or SIGTERM (the finished rows are in ``out``).
    """
    from elregion.robot.names import known_robot_names, resolve_name
    from elregion.scenario.config import apply_overrides, scenario_to_dict
    from elregion.scenario.registry import controller_spec
    from elregion.sweep import cluster, engine
    from elregion.sweep.csvio import read_sweep_csv
    from elregion.zoo.report import make_report
    from elregion.zoo.robots import list_robots, singular_sets

    names = [resolve_name(n) for n in _names(robots, "--robots")] if robots is not None \
        else known_robot_names()
    names = list(dict.fromkeys(names))
    ctrls = _names(controllers, "--controllers")
    for c in ctrls:
        if c == "region_nominal":
            raise InvalidParameter("--controllers", c, "a registered controller: "
                                   "region_nominal is for --family singular or stress (on the "
                                   "tracking family it is region_tuned)")
        controller_spec(c)  # an unknown name is refused before anything loads
    if duration_s is not None and not (float(duration_s) > 0):
        raise InvalidParameter("--duration", duration_s, "a run length > 0 [s]")
    listing = list_robots(names)
    definition = zoo_definition(listing.names, ctrls, duration_s, settings)
    if not listing.loadable:
        return ZooOutcome(make_report(listing, ctrls, [], {}, definition.scenario.duration),
                          None, None)
    if out is not None:
        read_sweep_csv(out, definition)  # refuse another sweep's CSV before any cluster starts
    handles: dict[str, Any] = {}
    sets: dict[str, dict] = {}
    try:
        if scheduler:
            client = cluster.connect(handles, scheduler)
        else:
            n = workers or min(cluster.default_workers(), definition.n_runs)
            client = cluster.start_local(handles, n)
        tag = uuid.uuid4().hex[:12]
        # After the runs (lower priority): the table's sets column is the last thing needed.
        futures = {name: client.submit(
            singular_sets, scenario_to_dict(apply_overrides(definition.scenario,
                                                            {"robot": name})),
            key=f"elregion-zoo-{tag}-sets-{name}", pure=False, priority=-1)
            for name in listing.names}
        outcome = engine.run_sweep(definition, out, client=client, progress=progress)
        for name, fut in futures.items():
            try:
                sets[name] = fut.result()
            except Exception as e:  # a lost worker: the column says so
                sets[name] = {"sets": None, "error": " ".join(f"{type(e).__name__}: {e}".split())}
    finally:
        cluster.close(handles)
    report = make_report(listing, ctrls, outcome.rows, sets, definition.scenario.duration)
    return ZooOutcome(report, outcome, definition)


def run_case_zoo(families: str | Sequence[str], robots: str | Sequence[str] | None = None,
                 controllers: str | Sequence[str] = DEFAULT_CONTROLLERS, *,
                 duration_s: float | None = None, out: str | os.PathLike[str] | None = None,
                 workers: int | None = None, scheduler: str | None = None,
                 progress: Callable[[Any], None] | None = None,
                 stage: Callable[[str], None] | None = None,
                 settings: Mapping[str, Any] | None = None,
                 controller_settings: Mapping[str, Mapping[str, Any]] | None = None) -> Any:
    """Run the singular and/or stress families (:mod:`elregion.zoo.families`).

    Args:
        families: ``singular``, ``stress`` or both (comma-separated or a list).
        robots: Robot names (comma-separated or a list; case-insensitive); None: every one.
        controllers: Controller names; ``region_nominal`` is region at the setting
            region_tuned picks on each arm's nominal case.
        duration_s: Run length [s] (None: 10 s).
        out: The sweep CSV (resumed if it holds this zoo); None: no file.
        workers: Worker processes of the local cluster.
        settings: Scenario keys set on the generic scenario before the cases are made from it
            (``--set``); a case's own keys win.
        controller_settings: Controller name → scenario keys set on its runs only
            (``--set afrbc:KEY=VALUE``), over the case's own keys; region_nominal's tuning
            does not see its keys.
        scheduler: Address of an existing Dask scheduler instead.
        progress: Called with the sweep's progress.
        stage: Called with a line before a long step that is not the sweep.

    Returns:
        A :class:`~elregion.zoo.families.FamilyOutcome`.

    Raises:
        UnknownRobot: A robot name elregion does not know.
        InvalidParameter: An unknown family or controller, or an empty list.
        InvalidOutputPath: ``out`` cannot be written or holds another sweep.
        SweepInterrupted: Ctrl-C or SIGTERM (the finished rows are in ``out``).
    """
    from elregion.robot.names import known_robot_names, resolve_name
    from elregion.scenario.registry import controller_spec
    from elregion.zoo.families import NOMINAL, parse_families, run_families

    names_f = parse_families(families)
    names = [resolve_name(n) for n in _names(robots, "--robots")] if robots is not None \
        else known_robot_names()
    ctrls = _names(controllers, "--controllers")
    for c in ctrls:
        if c != NOMINAL:
            controller_spec(c)  # an unknown name is refused before anything loads
    if duration_s is not None and not (float(duration_s) > 0):
        raise InvalidParameter("--duration", duration_s, "a run length > 0 [s]")
    return run_families(names_f, list(dict.fromkeys(names)), ctrls, duration_s=duration_s,
                        out=out, workers=workers, scheduler=scheduler, progress=progress,
                        stage=stage, scenario_keys=settings,
                        controller_keys=controller_settings)


# ----------------------------------------------------------------------------- the command
def _controller_part(text: str) -> str | None:
    """``afrbc`` of ``afrbc:afrbc.gamma=100``; None for a plain ``KEY=VALUE``."""
    head = text.split("=", 1)[0]
    return head.split(":", 1)[0].strip() if ":" in head else None


def split_settings(texts: Sequence[str]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``--set`` texts → the keys of every run, and each controller's own (``NAME:KEY=VALUE``).

    Raises:
        ConfigError: A bad key or value (:func:`~elregion.scenario.overrides.parse_setting`).
        InvalidParameter: ``:KEY=VALUE`` without a controller's name, or
            ``NAME:controller=...``.
    """
    from elregion.scenario.overrides import parse_setting

    shared: dict[str, Any] = {}
    own: dict[str, dict[str, Any]] = {}
    for text in texts:
        name = _controller_part(text)
        if name is None:
            key, value = parse_setting(text)
            shared[key] = value
            continue
        if not name:
            raise InvalidParameter("--set", text, "NAME:KEY=VALUE with a controller's name "
                                   "before the colon, or KEY=VALUE")
        key, value = parse_setting(text.split(":", 1)[1])
        if key == "controller":
            raise InvalidParameter("--set", text, f"a scenario key other than controller "
                                   f"({name}'s runs run {name})")
        own.setdefault(name, {})[key] = value
    return shared, own


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``zoo`` sub-command to ``subparsers``; returns its parser (``func=cmd_zoo``)."""
    p = subparsers.add_parser(
        "zoo", help="run every fixed-base arm through a family of cases, several controllers",
        description="Run a family of cases — the generic scenario (tracking), references into "
                    "every singular set (singular) or its perturbations (stress) — on every "
                    "fixed-base robot elregion loads by name, once per controller, on a Dask "
                    "cluster; print a table of how each controller did.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--family", default="tracking", metavar="F[,F]",
                   help="tracking (default: the generic scenario), singular (references that "
                        "go to every singular set), stress (model error, payload, delay, "
                        "noise, a torque pulse), or singular,stress")
    p.add_argument("--robots", metavar="a,b,...",
                   help="robots to run (default: every known robot; floating-base ones are "
                        "skipped)")
    p.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS), metavar="a,b,...",
                   help=f"controllers (default: {','.join(DEFAULT_CONTROLLERS)})")
    p.add_argument("--duration", type=number(minimum=0.0), metavar="S",
                   help="length of each run [s] (default: 20, the generic scenario's; 10 for "
                        "the singular and stress families)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=whole_number(1), metavar="K",
                       help="worker processes of the local Dask cluster (default: the usable "
                            "cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="use an existing Dask cluster (tcp://host:port) whose workers can "
                            "import elregion")
    p.add_argument("--out", metavar="ZOO.csv",
                   help="the rows as a sweep CSV with its sidecar ZOO.csv.json (an existing "
                        "CSV of the same zoo is resumed)")
    p.add_argument("--set", action="append", default=[], metavar="[NAME:]KEY=VALUE",
                   help="set a scenario key on the generic scenario every case is made from "
                        "(task_space.tune_kp=false, plant.noise_q=0); a case's own keys (its "
                        "q0, trajectory, perturbation) win; with NAME: (afrbc:afrbc.gamma="
                        "100) on that controller's runs only, over the case's keys (singular "
                        "and stress families); repeatable")
    p.add_argument("--json", metavar="FILE|-", help="write the table as JSON ('-': stdout)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    p.set_defaults(func=cmd_zoo)
    return p


def cmd_zoo(args: argparse.Namespace) -> int:
    """Run ``elregion zoo``.

    Returns:
        0 when every run has a row (whatever its status); 130 after Ctrl-C, 143 after SIGTERM.

    Raises:
        ElregionError: Bad input (an unknown robot or controller, an output that cannot be
            written, a CSV of another sweep, Dask missing), before any run starts.
    """
    from elregion.io import OutputSet, check_distinct_outputs, check_output_path, write_json
    from elregion.progress import Progress
    from elregion.sweep import cluster, engine
    from elregion.sweep.csvio import sidecar_path
    from elregion.zoo.families import parse_families

    settings, controller_settings = split_settings(args.set)  # refused before any cluster
    if args.out is not None and str(args.out) == "-":
        raise InvalidOutputPath("--out: the zoo needs a file (it is rewritten and resumed)")
    side = sidecar_path(args.out) if args.out else None
    check_output_path(args.out, what="--out")
    check_output_path(side, what="--out's sidecar")
    check_output_path(args.json, what="--json")
    check_distinct_outputs({"--out": args.out, "--out's sidecar": side,
                            "--json": None if args.json == "-" else args.json})
    try:
        cluster.require_dask()
    except ImportError as e:
        raise ConfigError(str(e)) from None
    cluster.quiet_resource_tracker()
    bar: Progress | None = None

    def progress(p: Any) -> None:
        nonlocal bar
        if bar is None:
            bar = Progress("zoo", p.total, enabled=not args.quiet, unit="run")
        bar.update(p.done, ", ".join(f"{k} {v}" for k, v in p.counts.items()))

    families = parse_families(args.family)
    if controller_settings and families == ("tracking",):
        raise InvalidParameter("--set", next(t for t in args.set if _controller_part(t)),
                               "KEY=VALUE: a controller's own keys (NAME:KEY=VALUE) are for "
                               "the singular and stress families")
    try:
        if families == ("tracking",):
            result = run_zoo(args.robots, args.controllers, duration_s=args.duration,
                             out=args.out, workers=args.workers, scheduler=args.scheduler,
                             progress=progress, settings=settings)
        else:
            result = run_case_zoo(families, args.robots, args.controllers,
                                  duration_s=args.duration, out=args.out,
                                  workers=args.workers, scheduler=args.scheduler,
                                  progress=progress, stage=None if args.quiet else
                                  lambda line: print(f"zoo: {line}", file=sys.stderr),
                                  settings=settings,
                                  controller_settings=controller_settings)
    except engine.SweepInterrupted as e:
        if bar is not None:
            bar.close()
        done = len(e.outcome.rows)
        where = (f"{done} of {e.outcome.total} runs are in {args.out} (rerun the same command "
                 "to resume)" if done and args.out else f"{done} of {e.outcome.total} runs "
                 "had finished")
        word = "terminated" if e.signum == signal.SIGTERM else "interrupted"
        print(f"elregion zoo: {word}; {where}", file=sys.stderr)
        return 128 + int(e.signum)
    finally:
        if bar is not None:
            bar.close()
    data = result.report.to_json()
    if settings:
        data["settings"] = settings
    if controller_settings:
        data["controller_settings"] = controller_settings
    with OutputSet() as outputs:
        if args.json and args.json != "-":
            write_json(outputs.file(args.json, "--json"), data)
        outputs.commit()
    if args.json == "-":
        write_json("-", data)
    elif not args.quiet:
        if result.sweep is not None:
            files = f"; rows in {args.out}, definition in {side}" if args.out else ""
            kept = f", {len(result.sweep.kept)} kept" if result.sweep.kept else ""
            print(f"zoo: {len(result.sweep.ran)} runs in {result.sweep.elapsed_s:.1f} s"
                  f"{kept}{files}")
        print(result.report.text())
    return 0
