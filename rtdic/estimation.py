"""Delay buffers and estimators of the delayed task acceleration ``ẍ(t−h)`` (eq. 18).

The controller runs at sample instants ``t_k = k T`` with ZOH torque. With ``h = d T``
(``d ≥ 1``) the TDE needs ``F_u[k−d]`` and an estimate of ``ẍ`` around ``t_{k−d}``. Both
estimators here form a *velocity sequence* ``u_j`` and return ``(u[k−d+1] − u[k−d]) / T``:

* ``velocity_difference`` (default): ``u_j = ẋ_j = J(q_j) q̇_j`` measured. The estimate is the
  mean acceleration over ``[t_{k−d}, t_{k−d+1}]``, exactly the interval over which
  ``F_u[k−d]`` was held, so input and response are aligned; no extra lag, one sample less.
* ``position_difference``: ``u_j = (x_j ⊖ x_{j−1}) / T`` from measured positions (for
  orientations ``log3(R_j R_{j−1}ᵀ)``), i.e. the central second difference at ``t_{k−d}``;
  for robots without velocity measurement, at the price of a noisier estimate.

Either can be low-pass filtered (``cutoff_hz``: first order, exact ZOH discretisation), which
trades noise for lag. Memory is fixed: ring buffers of ``d + 2`` samples, nothing grows.
"""

from __future__ import annotations

import math

import numpy as np

from rtdic.errors import ParameterError

ESTIMATORS = ("velocity_difference", "position_difference")


class DelayBuffer:
    """A fixed-size ring buffer of vectors; ``ago(i)`` is the sample pushed ``i`` pushes ago.

    Args:
        size: number of samples kept.
        dim: length of each vector.
    """

    def __init__(self, size: int, dim: int):
        self._data = np.zeros((size, dim))
        self._size = size
        self._head = -1
        self.count = 0

    def clear(self) -> None:
        """Forget every sample (the storage is kept)."""
        self._data[:] = 0.0
        self._head = -1
        self.count = 0

    def push(self, value: np.ndarray) -> None:
        """Append one sample, overwriting the oldest."""
        self._head = (self._head + 1) % self._size
        self._data[self._head] = value
        self.count += 1

    def ago(self, i: int) -> np.ndarray:
        """The sample pushed ``i`` pushes before the newest (``ago(0)`` is the newest)."""
        if i >= min(self.count, self._size):
            raise IndexError(f"buffer holds {min(self.count, self._size)} samples, asked for {i}")
        return self._data[(self._head - i) % self._size]

    def has(self, i: int) -> bool:
        """Whether ``ago(i)`` exists."""
        return i < min(self.count, self._size)


class AccelerationEstimator:
    """Estimate of ``ẍ(t − d T)`` from measured task velocities or positions.

    Args:
        kind: ``"velocity_difference"`` or ``"position_difference"``.
        period: control period ``T`` [s].
        delay_steps: ``d``, the TDE delay in periods.
        dim: number of task coordinates.
        cutoff_hz: optional first-order low-pass cutoff [Hz] applied to the estimate.
    """

    def __init__(
        self,
        kind: str,
        period: float,
        delay_steps: int,
        dim: int,
        cutoff_hz: float | None = None,
    ):
        if kind not in ESTIMATORS:
            raise ParameterError(
                f"unknown acceleration estimator {kind!r}; use one of {ESTIMATORS}"
            )
        if cutoff_hz is not None and not cutoff_hz > 0:
            raise ParameterError(f"estimator cutoff must be > 0 Hz, got {cutoff_hz}")
        self.kind = kind
        self.period = period
        self.delay_steps = delay_steps
        self.cutoff_hz = cutoff_hz
        self._beta = 1.0 if cutoff_hz is None else 1.0 - math.exp(-2 * math.pi * cutoff_hz * period)
        self._u = DelayBuffer(delay_steps + 1, dim)
        self._estimate = np.zeros(dim)
        self._filtered = False

    def reset(self) -> None:
        """Forget the history."""
        self._u.clear()
        self._estimate[:] = 0.0
        self._filtered = False

    def push(self, xdot: np.ndarray, dx: np.ndarray | None) -> None:
        """Record the sample of this instant.

        Args:
            xdot: measured task velocity ``J q̇``.
            dx: task displacement since the previous sample (``x_k ⊖ x_{k−1}``), ``None`` at
                the first sample; used by ``position_difference`` only.
        """
        if self.kind == "velocity_difference":
            self._u.push(xdot)
        elif dx is not None:
            self._u.push(dx / self.period)

    @property
    def ready(self) -> bool:
        """Whether enough samples exist for an estimate of ``ẍ(t−h)``."""
        return self._u.has(self.delay_steps)

    def estimate(self) -> np.ndarray:
        """``ẍ(t−h)`` at the newest sample (a view; zero until :attr:`ready`)."""
        if not self.ready:
            return self._estimate
        d = self.delay_steps
        raw = (self._u.ago(d - 1) - self._u.ago(d)) / self.period
        if self._filtered:
            self._estimate += self._beta * (raw - self._estimate)
        else:
            self._estimate[:] = raw
            self._filtered = True
        return self._estimate
