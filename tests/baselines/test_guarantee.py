"""The capture guarantee of baselines.guarantee: the time against a dense scan of its definition,
its relation to the straight-line value, and the guarantee itself in the environment."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines.exploit import RANDOM_PARAMS, random_states
from baselines.guarantee import (
    evasion_margin,
    feedback_value_bounds,
    guaranteed_capture_time,
    guaranteed_thrust,
    side_step_direction,
    side_step_radius,
    straight_line_lower_bound,
)
from baselines.nash import solve
from baselines.policies import NashPursuer, SideStepEvader
from experiments.closed_loop import (
    LEARNED,
    LEARNED_EVADER,
    SUITE,
    side_step_games,
    suite_capture_times,
)
from pe_env import SCENARIOS, GameParams
from pe_env.policy import make_policy
from pe_env.rollout import batch_rollout
from tests._common import DT, SCENARIO_II_RADIUS_02

_EXAMPLES = int(os.environ.get("GUARANTEE_TEST_EXAMPLES", "200"))


def _states(
    rng: np.random.Generator, n: int, params: GameParams, far: float, aimed: bool = False
) -> np.ndarray:
    """P at the origin at up to half its cap, E within ``far``; P's velocity in a uniform
    direction, or (``aimed``) within about 10° of the line of sight."""
    x = np.zeros((n, 6))
    bearing = rng.uniform(0.0, 2.0 * np.pi, n)
    heading = bearing + rng.normal(0.0, 0.2, n) if aimed else rng.uniform(0.0, 2.0 * np.pi, n)
    speed = rng.uniform(0.0, 0.5 * params.pursuer_max_speed, n)
    x[:, 2], x[:, 3] = speed * np.cos(heading), speed * np.sin(heading)
    distance = rng.uniform(params.capture_radius + 0.01, far, n)
    x[:, 4], x[:, 5] = distance * np.cos(bearing), distance * np.sin(bearing)
    return x


def _dense_first_time(x: np.ndarray, params: GameParams, n: int = 200001) -> tuple[float, float]:
    """The definition on a grid of ``n`` times: the first ``T`` with ``|ξ(T)| <= R(T)``,
    ``R >= 0`` on ``[0, T]`` and ``|vP| + āP T <= v̄P``; ``(first, spacing)``, ``inf`` if none."""
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    top = (params.pursuer_max_speed - math.hypot(x[2], x[3])) / a
    t = np.linspace(0.0, top, n)
    radius = r - e * t + 0.5 * a * t * t
    miss = np.hypot(x[0] + t * x[2] - x[4], x[1] + t * x[3] - x[5])
    admissible = np.minimum.accumulate(radius) >= 0.0
    hit = np.flatnonzero((miss <= radius) & admissible)
    return (t[hit[0]] if len(hit) else math.inf), t[1] - t[0]


@pytest.mark.parametrize(
    ("params", "far", "aimed"),
    [
        (SCENARIO_II_RADIUS_02, 2.0, False),  # side-step radius 0.125
        (SCENARIOS["I"].params.replace(capture_radius=0.15), 4.0, False),
        (GameParams(), 0.4, True),  # radius 0.1, below 0.125: only short horizons
        (
            GameParams(
                pursuer_max_accel=2.0,
                pursuer_max_speed=3.0,
                evader_max_speed=1.0,
                capture_radius=0.5,
            ),
            2.0,
            False,
        ),
    ],
)
def test_time_is_the_first_admissible_time_of_a_dense_scan(params, far, aimed):
    rng = np.random.default_rng(11)
    x = _states(rng, 200, params, far=far, aimed=aimed)
    got = guaranteed_capture_time(x, params)
    finite = 0
    for state, t in zip(x, got, strict=True):
        want, spacing = _dense_first_time(state, params)
        if math.isinf(want):
            # none on the grid: none at all, or a contact narrower than the grid spacing
            assert math.isinf(t) or _dense_first_time(state, params, 2000001)[0] < math.inf
        else:
            finite += 1
            assert want - spacing <= t <= want + 1e-12
    assert finite >= 10  # the family reaches the funnel


def test_short_horizon_below_the_side_step_radius_and_none_with_point_capture():
    params = GameParams(capture_radius=0.1)  # āP 1, v̄E 0.5, r 0.1 < 0.125
    assert side_step_radius(params) == pytest.approx(0.125)
    first_zero = (0.5 - math.sqrt(0.25 - 0.2)) / 1.0
    rng = np.random.default_rng(5)
    x = _states(rng, 4000, params, far=1.0, aimed=True)
    t = guaranteed_capture_time(x, params)
    assert np.isfinite(t).sum() > 50
    assert np.all(t[np.isfinite(t)] <= first_zero + 1e-12)
    point = params.replace(capture_radius=0.0)
    assert np.all(np.isinf(guaranteed_capture_time(x, point)))
    above = guaranteed_capture_time(x, params.replace(capture_radius=0.13))
    assert np.max(above[np.isfinite(above)]) > 2.0 * first_zero  # no such limit above 0.125


def test_time_bounds_the_straight_line_value_and_mostly_equals_it():
    """A straight-line evader is one of the evaders the guarantee covers: T >= V_r."""
    params = SCENARIO_II_RADIUS_02
    x = _states(np.random.default_rng(7), 400, params, far=2.0)
    t = guaranteed_capture_time(x, params)
    x, t = x[np.isfinite(t)][:30], t[np.isfinite(t)][:30]
    value = np.atleast_1d(solve(x, params).capture_time)
    assert np.all(t >= value - 1e-9 * value)
    assert np.mean(np.abs(t - value) <= 1e-9 * value) >= 0.8


def test_feedback_value_bounds_meet_at_scenario_one_above_the_side_step_radius():
    """Two independent computations (the solver's dilated search, the guarantee's quartic) give
    the same number at Scenario I's state above the side-step radius: the exact feedback value.
    Lowering the pursuer's cap to 4 (never reached in 2.3 s from 1 m/s) leaves it unchanged."""
    sc = SCENARIOS["I"]
    for r in (0.15, 0.2):
        params = sc.params.replace(capture_radius=r)
        lower, upper = feedback_value_bounds(sc.initial_state, params)
        assert isinstance(lower, float) and isinstance(upper, float)
        assert upper == pytest.approx(lower, rel=1e-9, abs=0.0)
        assert lower < sc.paper_capture_times["nash_vs_nash"]  # the radius shortens the chase
        capped = feedback_value_bounds(sc.initial_state, params.replace(pursuer_max_speed=4.0))
        assert capped == pytest.approx((lower, upper), rel=1e-9)
    # Below the side-step radius, and at Scenario II's state (the pursuer reaches its cap): no
    # upper bound, a finite lower one (V_r, or the support-function bound where the cap binds).
    for name, r in (("I", 0.1), ("II", 0.2)):
        game = SCENARIOS[name]
        lower, upper = feedback_value_bounds(
            np.stack([game.initial_state] * 2), game.params.replace(capture_radius=r)
        )
        assert lower.shape == upper.shape == (2,)
        assert np.all(np.isfinite(lower)) and np.all(np.isinf(upper))


