"""The two TOPP-RA passes as a tight loop over toppra's seidel solver wrapper (backward: controllable
sets; forward: greedy path speeds), with the same steps and constants as toppra's own loop; and
``stage_rows``, the same stage programs as arrays for the compiled passes (``passes_jit``)."""
from __future__ import annotations

import numpy as np
from toppra.constants import INFTY, MAX_TRIES, SMALL, TINY


def controllable_sets(sw, n: int, sd_end: float) -> np.ndarray:
    """Backward pass, as toppra's ``compute_controllable_sets``: K (N+1, 2) of squared speeds; NaN rows on failure."""
    K = np.zeros((n + 1, 2))
    K[n] = sd_end ** 2
    g_up = np.array([1e-9, -1.0])
    g_lo = -g_up
    nan = np.nan
    solve = sw.solve_stagewise_optim
    sw.setup_solver()
    for i in range(n - 1, -1, -1):
        lo, hi = K[i + 1, 0], K[i + 1, 1]
        xu = solve(i, None, g_up, nan, nan, lo, hi)[1]
        xl = solve(i, None, g_lo, nan, nan, lo, hi)[1]
        if xl != xl or xu != xu:
            K[i] = nan
            return K
        K[i, 0] = xl if xl > 0.0 else 0.0
        K[i, 1] = xu
    sw.close_solver()
    return K


def forward_pass(sw, n: int, K: np.ndarray, sd_start: float):
    """Forward pass, as toppra's ``compute_parameterization``: (xs (N+1,), code) with code "Ok",
    "FailUncontrollable" (start speed outside K[0]) or "ErrUnknown" (NaN: the pass failed)."""
    x0 = sd_start ** 2
    if x0 + SMALL < K[0, 0] or K[0, 1] + SMALL < x0:
        return None, "FailUncontrollable"
    deltas = np.asarray(sw.get_deltas(), dtype=float)
    xs = np.zeros(n + 1)
    xs[0] = x0
    g = np.array([0.0, -1.0])
    solve = sw.solve_stagewise_optim
    tries = 0
    sw.setup_solver()
    i = 0
    while i < n:
        g[0] = -2.0 * deltas[i]
        u = solve(i, None, g, xs[i], xs[i], K[i + 1, 0], K[i + 1, 1])[0]
        if u != u:
            if tries < MAX_TRIES:
                xs[i] = max(xs[i] - TINY, 0.999 * xs[i])
                tries += 1
                continue
            xs[i + 1:] = np.nan
            break
        tries = 0
        x_next = xs[i] + 2.0 * deltas[i] * u
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], x_next))
        i += 1
    sw.close_solver()
    return xs, ("ErrUnknown" if np.isnan(xs).any() else "Ok")


def stage_rows(constraints, path, grid: np.ndarray):
    """Every stage's program of the TOPP-RA ``constraints`` on the (N+1,) ``grid``, as the seidel wrapper
    builds it: (au, ax, rhs) (N+1, K) with the rows au u + ax x <= rhs (each canonical constraint's
    F (a u + b x + c) <= g, F and g shared by the gridpoints or per gridpoint), and the bounds xlo,
    xhi, ulo, uhi (N+1,) of x and u (their ``xbound`` / ``ubound``; unbounded: -+INFTY)."""
    n1 = grid.shape[0]
    au, ax, rhs = [], [], []
    xlo, xhi = np.zeros(n1), np.full(n1, INFTY)
    ulo, uhi = np.full(n1, -INFTY), np.full(n1, INFTY)
    for c in constraints:
        a, b, cc, F, g, ubound, xbound = c.compute_constraint_params(path, grid)
        if a is not None:
            F = np.asarray(F, dtype=float)
            g = np.asarray(g, dtype=float)
            if F.ndim == 2:
                au.append(a @ F.T)
                ax.append(b @ F.T)
                rhs.append(g[None, :] - cc @ F.T)
            else:
                au.append(np.einsum("nkm,nm->nk", F, a))
                ax.append(np.einsum("nkm,nm->nk", F, b))
                rhs.append(g - np.einsum("nkm,nm->nk", F, cc))
        if xbound is not None:
            xlo = np.maximum(xlo, np.asarray(xbound, dtype=float)[:, 0])
            xhi = np.minimum(xhi, np.asarray(xbound, dtype=float)[:, 1])
        if ubound is not None:
            ulo = np.maximum(ulo, np.asarray(ubound, dtype=float)[:, 0])
            uhi = np.minimum(uhi, np.asarray(ubound, dtype=float)[:, 1])
    if not au:
        z = np.zeros((n1, 0))
        return z, z, z, xlo, xhi, ulo, uhi
    c = np.ascontiguousarray
    return c(np.hstack(au)), c(np.hstack(ax)), c(np.hstack(rhs)), xlo, xhi, ulo, uhi
