"""The command ``python -m baselines.hji`` (:mod:`baselines.hji.cli`)."""

from __future__ import annotations

from baselines import hji
from tests.baselines.hji._coarse import needs_numba


@needs_numba
def test_study_command_prints_the_proved_bounds_and_the_lowered_cap(capsys):
    """``python -m baselines.hji study`` on a tiny grid: the bounds proved without a grid (exact
    at Scenario I's state above the side-step radius, open above at Scenario II's) and the
    lowered cap's condition."""
    assert hji.main(["study", "--scenario", "I", "--radius", "0.2", "--pursuer-speed", "4",
                     "--rho-max", "8", "--grids", "16:3:0.25"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "2.2443 <= value <= 2.2443 (equal: the exact feedback value)" in out
    assert "cap lowered to 4" in out and "(value <= 3 s)" in out
    assert "| 16x7x4 | 0.25 |" in out
    assert hji.main(["study", "--radius", "0.2", "--grids", "16:3:0.25"]) == 0
    out = capsys.readouterr().out
    assert "<= value <= inf" in out and "exact" not in out
