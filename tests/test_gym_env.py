"""Gymnasium environments (gyroavoid.integrations.gymnasium): Gymnasium's own checkers, the vector
environment against Gymnasium's SyncVectorEnv of single environments, the environment step against
``simulate``, and the safety layer's outcome (collisions) on seeded scenes."""
from __future__ import annotations

from importlib import metadata

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.utils.env_match import check_environments_match  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

import gyroavoid.integrations.gymnasium as ga  # noqa: E402
from gyroavoid.integrations.gymnasium import _kernel as K  # noqa: E402
from gyroavoid.simulation import Reference, simulate  # noqa: E402


# ----------------------------------------------------------------------------- Gymnasium's checkers

@pytest.mark.parametrize("cls", [ga.QuadrotorAvoidEnv, ga.SatelliteAvoidEnv])
@pytest.mark.parametrize("safety", [False, True])
def test_check_env_passes(cls, safety):
    env = ga.GyroscopicSafetyLayer(cls(scene_pool=8), enabled=safety)
    check_env(env, skip_render_check=True)
    check_env(env.unwrapped, skip_render_check=True)


def test_registered_ids_make_both_kinds_of_environment():
    env = gymnasium.make("gyroavoid/Quadrotor-v0")
    assert isinstance(env.unwrapped, ga.QuadrotorAvoidEnv)
    venv = gymnasium.make_vec("gyroavoid/Satellite-v0", num_envs=3, vectorization_mode="vector_entry_point",
                              scene_pool=4)
    assert isinstance(venv, ga.SatelliteAvoidVectorEnv) and venv.num_envs == 3
    # the package's gymnasium.envs entry point names the registration function
    eps = [e for e in metadata.entry_points(group="gymnasium.envs") if e.name == "gyroavoid"]
    assert len(eps) == 1 and eps[0].load() is ga.register_envs


def test_vector_env_spaces_and_autoreset_mode():
    venv = ga.QuadrotorAvoidVectorEnv(num_envs=5, scene_pool=4)
    single = ga.QuadrotorAvoidEnv()
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, 5)
    assert venv.action_space == batch_space(single.action_space, 5)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=3)
    assert obs in venv.observation_space and obs.dtype == np.float32
    assert set(ga.envs.INFO_KEYS) <= set(info) and all(info["_" + k].all() for k in ga.envs.INFO_KEYS)


@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
def test_vector_env_equals_sync_vector_env_of_single_envs(model):
    """Gymnasium's SyncVectorEnv over single environments is the reference of the vector API
    (next-step auto-reset, seeding world i with seed + i): same observations, rewards,
    terminations and truncations, step for step, through several auto-resets."""
    n, steps = 4, 60
    kw = dict(scene_pool=6, max_episode_steps=9 if model == "quadrotor" else 4)
    single = ga.QuadrotorAvoidEnv if model == "quadrotor" else ga.SatelliteAvoidEnv
    vec = ga.QuadrotorAvoidVectorEnv if model == "quadrotor" else ga.SatelliteAvoidVectorEnv
    ref = SyncVectorEnv([lambda: single(**kw) for _ in range(n)], autoreset_mode=AutoresetMode.NEXT_STEP)
    venv = vec(num_envs=n, **kw)
    o1, _ = ref.reset(seed=11)
    o2, _ = venv.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        r1 = ref.step(a)
        r2 = venv.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(r1[4]["scene_seed"], r2[4]["scene_seed"])
        resets += int((r1[2] | r1[3]).sum())
    assert resets >= n       # every world went through at least one auto-reset


def test_single_env_matches_the_registered_one_and_is_deterministic():
    a = ga.QuadrotorAvoidEnv(scene_pool=4)
    b = gymnasium.make("gyroavoid/Quadrotor-v0", scene_pool=4, disable_env_checker=True)
    check_environments_match(a, b, num_steps=50, seed=5, skip_render=True)


# ----------------------------------------------------------------------------- the physics is the simulator's

