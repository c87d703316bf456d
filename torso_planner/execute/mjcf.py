"""The MuJoCo model of the coupled torso, generated from a ``torso_planner.Torso`` (no hand-written second model).

The MJCF mirrors ``torso_planner.model.dynamics.TorsoDynamics`` (docs/model.md §1) body for body:

* ``q1``: hinge about the vertical z axis at the origin; ``q2``: hinge about y at the origin (the
  hip); ``q3``: hinge about y, ``l2`` above q2 along the link; ``q4``: hinge about y, ``l3``
  further, passive. Angles follow ``torso.py`` (a positive y rotation tilts +z toward +x), so the
  TCP is R_z(q1) (l2 sin q2 + l3 sin(q2+q3), 0, l2 cos q2 + l3 cos(q2+q3)).
* Links are massless in the paper's model. MuJoCo refuses a body that has a joint and no mass
  ("mass and inertia of moving bodies must be larger than mjMINVAL"), so each link body carries
  ``LINK_MASS_KG`` = 1e-6 kg with ``LINK_INERTIA_KGM2`` = 1e-9 kg m^2 at its joint axis: about
  3e-6 N m of gravity torque, 2e-7 of the upper body's mass. The Pinocchio cross-check
  (tests/test_execution.py) agrees to 1e-4 N m with it.
* The upper body (chest + arms + head, ``torso.upper_body_mass_kg``) is one body on q4 with its
  centre of mass at the TCP and the isotropic inertia ``torso.upper_body_izz_kgm2`` that
  ``TorsoDynamics`` uses too (from the robot file; Justin: 1.5 kg m^2; reused, not copied).
* The payload is a point mass on a body welded to the chest (``PAYLOAD_BODY``) at
  ``payload_offset_m`` (x, z) in the chest frame; default (0, 0), the TCP, as in the planner's and
  Pinocchio's model. Its mass is ``payload_kg`` (default 0); the simulation attaches the payload
  at the grasp by writing ``model.body_mass`` of this body between two steps (MuJoCo recomputes the
  composite inertias from ``body_mass`` in every step).
* The tendon coupling q2 + q3 + q4 = 0 (eq. 1) is a fixed tendon ``coupling`` over q2, q3, q4
  (coefficient 1 each) and an equality constraint that holds the tendon at its length at
  qpos0 = 0, i.e. at 0. The constraint is soft like every MuJoCo constraint; its ``solref`` time
  constant is 2 steps (MuJoCo's stability limit) with ``solimp`` 0.99-0.999, so a load on it
  bends it slightly: 3e-7 rad with 10 kg held 0.3 m in front of the TCP during the demo lift.
  With the payload at the TCP it carries almost nothing (the chest's centre of mass is on the q4
  axis and its inertia is isotropic), so it holds to rounding (~3e-14 rad).
* ``motor`` actuators on q1, q2, q3 (gear 1, torque in N m) with ``ctrllimited`` and ``ctrlrange``
  the real motor limits, so commands beyond them saturate: tau2, tau3 from
  ``torso.tau_limits_nm``; tau1, for which the paper and the Torso give no limit, from
  ``tau1_limit_nm`` (default: the largest |tau2| limit, an assumption: a drive of the q2 class).
* Joint friction of the plant (a mismatch knob, ``torso_planner.execute.mismatch.Friction``): viscous as joint
  ``damping`` [N m s/rad] (integrated implicitly by ``implicitfast``) and Coulomb as
  ``frictionloss`` [N m] on q1..q3; q4 is frictionless.
* ``implicitfast`` integrator, ``timestep_s`` = 0.5 ms by default, gravity (0, 0, -9.81) m/s^2.
  Without a scene, contacts are disabled (the torso touches nothing; the geoms are only for
  looking at the model). With ``contacts`` (a ``torso_planner.execute.scene_geoms.ContactScene``: a task
  planned in a scene) the scene's solids and the robot's collision solids are added as massless
  geoms and contacts are on (see that module); the dynamics are unchanged.
  There are no joint limits: like ``control/``, the simulated torso has no end stops, so Table I
  excursions can be measured.
"""
from __future__ import annotations

import math
from typing import NamedTuple
from xml.sax.saxutils import quoteattr

from torso_planner.model.torso import GRAVITY_M_S2, Torso
from torso_planner.errors import InvalidInputError

from torso_planner.execute.mismatch import MAX_PAYLOAD_KG, Friction
from torso_planner.validate import bounded_scalar, expect_type, finite_scalar
from torso_planner.execute.scene_geoms import ContactScene

