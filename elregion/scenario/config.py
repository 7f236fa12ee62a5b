"""Scenarios, loaded and validated from ``configs/*.yaml`` (parameters: :mod:`.params`).

A configuration file holds a base scenario (top-level keys) and named ``presets`` that override
parts of it::

    robot: exo2dof
    duration: 20.0
    presets:
      default: {controller: afrbc, afrbc: {K2: [20, 10]}}
      paper:   {afrbc: {gamma: 0.1}}

The top-level keys are the :class:`Scenario` fields, its sections (``trajectory``, ``plant``,
``regions``, ``task_space``, ``singularities``) and one section per registered controller's
parameters (``afrbc``, ``dls``, ``transpose``, and a user's own, see :mod:`.registry`).
Every key is checked: an unknown key (with the closest valid one), a wrong type, a NaN or a value
out of range raises :class:`~elregion.exceptions.ConfigError` naming the key, the value and what
is valid. Units are SI (rad, m, s, N·m) throughout; each field's unit is in its ``doc``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from elregion.exceptions import ConfigError, short
from elregion.parsing import exact
from elregion.resources import bundled_configs
from elregion.scenario.params import (  # the parameter classes are re-exported for convenience
    INF,
    MAX_SAMPLES,
    AFRBCParams,
    DLSParams,
    PlantParams,
    RegionParams,
    SafetyParams,
    SingularityParams,
    TaskSpaceParams,
    TrajectoryParams,
    TransposeParams,
    field_meta,
    param,
    per_joint,
)

__all__ = [
    "ALIASES",
    "AFRBCParams",
    "DLSParams",
    "PlantParams",
    "RegionParams",
    "SingularityParams",
    "TaskSpaceParams",
    "TrajectoryParams",
    "TransposeParams",
    "per_joint",
    "Scenario",
    "apply_overrides",
    "leaf_fields",
    "load_config",
    "load_scenario",
    "resolve_config",
    "scenario_from_dict",
    "scenario_label",
    "scenario_to_dict",
    "unknown_parameter",
    "validate_scenario",
    "with_label",
]


@dataclass(frozen=True)
class Scenario:
    """Everything one simulation needs.

    The parameters of the controllers are in ``sections`` (section name → dataclass); read one
    as an attribute, ``scenario.afrbc``, or with :meth:`section`.
    """

    robot: str | None = param(None, "str", "bundled or example-robot-data robot name",
                              nullable=True)
    urdf: str | None = param(None, "str", "URDF path (relative paths: to the config file)",
                             nullable=True)
    frame: str | None = param(None, "str", "task frame (null: the tool frame)", nullable=True)
    task: str | None = param(None, "str", "position or pose (null: pose for 6+ joints)",
                             choices=("position", "pose"), nullable=True)
    lock: Any = param([], "names", "joints to lock")
    length: float | None = param(None, "float", "characteristic length L scaling the angular "
                                 "rows of a pose task [m] (null: half the reach)", lo=0,
                                 lo_open=True, nullable=True)
    controller: str = param("afrbc", "str", "a registered controller (elregion.scenario.registry): "
                            "afrbc, region, dls, pinv, transpose, ...")
    duration: float = param(20.0, "float", "run length [s]", lo=0, lo_open=True)
    dt: float = param(0.001, "float", "control period [s]", lo=0, lo_open=True)
    log_every: int | None = param(None, "int", "keep one control sample in this many in the "
                                  "run's logs (arrays, run file, plots) [samples]; the metrics "
                                  "are of every sample whatever it is (null: every sample while "
                                  "the logs fit in 256 MiB, else the fewest that fit, so that a "
                                  "run at the sample limit stays under 1 GB)", lo=1,
                                  nullable=True)
    q0: Any = param(None, "vector", "initial joint positions [rad] (null: q_d(0))",
                    nullable=True)
    dq0: Any = param(None, "vector", "initial joint velocities [rad/s] (null: zero)",
                     nullable=True)
    seed: int = param(0, "int", "seed of the sensor noise", lo=0)
    mass_error: float = param(0.0, "float", "relative mass error of the controller's model [-]",
                              lo=-0.9, hi=10.0)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    plant: PlantParams = field(default_factory=PlantParams)
    regions: RegionParams = field(default_factory=RegionParams)
    task_space: TaskSpaceParams = field(default_factory=TaskSpaceParams)
    singularities: SingularityParams = field(default_factory=SingularityParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    sections: Mapping[str, Any] = field(default_factory=dict)

    def section(self, name: str) -> Any:
        """The parameters of section ``name`` (its defaults if the scenario does not set it).

        Raises:
            ConfigError: No registered controller has such a section.
        """
        if name in self.sections:
            return self.sections[name]
        from elregion.scenario.registry import param_sections

        classes = param_sections()
        if name not in classes:
            raise ConfigError(f"unknown parameter section {short(name)}; sections are: "
                              f"{', '.join([*_NESTED, *classes])}")
        return classes[name]()

    def __getattr__(self, name: str) -> Any:
        # Called only when normal lookup fails: controller sections read as attributes.
        if name.startswith("_") or name == "sections":
            raise AttributeError(name)
        try:
            return self.section(name)
        except ConfigError:
            raise AttributeError(f"'Scenario' object has no attribute {short(name)}") from None


_NESTED: dict[str, type] = {
    "trajectory": TrajectoryParams,
    "plant": PlantParams,
    "regions": RegionParams,
    "task_space": TaskSpaceParams,
    "singularities": SingularityParams,
    "safety": SafetyParams,
}

# Short names accepted by `elregion sweep --param` (and by apply_overrides).
ALIASES = {
    "b_E": "regions.b_external",
    "b_I": "regions.b_internal",
    "N": "regions.N",
    "alpha_s": "regions.alpha_s",
    "beta_max": "regions.beta_max",
    "push_max": "regions.push_max",
    "alpha_x": "task_space.alpha_x",
    "K2": "afrbc.K2",
    "Gamma": "afrbc.gamma",
    "gamma": "afrbc.gamma",
    "Lambda": "afrbc.Lambda",
}



def _sections() -> dict[str, type]:
    """Every section of a scenario: the simulator's and the controllers' parameters."""
    from elregion.scenario.registry import param_sections

    return {**_NESTED, **param_sections()}


def leaf_fields() -> dict[str, dict]:
    """Every settable scenario key (``duration``, dotted ``afrbc.gamma``) → its checks."""
    out: dict[str, dict] = {}
    for f in fields(Scenario):
        if f.name != "sections" and f.name not in _NESTED:
            out[f.name] = field_meta(f)
    for name, cls in _sections().items():
        for g in fields(cls):
            out[f"{name}.{g.name}"] = field_meta(g)
    return out


# ----------------------------------------------------------------------------- validation
def _check_number(value: Any, where: str, meta: dict, integer: bool = False) -> float | int:
    if isinstance(value, str) and value.strip().lower() in ("inf", ".inf", "+inf"):
        value = INF
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "a whole number" if integer else "a number"
        raise ConfigError(f"{where}: expected {kind}, got {short(value)}")
    if isinstance(value, float) and math.isnan(value):
        raise ConfigError(f"{where}: NaN is not a valid value")
    if isinstance(value, float) and math.isinf(value) and not meta.get("inf"):
        raise ConfigError(f"{where}: expected a finite number, got {short(value)}")
    if integer and not isinstance(value, int):
        if not float(value).is_integer():
            raise ConfigError(f"{where}: expected a whole number, got {short(value)}")
        value = int(value)
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        op = ">" if meta.get("lo_open") else ">="
        raise ConfigError(f"{where}: {short(value)} is out of range; expected {op} {lo} "
                          f"({meta['doc']})")
    if hi is not None and value > hi:
        raise ConfigError(f"{where}: {short(value)} is out of range; expected <= {hi}")
    if meta.get("even") and int(value) % 2:
        raise ConfigError(f"{where}: {short(value)} must be even ({meta['doc']})")
    return value


def _check_value(value: Any, where: str, meta: dict) -> Any:
    kind = meta["kind"]
    if value is None:
        if meta.get("nullable"):
            return None
        raise ConfigError(f"{where}: null is not allowed ({meta['doc']})")
    if kind == "float":
        v = _check_number(value, where, meta)
        return float(v)
    if kind == "int":
        return int(_check_number(value, where, meta, integer=True))
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {short(value)}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {short(value)}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{where}: {short(value)} is not valid; expected one of "
                              f"{', '.join(choices)}")
        return value
    if kind == "names":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{where}: expected a list of names, got {short(value)}")
        return tuple(value)
    if kind in ("vector", "pair", "point"):
        if kind == "point" and not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list of coordinates [m], got {short(value)}")
        items = value if isinstance(value, (list, tuple)) else [value]
        if kind == "pair" and (not isinstance(value, (list, tuple)) or len(value) != 2):
            raise ConfigError(f"{where}: expected [lo, hi], got {short(value)}")
        if not items:
            raise ConfigError(f"{where}: expected one or more numbers, got an empty list")
        out = tuple(float(_check_number(v, f"{where}[{i}]", meta)) for i, v in enumerate(items))
        if kind == "pair" and not out[0] < out[1]:
            raise ConfigError(f"{where}: expected lo < hi, got {list(out)}")
        if not isinstance(value, (list, tuple)):
            return out[0]
        return out
    raise AssertionError(kind)  # pragma: no cover


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of keys, got {short(data)}")
    valid = {f.name: f for f in fields(cls) if f.name != "sections"}
    sections = _sections() if cls is Scenario else {}
    kwargs: dict[str, Any] = {}
    own: dict[str, Any] = {}
    for key, value in data.items():
        sub = f"{where}.{key}" if where else str(key)
        if key in sections:
            built = _build(sections[key], value if value is not None else {}, sub)
            if key in _NESTED:
                kwargs[key] = built
            else:
                own[key] = built
        elif key in valid:
            kwargs[key] = _check_value(value, sub, field_meta(valid[key]))
        else:
            names = [*valid, *sections]
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{where or 'scenario'}: unknown key {short(key)}{hint}; valid keys: "
                              f"{', '.join(names)}")
    if cls is Scenario:
        kwargs["sections"] = own
    return cls(**kwargs)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def scenario_from_dict(data: dict, where: str = "") -> Scenario:
    """A validated :class:`Scenario` from a mapping (a preset already merged)."""
    scenario = _build(Scenario, data, where)
    from elregion.scenario.registry import available_controllers

    names = available_controllers()
    if scenario.controller not in names:
        close = difflib.get_close_matches(scenario.controller, names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"{where + '.' if where else ''}controller: {short(scenario.controller)} "
                          f"is not a registered controller{hint}; expected one of "
                          f"{', '.join(names)}")
    samples = scenario.duration / scenario.dt
    if samples > MAX_SAMPLES:
        raise ConfigError(f"{where + ': ' if where else ''}duration / dt = {exact(samples)} "
                          f"control samples; the limit is {MAX_SAMPLES} (shorten the run or "
                          "raise dt)")
    if scenario.dt >= scenario.duration:
        raise ConfigError(f"{where + '.' if where else ''}dt: {scenario.dt} must be smaller "
                          f"than duration {scenario.duration} [s]")
    if scenario.robot and scenario.urdf:
        raise ConfigError(f"{where or 'scenario'}: give robot or urdf, not both")
    return scenario


def resolve_config(path: str | os.PathLike[str]) -> Path:
    """The file a ``--config`` names: a path, or a bundled config by name (``ur5``).

    ``configs/ur5.yaml`` also finds the bundled file from outside the repository, where the
    installed package carries its own copy.

    Raises:
        ConfigError: Neither a file nor a bundled config (the message lists those).
    """
    p = Path(path)
    if p.is_file():
        return p
    bundled = bundled_configs()
    if str(path) in bundled:
        return bundled[str(path)]
    if p.suffix in (".yaml", ".yml") and p.stem in bundled and p.parent.name in ("", "configs"):
        return bundled[p.stem]
    if p.exists():
        raise ConfigError(f"config {p} is not a file")
    raise ConfigError(f"config file not found: {p} (bundled configs, by name: "
                      f"{', '.join(bundled)})")


def load_config(path: str | os.PathLike[str]) -> dict:
    """Read a YAML configuration file (a path or a bundled name); its raw mapping."""
    from elregion.scenario.yaml_reader import read_yaml

    p = resolve_config(path)
    data = read_yaml(p)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {p}: expected a mapping of keys at the top level")
    urdf = data.get("urdf")
    if isinstance(urdf, str) and urdf and not os.path.isabs(urdf):
        data["urdf"] = str((p.parent / urdf).resolve())
    return data


def load_scenario(path: str | os.PathLike[str] | None, preset: str | None = None) -> tuple[
        Scenario, str]:
    """The scenario of ``preset`` (default: ``default`` if the file has it) in a config file.

    With ``path`` None, the bundled ``exo2dof.yaml`` (the reference case) is used.

    Returns:
        The scenario and the name of the preset used (the file's name, such as ``generic``,
        for a file without presets).
    """
    if path is None:
        path = bundled_configs()["exo2dof"]
    raw = load_config(path)
    presets = raw.pop("presets", None) or {}
    if not isinstance(presets, dict):
        raise ConfigError(f"{path}: presets must be a mapping of name to overrides")
    if preset is None:
        preset = "default" if "default" in presets else None
    if preset is not None and preset not in presets:
        raise ConfigError(f"{path}: unknown preset {short(preset)}; presets are: "
                          f"{', '.join(presets) or '(none)'}")
    data = raw
    if preset:
        # A preset may start from another one: `extends: NAME`.
        chain: list[str] = []
        name: str | None = preset
        while name is not None:
            if name in chain:
                raise ConfigError(f"{path}: presets extend each other in a loop: {chain}")
            if name not in presets:
                raise ConfigError(f"{path}: preset {chain[-1]!r} extends unknown preset "
                                  f"{short(name)}; presets are: {', '.join(presets)}")
            body = presets[name] or {}
            if not isinstance(body, dict):
                raise ConfigError(f"{path}: preset {short(name)} must be a mapping of overrides")
            chain.append(name)
            name = body.get("extends")
            if name is not None and not isinstance(name, str):
                raise ConfigError(f"{path}: preset {short(chain[-1])}: extends must be the name "
                                  f"of another preset, got {short(name)}")
        for name in reversed(chain):
            body = {k: v for k, v in (presets[name] or {}).items() if k != "extends"}
            data = _deep_merge(data, body)
    traj = data.get("trajectory")
    if isinstance(traj, dict) and isinstance(traj.get("file"), str) and traj["file"] and \
            not os.path.isabs(traj["file"]):  # a waypoint file: relative to the config file
        data = {**data, "trajectory": {**traj, "file": str(
            (resolve_config(path).parent / traj["file"]).resolve())}}
    where = f"{Path(path).name}" + (f" preset {preset}" if preset else "")
    # The label of what ran: the preset, else the file's name (``generic`` for the scenario of
    # a robot given by --urdf/--robot alone). The scenario carries it (not a field: it is no
    # setting), so that elregion.build labels a run with it, overrides applied or not.
    label = preset or resolve_config(path).stem
    return with_label(scenario_from_dict(data, where), label), label


def with_label(scenario: Scenario, label: str | None) -> Scenario:
    """``scenario`` labelled with the preset it came from (:func:`scenario_label`)."""
    if label is not None:
        object.__setattr__(scenario, "_label", str(label))
    return scenario


def scenario_label(scenario: Scenario, default: str = "custom") -> str:
    """The preset a scenario came from (:func:`load_scenario`, kept by :func:`apply_overrides`).

    ``default`` for one made otherwise (``dataclasses.replace`` drops it).
    """
    return getattr(scenario, "_label", None) or default


def apply_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of ``scenario`` with dotted keys (``afrbc.gamma``) or aliases (``Gamma``) set.

    Values are validated like the file's.
    """
    data = _to_dict(scenario)
    sections = _sections()
    for key, value in overrides.items():
        path = ALIASES.get(key, key).split(".")
        if len(path) == 2 and path[0] in sections and path[0] not in data:
            data[path[0]] = _to_dict(sections[path[0]]())
        node = data
        for depth, part in enumerate(path):
            last = depth == len(path) - 1
            if part not in node or (not last and not isinstance(node[part], dict)):
                raise ConfigError(unknown_parameter(key))
            if not last:
                node = node[part]
        node[path[-1]] = value
    return with_label(scenario_from_dict(data), getattr(scenario, "_label", None))


