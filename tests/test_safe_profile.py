"""The safe profile (issue 15): never collide, always arrive — checked against physics and outcomes.

Laws: the tangent activation is whole until tangency and C²; the head-on bias keeps the term
workless and continuous at the band's edge; boundary following delivers a tangent force of
the goal force's size; the cruise bound settles the speed at exactly v_c.
Outcomes (the issue's list): far goals behind large obstacles without collision and within
10 % of v_max; the 0.5 × 100 × 100 m wall for both vehicles over 300 s without collision; the
head-on cylinder within 2 cm by 15 s.
"""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import quad_scenario, satellite_scenario
from gyroavoid.control.activation import ACTIVATION_ON_OFF, ACTIVATION_TANGENT, activation_weight, smoothstep5
from gyroavoid.control.boundary_follow import CS_AXIS, CS_ENGAGED, CS_FOLLOW, CS_PEAK, follow_subgoal
from gyroavoid.control.config import ControllerConfig
from gyroavoid.control.gyroscopic import total_gyroscopic_force
from gyroavoid.geometry import Box, Cylinder, Sphere
from gyroavoid.simulation import ObstacleSpec, simulate
from gyroavoid.simulation.world import CSTATE_SIZE
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams

# --------------------------------------------------------------------------- the laws

def test_tangent_activation_is_whole_until_tangency_and_zero_moving_away():
    R, band, hb = 2.0, 0.5, 0.5
    for cosb in (1.0, 0.5, 1e-3, 0.0):
        assert activation_weight(ACTIVATION_TANGENT, 0.5, cosb, R, band, hb) == 1.0
    assert activation_weight(ACTIVATION_TANGENT, 0.5, -0.5, R, band, hb) == 0.0
    assert activation_weight(ACTIVATION_TANGENT, 0.5, -0.9, R, band, hb) == 0.0
    assert 0.0 < activation_weight(ACTIVATION_TANGENT, 0.5, -0.25, R, band, hb) < 1.0
    # the on/off switch (the paper) is 0 on the same side
    assert activation_weight(ACTIVATION_ON_OFF, 0.5, -0.25, R, band, hb) == 0.0


def test_tangent_activation_is_c2_in_heading():
    """Second differences of w(cos β) stay bounded across the fade (no kink or jump)."""
    c = np.linspace(-0.7, 0.2, 9001)
    w = np.array([activation_weight(ACTIVATION_TANGENT, 0.5, x, 2.0, 0.5, 0.5) for x in c])
    h = c[1] - c[0]
    d1 = np.diff(w) / h
    d2 = np.diff(w, 2) / h ** 2
    assert np.abs(np.diff(w)).max() < 2e-3          # continuous
    assert np.abs(np.diff(d1)).max() < 1e-2          # C¹: no kink
    assert np.abs(d2).max() < 30.0                   # C²: bounded curvature (S'' ≤ 5.8 / b²)


_unit = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=300, deadline=None)
@given(v=st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3), n=_unit, pref=_unit,
       band=st.sampled_from([0.0, 0.05, 0.1, 0.3]), d=st.floats(1e-4, 3.0))
def test_head_on_bias_does_no_work(v, n, pref, band, d):
    v = np.array(v)
    n = np.array(n) / np.linalg.norm(n)
    f, _ = total_gyroscopic_force(v, n[None, :], np.array([d]), np.array([True]), 1, 10.0, 0.5, 5.0,
                                  ACTIVATION_TANGENT, 0.5, 0.5, 0.0, np.array(pref), band)
    assert np.all(np.isfinite(f))
    assert abs(f @ v) <= 1e-9 * (1.0 + np.linalg.norm(f) * np.linalg.norm(v))


def _force(v, n, band, pref=(0.0, 0.0, 1.0)):
    f, _ = total_gyroscopic_force(np.array(v, float), np.array([n], float), np.array([1.0]), np.array([True]), 1,
                                  10.0, 0.5, 5.0, ACTIVATION_ON_OFF, 0.5, 0.5, 0.0, np.array(pref, float), band)
    return f


def test_head_on_bias_turns_to_the_preferred_side_and_is_continuous_at_the_band_edge():
    n = (1.0, 0.0, 0.0)
    # head-on with a tiny vertical velocity: the paper's axis turns the vehicle vertically,
    # the biased one horizontally (to the left for pref = +z)
    v = (1.0, 0.0, 1e-5)
    f_paper = _force(v, n, 0.0)
    f_safe = _force(v, n, 0.1)
    assert abs(f_paper[2]) > 0.99 * np.linalg.norm(f_paper)
    assert f_safe[1] > 0.99 * np.linalg.norm(f_safe)
    # continuity where the bias ends, sin β = band, on the side opposite to pref
    for s in (0.1 - 1e-7, 0.1 + 1e-7):
        v = (math.sqrt(1 - s * s), -s, 0.0)
        assert np.allclose(_force(v, n, 0.1), _force(v, n, 0.0), atol=1e-4)