LINK_MASS_KG = 1e-6
"""Mass of each link body (MuJoCo needs a positive mass on a body with a joint) [kg]."""
LINK_INERTIA_KGM2 = 1e-9
"""Rotational inertia of each link body about its principal axes [kg m^2]."""
DEFAULT_TIMESTEP_S = 5e-4
"""Physics step [s] (0.5 ms)."""
JOINTS = ("q1", "q2", "q3", "q4")
ACTUATORS = ("tau1", "tau2", "tau3")
TENDON = "coupling"
CHEST_BODY = "chest"
PAYLOAD_BODY = "payload"
TCP_SITE = "tcp"


def _f(v: float) -> str:
    """A float as MJCF text, exact to the last bit (repr round-trips)."""
    return repr(float(v))


def actuator_limits(torso: Torso, tau1_limit_nm: float | None = None) -> tuple[tuple[float, float], ...]:
    """((lo1, hi1), (lo2, hi2), (lo3, hi3)) [N m]: the ``ctrlrange`` of the three motors; q1's is symmetric
    ``tau1_limit_nm``, default the largest |tau2| limit."""
    lim = (max(abs(v) for v in torso.tau_limits_nm[0]) if tau1_limit_nm is None
           else finite_scalar(tau1_limit_nm, "tau1_limit_nm", positive=True))
    return ((-lim, lim),) + tuple(tuple(map(float, t)) for t in torso.tau_limits_nm)


def build_mjcf(torso: Torso, *, payload_kg: float = 0.0, upper_body_izz_kgm2: float | None = None,
               friction: Friction | None = None, tau1_limit_nm: float | None = None,
               payload_offset_m=(0.0, 0.0), timestep_s: float = DEFAULT_TIMESTEP_S,
               contacts: ContactScene | None = None) -> str:
    """The MJCF (XML text) of ``torso`` with a payload on the chest.

    Args:
        torso: geometry (l2, l3), upper-body mass and motor torque limits.
        payload_kg: initial mass of the payload body [kg], in [0, 1000] (0: attached later).
        upper_body_izz_kgm2: isotropic inertia of the upper body about its centre of mass [kg m^2]
            (None: the torso's, as in ``TorsoDynamics``).
        friction: joint friction of the plant on q1..q3 (None: none).
        tau1_limit_nm: symmetric q1 motor limit [N m] (None: the largest |tau2| limit).
        payload_offset_m: (x, z) of the payload's centre of mass in the chest frame [m] (the TCP: (0, 0)).
        timestep_s: physics step [s], in (0, 0.01].
        contacts: the scene and the robot's collision solids as geoms, contacts on (None: no scene,
            contacts off).

    Returns:
        The MJCF document as a string (load it with ``mujoco.MjModel.from_xml_string``).
    """
    expect_type(torso, Torso, "torso", "a torso_planner.Torso")
    m_pay = bounded_scalar(payload_kg, "payload_kg", MAX_PAYLOAD_KG, "kg")
    izz = finite_scalar(torso.upper_body_izz_kgm2 if upper_body_izz_kgm2 is None else upper_body_izz_kgm2,
                        "upper_body_izz_kgm2", nonnegative=True)
    dt = bounded_scalar(timestep_s, "timestep_s", 0.01, "s", positive=True)
    fr = expect_type(Friction() if friction is None else friction, Friction, "friction",
                     "an torso_planner.execute.mismatch.Friction")
    try:
        ox, oz = (finite_scalar(v, "payload_offset_m") for v in payload_offset_m)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError("payload_offset_m", f"expected (x, z) [m], got {payload_offset_m!r}") from exc
    if math.hypot(ox, oz) > 2.0:
        raise InvalidInputError("payload_offset_m", f"must be within 2 m of the TCP, got ({ox:g}, {oz:g}) m")
    lims = actuator_limits(torso, tau1_limit_nm)
    m_ub = torso.upper_body_mass_kg
    if not m_ub > 0.0:
        raise InvalidInputError("upper_body_mass_kg", f"{m_ub:g} kg (torso {torso.name!r}): the chest is a moving body "
                                                      "and MuJoCo needs a positive mass on it")
    if not izz > 0.0:
        raise InvalidInputError("upper_body_izz_kgm2", f"{izz:g} kg m^2: MuJoCo needs a positive inertia on the "
                                                       "moving chest body")
    expect_type(contacts, (ContactScene, type(None)), "contacts", "a torso_planner.execute.scene_geoms.ContactScene or None")
    return _document(torso, _Chest(m_ub, izz, m_pay, ox, oz), fr, lims, dt, contacts)


