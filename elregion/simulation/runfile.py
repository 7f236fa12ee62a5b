"""A run on disk: the NPZ file of ``elregion simulate --out``.

The file holds one array per time series of :class:`~elregion.simulation.loop.SimulationResult`
(rows = the samples the run kept, SI units: ``t``, ``q``, ``dq``, ``q_d``, ``x``, ``x_d``,
``tau``, …), one array ``channel:NAME`` per logged controller channel, and ``meta``: JSON text
with the names, flags, the scenario, each channel's shape, unit and doc, and for a run that kept
one sample in ``log_every`` > 1 the metrics of every sample (``full_rate_metrics``). It is
written atomically and read back by :func:`load_result`, which checks that the arrays fit
together (same number of samples, one column per joint) before anything is drawn from them.
No pickles: ``allow_pickle=False``.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import TYPE_CHECKING, Any

import numpy as np

from elregion.exceptions import ConfigError
from elregion.io import atomic_path

if TYPE_CHECKING:
    from elregion.simulation.loop import SimulationResult

__all__ = ["FORMAT", "load_result", "save_result"]

FORMAT = 4  # 2: controller channels as `channel:NAME`, region radii and bands; 3: joint limits;
# 4: log_every, and the metrics of every sample of a run that kept only some
_SERIES = ("t", "q", "dq", "q_d", "dq_d", "x", "x_d", "p", "p_d", "tau", "tau_cmd", "gravity",
           "s", "rho")
_STATIC = ("torque_limit", "position_axes", "region_radii", "region_bands", "push_bands",
           "base_point")
_CHANNEL = "channel:"
# Format 1 kept AFRBC's signals as arrays of their own.
_V1_CHANNELS = {"coefficients": ("-", "tuned β/η of each region"), "k_p": ("-", "tuned k_p"),
                "k_x": ("-", "tuned k_x of each internal task region"),
                "theta_norm": ("N·m", "‖Θ̂‖ of the fuzzy approximator")}


def save_result(result: SimulationResult, path: str | os.PathLike[str]) -> None:
    """Save a run as NPZ (written atomically); :func:`load_result` reads it back."""
    meta = {
        "format": FORMAT,
        "robot": result.robot, "controller": result.controller, "preset": result.preset,
        "scenario": result.scenario, "joint_names": list(result.joint_names),
        "task_axes": list(result.task_axes), "region_kinds": list(result.region_kinds),
        "region_names": list(result.region_names), "diverged": result.diverged,
        "diverged_at": result.diverged_at, "wall_time": result.wall_time,
        "period": result.period, "engine": result.engine, "log_every": result.log_every,
        "full_rate_metrics": None if result.full_rate_metrics is None else
        dict(result.full_rate_metrics),
        "channels": {name: {"shape": list(c.shape), "unit": c.unit, "doc": c.doc,
                            "labels": list(c.labels)}
                     for name, c in result.channel_info.items()},
    }
    arrays: dict[str, np.ndarray] = {name: getattr(result, name) for name in _SERIES + _STATIC}
    arrays.update({_CHANNEL + name: values for name, values in result.channels.items()})
    if result.orientation_error is not None:
        arrays["orientation_error"] = result.orientation_error
    if result.joint_limit_excess is not None:
        arrays["joint_limit_excess"] = result.joint_limit_excess
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]


def load_result(path: str | os.PathLike[str]) -> SimulationResult:
    """Read a run saved by :func:`save_result` (this format or the previous one).

    Raises:
        ConfigError: The file is missing, is not an elregion run, or its arrays do not fit
            together (a foreign or edited file).
    """
    from elregion.controllers.base import Channel
    from elregion.simulation.loop import SimulationResult

    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if not isinstance(meta, dict):
                raise ValueError("its meta is not a JSON object")
            arrays = {name: np.asarray(data[name]) for name in data.files if name != "meta"}
    except FileNotFoundError:
        raise ConfigError(f"run file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"run file {path} is a folder") from None
    except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        raise ConfigError(f"{path} is not an elregion run (NPZ from `elregion simulate --out`):"
                          f" {_short(e)}") from None
    try:
        channels, info = _channels(meta, arrays, Channel)
        fields = {name: arrays[name] for name in _SERIES + ("torque_limit", "position_axes")}
        fields.update({name: arrays[name] for name in _STATIC if name in arrays})
        result = SimulationResult(
            robot=str(meta["robot"]), controller=str(meta["controller"]),
            preset=str(meta["preset"]), scenario=dict(meta["scenario"]),
            joint_names=tuple(str(n) for n in meta["joint_names"]),
            task_axes=tuple(str(a) for a in meta["task_axes"]),
            region_kinds=tuple(meta["region_kinds"]), region_names=tuple(meta["region_names"]),
            diverged=bool(meta["diverged"]), diverged_at=meta["diverged_at"],
            wall_time=float(meta["wall_time"]), channels=channels, channel_info=info,
            period=None if meta.get("period") is None else float(meta["period"]),
            orientation_error=arrays.get("orientation_error"),
            joint_limit_excess=arrays.get("joint_limit_excess"),
            engine=str(meta.get("engine", "pinocchio")),
            log_every=int(meta.get("log_every", 1)),
            full_rate_metrics=_full_rate_metrics(meta), **fields,
        )
        _check_consistent(result)
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{path} is not a consistent elregion run: {_short(e)}") from None
    return result


def _full_rate_metrics(meta: dict) -> dict | None:
    """The metrics of every sample a thinned run saved (None: the arrays hold every sample)."""
    if int(meta.get("log_every", 1)) < 1:
        raise ValueError(f"log_every is {meta['log_every']}; expected >= 1")
    metrics = meta.get("full_rate_metrics")
    if metrics is None:
        if int(meta.get("log_every", 1)) > 1:
            raise ValueError("a run that kept one sample in several has no full_rate_metrics")
        return None
    if not isinstance(metrics, dict):
        raise ValueError("its full_rate_metrics is not a JSON object")
    return metrics


def _channels(meta: dict, arrays: dict[str, np.ndarray], channel_cls: Any
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    if "channels" in meta:
        info = {name: channel_cls(tuple(int(k) for k in c["shape"]), str(c["unit"]),
                                  str(c["doc"]), tuple(c.get("labels", ())))
                for name, c in meta["channels"].items()}
        channels = {name: arrays[_CHANNEL + name] for name in info}
        return channels, info
    # Format 1: AFRBC's arrays, NaN for other controllers.
    info, channels = {}, {}
    for name, (unit, doc) in _V1_CHANNELS.items():
        values = arrays.get(name)
        if values is not None and np.any(np.isfinite(values)):
            info[name] = channel_cls(values.shape[1:], unit, doc)
            channels[name] = values
    return channels, info


def _check_consistent(r: SimulationResult) -> None:
    """Refuse arrays that do not describe one run (before a plot reads them)."""
    k, n, m = len(r.t), len(r.joint_names), len(r.task_axes)
    if r.t.ndim != 1 or k == 0:
        raise ValueError(f"t has shape {r.t.shape}; expected (k,) with k >= 1")
    expected = {"q": (k, n), "dq": (k, n), "q_d": (k, n), "dq_d": (k, n), "tau": (k, n),
                "tau_cmd": (k, n), "gravity": (k, n), "x": (k, m), "x_d": (k, m), "p": (k, 3),
                "p_d": (k, 3), "s": (k,), "rho": (k, len(r.region_kinds)),
                "torque_limit": (n,)}
    for name, shape in expected.items():
        got = np.shape(getattr(r, name))
        if got != shape:
            raise ValueError(f"{name} has shape {got}; expected {shape}")
    if len(r.region_names) != len(r.region_kinds):
        raise ValueError("region names and kinds differ in number")
    for name, values in r.channels.items():
        shape = (k, *r.channel_info[name].shape)
        if values.shape != shape:
            raise ValueError(f"channel {name} has shape {values.shape}; expected {shape}")
    if r.orientation_error is not None and r.orientation_error.shape != (k,):
        raise ValueError(f"orientation_error has shape {r.orientation_error.shape}")
    if r.joint_limit_excess is not None and r.joint_limit_excess.shape != (k, n):
        raise ValueError(f"joint_limit_excess has shape {r.joint_limit_excess.shape}")
    if not np.all(np.diff(r.t) > 0):
        raise ValueError("t is not increasing")


def _short(e: BaseException, limit: int = 200) -> str:
    text = " ".join(str(e).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"
