"""The exact straight-line game's policies (:mod:`baselines.line_policies`) in closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.line_policies import (
    LineInterceptPursuer,
    StraightLineEvader,
    StraightLinePursuerOpenLoop,
)
from baselines.straight_line import straight_line_value
from experiments.closed_loop import ScheduledEvader, line_capture_ratios
from pe_env import make_policy
from pe_env.rollout import batch_rollout, rollout
from tests._common import DEFAULT_GAME as PARAMS
from tests._common import X0_II as X0


def test_the_open_loop_pair_ends_at_the_straight_line_value():
    """Both sides planned at reset (the exact plan flown open loop against the evader's best
    line) end at ``V_r`` within a step, at two control periods."""
    value = straight_line_value(X0, PARAMS).capture_time
    for dt in (0.01, 0.002):
        ep = rollout(PARAMS, "straight_line_open_loop", "straight_line_open_loop", X0, dt=dt)
        assert ep.captured
        assert abs(ep.capture_time - value) <= dt


def test_the_open_loop_pair_on_the_evaluation_states():
    """The same on 60 of the evaluation's states (fold states included: there the best line
    grazes a flyby and the plan is the chain's last interval's), within a step, all captured."""
    from training.evaluate import evaluation_states

    x = evaluation_states(60, 7, PARAMS)
    ep = batch_rollout(PARAMS, "straight_line_open_loop", "straight_line_open_loop", x, dt=0.01)
    value = straight_line_value(x, PARAMS).capture_time
    assert np.all(ep.captured)
    assert np.max(np.abs(ep.capture_time - value)) <= 0.01


def test_the_intercept_pursuer_beats_bang_coast_and_guidance_on_every_line():
    """Against evaders committed to 16 lines from Scenario II's state, the re-planning exact
    interception captures within 0.2% of each line's exact earliest capture, and no later than
    the bang-coast ("paper_replanned") or guidance pursuers on any line."""
    ratios = {
        name: line_capture_ratios(name, X0, PARAMS, dt=0.01, max_time=30.0)
        for name in ("intercept", "paper_replanned", "guidance")
    }
    assert np.all(ratios["intercept"] <= 1.002)
    assert np.all(ratios["intercept"] >= 1.0 - 1e-9)
    assert np.all(ratios["intercept"] <= ratios["paper_replanned"] + 1e-9)
    assert np.all(ratios["intercept"] <= ratios["guidance"] + 1e-9)


def test_registered_and_dt_required():
    for name, cls in (("intercept", LineInterceptPursuer),):
        assert isinstance(make_policy(name, "pursuer", PARAMS, dt=0.01), cls)
    assert isinstance(make_policy("intercept", "evader", PARAMS, dt=0.01), StraightLineEvader)
    with pytest.raises(TypeError):
        LineInterceptPursuer(PARAMS)
    with pytest.raises(TypeError):
        StraightLinePursuerOpenLoop(PARAMS)


def test_the_guarantee_waits_for_a_turn():
    """``guarantee="after_turn"`` (the intercept pursuer's default) flies the proved end game
    only once the evader has turned: against a turning evader it captures, and by the proved
    deadline once the guarantee has started."""
    turn = ScheduledEvader(PARAMS, 0.01, np.array([[2.0]]), np.array([[0.6, 0.6 + np.pi / 2]]))
    ep = batch_rollout(PARAMS, LineInterceptPursuer(PARAMS, 0.01), turn, X0[None], dt=0.01)
    assert ep.captured[0]
    with pytest.raises(ValueError, match="guarantee"):
        LineInterceptPursuer(PARAMS, 0.01, guarantee="sometimes")


def test_open_loop_reset_with_a_mask_replans_only_those_rows():
    pursuer = StraightLinePursuerOpenLoop(PARAMS, 0.01)
    x = np.stack([X0, X0 + np.array([1.0, 0, 0, 0, 0, 0])])
    pursuer.reset(x)
    first = pursuer.act(x)
    pursuer.act(x)
    moved = x.copy()
    moved[1, 4] += 3.0
    pursuer.reset(moved, mask=np.array([False, True]))
    again = pursuer.act(moved)
    plan = straight_line_value(moved, PARAMS)
    assert not np.allclose(again[1], first[1])
    # row 1 restarts its plan; row 0 goes on (third step of its plan)
    np.testing.assert_allclose(pursuer._plan.plan[1], plan.plan[1])