def _follow(x, goal, n, d, vertical, cst=None, R=2.0, F=1.5, k_x=1.0, v=(0.0, 0.0, 0.0), v_c=1.0):
    cst = np.zeros(CSTATE_SIZE) if cst is None else cst
    xs, lam, a = follow_subgoal(np.array(x, float), np.array(v, float), np.array(goal, float), np.array([n], float),
                                np.array([d]), np.array([True]), 1, R, 0.5, 0.2, k_x, F, vertical, v_c, cst)
    fb = k_x * (np.array(xs) - np.array(x))
    fb = fb / math.sqrt(1.0 + (np.linalg.norm(fb) / F) ** 2)       # φ_F(k_x (x_s − x)): the force it makes
    fg = k_x * (np.array(goal, float) - x)
    fg = fg / math.sqrt(1.0 + (np.linalg.norm(fg) / F) ** 2)
    return fb, fg, lam, np.array(a), cst


def _guard(x, goal, n, d, v, R=2.0, F=1.5, k_x=1.0, v_c=1.0):
    """The goal force the contact guard leaves (no following: a fresh memory and a goal in front
    of the obstacle's supporting plane, or the vehicle moving fast)."""
    return _follow(x, goal, n, d, vertical=False, v=v, R=R, F=F, k_x=k_x, v_c=v_c)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.lists(st.floats(-4, 4), min_size=3, max_size=3),
       st.lists(st.floats(-2, 2), min_size=3, max_size=3), st.floats(-0.05, 0.2))
def test_contact_guard_leaves_no_goal_force_into_a_near_obstacle(n, g, v, d):
    """Within G R / 2 of an obstacle (R = 2 m, G = 0.2: 0.2 m) whose supporting plane the goal lies
    G R / 2 or more beyond, the goal force the vehicle is given (following or not) has no component
    into it; whatever the goal, it is never larger than the bounded goal pull."""
    n = np.array(n)
    assume(np.linalg.norm(n) > 0.1 and np.linalg.norm(g) > 1e-3)
    n = n / np.linalg.norm(n)
    fb, fg, _, _, _ = _follow((0, 0, 0), g, n, d, vertical=False, v=v)
    assert np.linalg.norm(fb) <= np.linalg.norm(fg) * (1 + 1e-9) + 1e-12
    if n @ np.array(g) - max(d, 0.0) >= 0.2:
        assert n @ fb <= 1e-9 * (1.0 + np.linalg.norm(fg))


def test_contact_guard_turns_the_pressing_pull_along_the_slide():
    # a wall 0.1 m ahead (normal +x), the goal behind it and to the side, so it presses in
    n, goal = (1.0, 0.0, 0.0), (3.0, 0.5, 0.0)
    # at rest (following engages): nothing presses in
    fb, fg, lam, _, _ = _guard((0, 0, 0), goal, n, 0.1, (0.0, 0.0, 0.0))
    assert lam == 1.0 and fb[0] <= 1e-12
    # sliding up at 0.5 m/s (fast enough that following is not engaged): the pressing part turns along +z
    fb, fg, lam, _, cst = _guard((0, 0, 0), goal, n, 0.1, (0.0, 0.0, 0.5), v_c=0.5)
    assert lam == 0.0 and cst[CS_ENGAGED] == 0.0
    assert abs(fb[0]) < 1e-12 and fb[1] == pytest.approx(fg[1], rel=1e-9)
    assert fb[2] == pytest.approx(fg[0], rel=1e-9)     # ‖f′‖ = ‖f_g‖ here: no scaling
    # beyond G R = 0.4 m the goal itself is the target (the paper's pull, bitwise)
    xs, _, _ = follow_subgoal(np.zeros(3), np.array([0.0, 0.0, 0.5]), np.array(goal), np.array([n]), np.array([0.45]),
                              np.array([True]), 1, 2.0, 0.5, 0.2, 1.0, 1.5, False, 0.5, np.zeros(CSTATE_SIZE))
    assert xs == goal
    # between G R / 2 and G R a part, continuously: 0 at 0.4 m, whole at 0.2 m
    parts = [_guard((0, 0, 0), goal, n, d, (0.0, 0.0, 0.5), v_c=0.5)[0][0] for d in (0.4 - 1e-9, 0.3, 0.2)]
    assert parts[0] == pytest.approx(_guard((0, 0, 0), goal, n, 0.45, (0, 0, 0.5), v_c=0.5)[1][0], rel=1e-6)
    assert parts[0] > parts[1] > parts[2] == pytest.approx(0.0, abs=1e-12)


