"""The NashConv-style gap of a pair (:func:`training.exploitability.nashconv_gap`)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from pe_env import SCENARIOS, GameParams
from training.common import play_batch
from training.exploitability import nashconv_gap


def test_gap_bounds_the_pair_from_both_sides() -> None:
    params = GameParams()
    states = SCENARIOS["II"].initial_state[None]
    gap = nashconv_gap("paper_replanned", "straight", states, params, max_time=12.0)
    pair = play_batch("paper_replanned", "straight", states, params, 0.01, 12.0).capture_time
    expert = play_batch("expert", "straight", states, params, 0.01, 12.0).capture_time
    np.testing.assert_allclose(gap.pair, np.minimum(pair, 12.0))
    # both searches hold the pair's own game, and the pursuer's the expert's
    assert (gap.evader_best >= gap.pair).all() and (gap.pursuer_best <= gap.pair).all()
    assert (gap.pursuer_best <= np.minimum(expert, 12.0)).all()
    np.testing.assert_allclose(gap.gap, (gap.evader_best - gap.pursuer_best) / gap.w)
    # a straight-fleeing evader gives the pursuer time: its side of the gap is positive
    assert gap.pursuer_gain[0] > 0.0 and gap.gap[0] >= gap.pursuer_gain[0] - 1e-12
