"""The zoo's families of cases, and running them: ``elregion zoo --family singular,stress``.

* ``tracking`` — the generic scenario on every arm (today's zoo,
  :func:`~elregion.zoo.command.run_zoo`);
* ``singular`` — references that go to every singular set of every arm
  (:mod:`elregion.zoo.singular`);
* ``stress`` — the generic scenario perturbed: mass error, payload, delay, noise, a torque pulse
  (:mod:`elregion.zoo.stress`).

:func:`run_families` makes every case of the families on every arm on the cluster (one task
per robot: load it, read its singular sets, generate), then runs each case once per
controller as one sweep (:class:`~elregion.zoo.cases.CaseSweep`: the sweep engine's CSV,
sidecar and resume), and joins it all into a
:class:`~elregion.zoo.family_report.FamilyReport`.

The controller :data:`NOMINAL` (``region_nominal``) is the fixed-coefficient ``region`` law at
the setting ``region_tuned`` picks on the arm's *nominal* case — the generic scenario of the
``tracking`` family, at the families' duration — run unchanged on every case: what a user who
tuned once does. Its tuning runs on the cluster too, one task per arm
(:func:`nominal_setting`).
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from elregion.exceptions import InvalidParameter
from elregion.zoo.cases import NOMINAL

__all__ = ["CASE_FAMILIES", "DEFAULT_DURATION_S", "FAMILIES", "NOMINAL", "FamilyOutcome",
           "family_runs", "has_home_posture", "nominal_setting", "parse_families",
           "robot_cases", "run_families", "set_summary"]

FAMILIES = ("tracking", "singular", "stress")
CASE_FAMILIES = ("singular", "stress")
DEFAULT_DURATION_S = 10.0
"""[s] of a case of the singular and stress families (the window of the metrics is t >= 5 s)."""


def parse_families(text: str | Sequence[str]) -> tuple[str, ...]:
    """The families of ``--family``: ``tracking`` alone, or ``singular`` and/or ``stress``.

    Raises:
        InvalidParameter: An unknown family, none, or ``tracking`` with another.
    """
    items = text.split(",") if isinstance(text, str) else list(text)
    names = tuple(dict.fromkeys(i.strip() for i in items if i.strip()))
    bad = [n for n in names if n not in FAMILIES]
    if not names or bad:
        raise InvalidParameter("--family", text, f"one of {', '.join(FAMILIES)}, or "
                               "singular,stress")
    if "tracking" in names and len(names) > 1:
        raise InvalidParameter("--family", text, "tracking alone (today's zoo), or any of "
                               f"{', '.join(CASE_FAMILIES)}")
    return names


def has_home_posture(name: str) -> bool:
    """Whether example-robot-data's SRDF gives robot ``name`` a reference posture."""
    from elregion.resources import bundled_robots
    from elregion.robot.names import example_robot

    if name in bundled_robots():
        return False
    return example_robot(name)[3] is not None


def set_summary(report: Any) -> dict[str, Any]:
    """A robot's singular sets counted and described (the ``sets`` of the table)."""
    kinds = [s.kind for s in report.sets]
    return {"sets": len(kinds), "external": kinds.count("external"),
            "internal": kinds.count("internal"),
            "described": [f"{s.kind}: {s.describe()}" for s in report.sets], "error": ""}


