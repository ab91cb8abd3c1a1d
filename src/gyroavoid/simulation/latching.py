"""Latching: fleet members that come into contact with their neighbours on purpose.

A fleet assembling a structure (the segmented mirror of §VI-A, Fig. 3) ends with its
members touching: the slots of neighbouring segments share a face (gap 0). Gyroscopic
avoidance alone never lets two vehicles touch (the term grows as 1/d), so the last
centimetres need a different rule. Each vehicle of a scenario with a :class:`Latching`
table goes through three phases, updated in the compiled loop for all vehicles from the
same state at the start of each controller period (docs/fleet.md, section 4):

``FREE`` → ``LATCHING``
    when its position error to its slot (its goal) is below ``capture_distance``, its
    attitude error (if the goal has an attitude) below ``capture_angle_deg``, no *inner*
    adjacent slot is still unlatched (:func:`staging`), and neither its error e nor the
    point e + ẋ/λ reaches into an adjacent slot (:func:`outside_adjacent_slots`).
``LATCHING`` → ``LATCHED``
    when the errors are below ``tolerance`` and ``tolerance_deg``; the time is recorded
    (``latched_time_s``). ``LATCHED`` is final (the latch is a mechanical event).
``LATCHING`` → ``FREE``
    if the position (attitude) error grows above 1.5 × the capture distance (angle).

Two vehicles *latch together* (are "mates") when their slots are adjacent — their shapes,
placed at their goal poses, are within ``adjacency_gap`` of each other — and both are
``LATCHING`` or ``LATCHED``: their contact is intended and reported separately
(``latching_contact_min_clearance_m``); any other contact is a collision. A latching or
latched vehicle treats only static obstacles as obstacles and closes its gap on the path
its capture test checked; free vehicles keep avoiding it.

The spring of the desired force is softened and saturated, f = −k σ(Δx) − k_v ẋ + … with
k = min(k_x, k_v²/(4m)) (critically damped: no overshoot into the neighbour) and
σ(e) = e min(1, ℓ/‖e‖), ℓ = k_v v / k, so the speed settles at v: ``approach_speed`` while
latching, ``cruise_speed`` while free (when > 0; otherwise the free phase keeps the plain
PD law). The cruise limit keeps the gyroscopic term (turning rate k_g v_max / (m d)) from
dominating the goal spring near the slots. A vehicle waiting for an inner neighbour aims at
its staging point, ``staging_distance`` outside its slot. σ is the gradient of the Huber
function H(e) (½‖e‖² within ℓ, ℓ‖e‖ − ½ℓ² beyond), so V = k H(Δx) + ½ m ‖ẋ‖² is
non-increasing like eq. (9): the no-work argument is unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import hot, jit
from ..checks import ValidatedOnce, non_negative, positive

__all__ = ["Latching", "PHASE_FREE", "PHASE_LATCHING", "PHASE_LATCHED", "slot_adjacency",
           "update_phase", "latching_target", "huber", "outside_adjacent_slots", "latching_rate", "staging", "waiting"]

PHASE_FREE = 0
PHASE_LATCHING = 1
PHASE_LATCHED = 2
RELEASE_FACTOR = 1.5   # LATCHING → FREE when the error exceeds this × capture_distance


@dataclass(frozen=True)
class Latching(ValidatedOnce):
    """Latching settings shared by every vehicle of a scenario (SI units, angles in degrees)."""

    capture_distance: float = 0.3     # m, position error at which the latching phase starts
    capture_angle_deg: float = 5.0    # deg, attitude error at which it may start
    tolerance: float = 0.005          # m, position error at which the vehicle is latched
    tolerance_deg: float = 0.5        # deg, attitude error at which it is latched
    approach_speed: float = 0.05      # m/s, closing speed while latching
    adjacency_gap: float = 0.01       # m, slots closer than this are neighbours (mates)
    cruise_speed: float = 0.0         # m/s, speed limit while free (same saturation; 0: none)
    staging_distance: float = 0.5     # m, inside-out order: wait this far outside the slot (0: no order)

    def _check(self) -> None:
        """Every field (paths ``latching.FIELD``); :meth:`validated` runs this once per object."""
        for name in ("capture_distance", "capture_angle_deg", "tolerance", "tolerance_deg",
                     "approach_speed", "adjacency_gap", "cruise_speed", "staging_distance"):
            zero_ok = name in ("cruise_speed", "staging_distance")
            (non_negative if zero_ok else positive)(getattr(self, name), f"latching.{name}")
        if self.tolerance >= self.capture_distance:
            raise ValueError(f"latching.tolerance: must be below capture_distance ({self.capture_distance!r} m), "
                             f"got {self.tolerance!r}")
        if self.tolerance_deg >= self.capture_angle_deg:
            raise ValueError(f"latching.tolerance_deg: must be below capture_angle_deg "
                             f"({self.capture_angle_deg!r} deg), got {self.tolerance_deg!r}")
        if self.capture_angle_deg >= 180.0:
            raise ValueError(f"latching.capture_angle_deg: must be below 180, got {self.capture_angle_deg!r}")


def slot_adjacency(vehicles, gap: float) -> tuple[list[list[int]], list[list[np.ndarray]]]:
    """For each vehicle, the (sorted) vehicles whose slot is adjacent to its own, and for each
    the unit normal n_ij of the slots' contact (from slot i towards slot j).

    Two slots are adjacent when the vehicles' shapes placed at their goals (goal attitude, or
    the start attitude when the goal has none) are closer than ``gap`` (coal signed
    distance; bounding spheres first). n_ij is coal's normal between the placed shapes: the
    plane through the contact point normal to it separates the two slots.
    """
    from ..geometry.proximity import Proximity

    n = len(vehicles)
    out: list[list[int]] = [[] for _ in range(n)]
    nrm: list[list[np.ndarray]] = [[] for _ in range(n)]
    if n < 2:
        return out, nrm
    pos = np.array([v.goal.position for v in vehicles], float)
    rad = np.array([v.shape.bounding_radius for v in vehicles], float)
    att = [v.goal.attitude if v.goal.attitude is not None else v.attitude for v in vehicles]
    from .broadphase import pairs_numpy
    queries: dict = {}
    for a, b in pairs_numpy(pos, rad, gap).tolist():
        key = (id(vehicles[a].shape), id(vehicles[b].shape))
        q = queries.get(key)
        if q is None:
            q = queries[key] = Proximity(vehicles[a].shape, vehicles[b].shape)
        d, normal, _, _ = q.query_arrays(att[a], pos[a], att[b], pos[b])
        if d < gap:
            out[a].append(b)
            nrm[a].append(normal)
            out[b].append(a)
            nrm[b].append(-normal)
    for i in range(n):
        order = np.argsort(out[i], kind="stable")
        out[i] = [out[i][k] for k in order]
        nrm[i] = [nrm[i][k] for k in order]
    return out, nrm


def staging(vehicles, adjacency: list[list[int]], distance: float):
    """Inside-out assembly order: for each vehicle, which adjacent slots are *inner* (closer to
    the centroid of all slots by more than 1 mm) and its staging point, the slot moved
    ``distance`` outwards (away from the centroid). A vehicle with inner neighbours waits at
    its staging point until they have latched."""
    pos = np.array([v.goal.position for v in vehicles], float).reshape(-1, 3)
    centroid = pos.mean(axis=0) if len(pos) else np.zeros(3)
    r = np.linalg.norm(pos - centroid, axis=1)
    inner = [[1 if (distance > 0.0 and r[j] < r[i] - 1e-3) else 0 for j in row] for i, row in enumerate(adjacency)]
    stage = pos.copy()
    for i in range(len(pos)):
        if any(inner[i]) and r[i] > 1e-9:
            stage[i] = pos[i] + distance * (pos[i] - centroid) / r[i]
    return inner, stage


@jit
def huber(e0, e1, e2, ell):
    """σ(e) = e min(1, ℓ/‖e‖) (3-tuple) and H(e) (the Huber function whose gradient σ is)."""
    en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if en <= ell:
        return e0, e1, e2, 0.5 * en * en
    s = ell / en
    return e0 * s, e1 * s, e2 * s, ell * en - 0.5 * ell * ell


@jit
def attitude_error_rad(R, Rd):
    """Angle of R_dᵀR, rad."""
    tr = 0.0
    for i in range(3):
        for j in range(3):
            tr += Rd[j, i] * R[j, i]
    c = 0.5 * (tr - 1.0)
    if c > 1.0:
        c = 1.0
    elif c < -1.0:
        c = -1.0
    return math.acos(c)


@jit
def latching_rate(rec):
    """λ, the fast root of the latching spring m s² + k_v s + k = 0 (1/s), k as in
    :func:`latching_target` (k ≤ k_v²/(4m), so the roots are real)."""
    k = min(rec.k_x, rec.k_v * rec.k_v / (4.0 * rec.mass))
    disc = max(rec.k_v * rec.k_v - 4.0 * rec.mass * k, 0.0)
    return (rec.k_v + math.sqrt(disc)) / (2.0 * rec.mass)


@jit
def outside_adjacent_slots(rec, x, v, adj_n, lo, hi):
    """True when neither the position error e = x − slot nor the point e + v/λ reaches into an
    adjacent slot: n_ijᵀe ≤ tol and n_ijᵀ(e + v/λ) ≤ tol for every adjacent slot j (entries
    lo … hi − 1 of adj_n), tol the latch tolerance, λ of :func:`latching_rate`.

    For the linear, (over- or critically) damped latching spring the error stays on the
    segment-bounded cone of e and e + v/λ, so the condition then holds for the whole approach
    (docs/fleet.md, "Latching").
    """
    lam = latching_rate(rec)
    e0 = x[0] - rec.goal_pos[0]
    e1 = x[1] - rec.goal_pos[1]
    e2 = x[2] - rec.goal_pos[2]
    p0 = e0 + v[0] / lam
    p1 = e1 + v[1] / lam
    p2 = e2 + v[2] / lam
    for k in range(lo, hi):
        if adj_n[k, 0] * e0 + adj_n[k, 1] * e1 + adj_n[k, 2] * e2 > rec.latch_tol:
            return False
        if adj_n[k, 0] * p0 + adj_n[k, 1] * p1 + adj_n[k, 2] * p2 > rec.latch_tol:
            return False
    return True


@hot
def waiting(phases, adj_idx, adj_inner, lo, hi):
    """True while some inner adjacent slot (entries lo … hi − 1) is not latched yet."""
    for k in range(lo, hi):
        if adj_inner[k] == 1 and phases[adj_idx[k]] != PHASE_LATCHED:
            return True
    return False


@hot
def update_phase(rec, phase, x, v, R, adj_n, lo, hi, wait):
    """The next phase of one vehicle (PHASE_*), from its state at the start of a period.

    adj_n (E, 3): slot contact normals; entries lo … hi − 1 are this vehicle's; ``wait``: an
    inner neighbour has not latched yet (see :func:`waiting`).
    """
    if rec.latch == 0:
        return PHASE_FREE
    e = math.sqrt((x[0] - rec.goal_pos[0]) ** 2 + (x[1] - rec.goal_pos[1]) ** 2 + (x[2] - rec.goal_pos[2]) ** 2)
    ang = attitude_error_rad(R, rec.goal_R) if rec.has_goal_att == 1 else 0.0
    if phase == PHASE_FREE:
        if not wait and e < rec.cap_dist and ang < rec.cap_ang and outside_adjacent_slots(rec, x, v, adj_n, lo, hi):
            return PHASE_LATCHING
        return PHASE_FREE
    if phase == PHASE_LATCHING:
        if e < rec.latch_tol and ang < rec.latch_ang:
            return PHASE_LATCHED
        if e > RELEASE_FACTOR * rec.cap_dist or ang > RELEASE_FACTOR * rec.cap_ang:
            return PHASE_FREE
        return PHASE_LATCHING
    return PHASE_LATCHED


@hot
def latching_target(rec, x, speed, target):
    """Desired position x_d (3-tuple, m) of the saturated spring, and its energy k H(x − target), J.

    The spring of the desired force becomes −k_x (x − x_d) = −k σ_ℓ(x − target) with
    k = min(k_x, k_v² / (4 m)) — critically damped with the vehicle's k_v, so the last
    millimetres are closed without overshoot — and ℓ = k_v ``speed`` / k, so the spring pulls
    with at most k_v × speed: the approach speed settles at ``speed`` (m/s).
    """
    k = min(rec.k_x, rec.k_v * rec.k_v / (4.0 * rec.mass))
    ell = rec.k_v * speed / k
    s0, s1, s2, H = huber(x[0] - target[0], x[1] - target[1], x[2] - target[2], ell)
    r = k / rec.k_x
    return (x[0] - r * s0, x[1] - r * s1, x[2] - r * s2), k * H
