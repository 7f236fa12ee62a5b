"""A run streamed in chunks, its logs thinned: bounded memory, the same run, the same metrics."""

from __future__ import annotations

import dataclasses
import math
import resource
import subprocess
import sys

import numpy as np
import pytest

import elregion.simulation.chunks as chunks
import elregion.simulation.loop as loop
from elregion.exceptions import ConfigError
from elregion.simulation.accumulate import MetricsAccumulator
from elregion.simulation.metrics import METRICS, SETTLING_BAND, metrics_from_arrays, window_start
from elregion.simulation.runfile import load_result, save_result
from tests.conftest import scenario

_SERIES = ("t", "q", "dq", "q_d", "dq_d", "x", "x_d", "p", "p_d", "tau", "tau_cmd", "gravity",
           "s", "rho", "joint_limit_excess")


def _same_metrics(a: dict, b: dict) -> dict:
    """The metrics that differ by more than the last bits (sums taken chunk by chunk)."""
    bad = {}
    for key in METRICS:
        x, y = a[key], b[key]
        if isinstance(x, float) and isinstance(y, float):
            if not math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-15):
                bad[key] = (x, y)
        elif x != y:
            bad[key] = (x, y)
    return bad


@pytest.fixture
def noisy(build):
    """The exoskeleton with noise on q and q̇ and 2 samples of delay: every stream the loop
    carries across a chunk (the noise generator, the delay line, the plant, the law)."""
    return build(scenario(duration=3.0, plant__noise_q=1e-4, plant__noise_dq=1e-3,
                          plant__delay=2))


def test_a_run_in_chunks_is_the_run_of_one_call_bit_for_bit(noisy, monkeypatch) -> None:
    whole = loop.simulate(noisy)
    monkeypatch.setattr(chunks, "CHUNK_SAMPLES", 777)
    parts = loop.simulate(noisy)
    assert parts.log_every == whole.log_every == 1
    for name in _SERIES:
        assert np.array_equal(getattr(parts, name), getattr(whole, name), equal_nan=True), name
    for name, values in whole.channels.items():
        assert np.array_equal(parts.channels[name], values, equal_nan=True), name
    assert parts.metrics() == whole.metrics()


def test_the_noise_drawn_in_chunks_is_the_noise_drawn_at_once(noisy) -> None:
    steps, _, noise_q, noise_dq = loop.loop_inputs(noisy)
    stream = chunks.NoiseStream(noisy.scenario.seed, noisy.scenario.plant.noise_q,
                                noisy.scenario.plant.noise_dq, steps + 1, noisy.robot.n)
    got = [stream.next(k) for k in (1, 999, 1000, steps + 1 - 2000)]
    assert np.array_equal(np.vstack([g[0] for g in got]), noise_q)
    assert np.array_equal(np.vstack([g[1] for g in got]), noise_dq)


def test_a_thinned_run_keeps_every_kth_sample_and_the_metrics_of_all(build,
                                                                      monkeypatch) -> None:
    sc = scenario(duration=3.0, plant__noise_q=1e-4)
    whole = loop.simulate(build(sc))
    monkeypatch.setattr(chunks, "CHUNK_SAMPLES", 500)
    thin = loop.simulate(build(scenario(duration=3.0, plant__noise_q=1e-4, log_every=7)))
    assert thin.log_every == 7 and thin.full_rate_metrics is not None
    k = len(whole.t)
    kept = np.r_[np.arange(0, k, 7), k - 1] if (k - 1) % 7 else np.arange(0, k, 7)
    for name in _SERIES:
        assert np.array_equal(getattr(thin, name), getattr(whole, name)[kept],
                              equal_nan=True), name
    for name, values in whole.channels.items():
        assert np.array_equal(thin.channels[name], values[kept], equal_nan=True), name
    assert _same_metrics(thin.metrics(), whole.metrics()) == {}
    # What the thinned arrays alone would give is not what the run did.
    from_arrays = dataclasses.replace(thin, full_rate_metrics=None).metrics()
    assert from_arrays["torque_rate_nm_s"] != \
        pytest.approx(whole.metrics()["torque_rate_nm_s"], rel=1e-6)


def test_a_thinned_run_file_keeps_its_metrics(build, tmp_path) -> None:
    thin = loop.simulate(build(scenario(duration=1.0, log_every=10)))
    path = tmp_path / "thin.npz"
    save_result(thin, path)
    back = load_result(path)
    assert back.log_every == 10 and len(back.t) == len(thin.t) == 101
    assert back.metrics() == thin.metrics()


