"""Sensing limits: field of view, range, noise, a slow sensor and a memory of what was seen.

The compiled loop measures the true distance d and unit normal n (vehicle → obstacle) of
every pair (eq. 5). With a sensor, the controller no longer gets these directly: for each
vehicle and each obstacle slot, :func:`sense_obstacles` runs between proximity and the
controller and turns the true pairs into what the vehicle knows:

(a) **field of view** — a cone of half-angle fov/2 about a body axis a (world axis R a): an
    obstacle is seen only if the direction n to its nearest point satisfies nᵀ(R a) ≥
    cos(fov/2) (fov = 360° sees everything). Default axis: body +x, the quadrotor's heading
    and, by this project's choice, the satellite's "front" face;
(b) **range** — seen only if the true d < range (strict, as the controller's detection range);
(c) **noise** — a seen obstacle is reported as d̃ = d + σ_r z₁ and ñ = n rotated by the angle
    vector σ_b (z₂ e₁ + z₃ e₂) (e₁, e₂ ⟂ n, exponential map: ñ is a unit vector whose two
    tangent-plane angles are N(0, σ_b²)), with z₁…z₃ standard normal from a counter-based
    generator (splitmix64 of (seed, vehicle, step, slot), Box–Muller) — the same inputs give
    the same noise whatever the evaluation order or thread schedule;
(d) **rate** — the sensor updates every k control periods (k = round(1/(rate·h)) ≥ 1);
    between updates the last measurement is propagated by the vehicle's own motion,
    d = d̃ − ñᵀ(x − x_meas), ñ unchanged (exact for a plane, first order otherwise);
(e) **memory** — an obstacle that is not seen at an update keeps its last measurement for
    ``memory_s`` seconds after it was last seen (propagated as in (d)), then is forgotten.
    Validity changes only at updates: with memory_s = 0 an obstacle is used until the first
    update that does not see it.

Detection and the field of view use the true geometry (a real sensor sees what is there);
noise is added to what it reports. The true distances still drive clearance and collision
metrics; only the controller's inputs change.

Memory layout, shared by the single and batch paths: per vehicle a float array
(K, MEM_SIZE) with columns MEM_D (distance, m), MEM_N..MEM_N+2 (normal), MEM_X..MEM_X+2
(vehicle position at the measurement, m, world), MEM_T (time last seen, s) and MEM_VALID
(1 known, 0 not); the loop holds (N, K, MEM_SIZE) zeros initially (:func:`new_memory`).
Sensor parameters are packed per vehicle into a float array (SP_SIZE,) by
:meth:`SensorConfig.packed`.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .._jit import hot, jit
from ..checks import ValidatedOnce, above, at_least, in_interval, is_number, number, sized
from ..errors import ScenarioError

__all__ = ["SP_RANGE", "SP_COS_HALF", "SP_AXIS", "SP_SIGMA_R", "SP_SIGMA_B", "SP_EVERY", "SP_MEMORY", "SP_SEED",
           "SP_SIZE", "SENSOR_NONE", "SENSOR_MODEL", "SENSOR_LIDAR", "MEM_D", "MEM_N", "MEM_X", "MEM_T", "MEM_VALID",
           "MEM_SIZE", "SensorConfig", "new_memory", "counter_normals", "in_field_of_view", "sense_obstacles"]

# packed sensor parameters (SensorConfig.packed)
SP_RANGE = 0      # m
SP_COS_HALF = 1   # cos(fov/2); −2 when fov = 360° (everything is in view)
SP_AXIS = 2       # body axis of the cone (3), unit
SP_SIGMA_R = 5    # range noise std, m
SP_SIGMA_B = 6    # bearing noise std, rad
SP_EVERY = 7      # sensor update every this many control periods (≥ 1)
SP_MEMORY = 8     # s
SP_SEED = 9       # integer seed (0 ≤ seed < 2⁵³, stored as a float)
SP_SIZE = 10

# memory columns
MEM_D = 0
MEM_N = 1
MEM_X = 4
MEM_T = 7
MEM_VALID = 8
MEM_SIZE = 9

# VEHICLE_DTYPE ``has_sensor``: what a vehicle knows of the static obstacles
SENSOR_NONE = 0    # the true pairs within its detection range
SENSOR_MODEL = 1   # this module's sensor model (SensorConfig)
SENSOR_LIDAR = 2   # the groups of its lidar's points (simulation/lidar.py LidarFeed)

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 1.0 / 9007199254740992.0


@jit(inline="always")
def _mix64(z):
    """splitmix64 finaliser (a bijection of 64-bit words with good avalanche)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit(inline="always")
