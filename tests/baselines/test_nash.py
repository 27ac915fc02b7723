"""Tests of ``baselines.nash``: the brute-force reference, the paper's numbers, invariances, the
consistency of the equilibrium headings and the HJI equation (eq. (hji)).

The reference (``tests/bruteforce.py``) implements the definition of the value (docs/paper.md,
"What the value is") with polygons and a rigorous branch and bound over time; it shares no code
with the solver.
"""

from __future__ import annotations

import math
import os
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines import nash
from baselines.nash import (
    NashSolution,
    hamiltonian_gap,
    hji_residual,
    intercept_time,
    pursuer_reachable_boundary,
    solve,
    time_to_cap_along,
    value,
)
from baselines.numerics import quartic_roots_batch
from pe_env.dynamics import time_to_max_speed
from pe_env.params import SCENARIOS, GameParams
from tests._common import SCENARIO_II_POINT as P_II
from tests.bruteforce import bang_coast_position, brute_force_value

REL_TOL = 1e-5
# Hypothesis examples per property (raise it for a longer search).
EXAMPLES = int(os.environ.get("NASH_TEST_EXAMPLES", "60"))
# The counterexample states of docs/paper.md ("What the value is") (āP = 1, v̄P = 4, v̄E = 0.3).
NOTES_PARAMS = GameParams(1.0, 4.0, 0.3, 0.0)
ITEM3 = np.array([0.0, 0.0, -1.01629, -2.64502, -1.77054, -4.58288])
ITEM5 = np.array([0.0, 0.0, 0.095, -3.11, 0.07, -3.225])


def _velocity(rng, n, speed):
    angle = rng.uniform(-np.pi, np.pi, n)
    return np.stack([speed * np.cos(angle), speed * np.sin(angle)], axis=1), angle


def make_states(kind: str, n: int, seed: int, params: GameParams) -> np.ndarray:
    """Deterministic random states of one family (positions of P offset at random)."""
    rng = np.random.default_rng(seed)
    vm, ve = params.pursuer_max_speed, params.evader_max_speed
    scale = vm * vm / params.pursuer_max_accel  # the natural length of the game
    x = np.zeros((n, 6))
    if kind == "broad":  # anywhere within a few natural lengths, any velocity
        x[:, 2:4], _ = _velocity(rng, n, vm * np.sqrt(rng.uniform(0, 1, n)))
        x[:, 4:6] = rng.uniform(-1.5, 1.5, (n, 2)) * scale
    elif kind == "close":  # close range, high closing speed (pursuer near its cap, at E)
        x[:, 2:4], ang = _velocity(rng, n, vm * rng.uniform(0.7, 1.0, n))
        dist = rng.uniform(0.005, 0.25, n) * scale
        off = ang + rng.normal(0, 0.4, n)
        x[:, 4] = dist * np.cos(off)
        x[:, 5] = dist * np.sin(off)
    elif kind == "cap":  # pursuer exactly at its cap
        x[:, 2:4], _ = _velocity(rng, n, np.full(n, vm))
        x[:, 4:6] = rng.uniform(-0.75, 0.75, (n, 2)) * scale
    elif kind == "behind":  # evader almost behind the pursuer
        x[:, 2:4], ang = _velocity(rng, n, vm * rng.uniform(0.3, 1.0, n))
        dist = rng.uniform(0.025, 0.75, n) * scale
        off = ang + np.pi + rng.normal(0, 0.3, n)
        x[:, 4] = dist * np.cos(off)
        x[:, 5] = dist * np.sin(off)
    elif kind == "end":  # end game: close, moving along the line, speed near v̄E or the cap
        fast = rng.uniform(size=n) < 0.5
        speed = np.minimum(
            np.where(fast, vm * rng.uniform(0.8, 1, n), ve * rng.uniform(0.5, 1.5, n)), vm
        )
        x[:, 2:4], ang = _velocity(rng, n, speed)
        dist = rng.uniform(0.0025, 0.2, n) * scale
        off = ang + rng.normal(0, 0.3, n) + np.where(rng.uniform(size=n) < 0.5, 0, np.pi)
        x[:, 4] = dist * np.cos(off)
        x[:, 5] = dist * np.sin(off)
    elif kind == "nearcap":  # pursuer a hair below its cap: sharp features of Z near v⊥
        speed = vm * (1.0 - 10.0 ** rng.uniform(-9, -1, n))
        x[:, 2:4], _ = _velocity(rng, n, speed)
        x[:, 4:6] = rng.uniform(-0.75, 0.75, (n, 2)) * scale
    elif kind == "far":
        x[:, 2:4], _ = _velocity(rng, n, vm * rng.uniform(0, 1, n))
        dist = rng.uniform(2, 8, n) * scale
        off = rng.uniform(-np.pi, np.pi, n)
        x[:, 4] = dist * np.cos(off)
        x[:, 5] = dist * np.sin(off)
    else:
        raise ValueError(kind)
    shift = rng.uniform(-1, 1, (n, 2)) * scale
    x[:, 0:2] += shift
    x[:, 4:6] += shift
    return x


# (family, states, seed, params): 260 states, both cases, five parameter sets.
P_I = SCENARIOS["I"].params
P_FAST = GameParams(1.0, 4.0, 0.3, 0.0)
P_SLOW = GameParams(0.5, 1.2, 1.0, 0.0)
P_WIDE = GameParams(2.0, 3.0, 1.5, 0.0)
REFERENCE_SETS = [
    ("broad", 40, 11, P_II),
    ("broad", 25, 12, P_I),
    ("broad", 25, 13, P_FAST),
    ("close", 25, 14, P_II),
    ("close", 20, 15, P_FAST),
    ("cap", 20, 16, P_II),
    ("cap", 15, 17, P_WIDE),
    ("behind", 20, 18, P_FAST),
    ("end", 25, 19, P_II),
    ("end", 15, 20, P_SLOW),
    ("far", 10, 21, P_I),
    ("nearcap", 20, 22, P_II),
]