def test_contact_guard_takes_the_pressing_part_out_and_leaves_a_goal_in_front_alone():
    n = (1.0, 0.0, 0.0)
    # moving straight at the wall (no slide) at 0.15 v_c, too fast for the stall latch: following is
    # off, and the guard takes the pressing part out and turns nothing (f′ = f_g − (n·f_g) n)
    fb, fg, lam, _, cst = _guard((0, 0, 0), (3.0, 0.5, 0.0), n, 0.1, (0.15, 0.0, 0.0), v_c=1.0)
    assert lam == 0.0 and cst[CS_ENGAGED] == 0.0
    assert abs(fb[0]) < 1e-12 and fb[1] == pytest.approx(fg[1], rel=1e-9) and abs(fb[2]) < 1e-12
    # a goal in front of the wall (between the vehicle and it, h = n·g − d < 0) keeps its whole pull:
    # the goal itself is the target, bitwise, however near the wall
    for d in (0.15, 0.08, 0.0):
        goal = (0.5 * d, 0.1, 0.0)
        xs, _, _ = follow_subgoal(np.zeros(3), np.zeros(3), np.array(goal), np.array([n]), np.array([d]),
                                  np.array([True]), 1, 2.0, 0.5, 0.2, 1.0, 1.5, False, 1.0, np.zeros(CSTATE_SIZE))
        assert xs == goal


def test_boundary_following_gives_a_tangent_force_of_the_goal_force_size():
    # goal straight behind a wall at the follow distance R/2: λ = 1, the force is tangent and as large as the pull
    fb, fg, lam, a, cst = _follow((0, 0, 1), (3, 0, 1), (1, 0, 0), 1.0, vertical=True)
    assert lam == 1.0
    assert abs(fb[0]) < 1e-12 and abs(fb[2]) < 1e-12
    assert np.linalg.norm(fb) == pytest.approx(np.linalg.norm(fg), rel=1e-9)
    assert fb[1] > 0.0                              # left (z up), deterministically
    assert cst[CS_FOLLOW] == 1.0 and tuple(cst[CS_AXIS:CS_AXIS + 3]) == (0.0, 0.0, 1.0)
    # closer than R/2 it pushes away from the obstacle, farther it pulls towards R/2; same size
    for d, sign in ((0.3, -1.0), (1.6, 1.0)):
        fb, fg, lam, _, _ = _follow((0, 0, 1), (3, 0, 1), (1, 0, 0), d, vertical=True)
        assert lam == 1.0 and np.sign(fb[0]) == sign and fb[1] > 0.0
        assert np.linalg.norm(fb) == pytest.approx(np.linalg.norm(fg), rel=1e-9)
    # the goal slightly to the right: it goes round on the right
    fb, _, _, _, _ = _follow((0, 0, 1), (3, -0.5, 1), (1, 0, 0), 0.3, vertical=True)
    assert fb[1] < 0.0


def test_boundary_following_keeps_its_axis_and_releases_when_the_goal_is_in_front():
    cst = np.zeros(CSTATE_SIZE)
    _follow((0, 0, 0), (3, -0.5, 0), (1, 0, 0), 0.3, vertical=True, cst=cst)
    axis = cst[CS_AXIS:CS_AXIS + 3].copy()
    # the goal moves to the other side: the circulation does not flip (hysteresis)
    fb, _, lam, _, _ = _follow((0, 0, 0), (3, 0.5, 0), (1, 0, 0), 0.3, vertical=True, cst=cst)
    assert lam == 1.0 and np.array_equal(cst[CS_AXIS:CS_AXIS + 3], axis) and fb[1] < 0.0
    # the goal in front of the supporting plane: no following, the plain pull, memory cleared
    fb, fg, lam, a, _ = _follow((0, 0, 0), (-3, 1, 0), (1, 0, 0), 0.3, vertical=True, cst=cst)
    assert lam == 0.0 and np.allclose(fb, fg, rtol=1e-12) and cst[CS_FOLLOW] == 0.0 and not a.any()


