"""Rigid-body dynamics of the coupled torso (Pinocchio), reduced to the motor coordinates by S-projection.

The model (paper Sec. II-A, docs/model.md §1) is built in code:

* q1: revolute about the vertical z axis (the base), at the origin;
* q2: revolute about y at the origin (the hip); q3: revolute about y, l2 above q2 along the link;
  q4: revolute about y, l3 further along, passive (tendon coupling q4 = -(q2 + q3));
* links l2, l3 are massless (zero inertia: Pinocchio's RNEA and CRBA do not need a regularizing
  inertia, so none is added and the paper's identities hold to rounding);
* chest + arms + head (``torso.upper_body_mass_kg``; Justin: 470 N / g) and the payload are lumped
  as one body on the q4 joint with its centre of mass at the TCP. Its rotational inertia about its
  own centre of mass is isotropic, ``torso.upper_body_izz_kgm2`` (from the robot file; Justin:
  1.5 kg m^2, 47.9 kg with a radius of gyration of about 0.18 m about the vertical). Because the chest never rotates about
  y (q2 + q3 + q4 = 0) and only turns about z with q1, only the vertical component matters: the
  q1 inertia is ``upper_body_izz_kgm2 + m_total x^2`` (x the horizontal TCP distance from the q1
  axis). The payload is a point mass at the TCP (no inertia of its own).

Angles follow the compass convention of ``torso.py``: a positive RY angle tilts +z toward +x, so
Pinocchio's TCP position is (x, y, z) = R_z(q1) (l2 sin q2 + l3 sin(q2+q3), 0, l2 cos q2 + l3 cos(q2+q3)).
Gravity is (0, 0, -GRAVITY_M_S2).

Reduced coordinates q = (q1, q2, q3); q_full = S q with S = [[1,0,0],[0,1,0],[0,0,1],[0,-1,-1]]
(4 x 3); motor torques tau = S^T rnea(S q, S qd, S qdd). The q4 entry of the full RNEA (the moment
the tendons carry) is cancelled by S^T. All public methods are batch-first: a (3,) vector in, a
(3,) answer out; an (N, 3) stack in, an (N, 3) stack out. Radians, rad/s, rad/s^2, N m.

Batches go through ``pin.rneaInParallel`` on a ``pin.ModelPool`` (column-major (nq x N) arrays).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from torso_planner.validate import as_points, expect_type, finite_scalar
from torso_planner.errors import BackendError, InvalidInputError
from torso_planner.model.torso import GRAVITY_M_S2, Torso

S_MATRIX = np.array([[1.0, 0.0, 0.0],
                     [0.0, 1.0, 0.0],
                     [0.0, 0.0, 1.0],
                     [0.0, -1.0, -1.0]])
"""q_full = S q: the tendon coupling q4 = -(q2 + q3) as a (4, 3) selection matrix."""
_LOWER_4 = np.tril_indices(4, -1)
_UPPER_4 = (_LOWER_4[1], _LOWER_4[0])
"""Index arrays of the strict lower triangle of a 4 x 4 matrix and of its mirror in the upper one."""

DEFAULT_UPPER_BODY_IZZ_KGM2 = Torso.preset("justin").upper_body_izz_kgm2
"""Justin's rotational inertia of chest + arms + head about the vertical through the TCP [kg m^2]
(read from the shipped justin.toml; a ``Torso`` carries its own, ``torso.upper_body_izz_kgm2``)."""

_COND_MAX = 1e10   # reduced mass matrices worse than this are treated as singular in forward_dynamics


class TorsoDynamics:
    """Pinocchio model of the coupled torso for a ``Torso`` and a payload; immutable after construction.

    Args:
        torso: geometry (l2, l3) and the upper-body mass.
        payload_kg: payload held at the TCP [kg], >= 0.
        upper_body_izz_kgm2: inertia of the lumped body about the vertical through the TCP [kg m^2]
            (None: the torso's, ``torso.upper_body_izz_kgm2``).
        nthreads: threads for the batched RNEA (``pin.rneaInParallel``); 1 by default.
    """

    __slots__ = ("_torso", "_payload_kg", "_izz", "_nthreads", "_model", "_data", "_pool",
                 "_frame_tcp", "_frozen")

    def __init__(self, torso: Torso, payload_kg: float = 0.0, *,
                 upper_body_izz_kgm2: float | None = None, nthreads: int = 1):
        expect_type(torso, Torso, "torso", "a torso_planner.Torso")
        payload = finite_scalar(payload_kg, "payload_kg", nonnegative=True)
        izz = finite_scalar(torso.upper_body_izz_kgm2 if upper_body_izz_kgm2 is None else upper_body_izz_kgm2,
                            "upper_body_izz_kgm2", nonnegative=True)
        if not isinstance(nthreads, (int, np.integer)) or isinstance(nthreads, bool) or nthreads < 1:
            raise InvalidInputError("nthreads", f"expected an int >= 1, got {nthreads!r}")
        object.__setattr__(self, "_frozen", False)
        self._torso = torso
        self._payload_kg = payload
        self._izz = izz
        self._nthreads = int(nthreads)
        try:
            self._model, self._frame_tcp = self._build_model()
            self._data = self._model.createData()
            self._pool = pin.ModelPool(self._model, self._nthreads)
        except Exception as exc:  # pragma: no cover - a broken Pinocchio install
            raise BackendError("pinocchio", f"building the torso model failed: {exc}") from exc
        self._frozen = True

    def __setattr__(self, name, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"TorsoDynamics is immutable; use with_payload() (tried to set {name!r})")
        object.__setattr__(self, name, value)

    def _build_model(self):
        t = self._torso
        m = pin.Model()
        m.name = f"{t.name}-payload{self._payload_kg:g}kg"
        m.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY_M_S2]), np.zeros(3))
        j1 = m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "q1")
        j2 = m.addJoint(j1, pin.JointModelRY(), pin.SE3.Identity(), "q2")
        j3 = m.addJoint(j2, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, t.l2_m])), "q3")
        j4 = m.addJoint(j3, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, 0.0, t.l3_m])), "q4")
        m.appendBodyToJoint(j4, pin.Inertia(self.total_mass_kg, np.zeros(3), self._izz * np.eye(3)),
                            pin.SE3.Identity())
        f_tcp = m.addFrame(pin.Frame("tcp", j4, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        return m, f_tcp

    # ------------------------------------------------------------------ properties
    @property
    def torso(self) -> Torso:
        return self._torso

    @property
    def payload_kg(self) -> float:
        return self._payload_kg

    @property
    def upper_body_izz_kgm2(self) -> float:
        return self._izz

    @property
    def total_mass_kg(self) -> float:
        """Upper body plus payload, the mass lumped at the TCP [kg]."""
        return self._torso.upper_body_mass_kg + self._payload_kg

    @property
    def model(self) -> "pin.Model":
        """The full 4-joint Pinocchio model (q1, q2, q3, q4). Treat as read-only."""
        return self._model

    @property
    def tcp_frame_id(self) -> int:
        return self._frame_tcp

    def with_payload(self, payload_kg: float) -> "TorsoDynamics":
        """A new model with another payload [kg] (same torso, inertia and threads)."""
        return TorsoDynamics(self._torso, payload_kg, upper_body_izz_kgm2=self._izz, nthreads=self._nthreads)

    def __repr__(self) -> str:
        return (f"TorsoDynamics(torso={self._torso.name!r}, payload_kg={self._payload_kg:g}, "
                f"total_mass_kg={self.total_mass_kg:.3f}, upper_body_izz_kgm2={self._izz:g})")

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _stack(arg, name: str):
        return as_points(arg, name, width=3)

    def _batch(self, **arrays):
        """Validate (3,)/(N,3) inputs of a common shape -> (list of (N,3) arrays, single)."""
        out, single, n = [], None, None
        for name, value in arrays.items():
            arr, s = self._stack(value, name)
            if single is None:
                single, n = s, arr.shape[0]
            elif s != single or arr.shape[0] != n:
                first = next(iter(arrays))
                raise InvalidInputError(name, f"shape {np.shape(value)} does not match {first} "
                                              f"shape {np.shape(arrays[first])}")
            out.append(arr)
        return out, single

    @staticmethod
    def _full(q: np.ndarray) -> np.ndarray:
        """(N, 3) reduced -> (4, N) full, column-major for Pinocchio."""
        f = np.empty((q.shape[0], 4))
        f[:, :3] = q
        np.add(q[:, 1], q[:, 2], out=f[:, 3])
        np.negative(f[:, 3], out=f[:, 3])
        return f.T                                  # a Fortran-ordered (4, N) view, no copy

    def _rnea_reduced(self, q, qd, qdd) -> np.ndarray:
        """(N,3) x3 -> (N,3) motor torques S^T rnea(Sq, Sqd, Sqdd)."""
        try:
            tf = pin.rneaInParallel(self._nthreads, self._pool, self._full(q), self._full(qd), self._full(qdd))
        except Exception as exc:  # pragma: no cover
            raise BackendError("pinocchio", f"rneaInParallel failed: {exc}") from exc
        tf = np.asarray(tf)
        tau = np.empty((q.shape[0], 3))
        tau[:, 0] = tf[0]
        tau[:, 1] = tf[1] - tf[3]
        tau[:, 2] = tf[2] - tf[3]
        return tau

    # ------------------------------------------------------------------ dynamics
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Motor torques tau = S^T rnea(S q, S qd, S qdd).

        ``q``, ``qd``, ``qdd``: (3,) or (N, 3) of (q1, q2, q3) [rad, rad/s, rad/s^2], all the same
        shape -> (3,) or (N, 3) (tau1, tau2, tau3) [N m].
        """
        (q, qd, qdd), single = self._batch(q=q, qd=qd, qdd=qdd)
        tau = self._rnea_reduced(q, qd, qdd)
        return tau[0] if single else tau

    def gravity(self, q) -> np.ndarray:
        """Static motor torques (gravity only). ``q``: (3,) or (N, 3) [rad] -> (3,) or (N, 3) [N m].

        Equals -J^T F with F = (0, -m_total g) for (tau2, tau3) (eq. 5); tau1 is 0.
        """
        q, single = self._stack(q, "q")
        z = np.zeros_like(q)
        tau = self._rnea_reduced(q, z, z)
        return tau[0] if single else tau

    def nonlinear_effects(self, q, qd) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques S^T rnea(S q, S qd, 0).

        ``q``, ``qd``: (3,) or (N, 3) -> (3,) or (N, 3) [N m].
        """
        (q, qd), single = self._batch(q=q, qd=qd)
        tau = self._rnea_reduced(q, qd, np.zeros_like(q))
        return tau[0] if single else tau

    def mass_matrix(self, q) -> np.ndarray:
        """Reduced joint-space inertia M_red = S^T M(S q) S (CRBA). ``q``: (3,)/(N, 3) -> (3, 3)/(N, 3, 3) [kg m^2].

        Symmetric; positive definite away from the stretched pose q3 = 0 (where the massless
        links make the q2 and q3 columns act on the TCP along the same line).
        """
        q, single = self._stack(q, "q")
        qf = self._full(q)
        out = np.empty((q.shape[0], 3, 3))
        model, data, s = self._model, self._data, S_MATRIX
        lower, upper = _LOWER_4, _UPPER_4
        for i in range(q.shape[0]):
            mf = np.array(pin.crba(model, data, qf[:, i]))
            mf[lower] = mf[upper]                    # crba fills the upper triangle: mirror it (exact copies)
            out[i] = s.T @ mf @ s
        return out[0] if single else out

    def tcp_jacobian(self, q) -> np.ndarray:
        """Sagittal TCP Jacobian in reduced coordinates, in the chest's sagittal plane (rotated by q1).

        ``q``: (3,) or (N, 3) [rad] -> (2, 3) or (N, 2, 3) [m/rad]; rows (x, z), columns (q1, q2, q3).
        The q1 column is zero (turning q1 moves the TCP perpendicular to the sagittal plane);
        columns q2, q3 are eq. (3), ``Torso.jacobian``.
        """
        q, single = self._stack(q, "q")
        j = np.zeros((q.shape[0], 2, 3))
        j[:, :, 1:] = self._torso.jacobian(q[:, 1:])
        return j[0] if single else j

    def forward_dynamics(self, q, qd, tau, f_ext_tcp_n=None) -> np.ndarray:
        """Joint accelerations from M_red qdd = tau - nle + J^T f_ext (CRBA + NLE + a linear solve).

        Args:
            q, qd, tau: (3,) or (N, 3) [rad, rad/s, N m], the same shape.
            f_ext_tcp_n: optional external force (f_x, f_z) [N] at the TCP in the chest's sagittal
                plane: (2,) (applied to every sample) or (N, 2).
        Returns:
            qdd: (3,) or (N, 3) [rad/s^2].
        Raises:
            InvalidInputError: bad shapes/NaN, or a singular reduced mass matrix (the stretched pose
            q3 = 0, or the TCP on the q1 axis with zero vertical inertia), naming the sample.
        """
        (q, qd, tau), single = self._batch(q=q, qd=qd, tau=tau)
        rhs = tau - self._rnea_reduced(q, qd, np.zeros_like(q))
        if f_ext_tcp_n is not None:
            f, fsingle = as_points(f_ext_tcp_n, "f_ext_tcp_n", width=2)
            if fsingle:
                f = np.broadcast_to(f, (q.shape[0], 2))
            elif f.shape[0] != q.shape[0]:
                raise InvalidInputError("f_ext_tcp_n", f"expected shape (2,) or ({q.shape[0]}, 2), got {f.shape}")
            rhs = rhs + np.einsum("nij,ni->nj", self.tcp_jacobian(q), f)
        m = self.mass_matrix(q)
        cond = np.linalg.cond(m)
        bad = np.flatnonzero(~(cond < _COND_MAX))
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(
                "q", f"reduced mass matrix is singular at row {i} (q = {q[i].tolist()} rad, condition "
                     f"number {cond[i]:.3g}); forward dynamics is undefined at the stretched pose q3 = 0")
        qdd = np.linalg.solve(m, rhs[:, :, None])[:, :, 0]
        return qdd[0] if single else qdd


__all__ = ["TorsoDynamics", "S_MATRIX", "DEFAULT_UPPER_BODY_IZZ_KGM2"]
