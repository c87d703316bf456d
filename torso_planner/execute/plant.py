"""The simulated torso: a compiled MJCF (``torso_planner.execute.mjcf``) with its MuJoCo data and named indices.

``TorsoPlant`` is the one place that touches ``mujoco``: it compiles the model, maps between the
reduced motor coordinates q = (q1, q2, q3) and MuJoCo's four hinges (q_full = S q,
``torso_planner.model.dynamics.S_MATRIX``), attaches the payload by writing ``model.body_mass``, and
evaluates the model's gravity and inverse dynamics for the cross-check against Pinocchio.

It wraps MuJoCo's mutable state, so it is not a frozen dataclass: one plant per simulation run.
Radians, rad/s, rad/s^2, N m, batch-first (N, 3) arrays like ``TorsoDynamics``.
"""
from __future__ import annotations

import logging
import re

import numpy as np

from torso_planner.validate import as_points, finite_scalar
from torso_planner.model.dynamics import S_MATRIX
from torso_planner.errors import BackendError, InvalidInputError

from torso_planner.execute.mjcf import ACTUATORS, JOINTS, PAYLOAD_BODY, TCP_SITE


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - a broken install
        raise BackendError("mujoco", f"cannot import mujoco ({exc}); pip install 'mujoco>=3.1'") from exc
    if hasattr(mujoco, "set_mju_user_warning"):
        # MuJoCo's default writes warnings (e.g. an unstable, diverging run) into MUJOCO_LOG.TXT in the
        # current directory; send them to our log instead (the run's status reports divergence)
        mujoco.set_mju_user_warning(_log_warning)
    return mujoco


def compile_error_message(xml: str, exc: Exception) -> str:
    """One line: MuJoCo's compile error (its lines joined) and the MJCF line it names, which carries the value."""
    text = " ".join(part.strip() for part in str(exc).splitlines() if part.strip())
    text = re.sub(r"^Error:\s*", "", text)
    m = re.search(r"\bline (\d+)\b", text)
    where = ""
    if m:
        lines = xml.splitlines()
        n = int(m.group(1))
        if 1 <= n <= len(lines):
            body = lines[n - 1].strip()
            nxt = lines[n].strip() if n < len(lines) else ""
            if nxt.startswith("<inertial") or nxt.startswith("<joint"):   # a body's values are on its next lines
                body += " " + nxt
                if n + 1 < len(lines) and lines[n + 1].strip().startswith("<inertial"):
                    body += " " + lines[n + 1].strip()
            where = f"; MJCF line {n}: {body[:240]}"
    return f"the generated MJCF does not compile: {text}{where}"


def _log_warning(msg) -> None:
    logging.getLogger("execution.mujoco").warning("%s", msg)


