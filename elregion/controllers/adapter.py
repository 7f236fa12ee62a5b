"""The Python side of the core's trampoline: a controller written in Python as the loop drives it.

:meth:`elregion.controllers.base.Controller.core_law` wraps any controller that is not built in
in a :class:`LoopAdapter` and hands it to ``elregion._core.PythonLaw``; the core's loop and its
hardware call then call the adapter's :meth:`~LoopAdapter.reset`, :meth:`~LoopAdapter.compute`,
:meth:`~LoopAdapter.advance` and :meth:`~LoopAdapter.try_step`.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from elregion.trajectories import Reference


class Controller(Protocol):
    """What the adapter calls (:class:`elregion.controllers.base.Controller` has it all)."""

    @property
    def channels(self) -> Mapping[str, Any]: ...

    def initial_state(self) -> Any: ...

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, state: Any,
                ref: Reference | None = None) -> Any: ...

    def advance(self, state: Any, out: Any, dt: float) -> Any: ...

__all__ = ["LoopAdapter"]


class LoopAdapter:
    """A controller written in Python as the core's loop drives it (its trampoline's target).

    The loop calls :meth:`reset`, then per sample :meth:`compute` and :meth:`advance`; the
    controller's explicit state and last output are kept here, so one controller may run in
    several loops at once (:meth:`fresh` gives each its own adapter).

    Args:
        controller: The controller (its ``initial_state``, ``compute``, ``advance``).
        weak: Hold it by a weak reference (see :meth:`Controller.core_law`).
    """

    def __init__(self, controller: Controller, *, weak: bool = False) -> None:
        self._weak = weak
        # One of the two: the controller itself, or a weak reference to it.
        self._strong: Controller | None = None if weak else controller
        self._ref: weakref.ReferenceType[Controller] | None = \
            weakref.ref(controller) if weak else None
        self.layout = [(name, tuple(ch.shape)) for name, ch in controller.channels.items()]
        self.columns = sum(math.prod(shape) for _, shape in self.layout)
        self.state: Any = None
        self.out: Any = None  # the controller's last Output

    @property
    def controller(self) -> Controller:
        """The controller this adapter drives."""
        if self._strong is not None:
            return self._strong
        controller = None if self._ref is None else self._ref()
        if controller is None:
            raise ReferenceError("the controller of this hardware call is gone")
        return controller

    def fresh(self) -> LoopAdapter:
        """An adapter of the same controller, in its initial state."""
        return LoopAdapter(self.controller, weak=self._weak)

    def try_step(self, first: bool, dt: float, t: float, q: np.ndarray, dq: np.ndarray,
                 *ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The hardware call's step, kept only if its torque is finite.

        The state advanced by ``dt`` (afresh at the first), the output computed; None and
        nothing changed when the torque is not finite.
        """
        state = self.controller.initial_state() if first or self.out is None else \
            self.controller.advance(self.state, self.out, dt)
        kept_state, kept_out = self.state, self.out
        self.state = state
        try:
            tau, tau_raw, flat = self.compute(t, q, dq, *ref)
        except BaseException:
            self.state, self.out = kept_state, kept_out
            raise
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(tau_raw))):
            self.state, self.out = kept_state, kept_out
            return None
        return tau, tau_raw, flat

    def reset(self) -> None:
        """The controller's initial state."""
        self.state = self.controller.initial_state()
        self.out = None

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray, q_d: np.ndarray,
                dq_d: np.ndarray, ddq_d: np.ndarray, p_d: np.ndarray, R_d: np.ndarray,
                x_d: np.ndarray, dx_d: np.ndarray, ddx_d: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The controller's output at one sample: (τ, τ_raw, its channels flattened)."""
        ref = Reference(float(t), q_d, dq_d, ddq_d, p_d, R_d, x_d, dx_d, ddx_d)
        out = self.controller.compute(float(t), q, dq, self.state, ref)
        self.out = out
        flat = np.full(self.columns, np.nan)
        start = 0
        for name, shape in self.layout:
            size = math.prod(shape)
            if name in out.log:
                flat[start:start + size] = np.broadcast_to(
                    np.asarray(out.log[name], dtype=float), shape).ravel()
            start += size
        return (np.asarray(out.tau, dtype=float), np.asarray(out.tau_raw, dtype=float), flat)

    def advance(self, dt: float) -> None:
        """The state after the last sample, ``dt`` [s] later.

        Raises:
            RuntimeError: No sample was computed since :meth:`reset` (the loop computes one
                before it advances; ``advance`` needs its output).
        """
        if self.out is None:
            raise RuntimeError("advance before compute: no output to advance the state from")
        self.state = self.controller.advance(self.state, self.out, dt)
