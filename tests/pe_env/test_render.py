"""Rendering: RGB frames and a headless human window."""

from __future__ import annotations

import numpy as np
import pytest

from pe_env import GameParams, PursuerEnv, parallel_env
from tests._common import DEFAULT_GAME as PARAMS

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


def _nash_episode_frames(render_mode="rgb_array"):
    """Scenario II's bounds at the default radius, Nash pursuer vs fleeing evader, every frame."""
    from pe_env import SCENARIOS
    from pe_env.policy import make_policy

    params = GameParams()
    penv = parallel_env(params=params, dt=0.05, render_mode=render_mode)
    penv.reset(options={"state": SCENARIOS["II"].initial_state})
    pursuer = make_policy("paper_replanned", "pursuer", params, dt=0.05)
    evader = make_policy("pure_evasion", "evader", params)
    frames, views = [penv.render()], [penv._renderer.view]
    while penv.agents:
        s = penv.state()
        penv.step({"pursuer": pursuer.act(s), "evader": evader.act(s)})
        frames.append(penv.render())
        views.append(penv._renderer.view)
    return penv, frames, views


def test_the_view_is_fixed_for_the_episode_and_the_capture_circle_is_visible():
    _, frames, views = _nash_episode_frames()
    origin, span = views[0]
    for o, s in views[1:]:  # the same view from the first frame to the capture: no zoom
        np.testing.assert_array_equal(o, origin)
        assert s == span
    last = frames[-1].astype(int)
    dark_red = np.abs(last - np.array([110, 0, 0])).sum(axis=-1) < 40
    assert dark_red.sum() >= 20  # the capture circle is drawn over the pursuer's dot


def test_a_video_of_an_episode_is_recorded(tmp_path):
    import gymnasium as gym

    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make("pe_env/Pursuer-v1", opponent="pure_evasion", render_mode="rgb_array",
                 max_time=2.0, dt=0.05),
        str(tmp_path), episode_trigger=lambda episode: True, disable_logger=True,
    )  # fmt: skip
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
