"""Parameter sweeps: a grid over config parameters × seeded samples, one Dask task per run.

``elregion sweep --param b_E=0.2,0.26 --param K2=20:10,30:15 --samples 4 --out runs.csv``
runs every combination of the ``--param`` values (their Cartesian product, the last one
varying fastest) ``--samples`` times. Each run is one :func:`elregion.sim.build` +
:func:`elregion.sim.simulate` in a Dask task, on a :class:`distributed.LocalCluster` of
``--workers`` single-threaded processes or on an existing cluster (``--scheduler``).

Seeds: given a sweep seed (``--seed S``, or 0 by default with ``--samples N > 1``), sample ``j``
of every setting has its own sensor noise seed and starts at ``q0 + u`` with
``u ~ uniform(±q0_spread)`` per joint, clipped to the joint limits, where q0 is the setting's q0
(or q_d(0) when the config has none). Both come from
``numpy.random.SeedSequence(S, spawn_key=(j,))`` (``SeedSequence(S).spawn(N)[j]``), keyed by the
sample index alone: every setting sees the same N noise seeds and start offsets (common random
numbers), so differences between settings come from the settings; sample j is the same whatever
N; and a run's result depends on its definition only, never on the number of workers, the order
of completion or an interruption (a resumed sweep redraws exactly the same runs). Without
``--seed``, ``--samples 1`` draws nothing: each setting runs as configured (its own noise seed
and q0), so a row equals ``elregion simulate`` of that setting.

Rows are written to the CSV (two ``#`` comment lines, then a header) sorted by run, rewritten
whole and atomically at most every :data:`FLUSH_SECONDS` while the sweep runs and at the end,
on Ctrl-C or on an error. The first comment line holds a fingerprint of the sweep's definition
(the resolved scenario, preset, grid, samples, seed, spread, CSV format); running the same
sweep with ``--out`` on an existing CSV keeps its ``ok`` and ``diverged`` rows and runs only
the others (``failed`` rows are retried: a validation failure fails again at no cost, a lost
worker gets another chance). A CSV of a different sweep is refused.

A ``diverged`` row keeps the metrics up to the divergence, its time in ``diverged_at_s`` (empty
for the other rows) and an ``error`` such as ``diverged at t = 0.25 s: non-finite torque or
state``; a ``failed`` row has the exception's message in ``error`` and no metrics.

Read the CSV with ``pandas.read_csv(path, skiprows=2)``; vector cells (``q0_rad``
and vector parameters) are JSON lists.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
import difflib
import hashlib
import io
import itertools
import json
import math
import os
import re
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from elregion.config import (
    ALIASES,
    Scenario,
    apply_overrides,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from elregion.exceptions import ConfigError, InvalidOutputPath
from elregion.io import atomic_path, check_output_path

if TYPE_CHECKING:  # pragma: no cover
    from distributed import Client

__all__ = [
    "FLUSH_SECONDS",
    "METRICS",
    "STATUSES",
    "GridParam",
    "PointStats",
    "RunSpec",
    "SampleDraw",
    "SweepDefinition",
    "SweepInterrupted",
    "SweepOutcome",
    "SweepProgress",
    "SweepSummary",
    "add_parser",
    "cmd_sweep",
    "columns",
    "parse_grid",
    "parse_param",
    "plot_tradeoff",
    "read_sweep_csv",
    "run_one",
    "run_sweep",
    "sample_draw",
    "summarise",
    "write_sweep_csv",
]

FORMAT_VERSION = 2  # 2: diverged_at_s column, errors of diverged rows, seeds with --samples 1
# [s] between rewrites of the CSV while a sweep runs. The whole file is rewritten (temp +
# rename), so a reader or a crash never sees half a row and the rows stay sorted by run
# whatever the completion order; at ~300 bytes a row, 10⁴ rows take milliseconds to write,
# and a hard kill (SIGKILL, power) loses at most this much work. Ctrl-C and errors lose none.
FLUSH_SECONDS = 2.0
DEFAULT_Q0_SPREAD = 0.05  # [rad]
STATUSES = ("ok", "diverged", "failed")
FINISHED = ("ok", "diverged")  # rows a resumed sweep keeps
# The keys of SimulationResult.metrics(), in CSV column order.
METRICS = (
    "task_rmse_m",
    "task_max_error_m",
    "orientation_rmse_rad",
    "orientation_max_error_rad",
    "max_abs_torque_nm",
    "max_abs_commanded_torque_nm",
    "effort_nm2s",
    "effort_minus_gravity_nm2s",
    "time_in_singular_region_s",
    "exit_singular_region_s",
    "min_singularity_measure",
    "diverged",
)
_HEADER_TAG = "# elregion sweep"
# Scenario keys a sweep sets itself, per sample.
_RESERVED = {"seed": "each run's noise seed is drawn from the sweep seed: use --seed N "
                     "(and --samples N for several per setting)"}


# ----------------------------------------------------------------------------- the grid
@dataclass(frozen=True)
class GridParam:
    """One swept parameter.

    Attributes:
        name: As given on the command line (an alias such as ``b_E`` or a dotted key); also
            its CSV column.
        key: The dotted scenario key it sets (``regions.b_external``).
        values: The values in sweep order; numbers are floats (ints for integer fields),
            vectors tuples of floats, in the scenario's units.
    """

    name: str
    key: str
    values: tuple


def _leaf_fields() -> dict[str, dict]:
    """Every settable scenario key (dotted for nested sections) → its field metadata."""
    from elregion.config import leaf_fields

    return leaf_fields()


_NULL_WORDS = ("null", "none")
_INF_WORDS = {"inf": math.inf, "+inf": math.inf, "-inf": -math.inf}


def _number(token: str, where: str) -> float | int:
    text = token.strip()
    low = text.lower()
    if low in _INF_WORDS:
        return _INF_WORDS[low]
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{where}: {token!r} is not a number") from None
    if math.isnan(value):
        raise ConfigError(f"{where}: NaN is not a valid value")
    return value


def _parse_token(token: str, meta: dict, where: str) -> Any:
    """One value of ``--param``, typed by its field's kind (ranges are checked later)."""
    kind = meta["kind"]
    text = token.strip()
    if not text:
        raise ConfigError(f"{where}: empty value (values are separated by single commas)")
    if text.lower() in _NULL_WORDS:
        if meta.get("nullable"):
            return None
        raise ConfigError(f"{where}: null is not allowed here ({meta['doc']})")
    if kind == "float":
        return float(_number(text, where))
    if kind == "int":
        value = _number(text, where)
        return int(value) if float(value).is_integer() else value
    if kind == "bool":
        if text.lower() not in ("true", "false"):
            raise ConfigError(f"{where}: expected true or false, got {token!r}")
        return text.lower() == "true"
    if kind == "str":
        return text
    if kind == "names":
        return tuple(part.strip() for part in text.split(":"))
    if kind in ("vector", "pair"):
        parts = text.split(":")
        values = tuple(float(_number(p, f"{where}[{i}]")) for i, p in enumerate(parts))
        return values if len(parts) > 1 else values[0]
    raise AssertionError(kind)  # pragma: no cover


