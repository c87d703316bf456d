"""Scenes for the torso planner: obstacles in the robot's base frame, the torso's collision model in
3-D, distances (analytic numpy, compiled, coal) and a certified edge check (docs/scenes.md).

Modules: ``solids`` (boxes, cylinders), ``scene`` (a validated scene), ``files`` (TOML scene files,
shipped scenes by name), ``families`` (seeded scene generators), ``robot_model`` (the torso's solids
placed for a state), ``payload`` (where the hands hold the payload), ``obstacles`` (packed arrays),
``distance`` (exact numpy reference), ``kernel`` (compiled per state: ``kernel_jit``, numba, loaded on
first use), ``coal_backend`` (coal),
``clearance`` (the facade: ``SceneClearance``), ``edge_check`` (certified straight edges),
``spline_check`` (certified joint splines), ``figures`` (side and top views). Planning in a scene:
``torso_planner.plan.scene_plan`` and ``torso_planner.tasks.scene_task``.
"""
from torso_planner.world.scene import PickObject, PlaceTarget, Scene
from torso_planner.world.solids import Box, Cylinder
from torso_planner.world.files import load_scene, shipped_names, write_scene

__all__ = ["Box", "Cylinder", "Scene", "PickObject", "PlaceTarget", "load_scene", "write_scene", "shipped_names"]