def _reference_job(job):
    kind, n, seed, params = job
    states = make_states(kind, n, seed, params)
    return states, np.array([r.value for r in brute_force_value(states, params)])


@pytest.fixture(scope="module")
def reference():
    """Brute-force values of every reference set (two processes)."""
    with ProcessPoolExecutor(2) as pool:
        return list(pool.map(_reference_job, REFERENCE_SETS))


def test_reference_sets_cover_both_cases_and_200_states(reference):
    total = sum(len(v) for _, v in reference)
    cases = np.concatenate(
        [solve(s, job[3]).case for (s, _), job in zip(reference, REFERENCE_SETS, strict=True)]
    )
    assert total >= 200
    assert np.sum(cases == 1) >= 20 and np.sum(cases == 2) >= 20


@pytest.mark.parametrize("index", range(len(REFERENCE_SETS)))
def test_matches_brute_force(reference, index):
    states, expected = reference[index]
    params = REFERENCE_SETS[index][3]
    got = solve(states, params).capture_time
    rel = np.abs(got - expected) / expected
    assert np.all(np.isfinite(got))
    assert rel.max() <= REL_TOL, (REFERENCE_SETS[index][:3], rel.max(), np.argmax(rel))


def test_paper_counterexamples_match_brute_force():
    """Notes item 3: 1.51 s, not the 4.98 of eq. (oppr); item 5: 0.979 s, not the 1.133 root."""
    ref = brute_force_value(np.stack([ITEM3, ITEM5]), NOTES_PARAMS)
    got = solve(np.stack([ITEM3, ITEM5]), NOTES_PARAMS).capture_time
    np.testing.assert_allclose(got, [r.value for r in ref], rtol=REL_TOL)
    # The brute force gives 1.511715 and 0.978923.
    assert abs(got[0] - 1.5117) < 1e-3
    assert abs(got[1] - 0.9789) < 1e-3


# Case-2 states whose top of Z lies in a saturated component narrower than the 48-heading grid
# (āP = 1, v̄P = 4, v̄E = 0.3); an earlier search between the ends of validity certified a lower
# local maximum there (7.7816 and 4.0383 s).
NARROW = np.array(
    [
        [0.0, 0.0, 3.707860358551979, 1.371683864598739, 0.9783784083389573, 7.353597443702191],
        [0.0, 0.0, -0.03317730760936712, 0.9319193511775045, -6.990724978641583, 2.594694839414307],
    ]
)


def test_narrow_saturated_component_matches_brute_force():
    ref = [r.value for r in brute_force_value(NARROW, NOTES_PARAMS)]
    sol = solve(NARROW, NOTES_PARAMS)
    np.testing.assert_allclose(sol.capture_time, ref, rtol=REL_TOL)
    assert np.all(sol.case == 2)
    # The brute force gives 7.81793 and 4.04204.
    np.testing.assert_allclose(sol.capture_time, [7.81793, 4.04204], atol=1e-5)


# States one env step (0.01 s) into a Nash-vs-Nash run (āP = 1, v̄P = 4, v̄E = 0.3) whose best
# saturated grid sample is the last of the periodic 48-heading grid: the search for the ends of
# its component went the long way round the circle from the seam, and a lower point was certified
# (7.927, 5.614 and 6.528 s; the brute force gives 8.1615, 5.6582 and 6.5319).
SEAM = np.array(
    [
        [0.037981652835163263, -0.011815017878792102, 3.7932137824955205, -1.1808070666106736,
         0.48506084669584004, -5.3402659341710947],
        [0.015575946610265252, -0.0053127103176849721, 1.5526723924899581, -0.53039281058114074,
         -5.3880324080391908, -1.1618874575007043],
        [0.024991413243615063, -0.0086532593346009753, 2.4941698207295282, -0.86479287470421362,
         -2.9688818015286844, -3.8175637587478222],
    ]
)  # fmt: skip


def test_component_across_the_grid_seam_matches_brute_force():
    ref = [r.value for r in brute_force_value(SEAM, NOTES_PARAMS)]
    np.testing.assert_allclose(solve(SEAM, NOTES_PARAMS).capture_time, ref, rtol=REL_TOL)


# Scenario I bounds, pursuer on (or within 2e-9 of) its cap flying 2-4° past the evader: straight
# coasting misses E's disk, and the trajectories that turn enough thrust within a degree or two of
# the perpendicular to the velocity, a component the 40-heading coarse grid missed (V was -inf).
CAP_PAST = np.array(
    [
        [-34.31751574221702, -62.35083574986271, 8.085023995705425, 5.884928800662545,
         16.917335614869437, -19.83422869262339],
        [76.51585021793605, 8.954893073598935, -8.972155927995836, -4.415927762512561,
         24.862904293857504, -20.264752645745563],
        [-20.591083340016624, 69.68997805153118, -5.947661266031825, -8.038987814366264,
         -78.46023197276457, 0.532047592002101],
    ]
)  # fmt: skip


