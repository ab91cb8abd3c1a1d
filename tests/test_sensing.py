"""Sensing kernels (simulation/sensing.py): field of view, range, noise, rate and memory."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from gyroavoid.control.gyroscopic import total_gyroscopic_force
from gyroavoid.simulation.sensing import (MEM_VALID, SP_EVERY, SensorConfig, counter_normals, new_memory,
                                          sense_obstacles)

DT = 0.01


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


class Sensor:
    """One vehicle's sensor state, stepping sense_obstacles like the loop will."""

    def __init__(self, cfg, K, detection_range=2.0, vehicle=0):
        self.prm = cfg.packed(DT, detection_range)
        self.mem = new_memory(1, K)[0]
        self.K = K
        self.vehicle = vehicle

    def step(self, k, x, R, d, n, present=None):
        K = self.K
        od, on, ov = np.zeros(K), np.zeros((K, 3)), np.zeros(K, np.bool_)
        pres = np.ones(K, np.bool_) if present is None else np.asarray(present, np.bool_)
        cnt = sense_obstacles(self.prm, self.vehicle, k, k * DT, np.asarray(x, float), np.asarray(R, float),
                              np.asarray(d, float), np.asarray(n, float), pres, K, self.mem, od, on, ov)
        return cnt, od, on, ov


def test_default_sensor_passes_the_true_pairs_unchanged():
    rng = np.random.default_rng(1)
    K = 6
    s = Sensor(SensorConfig(), K, detection_range=2.0)
    for k in range(20):
        d = rng.uniform(-0.1, 4.0, K)
        n = rng.normal(size=(K, 3))
        n /= np.linalg.norm(n, axis=1)[:, None]
        present = rng.random(K) < 0.8
        cnt, od, on, ov = s.step(k, rng.normal(size=3), _rot_z(rng.uniform(0, 6)), d, n, present)
        vis = present & (d < 2.0)
        np.testing.assert_array_equal(ov, vis)
        np.testing.assert_array_equal(od[vis], d[vis])
        np.testing.assert_array_equal(on[vis], n[vis])
        assert cnt == vis.sum()


def test_obstacle_outside_the_field_of_view_is_not_used():
    K = 2
    s = Sensor(SensorConfig(fov_deg=90.0), K, detection_range=2.0)
    # obstacle 0 ahead (+x), obstacle 1 to the left (+y), both within range
    d = np.array([1.0, 0.8])
    n = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    cnt, od, on, ov = s.step(0, np.zeros(3), np.eye(3), d, n)
    assert list(ov) == [True, False] and cnt == 1
    assert od[1] == 0.0 and np.all(on[1] == 0.0)
    # the controller's input is that of a world without obstacle 1
    v = np.array([0.7, 0.5, 0.0])
    args = (1.0, 1.0, 2.0, 1, 0.5, 0.5, 0.0)
    f_sensed, w_sensed = total_gyroscopic_force(v, on, od, ov, K, *args)
    f_alone, w_alone = total_gyroscopic_force(v, n[:1], d[:1], np.array([True]), 1, *args)
    f_all, _ = total_gyroscopic_force(v, n, d, np.array([True, True]), K, *args)
    np.testing.assert_array_equal(f_sensed, f_alone)
    assert w_sensed == w_alone
    assert np.linalg.norm(f_all - f_alone) > 1e-3         # obstacle 1 would have changed the command
    # yawing the vehicle by 90° swaps what it sees (cone about body +x)
    s2 = Sensor(SensorConfig(fov_deg=90.0), K, detection_range=2.0)
    _, _, _, ov = s2.step(0, np.zeros(3), _rot_z(math.pi / 2), d, n)
    assert list(ov) == [False, True]
    # a custom body axis; the edge of the cone is inside (≥ cos(fov/2))
    s3 = Sensor(SensorConfig(fov_deg=90.0, axis=(0, 1, 0)), K)
    _, _, _, ov = s3.step(0, np.zeros(3), np.eye(3), d, np.array([[math.cos(math.pi / 4 + 1e-9),
                                                                    math.sin(math.pi / 4 + 1e-9), 0], [0, 1, 0]]))
    assert list(ov) == [True, True]


