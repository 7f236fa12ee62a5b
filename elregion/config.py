"""Scenario parameters: frozen dataclasses, loaded and validated from ``configs/*.yaml``.

A configuration file holds a base scenario (top-level keys) and named ``presets`` that override
parts of it::

    robot: exo2dof
    duration: 20.0
    presets:
      default: {controller: afrbc, afrbc: {K2: [20, 10]}}
      paper:   {afrbc: {gamma: 0.1}}

Every key is checked: an unknown key, a wrong type, a NaN or a value out of range raises
:class:`~elregion.exceptions.ConfigError` naming the key, the value and what is valid.
Units are SI (rad, m, s, N·m) throughout; each field's unit is in its ``doc``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from elregion.exceptions import ConfigError
from elregion.resources import bundled_configs

__all__ = [
    "AFRBCParams",
    "per_joint",
    "DLSParams",
    "PlantParams",
    "RegionParams",
    "Scenario",
    "SingularityParams",
    "TaskSpaceParams",
    "TrajectoryParams",
    "TransposeParams",
    "apply_overrides",
    "load_config",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "validate_scenario",
]

INF = math.inf


def _f(default: Any, kind: str, doc: str, *, lo: float | None = None, lo_open: bool = False,
       hi: float | None = None, choices: tuple | None = None, even: bool = False,
       nullable: bool = False) -> Any:
    meta = {"kind": kind, "doc": doc, "lo": lo, "lo_open": lo_open, "hi": hi,
            "choices": choices, "even": even, "nullable": nullable}
    if isinstance(default, list):
        default = tuple(default)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class RegionParams:
    """Joint-space singular regions and their potential, eqs. (9)–(12), (15), (27)."""

    b_external: float = _f(math.pi / 12, "float", "radius b_E of external regions [rad]", lo=0,
                           lo_open=True)
    b_internal: float = _f(math.pi / 12, "float", "radius b_I of internal regions [rad]", lo=0,
                           lo_open=True)
    N: int = _f(2, "int", "even order N >= 2 of the potentials", lo=2, even=True)
    alpha_s: float = _f(2.0, "float", "alpha_s of eq. (15) [-] (paper: 0.25)", lo=0,
                        lo_open=True)
    normalized: bool = _f(True, "bool", "f = b²/d² − 1 (true) or the paper's 1/d² − 1/b² (false)")
    push_max: float = _f(6.0, "float", "cap on each region's push |Δε_q| [rad/s] (inf: none)",
                         lo=0, lo_open=True)
    push_margin: float = _f(0.05, "float", "the push acts out to (1 + margin)·b, so that an arm "
                            "pulled towards a target inside a region settles outside it rather "
                            "than on its boundary [-]", lo=0, hi=2.0)
    side_band: float = _f(0.01, "float", "closer than ρ = side_band to a singular set the push "
                          "keeps the side it pointed to at the previous sample, so that "
                          "measurement noise (ρ ≈ 4e-4 for 1e-4 rad on the Panda) cannot flip it "
                          "at the set (0: always re-read) [-]",
                          lo=0, hi=1.0)
    tuning: str = _f("region", "str", "fuzzy tuning of beta/eta: off, tables (Tables I/II on "
                     "q_j and its rate), region (normalised distance and approach rate)",
                     choices=("off", "tables", "region"))
    beta: float = _f(10.0, "float", "beta when tuning is off [-]", lo=0, lo_open=True)
    eta: float = _f(10.0, "float", "eta when tuning is off [-]", lo=0, lo_open=True)
    beta_max: float = _f(10.0, "float", "largest beta/eta of the fuzzy tuner [-]", lo=0,
                         lo_open=True)
    rate_scale: float = _f(1.0, "float", "approach rate that counts as high [rad/s]", lo=0,
                           lo_open=True)


@dataclass(frozen=True)
class TaskSpaceParams:
    """Task-space potentials, eqs. (16)–(22), (28)–(30)."""

    alpha_x: float = _f(20.0, "float", "alpha_x of eq. (22) [-] (paper: 0.2)", lo=0,
                        lo_open=True)
    radius: float = _f(1.0, "float", "tracking-region radius x_b − x_d [m]", lo=0, lo_open=True)
    Ne: int = _f(2, "int", "even order of the tracking-region function (16)", lo=2, even=True)
    pull_max: float = _f(3.0, "float", "cap on the joint-space task pull |Jᵀ Δε_x| [rad/s] "
                         "(inf: none): a large error must not ask for a runaway speed", lo=0,
                         lo_open=True)
    k_p: float = _f(10.0, "float", "k_p when its tuning is off [-]", lo=0, lo_open=True)
    k_x: float = _f(10.0, "float", "k_x when its tuning is off [-]", lo=0, lo_open=True)
    tune_kp: bool = _f(True, "bool", "fuzzy tuning of k_p (designed table)")
    tune_kx: bool = _f(True, "bool", "fuzzy tuning of k_x (designed table)")
    internal_margin: float = _f(0.03, "float", "radius a of an internal task region beyond the "
                                "set's image [m]", lo=0)
    transition: float = _f(0.04, "float", "width a_r − a of the transition region [m]", lo=0,
                           lo_open=True)
    Ni: int = _f(2, "int", "even order of the internal-region functions (18)–(19)", lo=2,
                 even=True)
    internal_regions: bool = _f(True, "bool", "use task-space regions of internal sets")
    printed: bool = _f(False, "bool", "use (22) and (29) exactly as printed")


@dataclass(frozen=True)
class AFRBCParams:
    """The adaptive fuzzy-region-based controller, eqs. (33), (42), (43)."""

    K2: Any = _f(None, "vector", "gain K2 of (42) [N·m·s/rad], one value or one per joint "
                 "(paper: [1.5, 1.2]; null: the inertia-weighted K2(q) = K2_bandwidth · M̂(q))",
                 lo=0, nullable=True)
    K2_bandwidth: float = _f(40.0, "float", "κ of K2(q) = κ M̂(q) when K2 is null [1/s]", lo=0,
                             lo_open=True)
    Lambda: Any = _f(None, "vector", "robust gain Λ = diag(w_M) of (42) [N·m] (null: 0 with "
                     "the inertia-weighted K2, else half of K2 times the boundary layer)", lo=0,
                     nullable=True)
    boundary_layer: float = _f(0.05, "float", "boundary layer of Λ sat(z2/φ) [rad/s] "
                               "(0: the paper's sgn)", lo=0)
    gamma: Any = _f(None, "vector", "adaptation gain Γ of (43), one value or one per joint [-] "
                    "(paper: 0.1; null: Γ_j = gamma_inertia · M̂_jj(q_home))", lo=0,
                    nullable=True)
    gamma_inertia: float = _f(200.0, "float", "Γ_j per unit of joint inertia when gamma is null "
                              "[1/(kg·m²)]: one Γ for every joint adapts a light wrist hundreds "
                              "of times faster than a shoulder", lo=0)
    theta_max: float = _f(50.0, "float", "bound on every |Θ̂ entry| [N·m] (inf: unprotected)",
                          lo=0, lo_open=True)
    alpha1: str = _f("resolved", "str", "virtual control: min_norm (eq. 33 read as the "
                     "minimum-norm solution), simple (q̇_d − A1), projected (closest to q̇_d), "
                     "resolved (closest to the damped resolved rate J#ẋ_d)",
                     choices=("min_norm", "simple", "projected", "resolved"))
    ff_sigma_threshold: float = _f(0.05, "float", "resolved: σ_min below which J# is damped [m]",
                                   lo=0, lo_open=True)
    ff_lambda_max: float = _f(0.05, "float", "resolved: largest damping of J# [m]", lo=0)
    alpha1_eps: float = _f(0.1, "float", "regularisation ε of (33) [(rad/s)²]: the correction "
                           "is damped where |A1| < √ε, where it is ill-conditioned", lo=0,
                           lo_open=True)
    feedforward: str = _f("nominal_fuzzy", "str", "fuzzy (the paper's approximator alone), "
                          "nominal_fuzzy (Pinocchio's nominal model + fuzzy residual), nominal",
                          choices=("fuzzy", "nominal_fuzzy", "nominal"))
    approximator: str = _f("per_joint", "str", "full (one basis over all inputs, p^m rules) or "
                           "per_joint (one basis per joint over its own inputs)",
                           choices=("full", "per_joint"))
    inputs: str = _f("q", "str", "approximator inputs: q or q_dq", choices=("q", "q_dq"))
    sets: int = _f(6, "int", "Gaussian sets per approximator input", lo=2)
    q_range: Any = _f(None, "pair", "[lo, hi] of the q sets [rad] (null: the trajectory's span "
                      "± 0.3 rad)", nullable=True)
    dq_range: Any = _f([-1.0, 1.0], "pair", "[lo, hi] of the q̇ sets [rad/s]")
    basis_sigma: float | None = _f(None, "float", "Gaussian width of the sets (null: spacing)",
                                   lo=0, lo_open=True, nullable=True)
    alpha_dot: str = _f("filtered", "str", "α̇1 for the nominal feedforward: filtered "
                        "(differentiated α1, low-passed) or reference (q̈_d)",
                        choices=("filtered", "reference"))
    alpha_dot_filter: float = _f(0.01, "float", "time constant of the α̇1 filter [s]", lo=0)
    tuning_filter: float = _f(0.02, "float", "time constant of a low-pass on the tuned β/η, "
                              "k_p, k_x [s] (0: none). They depend on velocities, so unfiltered "
                              "they close a fast, high-gain velocity loop that chatters at 1 kHz",
                              lo=0)
    external_push: str = _f("null_space", "str", "redundant robots: the push of an external "
                            "region acts in the task's null space like the internal regions' "
                            "(null_space), or in the full joint space (full: it may then move "
                            "the tool, giving up some tracking). The one region of a robot's "
                            "coupled sets counts as external if any of them is",
                            choices=("null_space", "full"))
    posture_gain: float = _f(2.0, "float", "null-space posture gain of redundant robots [1/s]",
                             lo=0)
    null_damping: float = _f(0.01, "float", "damping of the null-space projector [m]", lo=0,
                             lo_open=True)


@dataclass(frozen=True)
class DLSParams:
    """Task-space computed torque with a (damped) inverse Jacobian: dls and pinv baselines."""

    kp: float = _f(100.0, "float", "task stiffness per unit mass [1/s²]", lo=0)
    kd: float = _f(20.0, "float", "task damping per unit mass [1/s]", lo=0)
    sigma_threshold: float = _f(0.05, "float", "σ_min below which damping starts [m] "
                                "(Nakamura/Chiaverini variable damping)", lo=0, lo_open=True)
    lambda_max: float = _f(0.05, "float", "largest damping λ [m]", lo=0)
    posture_gain: float = _f(10.0, "float", "null-space posture stiffness [1/s²]", lo=0)
    joint_damping: float = _f(5.0, "float", "null-space joint damping [1/s]", lo=0)


@dataclass(frozen=True)
class TransposeParams:
    """Jacobian-transpose PD with gravity compensation."""

    kp: float = _f(2000.0, "float", "task stiffness [N/m]", lo=0)
    kd: float = _f(60.0, "float", "task damping [N·s/m]", lo=0)
    joint_damping: float = _f(1.0, "float", "joint damping [N·m·s/rad]", lo=0)


@dataclass(frozen=True)
class PlantParams:
    """What the controller does not see: friction, disturbance, sensor noise, torque limits."""

    viscous: Any = _f(0.0, "vector", "viscous friction [N·m·s/rad]", lo=0)
    coulomb: Any = _f(0.0, "vector", "Coulomb friction [N·m]", lo=0)
    coulomb_speed: float = _f(0.01, "float", "speed of the smooth Coulomb law tanh(q̇/v) "
                              "[rad/s]", lo=0, lo_open=True)
    tau_ext: Any = _f(0.0, "vector", "external torque τ_e [N·m], constant", nullable=False)
    tau_ext_window: Any = _f(None, "pair", "[t0, t1] when τ_e acts [s] (null: always)",
                             nullable=True)
    noise_q: float = _f(0.0, "float", "std of position noise [rad]", lo=0)
    noise_dq: float = _f(0.0, "float", "std of velocity noise [rad/s]", lo=0)
    torque_limit: Any = _f(None, "vector", "torque limits [N·m] (null: the URDF effort)",
                           lo=0, lo_open=True, nullable=True)
    substeps: int = _f(1, "int", "RK4 steps per control period", lo=1)


@dataclass(frozen=True)
class TrajectoryParams:
    """Desired joint trajectory q_d(t); x_d = FK(q_d), as the paper's (51)."""

    kind: str = _f("sinusoid", "str", "paper51 (eq. 51), sinusoid or hold",
                   choices=("paper51", "sinusoid", "hold"))
    center: Any = _f(None, "vector", "centre of the sinusoid [rad] (null: q_home)",
                     nullable=True)
    amplitude: Any = _f(0.3, "vector", "amplitude [rad]")
    frequency: Any = _f(0.1, "vector", "frequency [Hz]", lo=0)
    phase: Any = _f(0.0, "vector", "phase [rad]")


