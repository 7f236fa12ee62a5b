"""A run streamed through the compiled loop in chunks of samples, its logs thinned.

The compiled loop (``LoopRun`` in ``src/core/loop.cpp``) runs a chunk of samples and goes on
from where it stopped at the next call, bit for bit the run one call would give. The reference
and the noise of each chunk are made just before it, and of its logs only every
``log_every``-th sample (and the run's last) is kept, so a run of any length holds one chunk
and its thinned logs. When ``log_every`` > 1 the metrics are taken from every sample as the
chunks pass (:class:`~elregion.simulation.accumulate.MetricsAccumulator`), not from the
thinned logs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from elregion.plants import Plant
from elregion.simulation.accumulate import MetricsAccumulator, theta_channel
from elregion.simulation.build import Setup
from elregion.trajectories import sample_reference

__all__ = ["CHUNK_SAMPLES", "NoiseStream", "Streamed", "run_chunks"]

CHUNK_SAMPLES = 16_384
"""Samples of one chunk: a run up to this long is one call of the loop."""

_LOGS = ("q", "dq", "x", "p", "tau", "tau_cmd", "gravity", "excess", "s", "rot")
_REFS = ("q_d", "dq_d", "x_d", "p_d")


class NoiseStream:
    """A run's measurement noise, drawn chunk by chunk.

    The numbers are those :func:`elregion.simulation.loop.loop_inputs` draws at once: the q
    noise of every sample first, then the q̇ noise, from one generator seeded with ``seed``.
    """

    def __init__(self, seed: int, noise_q: float, noise_dq: float, rows: int, n: int) -> None:
        self.n, self.scale_q, self.scale_dq = n, noise_q, noise_dq
        self.gen_q = np.random.default_rng(seed) if noise_q else None
        self.gen_dq = None
        if noise_dq:
            gen = np.random.default_rng(seed)
            left = rows if noise_q else 0
            while left:  # past the q noise of every sample, a chunk at a time
                take = min(left, CHUNK_SAMPLES)
                gen.normal(size=(take, n))
                left -= take
            self.gen_dq = gen

    def next(self, rows: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The noise of the next ``rows`` samples [rad], [rad/s] (None without it)."""
        q = None if self.gen_q is None else \
            self.gen_q.normal(scale=self.scale_q, size=(rows, self.n))
        dq = None if self.gen_dq is None else \
            self.gen_dq.normal(scale=self.scale_dq, size=(rows, self.n))
        return q, dq


@dataclass
class Streamed:
    """What :func:`run_chunks` kept: the thinned logs, and the run's end."""

    logs: dict[str, np.ndarray]        # _LOGS, _REFS, "t", "rho": the kept rows
    channels: dict[str, np.ndarray]
    kept: int                          # rows kept
    last: int                          # the run's last sample
    diverged: bool
    diverged_at: float | None
    metrics: dict | None               # of every sample (log_every > 1), else None


def _columns(setup: Setup, n: int, m: int, rot: bool) -> dict[str, tuple[int, ...] | None]:
    r = len(setup.regions)
    return {"q": (n,), "dq": (n,), "x": (m,), "p": (3,), "tau": (n,), "tau_cmd": (n,),
            "gravity": (n,), "excess": (n,), "s": (), "rot": () if rot else None,
            "q_d": (n,), "dq_d": (n,), "x_d": (m,), "p_d": (3,), "t": (), "rho": (r,)}


