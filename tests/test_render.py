"""Rendering: RGB frames and a headless human window."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # human mode without a display

import numpy as np
import pytest

from pe_env import GameParams, PursuerEnv, parallel_env

PARAMS = GameParams(capture_radius=0.2)
START = [0.0, 0.0, 0.0, 1.0, 3.0, 2.0]
ACTIONS = {"pursuer": np.array([1.0, 0.5]), "evader": np.array([0.3, -1.0])}


def test_rgb_array_frames():
    penv = parallel_env(params=PARAMS, dt=0.1, render_mode="rgb_array")
    penv.reset(options={"state": START})
    first = penv.render()
    assert isinstance(first, np.ndarray)
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape[0] == first.shape[1] > 100
    colours = {tuple(c) for c in first.reshape(-1, 3)[::7]}
    assert len(colours) > 5  # agents, grid, text: not a blank frame
    for _ in range(10):
        penv.step(ACTIONS)
    later = penv.render()
    assert later.shape == first.shape and not np.array_equal(later, first)
    penv.close()


def test_rgb_array_shows_the_agents_in_their_colours():
    penv = parallel_env(params=PARAMS, render_mode="rgb_array")
    penv.reset(options={"state": START})
    frame = penv.render().astype(int)
    red = (frame[..., 0] > 150) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 80) & (frame[..., 1] < 120)
    assert red.sum() > 20 and blue.sum() > 20


def test_render_after_capture_and_frames_are_new_arrays():
    penv = parallel_env(params=PARAMS, dt=0.1, render_mode="rgb_array")
    penv.reset(options={"state": [0.0, 0.0, 0.0, 0.0, 0.5, 0.0]})
    while penv.agents:
        penv.step({"pursuer": [1.0, 0.0], "evader": [0.0, 0.0]})
    a, b = penv.render(), penv.render()
    assert a is not b and np.array_equal(a, b)


def test_human_mode_runs_headless():
    penv = parallel_env(params=PARAMS, dt=0.1, render_mode="human")
    penv.reset(options={"state": START})  # draws a frame
    for _ in range(3):
        penv.step(ACTIONS)  # draws a frame each step
    assert penv.render() is None
    penv.close()
    penv.close()  # closing twice is fine


def test_role_env_renders_through_the_parallel_env():
    env = PursuerEnv(params=PARAMS, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(2))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[2] == 3
    env.close()


def test_render_without_a_mode_warns_and_returns_none():
    penv = parallel_env(params=PARAMS)
    penv.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert penv.render() is None