class _Hold:
    """A policy that plays fixed unit-disk actions, one row each."""

    def __init__(self, actions):
        self.actions = actions

    def reset(self, states, mask=None):
        pass

    def act(self, states):
        return self.actions


def _held_thrust_capture_times(params, state, evader_heading, n=720):
    """Capture times of ``n`` pursuers that each hold one thrust direction for ever (sliding
    along the cap once there, as the environment integrates it) against one straight line."""
    phi = 2.0 * np.pi * np.arange(n) / n
    pursuer = _Hold(np.stack([np.cos(phi), np.sin(phi)], axis=1))
    evader = _Hold(np.tile([math.cos(evader_heading), math.sin(evader_heading)], (n, 1)))
    ep = batch_rollout(params, pursuer, evader, np.tile(state, (n, 1)), dt=0.05, max_time=12.0)
    return ep.capture_time


def test_a_pursuer_turning_on_its_cap_beats_the_bang_coast_value_and_not_the_lower_bound():
    """In case 2 the paper's region (bang-coast: thrust on one heading to the cap, then coast)
    is not all the pursuer can reach: holding the thrust and sliding along the cap catches
    Scenario II's Nash line before V. The support-function bound stays below every such time
    (it is proved for any pursuer); in case 1 (Scenario I) the cap never binds and nothing
    beats V."""
    for name, r in (("II", 0.2), ("II", 0.5), ("I", 0.2)):
        sc = SCENARIOS[name]
        params = sc.params.replace(capture_radius=r)
        sol = solve(sc.initial_state, params)
        held = _held_thrust_capture_times(params, sc.initial_state, sol.evader_heading)
        bound = straight_line_lower_bound(sc.initial_state, params)
        if name == "II":
            assert held.min() < (1.0 - 0.005) * sol.capture_time  # measured -0.8%
        else:
            assert held.min() >= sol.capture_time - 1e-9
            # No cap in reach: the outer bound is the case-1 disk, so the best of 96 lines
            # comes within the heading grid of V_r (measured 1e-4 relative).
            assert bound == pytest.approx(sol.capture_time, rel=1e-3)
        # Heading 0 is one of the 96 lines, so the best of them is bounded at least as high;
        # and every line's bound is below the bang-coast value V_r.
        line = straight_line_lower_bound(sc.initial_state, params, n_evader=1)
        assert bound >= line
        assert bound <= sol.capture_time + 1e-9
    # The outer bound contains the bang-coast region, so the bound never exceeds V_r; on random
    # states it is close to it (measured on 100: median 0.998 V_r, lowest 0.936).
    params = SCENARIO_II_RADIUS_02
    x = random_states(30, seed=1)
    bound = straight_line_lower_bound(x, params)
    value = solve(x, params).capture_time
    assert np.all(bound <= value * (1.0 + 1e-9)) and np.median(bound / value) > 0.99
    # The bound along the Nash line (heading rotated to angle 0 of its one-line grid).
    sc = SCENARIOS["II"]
    params = sc.params.replace(capture_radius=0.2)
    sol = solve(sc.initial_state, params)
    c, s_ = math.cos(-sol.evader_heading), math.sin(-sol.evader_heading)
    rot = np.array([[c, -s_], [s_, c]])
    state = sc.initial_state.copy()
    state[2:4], state[4:6] = rot @ state[2:4], rot @ state[4:6]
    one = straight_line_lower_bound(state, params, n_evader=1)
    held = _held_thrust_capture_times(params, sc.initial_state, sol.evader_heading)
    assert one <= held.min() + 1e-9
    assert one >= 0.97 * held.min()  # tight to a few percent (measured 5.19 vs 5.23 s)


