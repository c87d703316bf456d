"""Shared fixtures of the feasibility tests: torsos, seeded random points and load cases.

Everything random is seeded; helpers are fixtures returning plain functions so the test modules
need no import path tricks.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.model.torso import Torso


@pytest.fixture
def justin() -> Torso:
    return Torso.justin()


@pytest.fixture
def unequal_torso() -> Torso:
    """A torso with l2 != l3 (longer lower link) and Justin's joint ranges."""
    return replace(Torso.justin(), name="unequal", l2_m=0.35, l3_m=0.25)


def _disc_points(rng: np.random.Generator, n: int, radius_m: float) -> np.ndarray:
    """(n, 2) points uniform in the disc |p| <= radius_m [m]."""
    r = radius_m * np.sqrt(rng.random(n))
    t = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.sin(t), r * np.cos(t)])


@pytest.fixture
def disc_points():
    """``disc_points(rng, n, radius_m)`` -> (n, 2) uniform points in a disc [m]."""
    return _disc_points


def _random_limits(rng: np.random.Generator) -> tuple[tuple[float, float], tuple[float, float]]:
    """Random asymmetric torque limits [N m]; now and then both of one sign (0 not allowed)."""
    out = []
    for _ in range(2):
        kind = rng.random()
        if kind < 0.8:
            lo, hi = -rng.uniform(10.0, 400.0), rng.uniform(10.0, 400.0)
        elif kind < 0.9:
            lo, hi = np.sort(rng.uniform(5.0, 400.0, 2))
        else:
            lo, hi = np.sort(-rng.uniform(5.0, 400.0, 2))
        out.append((float(lo), float(hi)))
    return tuple(out)


def _random_case(rng: np.random.Generator) -> tuple[Load, tuple]:
    """A random load (0-2000 N, alpha 0-360 deg) with random asymmetric torque limits."""
    load = Load(force_n=float(rng.uniform(0.0, 2000.0)), alpha_deg=float(rng.uniform(0.0, 360.0)))
    return load, _random_limits(rng)


@pytest.fixture
def random_case():
    """``random_case(rng)`` -> (Load, tau_limits_nm)."""
    return _random_case


def _random_margins(rng: np.random.Generator, clearance_m: float = 0.0) -> Margins:
    return Margins(accel_margin_m_s2=float(rng.uniform(0.0, 3.0)),
                   force_margin_n=float(rng.uniform(0.0, 60.0)),
                   tau_margin_nm=float(rng.uniform(0.0, 20.0)),
                   clearance_margin_m=clearance_m,
                   q3_min_deg=float(rng.uniform(0.0, 25.0)))


@pytest.fixture
def random_margins():
    """``random_margins(rng, clearance_m=0.0)`` -> Margins with random non-zero entries."""
    return _random_margins
