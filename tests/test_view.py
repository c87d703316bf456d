"""``torso view``: the page of a trajectory file is written, self-contained, within its size budget,
shows the file's own numbers, and draws and animates in a real headless browser (slow tier)."""
import csv
import io
import json
import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from torso_planner.cli.main import main
from torso_planner.model.load import Load
from torso_planner.view import write_view
from torso_planner.view.frames import FRAME_RATE_HZ
from torso_planner.view.series import envelope
from torso_planner.view.source import load_source
from torso_planner.workspace.workspace import Workspace

GOLDEN = Path(__file__).parent / "golden" / "expected"
IN_BIN = GOLDEN / "lift-scene-in-bin" / "trajectory.csv"
PLACE = GOLDEN / "lift-place-table" / "trajectory.csv"
PLAN = GOLDEN / "plan-move" / "trajectory.csv"
FLOOR = GOLDEN / "lift-empty" / "trajectory.csv"
EXECUTED = GOLDEN / "execute-robust" / "executed.csv"
MAX_PAGE_BYTES = 3_000_000
"""The page budget of a 4 s lift."""


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _data(html: str) -> dict:
    m = re.search(r'<script id="view-data" type="application/json">(.*?)</script>', html, re.S)
    return json.loads(m.group(1))


@pytest.fixture(scope="module")
def bin_page(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "in-bin.html"
    t = time.perf_counter()
    write_view(IN_BIN, out)
    print(f"in-bin lift page: {out.stat().st_size / 1e6:.2f} MB written in {time.perf_counter() - t:.3f} s")
    return out


def test_the_page_is_self_contained_and_within_the_size_budget(bin_page):
    html = bin_page.read_text(encoding="utf-8")
    size = bin_page.stat().st_size
    assert size <= MAX_PAGE_BYTES, f"{size} bytes"
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)\s*=", html, re.I), "an external resource"
    assert "http://" not in html and "https://" not in html
    assert html.count('id="view-data"') == 1 and html.count('id="plotly-deflate"') == 1


def test_every_frame_shows_the_files_sample_nearest_its_time(bin_page):
    d = _data(bin_page.read_text(encoding="utf-8"))
    rows = _rows(IN_BIN)
    t = np.array([float(r["t_s"]) for r in rows])
    fr = d["frames"]
    grid = t[0] + np.arange(int((t[-1] - t[0]) * FRAME_RATE_HZ) + 1) / FRAME_RATE_HZ
    nearest = {int(np.argmin(np.abs(t - g))) for g in grid}
    assert nearest <= set(fr["row"]) and len(fr["row"]) <= len(nearest) + 2
    for f in range(0, len(fr["row"]), 17):
        r = rows[fr["row"][f]]
        assert fr["t"][f] == float(r["t_s"]) and fr["payload"][f] == float(r["payload_kg"])
        assert (fr["tau2"][f], fr["tau3"][f]) == (float(r["tau2_nm"]), float(r["tau3_nm"]))
        assert (fr["x"][f], fr["z"][f]) == (float(r["x_m"]), float(r["z_m"]))
        assert d["phases"][fr["phase"][f]] == r["phase"]


def test_the_3d_tcp_is_the_files_tcp_turned_by_q1_above_the_hip(bin_page):
    d = _data(bin_page.read_text(encoding="utf-8"))
    fr, rob = d["frames"], d["robot"]
    hip = np.array(rob["hip"])
    x, z, q1 = np.array(fr["x"]), np.array(fr["z"]), np.array(fr["q"])[:, 0]
    expect = hip + np.column_stack([x * np.cos(q1), x * np.sin(q1), z])
    assert np.abs(np.array(rob["tcp"]) - expect).max() < 1e-4
    held = np.array([p is not None for p in rob["payload"]])
    assert held.any() and not held[0], "the payload is held from the grasp on, not at the start"


