"""torso_planner.workspace.plots and the ``torso workspace`` sub-command: real files, real figures, exit codes."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from torso_planner.errors import InvalidInputError
from torso_planner.model.load import Load
from torso_planner.model.margins import Margins
from torso_planner.workspace.workspace import Workspace
from torso_planner.workspace import plots
from torso_planner.cli.main import main

GREEN = np.array([0x3a, 0xa6, 0x55]) * 0.45 + 255 * 0.55      # VALID_COLOR at alpha 0.45 on white


def png_ok(path) -> Image.Image:
    with Image.open(path) as im:
        im.verify()
    im = Image.open(path)
    assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 300
    return im


def has_color(im: Image.Image, rgb, tol=12) -> bool:
    a = np.asarray(im.convert("RGB"), dtype=float)
    return bool((np.abs(a - np.asarray(rgb)).max(axis=2) < tol).any())


def test_importing_the_workspace_does_not_import_matplotlib():
    code = "import sys, torso_planner, torso_planner.workspace.workspace, torso_planner.workspace.plots; assert 'matplotlib' not in sys.modules, 'eager import'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_kinematic_workspace_figure(justin, tmp_path):
    fig = plots.plot_kinematic_workspace(justin)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "z [m]"
    assert ax.get_aspect() == 1.0
    assert sorted(t.get_text() for t in ax.texts) == ["1", "2", "3", "4", "5", "6"]   # the numbered arcs
    assert ax.get_legend() is not None
    # the shading is the kinematic workspace: image mask == Workspace(F = 0).valid on the same grid
    img = ax.images[0].get_array()
    box = plots._box(justin)
    _, _, ok = plots.valid_grid(Workspace(justin, Load(0.0), margins=Margins.none()), box)
    assert np.array_equal(~np.ma.getmaskarray(img) & np.isfinite(np.ma.filled(img, np.nan)), ok)
    out = plots.save_figure(fig, tmp_path / "fig3.png")
    assert has_color(png_ok(out), [0xf2 * 0.75 + 255 * 0.25, 0xd1 * 0.75 + 255 * 0.25, 0x3c * 0.75 + 255 * 0.25])


def test_workspace_figure_draws_the_primitives_and_the_valid_set(justin, tmp_path):
    ws = Workspace(justin, Load(1200.0, 90.0), ((-230, 230), (-230, 230)), Margins.none())
    path = justin.fk(np.radians(np.column_stack([np.linspace(-10, 20, 20), np.linspace(20, 30, 20)])))
    fig = plots.plot_workspace(ws, path=path, title="test case")
    ax = fig.axes[0]
    assert ax.get_title() == "test case"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(s.startswith("tau2 belt (eq. 8)") for s in labels)
    assert any(s.startswith("tau3,min semicircles") for s in labels)
    assert any(s.startswith("tau3,max semicircles") for s in labels)
    assert any(s.startswith("TCP path") for s in labels)
    # every primitive is drawn: the solid arcs are exactly the primitives' samples
    drawn = [np.column_stack(ln.get_data()) for ln in ax.lines]
    for arc in ws.kinematic_arcs + ws.tau3_arcs:
        assert any(d.shape == (200, 2) and np.allclose(d, arc.sample(200)) for d in drawn), arc.name
    assert any(d.shape == path.shape and np.allclose(d, path) for d in drawn)
    img = ax.images[0].get_array()
    _, _, ok = plots.valid_grid(ws, plots._box(justin))
    assert np.array_equal(np.isfinite(np.ma.filled(img, np.nan)), ok) and ok.any()
    assert has_color(png_ok(plots.save_figure(fig, tmp_path / "fig4.png")), GREEN)


def test_workspace_figure_into_a_given_axes_and_eq10_note(justin):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 2, 2)
    ws = Workspace(justin, Load(550.0, 90.0), margins=Margins.none())
    assert plots.plot_workspace(ws, ax=ax) is fig
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "no tau3 boundary (eq. 10)" in labels
    with pytest.raises(InvalidInputError, match="expected a Workspace"):
        plots.plot_workspace(justin)
    with pytest.raises(InvalidInputError, match=r"got shape \(3,\)"):
        plots.plot_workspace(ws, path=np.zeros(3))


def test_load_case_panel(justin, tmp_path):
    out = plots.plot_load_cases(justin, plots.FIG4_LOADS, None, Margins.none(), path=tmp_path / "a" / "panel.png")
    im = png_ok(out)
    assert im.size[0] > im.size[1] * 1.0 and has_color(im, GREEN)
    fig = plots.plot_load_cases(justin, plots.FIG4_LOADS[:3], ((-140, 140), (-140, 140)), Margins())
    assert len(fig.axes) == 3
    with pytest.raises(InvalidInputError, match="expected 1 to 4 Load objects, got 5"):
        plots.plot_load_cases(justin, plots.FIG4_LOADS + (Load(1.0),))
    with pytest.raises(InvalidInputError, match="file type must be one of .png, .pdf, .svg"):
        plots.plot_load_cases(justin, plots.FIG4_LOADS, path=tmp_path / "panel.jpg")
    # the paper's Fig. 4d case has no tau3 boundary, the others have four semicircles each
    assert [len(Workspace(justin, ld, margins=Margins.none()).tau3_arcs) for ld in plots.FIG4_LOADS] == [4, 4, 4, 0]


def test_load_sweep_gif(justin, tmp_path):
    out = plots.animate_load_sweep(justin, [0.0, 900.0, 1800.0], 90.0, None, tmp_path / "sweep.gif", dpi=40)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 3
        frames = []
        for k in range(3):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert np.abs(frames[0] - frames[2]).max() > 50                  # the workspace changes with the load
    with pytest.raises(InvalidInputError, match="forces_n"):
        plots.animate_load_sweep(justin, [100.0, -1.0], 90.0, None, tmp_path / "bad.gif")
    with pytest.raises(InvalidInputError, match="alpha_deg"):
        plots.animate_load_sweep(justin, [100.0, 200.0], [90.0, 80.0, 70.0], None, tmp_path / "bad.gif")
    with pytest.raises(InvalidInputError, match=r"out_path: file type must be one of \.gif"):
        plots.animate_load_sweep(justin, [100.0], 90.0, None, tmp_path / "bad.png")


# ------------------------------------------------------------------ CLI
def test_cli_workspace_writes_the_figure(tmp_path, capsys):
    out = tmp_path / "fig.png"
    rc = main(["workspace", "--force-n", "550", "--alpha-deg", "90", "--tau-limit-nm", "230", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert f"wrote {out}" in text and "F = 550 N at alpha = 90 deg" in text and "tau3 semicircles: 0" in text
    assert has_color(png_ok(out), GREEN)


def test_cli_workspace_panel_gif_kinematic_payload(tmp_path, capsys):
    rc = main(["workspace", "--panel", "--out", str(tmp_path / "panel.png"), "--gif", str(tmp_path / "s.gif"),
               "--gif-frames", "3", "--kinematic", str(tmp_path / "fig3.png")])
    assert rc == 0
    text = capsys.readouterr().out
    assert text.count("wrote ") == 3 and "2x2 panel" in text
    png_ok(tmp_path / "panel.png")
    png_ok(tmp_path / "fig3.png")
    with Image.open(tmp_path / "s.gif") as im:
        assert im.format == "GIF" and im.n_frames == 3
    rc = main(["workspace", "--payload-kg", "20", "--margins", "default", "--tau-limits-nm", "-230", "230", "-200", "210",
               "--out", str(tmp_path / "lift.svg")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "payload 20 kg" in text and "margins default" in text and "tau3 [-200, 210]" in text
    assert (tmp_path / "lift.svg").read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("argv, match", [
    (["--force-n", "-5"], "--force-n: must be >= 0, got -5"),
    (["--force-n", "nan"], "--force-n: must be a finite number"),
    (["--margins", "wide"], "unknown margins 'wide'; choose one of default, none"),
    (["--preset", "rollin"], "choose one of justin, justin-conservative"),
    (["--tau-limit-nm", "0"], "--tau-limit-nm: must be > 0"),
    (["--tau-limits-nm", "10", "-10", "-1", "1"], "lower bound 10 above upper bound -10"),
    (["--payload-kg", "5", "--alpha-deg", "30"], "cannot be combined with --payload-kg"),
    (["--out", "fig.jpg"], "--out: file type must be one of .png, .pdf, .svg"),
    (["--gif", "sweep.png"], r"--gif: file type must be one of \.gif"),
    (["--gif-frames", "1", "--gif", "s.gif"], "--gif-frames: must be in \\[2, 500\\]"),
])
def test_cli_bad_values_exit_2_with_a_message(argv, match, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["workspace", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("torso workspace: error: ")
    assert __import__("re").search(match, err), err
    assert not list(tmp_path.iterdir())                          # nothing written


@pytest.mark.parametrize("argv", [["--bogus"], ["--force-n", "heavy"], ["--force-n", "5", "--payload-kg", "5"]])
def test_cli_nonsense_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["workspace", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "error:" in err and "usage:" in err