def test_capped_pursuer_flying_past_the_evader_matches_brute_force():
    ref = [r.value for r in brute_force_value(CAP_PAST, P_I)]
    sol = solve(CAP_PAST, P_I)
    assert np.all(np.isfinite(sol.capture_time)) and np.all(np.isfinite(sol.capture_point))
    np.testing.assert_allclose(sol.capture_time, ref, rtol=REL_TOL)


@pytest.mark.parametrize(("name", "expected", "case"), [("I", 2.437, 1), ("II", 5.407, 2)])
def test_paper_values(name, expected, case):
    sc = SCENARIOS[name]
    sol = solve(sc.initial_state, sc.params)
    assert round(sol.capture_time, 3) == expected
    assert sol.case == case == sc.paper_case
    assert round(sol.capture_time, 3) == sc.paper_capture_times["nash_vs_nash"]


def test_scenario_values_to_four_decimals():
    """docs/paper.md: the formulas give 2.4367 and 5.4073."""
    assert abs(value(SCENARIOS["I"].initial_state, SCENARIOS["I"].params) - 2.4367) < 1e-4
    assert abs(value(SCENARIOS["II"].initial_state, SCENARIOS["II"].params) - 5.4073) < 1e-4


def test_scenario_i_headings_are_eq_ops1():
    """Case 1: θP* = θE*, along the tangency point of eq. (tanp) (eq. (ops1))."""
    sc = SCENARIOS["I"]
    sol = solve(sc.initial_state, sc.params)
    x = sc.initial_state
    t = sol.capture_time
    a, ve = sc.params.pursuer_max_accel, sc.params.evader_max_speed
    cos_t = (x[0] + x[2] * t - x[4]) / (ve * t - 0.5 * a * t * t)
    sin_t = (x[1] + x[3] * t - x[5]) / (ve * t - 0.5 * a * t * t)
    assert math.isclose(sol.pursuer_heading, math.atan2(sin_t, cos_t), abs_tol=1e-9)
    assert math.isclose(sol.evader_heading, sol.pursuer_heading, abs_tol=1e-9)


# ------------------------------------------------------------------------------------------
# Outputs
# ------------------------------------------------------------------------------------------


def test_scalar_and_batch_outputs():
    sc = SCENARIOS["II"]
    single = solve(sc.initial_state, sc.params)
    assert isinstance(single, NashSolution)
    assert isinstance(single.capture_time, float)
    assert isinstance(single.pursuer_heading, float)
    assert isinstance(single.evader_heading, float)
    assert isinstance(single.case, int)
    assert single.capture_point.shape == (2,)
    states = make_states("broad", 7, 3, sc.params)
    batch = solve(states, sc.params)
    assert batch.capture_time.shape == (7,)
    assert batch.pursuer_heading.shape == (7,)
    assert batch.case.shape == (7,)
    assert batch.capture_point.shape == (7, 2)
    one = solve(states[4], sc.params)
    assert one.capture_time == pytest.approx(batch.capture_time[4], rel=1e-12)
    np.testing.assert_allclose(value(states, sc.params), batch.capture_time)
    with pytest.raises(ValueError, match="shape"):
        solve(np.zeros(5), sc.params)
    with pytest.raises(ValueError, match="finite"):
        solve(np.array([0, 0, 0, 0, np.nan, 1.0]), sc.params)


def _positions_at_value(states, params, sol):
    """The pursuer (full thrust along θP*, then coast) and the evader (full speed along θE*)
    at t = V, and the natural length v̄P²/āP."""
    t = sol.capture_time
    pursuer = bang_coast_position(
        states, params.pursuer_max_accel, params.pursuer_max_speed, sol.pursuer_heading, t
    )
    evader = states[:, 4:6] + params.evader_max_speed * t[:, None] * np.stack(
        [np.cos(sol.evader_heading), np.sin(sol.evader_heading)], axis=1
    )
    return pursuer, evader, params.pursuer_max_speed**2 / params.pursuer_max_accel


def _assert_case_labels(states, params, sol):
    """The case label: 1 iff the capture comes before the cap along θP*."""
    t = sol.capture_time
    tcap = time_to_cap_along(states[:, 2:4], sol.pursuer_heading, params)
    tol = 1e-9 * params.pursuer_max_speed / params.pursuer_max_accel
    assert np.all((sol.case == 1) <= (t <= tcap + tol))
    assert np.all((sol.case == 2) <= (t >= tcap - tol))


@pytest.mark.parametrize("index", [0, 1, 2, 3, 5, 8])
def test_headings_meet_at_the_capture_point(index):
    """Full thrust along θP* then coast, and full speed along θE*, meet at capture_point at V."""
    kind, _, seed, params = REFERENCE_SETS[index]
    states = make_states(kind, 30, seed + 100, params)
    sol = solve(states, params)
    pursuer, evader, scale = _positions_at_value(states, params, sol)
    np.testing.assert_allclose(evader, sol.capture_point, atol=1e-9 * scale)
    np.testing.assert_allclose(pursuer, sol.capture_point, atol=1e-6 * scale)
    _assert_case_labels(states, params, sol)


