"""In-step capture detection of `pe_env.dynamics.step`: exact first-contact times, no tunnelling."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pe_env import dynamics
from pe_env.dynamics import propagate, pursuer_motion, step
from pe_env.params import GameParams

PARAMS = GameParams(pursuer_max_accel=1.0, pursuer_max_speed=2.0, evader_max_speed=0.5,
                    capture_radius=0.1)  # fmt: skip


def one(state, thrust, evader_velocity, dt, params=PARAMS):
    """`step` on a single row given as flat sequences."""
    return step(
        np.array([state], dtype=float),
        np.array([thrust], dtype=float),
        np.array([evader_velocity], dtype=float),
        dt,
        params,
    )


def distance(states):
    states = np.asarray(states)
    return np.hypot(states[..., 4] - states[..., 0], states[..., 5] - states[..., 1])


def rotation(phi):
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


# --- hand-solved contacts ----------------------------------------------------------------------


@pytest.mark.parametrize("evader_speed", [0.0, 0.5])
@pytest.mark.parametrize("thrust", [0.0, 1.0])  # zero, or along v on the cap (straight as well)
@pytest.mark.parametrize("dt", [2.0, 0.25])
def test_head_on_at_the_cap(evader_speed: float, thrust: float, dt: float) -> None:
    vmax, r, gap = PARAMS.pursuer_max_speed, PARAMS.capture_radius, 3.0
    expected = (gap - r) / (vmax + evader_speed)  # 1.16 or 1.45
    state = np.array([[0.0, 0.0, vmax, 0.0, gap, 0.0]])
    u, w = np.array([[thrust, 0.0]]), np.array([[-evader_speed, 0.0]])
    t = 0.0
    for _ in range(100):
        result = step(state, u, w, dt, PARAMS)
        if result.captured[0]:
            break
        assert np.isnan(result.capture_time[0])
        state, t = result.state, t + dt
    assert result.captured[0]
    assert t + result.capture_time[0] == pytest.approx(expected, abs=1e-9)
    assert distance(result.state[0]) == pytest.approx(r, abs=1e-12)


@pytest.mark.parametrize("phi", [0.0, 0.7, -2.4])
def test_free_phase_contact(phi: float) -> None:
    a, r, gap, w = 1.0, 0.1, 1.6, 0.5
    # Pursuer from rest with full thrust toward an evader that approaches: a t²/2 + w t = gap - r.
    expected = (-w + math.sqrt(w * w + 2 * a * (gap - r))) / a
    assert expected < PARAMS.pursuer_max_speed / a  # before the cap: eq. (pt) all along
    rot, origin = rotation(phi), np.array([3.0, -1.0])
    evader = origin + rot @ [gap, 0.0]
    state = [*origin, 0.0, 0.0, *evader]
    result = one(state, rot @ [a, 0.0], rot @ [-w, 0.0], 2.0)
    assert result.captured[0]
    assert result.capture_time[0] == pytest.approx(expected, abs=1e-9)


def _reference_pursuer(v0, u, t, vmax):
    """Numerical pursuer position/velocity at t for a start on the cap with u·v0 >= 0."""
    u = np.asarray(u, dtype=float)

    def capped(_, y):
        v = y[2:]
        return [v[0], v[1], *(u - (u @ v) * v / (v @ v))]

    sol = solve_ivp(capped, (0, t), [0.0, 0.0, *v0], method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:2, -1], sol.y[2:, -1]


@pytest.mark.parametrize("evader_velocity", [(0.0, 0.0), (0.3, -0.1)])
def test_sliding_phase_contact(evader_velocity) -> None:
    vmax, r, t_star = 2.0, 0.1, 1.3
    v0, u = np.array([vmax, 0.0]), np.array([0.0, 1.0])  # on the cap, perpendicular thrust
    p, v = _reference_pursuer(v0, u, t_star, vmax)
    w = np.asarray(evader_velocity)
    # The evader is r ahead of the pursuer along its velocity at t*, and approached head-on.
    evader0 = p + r * v / np.linalg.norm(v) - w * t_star
    state = np.array([0.0, 0.0, *v0, *evader0])
    times = np.linspace(0.0, t_star - 1e-6, 20001)
    n = times.size
    before = propagate(np.tile(state, (n, 1)), np.tile(u, (n, 1)), np.tile(w, (n, 1)), times,
                       PARAMS)  # fmt: skip
    assert distance(before).min() > r  # t* is the first contact
    result = one(state, u, w, 2.0)
    assert result.captured[0]
    assert result.capture_time[0] == pytest.approx(t_star, abs=1e-9)


# --- no tunnelling, inside at start, near misses -----------------------------------------------


@pytest.mark.parametrize(
    ("offset", "evader_velocity", "expected"),
    [
        (0.03, (0.0, 0.0), (5.0 - 0.04) / 10.0),  # passes 0.03 from the evader's centre
        (0.0, (-0.5, 0.0), (5.0 - 0.05) / 10.5),  # they pass through each other
    ],
)
def test_no_tunnelling_in_one_big_step(offset, evader_velocity, expected) -> None:
    params = GameParams(1.0, 10.0, 0.5, 0.05)  # Scenario I's fast pursuer
    state = [0.0, 0.0, 10.0, 0.0, 5.0, offset]
    end = propagate(np.array([state]), [[0.0, 0.0]], [evader_velocity], 1.0, params)
    assert distance(end[0]) > 4.0  # far apart again at the end of the step
    result = one(state, [0.0, 0.0], evader_velocity, 1.0, params)
    assert result.captured[0]
    assert result.capture_time[0] == pytest.approx(expected, abs=1e-9)
    # Also when the pursuer accelerates (free phase, then the slide) across the evader's path.
    state = [0.0, 0.0, 9.0, 0.0, 5.0, offset]
    result = one(state, [1.0, 0.3], evader_velocity, 1.0, params)
    assert result.captured[0]
    times = np.linspace(0, 1, 200001)
    n = times.size
    path = propagate(np.tile(state, (n, 1)), np.tile([1.0, 0.3], (n, 1)),
                     np.tile(evader_velocity, (n, 1)), times, params)  # fmt: skip
    first = times[np.argmax(distance(path) <= 0.05)]
    assert abs(result.capture_time[0] - first) <= 1.0 / (n - 1)


@pytest.mark.parametrize("d0", [0.0, 0.05, 0.1])
def test_inside_the_radius_at_start_is_captured_at_zero(d0: float) -> None:
    state = [1.0, 1.0, 0.3, -0.4, 1.0 + d0 * 0.6, 1.0 + d0 * 0.8]
    result = one(state, [0.5, 0.5], [0.4, 0.0], 0.5)
    assert result.captured[0]
    assert result.capture_time[0] == 0.0
    np.testing.assert_array_equal(result.state[0], state)


@pytest.mark.parametrize("delta", [1e-9, -1e-9, 1e-6, -1e-6])
def test_near_misses(delta: float) -> None:
    vmax, r, gap = 2.0, 0.1, 1.0
    y0 = r + delta  # closest approach of the straight relative path, exactly
    half_chord = math.sqrt((r - y0) * (r + y0)) if delta < 0 else math.nan
    # Coasting at the cap past a stationary evader.
    result = one([0.0, 0.0, vmax, 0.0, gap, y0], [0.0, 0.0], [0.0, 0.0], 1.0)
    assert result.captured[0] == (delta < 0)
    if delta < 0:
        assert result.capture_time[0] == pytest.approx((gap - half_chord) / vmax, abs=1e-9)
    # Accelerating from rest (free phase, straight line): x(t) = a t²/2.
    result = one([0.0, 0.0, 0.0, 0.0, gap, y0], [1.0, 0.0], [0.0, 0.0], 1.9)
    assert result.captured[0] == (delta < 0)
    if delta < 0:
        assert result.capture_time[0] == pytest.approx(math.sqrt(2 * (gap - half_chord)), abs=1e-9)
    # Moving evader, linear relative motion at an angle.
    rot = rotation(0.9)
    rel_v = rot @ [-2.4, 0.0]
    result = one([0.0, 0.0, *(rot @ [1.9, 0.0]), *(rot @ [gap, y0]), ], [0.0, 0.0],
                 rot @ [-0.5, 0.0], 1.0)  # fmt: skip
    assert result.captured[0] == (delta < 0)
    if delta < 0:
        expected = (gap - half_chord) / np.linalg.norm(rel_v)
        assert result.capture_time[0] == pytest.approx(expected, abs=1e-9)


# --- against brute force ----------------------------------------------------------------------


def _random_rows(n: int, rng: np.random.Generator, params: GameParams, with_tau: bool = False):
    """Random states/controls/dt, each placed so that a contact near a random time τ is likely:
    at τ the distance is ``r (1 + ε)``, ε uniform in [-0.6, 1] (``r = 0``: exact hits at τ)."""
    vmax, r = params.pursuer_max_speed, params.capture_radius
    kind = rng.random(n)
    speed = np.where(kind < 0.3, vmax, np.where(kind < 0.45, 0.0, rng.uniform(0, vmax, n)))
    h, g, e, o = rng.uniform(-np.pi, np.pi, (4, n))
    v = speed[:, None] * np.stack((np.cos(h), np.sin(h)), 1)
    mag = np.where(rng.random(n) < 0.1, 0.0, rng.uniform(0, params.pursuer_max_accel, n))
    u = mag[:, None] * np.stack((np.cos(g), np.sin(g)), 1)
    w = rng.uniform(0, params.evader_max_speed, n)[:, None] * np.stack((np.cos(e), np.sin(e)), 1)
    dt = rng.uniform(0.05, 3.0, n)
    p = rng.uniform(-5, 5, (n, 2))
    tau = rng.uniform(0, 1, n) * dt
    p_tau, _ = pursuer_motion(p, v, u, tau, vmax)
    dist = r * (1.0 + rng.uniform(-0.6, 1.0, n))
    evader = p_tau + dist[:, None] * np.stack((np.cos(o), np.sin(o)), 1) - w * tau[:, None]
    state = np.concatenate((p, v, evader), axis=1)
    return (state, u, w, dt, tau) if with_tau else (state, u, w, dt)


def _brute_force(state, u, w, dt, params, samples=100_000):
    """First contact by dense sampling of the closed form (and bisection), one row at a time."""
    r = params.capture_radius
    n = state.shape[0]
    hit = np.zeros(n, dtype=bool)
    t_hit = np.full(n, np.nan)
    rate = np.full(n, np.nan)
    for i in range(n):
        times = np.linspace(0.0, dt[i], samples + 1)
        m = times.size
        path = propagate(np.tile(state[i], (m, 1)), np.tile(u[i], (m, 1)), np.tile(w[i], (m, 1)),
                         times, params)  # fmt: skip
        inside = distance(path) <= r
        if not inside.any():
            continue
        k = int(np.argmax(inside))
        hit[i] = True
        if k == 0:
            t_hit[i] = 0.0
            continue
        lo, hi = times[k - 1], times[k]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if (
                distance(propagate(state[i : i + 1], u[i : i + 1], w[i : i + 1], mid, params))[0]
                <= r
            ):
                hi = mid
            else:
                lo = mid
        t_hit[i] = hi
        s = propagate(state[i : i + 1], u[i : i + 1], w[i : i + 1], hi, params)[0]
        d = s[4:6] - s[0:2]
        rate[i] = d @ (w[i] - s[2:4]) / np.linalg.norm(d)  # d|d|/dt at the contact
    return hit, t_hit, rate


@pytest.mark.parametrize(
    ("radius", "seed", "stage"), [(0.1, 0, "advance"), (0.3, 1, "advance"), (0.1, 2, "grid")]
)
def test_first_contact_matches_brute_force(radius, seed, stage, monkeypatch) -> None:
    if stage == "grid":  # route every candidate through the fallback branch-and-bound search
        monkeypatch.setattr(dynamics, "_ADVANCE_ITERATIONS", 0)
    params = PARAMS.replace(capture_radius=radius)
    rng = np.random.default_rng(seed)
    state, u, w, dt = _random_rows(120, rng, params)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the search must resolve every row
        result = step(state, u, w, dt, params)
    hit, t_hit, rate = _brute_force(state, u, w, dt, params)
    assert 30 <= hit.sum() <= 110  # the sample has both contacts and misses
    missed_by_sampling = result.captured & ~hit
    assert not (hit & ~result.captured).any(), "a contact found by sampling was not detected"
    transversal = hit & (t_hit > 0) & (rate < -1e-3)
    assert transversal.sum() >= 25
    np.testing.assert_allclose(result.capture_time[transversal], t_hit[transversal], rtol=0,
                               atol=1e-9)  # fmt: skip
    # Grazing contacts: never later than the sampled one.
    assert np.all(result.capture_time[hit] <= t_hit[hit] + 1e-9)
    # Contacts between two samples (dips shorter than dt / 1e5): genuinely within the radius.
    if missed_by_sampling.any():
        assert missed_by_sampling.sum() <= 2
        assert np.all(distance(result.state[missed_by_sampling]) <= radius + 1e-12)


# --- batch consistency --------------------------------------------------------------------------


def test_batched_equals_row_by_row_and_state_is_propagate_at_capture() -> None:
    rng = np.random.default_rng(7)
    params = PARAMS
    state, u, w, dt = _random_rows(300, rng, params)
    # Far-away rows too, so the early-out paths are mixed in.
    state[::3, 4:6] += 50.0
    result = step(state, u, w, dt, params)
    assert 50 <= result.captured.sum() <= 250
    # Rows are independent: bit for bit the same alone as in the batch (the scalar and the
    # vectorised envs rely on it).
    for i in range(state.shape[0]):
        row = step(state[i : i + 1], u[i : i + 1], w[i : i + 1], dt[i], params)
        assert row.captured[0] == result.captured[i]
        np.testing.assert_array_equal(row.capture_time[0], result.capture_time[i])
        np.testing.assert_array_equal(row.state[0], result.state[i])
    t = np.where(result.captured, result.capture_time, dt)
    np.testing.assert_array_equal(propagate(state, u, w, t, params), result.state)
    captured = result.captured
    d = distance(result.state[captured])
    assert np.all(d <= params.capture_radius + 1e-12)
    later = captured & (result.capture_time > 0)
    assert np.all(distance(result.state[later]) >= params.capture_radius - 1e-12)
    assert np.all(distance(result.state[~captured]) > params.capture_radius)


def test_per_row_dt_and_zero_dt() -> None:
    state = np.array([[0.0, 0.0, 2.0, 0.0, 1.0, 0.0]] * 3)
    u, w = np.zeros((3, 2)), np.zeros((3, 2))
    result = step(state, u, w, np.array([0.0, 0.2, 1.0]), PARAMS)
    assert result.captured.tolist() == [False, False, True]
    assert result.capture_time[2] == pytest.approx(0.45, abs=1e-12)
    # dt = 0 leaves the state as it is (a speed on the cap is only put a few ulps inside it).
    np.testing.assert_allclose(result.state[0], state[0], rtol=1e-14, atol=0)
    np.testing.assert_allclose(result.state[1], [0.4, 0.0, 2.0, 0.0, 1.0, 0.0], atol=1e-14)


# --- point capture -----------------------------------------------------------------------------


def test_point_capture_radius_zero() -> None:
    params = PARAMS.replace(capture_radius=0.0)
    state = np.array(
        [
            [0.0, 0.0, 2.0, 0.0, 1.0, 0.0],  # head-on, coasting: t = 0.5
            [0.0, 0.0, 2.0, 0.0, 1.0, 0.0],  # head-on, evader approaching: t = 1 / 2.5
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],  # from rest along the axis: t = sqrt(2)
            [0.0, 0.0, 2.0, 0.0, 1.0, 1e-6],  # passes 1e-6 away: no capture
            [0.3, 0.3, 1.0, 1.0, 0.3, 0.3],  # same point at t = 0
            [0.0, 0.0, 1.2, 1.6, 1.0, 1.0],  # generic miss
        ]
    )
    u = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.2, -0.5]])
    w = np.array([[0.0, 0.0], [-0.5, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.1, 0.1]])
    result = step(state, u, w, 2.0, params)
    assert result.captured.tolist() == [True, True, True, False, True, False]
    np.testing.assert_allclose(result.capture_time[[0, 1, 2, 4]], [0.5, 0.4, math.sqrt(2), 0.0],
                               rtol=0, atol=1e-12)  # fmt: skip
    assert np.all(np.isfinite(result.state))


@pytest.mark.parametrize("stage", ["advance", "grid"])
def test_point_capture_of_exact_random_hits(stage, monkeypatch) -> None:
    """r = 0: evaders put exactly on the pursuer's path (free, sliding, crossing the cap) at a
    random time τ are captured, at τ: exact hits within rounding are not stepped over."""
    if stage == "grid":
        monkeypatch.setattr(dynamics, "_ADVANCE_ITERATIONS", 0)
    params = PARAMS.replace(capture_radius=0.0)
    state, u, w, dt, tau = _random_rows(400, np.random.default_rng(11), params, with_tau=True)
    result = step(state, u, w, dt, params)
    assert result.captured.all()
    assert np.all(distance(result.state) <= 1e-12)
    # The paths may cross elsewhere too (then earlier), but mostly they meet only at τ.
    assert np.all(result.capture_time <= tau + 1e-9)
    assert np.mean(np.abs(result.capture_time - tau) <= 1e-9) > 0.95