def test_boundary_following_engages_only_once_the_vehicle_slows_and_then_stays():
    """The stall latch: at cruise speed nothing is followed; slowing below half the encounter's
    highest speed engages it continuously; speeding up again does not let go until the goal is
    in front."""
    cst = np.zeros(CSTATE_SIZE)
    args = ((0, 0, 1), (3, 0, 1), (1, 0, 0), 1.0, True)
    fb, fg, lam, a, _ = _follow(*args, cst=cst, v=(0.0, 0.9, 0.0))
    assert lam == 0.0 and np.allclose(fb, fg, rtol=1e-12) and not a.any()
    assert cst[CS_PEAK] == 0.9
    lams = [_follow(*args, cst=cst, v=(0.0, s, 0.0))[2] for s in np.linspace(0.45, 0.225, 51)]
    assert lams[0] == 0.0 and lams[-1] == 1.0 and np.all(np.diff(lams) >= 0) and np.abs(np.diff(lams)).max() < 0.1
    _, _, lam, _, _ = _follow(*args, cst=cst, v=(0.0, 1.0, 0.0))
    assert lam == 1.0 and cst[CS_ENGAGED] == 1.0
    _follow((0, 0, 1), (-3, 0, 1), (1, 0, 0), 1.0, True, cst=cst, v=(0.0, 1.0, 0.0))
    assert cst[CS_ENGAGED] == 0.0 and cst[CS_FOLLOW] == 0.0 and cst[CS_PEAK] == 0.0


def test_stall_latch_does_not_take_acceleration_for_a_stall():
    """A vehicle still speeding up towards its cruise speed (a slow position loop: the Crazyflie
    reaches 0.66 m/s at the block, v_c = 1 m/s) is not stalled: the latch compares the speed with
    the encounter's highest speed (clamped to [v_c/4, v_c]), not with v_c alone. From rest it
    still engages below v_c/8, so a vehicle that starts pressed against an obstacle follows it."""
    cst = np.zeros(CSTATE_SIZE)
    args = ((0, 0, 1), (3, 0, 1), (1, 0, 0), 1.0, True)
    lams = [_follow(*args, cst=cst, v=(0.0, s, 0.0))[2] for s in np.linspace(0.3, 0.66, 37)]
    assert max(lams) == 0.0 and cst[CS_ENGAGED] == 0.0
    assert _follow(*args, cst=cst, v=(0.0, 0.4, 0.0))[2] == 0.0       # above 0.66 / 2
    assert _follow(*args, cst=cst, v=(0.0, 0.16, 0.0))[2] == 1.0      # below 0.66 / 4
    cst = np.zeros(CSTATE_SIZE)
    assert _follow(*args, cst=cst, v=(0.0, 0.2, 0.0))[2] == 0.0       # from rest: v_c/4 is the reference
    assert _follow(*args, cst=cst, v=(0.0, 0.01, 0.0))[2] > 0.0


def test_boundary_following_keeps_the_altitude_hold_of_a_multirotor():
    """Circulating about ±e_z, the goal force's vertical part is kept (it never presses into a
    vertical obstacle): the goal 1 m above and behind a wall gives an upward pull."""
    fb, fg, lam, _, _ = _follow((0, 0, 0), (3, 0, 1), (1, 0, 0), 1.0, vertical=True)
    assert lam == 1.0 and fb[2] == pytest.approx(fg[2], rel=1e-12)
    assert abs(fb[0]) < 1e-12 and np.linalg.norm(fb) == pytest.approx(np.linalg.norm(fg), rel=1e-9)
    # under a face whose normal is nearly vertical the axis is chosen again (e_z would circulate
    # under it for ever): the tangent then leads round the edge, towards the goal
    cst = np.zeros(CSTATE_SIZE)
    _follow((0, 0, 0), (3, 0, 3), (1, 0, 0), 1.0, True, cst=cst)
    assert tuple(cst[CS_AXIS:CS_AXIS + 3]) in ((0.0, 0.0, 1.0), (0.0, 0.0, -1.0))
    n_up = np.array([0.1, 0.0, 1.0]) / np.linalg.norm([0.1, 0.0, 1.0])
    fb, _, lam, _, _ = _follow((0, 0, 0), (3, 0, 3), n_up, 1.0, True, cst=cst)
    assert abs(cst[CS_AXIS + 2]) < 0.5 and fb[0] > 0.0


def test_boundary_following_is_continuous_where_it_fades_in():
    """f_b → f_g as the goal approaches the supporting plane (h → 0⁺) and at the detection range
    (at 0.5 m, beyond the contact guard's 0.4 m)."""
    x, n = np.zeros(3), (1.0, 0.0, 0.0)
    for goal in [(0.5 + 1e-7, 3.0, 0.0), (0.5 + 1e-4, 3.0, 0.0)]:
        fb, fg, lam, _, _ = _follow(x, goal, n, 0.5, vertical=False)
        assert lam < 1e-9 and np.allclose(fb, fg, atol=1e-8)
    fb, fg, lam, _, _ = _follow(x, (3, 0, 0), n, 2.0 - 1e-6, vertical=False)
    assert lam < 1e-12 and np.allclose(fb, fg, atol=1e-9)