def test_time_to_cap_along_is_eq_tptp():
    p = P_FAST
    rng = np.random.default_rng(4)
    v, _ = _velocity(rng, 50, p.pursuer_max_speed * rng.uniform(0, 1, 50))
    th = rng.uniform(-np.pi, np.pi, 50)
    vx, vy = v[:, 0], v[:, 1]
    tptp = (
        np.sqrt(p.pursuer_max_speed**2 - (vx * np.sin(th) - vy * np.cos(th)) ** 2)
        - (vx * np.cos(th) + vy * np.sin(th))
    ) / p.pursuer_max_accel
    np.testing.assert_allclose(time_to_cap_along(v, th, p), tptp, rtol=1e-12, atol=1e-12)
    assert isinstance(time_to_cap_along([1.0, 0.0], 0.3, p), float)
    # On the cap, thrusting outward: no time left; inward: the speed dips and comes back.
    assert time_to_cap_along([4.0, 0.0], 0.2, p) == 0.0
    assert time_to_cap_along([4.0, 0.0], math.pi, p) == pytest.approx(8.0)
    # The env's time_to_max_speed (a thrust vector) is the same time, and the old name of this
    # one warns.
    thrust = p.pursuer_max_accel * np.stack([np.cos(th), np.sin(th)], axis=-1)
    np.testing.assert_allclose(
        time_to_max_speed(v, thrust, p.pursuer_max_speed), tptp, rtol=1e-12, atol=1e-12
    )
    with pytest.warns(DeprecationWarning, match="time_to_cap_along"):
        assert nash.time_to_max_speed([1.0, 0.0], 0.3, p) == time_to_cap_along([1.0, 0.0], 0.3, p)


def test_intercept_time_is_the_brute_force_first_hit():
    """T(θE) (whose supremum is V) against the reference's first-hit times."""
    from tests.bruteforce import _Oracle, _upper_time, first_hit_times

    for kind, seed, params in (("broad", 30, P_II), ("close", 31, P_FAST), ("cap", 32, P_II)):
        x = make_states(kind, 8, seed, params)
        th = np.random.default_rng(seed).uniform(-np.pi, np.pi, 8)
        oracle = _Oracle(x, params, 256)
        ref = first_hit_times(
            oracle, np.arange(8), th, np.array([_upper_time(s, params) for s in x])
        )
        np.testing.assert_allclose(intercept_time(x, th, params), ref, rtol=1e-7)
    sc = SCENARIOS["II"]
    sol = solve(sc.initial_state, sc.params)
    t = intercept_time(sc.initial_state, sol.evader_heading, sc.params)
    assert isinstance(t, float) and t == pytest.approx(sol.capture_time, rel=1e-12)


def test_reachable_boundary_is_bang_coast():
    p = P_II
    x = np.array([1.0, -2.0, 0.7, 1.1, 3.0, 3.0])
    headings = np.linspace(-np.pi, np.pi, 37)
    for t in (0.0, 0.4, 1.7, 6.0):
        got = pursuer_reachable_boundary(x, p, t, headings)
        ref = bang_coast_position(x, p.pursuer_max_accel, p.pursuer_max_speed, headings, t)
        assert got.shape == (37, 2)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_quartic_roots_against_numpy():
    """The root finder of eq. (queq) and the line quartic: all real roots in (0, hi], double
    roots kept."""
    rng = np.random.default_rng(0)
    c = rng.normal(size=(400, 4)) * [3, 2, 1, 0.5]
    got = quartic_roots_batch(c[:, 0], c[:, 1], c[:, 2], c[:, 3], np.full(400, 10.0))
    for i in range(400):
        ref = np.roots([-0.25, c[i, 3], c[i, 2], c[i, 1], c[i, 0]])
        ref = np.sort([z.real for z in ref if abs(z.imag) < 1e-9 and 0 < z.real <= 10])
        mine = got[i][~np.isnan(got[i])]
        np.testing.assert_allclose(mine, ref, atol=1e-9)
    # -(t - 1)²(t - 2)(t + 3)/4: the double root at 1 is found (a rounding-level tangency).
    poly = -0.25 * np.poly([1.0, 1.0, 2.0, -3.0])
    got = quartic_roots_batch(*(np.array([z]) for z in poly[::-1][:4]), np.array([10.0]))
    np.testing.assert_allclose(got[0][~np.isnan(got[0])], [1.0, 2.0], atol=1e-7)


# ------------------------------------------------------------------------------------------
# Invariances, degenerate states, robustness (hypothesis)
# ------------------------------------------------------------------------------------------

params_strategy = st.builds(
    lambda a, vm, ratio: GameParams(a, vm, ratio * vm, 0.0),
    st.floats(0.3, 3.0),
    st.floats(0.5, 6.0),
    st.floats(0.05, 0.95),
)


@st.composite
def states_and_params(draw, box=3.0):
    params = draw(params_strategy)
    scale = params.pursuer_max_speed**2 / params.pursuer_max_accel
    pos = [draw(st.floats(-box, box)) * scale for _ in range(4)]
    speed = draw(st.floats(0.0, 1.0)) * params.pursuer_max_speed
    heading = draw(st.floats(-math.pi, math.pi))
    x = np.array(
        [pos[0], pos[1], speed * math.cos(heading), speed * math.sin(heading), pos[2], pos[3]]
    )
    return x, params


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=states_and_params(),
    shift=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    angle=st.floats(-math.pi, math.pi),
)
def test_value_invariant_under_translation_and_rotation(data, shift, angle):
    x, params = data
    if (
        np.hypot(x[0] - x[4], x[1] - x[5])
        < 1e-3 * params.pursuer_max_speed**2 / params.pursuer_max_accel
    ):
        return
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    y = x.copy()
    y[0:2] = rot @ x[0:2] + shift
    y[2:4] = rot @ x[2:4]
    y[4:6] = rot @ x[4:6] + shift
    v1, v2 = solve(x, params), solve(y, params)
    assert v2.capture_time == pytest.approx(v1.capture_time, rel=1e-6)