def test_one_step_is_simulate_with_the_commanded_line_reference():
    """A step of P controller periods under action a is ``simulate`` of the same scene with the
    reference x_r(t) = x₀ + v t, ẋ_r = v, v = speed_limit · a (the law, loop and integrator are
    the simulator's): final state equal to 1e-9."""
    P = 150
    env = ga.QuadrotorAvoidEnv(periods_per_step=P, scene_pool=1, safety_layer=True)
    obs0, info = env.reset(seed=0)
    a = np.array([0.6, -0.3, 0.1], np.float32)
    obs1, *_ = env.step(a)
    sc = env.unwrapped._worlds.pool.scenario(int(info["scene_seed"])).scenario
    v0 = sc.vehicles[0]
    vel = env.task.speed_limit * a.astype(float)
    veh = type(v0)(name=v0.name, params=v0.params, goal=v0.goal, position=v0.position, velocity=v0.velocity,
                   attitude=v0.attitude, controller=v0.controller, shape=v0.shape,
                   reference=Reference(kind="line", start=v0.position, velocity=vel, lookahead=0.0))
    sc2 = type(sc)(name="line", vehicles=[veh], obstacles=sc.obstacles, duration=P * env.task.dt, dt=sc.dt,
                   environment=sc.environment)
    res = simulate(sc2)
    goal = np.asarray(v0.goal.position)
    np.testing.assert_allclose(goal - obs1[0:3], res.position[-1, 0], atol=2e-6)   # float32 observation
    w = env.unwrapped._worlds
    np.testing.assert_allclose(w.pos[0], res.position[-1, 0], atol=1e-9)
    np.testing.assert_allclose(w.vel[0], res.velocity[-1, 0], atol=1e-9)


#: a Crazyflie (vehicles/multirotors.py: RotorPy's parameters, 72 ms motors) with RotorPy's crazyflie drag
_LAGGED = {"preset": "crazyflie", "drag_coefficients": [0.5e-2, 0.5e-2, 1e-2], "rotor_drag": 1.19e-4,
           "induced_inflow": 2.32e-4, "translational_lift": 3.39e-3}


def _line_step(vehicle_params, P=150, substeps=1):
    """(environment after one step of P periods, ``simulate`` of the same scene with the commanded line)."""
    env = ga.QuadrotorAvoidEnv(periods_per_step=P, scene_pool=1, safety_layer=True, substeps=substeps,
                               vehicle_params=vehicle_params)
    _, info = env.reset(seed=0)
    a = np.array([0.6, -0.3, 0.1], np.float32)
    env.step(a)
    sc = env.unwrapped._worlds.pool.scenario(int(info["scene_seed"])).scenario
    v0 = sc.vehicles[0]
    veh = type(v0)(name=v0.name, params=v0.params, goal=v0.goal, position=v0.position, velocity=v0.velocity,
                   attitude=v0.attitude, controller=v0.controller, shape=v0.shape,
                   reference=Reference(kind="line", start=v0.position, velocity=env.task.speed_limit * a.astype(float),
                                       lookahead=0.0))
    sc2 = type(sc)(name="line", vehicles=[veh], obstacles=sc.obstacles, duration=P * env.task.dt, dt=sc.dt,
                   substeps=substeps, environment=sc.environment)
    return env, simulate(sc2)


@pytest.mark.parametrize("substeps", [1, 4])
def test_a_step_flies_the_motor_lag_and_the_drag_as_simulate_does(substeps):
    """A multirotor with motor lag and aerodynamics (the Crazyflie preset, 72 ms motors, RotorPy's
    drag) in the environment: one step of 150 periods is ``simulate``'s flight of the same scene
    and commanded line to 1e-9 — the plant is the simulator's (kernel.integrate_period), motors
    and drag included — and differs by more than a centimetre from the same vehicle with instant
    motors and no drag (so the test would see a step that left them out)."""
    env, res = _line_step(_LAGGED, substeps=substeps)
    w = env.unwrapped._worlds
    assert w.veh[0]["motor_tau"] == pytest.approx(0.072) and w.veh[0]["aero"] == 1
    np.testing.assert_allclose(w.pos[0], res.position[-1, 0], atol=1e-9)
    np.testing.assert_allclose(w.vel[0], res.velocity[-1, 0], atol=1e-9)
    np.testing.assert_allclose(w.rot[0], res.rotation[-1, 0], atol=1e-9)
    instant = {k: v for k, v in _LAGGED.items() if k == "preset"} | {"motor_time_constant": 0.0}
    env2, _ = _line_step(instant, substeps=substeps)
    assert np.linalg.norm(env2.unwrapped._worlds.pos[0] - w.pos[0]) > 0.01


def test_velocity_command_is_tracked_in_free_flight():
    """Held for 4 s with no obstacle within the detection range, a 0.5 m/s command along y is the
    quadrotor's velocity within 2 cm/s, and the altitude is held within 5 cm."""
    env = ga.QuadrotorAvoidEnv(scene_params={"count": 1, "max_tries": 30}, scene_pool=1, max_episode_steps=10_000)
    obs, info = env.reset(seed=1)
    z0 = -obs[2]
    for _ in range(400):
        obs, r, term, trunc, info = env.step(np.array([0.0, 0.5, 0.0], np.float32))
        assert not term or info["out_of_bounds"]
        if term:
            break
    assert abs(obs[4] - 0.5) < 0.02 and abs(obs[3]) < 0.02
    assert abs(-obs[2] - z0) < 0.05