def _hash4(seed, a, b, c, k):
    h = _mix64(np.uint64(seed) + _GOLDEN)
    h = _mix64(h ^ (np.uint64(a) + _GOLDEN))
    h = _mix64(h ^ (np.uint64(b) + _GOLDEN))
    h = _mix64(h ^ (np.uint64(c) + _GOLDEN))
    return _mix64(h ^ (np.uint64(k) + _GOLDEN))


if os.environ.get("NUMBA_DISABLE_JIT"):
    # uncompiled runs: the same words with Python integers (numpy scalars warn on the wrap-around)
    _MASK = (1 << 64) - 1

    def _mix64(z):  # noqa: F811
        z = int(z)
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        return z ^ (z >> 31)

    def _hash4(seed, a, b, c, k):  # noqa: F811
        g = 0x9E3779B97F4A7C15
        h = _mix64((int(seed) + g) & _MASK)
        for x in (a, b, c, k):
            h = _mix64(h ^ ((int(x) + g) & _MASK))
        return np.uint64(h)


@jit(inline="always")
def _box_muller(h1, h2):
    u1 = (float(h1 >> _S11) + 1.0) * _TWO_M53      # (0, 1]
    u2 = float(h2 >> _S11) * _TWO_M53              # [0, 1)
    r = math.sqrt(-2.0 * math.log(u1))
    return r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)


@jit(inline="always")
def counter_normals(seed, vehicle, step, slot):
    """Four independent N(0, 1) draws for (seed, vehicle, step, slot): a pure function.

    All four arguments are non-negative integers; the result depends on nothing else (no
    global state), so any evaluation order gives the same numbers.
    """
    z0, z1 = _box_muller(_hash4(seed, vehicle, step, slot, 0), _hash4(seed, vehicle, step, slot, 1))
    z2, z3 = _box_muller(_hash4(seed, vehicle, step, slot, 2), _hash4(seed, vehicle, step, slot, 3))
    return z0, z1, z2, z3


@jit(inline="always")
def in_field_of_view(prm, R, n):
    """True when the direction n (3, world, unit) lies in the cone about R·axis."""
    c = prm[SP_COS_HALF]
    if c < -1.0:
        return True
    ax = prm[SP_AXIS]
    ay = prm[SP_AXIS + 1]
    az = prm[SP_AXIS + 2]
    wx = R[0, 0] * ax + R[0, 1] * ay + R[0, 2] * az
    wy = R[1, 0] * ax + R[1, 1] * ay + R[1, 2] * az
    wz = R[2, 0] * ax + R[2, 1] * ay + R[2, 2] * az
    return n[0] * wx + n[1] * wy + n[2] * wz >= c


@jit(inline="always")
def _perturb(nx, ny, nz, sb, z1, z2):
    """n rotated by the angle vector sb (z1 e1 + z2 e2), e1, e2 ⟂ n (exponential map)."""
    # e1: n × (the world axis least aligned with n), normalised
    ax = abs(nx)
    ay = abs(ny)
    az = abs(nz)
    if ax <= ay and ax <= az:
        e1x, e1y, e1z = 0.0, nz, -ny          # n × e_x
    elif ay <= az:
        e1x, e1y, e1z = -nz, 0.0, nx          # n × e_y
    else:
        e1x, e1y, e1z = ny, -nx, 0.0          # n × e_z
    m = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
    e1x /= m
    e1y /= m
    e1z /= m
    e2x = ny * e1z - nz * e1y
    e2y = nz * e1x - nx * e1z
    e2z = nx * e1y - ny * e1x
    dx = sb * (z1 * e1x + z2 * e2x)
    dy = sb * (z1 * e1y + z2 * e2y)
    dz = sb * (z1 * e1z + z2 * e2z)
    th = math.sqrt(dx * dx + dy * dy + dz * dz)
    if th < 1e-300:
        return nx, ny, nz
    c = math.cos(th)
    s = math.sin(th) / th
    px = c * nx + s * dx
    py = c * ny + s * dy
    pz = c * nz + s * dz
    q = 1.0 / math.sqrt(px * px + py * py + pz * pz)   # round-off only
    return px * q, py * q, pz * q


