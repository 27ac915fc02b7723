"""Expert and heuristic policies: shapes, conventions, and that they play the game as documented."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.nash import solve, time_to_cap_along
from baselines.policies import (
    NashEvader,
    NashEvaderOpenLoop,
    NashPursuer,
    NashPursuerOpenLoop,
    PaperNashPursuer,
    PureEvasion,
    PurePursuit,
)
from pe_env import SCENARIOS
from pe_env.policy import make_policy
from pe_env.rollout import rollout
from tests._common import DEFAULT_GAME as PARAMS  # āP 1, v̄P 2, v̄E 0.5, radius 0.2

ALL = (
    NashPursuer,
    PaperNashPursuer,
    NashEvader,
    NashPursuerOpenLoop,
    NashEvaderOpenLoop,
    PurePursuit,
    PureEvasion,
)


def _random_states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    states = np.zeros((n, 6))
    speed = rng.uniform(0, PARAMS.pursuer_max_speed, n)
    angle = rng.uniform(-np.pi, np.pi, n)
    states[:, 2] = speed * np.cos(angle)
    states[:, 3] = speed * np.sin(angle)
    states[:, 4:6] = rng.uniform(-6, 6, (n, 2))
    return states


def _make(cls):
    """The policy as a user builds it: ``dt`` where it takes one."""
    return cls(PARAMS, dt=0.01) if cls is NashPursuer else cls(PARAMS)


def _advance(states, thrust, evader_velocity, dt):
    """One step of the game's exact dynamics: the pursuer holds ``thrust`` (unit disk), the evader
    moves at ``evader_velocity``."""
    from pe_env.dynamics import pursuer_motion

    out = np.array(states, dtype=np.float64, copy=True)
    out[:, 0:2], out[:, 2:4] = pursuer_motion(
        out[:, 0:2], out[:, 2:4], np.asarray(thrust) * PARAMS.pursuer_max_accel, dt,
        PARAMS.pursuer_max_speed,
    )  # fmt: skip
    out[:, 4:6] += np.asarray(evader_velocity) * dt
    return out


@pytest.mark.parametrize("cls", ALL)
def test_shapes_and_action_bounds(cls):
    policy = _make(cls)
    states = _random_states(16)
    policy.reset(states)
    batch = policy.act(states)
    assert batch.shape == (16, 2)
    assert np.all(np.isfinite(batch))
    assert np.all(np.linalg.norm(batch, axis=1) <= 1.0 + 1e-12)
    single_policy = _make(cls)
    single_policy.reset(states[3])
    single = single_policy.act(states[3])
    assert single.shape == (2,)
    np.testing.assert_allclose(single, batch[3], atol=1e-12)


@pytest.mark.parametrize("cls", ALL)
def test_bad_state_shape_is_rejected(cls):
    with pytest.raises(ValueError, match="shape"):
        _make(cls).act(np.zeros(5))


def test_heuristics_point_along_the_line_of_sight():
    state = np.array([1.0, 2.0, 0.3, -0.1, 4.0, 6.0])
    line_of_sight = np.array([3.0, 4.0]) / 5.0
    np.testing.assert_allclose(PurePursuit(PARAMS).act(state), line_of_sight)
    np.testing.assert_allclose(PureEvasion(PARAMS).act(state), line_of_sight)
    coincident = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(PurePursuit(PARAMS).act(coincident), [0.0, 0.0])


def test_nash_actions_follow_the_solver_headings():
    states = _random_states(32, seed=1)
    sol = solve(states, PARAMS.replace(capture_radius=0.0))  # they plan with point capture
    evader = NashEvader(PARAMS).act(states)
    np.testing.assert_allclose(
        np.arctan2(evader[:, 1], evader[:, 0]), sol.evader_heading, atol=1e-9
    )
    aware = NashEvader(PARAMS, radius_aware=True).act(states[:4])
    sol_r = solve(states[:4], PARAMS)  # the radius-aware plan, on request
    np.testing.assert_allclose(
        np.arctan2(aware[:, 1], aware[:, 0]), sol_r.evader_heading, atol=1e-9
    )
    pursuer = PaperNashPursuer(PARAMS).act(states)
    thrusting = np.linalg.norm(pursuer, axis=1) > 0
    # Re-planned: full thrust along theta_P*, except in case 2 once the plan is at the cap.
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (np.arctan2(pursuer[:, 1], pursuer[:, 0]) - sol.pursuer_heading)))[
            thrusting
        ],
        0.0,
        atol=1e-9,
    )
    assert np.all(thrusting[sol.case == 1])


def test_open_loop_pursuer_coasts_after_reaching_the_cap():
    pursuer = NashPursuerOpenLoop(PARAMS)
    start = SCENARIOS["II"].initial_state
    pursuer.reset(start)
    assert np.linalg.norm(pursuer.act(start)) == pytest.approx(1.0)
    at_cap = start.copy()
    at_cap[2:4] = [0.0, PARAMS.pursuer_max_speed]
    np.testing.assert_array_equal(pursuer.act(at_cap), [0.0, 0.0])


def test_open_loop_mask_replans_only_selected_rows():
    states = _random_states(4, seed=2)
    evader = NashEvaderOpenLoop(PARAMS)
    evader.reset(states)
    before = evader.act(states).copy()
    moved = states.copy()
    moved[:, 4] += 3.0
    evader.reset(moved, mask=np.array([True, False, False, False]))
    after = evader.act(moved)
    np.testing.assert_array_equal(after[1:], before[1:])
    np.testing.assert_allclose(after[0], NashEvader(PARAMS).act(moved[0]), atol=1e-12)


@pytest.mark.parametrize(
    ("name", "pursuer_cls", "evader_cls"),
    [
        ("paper_replanned", NashPursuer, NashEvader),
        ("paper_open_loop", NashPursuerOpenLoop, NashEvaderOpenLoop),
        ("paper_published", PaperNashPursuer, NashEvader),
        ("paper_open_loop", NashPursuerOpenLoop, NashEvaderOpenLoop),
    ],
)
def test_opponent_names_resolve_to_baselines(name, pursuer_cls, evader_cls):
    assert type(make_policy(name, "pursuer", PARAMS, dt=0.01)) is pursuer_cls
    assert type(make_policy(name, "evader", PARAMS)) is evader_cls
    assert isinstance(make_policy("pure_pursuit", "pursuer", PARAMS), PurePursuit)
    assert isinstance(make_policy("pure_evasion", "evader", PARAMS), PureEvasion)


@pytest.mark.parametrize("scenario", ["I", "II"])
def test_open_loop_nash_vs_nash_ends_at_the_value(scenario):
    """Planned at reset and followed, the game ends at V(x0) within the step size."""
    sc = SCENARIOS[scenario]
    dt = 0.01
    params = sc.params.replace(capture_radius=1e-3)
    value = float(solve(sc.initial_state, params).capture_time)
    episode = rollout(params, "paper_open_loop", "paper_open_loop", sc.initial_state, dt=dt)
    assert episode.captured
    assert abs(episode.capture_time - value) <= 2 * dt


def test_nash_pursuer_plans_with_nash_then_intercepts_the_observed_course():
    """First step: the paper's heading; then the bang-coast interception of the evader's line."""
    from baselines.policies import first_reach

    dt = 0.01
    states = _random_states(8, seed=3)
    pursuer = NashPursuer(PARAMS, dt=dt, smoothing=0.0)
    pursuer.reset(states)
    first = pursuer.act(states)
    np.testing.assert_allclose(first, PaperNashPursuer(PARAMS, dt=dt).act(states), atol=1e-12)
    velocity = PARAMS.evader_max_speed * np.array([0.6, -0.8])
    moved = _advance(states, first, velocity, dt)
    thrust = pursuer.act(moved)
    time, heading = first_reach(moved, np.tile(velocity, (8, 1)), PARAMS)
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (np.arctan2(thrust[:, 1], thrust[:, 0]) - heading))), 0.0, atol=1e-9
    )
    # The interception is a genuine one: where the evader will be, the pursuer can be then.
    assert np.all(time > 0)


def test_first_reach_agrees_with_the_solver_at_the_nash_heading():
    """Against the Nash line itself the earliest interception is the value, on the Nash heading."""
    from baselines.policies import first_reach

    states = _random_states(64, seed=4)
    sol = solve(states, PARAMS.replace(capture_radius=0.0))  # first_reach is point capture
    velocity = PARAMS.evader_max_speed * np.stack(
        [np.cos(sol.evader_heading), np.sin(sol.evader_heading)], axis=1
    )
    time, heading = first_reach(states, velocity, PARAMS)
    np.testing.assert_allclose(time, sol.capture_time, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - sol.pursuer_heading))), 0, atol=1e-7)


def test_first_reach_rows_are_independent_and_captured_rows_skip_the_search():
    """Any split of the rows gives the same floats as one batch; a row inside the capture radius
    gets time 0 and the line of sight; the others are genuine interceptions of the evader's
    line."""
    from baselines import policies

    states = _random_states(12, seed=8)
    states[:2, 4:6] = states[:2, 0:2] + [[0.06, -0.05], [0.0, 0.1]]  # within r = 0.1
    velocity = PARAMS.evader_max_speed * np.stack([np.cos(np.arange(12)), np.sin(np.arange(12))], 1)
    whole = policies.first_reach(states, velocity, PARAMS)
    parts = [
        policies.first_reach(states[k : k + 5], velocity[k : k + 5], PARAMS) for k in (0, 5, 10)
    ]
    for a, b in zip(whole, (np.concatenate(z) for z in zip(*parts, strict=True)), strict=True):
        np.testing.assert_array_equal(a, b)
    time, heading = whole
    np.testing.assert_array_equal(time[:2], 0.0)
    np.testing.assert_allclose(heading[:2], [np.arctan2(-0.05, 0.06), np.pi / 2])
    assert np.all(time[2:] > 0)
    # at the returned time the evader's point lies on the boundary of the region the pursuer
    # reaches along that heading (full thrust, then the cap), to the search's precision
    a = PARAMS.pursuer_max_accel
    for i in range(2, 12):
        t, th = time[i], heading[i]
        t_cap = min(t, time_to_cap_along(states[i, 2:4], th, PARAMS))
        centre = states[i, 0:2] + states[i, 2:4] * t
        reach = a * (t_cap * t - 0.5 * t_cap**2)
        point = states[i, 4:6] + velocity[i] * t
        assert np.hypot(*(point - centre)) == pytest.approx(reach, rel=1e-9, abs=1e-9)


def test_nash_pursuer_mask_forgets_only_selected_rows():
    dt = 0.01
    states = _random_states(3, seed=5)
    pursuer = NashPursuer(PARAMS, dt=dt)
    pursuer.reset(states)
    first = pursuer.act(states)
    moved = _advance(states, first, [0.4, 0.0], dt)
    pursuer.reset(moved, mask=np.array([False, True, False]))
    thrust = pursuer.act(moved)
    # Row 1 starts over (the Nash heading), rows 0 and 2 intercept their evader's course.
    np.testing.assert_allclose(thrust[1], PaperNashPursuer(PARAMS, dt=dt).act(moved[1]), atol=1e-12)
    assert not np.allclose(thrust[0], PaperNashPursuer(PARAMS, dt=dt).act(moved[0]), atol=1e-6)


def test_nash_pursuer_rejects_bad_smoothing():
    with pytest.raises(ValueError, match="smoothing"):
        NashPursuer(PARAMS, dt=0.01, smoothing=-1.0)


@pytest.mark.parametrize(
    "bad",
    [
        {"governor_gain": 0.0},
        {"governor_gain": np.nan},
        {"braking": 0.0},
        {"braking": 1.5},
        {"turn_tolerance": 0.0},
    ],
)
def test_nash_pursuer_rejects_bad_governor_settings(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        NashPursuer(PARAMS, dt=0.01, **bad)


def test_approach_speed_limit_is_the_side_step_line_then_a_braking_curve():
    from baselines.policies import approach_speed_limit

    gain, braking = 2.0, 0.5
    half = braking * PARAMS.pursuer_max_accel
    c_k = half / gain
    rho_k = c_k / gain
    near = np.linspace(0.0, rho_k, 7)
    np.testing.assert_allclose(approach_speed_limit(near, PARAMS, gain, braking), gain * near)
    far = np.array([rho_k, rho_k + 0.3, 4.0, 25.0])
    cap = approach_speed_limit(far, PARAMS, gain, braking)
    # On the curve, braking at `half` from the cap reaches the line at rho_k exactly.
    np.testing.assert_allclose(cap**2 - c_k**2, 2 * half * (far - rho_k), rtol=1e-12, atol=1e-15)
    assert np.all(np.diff(approach_speed_limit(np.linspace(0, 30, 301), PARAMS, gain)) > 0)


def _moving_evader_states(n: int, seed: int) -> np.ndarray:
    states = _random_states(n, seed)
    states[:, 4:6] += 2.0 * np.sign(states[:, 4:6])  # keep the evader away from the pursuer
    return states


def test_nash_pursuer_governs_only_after_the_evader_turns():
    """A straight-line evader never meets the governor; after a turn the closing speed is cut."""
    dt = 0.01
    # The pursuer rushes at the evader (speed v̄P along the line of sight, 1 m away) while the
    # evader runs across it; then the evader turns by 90 degrees, away along the line of sight.
    los = np.array([1.0, 0.0])
    x = _moving_evader_states(6, seed=6)
    x[:, 0:2] = x[:, 4:6] - los
    x[:, 2:4] = PARAMS.pursuer_max_speed * los
    w = PARAMS.evader_max_speed * np.array([0.0, 1.0])
    governed = NashPursuer(PARAMS, dt=dt, governor_gain=2.0)
    free = NashPursuer(PARAMS, dt=dt)  # the default: no governor
    for pursuer in (governed, free):
        pursuer.reset(x)
    turned = np.array([PARAMS.evader_max_speed, 0.0])
    for velocity in (w, w, w, turned):  # straight: the same thrust, governor or not
        thrust = governed.act(x)
        np.testing.assert_array_equal(thrust, free.act(x))
        x = _advance(x, thrust, velocity, dt)
    thrust = governed.act(x)
    assert not np.allclose(thrust, free.act(x))
    # Closing at about v̄P - v̄E = 1.5 m/s > the cap at 1 m: full braking along the line of sight.
    np.testing.assert_allclose(np.linalg.norm(thrust, axis=1), 1.0, rtol=1e-12)
    assert np.all(thrust @ los < -0.9)


def test_nash_governed_is_the_nash_pursuer_with_the_side_step_gain():
    """The "paper_governed" pursuer: the governor on at gain āP / (2 v̄E) unless given."""
    from baselines.policies import GovernedNashPursuer

    params = PARAMS.replace(pursuer_max_accel=3.0)
    pursuer = make_policy("paper_governed", "pursuer", params, dt=0.01)
    assert type(pursuer) is GovernedNashPursuer and pursuer.dt == 0.01
    assert pursuer.governor_gain == 3.0 / (2 * PARAMS.evader_max_speed)
    assert GovernedNashPursuer(params, 0.01, governor_gain=2.5, braking=0.3).braking == 0.3
    with pytest.raises(ValueError, match="no evader policy"):
        make_policy("paper_governed", "evader", params)
    # Until the evader turns it is "paper_replanned", step for step.
    states = _moving_evader_states(5, seed=3)
    free = NashPursuer(params, dt=0.01)
    x = states.copy()
    for _ in range(4):
        np.testing.assert_array_equal(pursuer.act(x), free.act(x))
        x[:, 4:6] += params.evader_max_speed * np.array([0.6, 0.8]) * 0.01


def _first_reach_by_full_scan(states, velocity, params, n_grid=20_000, n_bisect=60):
    """The definition, scanned densely from t = 0 (no lower bound, no windows, no Newton): the
    first time on a uniform grid up to a safe horizon at which the evader's point is within the
    pursuer's bang-coast reach along its direction from ``xP + vP t``, then bisection."""
    a, vmax = params.pursuer_max_accel, params.pursuer_max_speed

    def reachable(t):
        c = states[:, None, 0:2] + states[:, None, 2:4] * t[..., None]
        q = states[:, None, 4:6] + velocity[:, None, :] * t[..., None] - c
        th = np.arctan2(q[..., 1], q[..., 0])
        m = np.minimum(t, time_to_cap_along(states[:, None, 2:4], th, params))
        return a * (m * t - 0.5 * m * m) >= np.hypot(q[..., 0], q[..., 1])

    dist = np.hypot(*(states[:, 4:6] - states[:, 0:2]).T)
    horizon = 2 * vmax / a + (dist + 4 * vmax * vmax / a) / (vmax - params.evader_max_speed)
    grid = horizon[:, None] * np.linspace(0.0, 1.0, n_grid)
    hit = reachable(grid)
    first = np.argmax(hit, axis=1)
    assert np.all(hit[np.arange(len(states)), first]) and np.all(first > 0)
    lo = grid[np.arange(len(states)), first - 1]
    hi = grid[np.arange(len(states)), first]
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        inside = reachable(mid[:, None])[:, 0]
        lo, hi = np.where(inside, lo, mid), np.where(inside, mid, hi)
    return hi