def test_the_workspace_panel_agrees_with_the_workspace(bin_page):
    d = _data(bin_page.read_text(encoding="utf-8"))
    src = load_source(IN_BIN)
    g = d["sag"]
    xs, zs = np.array(g["xs"]), np.array(g["zs"])
    rng = np.random.default_rng(0)
    for n, kg in enumerate(g["levels"]):
        ws = Workspace(src.torso, Load.carried(src.torso, kg), src.tau_limits_nm, src.margins)
        clear = np.array(g["clear"][n])
        i, j = rng.integers(0, len(zs), 300), rng.integers(0, len(xs), 300)
        far = np.abs(clear[i, j]) >= 2          # off the boundary by more than the rounding
        truth = ws.valid_reference(np.column_stack([xs[j], zs[i]]))
        assert np.array_equal(truth[far], clear[i, j][far] > 0)
    fr = d["frames"]
    f = len(fr["t"]) // 2
    kg = fr["payload"][f]
    ws = Workspace(src.torso, Load.carried(src.torso, kg), src.tau_limits_nm, src.margins)
    p = np.array([fr["x"][f], fr["z"][f]])
    assert d["binding_names"][fr["binding"][f]] == ws.binding(p)
    assert fr["clearance_mm"][f] == pytest.approx(1000.0 * ws.clearance(p), abs=0.051)


def test_the_smallest_torque_margin_is_the_files(tmp_path):
    out = write_view(PLACE, tmp_path / "place.html")
    html = out.read_text(encoding="utf-8")
    d = _data(html)
    rows = _rows(PLACE)
    lims = json.loads(PLACE.with_suffix(".json").read_text())["tau_limits_nm"]
    best = min((min(hi - float(r[c]), float(r[c]) - lo), k, c)
               for k, r in enumerate(rows) for c, (lo, hi) in zip(("tau2_nm", "tau3_nm"), lims))
    m = re.search(r'id="jump-margin" data-frame="(\d+)">([-\d.]+) N m', html)
    assert m and float(m.group(2)) == pytest.approx(best[0], abs=0.006)
    assert d["frames"]["row"][int(m.group(1))] == best[1]
    fr = d["frames"]
    at = [fr["object_at"][f] for f in range(len(fr["t"])) if d["phases"][fr["phase"][f]] == "return"]
    assert at and set(at) == {2}, "after the release the object stands on its place target"
    print(f"place-table pick and place page: {out.stat().st_size / 1e6:.2f} MB")


@pytest.mark.parametrize("path", [PLAN, FLOOR, EXECUTED], ids=["plan-move", "lift-empty", "executed"])
def test_other_files_get_a_page(path, tmp_path):
    out = write_view(path, tmp_path / "v.html")
    assert out.stat().st_size <= MAX_PAGE_BYTES
    assert _data(out.read_text(encoding="utf-8"))["frames"]["row"][0] == 0


def test_the_curves_keep_every_extreme():
    v = np.random.default_rng(1).normal(size=10_007)
    keep = envelope(v, 500)
    assert len(keep) <= 502 and keep[0] == 0 and keep[-1] == len(v) - 1
    assert v[keep].min() == v.min() and v[keep].max() == v.max()
    assert np.array_equal(envelope(v[:300], 500), np.arange(300))


def test_cli_writes_the_page_and_exits_0(tmp_path, capsys):
    out = tmp_path / "sub" / "view.html"
    assert main(["view", str(IN_BIN), "--out", str(out), "--executed", str(EXECUTED)]) == 0
    assert out.is_file() and f"wrote {out}" in capsys.readouterr().out
    assert _data(out.read_text(encoding="utf-8"))["executed"] is not None


