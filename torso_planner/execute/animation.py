"""Animated GIF of an execution: the torso's stick figure on the workspace of its load case, torque bars.

Left: the valid set (``Workspace.valid``, no margins) of the load the torso carries at that moment
(``Load.carried(torso, attached payload)``: it shrinks at the grasp), the planned TCP path, the
executed stick figure (hip -> knee -> TCP, the upright chest, the payload when attached) and the
planned one as a ghost. Right: bars of the applied tau1..tau3 against their limits (red while
saturated) with the planned feedforward as a tick. At most ``MAX_FRAMES`` frames at ``fps``
(default 20): a lift longer than MAX_FRAMES / fps plays faster than real time (the title shows
the simulated time). The static parts are drawn once (Agg canvas, blitting); Pillow writes the GIF.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from torso_planner.workspace.boundaries import kinematic_arcs
from torso_planner.errors import InvalidInputError
from torso_planner.files import atomic_output
from torso_planner.workspace.plots import VALID_COLOR, check_output_path, valid_grid

from torso_planner.plotting import new_figure
from torso_planner.execute.metrics import carried_workspace
from torso_planner.execute.simulate import ExecutionResult

log = logging.getLogger(__name__)

MAX_FRAMES = 100
"""Most frames of a GIF."""


def frame_indices(n_samples: int, duration_s: float, fps: float, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Sample indices of the frames: real time at ``fps`` when it fits in ``max_frames``, else evenly spread."""
    n = int(min(max_frames, max(2, math.floor(duration_s * fps) + 1)))
    return np.unique(np.round(np.linspace(0, n_samples - 1, n)).astype(int))


def animate_execution(result: ExecutionResult, path, *, fps: float = 20.0, max_frames: int = MAX_FRAMES,
                      dpi: int = 70) -> Path:
    """Write the GIF of ``result`` to ``path`` (.gif); returns the path.

    Args:
        result: the execution.
        path: output file, must end in .gif.
        fps: frames per second, in (0, 60].
        max_frames: at most this many frames, in [2, MAX_FRAMES].
        dpi: resolution, 20-200 (the figure is 9 x 4.2 inches: 630 x 294 pixels at 70).
    """
    if not (isinstance(fps, (int, float)) and 0 < fps <= 60):
        raise InvalidInputError("fps", f"must be in (0, 60], got {fps!r}")
    if not (isinstance(max_frames, int) and 2 <= max_frames <= MAX_FRAMES):
        raise InvalidInputError("max_frames", f"must be an integer in [2, {MAX_FRAMES}], got {max_frames!r}")
    if not (isinstance(dpi, int) and 20 <= dpi <= 200):
        raise InvalidInputError("dpi", f"must be an integer in [20, 200], got {dpi!r}")
    out = check_output_path(path, (".gif",), "path")
    fig = new_figure((9.0, 4.2))
    ax = fig.add_axes((0.06, 0.12, 0.52, 0.78))
    axb = fig.add_axes((0.68, 0.12, 0.29, 0.78))
    artists = _draw_workspace(ax, result)
    artists.bars, artists.ff_ticks = _draw_torque_bars(axb, result)
    frames = frame_indices(len(result), float(result.t_s[-1] - result.t_s[0]), fps, max_frames)
    images = _render_frames(fig, dpi, result, frames, artists)
    _write_gif(out, images, frames, result, fps)
    log.info("wrote %s (%d frames)", out, len(frames))
    return out


@dataclass
class _Artists:
    """What changes from frame to frame: one workspace background per payload mass (image and load
    description), the executed and planned stick figures, the chest, the payload, the title, the
    torque bars and the feedforward ticks."""

    backgrounds: dict
    stick: object
    ghost: object
    chest: object
    load_dot: object
    title: object
    bars: list = field(default_factory=list)
    ff_ticks: list = field(default_factory=list)

    def animated(self) -> list:
        return ([img for img, _ in self.backgrounds.values()]
                + [self.stick, self.chest, self.load_dot, self.ghost, self.title, *self.bars, *self.ff_ticks])


def _draw_workspace(ax, result: ExecutionResult) -> _Artists:
    """The left axes: the valid set of every carried load (hidden until its frames), the planned TCP
    path and the (empty) moving artists."""
    # matplotlib on first use (heavy, only the GIF needs it)
    from matplotlib.colors import ListedColormap

    torso = result.torso
    pts = np.concatenate([a.sample(100) for a in kinematic_arcs(torso)])
    (x0, z0), (x1, z1) = pts.min(axis=0) - 0.08, pts.max(axis=0) + 0.08
    box = (float(x0), float(x1), float(z0), float(z1) + 0.2)      # room for the chest above the TCP
    backgrounds = {}
    for m in np.unique(_level(result.payload_kg)):
        ws = carried_workspace(torso, m)
        xs, zs, ok = valid_grid(ws, box, 160)
        dx, dz = (xs[1] - xs[0]) / 2, (zs[1] - zs[0]) / 2
        img = ax.imshow(np.where(ok, 1.0, np.nan), origin="lower", cmap=ListedColormap([VALID_COLOR]), vmin=0, vmax=1,
                        alpha=0.4, extent=(xs[0] - dx, xs[-1] + dx, zs[0] - dz, zs[-1] + dz), interpolation="nearest",
                        zorder=1, visible=False)
        backgrounds[float(m)] = (img, ws.load.describe())
    ax.plot(result.tcp_plan[:, 0], result.tcp_plan[:, 1], color="#6a1b9a", lw=1.0, alpha=0.7, zorder=2)
    ghost, = ax.plot([], [], color="#1f5fbf", lw=1.6, ls="--", zorder=6, label="planned")
    stick, = ax.plot([], [], color="k", lw=3, marker="o", ms=5, zorder=4, label="executed")
    chest, = ax.plot([], [], color="k", lw=6, solid_capstyle="butt", zorder=4)
    load_dot, = ax.plot([], [], marker="s", ms=9, color="#ef8f00", ls="none", zorder=5, label="payload")
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="lower left", fontsize=7)
    title = ax.set_title("", fontsize=9)
    return _Artists(backgrounds, stick, ghost, chest, load_dot, title)