def test_thrust_is_full_along_minus_the_zero_effort_miss():
    params = SCENARIO_II_RADIUS_02
    x = _states(np.random.default_rng(3), 200, params, far=2.0)
    t = guaranteed_capture_time(x, params)
    x, t = x[np.isfinite(t) & (t > 0)], t[np.isfinite(t) & (t > 0)]
    u = guaranteed_thrust(x, params)
    xi = x[:, 0:2] + t[:, None] * x[:, 2:4] - x[:, 4:6]
    np.testing.assert_allclose(np.hypot(u[:, 0], u[:, 1]), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, -xi), np.hypot(xi[:, 0], xi[:, 1]))
    single = guaranteed_thrust(x[0], params)
    assert single.shape == (2,) and np.allclose(single, u[0])


def test_bad_input_is_rejected():
    params = GameParams()
    with pytest.raises(ValueError, match="shape"):
        guaranteed_capture_time(np.zeros(5), params)
    with pytest.raises(ValueError, match="finite"):
        guaranteed_capture_time(np.array([0, 0, 0, np.nan, 1, 1.0]), params)
    assert guaranteed_capture_time(np.array([0, 0, 0, 0, 0.05, 0.0]), params) == 0.0


def test_nash_pursuer_flies_the_guaranteed_thrust_where_it_exists():
    params = SCENARIO_II_RADIUS_02
    x = _states(np.random.default_rng(9), 300, params, far=3.0)
    t = guaranteed_capture_time(x, params)
    sure = np.isfinite(t) & (t > 0)
    assert 0 < sure.sum() < len(x)
    on = NashPursuer(params, DT).act(x)
    off = NashPursuer(params, DT, guarantee=False).act(x)
    np.testing.assert_array_equal(on[sure], guaranteed_thrust(x[sure], params))
    np.testing.assert_array_equal(on[~sure], off[~sure])