def test_cruise_bound_settles_the_speed_at_v_max_in_free_space():
    """Far goal, no obstacle: the speed rises monotonically to v_c = v_max and stays below it."""
    sc = satellite_scenario(start=(-60.0, 0.0, 0.0), duration=60.0, orbit_rate=0.0, profile="safe")
    r = simulate(sc)
    speed = np.linalg.norm(r.velocity[:, 0], axis=1)
    cfg = sc.vehicles[0].controller
    assert speed.max() <= cfg.v_max * (1 + 1e-6)
    assert speed[r.t > 20.0].min() > 0.99 * cfg.v_max     # settled at the cruise speed (τ = m/k_v ≈ 0.8 s)
    F_x, F_v = cfg.goal_force_limits()
    assert F_v == pytest.approx(3.0 * cfg.k_v * cfg.v_max)
    assert F_x / math.sqrt(1 - (F_x / F_v) ** 2) == pytest.approx(cfg.k_v * cfg.v_max)


def test_paper_profile_keeps_the_linear_law():
    assert SatelliteParams().default_controller("paper").goal_force_limits() == (0.0, 0.0)
    assert ControllerConfig(profile="paper", force_limit_position=1.0).goal_force_limits() == (1.0, 0.0)
    with pytest.raises(ValueError, match="controller.profile"):
        QuadrotorParams().default_controller("fast")


# --------------------------------------------------------------------------- outcomes

def _run(sc):
    r = simulate(sc)
    m = r.metrics["vehicles"][0]
    return r, m, np.linalg.norm(r.velocity[:, 0], axis=1)


FAR = [  # (start, goal, obstacle): goals 20–60 m away behind obstacles of 5–25 m
    ((-18.0, 0.1, 1.0), (18.0, 0.0, 1.0), ObstacleSpec(Cylinder(radius=15.0, length=100.0), position=[0, 0, 1])),
    ((-28.0, 0.1, 0.0), (28.0, 0.0, 0.0), ObstacleSpec(Sphere(25.0), position=[0, 0, 0])),
    ((-12.0, 0.0, 2.0), (12.0, 0.0, 2.0), ObstacleSpec(Box(size=(5.0, 5.0, 5.0)), position=[0, 0, 2.5])),
]


@pytest.mark.parametrize("start,goal,obstacle", FAR)
def test_far_goal_quadrotor_default_settings(start, goal, obstacle):
    """Measured with the gentle turn (k_g = 2.5 m): clearance 0.144 / 0.143 / 0.142 m (cylinder,
    sphere, cube; above 0.2 m with the previous k_g = 10 m)."""
    sc = quad_scenario([obstacle], start=start, goal=goal, duration=120.0, dt=0.004, record_every=5,
                       profile="safe")
    r, m, speed = _run(sc)
    assert not m["collided"] and m["min_clearance_m"] > 0.1
    assert speed.max() <= 1.1 * sc.vehicles[0].controller.v_max


@pytest.mark.parametrize("start,goal,obstacle", FAR)
def test_far_goal_satellite_default_settings(start, goal, obstacle):
    sc = satellite_scenario([obstacle], start=start, goal=goal, duration=150.0, dt=0.02, profile="safe")
    r, m, speed = _run(sc)
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert speed.max() <= 1.1 * sc.vehicles[0].controller.v_max


WALL = ObstacleSpec(Box(size=(0.5, 100.0, 100.0)), position=[0.0, 0.0, 0.0])


def test_wide_wall_quadrotor_300_s_no_collision():
    """Measured: clearance 0.151 m with the gentle turn (0.396 m with the previous k_g = 10 m)."""
    sc = quad_scenario([WALL], start=(-4.0, 0.0, 1.0), goal=(3.0, 0.0, 1.0), duration=300.0, dt=0.004,
                       record_every=25, profile="safe")
    r, m, speed = _run(sc)
    assert not m["collided"] and m["min_clearance_m"] > 0.1
    assert speed.max() <= 1.1


def test_wide_wall_satellite_300_s_no_collision():
    sc = satellite_scenario([WALL], start=(-4.0, 0.0, 0.0), goal=(3.0, 0.0, 0.0), duration=300.0, dt=0.02,
                            orbit_rate=0.0, profile="safe")
    r, m, speed = _run(sc)
    assert not m["collided"] and m["min_clearance_m"] > 0.3


@pytest.mark.parametrize("profile", ["paper", "safe"])
def test_wide_wall_paper_profile_collides_safe_does_not(profile):
    """The issue's defect, kept visible: the paper profile's smooth weight is pressed into the wall."""
    sc = quad_scenario([WALL], start=(-4.0, 0.0, 1.0), goal=(3.0, 0.0, 1.0), duration=60.0, dt=0.004,
                       record_every=25, profile=profile)
    _, m, _ = _run(sc)
    assert m["collided"] == (profile == "paper")


