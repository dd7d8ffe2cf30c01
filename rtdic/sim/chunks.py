"""The closed loop's exogenous inputs, computed a chunk of samples at a time.

The wall, the disturbance and the reference on the half-step grid of the plant, the reference
velocity and acceleration per sample, and the measured-force noise: vectorised over a chunk of
:data:`rtdic.sim.loop.CHUNK` samples, so that memory is the log plus a constant.
"""

from __future__ import annotations

import numpy as np

from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory


class ChunkInputs:
    """The vectorised inputs of one chunk of samples (wall, disturbance, reference, noise)."""

    def __init__(self, plant: Plant, trajectory: TaskTrajectory, T: float, n_sub: int,
                 n_samples: int, xd_log: np.ndarray, fm_log: np.ndarray):
        self.plant, self.trajectory = plant, trajectory
        self.T, self.n_sub, self.n_samples = T, n_sub, n_samples
        self.xd_log, self.fm_log = xd_log, fm_log
        self.offsets = 0.5 * plant.settings.dt * np.arange(2 * n_sub + 1)
        self.rng = np.random.default_rng(plant.settings.seed)
        self.G: np.ndarray | None = None
        self.RF: np.ndarray | None = None
        self.filled = 0  # log rows of x_d and the noise written so far

    def make(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """``G`` ``(6, rows, 2n+1, m)`` (see :func:`~rtdic.sim.interval.measure`), ``RF``.

        ``RF`` ``(rows, 2, m)`` holds ``ẋ_d, ẍ_d``; the rows are samples ``k0 … k1`` (``k1``
        included when it exists: the last interval measures it).
        """
        plant, traj, task = self.plant, self.trajectory, self.plant.robot.task
        p, m = task.n_position, task.dim
        k_end = min(k1 + 1, self.n_samples)
        t = np.arange(k0, k_end) * self.T
        ts = (t[:, None] + self.offsets[None, :]).ravel()
        rows, stride = k_end - k0, 2 * self.n_sub + 1
        G = np.zeros((6, rows, stride, m))
        loc = plant.environment.location
        if loc is not None:
            xe, xe_dot, _ = loc.sample_many(ts)
            G[0, :, :, :p] = xe.reshape(rows, stride, p)
            G[1, :, :, :p] = xe_dot.reshape(rows, stride, p)
        G[2] = plant.disturbance.many(ts).reshape(rows, stride, m)
        xd, xd_dot, _ = traj.path.sample_many(ts)
        G[3, :, :, :p] = xd.reshape(rows, stride, p)
        G[4, :, :, :p] = xd_dot.reshape(rows, stride, p)
        x, xdot, xddot = traj.sample_many(t)
        RF = np.empty((rows, 2, m))
        RF[:, 0], RF[:, 1] = xdot, xddot
        if self.G is not None and self.RF is not None and k0 > 0:
            # sample k0 was measured with the previous chunk's last row: keep it bit for bit
            G[:, 0], RF[0] = self.G[:, -1], self.RF[-1]
        # rows measured in this chunk, in order: the noise is one sequence of draws
        new = slice(self.filled, k_end)
        self.xd_log[new] = x[self.filled - k0 :]
        noise = self.plant.settings.force_noise_std
        count = k_end - self.filled
        self.fm_log[new] = self.rng.normal(0.0, noise, (count, m)) if noise > 0 else 0.0
        self.filled = k_end
        self.G, self.RF = G, RF
        return G, RF


def reference_rows(trajectory: TaskTrajectory, T: float, n_samples: int,
                   chunk: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x_d, ẋ_d, ẍ_d`` ``(n_samples, m)`` at ``k·T``, sampled as :class:`ChunkInputs` does.

    The same ``sample_many`` calls over the same chunks of samples (a chunk's first row is the
    previous chunk's last), so that a loop outside the simulation (``rtdic drive``) gives its
    controller the references of ``simulate`` bit for bit.
    """
    m = trajectory.task.dim
    X, XD, XDD = np.empty((n_samples, m)), np.empty((n_samples, m)), np.empty((n_samples, m))
    for k0 in range(0, n_samples, chunk):
        k_end = min(k0 + chunk + 1, n_samples)
        x, xd, xdd = trajectory.sample_many(np.arange(k0, k_end) * T)
        start = 0 if k0 == 0 else 1
        X[k0 + start : k_end], XD[k0 + start : k_end] = x[start:], xd[start:]
        XDD[k0 + start : k_end] = xdd[start:]
    return X, XD, XDD