def _draw_torque_bars(axb, result: ExecutionResult):
    """The right axes: (bars of the applied tau1..tau3, ticks of the planned feedforward) against the limits."""
    lims = np.array(result.ctrl_range)
    names = ("tau1", "tau2", "tau3")
    bars = axb.bar(range(3), np.zeros(3), color="#888888", width=0.6)
    ff_ticks = [axb.plot([k - 0.35, k + 0.35], [0, 0], color="#1f5fbf", lw=2)[0] for k in range(3)]
    for k in range(3):
        axb.plot([k - 0.4, k + 0.4], [lims[k, 0]] * 2, color="k", lw=1)
        axb.plot([k - 0.4, k + 0.4], [lims[k, 1]] * 2, color="k", lw=1)
    axb.axhline(0.0, color="k", lw=0.5)
    axb.set_xticks(range(3), names)
    span = float(np.abs(lims).max())
    axb.set_ylim(-1.15 * span, 1.15 * span)
    axb.set_ylabel("applied torque [N m] (blue: planned)")
    axb.grid(True, axis="y", lw=0.4, alpha=0.5)
    return bars, ff_ticks


def _render_frames(fig, dpi: int, result: ExecutionResult, frames: np.ndarray, artists: _Artists) -> list:
    """The RGB images of the frames: the static parts drawn once, the moving artists blitted on them."""
    # Pillow on first use (a matplotlib requirement; only the GIF needs it)
    from PIL import Image

    animated = artists.animated()
    for a in animated:
        a.set_animated(True)
    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()                                    # the static parts, once
    static = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        _update(artists, result, k)
        canvas.restore_region(static)
        for a in animated:
            fig.draw_artist(a)
        w, h = canvas.get_width_height()
        rgb = Image.frombuffer("RGBA", (w, h), bytes(canvas.buffer_rgba()), "raw", "RGBA", 0, 1).convert("RGB")
        images.append(rgb)
    return images


def _update(artists: _Artists, result: ExecutionResult, k: int) -> None:
    """The moving artists at sample ``k``."""
    torso, l2 = result.torso, result.torso.l2_m
    m = float(_level(result.payload_kg[k]))
    for mm, (img, _) in artists.backgrounds.items():
        img.set_visible(mm == m)
    for line, q in ((artists.stick, result.q[k, 1:3]), (artists.ghost, result.q_plan[k, 1:3])):
        knee = (l2 * math.sin(q[0]), l2 * math.cos(q[0]))
        tcp = torso.fk(q)
        line.set_data([0.0, knee[0], tcp[0]], [0.0, knee[1], tcp[1]])
    tcp = result.tcp[k]
    artists.chest.set_data([tcp[0], tcp[0]], [tcp[1], tcp[1] + 0.25])
    artists.load_dot.set_data(([tcp[0] + 0.12], [tcp[1] - 0.05]) if m > 0 else ([], []))
    for j in range(3):
        artists.bars[j].set_height(result.tau_applied[k, j])
        artists.bars[j].set_color("#c62828" if result.saturated[k, j] else "#888888")
        artists.ff_ticks[j].set_ydata([result.tau_ff[k, j]] * 2)
    artists.title.set_text(f"t = {result.t_s[k]:.2f} s  {result.phase[k]}  {artists.backgrounds[m][1]}")


def _write_gif(out: Path, images: list, frames: np.ndarray, result: ExecutionResult, fps: float) -> None:
    """The GIF of the frames, with one palette for all of them (from a montage of every 4th frame and
    the saturated ones), so that consecutive frames differ only where something moved and it stays small."""
    # Pillow on first use (a matplotlib requirement; only the GIF needs it)
    from PIL import Image

    pick = sorted(set(range(0, len(images), 4)) | {i for i, k in enumerate(frames) if result.saturated[k].any()})[:24]
    montage = Image.new("RGB", (images[0].width, images[0].height * len(pick)))
    for n, i in enumerate(pick):
        montage.paste(images[i], (0, n * images[0].height))
    palette = montage.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
    images = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    with atomic_output(out) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=int(round(1000.0 / fps)),
                       loop=0, optimize=False)


__all__ = ["animate_execution", "frame_indices", "MAX_FRAMES"]


BACKGROUND_STEP_KG = 0.5
"""The workspace drawn behind a frame is that of the carried payload rounded to this step [kg]: a
load transfer passes through many payloads, and one background is drawn per step."""


def _level(payload_kg):
    return np.round(np.asarray(payload_kg, dtype=float) / BACKGROUND_STEP_KG) * BACKGROUND_STEP_KG
