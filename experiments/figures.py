"""Figures of the feedback game that are not tied to one experiment.

Usage::

    python -m experiments.figures guarantee --out docs/figures/guarantee.png

* ``guarantee``: the capture guarantee of :mod:`baselines.guarantee` for ``GameParams()``'s
  bounds (:func:`save_guarantee_figure`).

Table I's figures are ``python -m experiments.table1 --figures DIR``, the side-step figure
``python -m experiments.closed_loop --figure PATH``, the training curves
``python -m training.curves``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from baselines.guarantee import guaranteed_capture_time, side_step_radius
from pe_env.params import GameParams

__all__ = ["main", "save_guarantee_figure"]


def save_guarantee_figure(
    path: str, params: GameParams, radii: tuple[float, ...] = (0.1, 0.15)
) -> str:
    """A PNG: ``R(τ)`` for several radii (left: where it dips below zero the guarantee stops),
    and for each radius in ``radii`` the guaranteed time over distance and pursuer speed toward
    the evader (blank: no guarantee)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, e, vmax = params.pursuer_max_accel, params.evader_max_speed, params.pursuer_max_speed
    side = side_step_radius(params)
    fig, axes = plt.subplots(1, 1 + len(radii), figsize=(4.2 * (1 + len(radii)), 3.6))
    tau = np.linspace(0.0, 2.5 * e / a, 400)
    for r in sorted({*radii, side, 0.0}):
        axes[0].plot(tau, r - e * tau + 0.5 * a * tau * tau, label=f"r = {r:.3g}")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].set(xlabel="time-to-go τ (s)", ylabel="R(τ) (m)", title="R(τ) = r − v̄E τ + āP τ²/2")
    axes[0].legend(fontsize=8)
    rho = np.linspace(0.0, 1.5, 241)
    speed = np.linspace(0.0, vmax, 161)
    grid_rho, grid_speed = np.meshgrid(rho, speed)
    states = np.zeros((grid_rho.size, 6))
    states[:, 2] = grid_speed.ravel()  # the pursuer flies straight at the evader
    states[:, 4] = grid_rho.ravel()
    for ax, r in zip(axes[1:], radii, strict=True):
        t = guaranteed_capture_time(states, params.replace(capture_radius=r))
        t = np.where(np.isfinite(t), t, np.nan).reshape(grid_rho.shape)
        mesh = ax.pcolormesh(grid_rho, grid_speed, t, shading="auto", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="guaranteed capture time T (s)")
        ax.set(
            xlabel="distance to the evader (m)",
            ylabel="pursuer speed toward it (m/s)",
            title=f"r = {r:g} ({'above' if r >= side else 'below'} v̄E²/(2āP) = {side:g})",
        )
    fig.suptitle(
        f"Capture guaranteed against every evader (āP = {a:g}, v̄P = {vmax:g}, v̄E = {e:g})",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.figures", description=__doc__.split("\n")[0]
    )
    parser.add_argument("figure", choices=["guarantee"], help="which figure")
    parser.add_argument("--out", default=None, help="the PNG to write (default: FIGURE.png)")
    args = parser.parse_args(argv)
    print(save_guarantee_figure(args.out or f"{args.figure}.png", GameParams()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