def _one_line(e: BaseException) -> str:
    from elregion.exceptions import ElregionError

    text = str(e) if isinstance(e, ElregionError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


def robot_cases(scenario: dict, families: Sequence[str]) -> dict[str, Any]:
    """The cases of ``families`` for the robot of ``scenario`` (a Dask task; never raises).

    Args:
        scenario: The generic scenario with the robot and duration set, as plain data.
        families: Of :data:`CASE_FAMILIES`.

    Returns:
        ``cases`` (:meth:`ZooCase.to_data` each), ``sets`` (:func:`set_summary`) and ``error``.
    """
    from elregion.scenario.config import scenario_from_dict
    from elregion.simulation.build import discover, load_robot
    from elregion.zoo.singular import singular_cases
    from elregion.zoo.stress import stress_cases

    try:
        sc = scenario_from_dict(scenario)
        robot = load_robot(sc)
        report = discover(robot, sc)
        cases = []
        if "singular" in families:
            rp = sc.regions
            cases += singular_cases(robot, report, b_external=rp.b_external,
                                    b_internal=rp.b_internal, limit_band=rp.limit_band,
                                    normalized=rp.normalized,
                                    home=has_home_posture(robot.name))
        if "stress" in families:
            cases += stress_cases(robot, sc)
    except Exception as e:  # the robot's row says so
        return {"cases": [], "sets": {"sets": None, "external": None, "internal": None,
                                      "described": [], "error": _one_line(e)},
                "error": _one_line(e)}
    return {"cases": [c.to_data() for c in cases], "sets": set_summary(report), "error": ""}


def nominal_setting(scenario: dict) -> dict[str, Any]:
    """What ``region_tuned`` picks on ``scenario``, the arm's nominal case (a Dask task).

    ``region_tuned`` is built on the scenario, as ``elregion compare`` builds it (its tuning
    runs then), and its choice read from its report.

    Returns:
        ``overrides`` (its β = η, k_p, k_x as scenario keys; None when it found no eligible
        setting), the chosen run's ``task_rmse_m``, ``runs`` (settings run), ``on_bound``,
        ``converged``, ``wall_time_s`` and ``error``. Never raises.
    """
    from elregion.scenario.config import apply_overrides, scenario_from_dict
    from elregion.simulation.build import build

    try:
        sc = apply_overrides(scenario_from_dict(scenario), {"controller": "region_tuned"})
        controller: Any = build(sc, "nominal").controller  # a TunedRegion
        chosen = controller.report()
    except Exception as e:  # no eligible setting: the arm has no nominal baseline
        return {"overrides": None, "task_rmse_m": None, "runs": None, "on_bound": [],
                "converged": None, "wall_time_s": None, "error": _one_line(e)}
    return {"overrides": {"regions.beta": chosen["beta"], "regions.eta": chosen["eta"],
                          "task_space.k_p": chosen["k_p"], "task_space.k_x": chosen["k_x"]},
            "task_rmse_m": chosen["task_rmse_m"], "runs": chosen["settings_run"],
            "on_bound": list(chosen["on_bound"]), "converged": chosen["converged"],
            "wall_time_s": chosen["tuning_wall_time_s"], "error": ""}


def family_runs(cases: Sequence[Any], controllers: Sequence[str],
                settings: dict[str, dict[str, Any]],
                controller_keys: Mapping[str, Mapping[str, Any]] | None = None
                ) -> tuple[list[Any], list[tuple[Any, str, str]]]:
    """Each runnable case once per controller; and the runs that cannot be made, with why.

    Args:
        cases: :class:`~elregion.zoo.cases.ZooCase` of every robot (skipped ones are left out).
        controllers: The zoo's controller names (:data:`NOMINAL` among them or not).
        settings: Robot → :func:`nominal_setting` (needed for :data:`NOMINAL` only).
        controller_keys: Controller name → scenario keys set on its runs only
            (``--set afrbc:KEY=VALUE``), after the case's and the controller's own keys; for
            :data:`NOMINAL` they are not seen by its tuning on the nominal case.

    Returns:
        The :class:`~elregion.zoo.cases.CaseRun` list, and ``(case, controller, reason)`` of
        every :data:`NOMINAL` run of a robot whose tuning found no setting.
    """
    from elregion.zoo.cases import CaseRun

    own = controller_keys or {}
    runs, missing = [], []
    for case in cases:
        if case.skipped:
            continue
        for c in controllers:
            if c != NOMINAL:
                runs.append(CaseRun(case, c, {"controller": c, **own.get(c, {})}))
                continue
            found = settings.get(case.robot) or {}
            if found.get("overrides") is None:
                missing.append((case, c, "region_tuned found no setting on the nominal case: "
                                + str(found.get("error") or "not tuned")))
                continue
            runs.append(CaseRun(case, c, {"controller": "region", **found["overrides"],
                                          **own.get(c, {})}))
    return runs, missing


@dataclass(frozen=True)
class FamilyOutcome:
    """What :func:`run_families` did.

    Attributes:
        report: The :class:`~elregion.zoo.family_report.FamilyReport`.
        sweep: The sweep's outcome (None when nothing ran).
        definition: The :class:`~elregion.zoo.cases.CaseSweep` (None when nothing ran).
    """

    report: Any
    sweep: Any
    definition: Any

    @property
    def complete(self) -> bool:
        """Every run has a row."""
        return self.sweep is None or self.sweep.complete


def _gather(futures: dict[str, Any], fallback: Callable[[str], dict[str, Any]]
            ) -> dict[str, dict[str, Any]]:
    out = {}
    for name, fut in futures.items():
        try:
            out[name] = fut.result()
        except Exception as e:  # a lost worker: the robot's row says so
            out[name] = fallback(_one_line(e))
    return out


def run_families(families: str | Sequence[str], robots: Sequence[str],
                 controllers: Sequence[str], *, duration_s: float | None = None,
                 out: str | os.PathLike[str] | None = None, workers: int | None = None,
                 scheduler: str | None = None, progress: Callable[[Any], None] | None = None,
                 stage: Callable[[str], None] | None = None,
                 scenario_keys: Mapping[str, Any] | None = None,
                 controller_keys: Mapping[str, Mapping[str, Any]] | None = None
                 ) -> FamilyOutcome:
    """Run the case families ``families`` on ``robots`` with ``controllers``.

    Args:
        families: Of :data:`CASE_FAMILIES` (comma-separated or a list).
        robots: Robot names, resolved.
        controllers: Registered controller names, or :data:`NOMINAL`.
        duration_s: Length of each run [s] (None: :data:`DEFAULT_DURATION_S`).
        out: The sweep CSV (resumed if it holds this zoo); None: no file.
        workers: Worker processes of the local cluster (default: the usable cores).
        scheduler: Address of an existing Dask scheduler instead.
        progress: Called with the sweep's :class:`~elregion.sweep.engine.SweepProgress`.
        stage: Called with a line saying what is being done before the runs start.
        scenario_keys: Scenario keys set on the generic scenario before the cases are made
            from it (``--set``); a case's own keys win. region_nominal's tuning sees them too.
        controller_keys: Controller name → scenario keys set on that controller's runs only
            (``--set NAME:KEY=VALUE``), over the case's keys (:func:`family_runs`).

    Raises:
        InvalidParameter: A family that is not a case family.
        InvalidOutputPath: ``out`` holds another sweep.
        SweepInterrupted: Ctrl-C or SIGTERM.
    """
    from elregion.scenario.config import apply_overrides, load_scenario, scenario_to_dict
    from elregion.sweep import cluster, engine
    from elregion.sweep.csvio import read_sweep_csv
    from elregion.zoo.cases import ZooCase, case_sweep
    from elregion.zoo.family_report import make_family_report
    from elregion.zoo.robots import list_robots

    names = parse_families(families)
    if "tracking" in names:
        raise InvalidParameter("--family", families, "singular and/or stress here; tracking "
                               "is run_zoo's")
    duration = DEFAULT_DURATION_S if duration_s is None else float(duration_s)
    base, _ = load_scenario("generic")
    base = apply_overrides(base, {"duration": duration})
    if scenario_keys:
        base = apply_overrides(base, dict(scenario_keys))
        duration = float(base.duration)  # a --set duration=... is the runs' and the report's
    own = {c: dict(keys) for c, keys in (controller_keys or {}).items()}
    for c, keys in own.items():
        if c not in controllers:
            raise InvalidParameter("--set", f"{c}:...", "a controller of --controllers "
                                   f"({', '.join(controllers)}) before the colon")
        apply_overrides(base, keys)  # a bad value is refused here, not in every run
    listing = list_robots(list(robots))
    ctrls = list(controllers)
    handles: dict[str, Any] = {}
    generated: dict[str, dict[str, Any]] = {}
    settings: dict[str, dict[str, Any]] = {}
    outcome = definition = None
    missing: list = []
    try:
        if listing.loadable:
            if scheduler:
                client = cluster.connect(handles, scheduler)
            else:
                n = workers or min(cluster.default_workers(), max(1, len(listing.loadable)))
                client = cluster.start_local(handles, n)
            tag = uuid.uuid4().hex[:12]
            plain = {name: scenario_to_dict(apply_overrides(base, {"robot": name}))
                     for name in listing.names}
            tunings = {}
            if NOMINAL in ctrls:
                if stage is not None:
                    stage(f"tuning region on the nominal case of {len(plain)} arms "
                          "(region_tuned, 20-60 runs each)")
                tunings = {name: client.submit(nominal_setting, sc, pure=False,
                                               key=f"elregion-zoo-{tag}-tune-{name}")
                           for name, sc in plain.items()}
            cases = {name: client.submit(robot_cases, sc, names, pure=False, priority=1,
                                         key=f"elregion-zoo-{tag}-cases-{name}")
                     for name, sc in plain.items()}
            generated = _gather(cases, lambda e: {"cases": [], "error": e, "sets": {
                "sets": None, "external": None, "internal": None, "described": [],
                "error": e}})
            settings = _gather(tunings, lambda e: {"overrides": None, "error": e})
            every = [ZooCase.from_data(c) for name in listing.names
                     for c in generated[name]["cases"]]
            runs, missing = family_runs(every, ctrls, settings, own)
            if runs:
                definition = case_sweep(base, runs)
                if out is not None:
                    read_sweep_csv(out, definition)  # refuse another sweep's CSV
                outcome = engine.run_sweep(definition, out, client=client, progress=progress)
    finally:
        cluster.close(handles)
    cases_all = [ZooCase.from_data(c) for name in listing.names
                 for c in generated.get(name, {}).get("cases", [])]
    report = make_family_report(
        names, ctrls, duration, listing, cases_all,
        outcome.rows if outcome is not None else [], definition,
        {n: g.get("sets", {}) for n, g in generated.items()}, settings, missing)
    return FamilyOutcome(report, outcome, definition)
