"""``write_view``: one self-contained interactive HTML page of a trajectory file.

The page has one time slider (with play/pause and speed) that drives four panels: the robot's
collision solids in its scene in 3-D with the TCP path coloured by phase; the sagittal plane with
the workspace of the load carried, the TCP on it and its binding constraint and clearance; tau2,
tau3, the joint speeds and the torque rate against their limits with a cursor; and a summary whose
phases and smallest torque margin jump the slider there. Everything is inlined (no network).
"""
from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from html import escape
from pathlib import Path

import numpy as np

from torso_planner.errors import InvalidInputError
from torso_planner.files import write_text_atomic

from torso_planner.view.bundle import deflated_bundle, plotly_version
from torso_planner.view.data import view_data
from torso_planner.view.script import SCRIPT
from torso_planner.view.series import smallest_torque_margin
from torso_planner.view.source import load_source, read_table
from torso_planner.view.summary import summary_html

STYLE = """
body { font: 13px system-ui, sans-serif; margin: 8px; color: #222; }
#controls { display: flex; gap: 10px; align-items: center; margin-bottom: 6px; }
#slider { flex: 1; }
#time { font-variant-numeric: tabular-nums; min-width: 6em; }
#main { display: grid; grid-template-columns: 3fr 2fr; gap: 8px; }
#view3d { height: 520px; border: 1px solid #ddd; }
#sagittal { height: 400px; border: 1px solid #ddd; }
#series { height: 520px; border: 1px solid #ddd; }
#readout { padding: 6px; background: #f6f6f6; border: 1px solid #ddd; line-height: 1.5; }
#summary table { border-collapse: collapse; } #summary th, #summary td { text-align: left; padding: 2px 8px 2px 0; }
.muted { color: #777; } h2 { font-size: 15px; margin: 6px 0; } h3 { font-size: 13px; margin: 8px 0 2px; }
"""


def _out_path(out_html) -> Path:
    if out_html is None or str(out_html).strip() == "":
        raise InvalidInputError("out", "must name an HTML file, got an empty string")
    out = Path(out_html)
    if out.is_dir():
        raise InvalidInputError("out", f"{str(out)!r} is a directory; name the HTML file to write")
    if out.parent.exists() and not out.parent.is_dir():
        raise InvalidInputError("out", f"{str(out.parent)!r} is not a directory")
    return out


def page_html(csv_path, *, executed_csv=None) -> str:
    """The page's HTML for the trajectory file ``csv_path`` (and an executed trajectory file beside it)."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        bundle = pool.submit(deflated_bundle)      # zlib releases the GIL: it runs beside the CSV reading
        src = load_source(csv_path)
        executed = None if executed_csv is None else read_table(executed_csv)
        margin = smallest_torque_margin(src)
        data = view_data(src, extra_rows=(margin.row,), executed=executed)
        summary = summary_html(src, np.asarray(data["frames"]["row"]), margin, plotly_version())
        payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
        return (
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>torso view: {escape(src.path.name)}</title><style>{STYLE}</style></head><body>"
            '<div id="controls"><button id="play" type="button">play</button>'
            '<label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option>'
            '<option>2</option><option>4</option></select></label>'
            '<input id="slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">'
            '<span id="time">0.000 s</span></div>'
            '<div id="main"><div id="view3d"></div><div><div id="sagittal"></div><div id="readout">loading ...</div>'
            f'</div><div id="series"></div><div id="summary">{summary}</div></div>'
            f'<script id="view-data" type="application/json">{payload}</script>'
            f'<script id="plotly-deflate" type="application/octet-stream">{bundle.result()}</script>'
            f"<script>{SCRIPT}</script></body></html>\n")


def write_view(csv_path, out_html, *, executed_csv=None) -> Path:
    """Write the view page of the trajectory CSV ``csv_path`` to ``out_html``; returns its path.

    ``csv_path``: a file written by ``torso lift``, ``torso plan`` or ``torso execute`` (its ``.json``
    sidecar, when there is one, gives the robot, scene, limits and margins); ``executed_csv``: an
    executed trajectory (``torso execute``'s CSV) whose TCP path and applied torques are drawn
    beside the plan's. Raises ``TrajectoryFileError`` for an unreadable file and
    ``InvalidInputError`` for an unusable output path.
    """
    out = _out_path(out_html)
    if out.resolve() in (Path(csv_path).resolve(), Path(csv_path).with_suffix(".json").resolve()):
        raise InvalidInputError("out", f"{str(out)!r} is the trajectory file or its sidecar; name another file")
    html = page_html(csv_path, executed_csv=executed_csv)
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out, html)