@pytest.mark.parametrize("case, words", [
    ("missing", "no such file"), ("directory-out", "is a directory"), ("not-csv", "missing column"),
    ("bad-executed", "no such file"), ("out-is-input", "the trajectory file"), ("bad-cell", "not a number"),
])
def test_bad_input_is_exit_2_with_one_line(case, words, tmp_path, capsys):
    traj = tmp_path / "trajectory.csv"
    shutil.copy(IN_BIN, traj)
    shutil.copy(IN_BIN.with_suffix(".json"), traj.with_suffix(".json"))
    page = ["--out", str(tmp_path / "v.html")]
    args = {"missing": [str(tmp_path / "nope.csv"), *page], "directory-out": [str(traj), "--out", str(tmp_path)],
            "not-csv": [str(traj.with_suffix(".json")), *page],
            "bad-executed": [str(traj), "--executed", str(tmp_path / "nope.csv"), *page],
            "out-is-input": [str(traj), "--out", str(traj)], "bad-cell": [str(traj), *page]}[case]
    if case == "bad-cell":
        lines = traj.read_text().splitlines()
        lines[5] = lines[5].rsplit(",", 1)[0] + ",x"
        traj.write_text("\n".join(lines) + "\n")
    assert main(["view", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("torso view: error:") and words in err[0], err
    assert traj.stat().st_size > 0


# ---------------------------------------------------------------- in a real browser (slow tier)

def _browser():
    """A headless Chromium driven by selenium, or skip (printing why) when none can be found."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install selenium)")
    from selenium.webdriver.chrome.service import Service   # selenium is optional: the dev extra
    binary = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    driver = shutil.which("chromedriver")
    if binary is None or driver is None:
        reason = "no chromium/chromedriver on PATH (bash .ci/browser_setup installs them)"
        print(reason)
        pytest.skip(reason)
    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1100",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"):
        opts.add_argument(a)
    opts.binary_location = binary
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver), options=opts)


def _wait(drv, cond: str, timeout_s: float = 90.0):
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        v = drv.execute_script(f"return {cond};")
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {cond}: {drv.execute_script('return window.viewState || null;')}")


def _slide_to(drv, frame: int) -> None:
    n = drv.execute_script("return window.viewState.rendered;")
    drv.execute_script("const s = document.getElementById('slider'); s.value = String(arguments[0]); "
                       "s.dispatchEvent(new Event('input'));", frame)
    _wait(drv, f"window.viewState.rendered > {n} && window.viewState.frame === {frame}")
    time.sleep(0.5)                                     # WebGL draws on the next animation frames


def _shot(drv) -> np.ndarray:
    png = drv.find_element("id", "view3d").screenshot_as_png
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _readout_matches(drv, rows):
    ro = drv.execute_script("return Object.assign({}, document.getElementById('readout').dataset);")
    r = rows[int(ro["row"])]
    for key, col in (("t", "t_s"), ("tau2", "tau2_nm"), ("tau3", "tau3_nm"), ("payload", "payload_kg"),
                     ("x", "x_m"), ("z", "z_m")):
        assert float(ro[key]) == float(r[col]), (key, ro[key], r[col])
    assert ro["phase"] == r["phase"]
    text = {k: drv.find_element("id", f"ro-{k}").text for k in ("t", "tau2", "tau3", "payload")}
    assert text["t"] == f"{float(r['t_s']):.3f}" and text["tau2"] == f"{float(r['tau2_nm']):.3f}"
    assert text["tau3"] == f"{float(r['tau3_nm']):.3f}" and text["payload"] == f"{float(r['payload_kg']):.3f}"
    return int(ro["row"])


def _no_console_errors(drv):
    errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors


def test_the_page_draws_in_a_headless_browser_and_the_slider_drives_it(bin_page):
    drv = _browser()
    try:
        drv.get(bin_page.resolve().as_uri())
        _wait(drv, "window.viewState && window.viewState.ready")
        rows = _rows(IN_BIN)
        assert _readout_matches(drv, rows) == 0
        a = _shot(drv)
        n = drv.execute_script("return Number(document.getElementById('slider').max);")
        _slide_to(drv, n // 2)
        row = _readout_matches(drv, rows)
        assert row == _data(bin_page.read_text(encoding="utf-8"))["frames"]["row"][n // 2] > 0
        b = _shot(drv)
        changed = (np.abs(a - b).sum(axis=2) > 30).mean()
        assert changed > 0.002, f"only {changed:.4%} of the 3-D panel's pixels changed"
        drv.execute_script("document.getElementById('speed').value = '4';")
        drv.find_element("id", "play").click()
        _wait(drv, "window.viewState.playing === false && window.viewState.frame === "
                   "Number(document.getElementById('slider').max)", timeout_s=120.0)
        _no_console_errors(drv)
    finally:
        drv.quit()


def test_a_pick_and_place_page_jumps_to_the_smallest_torque_margin(tmp_path):
    page = write_view(PLACE, tmp_path / "place.html")
    drv = _browser()
    try:
        drv.get(page.resolve().as_uri())
        _wait(drv, "window.viewState && window.viewState.ready")
        link = drv.find_element("id", "jump-margin")
        frame = int(link.get_attribute("data-frame"))
        n = drv.execute_script("return window.viewState.rendered;")
        link.click()
        _wait(drv, f"window.viewState.rendered > {n} && window.viewState.frame === {frame}")
        rows = _rows(PLACE)
        row = _readout_matches(drv, rows)
        lims = json.loads(PLACE.with_suffix(".json").read_text())["tau_limits_nm"]
        r = rows[row]
        m = min(min(hi - float(r[c]), float(r[c]) - lo) for c, (lo, hi) in zip(("tau2_nm", "tau3_nm"), lims))
        assert link.text.startswith(f"{m:.2f} N m") and math.isfinite(m)
        _no_console_errors(drv)
    finally:
        drv.quit()