def test_head_on_cylinder_arrives_within_2_cm_by_15_s():
    pole = ObstacleSpec(Cylinder(radius=0.3, length=3.0), position=[3.0, 0.0, 1.5])
    sc = quad_scenario([pole], start=(0.0, 0.0, 1.0), goal=(6.0, 0.0, 1.0), duration=15.0, profile="safe")
    r, m, _ = _run(sc)
    assert not m["collided"]
    err = np.linalg.norm(r.position[-1, 0] - np.array([6.0, 0.0, 1.0]))
    assert err < 0.02
    # it went round horizontally, not down the cylinder
    assert np.abs(r.position[:, 0, 2] - 1.0).max() < 0.05


@pytest.mark.parametrize("model", ["quad", "sat"])
def test_goal_straight_behind_a_sphere_arrives(model):
    """The saddle of a sphere with the goal exactly behind: the plain term stalls there."""
    if model == "quad":
        sc = quad_scenario([ObstacleSpec(Sphere(1.0), position=[0.0, 0.0, 1.0])], start=(-4.0, 0.0, 1.0),
                           goal=(3.0, 0.0, 1.0), duration=40.0, profile="safe")
    else:
        sc = satellite_scenario([ObstacleSpec(Sphere(1.0), position=[0.0, 0.0, 0.0])], start=(-5.0, 0.0, 0.0),
                                goal=(3.0, 0.0, 0.0), duration=60.0, orbit_rate=0.0, profile="safe")
    r, m, _ = _run(sc)
    assert not m["collided"]
    assert m["final_position_error_m"] < 0.02


# --------------------------------------------------------------------------- goal release

from gyroavoid.control.goal_release import release_factor, release_radius  # noqa: E402
from gyroavoid.control.saturation import limited_spring_potential  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(dx=st.tuples(*[st.floats(-30, 30, allow_nan=False)] * 3), v=st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3),
       F=st.sampled_from([math.inf, 0.2, 1.0, 5.0]), k_x=st.floats(0.1, 5.0), m=st.floats(0.03, 20.0))
def test_release_radius_inverts_the_goal_potential(dx, v, F, k_x, m):
    """Φ(r_E) = E: the radius is the largest goal distance the energy allows."""
    goal = (0.0, 0.0, 0.0)
    r_e = release_radius(m, k_x, F, dx, v, goal)
    kin = 0.5 * m * float(np.dot(v, v))
    E = (0.5 * k_x * float(np.dot(dx, dx)) if F == math.inf else limited_spring_potential(k_x, dx, F)) + kin
    phi = 0.5 * k_x * r_e ** 2 if F == math.inf else limited_spring_potential(k_x, (r_e, 0.0, 0.0), F)
    assert phi == pytest.approx(E, rel=1e-9, abs=1e-12)
    assert r_e >= np.linalg.norm(dx) * (1 - 1e-12)


@settings(max_examples=400, deadline=None)
@given(d=st.floats(-0.5, 3.0), n=_unit, g=st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3),
       extra=st.floats(0.0, 2.0), slack=st.floats(0.0, 0.5), margin=st.floats(0.01, 0.5))
def test_release_is_never_granted_within_the_margin(d, n, g, extra, slack, margin):
    """ρ > 0 only where the obstacle is more than the margin away (r_E ≥ ‖x_g − x‖ always); the
    margin is m for a goal at least 4 m clear and never less than min(m, c/8) (c the goal's own
    worst-case clearance); a goal with c ≤ 0 is never released."""
    n = np.array(n) / np.linalg.norm(n)
    r_e = float(np.linalg.norm(g)) + extra
    rho = release_factor(d, n, tuple(g), r_e, slack, margin)
    assert 0.0 <= rho <= 1.0
    c = d - float(n @ np.array(g)) - slack
    if d - slack <= min(margin, c / 8.0) or c <= 0.0 or (c >= 4.0 * margin and d <= margin):
        assert rho <= 1e-9                          # 0, but for round-off on the boundary itself
    if rho > 0.0:                                   # the whole energy ball clear by the margin
        assert c - r_e > min(margin, c / 8.0) * (1 - 1e-12)
    assert release_factor(d, n, tuple(g), -1.0, slack, margin) == 0.0