@hot
def sense_obstacles(prm, vehicle, step, t, x, R, true_d, true_n, present, count, mem, out_d, out_n, out_vis):
    """One sensing step for one vehicle: what the controller knows about ``count`` obstacle slots.

    prm (SP_SIZE,) packed :class:`SensorConfig`; vehicle: the vehicle's index (≥ 0, the same in
    the single and batch paths); step: controller period k (≥ 0), t = k h (s); x (3,) m and
    R (3, 3) the vehicle's position and attitude; true_d (K,) m, true_n (K, 3) unit normals
    (vehicle → obstacle), present (K,) the pair was measured this period (the obstacle exists
    and the broad phase kept it); mem (K, MEM_SIZE) the vehicle's memory, updated in place.
    Writes out_d (K,) m, out_n (K, 3), out_vis (K,) bool: known (seen now or remembered);
    entries with out_vis false are zeroed. Returns the number of known obstacles.
    """
    update = (step % int(prm[SP_EVERY])) == 0
    rng = prm[SP_RANGE]
    sr = prm[SP_SIGMA_R]
    sb = prm[SP_SIGMA_B]
    noisy = sr > 0.0 or sb > 0.0
    seed = int(prm[SP_SEED])
    known = 0
    for k in range(count):
        if update:
            d = true_d[k]
            seen = False
            if present[k] and d < rng and math.isfinite(d):   # NaN/inf distances are never seen
                nx = true_n[k, 0]
                ny = true_n[k, 1]
                nz = true_n[k, 2]
                nn = math.sqrt(nx * nx + ny * ny + nz * nz)
                if nn > 1e-12 and math.isfinite(nn):
                    if abs(nn - 1.0) > 1e-12:      # unit normals pass through bit for bit
                        nx /= nn
                        ny /= nn
                        nz /= nn
                    seen = in_field_of_view(prm, R, (nx, ny, nz))
            if seen:
                if noisy:
                    z0, z1, z2, _ = counter_normals(seed, vehicle, step, k)
                    d = d + sr * z0
                    if sb > 0.0:
                        nx, ny, nz = _perturb(nx, ny, nz, sb, z1, z2)
                mem[k, MEM_D] = d
                mem[k, MEM_N] = nx
                mem[k, MEM_N + 1] = ny
                mem[k, MEM_N + 2] = nz
                mem[k, MEM_X] = x[0]
                mem[k, MEM_X + 1] = x[1]
                mem[k, MEM_X + 2] = x[2]
                mem[k, MEM_T] = t
                mem[k, MEM_VALID] = 1.0
            elif mem[k, MEM_VALID] != 0.0 and t - mem[k, MEM_T] > prm[SP_MEMORY]:
                mem[k, MEM_VALID] = 0.0
        if mem[k, MEM_VALID] != 0.0:
            nx = mem[k, MEM_N]
            ny = mem[k, MEM_N + 1]
            nz = mem[k, MEM_N + 2]
            out_d[k] = mem[k, MEM_D] - (nx * (x[0] - mem[k, MEM_X]) + ny * (x[1] - mem[k, MEM_X + 1])
                                        + nz * (x[2] - mem[k, MEM_X + 2]))
            out_n[k, 0] = nx
            out_n[k, 1] = ny
            out_n[k, 2] = nz
            out_vis[k] = True
            known += 1
        else:
            out_d[k] = 0.0
            out_n[k, 0] = 0.0
            out_n[k, 1] = 0.0
            out_n[k, 2] = 0.0
            out_vis[k] = False
    return known


def new_memory(n_vehicles: int, n_slots: int) -> np.ndarray:
    """Zeroed sensor memory (N, K, MEM_SIZE): nothing known."""
    return np.zeros((int(n_vehicles), max(int(n_slots), 1), MEM_SIZE))