def unknown_parameter(key: str) -> str:
    """The message for an unknown dotted key or alias, with the closest valid ones."""
    leaves = leaf_fields()
    close = difflib.get_close_matches(key, [*ALIASES, *leaves], n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(close)}? " if close else ""
    return (f"unknown parameter {short(key)}; {hint}use a dotted key such as afrbc.gamma, "
            f"plant.noise_q or duration, or an alias ({', '.join(ALIASES)})")


def _to_dict(obj: Any) -> Any:
    if isinstance(obj, Scenario):
        out = {f.name: _to_dict(getattr(obj, f.name)) for f in fields(obj)
               if f.name != "sections"}
        out.update({k: _to_dict(v) for k, v in obj.sections.items()})
        return out
    if dataclasses.is_dataclass(obj):
        return {f.name: _to_dict(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, tuple):
        return list(obj)
    return obj


def validate_scenario(scenario: Scenario, where: str = "scenario") -> Scenario:
    """``scenario`` checked like a file's (after ``dataclasses.replace``, which checks nothing).

    Raises:
        ConfigError: A value is out of its range or of the wrong kind.
    """
    return scenario_from_dict(_to_dict(scenario), where)


def scenario_to_dict(scenario: Scenario) -> dict:
    """The scenario as plain JSON-able data."""
    data = _to_dict(scenario)

    def clean(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v

    return clean(data)
