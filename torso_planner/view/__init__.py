"""Interactive HTML views of trajectory files: ``write_view(csv, out_html)`` (``torso view``).

Library choice: plotly.js, through the ``plotly`` Python package that ships its bundle. One
library draws all four panels in one page that works offline: 3-D meshes (``mesh3d``: the robot's
capsules and boxes, the scene's boxes and cylinders, the floor) and lines (``scatter3d``), 2-D
contours and lines (the workspace, the curves), with zoom, rotation and hover for free, and a
documented JS API (``Plotly.restyle``/``relayout``) that a small script drives from one time slider.
meshcat (three.js) would give the 3-D panel only and needs its Python side's server stack (zmq,
IPython) as dependencies; viser needs a running server; a hand-written renderer is out of scope.
plotly's full bundle (4.8 MB) is above the page budget, so it is inlined deflated (about 2.2 MB,
``torso_planner.view.bundle``) and inflated by the browser; a 4.6 s lift's page is about 2.5 MB.

Nothing imports this subpackage but the CLI (``torso view``, and ``torso lift`` / ``torso plan``,
which write ``view.html`` beside their trajectory). Its names are imported from ``view.page`` on
first use (PEP 562), so a command that may write a page (``torso lift --no-figures``) loads none of
it when it does not.
"""
from __future__ import annotations

from torso_planner.lazy import lazy_exports

_EXPORTS = {"page_html": "torso_planner.view.page", "write_view": "torso_planner.view.page"}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
