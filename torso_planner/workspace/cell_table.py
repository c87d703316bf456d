"""A cell lookup table of ``Workspace.valid``: an exact, conservative prefilter for big batches (numpy path).

A 256 x 256 grid of square cells of side h covers [-R - 2h, R + 2h]^2, R the outer radius of the
test's r^2 band, so the two outer rings of cells (where clipped far points land) are purely
invalid. A cell is *pure* (valid or invalid) only if each sign test keeps its sign on the disc of
radius ``m = half-diagonal (1 + 1e-6) + 1e-9`` about the cell centre c, proved with a lower bound
of the distance from c to the test's zero set (each constraint's ``cell_tests``):

* the r^2 band: circles about 0 of radii sqrt(r2_lo), sqrt(r2_hi); also |c| > m (the elbow is
  continuous there);
* inside the band: the half-plane tests of the q2 and q2 + q3 sectors (circles), tau2 (Lipschitz),
  tau3 (circles), the clearance margin (the distance to the arcs is 1-Lipschitz).

Pure valid: inside the band and every test holds. Pure invalid: outside the band by more than m,
or inside it and some test fails by more than m. Every point of a pure cell has its centre's
answer; the points of the other cells take the exact path. Same answers as the exact test (tested).

Used by the numpy path only, once a Workspace has checked ``BUILD_AFTER_POINTS`` points in batches
of at least ``MIN_BATCH`` (its build, about 20 ms, pays off only then); the compiled kernel
(``torso_planner.workspace.compiled``) needs no table.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from torso_planner.workspace import parallel
from torso_planner.workspace.constraints.base import circle_gap

CELLS = 256
"""Cells per axis: one byte per axis, so the (x, z) cell bytes read as a uint16 are the index."""
BUILD_AFTER_POINTS = 1 << 19
MIN_BATCH = 4096
IMPURE, INVALID, VALID = 2, 0, 1
SUPPORTED = sys.byteorder == "little"
"""The uint16 view of two cell bytes is ``iz * 256 + ix`` on little-endian machines only."""


@dataclass(frozen=True)
class CellTable:
    """The table of one workspace.

    Attributes:
        states: (256^2,) uint8, ``VALID`` / ``INVALID`` / ``IMPURE`` per cell (index iz * 256 + ix).
        scale, offset: cell coordinate of a point = p * scale + offset, per axis.
    """

    states: np.ndarray
    scale: float
    offset: float

    @classmethod
    def build(cls, ws) -> "CellTable":
        """The table of Workspace ``ws`` (module docstring)."""
        ncell = CELLS
        r2_lo, r2_hi = (v * v for v in ws.radius_band_m)
        r_out = math.sqrt(r2_hi)
        h = 2.0 * r_out / (ncell - 4)
        x0 = -r_out - 2.0 * h
        c = x0 + (np.arange(ncell) + 0.5) * h
        px, pz = (a.ravel() for a in np.meshgrid(c, c, indexing="xy"))   # flat index iz * ncell + ix
        m = 0.5 * math.sqrt(2.0) * h * (1.0 + 1e-6) + 1e-9
        p = ws.elbow.at(px, pz)
        r = np.sqrt(p.r2)
        in_lo, in_hi = p.r2 >= r2_lo, p.r2 <= r2_hi
        g_lo, g_hi = circle_gap(px, pz, 0.0, 0.0, math.sqrt(r2_lo)), circle_gap(px, pz, 0.0, 0.0, r_out)
        band = in_lo & in_hi & (g_lo > m) & (g_hi > m) & (r > m)
        outside = (~in_lo & (g_lo > m)) | (~in_hi & (g_hi > m))
        all_hold = band.copy()
        some_fails = np.zeros(px.shape, dtype=bool)
        for constraint in ws.constraints:
            tests = getattr(constraint, "cell_tests", None)
            for holds, gap in (tests(p) if tests is not None else ()):
                far = gap > m
                all_hold &= holds & far
                some_fails |= ~holds & far
        states = np.full(px.shape, IMPURE, dtype=np.uint8)
        states[outside | (band & some_fails)] = INVALID
        states[all_hold] = VALID
        return cls(states, 1.0 / h, -x0 / h)

    def lookup(self, arr: np.ndarray) -> np.ndarray:
        """(N,) uint8 cell states of (N, 2) C-contiguous points [m] (far points clip to the outer ring)."""
        f = arr * self.scale
        f += self.offset
        np.clip(f, 0.0, CELLS - 1.0, out=f)
        return self.states.take(f.astype(np.uint8).view(np.uint16).reshape(-1))

    def valid(self, arr: np.ndarray, exact) -> np.ndarray:
        """``valid`` of (N, 2) points [m]: pure cells answer, ``exact(sub)`` ((n, 2) -> (n,) bool) the rest."""
        arr = np.ascontiguousarray(arr)
        n = arr.shape[0]
        ok = np.empty(n, dtype=bool)
        pending: list[np.ndarray] = []

        def one(i: int, j: int) -> None:
            state = self.lookup(arr[i:j])
            np.equal(state, VALID, out=ok[i:j])
            rest = np.flatnonzero(state == IMPURE)
            if rest.size:
                rest += i
                pending.append(rest)                   # list.append is atomic under the GIL

        parallel.for_chunks(n, one)
        if pending:
            rest = np.concatenate(pending)
            ok[rest] = exact(arr.take(rest, axis=0))
        return ok

    def fraction_impure(self) -> float:
        return float(np.mean(self.states == IMPURE))