class TorsoPlant:
    """A compiled torso model and its simulation state.

    Args:
        xml: an MJCF document from ``torso_planner.execute.mjcf.build_mjcf``.

    Attributes:
        model, data: the ``mujoco.MjModel`` / ``MjData`` (mutable).
        payload_body: body id of the payload; tcp_site: site id of the TCP.
        ctrl_range: (3, 2) actuator ranges [N m].
    """

    def __init__(self, xml: str):
        mujoco = _mujoco()
        if not isinstance(xml, str):
            raise InvalidInputError("xml", f"expected an MJCF string, got {type(xml).__name__}")
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:
            raise BackendError("mujoco", compile_error_message(xml, exc)) from exc
        self.data = mujoco.MjData(self.model)
        self._mj = mujoco
        m = self.model
        name = lambda kind, n: mujoco.mj_name2id(m, kind, n)  # noqa: E731
        self.joint_ids = tuple(name(mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS)
        self.qpos_adr = np.array([m.jnt_qposadr[j] for j in self.joint_ids])
        self.dof_adr = np.array([m.jnt_dofadr[j] for j in self.joint_ids])
        if not (np.array_equal(self.qpos_adr, np.arange(4)) and np.array_equal(self.dof_adr, np.arange(4))):
            raise BackendError("mujoco", f"unexpected joint layout qpos {self.qpos_adr}, dof {self.dof_adr}")
        self.actuator_ids = tuple(name(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in ACTUATORS)
        if self.actuator_ids != (0, 1, 2):
            raise BackendError("mujoco", f"unexpected actuator order {self.actuator_ids}")
        self.payload_body = name(mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_BODY)
        self.tcp_site = name(mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self.ctrl_range = np.array(m.actuator_ctrlrange, dtype=float)

    def geom_id(self, name: str) -> int:
        """The id of geom ``name``; BackendError when the model has none of that name."""
        return self._id(self._mj.mjtObj.mjOBJ_GEOM, name, "geom")

    def body_id(self, name: str) -> int:
        """The id of body ``name``; BackendError when the model has none of that name."""
        return self._id(self._mj.mjtObj.mjOBJ_BODY, name, "body")

    def _id(self, kind, name: str, what: str) -> int:
        i = self._mj.mj_name2id(self.model, kind, name)
        if i < 0:
            raise BackendError("mujoco", f"the model has no {what} {name!r}")
        return int(i)

    # ------------------------------------------------------------------ state
    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, q, dq=None) -> None:
        """Set the state from reduced coordinates (3,) [rad], (3,) [rad/s] (q4 from the coupling) and run mj_forward."""
        qa, _ = as_points(q, "q", width=3)
        dqa, _ = as_points(np.zeros(3) if dq is None else dq, "dq", width=3)
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = S_MATRIX @ qa[0]
        self.data.qvel[:] = S_MATRIX @ dqa[0]
        self._mj.mj_forward(self.model, self.data)

    def set_payload(self, payload_kg: float) -> None:
        """Attach (or change) the payload: ``model.body_mass`` of the payload body [kg]."""
        self.model.body_mass[self.payload_body] = finite_scalar(payload_kg, "payload_kg", nonnegative=True)

    # --------------------------------------------------------- model dynamics
    def _reduced(self, q, qd, qdd, gravity_only: bool) -> np.ndarray:
        mujoco = self._mj
        m = self.model
        d = mujoco.MjData(m)
        saved = m.opt.disableflags
        m.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        try:
            out = np.empty((q.shape[0], 3))
            for i in range(q.shape[0]):
                d.qpos[:] = S_MATRIX @ q[i]
                d.qvel[:] = 0.0 if gravity_only else S_MATRIX @ qd[i]
                d.qacc[:] = 0.0 if gravity_only else S_MATRIX @ qdd[i]
                mujoco.mj_inverse(m, d)
                out[i] = S_MATRIX.T @ (d.qfrc_inverse + d.qfrc_passive)
        finally:
            m.opt.disableflags = saved
        return out

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Motor torques S^T (M qdd + c + g) of the MuJoCo model without passive (friction) forces.

        ``q``, ``qd``, ``qdd``: (3,) or (N, 3) [rad, rad/s, rad/s^2] -> (3,) or (N, 3) [N m]
        (``mj_inverse`` with constraints disabled, projected with S like ``TorsoDynamics``).
        """
        qa, single = as_points(q, "q", width=3)
        qda, _ = as_points(qd, "qd", width=3)
        qdda, _ = as_points(qdd, "qdd", width=3)
        if not (qa.shape == qda.shape == qdda.shape):
            raise InvalidInputError("qd", f"shapes {np.shape(q)}, {np.shape(qd)}, {np.shape(qdd)} differ")
        tau = self._reduced(qa, qda, qdda, gravity_only=False)
        return tau[0] if single else tau

    def gravity(self, q) -> np.ndarray:
        """Static motor torques of the MuJoCo model. ``q``: (3,) or (N, 3) [rad] -> (3,) or (N, 3) [N m]."""
        qa, single = as_points(q, "q", width=3)
        tau = self._reduced(qa, qa, qa, gravity_only=True)
        return tau[0] if single else tau


__all__ = ["TorsoPlant"]