@settings(max_examples=2 * EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=states_and_params(box=20.0), radius=st.floats(0.0, 1.0))
def test_no_nan_or_exception_in_a_wide_box(data, radius):
    x, params = data
    params = params.replace(
        capture_radius=radius * params.pursuer_max_speed**2 / params.pursuer_max_accel * 0.1
    )
    sol = solve(x, params)
    assert math.isfinite(sol.capture_time) and sol.capture_time >= 0.0
    assert math.isfinite(sol.pursuer_heading) and math.isfinite(sol.evader_heading)
    assert sol.case in (1, 2)
    assert np.all(np.isfinite(sol.capture_point))


@pytest.mark.parametrize(
    "state",
    [
        [0.0, 0.0, 0.0, 0.0, 3.0, 4.0],  # pursuer at rest
        [0.0, 0.0, 2.0, 0.0, 3.0, 4.0],  # pursuer on its cap
        [0.0, 0.0, 0.0, 2.0, 3.0, 4.0],  # on its cap, moving across
        [0.0, 0.0, 1.0, 0.0, 5.0, 0.0],  # evader ahead on the line of motion
        [0.0, 0.0, 1.0, 0.0, -5.0, 0.0],  # evader behind on the line of motion
        [0.0, 0.0, 2.0, 0.0, 0.5, 0.0],  # capped, evader just ahead
        [0.0, 0.0, -2.0, 0.0, 0.5, 0.0],  # capped, evader just behind
        [0.0, 0.0, 0.5, 0.0, 1.0, 0.0],  # the end-game trap (docs/paper.md): d = 2 v̄E²/āP
        [1.0, 1.0, 0.3, -0.2, 1.0, 1.0],  # agents coincide
        [0.0, 0.0, 0.0, 0.0, 1e-9, 0.0],  # nearly coincide
    ],
)
@pytest.mark.parametrize("radius", [0.0, 0.05])
def test_degenerate_states(state, radius):
    x = np.array(state)
    params = P_II.replace(capture_radius=radius)
    sol = solve(x, params)
    assert math.isfinite(sol.capture_time) and sol.capture_time >= 0.0
    assert sol.case in (1, 2)
    assert np.all(np.isfinite(sol.capture_point))
    if np.hypot(x[0] - x[4], x[1] - x[5]) <= radius:
        assert sol.capture_time == 0.0
    ref = brute_force_value(x, params)[0].value
    assert sol.capture_time == pytest.approx(ref, rel=REL_TOL, abs=1e-9)


def test_within_the_capture_radius_the_value_is_zero():
    params = P_II.replace(capture_radius=0.2)
    sol = solve(np.array([0.0, 0.0, 1.0, 0.5, 0.15, -0.1]), params)
    assert sol.capture_time == 0.0
    np.testing.assert_allclose(sol.capture_point, [0.15, -0.1])


# ------------------------------------------------------------------------------------------
# Capture radius r > 0: the pursuer's region dilated by r
# ------------------------------------------------------------------------------------------

# (family, states, seed, params, radius): 113 states drawn (those already within the radius
# are dropped), radii 0.01 to 1, five parameter sets, both cases and the hard families.
DILATED_SETS = [
    ("broad", 8, 41, P_II, 0.1),
    ("broad", 7, 42, P_I, 1.0),
    ("broad", 7, 43, P_FAST, 0.5),
    ("close", 8, 44, P_II, 0.01),
    ("close", 7, 45, P_FAST, 0.1),
    ("close", 7, 55, P_I, 0.5),
    ("cap", 7, 46, P_II, 0.5),
    ("cap", 7, 47, P_WIDE, 1.0),
    ("behind", 7, 48, P_FAST, 0.1),
    ("behind", 7, 49, P_II, 0.5),
    ("end", 8, 50, P_II, 0.1),
    ("end", 7, 51, P_SLOW, 0.01),
    ("end", 7, 56, P_FAST, 0.01),
    ("far", 5, 52, P_I, 0.5),
    ("nearcap", 7, 53, P_II, 0.1),
    ("nearcap", 7, 54, P_FAST, 1.0),
]


def _dilated_states(job):
    kind, n, seed, params, radius = job
    params = params.replace(capture_radius=radius)
    x = make_states(kind, n, seed, params)
    return x[np.hypot(x[:, 0] - x[:, 4], x[:, 1] - x[:, 5]) > radius], params


def _dilated_job(job):
    states, params = _dilated_states(job)
    return states, params, np.array([r.value for r in brute_force_value(states, params)])


@pytest.fixture(scope="module")
def dilated_reference():
    """Brute-force values (with the radius) of every dilated set (two processes)."""
    with ProcessPoolExecutor(2) as pool:
        return list(pool.map(_dilated_job, DILATED_SETS))


def test_dilated_value_matches_brute_force(dilated_reference):
    total, cases, worst = 0, [], []
    for (states, params, expected), job in zip(dilated_reference, DILATED_SETS, strict=True):
        sol = solve(states, params)
        rel = np.abs(sol.capture_time - expected) / expected
        assert np.all(np.isfinite(sol.capture_time)) and np.all(np.isfinite(sol.capture_point))
        worst.append((rel.max(), job[:3], job[4]))
        total += len(states)
        cases.append(sol.case)
    cases = np.concatenate(cases)
    assert total >= 100
    assert np.sum(cases == 1) >= 10 and np.sum(cases == 2) >= 10
    assert max(w[0] for w in worst) <= REL_TOL, max(worst)


