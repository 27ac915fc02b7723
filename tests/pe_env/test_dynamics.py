"""Closed-form pursuer dynamics of `pe_env.dynamics` against the paper and numerical integration.

Equations cited from the paper: (pt) free-phase position, (vpt) free-phase velocity, (tptp) time
to the cap along a heading, (op') straight coasting at the cap after ``t_θ``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from pe_env import dynamics
from pe_env.dynamics import (
    StepResult,
    project_to_unit_disk,
    propagate,
    pursuer_motion,
    scaled_unit_disk,
    step,
    step_one,
    time_to_max_speed,
)
from pe_env.params import GameParams
from tests._common import SCENARIO_II_POINT as SCENARIO_II  # ā = 1, v̄_P = 2, v̄_E = 0.5


def reference_motion(p0, v0, u, times, vmax):
    """Independent numerical solution of the projected dynamics (scipy DOP853, rtol=atol=1e-12).

    Free phase ``p' = v, v' = u`` until the event ``|v| = v̄`` (crossing upward), then the capped
    phase ``v' = u - (u·v) v / |v|²`` (the tangential part of the thrust). Starts in the capped
    phase when on the cap with ``u·v >= 0``. Returns positions and velocities at ``times``.
    """
    p0, v0, u = (np.asarray(x, dtype=float) for x in (p0, v0, u))
    times = np.atleast_1d(np.asarray(times, dtype=float))
    t_end = float(times.max())
    kw = dict(method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)

    def free(t, y):
        return [y[2], y[3], u[0], u[1]]

    def capped(t, y):
        v = y[2:]
        return [v[0], v[1], *(u - (u @ v) * v / (v @ v))]

    def hits_cap(t, y):
        return y[2] ** 2 + y[3] ** 2 - vmax**2

    hits_cap.terminal = True
    hits_cap.direction = 1.0

    on_cap = np.hypot(*v0) >= vmax * (1 - 1e-12) and u @ v0 >= 0 and np.any(u != 0)
    pieces = []  # (t_start, t_stop, dense solution)
    y0, t0 = np.concatenate((p0, v0)), 0.0
    if not on_cap:
        sol = solve_ivp(free, (0.0, t_end), y0, events=hits_cap, **kw)
        pieces.append((0.0, sol.t[-1], sol.sol))
        if sol.status == 1:  # reached the cap
            t0, y0, on_cap = sol.t_events[0][0], sol.y_events[0][0], True
        else:
            t0 = t_end
    if on_cap and t0 < t_end:
        sol = solve_ivp(capped, (t0, t_end), y0, **kw)
        pieces.append((t0, t_end, sol.sol))
    out = np.empty((times.size, 4))
    for i, t in enumerate(times):
        for start, stop, dense in pieces:
            if start <= t <= stop:
                out[i] = dense(t) if stop > start else y0
                break
        else:  # t == 0 with an immediately capped phase
            out[i] = np.concatenate((p0, v0))
    return out[:, :2], out[:, 2:]


def free_eq_pt(p0, v0, a_max, theta, t):
    """Eq. (pt) and eq. (vpt): full thrust ā along heading θ, before the cap."""
    direction = np.array([math.cos(theta), math.sin(theta)])
    t = np.asarray(t, dtype=float)[..., None]
    return p0 + v0 * t + 0.5 * a_max * direction * t**2, v0 + a_max * direction * t


def t_theta(v0, a_max, vmax, theta):
    """Eq. (tptp): time to reach the cap under full thrust along θ."""
    c, s = math.cos(theta), math.sin(theta)
    return (math.sqrt(vmax**2 - (v0[0] * s - v0[1] * c) ** 2) - (v0[0] * c + v0[1] * s)) / a_max


def far_state(p, v):
    """One-row state with the evader far away (no capture possible)."""
    return np.array([[p[0], p[1], v[0], v[1], p[0] + 1e6, p[1] + 1e6]])


# --- eq. (pt), eq. (tptp), eq. (op') -----------------------------------------------------------


@pytest.mark.parametrize("theta", [0.0, 0.7, math.pi / 2, 2.5, -2.0])
@pytest.mark.parametrize("dt", [0.05, 0.1, 0.3, 0.77])
def test_full_thrust_reproduces_eq_pt_until_saturation(theta: float, dt: float) -> None:
    params = SCENARIO_II
    p0, v0 = np.array([0.3, -0.2]), np.array([0.0, 1.0])  # Scenario II's initial velocity
    a, vmax = params.pursuer_max_accel, params.pursuer_max_speed
    u = a * np.array([[math.cos(theta), math.sin(theta)]])
    t_sat = t_theta(v0, a, vmax, theta)
    assert time_to_max_speed(v0, u[0], vmax) == pytest.approx(t_sat, abs=1e-12)
    state, t = far_state(p0, v0), 0.0
    while t + dt <= t_sat:
        result = step(state, u, np.zeros((1, 2)), dt, params)
        assert not result.captured[0]
        state, t = result.state, t + dt
        p_ref, v_ref = free_eq_pt(p0, v0, a, theta, t)
        np.testing.assert_allclose(state[0, :2], p_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(state[0, 2:4], v_ref, rtol=0, atol=1e-9)
        assert np.hypot(*state[0, 2:4]) < vmax
    # The step that straddles t_θ: eq. (pt) holds up to t_θ, where the speed is the cap ...
    p_sat, v_sat = pursuer_motion(state[:, :2], state[:, 2:4], u, t_sat - t, vmax)
    p_ref, v_ref = free_eq_pt(p0, v0, a, theta, t_sat)
    np.testing.assert_allclose(p_sat[0], p_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v_sat[0], v_ref, rtol=0, atol=1e-9)
    assert np.hypot(*v_sat[0]) == pytest.approx(vmax, rel=1e-12)
    # ... and the whole straddling step matches the numerical solution (free, then capped).
    end = step(state, u, np.zeros((1, 2)), dt, params).state
    p_num, v_num = reference_motion(state[0, :2], state[0, 2:4], u[0], dt, vmax)
    np.testing.assert_allclose(end[0, :2], p_num[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(end[0, 2:4], v_num[0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("theta", [0.3, math.pi / 2, -2.8])
@pytest.mark.parametrize("dt", [0.1, 0.45])
def test_zero_thrust_at_the_cap_coasts_as_eq_op_prime(theta: float, dt: float) -> None:
    params = SCENARIO_II
    p0, v0 = np.zeros(2), np.array([0.0, 1.0])
    a, vmax = params.pursuer_max_accel, params.pursuer_max_speed
    direction = np.array([math.cos(theta), math.sin(theta)])
    t_sat = t_theta(v0, a, vmax, theta)
    p, v = pursuer_motion(p0[None], v0[None], a * direction[None], t_sat, vmax)
    state, t = np.concatenate((p, v, p + 1e6), axis=1), t_sat
    for _ in range(12):
        state = step(state, np.zeros((1, 2)), np.zeros((1, 2)), dt, params).state
        t += dt
        # eq. (op'): x = x0 + v0 t + ½ ā cos θ (2 t t_θ - t_θ²), same for y with sin θ.
        p_ref = p0 + v0 * t + 0.5 * a * direction * (2 * t * t_sat - t_sat**2)
        np.testing.assert_allclose(state[0, :2], p_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(state[0, 2:4], v0 + a * direction * t_sat, rtol=0, atol=1e-9)


# --- against numerical integration ------------------------------------------------------------


def _cases() -> list[tuple[str, list[float], list[float], float]]:
    vmax = 2.0
    cases = [
        ("free only", [0.3, -0.4], [0.5, 0.2], 1.0),
        ("free then cap, tangential thrust", [0.0, 1.0], [1.0, 0.0], 6.0),
        ("rest, past saturation", [0.0, 0.0], [-0.6, 0.8], 5.0),
        ("on cap, thrust along v", [vmax, 0.0], [1.0, 0.0], 3.0),
        ("on cap, perpendicular thrust", [0.0, vmax], [1.0, 0.0], 4.0),
        ("on cap, oblique outward thrust", [vmax * 0.6, vmax * 0.8], [0.9, -0.3], 7.0),
        ("on cap, inward thrust (dips, comes back)", [vmax, 0.0], [-0.6, 0.8], 6.0),
        ("on cap, thrust against v", [0.0, -vmax], [0.0, 1.0], 5.0),
        ("weak thrust on cap", [vmax * 0.8, -vmax * 0.6], [1e-4, 2e-4], 9.0),
        ("near the cap, thrust at 100°", [1.999, 0.0], [-0.17, 0.98], 4.0),
    ]
    rng = np.random.default_rng(1234)
    for i in range(14):
        speed = vmax * (1.0 if i % 3 == 0 else rng.uniform(0, 1))
        h, g = rng.uniform(-np.pi, np.pi, 2)
        v = speed * np.array([math.cos(h), math.sin(h)])
        u = rng.uniform(0, 1) * np.array([math.cos(g), math.sin(g)])
        cases.append((f"random {i}", v.tolist(), u.tolist(), float(rng.uniform(0.1, 8.0))))
    return cases


@pytest.mark.parametrize(("name", "v0", "u", "horizon"), _cases(), ids=lambda x: str(x))
def test_constant_control_matches_numerical_integration(name, v0, u, horizon) -> None:
    vmax = 2.0
    p0 = np.array([1.5, -0.5])
    times = np.linspace(0.0, horizon, 9)
    p_num, v_num = reference_motion(p0, v0, u, times, vmax)
    n = times.size
    p, v = pursuer_motion(np.tile(p0, (n, 1)), np.tile(v0, (n, 1)), np.tile(u, (n, 1)), times, vmax)
    np.testing.assert_allclose(p, p_num, rtol=0, atol=1e-7, err_msg=name)
    np.testing.assert_allclose(v, v_num, rtol=0, atol=1e-7, err_msg=name)
    # The same through `propagate` and through a sequence of `step`s.
    state = np.tile(np.concatenate((p0, v0, p0 + 1e6)), (n, 1))
    out = propagate(state, np.tile(u, (n, 1)), np.zeros((n, 2)), times, GameParams(1.0, vmax))
    np.testing.assert_allclose(out[:, :4], np.concatenate((p_num, v_num), axis=1), atol=1e-7)
    s = state[:1]
    for k in range(1, n):
        result = step(s, np.array([u]), np.zeros((1, 2)), times[k] - times[k - 1], GameParams())
        s = result.state
        np.testing.assert_allclose(s[0, :2], p_num[k], rtol=0, atol=1e-7, err_msg=name)
        np.testing.assert_allclose(s[0, 2:4], v_num[k], rtol=0, atol=1e-7, err_msg=name)


def test_reference_integrator_is_not_trivially_equal() -> None:
    """The comparison above can fail: a wrong cap (or no cap) is far off the reference."""
    p_num, _ = reference_motion([0, 0], [0.0, 2.0], [1.0, 0.0], [4.0], 2.0)
    p_uncapped = np.array([0.5 * 16.0, 8.0])
    assert np.abs(p_num[0] - p_uncapped).max() > 1.0
    p, _ = pursuer_motion([[0, 0]], [[0.0, 2.0]], [[1.0, 0.0]], 4.0, 2.2)
    assert np.abs(p[0] - p_num[0]).max() > 1e-3


# --- properties ------------------------------------------------------------------------------

VMAX = 2.0
finite = dict(allow_nan=False, allow_infinity=False)
coords = st.floats(-50.0, 50.0, **finite)
unit = st.floats(0.0, 1.0, **finite)
angles = st.floats(-math.pi, math.pi, **finite)
durations = st.floats(0.0, 10.0, **finite)


@st.composite
def pursuer_rows(draw):
    """(p0, v0, u): speeds anywhere in [0, v̄] with extra weight on 0 and on the cap itself."""
    p = np.array([draw(coords), draw(coords)])
    speed = draw(st.one_of(st.just(0.0), st.just(VMAX), unit.map(lambda x: x * VMAX)))
    h = draw(angles)
    v = speed * np.array([math.cos(h), math.sin(h)])
    mag = draw(st.one_of(st.just(0.0), st.just(1.0), unit))
    g = draw(st.one_of(angles, st.just(h), st.just(h + math.pi / 2), st.just(h + math.pi)))
    u = mag * np.array([math.cos(g), math.sin(g)])
    return p, v, u


@settings(max_examples=300, deadline=None)
@given(pursuer_rows(), durations)
def test_speed_never_above_the_cap(row, t) -> None:
    p, v, u = row
    p1, v1 = pursuer_motion(p[None], v[None], u[None], t, VMAX)
    assert np.all(np.isfinite(p1)) and np.all(np.isfinite(v1))
    assert np.hypot(*v1[0]) <= VMAX
    assert math.sqrt(v1[0] @ v1[0]) <= VMAX
    assert np.linalg.norm(v1[0]) <= VMAX


@settings(max_examples=200, deadline=None)
@given(pursuer_rows(), durations, coords, coords, angles)
def test_translation_and_rotation_equivariance(row, t, sx, sy, phi) -> None:
    p, v, u = row
    p1, v1 = pursuer_motion(p[None], v[None], u[None], t, VMAX)
    shift = np.array([sx, sy])
    p2, v2 = pursuer_motion((p + shift)[None], v[None], u[None], t, VMAX)
    np.testing.assert_allclose(p2[0], p1[0] + shift, rtol=0, atol=1e-9 * (1 + np.abs(p).max()))
    np.testing.assert_array_equal(v2, v1)
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    p3, v3 = pursuer_motion((rot @ p)[None], (rot @ v)[None], (rot @ u)[None], t, VMAX)
    np.testing.assert_allclose(p3[0], rot @ p1[0], rtol=0, atol=1e-9 * (1 + np.abs(p).max() + t))
    np.testing.assert_allclose(v3[0], rot @ v1[0], rtol=0, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(pursuer_rows(), durations, angles, unit)
def test_one_step_equals_two_half_steps(row, dt, e_angle, e_speed) -> None:
    p, v, u = row
    w = 0.5 * e_speed * np.array([[math.cos(e_angle), math.sin(e_angle)]])
    params = GameParams(1.0, VMAX, 0.5, 0.0)  # point capture, agents 1e6 apart: no capture
    state = np.concatenate((p, v, p + 1e6))[None]
    one = step(state, u[None], w, dt, params)
    half = step(state, u[None], w, dt / 2, params)
    two = step(half.state, u[None], w, dt / 2, params)
    assert not (one.captured[0] or half.captured[0] or two.captured[0])
    scale = 1 + np.abs(p).max()
    np.testing.assert_allclose(two.state[0, :2], one.state[0, :2], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(two.state[0, 2:4], one.state[0, 2:4], rtol=0, atol=1e-9)
    np.testing.assert_allclose(two.state[0, 4:], one.state[0, 4:], rtol=0, atol=1e-9)


# --- degenerate inputs -----------------------------------------------------------------------


def test_degenerate_inputs() -> None:
    vmax = 2.0
    p0 = np.array([1.0, 2.0])
    t = 1.7
    rows = {
        "rest, no thrust": ([0.0, 0.0], [0.0, 0.0]),
        "rest, thrust": ([0.0, 0.0], [0.0, 1.0]),
        "below cap, no thrust": ([0.3, 0.4], [0.0, 0.0]),
        "cap, no thrust": ([vmax, 0.0], [0.0, 0.0]),
        "cap, along": ([0.0, vmax], [0.0, 0.8]),
        "cap, against": ([0.0, vmax], [0.0, -0.8]),
        "cap, perpendicular": ([0.0, vmax], [0.8, 0.0]),
        "cap, perpendicular (other side)": ([0.0, vmax], [-0.8, 0.0]),
        "cap, tiny thrust": ([vmax, 0.0], [1e-300, 1e-300]),
        "above cap by rounding, no thrust": ([vmax * (1 + 1e-15), 0.0], [0.0, 0.0]),
        "above cap by rounding, thrust": ([vmax * (1 + 1e-15), 0.0], [0.0, 1.0]),
    }
    v0 = np.array([r[0] for r in rows.values()])
    u = np.array([r[1] for r in rows.values()])
    n = len(rows)
    p, v = pursuer_motion(np.tile(p0, (n, 1)), v0, u, t, vmax)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(v))
    assert np.all(np.hypot(v[:, 0], v[:, 1]) <= vmax)
    got = {name: (p[i], v[i]) for i, name in enumerate(rows)}
    np.testing.assert_array_equal(got["rest, no thrust"][0], p0)
    np.testing.assert_array_equal(got["rest, no thrust"][1], [0.0, 0.0])
    np.testing.assert_allclose(got["rest, thrust"][0], p0 + np.array([0.0, 0.5 * t**2]), atol=1e-12)
    np.testing.assert_allclose(got["below cap, no thrust"][0], p0 + t * np.array([0.3, 0.4]))
    for name in ("cap, no thrust", "cap, tiny thrust", "above cap by rounding, no thrust"):
        np.testing.assert_allclose(got[name][0], p0 + np.array([vmax * t, 0.0]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(got[name][1], [vmax, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        got["cap, along"][0], p0 + np.array([0.0, vmax * t]), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(got["cap, along"][1], [0.0, vmax], rtol=0, atol=1e-12)
    # Against: free deceleration (eq. (pt) with the speed below the cap) for t < 2 v̄ / |u| = 5.
    np.testing.assert_allclose(
        got["cap, against"][0], p0 + np.array([0.0, vmax * t - 0.4 * t**2]), rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(got["cap, against"][1], [0.0, vmax - 0.8 * t], atol=1e-12)
    for name in ("cap, perpendicular", "cap, perpendicular (other side)"):
        p_num, v_num = reference_motion(p0, v0[list(rows).index(name)], u[list(rows).index(name)],
                                        t, vmax)  # fmt: skip
        np.testing.assert_allclose(got[name][0], p_num[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(got[name][1], v_num[0], rtol=0, atol=1e-9)
    assert got["cap, perpendicular"][0][0] > p0[0]  # turns toward the thrust
    assert got["cap, perpendicular (other side)"][0][0] < p0[0]
    # t = 0 returns the input (speeds above the cap put back on it).
    p_zero, v_zero = pursuer_motion(np.tile(p0, (n, 1)), v0, u, 0.0, vmax)
    np.testing.assert_array_equal(p_zero, np.tile(p0, (n, 1)))
    np.testing.assert_allclose(v_zero, v0, rtol=1e-14, atol=0)


def test_time_to_max_speed_special_cases() -> None:
    v = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    u = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-0.5, 0.0], [0.0, 0.0], [0.0, 0.0]])
    t = time_to_max_speed(v, u, 2.0)
    np.testing.assert_allclose(t[:4], [2.0, 0.0, 0.0, 8.0], rtol=1e-15, atol=0)
    assert np.isinf(t[4]) and np.isinf(t[5])


def test_project_to_unit_disk() -> None:
    a = np.array([[0.3, 0.4], [3.0, 4.0], [0.0, 0.0], [1.0, 0.0], [-1e-300, 0.0], [1e10, -1e10]])
    out = project_to_unit_disk(a)
    np.testing.assert_array_equal(out[[0, 2, 3, 4]], a[[0, 2, 3, 4]])
    np.testing.assert_allclose(out[1], [0.6, 0.8], rtol=1e-15)
    np.testing.assert_allclose(out[5], [math.sqrt(0.5), -math.sqrt(0.5)], rtol=1e-15)
    assert a[1, 0] == 3.0  # input untouched
    assert project_to_unit_disk(np.array([2.0, 0.0])).tolist() == [1.0, 0.0]


def test_shapes_and_layout() -> None:
    rng = np.random.default_rng(0)
    n = 5
    state = rng.normal(size=(n, 6))
    state[:, 2:4] *= 0.5
    u, w = rng.normal(size=(n, 2)) * 0.3, rng.normal(size=(n, 2)) * 0.1
    params = GameParams(capture_radius=0.0)
    result = step(state, u, w, 0.1, params)
    assert isinstance(result, StepResult)
    assert result.state.shape == (n, 6) and result.state.dtype == np.float64
    assert result.captured.shape == (n,) and result.captured.dtype == bool
    assert result.capture_time.shape == (n,) and np.isnan(result.capture_time).all()
    # Per-row dt, C- and F-ordered inputs and lists give the same numbers.
    dts = np.full(n, 0.1)
    for s in (np.asfortranarray(state), state.tolist()):
        np.testing.assert_array_equal(step(s, u, w, dts, params).state, result.state)
    np.testing.assert_array_equal(propagate(state, u, w, 0.1, params), result.state)
    with pytest.raises(ValueError, match=r"state must have shape \(N, 6\)"):
        step(state[:, :4], u, w, 0.1, params)
    with pytest.raises(ValueError, match="thrust and evader_velocity must have shape"):
        step(state, u[:3], w, 0.1, params)
    empty = step(np.zeros((0, 6)), np.zeros((0, 2)), np.zeros((0, 2)), 0.1, params)
    assert empty.state.shape == (0, 6) and empty.captured.shape == (0,)


# --- the scalar path -------------------------------------------------------------------------


def _bits(values) -> list[int]:
    return np.asarray(values, dtype=np.float64).view(np.int64).tolist()


def _assert_step_one_is_step(state, u, w, dt, params) -> None:
    """`step_one` on floats gives row 0 of `step` on the one-row batch, bit for bit."""
    batch = step(np.array([state]), np.array([u]), np.array([w]), dt, params)
    got, captured, capture_time = step_one(
        tuple(map(float, state)), tuple(map(float, u)), tuple(map(float, w)), float(dt), params
    )
    assert all(type(c) is float for c in got) and type(captured) is bool
    assert _bits(got) == _bits(batch.state[0])
    assert captured == batch.captured[0]
    assert _bits([capture_time]) == _bits(batch.capture_time[:1])


@settings(max_examples=400, deadline=None)
@given(pursuer_rows(), durations, angles, unit, st.floats(0.0, 3.0, **finite), angles)
def test_step_one_is_step_bit_for_bit(row, dt, e_angle, e_speed, gap, bearing) -> None:
    p, v, u = row
    params = GameParams(1.0, VMAX, 0.5, 0.1)
    w = 0.5 * e_speed * np.array([math.cos(e_angle), math.sin(e_angle)])
    # The evader from just beyond the capture radius (captures inside the step) to far away.
    e = p + (0.1 + gap * (1.0 + dt)) * np.array([math.cos(bearing), math.sin(bearing)])
    _assert_step_one_is_step(np.concatenate((p, v, e)), u, w, dt, params)


def test_step_one_on_degenerate_rows_and_captures() -> None:
    params = GameParams(1.0, VMAX, 0.5, 0.05)
    far = [40.0, -30.0]
    for v, u in (
        ([0.0, 0.0], [0.0, 0.0]),
        ([VMAX, 0.0], [0.0, 0.0]),
        ([0.0, VMAX], [0.8, 0.0]),
        ([0.0, VMAX], [0.0, -0.8]),
        ([VMAX, 0.0], [1e-300, 1e-300]),
        ([VMAX * (1 + 1e-15), 0.0], [0.0, 0.0]),
        ([VMAX * (1 + 1e-15), 0.0], [0.0, 1.0]),
        ([1.99, 0.0], [1.0, 0.0]),  # crosses the cap within the step
    ):
        for dt in (0.0, 0.01, 1.7):
            _assert_step_one_is_step([1.0, 2.0, *v, *far], u, [0.3, 0.1], dt, params)
    # Head-on: captured within the step, through the batched search.
    _assert_step_one_is_step([0.0, 0.0, 1.0, 0.0, 0.1, 0.0], [1.0, 0.0], [0.0, 0.0], 0.1, params)
    _, captured, capture_time = step_one(
        (0.0, 0.0, 1.0, 0.0, 0.1, 0.0), (1.0, 0.0), (0.0, 0.0), 0.1, params
    )
    assert captured and 0.0 < capture_time < 0.1


# --- blocks of the batched kernels ---------------------------------------------------------------


def test_scaled_unit_disk_is_the_projection_times_the_scale_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    n = dynamics._CHUNK + 33  # two blocks
    a = rng.standard_normal((n, 2)) * rng.choice([1e-3, 0.5, 1.0, 3.0], (n, 1))
    a[:4] = [[1.0, 0.0], [0.6, 0.8], [3.0, -4.0], [-0.0, 0.0]]
    for values in (a, a.astype(np.float32), np.ascontiguousarray(a.T).T):
        wide = values.astype(np.float64)
        norm = np.sqrt(np.maximum(wide[:, 0] * wide[:, 0] + wide[:, 1] * wide[:, 1], 1.0))
        unit = wide / norm[:, None]
        np.testing.assert_array_equal(project_to_unit_disk(values), unit)
        for scale in (1.0, 0.5, 1.7):
            got = scaled_unit_disk(values, scale)
            assert got.shape == (n, 2) and got.dtype == np.float64 and got.flags.f_contiguous
            assert _bits(got) == _bits(scale * unit)
    np.testing.assert_array_equal(project_to_unit_disk(a[:6].reshape(3, 2, 2)),
                                  project_to_unit_disk(a[:6]).reshape(3, 2, 2))  # fmt: skip
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        scaled_unit_disk(np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        project_to_unit_disk(np.zeros(3))


def test_a_batch_of_several_blocks_is_its_slices_bit_for_bit() -> None:
    """Rows that touch the cap are finished for the whole batch after the blocks' free phases;
    the result of each row is still that of any slice holding it (and of step_one)."""
    rng = np.random.default_rng(5)
    n = 2 * dynamics._CHUNK + 101
    params = GameParams(1.0, VMAX, 0.5, 0.1)
    heading = rng.uniform(-math.pi, math.pi, n)
    speed = np.where(rng.random(n) < 0.6, VMAX, rng.uniform(0.0, VMAX, n))
    speed[rng.random(n) < 0.1] = VMAX * (1 - 1e-15)  # on the cap up to rounding
    state = np.zeros((n, 6))
    state[:, 0:2] = rng.uniform(-5.0, 5.0, (n, 2))
    state[:, 2] = speed * np.cos(heading)
    state[:, 3] = speed * np.sin(heading)
    bearing = rng.uniform(-math.pi, math.pi, n)
    gap = np.where(rng.random(n) < 0.2, rng.uniform(0.1, 0.2, n), rng.uniform(0.2, 20.0, n))
    state[:, 4] = state[:, 0] + gap * np.cos(bearing)
    state[:, 5] = state[:, 1] + gap * np.sin(bearing)
    u = project_to_unit_disk(rng.uniform(-1.5, 1.5, (n, 2)))
    u[rng.random(n) < 0.05] = 0.0
    w = 0.5 * project_to_unit_disk(rng.uniform(-1.5, 1.5, (n, 2)))
    dt = 0.05
    result = step(state, u, w, dt, params)
    assert 20 < result.captured.sum() < n // 4
    for lo in range(0, n, 1999):
        piece = step(state[lo : lo + 1999], u[lo : lo + 1999], w[lo : lo + 1999], dt, params)
        assert _bits(piece.state) == _bits(result.state[lo : lo + 1999])
        assert _bits(piece.capture_time) == _bits(result.capture_time[lo : lo + 1999])
    sample = rng.choice(n, 400, replace=False).tolist()
    for i in [*np.flatnonzero(result.captured)[:20].tolist(), *sample, dynamics._CHUNK, n - 1]:
        got, captured, capture_time = step_one(
            tuple(state[i].tolist()), tuple(u[i].tolist()), tuple(w[i].tolist()), dt, params
        )
        assert _bits(got) == _bits(result.state[i]) and captured == result.captured[i]
        assert _bits([capture_time]) == _bits(result.capture_time[i : i + 1])
    np.testing.assert_array_equal(
        propagate(state, u, w, np.where(result.captured, result.capture_time, dt), params),
        result.state,
    )