def test_a_thinned_run_file_without_its_metrics_is_refused(build, tmp_path) -> None:
    import json

    thin = loop.simulate(build(scenario(duration=0.5, log_every=5)))
    path = tmp_path / "thin.npz"
    save_result(thin, path)
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    meta["full_rate_metrics"] = None
    np.savez(tmp_path / "forged.npz", meta=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(ConfigError, match="no full_rate_metrics"):
        load_result(tmp_path / "forged.npz")


def test_a_long_run_thins_its_logs_to_the_budget(build, monkeypatch) -> None:
    setup = build(scenario(duration=2.0))
    assert loop.log_every(setup) == 1
    monkeypatch.setattr(loop, "LOG_BUDGET_BYTES", loop.run_bytes(setup) / 10)
    every = loop.log_every(setup)
    assert every > 1
    assert loop.simulate(setup).log_every == every


@pytest.mark.parametrize("config", ["exo2dof", "ur5", "panda"])
def test_a_run_at_the_sample_limit_is_estimated_under_1_gb(build, config) -> None:
    from elregion.scenario.params import MAX_SAMPLES

    sc = scenario(config)
    setup = build(sc)
    object.__setattr__(setup, "scenario",
                       dataclasses.replace(sc, duration=(MAX_SAMPLES - 1) * sc.dt))
    assert loop.run_bytes(setup) < 0.6 * 2**30  # and ~150 MB of Python and libraries


def _feed(acc: MetricsAccumulator, arrays: dict, cuts: list[int]) -> None:
    k = len(arrays["t"])
    for lo, hi in zip([0, *cuts], [*cuts, k]):
        acc.add(**{name: None if v is None else v[lo:hi] for name, v in arrays.items()})


@pytest.mark.parametrize("seed", range(6))
def test_the_metrics_in_chunks_are_those_of_one_chunk(seed) -> None:
    """Synthetic runs (regions entered and left, a torque at its limit, Θ̂ settling, a pose
    task, a joint past its limit) cut at random places, one-sample chunks among them."""
    rng = np.random.default_rng(seed)
    k, n, dt = int(rng.integers(20, 3000)), 3, 0.01
    t = np.arange(k) * dt
    limit = np.array([5.0, 8.0, np.inf if seed % 2 else 4.0])
    tau_cmd = rng.normal(scale=3.0, size=(k, n)) + np.sin(t)[:, None]
    tau = np.clip(tau_cmd, -limit, limit)
    rho = np.stack([1.0 + 0.8 * np.sin(0.7 * t + seed), 1.5 + np.cos(2.1 * t)], axis=1)
    theta = (1.0 - np.exp(-t))[:, None, None] * rng.normal(size=(1, 2, 4)) + \
        1e-3 * rng.normal(size=(k, 2, 4))
    arrays = dict(t=t, p=rng.normal(size=(k, 3)), p_d=rng.normal(size=(k, 3)), tau=tau,
                  tau_cmd=tau_cmd, gravity=rng.normal(size=(k, n)), s=rng.random(k), rho=rho,
                  orientation_error=rng.random(k), theta=theta,
                  joint_limit_excess=np.maximum(rng.normal(size=(k, n)) - 2.0, 0.0))
    axes = np.eye(3)[:2]
    period = 1.3 if seed % 3 else None
    one = metrics_from_arrays(position_axes=axes, diverged=False, period=period,
                              torque_limit=limit, **arrays)
    cuts = sorted({int(c) for c in rng.integers(1, k, size=int(rng.integers(1, 12)))})
    cuts = sorted({*cuts, *(c + 1 for c in cuts[:2] if c + 1 < k)})  # one-sample chunks
    acc = MetricsAccumulator(dt=dt, start=window_start(t), position_axes=axes,
                             torque_limit=limit, period=period, settling_band=SETTLING_BAND)
    _feed(acc, arrays, cuts)
    assert _same_metrics(acc.finish(False), one) == {}
    assert one["region_entries"] > 0 and one["torque_alternation"] is not None
    assert one["saturation_fraction"] is None if seed % 2 else one["saturation_fraction"] > 0


def test_the_loop_refuses_a_chunk_out_of_order(build) -> None:
    from elregion.core import arm, load_core

    core = load_core()
    setup = build(scenario(duration=0.01))
    spec = core.LoopSpec()
    spec.steps, spec.q0, spec.dq0 = 10, setup.q0, setup.dq0
    spec.torque_limit = setup.torque_limit
    spec.plant = setup.plant.plant_spec()
    run = core.Loop(setup.controller.core_law(), setup.plant.core_engine(), arm(setup.robot),
                    spec)
    with pytest.raises(ValueError, match="start at sample 0"):
        spec.first = 3
        spec.q_d = np.zeros((2, 2))
        run.run(spec)
    with pytest.raises(ValueError, match="rows"):
        spec.first = 0
        spec.q_d = np.zeros((12, 2))
        run.run(spec)
    with pytest.raises(ValueError, match="check_every"):  # each chunk's constants checked
        spec.q_d = np.zeros((3, 2))
        spec.check_every = 0
        run.run(spec)


@pytest.mark.slow
def test_a_run_at_the_sample_limit_stays_under_1_gb(tmp_path) -> None:
    """10⁷ − 1 samples of the exoskeleton, saved: measured 380 MB of peak RSS, 70 s."""
    out = tmp_path / "long.npz"
    code = subprocess.run([sys.executable, "-m", "elregion", "simulate", "--duration", "9999",
                           "--quiet", "--out", str(out)], capture_output=True, text=True,
                          timeout=600).returncode
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    assert code == 0
    assert peak < 1e9
    result = load_result(out)
    assert result.log_every > 1 and result.metrics()["task_rmse_m"] < 0.005
