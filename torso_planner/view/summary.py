"""The summary box of a view page: status, duration, payload, phases and the smallest torque margin.

HTML (every text escaped); a link of class ``jump`` with ``data-frame`` moves the time slider to
that frame (the page's script binds them); ``#jump-margin`` is the smallest torque margin's.
"""
from __future__ import annotations

from html import escape

import numpy as np

from torso_planner.view.series import TorqueMargin, phase_spans, torque_rate
from torso_planner.view.source import ViewSource


def _jump(frame: int, text: str, ident: str = "") -> str:
    i = f' id="{ident}"' if ident else ""
    return f'<a href="#" class="jump"{i} data-frame="{int(frame)}">{escape(text)}</a>'


def summary_html(src: ViewSource, idx: np.ndarray, margin: TorqueMargin, plotly_version: str) -> str:
    """The summary for the frames at rows ``idx`` (F,) (each jump goes to the first frame at or after its row)."""
    tab = src.table
    def frame_of(row: int) -> int:
        return int(min(np.searchsorted(idx, row), len(idx) - 1))

    side = src.sidecar
    pay = float(tab.payload_kg.max())
    rows = []
    for p in phase_spans(src):
        rows.append(f"<tr><td>{_jump(frame_of(p['row']), p['name'])}</td><td>{p['t0_s']:.3f}-{p['t1_s']:.3f} s</td>"
                    f"<td>{p['payload_kg']:g} kg</td></tr>")
    (a2, b2), (a3, b3) = src.tau_limits_nm
    rate = np.abs(torque_rate(tab.t_s, tab.tau)).max(axis=0)
    rate_lim = "none" if src.torque_rate_limit_nm_s is None else f"{src.torque_rate_limit_nm_s:g} N m/s"
    robust = "nominal model" if side is None or side.robust is None else escape(
        f"payload {side.robust.payload_lo_kg:g}-{side.robust.payload_hi_kg:g} kg, force margin "
        f"{side.robust.force_margin_n:g} N, headroom {side.robust.headroom_nm:g} N m")
    scene = "none (the floor only)" if src.scene is None else escape(src.scene.name)
    margin_text = (f"{margin.margin_nm:.2f} N m: {margin.motor} = {margin.tau_nm:.2f} N m against "
                   f"{margin.limit_nm:g} N m at t = {margin.t_s:.3f} s ({margin.phase})")
    notes = "".join(f"<li>{escape(n)}</li>" for n in src.notes)
    return (
        f'<h2>{escape(src.path.name)}</h2>'
        f'<table class="facts">'
        f'<tr><th>status</th><td id="sum-status">{escape(src.status)}</td></tr>'
        f'<tr><th>duration</th><td id="sum-duration">{tab.duration_s:.3f} s ({len(tab)} samples)</td></tr>'
        f'<tr><th>payload</th><td id="sum-payload">{pay:g} kg (largest carried)</td></tr>'
        f'<tr><th>robot</th><td>{escape(src.torso.name)}; scene {scene}</td></tr>'
        f'<tr><th>torque limits</th><td>tau2 [{a2:g}, {b2:g}], tau3 [{a3:g}, {b3:g}] N m</td></tr>'
        f'<tr><th>smallest torque margin</th><td>{_jump(frame_of(margin.row), margin_text, "jump-margin")}</td></tr>'
        f'<tr><th>peak torque rate</th><td>tau2 {rate[0]:.0f}, tau3 {rate[1]:.0f} N m/s (limit {rate_lim})</td></tr>'
        f'<tr><th>robustness</th><td>{robust}</td></tr>'
        f'</table><h3>phases</h3><table class="phases" id="sum-phases">{"".join(rows)}</table>'
        f'{"<ul class=notes>" + notes + "</ul>" if notes else ""}'
        f'<p class="muted">file: {escape(str(src.path))}; drawn with plotly.js (plotly {escape(plotly_version)})</p>')