def test_dilated_headings_end_at_the_radius(dilated_reference):
    """Full thrust along θP* then coast ends, at V, exactly r from the evader's capture point
    (the nearest point of the region), and the evader reaches it along θE*."""
    for states, params, _ in dilated_reference:
        sol = solve(states, params)
        pursuer, evader, scale = _positions_at_value(states, params, sol)
        np.testing.assert_allclose(evader, sol.capture_point, atol=1e-9 * scale)
        gap = np.hypot(*(pursuer - sol.capture_point).T)
        np.testing.assert_allclose(gap, params.capture_radius, atol=1e-6 * scale)
        _assert_case_labels(states, params, sol)


def test_dilated_value_of_a_disk_region_is_closed_form():
    """Pursuer at rest, cap out of reach: the region is the disk of radius āP t²/2, so the
    evader runs straight away and V solves āP V²/2 + r = D + v̄E V."""
    params = GameParams(1.5, 50.0, 0.7, 0.3)
    a, ve, r = params.pursuer_max_accel, params.evader_max_speed, params.capture_radius
    for dist, bearing in ((2.0, 0.4), (5.0, -2.0), (0.35, 3.0)):
        x = np.array(
            [1.0, -1.0, 0.0, 0.0, 1.0 + dist * np.cos(bearing), -1.0 + dist * np.sin(bearing)]
        )
        expected = (ve + math.sqrt(ve * ve + 2.0 * a * (dist - r))) / a
        sol = solve(x, params)
        assert sol.capture_time == pytest.approx(expected, rel=1e-10)
        assert sol.case == 1
        assert abs(nash._wrap(sol.evader_heading - bearing)) < 1e-5
        assert abs(nash._wrap(sol.pursuer_heading - bearing)) < 1e-5
        assert brute_force_value(x, params)[0].value == pytest.approx(expected, rel=1e-6)


def test_zero_radius_limit_is_point_capture():
    """The dilated search at a vanishing radius agrees with the point-capture tiers (two
    independent computations of the same number)."""
    for kind, _n, seed, params in REFERENCE_SETS[:10]:
        x = make_states(kind, 6, seed + 300, params)
        scale = params.pursuer_max_speed**2 / params.pursuer_max_accel
        v0 = solve(x, params).capture_time
        tiny = solve(x, params.replace(capture_radius=1e-10 * scale)).capture_time
        assert np.all(tiny <= v0 * (1.0 + 1e-9))
        np.testing.assert_allclose(tiny, v0, rtol=1e-6)


def test_value_decreases_with_the_radius():
    params = P_FAST
    scale = params.pursuer_max_speed**2 / params.pursuer_max_accel
    x = np.concatenate([make_states(k, 8, 60 + i, params) for i, k in enumerate(("broad", "end"))])
    x = x[np.hypot(x[:, 0] - x[:, 4], x[:, 1] - x[:, 5]) > 0.2 * scale]
    values = [
        solve(x, params.replace(capture_radius=f * scale)).capture_time
        for f in (0.0, 0.01, 0.05, 0.2)
    ]
    for lo, hi in zip(values[1:], values[:-1], strict=True):
        assert np.all(lo < hi)


def test_dilated_intercept_time_is_the_brute_force_first_hit():
    from tests.bruteforce import _Oracle, _upper_time, first_hit_times

    for kind, seed, params, radius in (
        ("broad", 70, P_II, 0.1),
        ("close", 71, P_FAST, 0.5),
        ("cap", 72, P_II, 0.5),
        ("nearcap", 73, P_I, 1.0),
    ):
        params = params.replace(capture_radius=radius)
        x = make_states(kind, 8, seed, params)
        x = x[np.hypot(x[:, 0] - x[:, 4], x[:, 1] - x[:, 5]) > radius]
        th = np.random.default_rng(seed).uniform(-np.pi, np.pi, len(x))
        oracle = _Oracle(x, params, 256)
        ref = first_hit_times(
            oracle, np.arange(len(x)), th, np.array([_upper_time(s, params) for s in x])
        )
        np.testing.assert_allclose(intercept_time(x, th, params), ref, rtol=1e-7)


def test_dilated_thrust_grid_is_the_sorted_union_of_its_headings():
    """The dilated first contact's heading grid (uniform headings with tabulated cosines, the
    extra ones round the perpendiculars to v merged in) is the sorted union of both, its
    saturated terms those of each heading's own cosine and sine, bit for bit."""
    from baselines.nash import _closed_form, _dilated, _radius
    from baselines.nash._constants import KINK_OFFS, PI, TWO_PI

    rng = np.random.default_rng(8)
    speeds = np.concatenate([rng.uniform(0, 1, 20), 1.0 - 10.0 ** rng.uniform(-12, -1, 20), [1.0]])
    for speed in speeds:
        ang = rng.uniform(-np.pi, np.pi)
        vx, vy = speed * math.cos(ang), speed * math.sin(ang)
        dx, dy = rng.uniform(-1, 1, 2)
        grid, _, _, p = _radius.make_radius_workspace()
        p[:6] = dx, dy, vx, vy, 0.3, 0.05
        _dilated.thrust_grid(p, grid)
        w = min(max(math.sqrt(max(1.0 - (vx * vx + vy * vy), 0.0)), 1e-4), 0.25 * TWO_PI / 64)
        psi = math.atan2(vy, vx)
        extra = [
            _closed_form.wrap(psi + side * 0.5 * PI + w * o) for side in (1, -1) for o in KINK_OFFS
        ]
        heads = np.sort(np.concatenate([-np.pi + TWO_PI / 64 * (np.arange(64) + 0.5), extra]))
        np.testing.assert_array_equal(grid[0], heads)
        np.testing.assert_array_equal(grid[1], np.roll(heads, 1) - TWO_PI * (np.arange(78) == 0))
        np.testing.assert_array_equal(grid[2], np.roll(heads, -1) + TWO_PI * (np.arange(78) == 77))
        for k, t in enumerate(heads):
            terms = _closed_form.sat_terms(dx, dy, vx, vy, math.cos(t), math.sin(t))
            np.testing.assert_array_equal(grid[3:8, k], terms)