def _finite_number(name: str, x, *, positive: bool = False) -> float:
    """A sensor field: a finite number, > 0 or >= 0 (``must be > 0, got 0.0``)."""
    v = _finite(name, x)
    return above(v, name, 0.0) if positive else at_least(v, name, 0.0)


def _finite(name: str, x) -> float:
    """A finite number (``must be a finite number, got 'x'`` for anything else)."""
    if not is_number(x):
        raise ScenarioError(f"must be a finite number, got {x!r}", name)
    return number(x, name)


@dataclass(frozen=True)
class SensorConfig(ValidatedOnce):
    """What a vehicle's obstacle sensor can see (SI units; the defaults see everything, exactly).

    range: detection range, m (None: the controller's ``detection_range``); fov_deg: full
    cone angle, degrees, in (0, 360] (360: omnidirectional); noise_std: (range std m,
    bearing std rad), ≥ 0; rate_hz: sensor update rate, Hz (None: every control period;
    rounded to a whole number of periods); memory_s: how long an obstacle that left the
    field of view is remembered, s; axis: body axis of the cone (normalised here); seed:
    noise seed, integer in [0, 2⁵³).
    """

    range: float | None = None
    fov_deg: float = 360.0
    noise_std: tuple[float, float] = (0.0, 0.0)
    rate_hz: float | None = None
    memory_s: float = 0.0
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    seed: int = 0

    def _check(self) -> None:
        """Every field (paths ``sensor.FIELD``); :meth:`validated` runs this once per object."""
        if self.range is not None:
            _finite_number("sensor.range", self.range, positive=True)
        fov = _finite_number("sensor.fov_deg", self.fov_deg, positive=True)
        in_interval(fov, "sensor.fov_deg", 0.0, 360.0, closed="(]")
        ns = self.noise_std
        if not isinstance(ns, (tuple, list, np.ndarray)) or len(ns) != 2:
            raise ScenarioError(f"must be (range m, bearing rad), got {self.noise_std!r}", "sensor.noise_std")
        _finite_number("sensor.noise_std[0]", ns[0])
        _finite_number("sensor.noise_std[1]", ns[1])
        if self.rate_hz is not None:
            _finite_number("sensor.rate_hz", self.rate_hz, positive=True)
        _finite_number("sensor.memory_s", self.memory_s)
        if not isinstance(self.axis, (tuple, list, np.ndarray)):
            raise ScenarioError(f"must have 3 numbers, got {self.axis!r}", "sensor.axis")
        ax = [_finite(f"sensor.axis[{i}]", a) for i, a in enumerate(sized(self.axis, "sensor.axis", 3))]
        if math.sqrt(sum(a * a for a in ax)) < 1e-9:
            raise ScenarioError("must be non-zero", "sensor.axis")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2 ** 53:
            raise ScenarioError(f"must be an integer in [0, 2**53), got {self.seed!r}", "sensor.seed")

    def updates_every(self, dt: float) -> int:
        """k: the sensor updates every k control periods of length dt (s)."""
        if self.rate_hz is None:
            return 1
        return max(1, int(round(1.0 / (float(self.rate_hz) * float(dt)))))

    def effective_rate_hz(self, dt: float) -> float:
        return 1.0 / (self.updates_every(dt) * float(dt))

    def packed(self, dt: float, detection_range: float) -> np.ndarray:
        """The (SP_SIZE,) float array :func:`sense_obstacles` reads, for a controller period dt (s)."""
        self.validated()   # checked once per object (a no-op after the loader or VehicleSpec)
        p = np.zeros(SP_SIZE)
        p[SP_RANGE] = float(detection_range) if self.range is None else float(self.range)
        p[SP_COS_HALF] = -2.0 if self.fov_deg >= 360.0 else math.cos(math.radians(0.5 * self.fov_deg))
        ax = np.asarray(self.axis, dtype=float)
        p[SP_AXIS:SP_AXIS + 3] = ax / np.linalg.norm(ax)
        p[SP_SIGMA_R] = float(self.noise_std[0])
        p[SP_SIGMA_B] = float(self.noise_std[1])
        p[SP_EVERY] = float(self.updates_every(dt))
        p[SP_MEMORY] = float(self.memory_s)
        p[SP_SEED] = float(self.seed)
        return p