def parse_param(text: str) -> GridParam:
    """Parse one ``--param NAME=VALUES``.

    VALUES are separated by commas; the components of a vector value by colons
    (``K2=20:10,30:15`` is ``[20, 10]`` then ``[30, 15]``); ``inf``, ``true``/``false``,
    ``null`` and plain words (for string fields) are understood.

    Args:
        text: ``NAME=VALUES``; NAME an alias of :data:`elregion.config.ALIASES` or a dotted
            scenario key.

    Returns:
        The parameter, its values typed by the field (not yet range-checked: a value out of
        range fails its grid point's runs, not the sweep).

    Raises:
        ConfigError: No ``=``, an unknown NAME, a section instead of a key, a key the sweep sets
            itself (``seed``), or VALUES that do not parse.
    """
    name, sep, values_text = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ConfigError(f"--param {text!r}: expected NAME=VALUES, e.g. b_E=0.2,0.26 or "
                          "K2=20:10,30:15")
    leaves = _leaf_fields()
    key = ALIASES.get(name, name)
    if key in _RESERVED:
        raise ConfigError(f"--param {name}: {_RESERVED[key]}")
    if key not in leaves:
        sections = {k.split(".")[0] for k in leaves if "." in k}
        if key in sections:
            raise ConfigError(f"--param {name}: {name!r} is a section; give one of its keys: "
                              + ", ".join(k for k in leaves if k.startswith(f"{key}.")))
        close = difflib.get_close_matches(key, [*ALIASES, *leaves], n=3, cutoff=0.6)
        hint = f"did you mean {' or '.join(close)}? " if close else ""
        raise ConfigError(f"--param {name}: unknown parameter {name!r}; {hint}use an alias "
                          f"({', '.join(ALIASES)}) or a dotted key such as afrbc.gamma, "
                          "plant.noise_q, duration (see elregion/config.py)")
    where = f"--param {name}"
    values = tuple(_parse_token(tok, leaves[key], where) for tok in values_text.split(","))
    return GridParam(name, key, values)


def parse_grid(texts: Sequence[str]) -> tuple[GridParam, ...]:
    """Parse every ``--param``; refuse one scenario key given twice (``K2`` and ``afrbc.K2``).

    Raises:
        ConfigError: As :func:`parse_param`, or a duplicate key.
    """
    grid = tuple(parse_param(t) for t in texts)
    seen: dict[str, str] = {}
    for p in grid:
        if p.key in seen:
            raise ConfigError(f"--param {p.name}: sets {p.key} like --param {seen[p.key]}; "
                              "give each parameter once")
        seen[p.key] = p.name
    return grid