# ----------------------------------------------------------------------------- the safety layer's outcome

def _episodes(venv, policy, episodes, seed, hold=50):
    """Run ``episodes`` episodes (the first of each world, then as they come); outcome counts."""
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    n = venv.num_envs
    quota = -(-episodes // n)
    finished = np.zeros(n, np.int64)
    out = dict(episodes=0, collision=0, success=0, active_steps=0, engage_steps=0)
    k = 0
    while finished.min() < quota:
        if policy == "random":
            if k % hold == 0:
                action = rng.uniform(-1, 1, (n, 3))
        else:
            g = obs[:, :3].astype(float)
            action = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)
        obs, r, term, trunc, info = venv.step(action)
        k += 1
        live = finished < quota
        out["active_steps"] += int((info["safety_active"] & live).sum())
        out["engage_steps"] += int(((info["safety_engagement"] > 0.99) & live).sum())
        end = (term | trunc) & live
        out["episodes"] += int(end.sum())
        out["collision"] += int((info["collision"] & end).sum())
        out["success"] += int((info["success"] & end).sum())
        finished += end
    return out


@pytest.mark.parametrize("policy", ["random", "goal"])
def test_quadrotor_safety_layer_removes_every_collision(policy):
    """Same seeded scenes, same policy: without the layer the quadrotor collides (the go-to-goal
    policy in most scenes, the random one — a random action held for 0.5 s — in about a fifth);
    with it, not once (1,024 random / 512 go-to-goal episodes), while the layer acted with its
    full condition-(12) correction, and the go-to-goal policy still reaches the goal."""
    kw = dict(num_envs=256, scene_pool=256)
    n = 1024 if policy == "random" else 512
    off = _episodes(ga.GyroscopicSafetyLayerVector(ga.QuadrotorAvoidVectorEnv(**kw), enabled=False), policy, n, 7)
    on = _episodes(ga.GyroscopicSafetyLayerVector(ga.QuadrotorAvoidVectorEnv(**kw), enabled=True), policy, n, 7)
    assert off["episodes"] >= n and on["episodes"] >= n
    assert off["active_steps"] == 0
    assert off["collision"] >= (0.5 if policy == "goal" else 0.05) * off["episodes"]
    assert on["collision"] == 0
    assert on["active_steps"] > 0 and on["engage_steps"] > 0
    if policy == "goal":
        assert on["success"] >= 0.9 * on["episodes"]


@pytest.mark.parametrize("preset", ["crazyflie", "quad-2kg"])
def test_other_multirotors_fly_the_task_with_their_own_gains(preset):
    """``vehicle_params={"preset": ...}``: a 30 g Crazyflie (72 ms motors) or a 2 kg quadrotor in
    the quadrotor task flies with its own gains (controller.profile "safe", chosen because a
    vehicle was given): flying straight at the goal it collides in nearly every scene without
    the layer, in none with it, and reaches the goal in most (measured on 512 episodes of 256 worlds
    with the gentle-turn default: 98 % / 93 %; 86 % / 73 % with the previous k_g = 10 m)."""
    env = ga.QuadrotorAvoidVectorEnv(num_envs=128, scene_pool=128, vehicle_params={"preset": preset})
    assert env.task.controller["profile"] == "safe"
    off = _episodes(env, "goal", 256, seed=0)
    env.set_safety_layer(True)
    on = _episodes(env, "goal", 256, seed=0)
    assert off["collision"] > 0.95 * off["episodes"]
    assert on["collision"] == 0 and on["success"] > 0.8 * on["episodes"]
    paper = ga.QuadrotorAvoidEnv(vehicle_params={"preset": preset}, controller={"profile": "paper"})
    assert paper.task.controller["profile"] == "paper"   # a profile given is kept
    same = ga.QuadrotorAvoidEnv(vehicle_params={"motor_time_constant": 0.03})   # Fig. 4's mass and inertia
    assert same.task.controller["profile"] == "paper" and same.task.vehicle_params == {"motor_time_constant": 0.03}


def test_satellite_safety_layer_removes_the_go_to_goal_collisions():
    kw = dict(num_envs=128, scene_pool=128)
    off = _episodes(ga.SatelliteAvoidVectorEnv(**kw, safety_layer=False), "goal", 128, 3)
    on = _episodes(ga.SatelliteAvoidVectorEnv(**kw, safety_layer=True), "goal", 128, 3)
    assert off["collision"] >= 0.2 * off["episodes"]
    assert on["collision"] == 0 and on["success"] >= 0.85 * on["episodes"]


