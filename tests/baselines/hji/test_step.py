"""The scheme's one step in NumPy (:mod:`baselines.hji.step`) against the numba sweep."""

from __future__ import annotations

import numpy as np

from baselines.hji.grid import time_unit
from baselines.hji.step import step_matrix
from tests.baselines.hji._coarse import TOL, needs_numba


@needs_numba
def test_numpy_step_matches_the_kernel_fixed_point(coarse):
    """The NumPy one-step operator (used by the policies) reproduces the numba sweep's fixed
    point at the nodes: both implement the same scheme."""
    rng = np.random.default_rng(0)
    i = rng.integers(1, coarse.n_rho, 400)
    j = rng.integers(0, 2 * coarse.n_speed + 1, 400)
    k = rng.integers(0, coarse.n_speed + 1, 400)
    rho = coarse.rho_nodes[i]
    vpar = -coarse.params.pursuer_max_speed + coarse.dv * j
    vperp = coarse.dv * k
    for which, pick in (("upper", lambda m: m.max(axis=2).min(axis=1)), ("lower", None)):
        m = step_matrix(coarse, which, rho, vpar, vperp)
        w = m.max(axis=2).min(axis=1) if pick else m.min(axis=1).max(axis=1)
        times = -time_unit(coarse.params) * np.log1p(-w)
        node = getattr(coarse, which)[i, j, k]
        assert np.max(np.abs(times - node)) < 20 * TOL