def _json_value(value: Any) -> Any:
    """A value as JSON-able data (tuples as lists, ±inf as strings)."""
    if isinstance(value, (tuple, list)):
        return [_json_value(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


# ----------------------------------------------------------------------------- the definition
@dataclass(frozen=True)
class SweepDefinition:
    """Everything that decides a sweep's rows (not how or where it runs).

    Attributes:
        scenario: The base scenario (config file and preset resolved).
        preset: Name of the preset it came from.
        grid: The swept parameters, in command-line order.
        samples: Runs per grid point, >= 1.
        seed: Sweep seed, from which each sample's noise seed and start offset are drawn
            (:func:`sample_draw`); None: run every setting as configured (its own noise seed
            and q0), allowed with one sample only; with more it is taken as 0.
        q0_spread: Half-width of the uniform start offset per joint [rad] (samples > 1).
    """

    scenario: Scenario
    preset: str
    grid: tuple[GridParam, ...]
    samples: int = 1
    seed: int | None = None
    q0_spread: float = DEFAULT_Q0_SPREAD

    def __post_init__(self) -> None:
        if not self.grid:
            raise ConfigError("a sweep needs at least one --param NAME=VALUES")
        if self.seed is not None and (isinstance(self.seed, bool) or
                                      not isinstance(self.seed, int) or self.seed < 0):
            raise ConfigError(f"seed: expected a whole number >= 0, got {self.seed!r}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or \
                self.samples < 1:
            raise ConfigError(f"samples: expected a whole number >= 1, got {self.samples!r}")
        if self.seed is None and self.samples > 1:
            # Several samples must differ: draw them from seed 0. Stored as 0 so that the
            # sweep with and without an explicit --seed 0 is one sweep (one fingerprint).
            object.__setattr__(self, "seed", 0)
        if not (math.isfinite(self.q0_spread) and self.q0_spread >= 0):
            raise ConfigError(f"q0 spread: expected a finite number >= 0 [rad], got "
                              f"{self.q0_spread!r}")

    @property
    def points(self) -> list[dict[str, Any]]:
        """Overrides of each grid point (``{name: value}``), last parameter fastest."""
        names = [p.name for p in self.grid]
        return [dict(zip(names, combo)) for combo in
                itertools.product(*(p.values for p in self.grid))]

    @property
    def n_runs(self) -> int:
        """Number of runs: grid points × samples."""
        return math.prod(len(p.values) for p in self.grid) * self.samples

    def index(self, point: int, sample: int) -> int:
        """Run index of ``(point, sample)``: the rows' order in the CSV."""
        return point * self.samples + sample

    @property
    def draws(self) -> bool:
        """Whether the runs draw their seed and start (a sweep seed), else run as configured."""
        return self.seed is not None

    def run_seed(self, sample: int) -> int:
        """The noise seed of sample ``sample`` (the scenario's own without a sweep seed)."""
        if self.seed is None:
            return self.scenario.seed
        return sample_draw(self.seed, sample, 0).seed

    def to_dict(self) -> dict:
        """The definition as plain JSON-able data (what the fingerprint hashes)."""
        from elregion import __version__

        return {
            "format": FORMAT_VERSION,
            "elregion": __version__,
            "preset": self.preset,
            "grid": [[p.name, p.key, _json_value(p.values)] for p in self.grid],
            "samples": self.samples,
            "seed": self.seed,
            "q0_spread_rad": self.q0_spread,
            "scenario": scenario_to_dict(self.scenario),
        }

    def fingerprint(self) -> str:
        """16 hex digits of SHA-256 over :meth:`to_dict`: equal definitions, equal prints."""
        text = json.dumps(self.to_dict(), sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# ----------------------------------------------------------------------------- seeds
@dataclass(frozen=True)
class SampleDraw:
    """What sample ``j`` of a sweep draws.

    Attributes:
        seed: Sensor-noise seed of the run (``Scenario.seed``).
        offset: Start offset per joint in units of the spread, uniform in [-1, 1], shape (n,).
    """

    seed: int
    offset: np.ndarray


def sample_draw(sweep_seed: int, sample: int, n_joints: int) -> SampleDraw:
    """The noise seed and start offset of sample ``sample``.

    From ``SeedSequence(sweep_seed, spawn_key=(sample,))``, which equals
    ``SeedSequence(sweep_seed).spawn(N)[sample]`` for any N > sample: a pure function of the
    sweep seed and the sample index. The seed is drawn first, so it does not depend on
    ``n_joints``.

    Args:
        sweep_seed: The sweep's ``--seed`` (>= 0).
        sample: Sample index j >= 0.
        n_joints: Number of joints n.
    """
    rng = np.random.default_rng(np.random.SeedSequence(sweep_seed, spawn_key=(sample,)))
    seed = int(rng.integers(0, 2**31 - 1))
    return SampleDraw(seed, rng.uniform(-1.0, 1.0, size=n_joints))


# ----------------------------------------------------------------------------- one run
@dataclass(frozen=True)
class RunSpec:
    """One run as plain data, for a Dask task (nothing shared with other runs).

    Attributes:
        point, sample: Grid point and sample index.
        scenario: The grid point's scenario as plain data (:func:`scenario_to_dict`).
        preset: Preset name (a label of the result).
        perturb: Draw the seed and start offset (a sweep seed), else run the scenario as is.
        sweep_seed: The sweep seed (unused without ``perturb``).
        q0_spread: Half-width of the start offset [rad].
    """

    point: int
    sample: int
    scenario: dict
    preset: str
    perturb: bool
    sweep_seed: int
    q0_spread: float


def _one_line(e: BaseException) -> str:
    from elregion.exceptions import ElregionError

    text = str(e) if isinstance(e, ElregionError) else f"{type(e).__name__}: {e}"
    return " ".join(text.split())


def _divergence_error(result: Any) -> str:
    """``diverged at t = 0.059 s: <why>`` of a diverged :class:`~elregion.sim.SimulationResult`.

    The result holds no reason, only the run up to the divergence, so the reason is read from
    which of the simulator's two checks can have stopped it: a non-finite torque or state at
    the last logged sample, or else the step after it (a joint speed above
    :data:`elregion.sim.DIVERGENCE_SPEED` or a non-finite state).
    """
    from elregion.sim import DIVERGENCE_SPEED

    at = result.diverged_at
    when = f"at t = {at:.4g} s" if at is not None else "at an unknown time"
    last = [np.asarray(a)[-1] for a in (result.tau_cmd, result.q, result.dq) if len(a)]
    if last and not all(np.all(np.isfinite(a)) for a in last):
        why = "non-finite torque or state"
    else:
        why = (f"a joint speed above {DIVERGENCE_SPEED:g} rad/s or a non-finite state after "
               "the last logged sample")
    return f"diverged {when}: {why}"


def run_one(spec: RunSpec) -> dict:
    """Run one sweep sample (the body of a Dask task); never raises for a bad run.

    The scenario is rebuilt from plain data; with ``perturb``, its seed and q0 are replaced by
    the sample's draw (q0 + spread·offset, clipped to the joint limits), so the run equals
    ``simulate(build(apply_overrides(scenario, {"q0": q0_rad, "seed": seed})))``.

    Returns:
        ``seed``, ``q0_rad`` (list, or None if it failed before), every metric of
        :data:`METRICS`, ``diverged_at_s`` (None unless diverged), ``run_time_s`` (build +
        simulate [s]), ``status`` and ``error`` (empty for ok rows).
    """
    from elregion.assembly import build, load_robot
    from elregion.sim import simulate

    start = time.perf_counter()
    row: dict[str, Any] = {"seed": None, "q0_rad": None, **dict.fromkeys(METRICS),
                           "diverged_at_s": None}
    try:
        scenario = scenario_from_dict(spec.scenario)
        row["seed"] = scenario.seed
        if spec.perturb:
            row["seed"] = sample_draw(spec.sweep_seed, spec.sample, 0).seed
            robot = load_robot(scenario)
            draw = sample_draw(spec.sweep_seed, spec.sample, robot.n)
            if scenario.q0 is None:
                nominal = build(scenario, spec.preset, robot=robot).q0
            else:
                nominal = robot.check_configuration(scenario.q0, "q0")
            q0 = np.clip(nominal + spec.q0_spread * draw.offset, robot.lower, robot.upper)
            scenario = apply_overrides(scenario, {"q0": [float(v) for v in q0],
                                                  "seed": draw.seed})
        setup = build(scenario, spec.preset)
        row["q0_rad"] = [float(v) for v in setup.q0]
        result = simulate(setup)
        metrics = result.metrics()
        row.update({k: metrics.get(k) for k in METRICS})
        if result.diverged:
            row["diverged_at_s"] = result.diverged_at
            row["status"], row["error"] = "diverged", _divergence_error(result)
        else:
            row["status"], row["error"] = "ok", ""
    except Exception as e:  # a failed run is a row, never a crashed sweep
        row.update(dict.fromkeys(METRICS), diverged_at_s=None)
        row["status"], row["error"] = "failed", _one_line(e)
    row["run_time_s"] = time.perf_counter() - start
    return row


# ----------------------------------------------------------------------------- the CSV
def columns(definition: SweepDefinition) -> list[str]:
    """CSV columns: indices, parameters, seed, start, metrics, divergence, time, status, error."""
    return ["point", "sample", *(p.name for p in definition.grid), "seed", "q0_rad",
            *METRICS, "diverged_at_s", "run_time_s", "status", "error"]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back to the same float
    if isinstance(value, (tuple, list)):
        return json.dumps(_json_value(list(value)))
    return str(value)


def _float_cell(text: str) -> float | None:
    return None if text == "" else float(text)


def _parse_row(raw: dict[str, str], definition: SweepDefinition,
               points: list[dict[str, Any]]) -> dict[str, Any] | None:
    """A finished row read back from the CSV, or None if it must be run again."""
    try:
        point, sample = int(raw["point"]), int(raw["sample"])
        if not (0 <= point < len(points) and 0 <= sample < definition.samples):
            return None
        if raw["status"] not in FINISHED:
            return None
        row: dict[str, Any] = {"point": point, "sample": sample, **points[point]}
        if any(raw[name] != _cell(value) for name, value in points[point].items()):
            return None  # edited by hand: run it again
        row["seed"] = int(raw["seed"])
        row["q0_rad"] = [float(v) for v in json.loads(raw["q0_rad"])]
        for key in METRICS:
            row[key] = (raw[key] == "true") if key == "diverged" else _float_cell(raw[key])
        row["diverged_at_s"] = _float_cell(raw["diverged_at_s"])
        row["run_time_s"] = float(raw["run_time_s"])
        row["status"], row["error"] = raw["status"], raw["error"]
    except (KeyError, ValueError, TypeError):
        return None
    return row


def _header_lines(definition: SweepDefinition) -> list[str]:
    grid = " ".join(f"{p.name}={','.join(_cell(v) for v in p.values)}"
                    for p in definition.grid)
    return [
        f"{_HEADER_TAG} v{FORMAT_VERSION}; fingerprint {definition.fingerprint()}; "
        f"{definition.n_runs} runs = {definition.n_runs // definition.samples} settings x "
        f"{definition.samples} samples; "
        f"{'seed as configured' if definition.seed is None else f'seed {definition.seed}'}; "
        "q0 spread "
        f"{definition.q0_spread:g} rad; preset {definition.preset}; {grid}",
        "# definition " + json.dumps(definition.to_dict(), sort_keys=True, allow_nan=False),
    ]


def read_sweep_csv(path: str | os.PathLike[str], definition: SweepDefinition
                   ) -> dict[int, dict[str, Any]]:
    """The finished (``ok``/``diverged``) rows of an existing sweep CSV, by run index.

    Rows that are ``failed``, malformed, out of the grid or whose parameter cells do not match
    their grid point are left out, so that a resumed sweep runs them again.

    Args:
        path: The CSV; a missing file gives no rows.
        definition: The sweep about to run.

    Raises:
        InvalidOutputPath: The file is not an elregion sweep CSV, or belongs to another sweep
            (different fingerprint or columns); it is never overwritten then.
    """
    p = Path(path)
    if not p.exists():
        return {}
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InvalidOutputPath(f"--out {p}: cannot read the existing file: {e}") from e
    lines = text.splitlines(keepends=True)
    first = lines[0] if lines else ""
    if not first.startswith(_HEADER_TAG):
        raise InvalidOutputPath(f"--out {p} exists and is not an elregion sweep CSV; not "
                                "overwriting it (choose another --out or remove it)")
    version = re.search(r" v(\d+);", first)
    if version and int(version.group(1)) != FORMAT_VERSION:
        raise InvalidOutputPath(f"--out {p} is a sweep CSV of format v{version.group(1)} (an "
                                f"older elregion); this one writes v{FORMAT_VERSION} and cannot "
                                "resume it: choose another --out or remove it to start over")
    found = re.search(r"fingerprint ([0-9a-f]+)", first)
    mine = definition.fingerprint()
    if not found or found.group(1) != mine:
        theirs = found.group(1) if found else "none"
        raise InvalidOutputPath(f"--out {p} holds a different sweep (fingerprint {theirs}, this "
                                f"one is {mine}: another config, preset, grid, samples, seed or "
                                "spread); choose another --out or remove it to start over")
    body = [ln for ln in lines if not ln.startswith("#")]
    reader = csv.DictReader(io.StringIO("".join(body)))
    if reader.fieldnames != columns(definition):
        raise InvalidOutputPath(f"--out {p}: its columns are not this sweep's; choose another "
                                "--out or remove it")
    points = definition.points
    rows: dict[int, dict[str, Any]] = {}
    for raw in reader:
        row = _parse_row(raw, definition, points)
        if row is not None:
            rows.setdefault(definition.index(row["point"], row["sample"]), row)
    return rows


def write_sweep_csv(path: str | os.PathLike[str], definition: SweepDefinition,
                    rows: dict[int, dict[str, Any]] | Sequence[dict[str, Any]]) -> None:
    """Write the whole CSV atomically: the header comments, then ``rows`` sorted by run.

    Args:
        path: Destination.
        definition: The sweep (header, fingerprint and columns).
        rows: Rows by run index, or a sequence of rows (with ``point`` and ``sample``).
    """
    items = rows.values() if isinstance(rows, dict) else rows
    ordered = sorted(items, key=lambda r: definition.index(r["point"], r["sample"]))
    cols = columns(definition)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        for line in _header_lines(definition):
            fh.write(line + "\n")
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(cols)
        for row in ordered:
            writer.writerow([_cell(row.get(c)) for c in cols])


# ----------------------------------------------------------------------------- the engine
@dataclass(frozen=True)
class SweepProgress:
    """Where a running sweep is.

    Attributes:
        done: Runs finished so far (kept ones included).
        total: Runs of the sweep.
        counts: Rows per status.
        elapsed_s: Time since the sweep started [s].
        ran: Runs computed by this call so far.
    """

    done: int
    total: int
    counts: dict[str, int]
    elapsed_s: float
    ran: int


@dataclass(frozen=True)
class SweepOutcome:
    """The result of :func:`run_sweep`.

    Attributes:
        rows: Every row known (kept and computed), sorted by run index.
        ran: Run indices computed by this call (a resumed sweep's missing ones), sorted.
        kept: Run indices taken from an existing CSV, sorted.
        total: Runs of the sweep.
        elapsed_s: Wall time [s].
        interrupted: Stopped by Ctrl-C before every run finished.
    """

    rows: list[dict[str, Any]]
    ran: list[int]
    kept: list[int]
    total: int
    elapsed_s: float
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        """Whether every run of the sweep has a row."""
        return len(self.rows) == self.total


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a sweep; the rows finished so far are in the CSV.

    Attributes:
        outcome: What was done (``interrupted`` True).
    """

    def __init__(self, outcome: SweepOutcome) -> None:
        self.outcome = outcome
        super().__init__(f"sweep interrupted after {len(outcome.rows)} of {outcome.total} runs")


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Ignore further Ctrl-C while the CSV is written and the cluster closes (main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread (and the threads and processes it starts) for the block.

    The LocalCluster's worker processes are spawned by threads that inherit this mask, and a
    blocked signal stays blocked across exec: so the workers never see the terminal's Ctrl-C
    (which goes to the whole process group) and cannot die with a KeyboardInterrupt traceback;
    only this process handles it, by closing the cluster. A Ctrl-C during the block is delivered
    when it ends.
    """
    block = getattr(signal, "pthread_sigmask", None)
    if block is None:  # pragma: no cover (Windows)
        yield
        return
    # multiprocessing's resource tracker, when it first starts, unblocks SIGINT in the thread
    # that starts it (the cluster's event loop): start it now, before blocking.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    previous = block(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, previous)


def _start_client(handles: dict[str, Any], workers: int, scheduler: str | None) -> None:
    """Put a client on ``scheduler``, or on a new LocalCluster of ``workers``, in ``handles``.

    They go into ``handles`` as soon as they exist, so that the caller closes them even when
    Ctrl-C arrives as SIGINT is unblocked.
    """
    import logging

    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover
        raise ImportError("elregion sweep needs dask.distributed: pip install "
                          "'dask[distributed]'") from e
    if scheduler:
        try:
            handles["client"] = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise ConfigError(f"--scheduler {scheduler}: cannot connect: {e}") from e
        return
    # Worker-side errors reach the rows (status failed, with the message); the cluster's own
    # log (heartbeats racing the shutdown, ...) would only clutter the terminal.
    with _sigint_blocked():
        handles["cluster"] = LocalCluster(n_workers=workers, threads_per_worker=1,
                                          processes=True, dashboard_address=":0",
                                          silence_logs=logging.CRITICAL)
        handles["client"] = Client(handles["cluster"])


def _check_workers(client: Client, scheduler: str | None) -> None:
    """Fail early if the workers of an existing cluster cannot import elregion."""
    try:
        client.run(_worker_version)
    except Exception as e:  # the workers' ModuleNotFoundError comes back as a bare Exception
        raise ConfigError(f"--scheduler {scheduler}: its workers cannot run elregion "
                          f"({_one_line(e)}); install it there or set PYTHONPATH for them"
                          ) from e


def _worker_version() -> str:
    from elregion import __version__

    return __version__


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def run_sweep(definition: SweepDefinition, out: str | os.PathLike[str] | None = None, *,
              client: Client | None = None, workers: int | None = None,
              scheduler: str | None = None,
              progress: Callable[[SweepProgress], None] | None = None,
              flush_seconds: float = FLUSH_SECONDS) -> SweepOutcome:
    """Run a sweep: one Dask task per run not already in ``out``.

    Args:
        definition: What to run.
        out: The CSV, read first (its finished rows are kept; a CSV of another sweep is
            refused) and rewritten atomically every ``flush_seconds`` and at the end; None:
            no file.
        client: An existing Dask client (left open); else one is made and closed here.
        workers: Worker processes of the LocalCluster made here (default: the usable cores,
            at most the runs to do).
        scheduler: Address of an existing scheduler (``tcp://host:port``) instead of a
            LocalCluster.
        progress: Called after each finished run.
        flush_seconds: Least time between two rewrites of the CSV while running [s].

    Returns:
        The rows, sorted by run index, with what was run and what was kept.

    Raises:
        InvalidOutputPath: ``out`` cannot be written or belongs to another sweep.
        SweepInterrupted: Ctrl-C; the finished rows are in ``out`` and the cluster is closed.
    """
    started = time.monotonic()
    if out is not None:
        check_output_path(out, what="--out")
    rows = read_sweep_csv(out, definition) if out is not None else {}
    kept = sorted(rows)
    points = definition.points
    counts = dict.fromkeys(STATUSES, 0)
    for row in rows.values():
        counts[row["status"]] += 1
    ran: list[int] = []
    todo: list[tuple[int, RunSpec]] = []
    for p, overrides in enumerate(points):
        try:
            point_scenario = scenario_to_dict(apply_overrides(definition.scenario, overrides))
        except ConfigError as e:
            point_scenario, message = None, _one_line(e)
        for s in range(definition.samples):
            idx = definition.index(p, s)
            if idx in rows:
                continue
            if point_scenario is None:  # invalid setting: its rows fail without running
                rows[idx] = {"point": p, "sample": s, **overrides,
                             "seed": definition.run_seed(s),
                             "q0_rad": None, **dict.fromkeys(METRICS),
                             "diverged_at_s": None, "run_time_s": 0.0,
                             "status": "failed", "error": message}
                counts["failed"] += 1
                ran.append(idx)
                continue
            todo.append((idx, RunSpec(p, s, point_scenario, definition.preset,
                                      definition.draws, definition.seed or 0,
                                      definition.q0_spread)))

    def report() -> None:
        if progress is not None:
            progress(SweepProgress(len(rows), definition.n_runs, dict(counts),
                                   time.monotonic() - started, len(ran)))

    def outcome(interrupted: bool = False) -> SweepOutcome:
        return SweepOutcome([rows[i] for i in sorted(rows)], sorted(ran), kept,
                            definition.n_runs, time.monotonic() - started, interrupted)

    written = {"at": time.monotonic(), "n": -1}

    def flush(force: bool = False) -> None:
        if out is None or (not force and time.monotonic() - written["at"] < flush_seconds):
            return
        write_sweep_csv(out, definition, rows)
        written.update(at=time.monotonic(), n=len(rows))

    handles: dict[str, Any] = {}  # the client and cluster made here, closed here
    futures: dict[Any, int] = {}
    interrupted = False
    try:
        report()
        if todo:
            if client is None:
                n = workers or min(_default_workers(), len(todo))
                _start_client(handles, n, scheduler)
                client = handles["client"]
                if scheduler:
                    _check_workers(client, scheduler)
            from distributed import as_completed

            # Fresh keys on every call: a key cancelled by an interrupted call may still be
            # being released by the scheduler when the resumed call submits it again.
            tag = uuid.uuid4().hex[:12]
            for idx, spec in todo:
                fut = client.submit(run_one, spec, key=f"elregion-sweep-{tag}-{idx}", pure=False)
                futures[fut] = idx
            for fut in as_completed(list(futures)):
                idx = futures[fut]
                p, s = divmod(idx, definition.samples)
                try:
                    result = fut.result()
                except (Exception, asyncio.CancelledError) as e:  # a lost worker: still a row
                    result = {"seed": definition.run_seed(s), "q0_rad": None,
                              **dict.fromkeys(METRICS), "diverged_at_s": None,
                              "run_time_s": 0.0, "status": "failed", "error": _one_line(e)}
                rows[idx] = {"point": p, "sample": s, **points[p], **result}
                counts[result["status"]] += 1
                ran.append(idx)
                fut.release()
                flush()
                report()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        # Also on an error: close what was started and keep the rows that are finished.
        with _sigint_deferred():
            _cleanup(futures, client, handles)
            if out is not None and written["n"] != len(rows) and ran:
                flush(force=True)
    if interrupted:
        raise SweepInterrupted(outcome(interrupted=True)) from None
    return outcome()


def _cleanup(futures: dict, client: Client | None, handles: dict[str, Any]) -> None:
    """Cancel what is still pending; close the client and cluster made by :func:`run_sweep`."""
    pending = [f for f in futures if not f.done()]
    if pending and client is not None:
        with contextlib.suppress(Exception):
            client.cancel(pending)
    futures.clear()
    for name in ("client", "cluster"):
        thing = handles.pop(name, None)
        if thing is not None:
            with contextlib.suppress(Exception):
                thing.close()


# ----------------------------------------------------------------------------- summary
@dataclass(frozen=True)
class PointStats:
    """One grid point's runs, averaged over its ``ok`` samples.

    Attributes:
        point: Grid point index.
        values: Its parameter values (``{name: value}``).
        ok, diverged, failed: Its rows per status.
        rmse_m: Mean task RMSE [m] over the ok samples (None without any).
        rmse_std_m: Their standard deviation [m].
        effort_nm2s: Mean effort ∫‖τ‖² dt [N²·m²·s].
        effort_std_nm2s: Its standard deviation [N²·m²·s].
    """

    point: int
    values: dict[str, Any]
    ok: int
    diverged: int
    failed: int
    rmse_m: float | None
    rmse_std_m: float | None
    effort_nm2s: float | None
    effort_std_nm2s: float | None


def _format_value(value: Any) -> str:
    """A value in ``--param`` syntax (vectors with colons)."""
    if isinstance(value, (tuple, list)):
        return ":".join(_format_value(v) for v in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return "null" if value is None else str(value)


def _label(values: dict[str, Any], names: Sequence[str]) -> str:
    return ", ".join(f"{n}={_format_value(values[n])}" for n in names) or "(one setting)"


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep found.

    Attributes:
        points: Statistics of every grid point that has rows, by point index.
        counts: Rows per status.
        total: Runs of the sweep.
        best_rmse: The point with the smallest mean RMSE among ok rows (None: no ok row).
        best_effort: The point with the smallest mean effort among ok rows.
        failures: Distinct failure messages with their row counts, most frequent first.
        varying: Names of the parameters with more than one value (labels use these).
    """

    points: list[PointStats]
    counts: dict[str, int]
    total: int
    best_rmse: PointStats | None
    best_effort: PointStats | None
    failures: list[tuple[str, int]]
    varying: list[str]

    def label(self, stats: PointStats) -> str:
        """``b_E=0.2, mass_error=0`` of a point (its varying parameters)."""
        return _label(stats.values, self.varying)

    def text(self) -> str:
        """The summary as lines for a terminal."""
        c = self.counts
        done = sum(c.values())
        lines = [f"{done} of {self.total} runs: {c['ok']} ok, {c['diverged']} diverged, "
                 f"{c['failed']} failed"]
        for title, best in (("best RMSE  ", self.best_rmse), ("best effort", self.best_effort)):
            if best is None or best.rmse_m is None or best.effort_nm2s is None:
                continue
            n = best.ok + best.diverged + best.failed
            lines.append(f"  {title} {self.label(best)}: RMSE {best.rmse_m * 1e3:.4g} mm, "
                         f"effort {best.effort_nm2s:.4g} N²·m²·s (mean of {best.ok} ok of "
                         f"{n} samples)")
        if self.best_rmse is None:
            lines.append("  no ok run: nothing to rank")
        for message, n in self.failures[:5]:
            lines.append(f"  failed x{n}: {message}")
        if len(self.failures) > 5:
            lines.append(f"  ... {len(self.failures) - 5} more failure messages in the CSV")
        bad = [s for s in self.points if s.diverged]
        if bad:
            lines.append("  diverged in: " + "; ".join(
                f"{self.label(s)} ({s.diverged}x)" for s in bad[:5])
                + (" ..." if len(bad) > 5 else ""))
        return "\n".join(lines)


def summarise(rows: Sequence[dict[str, Any]], definition: SweepDefinition) -> SweepSummary:
    """Per-point means over ok samples, the best points, the status counts.

    A point is ranked only on its ok rows with a finite RMSE and effort; its diverged and
    failed samples are counted and shown, not averaged.
    """
    names = [p.name for p in definition.grid]
    varying = [p.name for p in definition.grid if len(p.values) > 1] or names
    points = definition.points
    by_point: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        by_point.setdefault(int(row["point"]), []).append(row)
    counts = dict.fromkeys(STATUSES, 0)
    failures: dict[str, int] = {}
    stats: list[PointStats] = []
    for p in sorted(by_point):
        group = by_point[p]
        n = {st: sum(r["status"] == st for r in group) for st in STATUSES}
        for st in STATUSES:
            counts[st] += n[st]
        for r in group:
            if r["status"] == "failed":
                failures[r["error"]] = failures.get(r["error"], 0) + 1
        ok = [r for r in group if r["status"] == "ok" and r["task_rmse_m"] is not None
              and r["effort_nm2s"] is not None]
        rmse = np.array([r["task_rmse_m"] for r in ok], dtype=float)
        effort = np.array([r["effort_nm2s"] for r in ok], dtype=float)
        stats.append(PointStats(
            p, points[p], n["ok"], n["diverged"], n["failed"],
            float(rmse.mean()) if ok else None, float(rmse.std()) if ok else None,
            float(effort.mean()) if ok else None, float(effort.std()) if ok else None))
    ranked = [s for s in stats if s.rmse_m is not None]
    best_rmse = min(ranked, key=lambda s: (s.rmse_m, s.point)) if ranked else None
    best_effort = min(ranked, key=lambda s: (s.effort_nm2s, s.point)) if ranked else None
    return SweepSummary(stats, counts, definition.n_runs, best_rmse, best_effort,
                        sorted(failures.items(), key=lambda kv: (-kv[1], kv[0])), varying)


# ----------------------------------------------------------------------------- plot
def plot_tradeoff(summary: SweepSummary, path: str | os.PathLike[str], *,
                  title: str | None = None) -> Path:
    """Draw the error–effort trade-off: one labelled marker per grid point, written atomically.

    x: mean effort ∫‖τ‖² dt [N²·m²·s], y: mean task RMSE [mm], both over the point's ok
    samples, with ±1 standard deviation bars when it has several; the best points by RMSE and
    by effort are ringed.

    Args:
        summary: From :func:`summarise`.
        path: PNG to write.
        title: Figure title (default: the run counts).

    Raises:
        InvalidOutputPath: The folder is missing or not writable.
        ImportError: matplotlib is not installed.
    """
    target = Path(path)
    check_output_path(target, what="--plot")
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover
        raise ImportError("--plot needs matplotlib: pip install 'matplotlib>=3.7'") from e
    ranked = [s for s in summary.points if s.rmse_m is not None]
    fig = Figure(figsize=(7.5, 5.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for s in ranked:
        if s.rmse_m is None or s.effort_nm2s is None:  # pragma: no cover (not ranked)
            continue
        ax.errorbar(s.effort_nm2s, s.rmse_m * 1e3,
                    xerr=s.effort_std_nm2s if s.ok > 1 else None,
                    yerr=(s.rmse_std_m or 0.0) * 1e3 if s.ok > 1 else None,
                    fmt="o", ms=6, capsize=3, color="tab:blue", ecolor="0.6")
        extra = f" ({s.ok}/{s.ok + s.diverged + s.failed} ok)" if s.diverged or s.failed else ""
        ax.annotate(summary.label(s) + extra, (s.effort_nm2s, s.rmse_m * 1e3),
                    textcoords="offset points", xytext=(6, 4), fontsize=7)
    for best, color, name in ((summary.best_rmse, "tab:green", "best RMSE"),
                              (summary.best_effort, "tab:orange", "best effort")):
        if best is not None and best.rmse_m is not None and best.effort_nm2s is not None:
            ax.plot(best.effort_nm2s, best.rmse_m * 1e3, "o", ms=14, mfc="none", mec=color,
                    mew=2, label=name)
    if not ranked:
        ax.text(0.5, 0.5, "no ok run to draw", transform=ax.transAxes, ha="center")
    else:
        ax.legend(loc="best", fontsize=8)
    if any(s.ok > 1 for s in ranked):
        ax.text(0.99, 0.01, "bars: ±1 standard deviation over the ok samples",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.4")
    c = summary.counts
    ax.set_title(title or f"error–effort trade-off: {len(ranked)} settings, {c['ok']} ok, "
                          f"{c['diverged']} diverged, {c['failed']} failed runs", fontsize=10)
    ax.set_xlabel("effort ∫‖τ‖² dt [N²·m²·s] (mean over ok samples)")
    ax.set_ylabel("task RMSE [mm] (mean over ok samples)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png")
    return target


# ----------------------------------------------------------------------------- command line
PARAM_HELP = (
    "a config parameter to sweep, by alias ({aliases}) or dotted key (afrbc.gamma, "
    "plant.noise_q, duration, mass_error, ...). VALUES are separated by commas; the "
    "components of a vector value by colons: K2=20:10,30:15 is [20, 10] then [30, 15] (one "
    "number is one value for every joint). inf, true/false, null and words "
    "(regions.tuning=region,off) are understood. Repeat --param for each parameter: the "
    "grid is their Cartesian product, the last --param varying fastest. A value that fails "
    "validation (b_E=-1) makes that setting's rows 'failed'; an unknown NAME or VALUES that "
    "do not parse are refused before anything runs."
).format(aliases=", ".join(ALIASES))

EPILOG = """\
seeds: with a sweep seed S (--seed S; 0 when --samples N > 1 and no --seed), sample j of
every setting gets the same noise seed and start q0 + uniform(+-q0-spread) per joint
(clipped to the joint limits), drawn from numpy.random.SeedSequence(S, spawn_key=(j,)), i.e.
SeedSequence(S).spawn(N)[j]. So the same S gives the same rows (whatever the workers, and
across an interrupted and resumed sweep), another S other noise and starts, and the settings
are compared on common random numbers. Without --seed, --samples 1 keeps each setting as
configured (the config's own noise seed and q0), so that a row is exactly the run of
`elregion simulate` with that setting; pass --seed to draw it instead.

CSV (--out): two '#' lines (the sweep's fingerprint and definition), then one row per run:
point, sample, the parameters, seed, q0_rad, the metrics of `elregion simulate`,
diverged_at_s (empty unless diverged), run_time_s, status (ok, diverged, failed) and error
(why a run failed or diverged: "diverged at t = 0.25 s: non-finite torque or state").
It is rewritten atomically every few seconds, at the end and on Ctrl-C. Rerunning the same
sweep on an existing CSV keeps its ok and diverged rows and runs the rest; a CSV of another
sweep is refused.

exit codes: 0 done (whatever the rows' status), 2 bad input, 130 interrupted (rerun to resume).

example:
  elregion sweep --param b_E=0.2,0.26,0.3 --param mass_error=0,0.2 --param duration=5 \\
      --samples 4 --out sweep.csv --plot tradeoff.png
"""


def _spread(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [rad], got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0 [rad], got {text!r}")
    return value


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` sub-command to ``subparsers`` (its parser_class is used).

    Returns:
        The sub-command's parser, with ``func=cmd_sweep``.
    """
    from elregion.parsing import whole_number

    p = subparsers.add_parser(
        "sweep", help="run a grid of settings x seeded samples on a Dask cluster",
        description="Run a grid over config parameters times seeded random samples, one Dask "
                    "task per run; write one CSV row per run.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", metavar="FILE",
                   help="scenario file (default: the bundled exoskeleton, configs/exo2dof.yaml)")
    p.add_argument("--preset", metavar="NAME",
                   help="preset of the config file (default: 'default' when it has one)")
    p.add_argument("--param", action="append", required=True, metavar="NAME=VALUES",
                   help=PARAM_HELP)
    p.add_argument("--samples", type=whole_number(1), default=1, metavar="N",
                   help="seeded runs per setting (default: 1)")
    p.add_argument("--seed", type=whole_number(0), default=None, metavar="N",
                   help="sweep seed: each run's noise seed and start offset are drawn from it "
                        "and the run's sample index (see 'seeds' below); same seed, same rows. "
                        "Default: 0 with --samples > 1; with --samples 1 none, each setting "
                        "runs with the config's own seed and q0, as `elregion simulate` does")
    p.add_argument("--q0-spread", type=_spread, default=DEFAULT_Q0_SPREAD, metavar="RAD",
                   help="half-width of the uniform start offset per joint of a drawn run "
                        f"[rad] (default: {DEFAULT_Q0_SPREAD:g}; 0: start exactly at q0)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=whole_number(1), metavar="K",
                       help="worker processes of the local Dask cluster, one thread each "
                            "(default: the usable cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="use an existing Dask cluster (tcp://host:port) whose workers can "
                            "import elregion")
    p.add_argument("--out", required=True, metavar="RESULTS.csv",
                   help="CSV of the rows (an existing CSV of the same sweep is resumed)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="draw RMSE [mm] against effort [N²·m²·s], one marker per setting")
    p.add_argument("--quiet", action="store_true", help="no progress, no summary")
    p.set_defaults(func=cmd_sweep)
    return p


class _Progress:
    """One self-rewriting line on stderr (only when stderr is a terminal)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.shown = False

    def __call__(self, p: SweepProgress) -> None:
        if not self.enabled:
            return
        frac = p.done / max(p.total, 1)
        width = 24
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        todo = p.total - p.done
        rate = p.elapsed_s / p.ran if p.ran else 0.0
        eta = f" (eta {rate * todo:4.0f}s)" if p.ran and todo else ""
        c = p.counts
        sys.stderr.write(f"\rsweep [{bar}] {p.done}/{p.total} runs · ok {c['ok']} · diverged "
                         f"{c['diverged']} · failed {c['failed']} · {p.elapsed_s:5.1f}s{eta} ")
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.shown = False


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``elregion sweep``: check every input, run, write the CSV, summarise, plot.

    Returns:
        0 when every run has a row (whatever its status), 130 after Ctrl-C (the finished
        rows are in the CSV; rerun the same command to resume).

    Raises:
        ElregionError: Bad input (unknown parameter, unparsable value, missing folder, a CSV of
            another sweep), before any run starts.
    """
    check_output_path(args.out, what="--out")
    check_output_path(args.plot, what="--plot")
    if str(args.out) == "-":
        raise InvalidOutputPath("--out: the sweep needs a file (it is rewritten and resumed)")
    grid = parse_grid(args.param)
    scenario, preset = load_scenario(args.config, args.preset)
    definition = SweepDefinition(scenario, preset, grid, samples=args.samples, seed=args.seed,
                                 q0_spread=args.q0_spread)
    read_sweep_csv(args.out, definition)  # refuse another sweep's CSV before starting
    progress = _Progress(not args.quiet)
    try:
        outcome = run_sweep(definition, args.out, workers=args.workers,
                            scheduler=args.scheduler, progress=progress)
    except SweepInterrupted as e:
        progress.close()  # end the progress line before the message
        done = len(e.outcome.rows)
        where = (f"{done} of {e.outcome.total} runs are in {args.out} (rerun the same command "
                 "to resume)" if done else "no run had finished")
        print(f"elregion sweep: interrupted; {where}", file=sys.stderr)
        return 130
    finally:
        progress.close()
    summary = summarise(outcome.rows, definition)
    if not args.quiet:
        kept = f", {len(outcome.kept)} kept from {args.out}" if outcome.kept else ""
        print(f"sweep: {len(outcome.ran)} runs in {outcome.elapsed_s:.1f} s{kept}; rows in "
              f"{args.out}")
        print(summary.text())
    if args.plot:
        plot_tradeoff(summary, args.plot)
        if not args.quiet:
            print(f"plot: {args.plot}")
    return 0
