"""Intercept guidance (:mod:`baselines.guidance`) against straight-line evaders, and its intercept
point."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.guidance import InterceptGuidance, intercept_point
from baselines.nash import value
from pe_env import core
from tests._common import DEFAULT_GAME
from training.common import (
    play_batch,
)


def test_guidance_captures_straight_line_evaders() -> None:
    states = core.sample_initial_states(np.random.default_rng(4), DEFAULT_GAME, 12)
    batch = play_batch(
        InterceptGuidance(DEFAULT_GAME, dt=0.01),
        "paper_open_loop",
        states,
        DEFAULT_GAME,
        0.01,
        60.0,
    )
    assert batch.captured.all()
    ratio = batch.capture_time / value(states, DEFAULT_GAME)
    assert np.median(ratio) < 1.0  # radius 0.1 makes contact earlier than V (point capture)
    # the intercept point is on both straight paths at the same time
    p, e = np.zeros((3, 2)), np.array([[3.0, 0.0], [0.0, -2.0], [1.0, 1.0]])
    w = np.array([[0.5, 0.0], [0.0, 0.3], [-0.2, 0.4]])
    point, t = intercept_point(p, e, w, 2.0)
    np.testing.assert_allclose(np.linalg.norm(point - p, axis=1), 2.0 * t)
    np.testing.assert_allclose(point, e + w * t[:, None])