def test_range_and_presence():
    s = Sensor(SensorConfig(range=1.0), 3, detection_range=5.0)
    n = np.tile([1.0, 0, 0], (3, 1))
    _, _, _, ov = s.step(0, np.zeros(3), np.eye(3), [0.99, 1.0, 0.5], n, present=[True, True, False])
    assert list(ov) == [True, False, False]


def test_noise_statistics_and_determinism():
    sr, sb = 0.05, 0.02
    K = 1
    n0 = np.array([[0.6, 0.0, 0.8]])
    e1 = np.array([0.0, 1.0, 0.0])
    e2 = np.cross(n0[0], e1)
    dd, a1, a2 = [], [], []
    s = Sensor(SensorConfig(noise_std=(sr, sb), seed=42), K, detection_range=5.0)
    for k in range(20000):
        _, od, on, ov = s.step(k, np.zeros(3), np.eye(3), [2.0], n0)
        assert ov[0] and abs(np.linalg.norm(on[0]) - 1.0) < 1e-14
        dd.append(od[0] - 2.0)
        a1.append(math.asin(on[0] @ e1))
        a2.append(math.asin(on[0] @ e2))
    dd, a1, a2 = np.array(dd), np.array(a1), np.array(a2)
    n = len(dd)
    assert abs(dd.mean()) < 4 * sr / math.sqrt(n)
    assert dd.std() == pytest.approx(sr, rel=0.03)
    for a in (a1, a2):
        assert abs(a.mean()) < 4 * sb / math.sqrt(n)
        assert a.std() == pytest.approx(sb, rel=0.03)
    assert abs(np.corrcoef(dd, a1)[0, 1]) < 0.03 and abs(np.corrcoef(a1, a2)[0, 1]) < 0.03
    assert stats.kstest(dd / sr, "norm").pvalue > 1e-3
    # same seed: the same numbers; another seed or vehicle: different ones
    def first(seed, vehicle=0):
        t = Sensor(SensorConfig(noise_std=(sr, sb), seed=seed), K, detection_range=5.0, vehicle=vehicle)
        return t.step(7, np.zeros(3), np.eye(3), [2.0], n0)[1][0]
    assert first(42) == first(42)
    assert first(42) != first(43) and first(42) != first(42, vehicle=1)
    # the draws are a pure function of (seed, vehicle, step, slot): order does not matter
    fwd = [counter_normals(5, v, k, j) for v in range(3) for k in range(4) for j in range(5)]
    rev = [counter_normals(5, v, k, j) for v in reversed(range(3)) for k in reversed(range(4))
           for j in reversed(range(5))][::-1]
    assert fwd == rev


def test_sensing_rate_holds_and_propagates_between_updates():
    cfg = SensorConfig(rate_hz=20.0)          # 50 ms: every 5 control periods of 10 ms
    assert cfg.updates_every(DT) == 5 and cfg.effective_rate_hz(DT) == pytest.approx(20.0)
    s = Sensor(cfg, 2, detection_range=10.0)
    assert s.prm[SP_EVERY] == 5
    n = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    v = np.array([0.4, 0.1, 0.0])                 # towards the wall ahead (a plane x = 3)
    present1 = False
    for k in range(23):
        x = v * k * DT
        d_true = np.array([3.0 - x[0], 2.0 - x[1]])
        present1 = present1 or k == 7               # obstacle 1 appears between updates
        _, od, on, ov = s.step(k, x, np.eye(3), d_true, n, present=[True, present1])
        # plane: the propagated distance d̃ − ñᵀ(x − x_meas) is the true one
        assert od[0] == pytest.approx(d_true[0], abs=1e-12)
        np.testing.assert_array_equal(on[0], n[0])
        # obstacle 1 is known only from the first update after it appeared (k = 10)
        assert ov[1] == (k >= 10)
    # a noisy measurement is held (only propagated) until the next update
    s = Sensor(SensorConfig(rate_hz=20.0, noise_std=(0.1, 0.0), seed=1), 1, detection_range=10.0)
    held = []
    for k in range(10):
        _, od, _, _ = s.step(k, np.zeros(3), np.eye(3), [3.0], n[:1])
        held.append(od[0])
    assert len(set(held[:5])) == 1 and len(set(held[5:])) == 1 and held[0] != held[5]