def test_brute_force_radius_is_the_definition():
    """The reference's first hit with a radius (polygon distance, branch and bound) against the
    definition evaluated naively: the first time on a fine grid at which some bang-coast
    trajectory is within r of the evader."""
    from tests.bruteforce import _Oracle, _upper_time, first_hit_times

    params = P_II.replace(capture_radius=0.4)
    x = np.array(
        [
            [0.0, 0.0, 1.2, -0.9, 2.5, 1.0],
            [0.3, 0.0, -1.9, 0.2, 1.8, -0.6],
            [0.0, 0.0, 0.4, 1.1, -4.0, 3.0],
        ]
    )
    th = np.array([0.3, 2.0, -1.2])
    oracle = _Oracle(x, params, 256)
    ref = first_hit_times(oracle, np.arange(3), th, np.array([_upper_time(s, params) for s in x]))
    thrust = np.linspace(-np.pi, np.pi, 2881)[:, None]
    for k in range(3):
        times = np.linspace(0.0, 1.2 * ref[k], 6001)
        pos = bang_coast_position(x[k], 1.0, 2.0, thrust, times[None, :])
        ev = x[k, 4:6] + 0.5 * times[:, None] * np.array([np.cos(th[k]), np.sin(th[k])])
        near = np.hypot(*(pos - ev[None]).transpose(2, 0, 1)).min(axis=0) <= 0.4
        first = times[np.argmax(near)]
        assert near.any() and abs(first - ref[k]) <= 2.0 * (times[1] - times[0]) + 1e-3 * ref[k]
        assert ref[k] > 0.0


# ------------------------------------------------------------------------------------------
# The HJI equation (hji) and the min-max condition of the Hamiltonian
# ------------------------------------------------------------------------------------------


def _smooth_states(params, n, seed):
    """Random states below the cap where the solution is regular: same case and continuous
    headings at x and x ± f h (away from the case switch and from jumps of the evader heading)."""
    x = make_states("broad", n, seed, params)
    x[:, 2:4] *= 0.9
    sol = solve(x, params)
    f = nash._nash_dynamics(x, params, sol)
    h = 1e-4
    fwd, bwd = solve(x + h * f, params), solve(x - h * f, params)
    tcap = time_to_cap_along(x[:, 2:4], sol.pursuer_heading, params)
    # A supremum at a jump of T(θE) (a fold of the contact curve: the sup is a one-sided limit)
    # is not a smooth maximum: T drops next to the maximising heading on one side.
    near = [intercept_time(x, sol.evader_heading + s, params) for s in (-1e-6, 1e-6)]
    smooth_max = np.minimum(*near) > sol.capture_time * (1.0 - 1e-6)
    keep = (
        (fwd.case == sol.case)
        & (bwd.case == sol.case)
        & (np.abs(nash._wrap(fwd.evader_heading - sol.evader_heading)) < 1e-2)
        & (np.abs(nash._wrap(bwd.evader_heading - sol.evader_heading)) < 1e-2)
        & (np.abs(sol.capture_time - tcap) > 1e-2)
        & smooth_max
    )
    return x[keep], sol.case[keep]


@pytest.mark.parametrize("params", [P_II, P_I, P_FAST])
def test_hji_residual_along_the_nash_controls(params):
    x, _ = _smooth_states(params, 60, 7)
    assert len(x) >= 30
    res = hji_residual(x, params, h=1e-5)
    assert np.max(np.abs(res)) < 1e-5


def test_hamiltonian_min_max_condition():
    """w* maximises ∇V·f everywhere; u* minimises it in case 1 but not in case 2.

    The case-2 failure is the one docs/paper.md (closed loop, item 3) anticipates: the paper's HJI
    check only substitutes the strategies. At Scenario II a different thrust lowers ∇V·f below -1,
    i.e. the evader's Nash line is intercepted sooner by a pursuer that does not keep one thrust
    heading.
    """
    x1, c1 = _smooth_states(P_I, 40, 8)
    x2, _ = _smooth_states(P_II, 40, 9)
    hji1, gp1, ge1 = hamiltonian_gap(x1, P_I)
    hji2, _, ge2 = hamiltonian_gap(x2, P_II)
    assert np.max(np.abs(hji1)) < 1e-4 and np.max(np.abs(hji2)) < 1e-4
    assert np.max(ge1) < 1e-5 and np.max(ge2) < 1e-5
    assert np.nanmax(gp1[c1 == 1]) < 1e-5
    sc = SCENARIOS["II"]
    _, gp, _ = hamiltonian_gap(sc.initial_state, sc.params)
    assert gp[0] > 1e-3


def test_denormal_distance_is_solved_as_the_limit():
    # Found by the wide-box hypothesis test: an evader 5e-324 away (a denormal; its square
    # underflows) gave V = -inf. For d > 0 the value tends to V(0+), which is not 0 when the
    # evader flees a pursuer at rest: a t^2 / 2 = e t, so V(0+) = 2 e / a.
    params = GameParams(1.0, 1.0, 0.25, 0.0)
    for d in (5e-324, 1e-200, 1e-149, 1e-60):
        sol = solve(np.array([0.0, 0.0, 0.0, 0.0, 0.0, d]), params)
        assert sol.capture_time == pytest.approx(0.5, abs=1e-12)
        assert np.all(np.isfinite(sol.capture_point))
    assert solve(np.zeros(6), params).capture_time == 0.0