@pytest.mark.parametrize(
    "params",
    [
        SCENARIO_II_RADIUS_02,
        SCENARIOS["I"].params.replace(capture_radius=0.15),
    ],
    ids=["II-r0.2", "I-r0.15"],
)
def test_every_suite_evader_is_captured_by_the_guaranteed_time(params):
    """The theorem in the environment: from states where T(x0) is finite, "paper_replanned" captures
    every evader of the closed-loop suite (straight lines, pure evasion, Nash open loop and
    re-planned, late turns, random, the shipped PPO evader) no later than T(x0). The environment
    holds each action for dt (the proof is in continuous time); measured: never later than
    T(x0) + 1e-9."""
    x = _states(np.random.default_rng(2), 400, params, far=4.0)
    t = guaranteed_capture_time(x, params)
    keep = np.isfinite(t) & (t > 0.5)
    x, t = x[keep][:5], t[keep][:5]
    assert len(x) == 5
    kinds = (*SUITE, LEARNED) if LEARNED_EVADER.is_file() else SUITE
    times = suite_capture_times(NashPursuer(params, DT), x, params, DT, 10.0, kinds)
    for kind, capture in times.items():  # (copies, 5) capture times
        assert np.isfinite(capture).all(), kind
        late = capture - t
        assert late.max() <= 1e-9, (kind, late.max())


def _dense_margin(x: np.ndarray, params: GameParams, n: int = 20001) -> np.ndarray:
    """``min |ξ(τ)| - R(τ)`` over ``n`` horizons of ``[0, v̄E/āP]``, written from the definition."""
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    tau = np.linspace(0.0, e / a, n)
    gx = x[:, 0, None] - x[:, 4, None] + tau * x[:, 2, None]
    gy = x[:, 1, None] - x[:, 5, None] + tau * x[:, 3, None]
    return np.min(np.hypot(gx, gy) - (r - e * tau + 0.5 * a * tau * tau), axis=1)


@pytest.mark.parametrize(
    "params",
    [
        GameParams(),
        GameParams(2.0, 3.0, 1.2, 0.05),
        SCENARIOS["I"].params.replace(capture_radius=0.2),
    ],
    ids=["default", "fast-evader", "I-r0.2"],
)
def test_evasion_margin_is_the_minimum_of_its_definition_and_dual_to_the_guarantee(params):
    """The margin against a dense scan (it may only be lower, by the scan's own error), and
    below the side-step radius ``F <= 0`` exactly where the guarantee (without the speed cap,
    which the margin ignores) is finite: two independent computations of one set."""
    rng = np.random.default_rng(7)
    n = 3000
    x = np.zeros((n, 6))
    vmax = params.pursuer_max_speed
    x[:, 2:4] = rng.uniform(-vmax, vmax, (n, 2)) / math.sqrt(2.0)
    a, e, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    window = (e - math.sqrt(max(e * e - 2.0 * a * r, 0.0))) / a  # the guarantee's horizon
    box = 2.0 * r + vmax * window
    x[:, 4:6] = rng.uniform(-box, box, (n, 2))
    margin, tau = evasion_margin(x, params)
    dense = _dense_margin(x, params)
    assert np.all(margin <= dense + 1e-12)
    # The scan's own error: the margin is Lipschitz in τ with constant |vP| + 2 v̄E.
    step = e / a / 20000
    lipschitz = np.hypot(x[:, 2], x[:, 3]) + 2.0 * e
    assert np.all(margin >= dense - 0.5 * step * lipschitz - 1e-12)
    assert np.all((tau >= 0.0) & (tau <= params.evader_max_speed / params.pursuer_max_accel))
    single = evasion_margin(x[3], params)
    assert single == (margin[3], tau[3])
    uncapped = params.replace(pursuer_max_speed=1e6)
    finite = np.isfinite(guaranteed_capture_time(x, uncapped))
    clear = np.abs(margin) > 1e-9
    if params.capture_radius < side_step_radius(params):
        assert 20 < np.sum(finite) < n - 20
        np.testing.assert_array_equal((margin <= 0.0)[clear], finite[clear])
    else:  # the margin's window ends at R(v̄E/āP) = r - v̄E²/(2 āP) >= 0: a weaker test there
        assert np.all(finite[(margin <= 0.0) & clear])
    u = side_step_direction(x, params)
    np.testing.assert_allclose(np.hypot(u[:, 0], u[:, 1]), 1.0, rtol=1e-12)
    xi = x[:, 0:2] - x[:, 4:6] + tau[:, None] * x[:, 2:4]
    np.testing.assert_allclose(np.einsum("ij,ij->i", u, -xi), np.hypot(xi[:, 0], xi[:, 1]))