class _Chest(NamedTuple):
    """The moving chest of the MJCF: upper-body mass [kg] and isotropic inertia [kg m^2], the payload's
    mass [kg] and offset (x, z) in the chest frame [m]."""

    mass_kg: float
    izz_kgm2: float
    payload_kg: float
    payload_x_m: float
    payload_z_m: float


def _joint(name: str, axis: str, fr: Friction, k: int | None) -> str:
    """A hinge joint of the MJCF; ``k``: its index in the friction (None: frictionless)."""
    extra = ""
    if k is not None:
        extra = f' damping="{_f(fr.viscous_nms_rad[k])}" frictionloss="{_f(fr.coulomb_nm[k])}"'
    return f'<joint name="{name}" type="hinge" axis="{axis}" pos="0 0 0"{extra}/>'


def _document(torso: Torso, chest: _Chest, fr: Friction, lims, dt: float, contacts: ContactScene | None) -> str:
    """The MJCF text of ``build_mjcf`` (arguments validated)."""
    l2, l3 = torso.l2_m, torso.l3_m
    lm, li = _f(LINK_MASS_KG), " ".join([_f(LINK_INERTIA_KGM2)] * 3)
    ub_inertia = " ".join([_f(chest.izz_kgm2)] * 3)
    vis = 'contype="0" conaffinity="0" group="1"'
    actuators = "\n".join(
        f'    <motor name="{a}" joint="{j}" gear="1" ctrllimited="true" ctrlrange="{_f(lo)} {_f(hi)}"/>'
        for a, j, (lo, hi) in zip(ACTUATORS, JOINTS, lims))
    model_attr = quoteattr(torso.name)                      # any robot name: an attribute value, escaped
    comment_name = repr(torso.name).replace("--", "- -")    # "--" may not appear inside an XML comment
    flag, world, hit = '\n    <flag contact="disable"/>\n  ', "", {"link2": "", "link3": "", "chest": ""}
    if contacts is not None:
        flag, world = "", "\n    " + contacts.scene_geoms_xml()
        hit = {k: "\n" + " " * w + v for (k, v), w in zip(contacts.robot_geoms_xml().items(), (8, 10, 12))}
    return f"""<mujoco model={model_attr}>
  <!-- generated by torso_planner.execute.mjcf.build_mjcf from torso_planner.Torso {comment_name}; do not edit -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="{_f(dt)}" integrator="implicitfast" gravity="0 0 {_f(-GRAVITY_M_S2)}">{flag}</option>
  <worldbody>{world}
    <body name="q1_base" pos="0 0 0">
      {_joint("q1", "0 0 1", fr, 0)}
      <inertial pos="0 0 0" mass="{lm}" diaginertia="{li}"/>
      <body name="link2" pos="0 0 0">
        {_joint("q2", "0 1 0", fr, 1)}
        <inertial pos="0 0 0" mass="{lm}" diaginertia="{li}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {_f(l2)}" size="0.03" {vis}/>{hit["link2"]}
        <body name="link3" pos="0 0 {_f(l2)}">
          {_joint("q3", "0 1 0", fr, 2)}
          <inertial pos="0 0 0" mass="{lm}" diaginertia="{li}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {_f(l3)}" size="0.03" {vis}/>{hit["link3"]}
          <body name="{CHEST_BODY}" pos="0 0 {_f(l3)}">
            {_joint("q4", "0 1 0", fr, None)}
            <inertial pos="0 0 0" mass="{_f(chest.mass_kg)}" diaginertia="{ub_inertia}"/>
            <geom type="box" size="0.1 0.2 0.15" pos="0 0 0.15" {vis}/>{hit["chest"]}
            <site name="{TCP_SITE}" pos="0 0 0" size="0.02"/>
            <body name="{PAYLOAD_BODY}" pos="{_f(chest.payload_x_m)} 0 {_f(chest.payload_z_m)}">
              <inertial pos="0 0 0" mass="{_f(chest.payload_kg)}" diaginertia="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="{TENDON}">
      <joint joint="q2" coef="1"/>
      <joint joint="q3" coef="1"/>
      <joint joint="q4" coef="1"/>
    </fixed>
  </tendon>
  <equality>
    <tendon name="{TENDON}" tendon1="{TENDON}" polycoef="0 0 0 0 0" solref="{_f(2.0 * dt)} 1" solimp="0.99 0.999 0.001 0.5 2"/>
  </equality>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


__all__ = ["build_mjcf", "actuator_limits", "LINK_MASS_KG", "LINK_INERTIA_KGM2", "DEFAULT_TIMESTEP_S",
           "JOINTS", "ACTUATORS", "TENDON", "CHEST_BODY", "PAYLOAD_BODY", "TCP_SITE"]