def run_chunks(setup: Setup, stepper: Plant, steps: int, trajectory: Any, log_every: int,
               spec: Any, core: Any, progress: Callable[[int, int], None] | None
               ) -> Streamed:
    """Run ``setup`` through ``core.Loop`` in chunks of :data:`CHUNK_SAMPLES` samples.

    Args:
        setup: From :func:`elregion.simulation.build.build`.
        stepper: Its plant.
        steps: Control samples after the first.
        trajectory: The reference the controller tracks.
        log_every: Keep the samples k with k % log_every == 0, and the run's last.
        spec: The loop's constants (``core.LoopSpec``: steps, delay, state, plant, ...); its
            arrays are set here, chunk after chunk.
        core: The compiled core (:func:`elregion.core.load_core`).
        progress: Called as ``progress(k, steps)`` every 1000 samples, or None.
    """
    from elregion.core import arm

    sc, robot, controller = setup.scenario, setup.robot, setup.controller
    n, m, dt, rows = robot.n, robot.task.dim, sc.dt, steps + 1
    pose = robot.task.kind == "pose"
    kept_rows = (rows - 1) // log_every + 2  # every log_every-th, and the last
    shapes = _columns(setup, n, m, pose)
    logs = {name: np.full((kept_rows, *shape), np.nan)
            for name, shape in shapes.items() if shape is not None}
    info = controller.channels
    channels = {name: np.full((kept_rows, *ch.shape), np.nan) for name, ch in info.items()}
    acc = None
    if log_every > 1:
        from elregion.simulation.metrics import SETTLING_BAND, window_start

        acc = MetricsAccumulator(dt=dt if rows > 1 else 0.0,
                                 start=window_start(np.array([0.0, steps * dt])),
                                 position_axes=robot.task.position_axes,
                                 torque_limit=setup.torque_limit, period=trajectory.period,
                                 settling_band=SETTLING_BAND)
    noise = NoiseStream(sc.seed, sc.plant.noise_q, sc.plant.noise_dq, rows, n)
    empty = np.zeros((0, n))
    loop = core.Loop(controller.core_law(), stepper.core_engine(), arm(robot), spec, progress)
    kept = 0
    out: dict[str, Any] = {"diverged": False}
    lo = 0
    while lo < rows and not loop.finished:
        hi = min(lo + CHUNK_SAMPLES, rows)
        t = np.arange(lo, hi) * dt
        ref = sample_reference(robot, trajectory, t)
        noise_q, noise_dq = noise.next(hi - lo)
        spec.first = lo
        spec.noise_q = empty if noise_q is None else noise_q
        spec.noise_dq = empty if noise_dq is None else noise_dq
        spec.q_d, spec.dq_d, spec.ddq_d = ref.q_d, ref.dq_d, ref.ddq_d
        spec.p_d, spec.R_d = ref.p_d, ref.R_d.reshape(len(t), 9)
        spec.x_d, spec.dx_d, spec.ddx_d = ref.x_d, ref.dx_d, ref.ddx_d
        out = loop.run(spec)
        done = int(out["last"]) - lo + 1  # rows of this chunk that ran
        part = {name: out[name][:done] for name in _LOGS if not (name == "rot" and not pose)}
        part.update({name: getattr(ref, name)[:done] for name in _REFS})
        part["t"] = t[:done]
        part["rho"] = np.stack([region.rho_of_states(part["q"]) for region in setup.regions],
                               axis=1) if setup.regions else np.zeros((done, 0))
        parts, column = {}, 0
        for name, ch in info.items():  # the loop's columns, channel after channel, flattened
            size = int(np.prod(ch.shape))
            parts[name] = out["channels"][:done, column:column + size].reshape(done, *ch.shape)
            column += size
        if acc is not None:
            theta = theta_channel(parts)
            acc.add(t=part["t"], p=part["p"], p_d=part["p_d"], tau=part["tau"],
                    tau_cmd=part["tau_cmd"], gravity=part["gravity"], s=part["s"],
                    rho=part["rho"], orientation_error=part.get("rot"), theta=theta,
                    joint_limit_excess=part["excess"])
        index = np.arange(lo, lo + done)
        take = np.flatnonzero(index % log_every == 0)
        if loop.finished and (lo + done - 1) % log_every:
            take = np.append(take, done - 1)  # the run's last sample
        for name, values in part.items():
            logs[name][kept:kept + len(take)] = values[take]
        for name, values in parts.items():
            channels[name][kept:kept + len(take)] = values[take]
        kept += len(take)
        lo += done
    last = lo - 1
    diverged = bool(out["diverged"])
    metrics = None if acc is None else acc.finish(diverged)
    return Streamed(logs={k: v[:kept] for k, v in logs.items()},
                    channels={k: v[:kept] for k, v in channels.items()}, kept=kept,
                    last=last, diverged=diverged,
                    diverged_at=float(out["diverged_at"]) if diverged else None,
                    metrics=metrics)


def thinning(rows: int, per_sample: float, budget: float) -> int:
    """The smallest log_every whose kept samples hold at most ``budget`` bytes (at least 1)."""
    return max(1, math.ceil(rows * per_sample / budget))