def test_first_reach_equals_a_dense_scan_of_the_definition_from_time_zero():
    """The search skips the times before a lower bound and refines by Newton's method: neither
    may change the answer. Against a dense scan of the definition from t = 0 (20000 points,
    bisection), on random states, pursuers on and near the cap, evaders straight ahead of a
    capped pursuer (the contact where the evader's line passes ``xP + vP t``, where the gap is
    steep) and slow or motionless evaders; and the rows do not depend on the other rows."""
    from baselines import policies

    rng = np.random.default_rng(11)
    n = 60
    vmax, e = PARAMS.pursuer_max_speed, PARAMS.evader_max_speed
    states = np.concatenate([_random_states(n, seed=12) for _ in range(4)])
    at_cap = states[n : 2 * n, 2:4]
    at_cap *= vmax * rng.uniform(0.999, 1.0, (n, 1)) / np.hypot(*at_cap.T)[:, None]
    ahead = states[2 * n : 3 * n]  # a capped pursuer flying at the evader, a small offset
    ahead[:, 2:4] = vmax * policies._unit(ahead[:, 4:6] + rng.normal(0, 0.05, (n, 2)))
    angle = rng.uniform(-np.pi, np.pi, len(states))
    speed = e * np.concatenate([np.ones(3 * n), rng.uniform(0, 1, n)])
    speed[-5:] = 0.0
    velocity = speed[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1)
    time, heading = policies.first_reach(states, velocity, PARAMS)
    reference = _first_reach_by_full_scan(states, velocity, PARAMS.replace(capture_radius=0.0))
    np.testing.assert_allclose(time, reference, rtol=1e-9, atol=1e-12)
    odd = policies.first_reach(states[1::2], velocity[1::2], PARAMS)
    np.testing.assert_array_equal(odd[0], time[1::2])
    np.testing.assert_array_equal(odd[1], heading[1::2])