def test_memory_keeps_then_forgets():
    cfg = SensorConfig(fov_deg=60.0, memory_s=0.3, rate_hz=50.0)      # updates every 2 periods
    s = Sensor(cfg, 1, detection_range=5.0)
    n = np.array([[1.0, 0, 0]])
    known = []
    for k in range(80):
        R = np.eye(3) if k < 20 else _rot_z(math.pi / 2)      # at k = 20 the vehicle turns away
        _, od, on, ov = s.step(k, np.zeros(3), R, [2.0], n)
        known.append(bool(ov[0]))
        if ov[0]:
            assert od[0] == 2.0 and np.all(on[0] == n[0])
    # last seen at the update k = 18 (t = 0.18 s); kept while t − 0.18 ≤ 0.3, forgotten at the first
    # update after that (k = 50, t = 0.50 s)
    first_lost = known.index(False)
    assert first_lost == 50 and not any(known[50:]) and all(known[:50])
    # memory 0: forgotten at the first update that does not see it
    s = Sensor(SensorConfig(fov_deg=60.0), 1, detection_range=5.0)
    known = [bool(s.step(k, np.zeros(3), np.eye(3) if k < 3 else _rot_z(2.0), [2.0], n)[3][0]) for k in range(6)]
    assert known == [True, True, True, False, False, False]
    assert s.mem[0, MEM_VALID] == 0.0


def test_degenerate_inputs_never_nan():
    s = Sensor(SensorConfig(fov_deg=120.0, noise_std=(0.1, 0.1), memory_s=1.0), 4, detection_range=5.0)
    d = np.array([np.nan, 0.0, -0.2, np.inf])
    n = np.array([[0.0, 0, 0], [1.0, 0, 0], [np.nan, 0, 0], [1.0, 0, 0]])
    for k in range(5):
        cnt, od, on, ov = s.step(k, np.zeros(3), np.eye(3), d, n)
        assert np.all(np.isfinite(od)) and np.all(np.isfinite(on))
        assert list(ov) == [False, True, False, False]
    # zero distance, contact, and a normal exactly along a world axis (bearing basis) are fine
    assert on[1] @ on[1] == pytest.approx(1.0)


def test_config_validation_names_the_field():
    for kwargs, field in [({"range": 0.0}, "sensor.range"), ({"fov_deg": 0.0}, "sensor.fov_deg"),
                          ({"fov_deg": 400.0}, "sensor.fov_deg"), ({"noise_std": (-1.0, 0.0)}, "sensor.noise_std"),
                          ({"noise_std": (0.1,)}, "sensor.noise_std"), ({"rate_hz": 0.0}, "sensor.rate_hz"),
                          ({"memory_s": -1.0}, "sensor.memory_s"), ({"axis": (0, 0, 0)}, "sensor.axis"),
                          ({"axis": (1, 0)}, "sensor.axis"), ({"seed": -1}, "sensor.seed"),
                          ({"rate_hz": math.nan}, "sensor.rate_hz")]:
        with pytest.raises(ValueError, match=field.replace("[", r"\[")):
            SensorConfig(**kwargs).validated()
    p = SensorConfig(fov_deg=360.0, axis=(0, 0, 2.0), rate_hz=1e6).packed(DT, 3.0)
    assert p[0] == 3.0 and p[1] < -1.0 and np.allclose(p[2:5], [0, 0, 1]) and p[SP_EVERY] == 1