@dataclass(frozen=True)
class SingularityParams:
    """Discovery of the singular sets."""

    measure: str | None = _f(None, "str", "abs_det, sigma_min or manipulability (null: auto)",
                             choices=("abs_det", "sigma_min", "manipulability"), nullable=True)
    samples: int | None = _f(None, "int", "random starts (null: 48 per joint)", lo=1,
                             nullable=True)
    seed: int = _f(0, "int", "seed of the starts")


@dataclass(frozen=True)
class Scenario:
    """Everything one simulation needs."""

    robot: str | None = _f(None, "str", "bundled or example-robot-data robot name", nullable=True)
    urdf: str | None = _f(None, "str", "URDF path (relative paths: to the config file)",
                          nullable=True)
    frame: str | None = _f(None, "str", "task frame (null: the tool frame)", nullable=True)
    task: str | None = _f(None, "str", "position or pose (null: pose for 6+ joints)",
                          choices=("position", "pose"), nullable=True)
    lock: Any = _f([], "names", "joints to lock")
    length: float | None = _f(None, "float", "characteristic length L scaling the angular rows "
                              "of a pose task [m] (null: half the reach)", lo=0, lo_open=True,
                              nullable=True)
    controller: str = _f("afrbc", "str", "afrbc, region, dls, pinv or transpose",
                         choices=("afrbc", "region", "dls", "pinv", "transpose"))
    duration: float = _f(20.0, "float", "run length [s]", lo=0, lo_open=True)
    dt: float = _f(0.001, "float", "control period [s]", lo=0, lo_open=True)
    q0: Any = _f(None, "vector", "initial joint positions [rad] (null: q_d(0))", nullable=True)
    dq0: Any = _f(None, "vector", "initial joint velocities [rad/s] (null: zero)", nullable=True)
    seed: int = _f(0, "int", "seed of the sensor noise")
    mass_error: float = _f(0.0, "float", "relative mass error of the controller's model [-]",
                           lo=-0.9, hi=10.0)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    plant: PlantParams = field(default_factory=PlantParams)
    regions: RegionParams = field(default_factory=RegionParams)
    task_space: TaskSpaceParams = field(default_factory=TaskSpaceParams)
    afrbc: AFRBCParams = field(default_factory=AFRBCParams)
    dls: DLSParams = field(default_factory=DLSParams)
    transpose: TransposeParams = field(default_factory=TransposeParams)
    singularities: SingularityParams = field(default_factory=SingularityParams)