def test_safety_wrapper_reports_interventions_per_episode():
    env = ga.GyroscopicSafetyLayer(ga.QuadrotorAvoidEnv(scene_pool=1))
    obs, info = env.reset(seed=0)
    assert info["safety_interventions"] == 0 and env.unwrapped.safety_layer
    total = 0
    for _ in range(3000):
        g = obs[:3] / max(np.linalg.norm(obs[:3]), 1e-9)
        obs, r, term, trunc, info = env.step(g.astype(np.float32))
        total += int(info["safety_active"])
        assert info["safety_interventions"] == total
        assert 0.0 <= info["safety_engagement"] <= 1.0 and 0.0 <= info["safety_weight"] <= 1.0
        if term or trunc:
            break
    assert info["success"] and not info["collision"] and total > 0


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("kwargs, name", [
    (dict(num_envs=0), "num_envs"), (dict(speed_limit=-1.0), "speed_limit"), (dict(bogus=1), "bogus"),
    (dict(scene_pool=0), "scene_pool"), (dict(periods_per_step=0), "periods_per_step"),
    (dict(render_mode="human"), "render_mode"), (dict(vehicle_params={"mass": -1.0}), "vehicle_params.mass"),
    (dict(vehicle_params={"preset": "crazyfly"}), "vehicle_params.preset"), (dict(vehicle_params=3), "vehicle_params"),
    (dict(scene_params={"vehicle_params": {}}), "scene_params.vehicle_params"),
])
def test_bad_settings_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name}: "):
        ga.QuadrotorAvoidVectorEnv(**{"num_envs": 2, **kwargs})


def test_bad_action_and_scene_name_the_argument():
    env = ga.QuadrotorAvoidEnv(scene_pool=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="^action: must have shape"):
        env.step(np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="^action: must be finite"):
        env.step(np.array([np.nan, 0, 0], np.float32))
    venv = ga.QuadrotorAvoidVectorEnv(num_envs=2, scene_pool=1)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="^actions: must have shape"):
        venv.step(np.zeros((3, 3)))
    bad = ga.SatelliteAvoidEnv(scene="cylinder-forest")      # a box satellite and a cylinder: coal only
    with pytest.raises(ValueError, match="^scene: "):
        bad.reset(seed=0)


def test_observation_lists_the_nearest_obstacles_in_order():
    env = ga.QuadrotorAvoidEnv(scene_pool=1, sensing_range=50.0, nearest=4)
    obs, info = env.reset(seed=2)
    d = obs[18::4]
    n = obs[18:].reshape(4, 4)[:, 1:]
    assert np.all(np.diff(d) >= 0) and abs(d[0] - info["clearance"]) < 1e-6
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    assert K.F_REWARD == 0


_PLAIN = """
import sys, numpy as np
import gyroavoid.integrations.gymnasium as ga
cls = ga.QuadrotorAvoidEnv if sys.argv[1] == "quadrotor" else ga.SatelliteAvoidEnv
env = ga.GyroscopicSafetyLayer(cls(scene_pool=1))
obs, _ = env.reset(seed=0)
rows = [obs]
for a in np.random.default_rng(0).uniform(-1, 1, (40, 3)).astype(np.float32):
    obs, *_ = env.step(a)
    rows.append(obs)
np.save(sys.argv[2], np.array(rows))
"""


@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
def test_uncompiled_env_equals_compiled(tmp_path, model):
    """The environment's step run as plain Python (NUMBA_DISABLE_JIT=1) gives the compiled
    observations (float32) for 40 steps with the safety layer on."""
    import os
    import subprocess
    import sys
    out = tmp_path / "plain.npy"
    subprocess.run([sys.executable, "-c", _PLAIN, model, str(out)], check=True,
                   env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=600)
    subprocess.run([sys.executable, "-c", _PLAIN, model, str(tmp_path / "jit.npy")], check=True, timeout=600)
    np.testing.assert_allclose(np.load(out), np.load(tmp_path / "jit.npy"), atol=1e-6, rtol=0)


def test_single_env_info_is_the_vector_info_of_its_world():
    """The single environment builds its info from scalars (envs._info_one, for speed): the same
    keys, values and Python types as the vector infos of world 0 (envs._infos), over an episode."""
    from gyroavoid.integrations.gymnasium.envs import _info_one, _infos
    env = ga.GyroscopicSafetyLayer(ga.QuadrotorAvoidEnv(scene_pool=4))
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(60):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, 3))
        w = env.unwrapped._worlds
        ref = {k: v[0].item() for k, v in _infos(w).items()}
        info = {k: v for k, v in info.items() if k != "safety_interventions"}   # the wrapper's own
        assert info == ref and list(info) == list(ref)
        assert {k: type(v) for k, v in info.items()} == {k: type(v) for k, v in ref.items()}
        assert _info_one(w) == info
        if term or trunc:
            env.reset()