# ------------------------------------------------------------------------------------------
# The compiled kernels against the NumPy reference solver they replaced
# ------------------------------------------------------------------------------------------


def _reference_batches(radius, n):
    """States from the families above and the benchmark's mixed batch, at a capture radius."""
    from benchmarks.bench_solver import mixed_states

    out = []
    for k, (kind, params) in enumerate(
        [("broad", P_II), ("close", P_FAST), ("cap", P_WIDE), ("end", P_II), ("nearcap", P_II)]
    ):
        p = params.replace(capture_radius=radius)
        out.append((make_states(kind, n, 100 + k, p), p))
    mixed = GameParams(1.0, 4.0, 0.3, radius)
    out.append((mixed_states(4 * n, mixed, 7), mixed))
    return out


def test_compiled_solver_equals_the_numpy_reference_at_point_capture():
    """The kernels port the three tiers of ``tests/reference/nash_numpy.py``: the same values to
    1e-12 relative (measured: 1.4e-13 on 100k mixed states; ``python -m
    tests.reference.compare_solver`` runs 1M over every family)."""
    from tests.reference import nash_numpy

    for x, p in _reference_batches(0.0, 300):
        new = solve(x, p)
        with np.errstate(all="ignore"):
            ref = nash_numpy.solve(x, p)
        np.testing.assert_allclose(new.capture_time, ref.capture_time, rtol=1e-12, atol=0)
        np.testing.assert_array_equal(new.case, ref.case)


def test_certified_radius_tiers_agree_with_the_reference_search():
    """With a capture radius the reference is a search over evader headings whose zooms stop
    once a level gains less than 1e-10 of the value; the certified tiers give the supremum it
    converges to: never below it by more than that, and within it everywhere (measured: 2.3e-12
    on 3000 states)."""
    from tests.reference import nash_numpy

    for x, p in _reference_batches(0.2, 40):
        new = solve(x, p).capture_time
        with np.errstate(all="ignore"):
            ref = nash_numpy.solve(x, p).capture_time
        assert np.all(new >= ref * (1.0 - 1e-10))
        np.testing.assert_allclose(new, ref, rtol=1e-10, atol=0)


def test_kernels_load_from_the_disk_cache_in_a_second_process():
    """``cache=True``: a new process finds the compiled solver on disk and does not compile it
    (this process has compiled or loaded it already)."""
    import subprocess
    import sys

    solve(SCENARIOS["II"].initial_state, SCENARIOS["II"].params)
    code = (
        "from baselines.nash import solve, _radius; from pe_env import SCENARIOS; "
        "s = SCENARIOS['II']; solve(s.initial_state, s.params); "
        "print(len(_radius.solve_state.stats.cache_misses), "
        "len(_radius.solve_state.stats.cache_hits))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    misses, hits = (int(z) for z in out.stdout.split())
    assert misses == 0 and hits >= 1


# ------------------------------------------------------------------------------------------
# Outside the domain, and random input: a valid value or a clear error
# ------------------------------------------------------------------------------------------


def test_solve_outside_its_domain_is_a_clear_error():
    p = GameParams()
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        solve([0, 0, 2.01, 0, 5, 0], p)
    with pytest.raises(ValueError, match="exceeds pursuer_max_speed"):
        solve([[0, 0, 10.0, 0, 5, 0]], p.replace(capture_radius=0.1 + 0.2))
    assert solve([0, 0, 2.0, 0, 5, 0], p).capture_time == pytest.approx(3.2)  # on the cap: fine
    with pytest.raises(ValueError, match="evader_max_speed / pursuer_max_speed"):
        solve([0, 0, 0, 1, 5, 5], GameParams(1.0, 2.0, 1e-8, 0.0))
    with pytest.raises(ValueError, match="natural lengths"):
        solve([0, 0, 0, 1, 1e155, 0], p)
    with pytest.raises(TypeError, match="GameParams"):
        solve([0, 0, 0, 1, 5, 5], None)
    # the edges of the domain give finite values
    assert math.isfinite(solve([0, 0, 0, 1, 5, 5], GameParams(1.0, 2.0, 2e-6, 0.0)).capture_time)
    assert math.isfinite(solve([0, 0, 0, 1, 1e100, 0], p).capture_time)


_states = st.lists(
    st.one_of(st.floats(-1e12, 1e12), st.floats(allow_nan=True, allow_infinity=True)),
    min_size=6,
    max_size=6,
)


@settings(max_examples=150, deadline=None)
@given(
    state=_states,
    accel=st.floats(1e-3, 1e3),
    vmax=st.floats(1e-3, 1e3),
    ratio=st.floats(1e-7, 0.999),
    radius=st.one_of(st.just(0.0), st.floats(1e-6, 10.0)),
)
def test_solve_returns_a_valid_value_or_refuses(state, accel, vmax, ratio, radius):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # games below their side-step radius
        params = GameParams(accel, vmax, max(vmax * ratio, 1e-9), radius)
    x = np.array(state)
    x[2:4] = np.clip(x[2:4], -vmax, vmax) * (0.7 if np.all(np.isfinite(x[2:4])) else 1.0)
    try:
        sol = solve(x, params)
    except (ValueError, TypeError):
        return
    assert math.isfinite(sol.capture_time) and sol.capture_time >= 0.0
    assert math.isfinite(sol.pursuer_heading) and math.isfinite(sol.evader_heading)
    assert np.all(np.isfinite(sol.capture_point))