_NESTED = {
    "trajectory": TrajectoryParams,
    "plant": PlantParams,
    "regions": RegionParams,
    "task_space": TaskSpaceParams,
    "afrbc": AFRBCParams,
    "dls": DLSParams,
    "transpose": TransposeParams,
    "singularities": SingularityParams,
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


def per_joint(value: Any, n: int, name: str) -> Any:
    """One value, or one per joint, as an array of shape (n,).

    Raises:
        InvalidParameter: ``value`` has neither one nor n entries.
    """
    import numpy as np

    from elregion.exceptions import InvalidParameter

    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise InvalidParameter(name, arr.tolist(), f"one value or {n} values (one per joint)")
    return arr


# ----------------------------------------------------------------------------- validation
def _check_number(value: Any, where: str, meta: dict, integer: bool = False) -> float | int:
    if isinstance(value, str) and value.strip().lower() in ("inf", ".inf", "+inf"):
        value = INF
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "a whole number" if integer else "a number"
        raise ConfigError(f"{where}: expected {kind}, got {value!r}")
    if integer and not isinstance(value, int):
        if not float(value).is_integer():
            raise ConfigError(f"{where}: expected a whole number, got {value!r}")
        value = int(value)
    if isinstance(value, float) and math.isnan(value):
        raise ConfigError(f"{where}: NaN is not a valid value")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        op = ">" if meta.get("lo_open") else ">="
        raise ConfigError(f"{where}: {value!r} is out of range; expected {op} {lo} "
                          f"({meta['doc']})")
    if hi is not None and value > hi:
        raise ConfigError(f"{where}: {value!r} is out of range; expected <= {hi}")
    if meta.get("even") and int(value) % 2:
        raise ConfigError(f"{where}: {value!r} must be even ({meta['doc']})")
    if not integer and value in (INF, -INF) and lo is None:
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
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
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{where}: {value!r} is not valid; expected one of "
                              f"{', '.join(choices)}")
        return value
    if kind == "names":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{where}: expected a list of names, got {value!r}")
        return tuple(value)
    if kind in ("vector", "pair"):
        items = value if isinstance(value, (list, tuple)) else [value]
        if kind == "pair" and (not isinstance(value, (list, tuple)) or len(value) != 2):
            raise ConfigError(f"{where}: expected [lo, hi], got {value!r}")
        if not items:
            raise ConfigError(f"{where}: expected one or more numbers, got an empty list")
        out = tuple(float(_check_number(v, f"{where}[{i}]", meta)) for i, v in enumerate(items))
        if kind == "pair" and not out[0] < out[1]:
            raise ConfigError(f"{where}: expected lo < hi, got {list(out)}")
        if not isinstance(value, (list, tuple)):
            return out[0]
        return out
    raise AssertionError(kind)  # pragma: no cover