def test_release_margin_shrinks_smoothly_for_a_goal_near_the_obstacle():
    """m_j = c/8 for c ≤ 2m, blended into m over [2m, 4m], m beyond (bitwise the fixed margin):
    ρ continuous in c and r_E, whole once r_E < 3c/4 for a goal within 2m."""
    n, margin, slack = (1.0, 0.0, 0.0), 0.1, 0.0
    def rho(c, r_e):                                # vehicle at d = 1 m, goal c clear of the plane
        return release_factor(1.0, n, (1.0 - c, 0.0, 0.0), r_e, slack, margin)
    for c in (0.4, 0.7, 2.0):                        # c ≥ 4m: the fixed margin, bitwise
        for r_e in np.linspace(0.0, c, 23):
            assert rho(c, r_e) == smoothstep5((c - r_e - margin) / margin)
    for c in (0.02, 0.08, 0.15):                     # c ≤ 2m: m_j = c/8
        assert rho(c, 0.74 * c) == 1.0 and rho(c, 0.876 * c) == 0.0 and 0.0 < rho(c, 0.8 * c) < 1.0
    cs = np.linspace(0.001, 0.6, 200_001)            # continuity in c at fixed r_E (no step at 2m or 4m)
    for r_e in (0.01, 0.05, 0.1, 0.2, 0.25, 0.3):    # (0.25, 0.3: in the band at c = 4m, would see a step)
        vals = np.array([rho(c, r_e) for c in cs])
        assert np.abs(np.diff(vals)).max() < 0.02


def test_release_keeps_the_term_workless():
    v = np.array([0.3, -0.2, 0.1])
    n = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    d = np.array([0.6, 0.8])
    for r_e in (-1.0, 0.1, 0.3, 1.0):
        f, _ = total_gyroscopic_force(v, n, d, np.array([True, True]), 2, 1.0, 1.0, 1.0, ACTIVATION_TANGENT, 0.5, 0.5, 0.0,
                                      (0.0, 0.0, 1.0), 0.1, (-0.2, 0.1, 0.0), r_e, 0.0, 0.1)
        assert abs(float(f @ v)) < 1e-14


def test_goal_in_front_of_a_sphere_arrives_at_free_space_pace():
    """The creeping of the issue: the goal between the vehicle and a sphere just beyond it.
    The approach heads at the sphere, so with the hard turn of the previous default (k_g = 10 m over
    half the range) and without release the whole term slows the last metre (measured: 13.6 cm
    from the goal after 25 s); released, it arrives about as fast as with no obstacle at all (1 cm
    reached 2 s later than the obstacle-free run). The default's gentle turn (k_g = 2.5 m) arrives
    without release too (0.1 cm after 25 s) and with it as fast."""
    ball = ObstacleSpec(Sphere(0.35), position=[1.94, 0.05, 1.52])
    goal = np.array([3.0, 0.04, 1.61])
    err, t1cm = {}, {}
    hard = {"k_g": 5.0, "distance_band": 0.5}
    for name, obs, extra in (("held", [ball], dict(hard, goal_release=False)), ("released", [ball], hard),
                             ("free", [], {}), ("gentle", [ball], {})):
        sc = quad_scenario(obs, start=(5.0, 0.0, 1.6), goal=tuple(goal), duration=25.0, profile="safe", **extra)
        r, m, _ = _run(sc)
        assert not m["collided"]
        e = np.linalg.norm(r.position[:, 0] - goal, axis=1)
        err[name] = e
        far = np.nonzero(e > 0.01)[0]
        t1cm[name] = math.inf if far[-1] == e.size - 1 else r.t[far[-1] + 1]
    assert err["held"][-1] > 0.1                       # still creeping at 25 s
    assert t1cm["released"] < t1cm["free"] + 3.0       # within 1 cm at most 3 s after free flight
    assert err["released"][-1] < 1e-4
    assert t1cm["gentle"] < t1cm["free"] + 3.0 and err["gentle"][-1] < 1e-4


@pytest.mark.parametrize("model,goal_x,t_max", [("quad", -0.65, 25.0), ("quad", -0.7, 17.0), ("sat", -0.8, 35.0),
                                                 ("sat", -0.9, 30.0)])
def test_goal_just_in_front_of_a_wide_wall_is_reached(model, goal_x, t_max):
    """Goals 13–18 cm (quadrotor, sphere of 0.27 m) and 0.4–0.5 m (satellite) clear of the wide wall,
    approached heading at it: the margin shrinks with the goal's clearance, so the release comes in
    time. Measured (2026-12-22): quadrotor 20.3 s / 13.6 s (fixed margin: not within 40 s, 6.6 cm
    short / 32.4 s), satellite 28.6 s / 25.6 s (fixed margin: 61.0 s / 34.1 s)."""
    if model == "quad":
        sc = quad_scenario([WALL], start=(-4.0, 0.0, 1.0), goal=(goal_x, 0.0, 1.0), duration=t_max, dt=0.004,
                           record_every=5, profile="safe")
    else:
        sc = satellite_scenario([WALL], start=(-6.0, 0.0, 0.0), goal=(goal_x, 0.0, 0.0), duration=t_max, dt=0.02,
                                orbit_rate=0.0, profile="safe")
    r, m, _ = _run(sc)
    assert not m["collided"]
    assert m["time_to_goal_s"] is not None and m["time_to_goal_s"] < t_max