def test_side_step_direction_degenerate_states_and_registry():
    params = GameParams()
    same = np.array([1.0, 2.0, 0.0, 0.0, 1.0, 2.0])  # coincident, at rest: +x
    np.testing.assert_array_equal(side_step_direction(same, params), [1.0, 0.0])
    ahead = np.array([0.0, 0.0, 1.0, 0.0, 0.25, 0.0])  # ξ(τ*) = 0: straight away from P
    assert evasion_margin(ahead, params)[0] < 0.0
    np.testing.assert_allclose(side_step_direction(ahead, params), [1.0, 0.0], atol=1e-9)
    with pytest.raises(ValueError, match="finite"):
        evasion_margin(np.array([0, 0, 0, np.inf, 1, 1.0]), params)
    policy = make_policy("side_step", "evader", params, dt=DT)
    assert isinstance(policy, SideStepEvader)
    with pytest.raises(ValueError, match="no pursuer policy"):
        make_policy("side_step", "pursuer", params)


def _below_side_step_cases():
    sc = SCENARIOS["I"]
    yield sc.params.replace(capture_radius=0.1), sc.initial_state[None]
    params = RANDOM_PARAMS.replace(capture_radius=0.1)  # Scenario II's bounds
    yield params, np.concatenate([SCENARIOS["II"].initial_state[None], random_states(2, 1, params)])


@pytest.mark.parametrize(("params", "states"), list(_below_side_step_cases()), ids=["I", "II"])
def test_below_the_side_step_radius_no_pursuer_captures_the_side_step_evader(params, states):
    """Radius 0.1 < v̄E²/(2 āP) = 0.125, from the scenario's x0 (and, under Scenario II's
    bounds, two random states): "paper_replanned", "paper_governed" and "guidance" do not capture
    the side-step evader within 10 s, and its margin never falls below ``min(F(0), v̄E²/(2 āP) -
    r)`` by more than the zero-order hold's 1e-3 (measured at dt 0.01: none; 40 s and more
    pursuers in docs/closed_loop.md). The test fails if any pursuer captures."""
    floor = side_step_radius(params) - params.capture_radius
    start = np.minimum(evasion_margin(states, params)[0], floor)
    for pursuer in ("paper_replanned", "paper_governed", "guidance"):
        ep, path = side_step_games(params, pursuer, states, DT, 10.0)
        assert not ep.captured.any(), (pursuer, ep.capture_time)
        assert np.all(path.min(axis=0) >= start - 1e-3), (pursuer, path.min(axis=0))


@st.composite
def _wide(draw):
    """A game (radius up to twice its side-step radius) and a state in a box of 20 natural
    lengths, the pursuer at any speed up to its cap."""
    a, vmax = draw(st.floats(0.3, 3.0)), draw(st.floats(0.5, 6.0))
    e = draw(st.floats(0.05, 0.95)) * vmax
    r = draw(st.floats(0.0, 2.0)) * e * e / (2.0 * a)
    params = GameParams(a, vmax, e, r)
    box = 20.0 * vmax * vmax / a
    pos = [draw(st.floats(-box, box)) for _ in range(4)]
    speed = draw(st.floats(0.0, 1.0)) * vmax
    heading = draw(st.floats(-math.pi, math.pi))
    x = np.array([pos[0], pos[1], speed * math.cos(heading), speed * math.sin(heading), *pos[2:]])
    return x, params


@settings(max_examples=_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=_wide(),
    shift=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    angle=st.floats(-math.pi, math.pi),
)
def test_no_nan_and_invariant_under_translation_and_rotation(data, shift, angle):
    x, params = data
    t = guaranteed_capture_time(x, params)
    assert not math.isnan(t) and t >= 0.0
    u = guaranteed_thrust(x, params)
    norm = 0.0 if x[0] == x[4] and x[1] == x[5] else 1.0  # coincident agents: no direction
    assert np.all(np.isfinite(u)) and math.hypot(*u) == pytest.approx(norm, abs=1e-12)
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    y = np.concatenate([rot @ x[0:2] + shift, rot @ x[2:4], rot @ x[4:6] + shift])
    t2 = guaranteed_capture_time(y, params)
    if math.isfinite(t) and math.isfinite(t2):  # (finiteness may flip at a rounding-level tangency)
        assert t2 == pytest.approx(t, rel=1e-6, abs=1e-9)


def test_figure_is_written(tmp_path):
    from experiments.figures import main, save_guarantee_figure

    path = save_guarantee_figure(str(tmp_path / "guarantee.png"), GameParams())
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert main(["guarantee", "--out", str(tmp_path / "cli.png")]) == 0
    assert (tmp_path / "cli.png").stat().st_size > 0
