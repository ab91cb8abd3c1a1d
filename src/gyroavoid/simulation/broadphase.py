"""Broad phase for vehicle–vehicle proximity: which pairs can matter this controller period.

A pair (a, b) of vehicles is a *candidate* when the gap between their bounding spheres is
below the margin R_b:

    ‖c_a − c_b‖ − r_a − r_b < R_b,

with R_b the largest detection range of the fleet. Every other pair has a true clearance
≥ its bounding-sphere gap ≥ R_b, so neither vehicle's controller can see the other, and the
pair cannot lower a clearance below R_b: the narrow phase (closed form or coal) is needed
only for candidates (docs/fleet.md, "Broad phase").

:func:`grid_pairs` finds the candidates with a uniform spatial hash grid of cell size
h = 2 max r + R_b (a candidate pair then lies in the same or in adjacent cells): O(N log N)
for the sort, O(N) for the search at a fixed density. :func:`brute_force_pairs` tests every
pair (O(N²)); it is the reference the grid is tested against. Both write the pairs sorted
by (a, b), a < b, each once, and use the same test expression, so their outputs are equal
element for element.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["BROAD_GRID", "BROAD_ALL", "BROAD_NONE", "candidate_pairs", "grid_pairs", "brute_force_pairs",
           "pairs_numpy"]

BROAD_GRID = 0   # uniform spatial hash grid (default)
BROAD_ALL = 1    # the same candidates, by testing every pair (reference, O(N²))
BROAD_NONE = 2   # no broad phase: every pair is a candidate and gets a narrow-phase query (O(N²))

_P1 = 73856093
_P2 = 19349663
_P3 = 83492791


@jit(inline="always")
def _is_candidate(centers, radii, margin, a, b):
    dx = centers[a, 0] - centers[b, 0]
    dy = centers[a, 1] - centers[b, 1]
    dz = centers[a, 2] - centers[b, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz) - radii[a] - radii[b] < margin


@jit(inline="always")
def _hash(x, y, z):
    return (x * _P1) ^ (y * _P2) ^ (z * _P3)


@jit
def brute_force_pairs(centers, radii, margin, out_a, out_b):
    """Every candidate pair by testing all N(N−1)/2 pairs.

    centers (N, 3) m, radii (N,) m, margin R_b (m); out_a, out_b (C,) int64 receive the
    first C pairs. Returns the number of candidates (may exceed C: then call again with
    larger outputs).
    """
    N = centers.shape[0]
    cap = out_a.shape[0]
    n = 0
    for a in range(N):
        for b in range(a + 1, N):
            if _is_candidate(centers, radii, margin, a, b):
                if n < cap:
                    out_a[n] = a
                    out_b[n] = b
                n += 1
    return n


@jit
def grid_pairs(centers, radii, margin, out_a, out_b):
    """The candidate pairs of :func:`brute_force_pairs`, found with a spatial hash grid.

    Same arguments and result. Cells are h = 2 max(r) + R_b wide; each vehicle looks in its
    own and the 26 adjacent cells. Occupied cells are kept in an open-addressing hash table
    (so the extent of the fleet does not matter) and their members listed by a counting
    sort, in increasing index order: every step is O(N) at a fixed density.
    """
    N = centers.shape[0]
    cap = out_a.shape[0]
    if N < 2:
        return 0
    rmax = 0.0
    for i in range(N):
        if radii[i] > rmax:
            rmax = radii[i]
    h = 2.0 * rmax + margin
    if not (h > 0.0) or not math.isfinite(h):
        return brute_force_pairs(centers, radii, margin, out_a, out_b)
    cells = np.empty((N, 3), np.int64)
    for i in range(N):
        for c in range(3):
            q = centers[i, c] / h
            if not math.isfinite(q) or abs(q) > 1.0e15:
                return brute_force_pairs(centers, radii, margin, out_a, out_b)
            cells[i, c] = np.int64(math.floor(q))
    # hash table of occupied cells: slot -> cell id (−1 empty)
    T = 16
    while T < 2 * N:
        T *= 2
    mask = T - 1
    slot_id = np.full(T, -1, np.int64)
    cell_xyz = np.empty((N, 3), np.int64)
    cell_of = np.empty(N, np.int64)
    count = np.zeros(N + 1, np.int64)
    n_cells = 0
    for i in range(N):
        s = _hash(cells[i, 0], cells[i, 1], cells[i, 2]) & mask
        while True:
            cid = slot_id[s]
            if cid < 0:
                cid = n_cells
                slot_id[s] = cid
                for c in range(3):
                    cell_xyz[cid, c] = cells[i, c]
                n_cells += 1
                break
            if cell_xyz[cid, 0] == cells[i, 0] and cell_xyz[cid, 1] == cells[i, 1] and cell_xyz[cid, 2] == cells[i, 2]:
                break
            s = (s + 1) & mask
        cell_of[i] = cid
        count[cid + 1] += 1
    for c in range(n_cells):
        count[c + 1] += count[c]
    fill = count[:n_cells].copy()
    members = np.empty(N, np.int64)
    for i in range(N):
        cid = cell_of[i]
        members[fill[cid]] = i
        fill[cid] += 1
    row = np.empty(N, np.int64)   # the partners b > a of one vehicle a, before sorting
    n = 0
    for a in range(N):
        m = 0
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                for oz in range(-1, 2):
                    cx = cells[a, 0] + ox
                    cy = cells[a, 1] + oy
                    cz = cells[a, 2] + oz
                    s = _hash(cx, cy, cz) & mask
                    cid = -1
                    while slot_id[s] >= 0:
                        k = slot_id[s]
                        if cell_xyz[k, 0] == cx and cell_xyz[k, 1] == cy and cell_xyz[k, 2] == cz:
                            cid = k
                            break
                        s = (s + 1) & mask
                    if cid < 0:
                        continue
                    for e in range(count[cid], count[cid + 1]):
                        b = members[e]
                        if b > a and _is_candidate(centers, radii, margin, a, b):
                            row[m] = b
                            m += 1
        # insertion sort of the (few) partners so that the output is ordered by (a, b)
        for s in range(1, m):
            x = row[s]
            t = s - 1
            while t >= 0 and row[t] > x:
                row[t + 1] = row[t]
                t -= 1
            row[t + 1] = x
        for s in range(m):
            if n < cap:
                out_a[n] = a
                out_b[n] = row[s]
            n += 1
    return n


@jit
def candidate_pairs(kind, centers, radii, margin, out_a, out_b):
    """Dispatch: BROAD_GRID → :func:`grid_pairs`, BROAD_ALL → :func:`brute_force_pairs`,
    BROAD_NONE → every pair (what the loop did before it had a broad phase; the controller
    sees the same obstacles, only far pairs are measured for nothing)."""
    if kind == BROAD_ALL:
        return brute_force_pairs(centers, radii, margin, out_a, out_b)
    if kind == BROAD_NONE:
        return brute_force_pairs(centers, radii, math.inf, out_a, out_b)
    return grid_pairs(centers, radii, margin, out_a, out_b)


def pairs_numpy(centers, radii, margin: float, kind: int = BROAD_GRID) -> np.ndarray:
    """Candidate pairs as a (P, 2) int64 array (a < b, sorted) — for tests and tools."""
    centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 3)
    radii = np.ascontiguousarray(radii, dtype=float).reshape(-1)
    cap = max(16, 4 * centers.shape[0])
    while True:
        a = np.empty(cap, np.int64)
        b = np.empty(cap, np.int64)
        n = candidate_pairs(kind, centers, radii, float(margin), a, b)
        if n <= cap:
            return np.stack([a[:n], b[:n]], axis=1)
        cap = n
