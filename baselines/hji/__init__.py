"""The feedback game's value on a grid: a symmetry-reduced HJI time-to-capture solver.

The paper's V (:func:`baselines.nash.solve`) is the value of the game in which the evader commits
to a straight line at the start (``docs/paper.md``, closed loop, item 3); this package computes the
value of the game in which *both* players use feedback, by dynamic programming on a grid,
bracketed by an upper and a lower discrete game.

Reduction. The game is invariant under translations, rotations and reflections of the plane, so
its value depends on three numbers: the distance ``rho = |xE - xP| >= r`` and the pursuer's
velocity in the frame whose x-axis is the line of sight, ``(v_par, v_perp)``, mirrored so that
``v_perp >= 0`` (``|v| <= v̄P``). It is also invariant under the scalings of length and time that
keep the bounds' ratio: with lengths in ``v̄P²/āP`` and times in ``v̄P/āP`` the game depends only on
``v̄E/v̄P`` and ``r āP/v̄P²`` (:func:`similarity_key`), so one grid serves every parameter set with
the same two numbers (exact: the dynamics, the capture set and the payoff all scale).

Scheme. Kruzkov-transformed time ``W = 1 - exp(-T)``; one semi-Lagrangian step of length ``h``
from each node, over ``n_thrust`` full-thrust directions of the pursuer and ``n_evader``
full-speed directions of the evader: the pursuer's part is the exact closed-form motion of
:func:`pe_env.dynamics.pursuer_motion` (speed cap and slide along it included), the relative
position moves along the step's chord, capture is tested on that chord (first contact at fraction
``s`` costs ``1 - exp(-s h)``), and the arrival state is reduced again and interpolated
trilinearly (``rho`` on a stretched grid ``rho = r + q (exp(u) - 1)``, ``u`` uniform). Beyond the
outermost node the time grows by the extra distance over ``v̄P - v̄E``. The **upper** game is
``min_a max_w`` (the evader sees the pursuer's control of the step), the **lower** ``max_w min_a``;
their gap is part of the discretisation error, which the refinement study measures
(``docs/hji.md``). The fixed points are computed by Gauss-Seidel sweeps (alternating directions
in ``rho``) until the largest change of ``T`` is below ``tol`` (the fixed point is that of the
contraction, whatever the order).

Public API: :func:`feedback_value` (NumPy only, from a cached grid), :class:`HJIPursuer` and
:class:`HJIEvader` (the scheme's own arg-min / arg-max, NumPy only), :func:`solve_grid` and
:func:`solve_grid_4d` (compiled with numba), :class:`HJIGrid` (save/load),
and the command ``python -m baselines.hji`` (solve, study, compare, cross-check).

Modules: :mod:`~baselines.hji.grid` (the reduction, :class:`HJIGrid`, the shipped grids),
:mod:`~baselines.hji.value` (interpolation, :func:`feedback_value`), :mod:`~baselines.hji.step`
(the scheme's one step), :mod:`~baselines.hji.policies`, :mod:`~baselines.hji.solve`
(:func:`solve_grid`), :mod:`~baselines.hji.solve4d` (the unreduced cross-check),
:mod:`~baselines.hji.reference` (:func:`min_time_to_disk`), :mod:`~baselines.hji.cli` and the numba
kernels ``baselines/hji/_kernels.py``.
"""

from baselines.hji.cli import STUDY_LEVELS, main
from baselines.hji.grid import (
    DATA_DIR,
    HJIGrid,
    cached_grids,
    grid_for,
    grid_range,
    load_grid,
    reduce_states,
    similarity_key,
)
from baselines.hji.policies import HJIEvader, HJIPursuer
from baselines.hji.reference import min_time_to_disk
from baselines.hji.solve import solve_grid
from baselines.hji.solve4d import Grid4D, solve_grid_4d
from baselines.hji.value import FeedbackValue, feedback_value

__all__ = [
    "DATA_DIR",
    "STUDY_LEVELS",
    "FeedbackValue",
    "Grid4D",
    "HJIEvader",
    "HJIGrid",
    "HJIPursuer",
    "cached_grids",
    "feedback_value",
    "grid_for",
    "grid_range",
    "load_grid",
    "main",
    "min_time_to_disk",
    "reduce_states",
    "similarity_key",
    "solve_grid",
    "solve_grid_4d",
]
