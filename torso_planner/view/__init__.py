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
which write ``view.html`` beside their trajectory).
"""
from torso_planner.view.page import page_html, write_view

__all__ = ["page_html", "write_view"]
