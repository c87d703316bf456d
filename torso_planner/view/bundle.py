"""plotly.js for a self-contained page: the bundle the ``plotly`` package ships, deflated and base64-encoded.

plotly 7.1's ``plotly.min.js`` (plotly.js 4.1) is 4.8 MB, more than a page may weigh; deflated
(zlib level ``LEVEL``) and base64-encoded it is about 2.2 MB, and the page inflates it with the
browser's own ``DecompressionStream("deflate")`` before running it. The official bundle is used
unchanged; nothing is fetched at run time. Only the bundle file is read: the ``plotly`` Python
package is located, not imported (its import and figure validation are not needed to write JSON).
"""
from __future__ import annotations

import base64
import functools
import importlib.util
import zlib
from importlib import metadata
from pathlib import Path

from torso_planner.errors import BackendError

LEVEL = 2
"""zlib level: 2.21 MB in about 0.07 s here (level 6: 1.96 MB in 0.20 s; level 9: 0.27 s)."""


def bundle_path() -> Path:
    """The ``plotly.min.js`` of the installed ``plotly`` package (BackendError when it is missing)."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise BackendError("plotly", "the plotly package is not installed (pip install plotly): the page needs "
                                     "its plotly.min.js")
    path = Path(list(spec.submodule_search_locations)[0]) / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise BackendError("plotly", f"the plotly package has no bundle at {path}")
    return path


def plotly_version() -> str:
    try:
        return metadata.version("plotly")
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.lru_cache(maxsize=1)
def deflated_bundle() -> str:
    """The bundle deflated (zlib format) and base64-encoded (ASCII), computed once per process."""
    return base64.b64encode(zlib.compress(bundle_path().read_bytes(), LEVEL)).decode("ascii")