def _build(cls: type, data: dict, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of keys, got {data!r}")
    valid = {f.name: f for f in fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key not in valid:
            raise ConfigError(f"{where}: unknown key {key!r}; valid keys: {', '.join(valid)}")
        sub = f"{where}.{key}" if where else key
        if key in _NESTED and cls is Scenario:
            kwargs[key] = _build(_NESTED[key], value if value is not None else {}, sub)
        else:
            kwargs[key] = _check_value(value, sub, dict(valid[key].metadata))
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
    if scenario.dt >= scenario.duration:
        raise ConfigError(f"{where + '.' if where else ''}dt: {scenario.dt} must be smaller "
                          f"than duration {scenario.duration} [s]")
    if scenario.robot and scenario.urdf:
        raise ConfigError(f"{where or 'scenario'}: give robot or urdf, not both")
    return scenario


def load_config(path: str | os.PathLike[str]) -> dict:
    """Read a YAML configuration file; return its raw mapping (with ``presets``)."""
    import yaml

    p = Path(path)
    if not p.is_file():
        hint = ", ".join(str(v) for v in bundled_configs().values())
        raise ConfigError(f"config file not found: {p} (bundled configs: {hint})")
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read config file {p}: {e}") from e
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"malformed YAML in {p}{at}: {getattr(e, 'problem', e)}") from e
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {p}: expected a mapping of keys at the top level")
    if data.get("urdf"):
        data["urdf"] = str((p.parent / data["urdf"]).resolve()) if not os.path.isabs(
            data["urdf"]) else data["urdf"]
    return data


def load_scenario(path: str | os.PathLike[str] | None, preset: str | None = None) -> tuple[
        Scenario, str]:
    """The scenario of ``preset`` (default: ``default`` if the file has it) in a config file.

    With ``path`` None, the bundled ``exo2dof.yaml`` (the reference case) is used.

    Returns:
        The scenario and the name of the preset used (``"base"`` for the top level alone).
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
        raise ConfigError(f"{path}: unknown preset {preset!r}; presets are: "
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
                                  f"{name!r}; presets are: {', '.join(presets)}")
            body = presets[name] or {}
            if not isinstance(body, dict):
                raise ConfigError(f"{path}: preset {name!r} must be a mapping of overrides")
            chain.append(name)
            name = body.get("extends")
        for name in reversed(chain):
            body = {k: v for k, v in (presets[name] or {}).items() if k != "extends"}
            data = _deep_merge(data, body)
    where = f"{Path(path).name}" + (f" preset {preset}" if preset else "")
    return scenario_from_dict(data, where), preset or "base"


def apply_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of ``scenario`` with dotted keys (``afrbc.gamma``) or aliases (``Gamma``) set.

    Values are validated like the file's.
    """
    data = _to_dict(scenario)
    for key, value in overrides.items():
        path = ALIASES.get(key, key).split(".")
        node = data
        for part in path[:-1]:
            if part not in node or not isinstance(node[part], dict):
                raise ConfigError(f"unknown parameter {key!r}; use a top-level key, a dotted "
                                  f"key such as afrbc.gamma, or one of {', '.join(ALIASES)}")
            node = node[part]
        if path[-1] not in node:
            raise ConfigError(f"unknown parameter {key!r}; valid here: {', '.join(node)}")
        node[path[-1]] = value
    return scenario_from_dict(data)


def _to_dict(obj: Any) -> Any:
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