def test_released_satellite_energy_never_increases():
    """Algorithm 1, fixed goal: E = ½m‖ẋ‖² + Φ never increases, with release and the term together."""
    ball = ObstacleSpec(Sphere(0.5), position=[-1.4, 0.0, 0.0])
    sc = satellite_scenario([ball], start=(3.0, 0.3, 0.0), goal=(0.0, 0.0, 0.0), duration=60.0, dt=0.02,
                            orbit_rate=0.0, profile="safe")
    r, m, _ = _run(sc)
    c = sc.vehicles[0].controller
    F_x, _ = c.goal_force_limits()
    mass = sc.vehicles[0].params.mass
    E = np.array([0.5 * mass * float(v @ v) + limited_spring_potential(c.k_x, tuple(x), F_x)
                  for x, v in zip(r.position[:, 0], r.velocity[:, 0])])
    assert not m["collided"]
    assert np.diff(E).max() < 1e-7 * E[0]
    assert m["final_position_error_m"] < 0.01


# --- a reference never commands a velocity into an obstacle in range (approach_free_velocity) ---

from gyroavoid.control.activation import distance_weight  # noqa: E402
from gyroavoid.control.gyroscopic import approach_free_velocity  # noqa: E402


@settings(max_examples=300, deadline=None)
@given(vd=st.tuples(*[st.floats(-2.0, 2.0)] * 3), n=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
       d=st.floats(-0.1, 1.5))
def test_approach_free_velocity_removes_only_the_part_towards_the_obstacle(vd, n, d):
    nn = np.asarray(n)
    if np.linalg.norm(nn) < 1e-3:
        return
    nn = nn / np.linalg.norm(nn)
    R, band = 1.0, 0.5
    out = np.asarray(approach_free_velocity(np.asarray(vd), nn.reshape(1, 3), np.array([d]), np.array([True]), 1,
                                            R, band))
    a = float(nn @ np.asarray(vd))
    om = distance_weight(d, R, band)
    if a <= 0.0:
        np.testing.assert_array_equal(out, np.asarray(vd))            # moving away or along: untouched
    else:
        assert float(nn @ out) == pytest.approx((1.0 - om) * a, abs=1e-12)   # towards: scaled down by ω
        np.testing.assert_allclose(out - nn * float(nn @ out), np.asarray(vd) - nn * a, atol=1e-12)  # tangent kept
    if d <= (1.0 - band) * R:
        assert float(nn @ out) <= 1e-12                                # well within range: nothing towards it


def test_a_reference_does_not_fly_the_vehicle_into_a_popup():
    """Pop-up scene 939 of the safe-quadrotor-10k campaign: the vehicle stopped 0.3 m in front of the
    cylinder, where Γẋ ≈ 0 leaves condition (12) nothing to act on, and the reference's velocity
    (≈ 1 m/s, straight at it) flew it in at 1.5 m/s (−4.7 cm at 6.26 s). With the reference's
    approach velocity removed in range: no collision, the speed within 1.12 v_max, at the goal
    (measured with the gentle turn: clearance 0.266 m, peak speed 1.1004 m/s, catching up with the
    1 m/s reference after the turn; with the previous k_g = 10 m above 0.3 m and below 1.1 m/s)."""
    from gyroavoid.scenarios.generators import generate

    r = simulate(generate("popup", 939, "quadrotor", count=1).scenario)
    m = r.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert float(np.linalg.norm(np.asarray(r.velocity)[:, 0], axis=1).max()) < 1.12
    assert m["time_to_goal_s"] is not None and m["time_to_goal_s"] < 25.0


def test_approach_free_velocity_with_two_obstacles_leaves_no_approach_to_either():
    """Two obstacles either side of a gap (normals 120° apart), both well within range: a single
    pass of removals gave back 0.375 m/s towards the first; the projections leave none."""
    n = np.array([[0.5, math.sqrt(3) / 2, 0.0], [0.5, -math.sqrt(3) / 2, 0.0]])
    out = np.asarray(approach_free_velocity(np.array([1.0, 0.0, 0.0]), n, np.array([0.1, 0.1]),
                                            np.array([True, True]), 2, 1.0, 0.5))
    assert float(n[0] @ out) <= 1e-9 and float(n[1] @ out) <= 1e-9
    np.testing.assert_allclose(out, 0.0, atol=1e-9)          # the gap's cone admits no forward motion here
    # one obstacle out of range: only the other constrains
    out = np.asarray(approach_free_velocity(np.array([1.0, 0.0, 0.0]), n, np.array([0.1, 5.0]),
                                            np.array([True, True]), 2, 1.0, 0.5))
    np.testing.assert_allclose(out, [0.75, -math.sqrt(3) / 4, 0.0], atol=1e-12)   # towards the far one: allowed
