"""The page's script: meshes of the solids, the three plotly panels and the time slider that drives them.

It reads the page's JSON (``<script id="view-data">``, written by ``torso_planner.view.page``) and
draws with plotly.js (``window.Plotly``). Frame f shows the file's sample ``frames.row[f]``; the
element ``#readout`` carries that sample's numbers as ``data-*`` attributes (t, tau2, tau3,
payload, x, z: the file's values exactly) and as text. ``window.viewState`` = {ready, frame,
rendered} tells a test when the page has drawn a frame.
"""

MESHES = r"""
const V3 = {
  sub: (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
  cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
  unit: (a) => { const n = Math.hypot(a[0], a[1], a[2]); return n > 1e-12 ? [a[0] / n, a[1] / n, a[2] / n] : [0, 0, 1]; },
};
function faces(quads) {
  const i = [], j = [], k = [];
  for (const [a, b, c, d] of quads) { i.push(a, a); j.push(b, c); k.push(c, d); }
  return {i, j, k};
}
const BOX_IJK = faces([[0, 2, 6, 4], [1, 3, 7, 5], [0, 1, 5, 4], [2, 3, 7, 6], [0, 1, 3, 2], [4, 5, 7, 6]]);
function boxMesh(c, h, yawRad) {
  const ca = Math.cos(yawRad), sa = Math.sin(yawRad), x = [], y = [], z = [];
  for (let v = 0; v < 8; v++) {
    const f = (v & 1 ? 1 : -1) * h[0], l = (v & 2 ? 1 : -1) * h[1], u = (v & 4 ? 1 : -1) * h[2];
    x.push(c[0] + f * ca - l * sa); y.push(c[1] + f * sa + l * ca); z.push(c[2] + u);
  }
  return {x, y, z};
}
const CAP_S = 16, CAP_H = 4, CAP_R = 2 * (CAP_H + 1);
function ringFaces(rings, around) {
  const q = [];
  for (let r = 0; r + 1 < rings; r++) for (let j = 0; j < around; j++) {
    const a = r * around + j, b = r * around + (j + 1) % around;
    q.push([a, b, b + around, a + around]);
  }
  return q;
}
const CAP_IJK = faces(ringFaces(CAP_R, CAP_S));
function capsuleMesh(a, b, r) {
  const w = V3.unit(V3.sub(b, a));
  const u = V3.unit(V3.cross(w, Math.abs(w[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0])), v = V3.cross(w, u);
  const x = [], y = [], z = [];
  for (let ring = 0; ring < CAP_R; ring++) {
    const end = ring <= CAP_H ? a : b;
    const phi = ring <= CAP_H ? -Math.PI / 2 + ring * Math.PI / 2 / CAP_H : (ring - CAP_H - 1) * Math.PI / 2 / CAP_H;
    for (let j = 0; j < CAP_S; j++) {
      const th = 2 * Math.PI * j / CAP_S, cr = Math.cos(phi) * r, sr = Math.sin(phi) * r;
      const d = [0, 1, 2].map((m) => cr * (Math.cos(th) * u[m] + Math.sin(th) * v[m]) + sr * w[m]);
      x.push(end[0] + d[0]); y.push(end[1] + d[1]); z.push(end[2] + d[2]);
    }
  }
  return {x, y, z};
}
const CYL_S = 24;
const CYL_IJK = (() => {
  const q = ringFaces(2, CYL_S), t = faces(q), lo = 2 * CYL_S, hi = lo + 1;
  for (let j = 0; j < CYL_S; j++) {
    const n = (j + 1) % CYL_S;
    t.i.push(lo, hi); t.j.push(n, CYL_S + j); t.k.push(j, CYL_S + n);
  }
  return t;
})();
function cylinderMesh(c, r, halfHeight) {
  const x = [], y = [], z = [];
  for (const dz of [-halfHeight, halfHeight]) for (let j = 0; j < CYL_S; j++) {
    const th = 2 * Math.PI * j / CYL_S;
    x.push(c[0] + r * Math.cos(th)); y.push(c[1] + r * Math.sin(th)); z.push(c[2] + dz);
  }
  x.push(c[0], c[0]); y.push(c[1], c[1]); z.push(c[2] - halfHeight, c[2] + halfHeight);
  return {x, y, z};
}
function merged(meshes) {
  const out = {x: [], y: [], z: [], i: [], j: [], k: [], text: []};
  for (const m of meshes) {
    const o = out.x.length;
    out.x.push(...m.x); out.y.push(...m.y); out.z.push(...m.z);
    out.i.push(...m.ijk.i.map((n) => n + o)); out.j.push(...m.ijk.j.map((n) => n + o));
    out.k.push(...m.ijk.k.map((n) => n + o)); out.text.push(...m.x.map(() => m.name));
  }
  return out;
}
"""

PANELS = r"""
const D = JSON.parse(document.getElementById("view-data").textContent);
const FR = D.frames, NF = FR.t.length, R = D.robot, S = D.scene;
const T3 = {}, TS = {};
const mesh = (name, m, ijk, color, extra) => Object.assign(
  {type: "mesh3d", name, x: m.x, y: m.y, z: m.z, i: ijk.i, j: ijk.j, k: ijk.k, color, flatshading: true,
   hoverinfo: "name", showlegend: false}, extra || {});
function add(list, key, trace) { T3[key] = list.length; list.push(trace); }
function robotMeshes(f) {
  const p = R.payload[f], oa = FR.object_at[f];
  const obj = S.object && (oa === 0 || oa === 2) ? boxMesh(oa === 0 ? S.object.c : S.target, S.object.h, S.object.yaw) : null;
  return {l2: capsuleMesh(R.hip, R.elbow[f], R.radii[0]), l3: capsuleMesh(R.elbow[f], R.tcp[f], R.radii[1]),
          chest: boxMesh(R.chest[f], R.chest_half, R.yaw[f]), payload: p ? boxMesh(p, R.payload_half, R.yaw[f]) : null,
          object: obj};
}
const DYNAMIC = ["l2", "l3", "chest", "payload", "object"];
function view3d() {
  const tr = [], b = S.bounds, m0 = robotMeshes(0);
  add(tr, "floor", mesh("floor", {x: [b[0], b[1], b[1], b[0]], y: [b[2], b[2], b[3], b[3]], z: [0, 0, 0, 0]},
                        {i: [0, 0], j: [1, 2], k: [2, 3]}, "#d9d9d9", {hoverinfo: "skip"}));
  const solids = S.boxes.map((s) => ({name: s.name, ijk: BOX_IJK, ...boxMesh(s.c, s.h, s.yaw)}))
    .concat(S.cylinders.map((s) => ({name: s.name, ijk: CYL_IJK, ...cylinderMesh(s.c, s.r, s.hh)})));
  if (solids.length) {
    const m = merged(solids);
    add(tr, "solids", mesh("obstacles", m, m, "#c49a6c", {text: m.text, hoverinfo: "text", opacity: 0.9}));
  }
  const colors = {l2: "#4a6fa5", l3: "#4a6fa5", chest: "#7f8fa6", payload: "#e0a030", object: "#e0a030"};
  for (const key of DYNAMIC) {
    const m = m0[key] || boxMesh([0, 0, 0], [0, 0, 0], 0);
    add(tr, key, mesh(key, m, key[0] === "l" ? CAP_IJK : BOX_IJK, colors[key],
                     {visible: !!m0[key], opacity: key === "chest" ? 0.55 : 1}));
  }
  for (const p of D.path3d) tr.push({type: "scatter3d", mode: "lines", name: p.name, x: p.x, y: p.y, z: p.z,
                                     line: {color: p.color, width: 5}, legendgroup: p.name});
  if (D.executed) tr.push({type: "scatter3d", mode: "lines", name: "executed", x: D.executed.tcp3d.x,
                           y: D.executed.tcp3d.y, z: D.executed.tcp3d.z, line: {color: "#111", width: 2, dash: "dash"}});
  const r = [[b[0], b[1]], [b[2], b[3]], [0, b[4]]], span = r.map((v) => v[1] - v[0]), big = Math.max(...span);
  const axis = (k, t) => ({range: r[k], title: {text: t}, autorange: false});
  return Plotly.newPlot("view3d", tr, {
    margin: {l: 0, r: 0, t: 24, b: 0}, title: {text: "robot and scene (base frame, m)", font: {size: 13}},
    legend: {x: 0, y: 1, font: {size: 10}}, uirevision: "keep",
    scene: {xaxis: axis(0, "x"), yaxis: axis(1, "y"), zaxis: axis(2, "z"), aspectmode: "manual",
            aspectratio: {x: span[0] / big * 1.6, y: span[1] / big * 1.6, z: span[2] / big * 1.6},
            camera: {eye: {x: 1.3, y: -1.6, z: 0.9}}}}, {responsive: true, displaylogo: false});
}
function sagittal() {
  const G = D.sag, tr = [];
  G.levels.forEach((kg, n) => tr.push({type: "contour", x: G.xs, y: G.zs, z: G.clear[n], name: `workspace ${kg} kg`,
    contours: {type: "constraint", operation: "<", value: 0}, fillcolor: "rgba(70,170,90,0.25)",
    line: {color: "#2e8b57", width: 2}, visible: n === FR.level[0], showlegend: false,
    hovertemplate: "x %{x:.3f} m, z %{y:.3f} m<br>clearance %{z} mm<extra></extra>"}));
  TS.arcs = tr.length;
  tr.push({type: "scatter", mode: "lines", name: "Table II arcs", x: G.arcs.x, y: G.arcs.z,
           line: {color: "#888", width: 1}, hoverinfo: "skip"});
  for (const p of G.path) tr.push({type: "scatter", mode: "lines", name: p.name, x: p.x, y: p.z,
                                   line: {color: p.color, width: 3}, legendgroup: p.name, showlegend: false});
  if (D.executed) tr.push({type: "scatter", mode: "lines", name: "executed", x: D.executed.xz.x, y: D.executed.xz.z,
                           line: {color: "#111", width: 1, dash: "dash"}});
  TS.tcp = tr.length;
  tr.push({type: "scatter", mode: "markers", name: "TCP", x: [FR.x[0]], y: [FR.z[0]],
           marker: {size: 11, color: "#d62728", line: {color: "#fff", width: 1}}});
  return Plotly.newPlot("sagittal", tr, {
    margin: {l: 50, r: 10, t: 24, b: 40}, title: {text: "sagittal plane: workspace of the load carried", font: {size: 13}},
    xaxis: {title: {text: "x [m]"}}, yaxis: {title: {text: "z [m]"}, scaleanchor: "x"}, showlegend: false},
    {responsive: true, displaylogo: false});
}
function series() {
  const P = D.series, tr = [], t0 = FR.t[0], t1 = FR.t[NF - 1];
  const line = (c, row, name, color, dash, width) => tr.push({type: "scatter", mode: "lines", x: c.t, y: c.v, name,
    xaxis: row === 1 ? "x" : "x" + row, yaxis: row === 1 ? "y" : "y" + row, line: {color, dash, width: width || 1.5}});
  const limit = (v, row, name, color) => line({t: [t0, t1], v: [v, v]}, row, name, color, "dash", 1);
  line(P.tau2, 1, "tau2", "#1f77b4"); line(P.tau3, 2, "tau3", "#ff7f0e");
  P.tau_limits_nm[0].forEach((v) => limit(v, 1, "tau2 limit", "#c00"));
  P.tau_limits_nm[1].forEach((v) => limit(v, 2, "tau3 limit", "#c00"));
  if (D.executed) { line(D.executed.tau2, 1, "tau2 applied", "#555", "dot"); line(D.executed.tau3, 2, "tau3 applied", "#555", "dot"); }
  const jc = ["#2ca02c", "#1f77b4", "#ff7f0e"];
  [1, 2, 3].forEach((j) => { line(P["dq" + j], 3, "dq" + j, jc[j - 1]); const s = P.speed_limits_deg_s[j - 1];
                             limit(s, 3, `dq${j} limit`, jc[j - 1]); limit(-s, 3, `dq${j} limit`, jc[j - 1]); });
  line(P.rate2, 4, "d tau2/dt", "#1f77b4"); line(P.rate3, 4, "d tau3/dt", "#ff7f0e");
  if (P.torque_rate_limit_nm_s !== null) [1, -1].forEach((s) => limit(s * P.torque_rate_limit_nm_s, 4, "rate limit", "#c00"));
  const lay = {margin: {l: 60, r: 10, t: 10, b: 36}, showlegend: false, grid: {rows: 4, columns: 1, pattern: "independent"},
    shapes: [{type: "line", xref: "x", yref: "paper", x0: t0, x1: t0, y0: 0, y1: 1, line: {color: "#d62728", width: 2}}]};
  ["tau2 [N m]", "tau3 [N m]", "speed [deg/s]", "dtau/dt [N m/s]"].forEach((t, n) => {
    lay[n ? "yaxis" + (n + 1) : "yaxis"] = {title: {text: t, font: {size: 11}}};
    lay[n ? "xaxis" + (n + 1) : "xaxis"] = Object.assign(n ? {matches: "x"} : {}, n === 3 ? {title: {text: "t [s]"}} : {});
  });
  return Plotly.newPlot("series", tr, lay, {responsive: true, displaylogo: false});
}
"""

CONTROLS = r"""
const slider = document.getElementById("slider"), readout = document.getElementById("readout");
const state = window.viewState = {ready: false, frame: 0, rendered: 0, playing: false, simT: FR.t[0]};
let shownLevel = FR.level[0];
function frameAt(t) {
  let lo = 0, hi = NF - 1;
  while (lo < hi) { const m = (lo + hi + 1) >> 1; if (FR.t[m] <= t + 1e-12) lo = m; else hi = m - 1; }
  return lo;
}
function showReadout(f) {
  const v = {row: FR.row[f], t: FR.t[f], phase: D.phases[FR.phase[f]], payload: FR.payload[f], tau2: FR.tau2[f],
             tau3: FR.tau3[f], x: FR.x[f], z: FR.z[f], binding: D.binding_names[FR.binding[f]],
             clearance_mm: FR.clearance_mm[f], level: D.sag.levels[FR.level[f]]};
  for (const [k, val] of Object.entries(v)) readout.dataset[k] = String(val);
  const deg = (r) => (r * 180 / Math.PI).toFixed(1);
  readout.innerHTML = `<b>t</b> <span id="ro-t">${v.t.toFixed(3)}</span> s &nbsp; <b>phase</b> ${v.phase} &nbsp; ` +
    `<b>payload</b> <span id="ro-payload">${v.payload.toFixed(3)}</span> kg<br>` +
    `<b>tau2</b> <span id="ro-tau2">${v.tau2.toFixed(3)}</span> N m &nbsp; <b>tau3</b> <span id="ro-tau3">${v.tau3.toFixed(3)}</span> N m<br>` +
    `<b>TCP</b> x ${v.x.toFixed(4)} m, z ${v.z.toFixed(4)} m &nbsp; q1 ${deg(FR.q[f][0])}, q2 ${deg(FR.q[f][1])}, ` +
    `q3 ${deg(FR.q[f][2])} deg<br><b>workspace</b> of ${v.level} kg: binding <b>${v.binding}</b>, ` +
    `clearance ${v.clearance_mm.toFixed(1)} mm &nbsp; <span class="muted">(sample ${v.row})</span>`;
  document.getElementById("time").textContent = `${v.t.toFixed(3)} s`;
}
function render(f) {
  f = Math.max(0, Math.min(NF - 1, f | 0));
  state.frame = f; slider.value = String(f); showReadout(f);
  const m = robotMeshes(f), x = [], y = [], z = [], vis = [], idx = [];
  for (const key of DYNAMIC) {
    const g = m[key] || boxMesh([0, 0, 0], [0, 0, 0], 0);
    x.push(g.x); y.push(g.y); z.push(g.z); vis.push(!!m[key]); idx.push(T3[key]);
  }
  const jobs = [Plotly.restyle("view3d", {x, y, z, visible: vis}, idx),
                Plotly.restyle("sagittal", {x: [[FR.x[f]]], y: [[FR.z[f]]]}, [TS.tcp]),
                Plotly.relayout("series", {"shapes[0].x0": FR.t[f], "shapes[0].x1": FR.t[f]})];
  if (FR.level[f] !== shownLevel) {
    const lv = FR.level[f];
    jobs.push(Plotly.restyle("sagittal", {visible: D.sag.levels.map((_, n) => n === lv)}, D.sag.levels.map((_, n) => n)));
    shownLevel = lv;
  }
  return Promise.all(jobs).then(() => { state.rendered += 1; });
}
function jump(f) { state.simT = FR.t[f]; return render(f); }
function tick(now) {
  if (!state.playing) return;
  const dt = state.last === undefined ? 0 : (now - state.last) / 1000;
  state.last = now;
  state.simT += dt * Number(document.getElementById("speed").value);
  if (state.simT >= FR.t[NF - 1]) { state.simT = FR.t[NF - 1]; setPlaying(false); }
  const f = frameAt(state.simT);
  (f !== state.frame ? render(f) : Promise.resolve()).then(() => { if (state.playing) requestAnimationFrame(tick); });
}
function setPlaying(on) {
  if (on && state.frame >= NF - 1) jump(0);
  state.playing = on; state.last = undefined;
  document.getElementById("play").textContent = on ? "pause" : "play";
  if (on) requestAnimationFrame(tick);
}
slider.max = String(NF - 1);
slider.addEventListener("input", () => { setPlaying(false); jump(Number(slider.value)); });
document.getElementById("play").addEventListener("click", () => setPlaying(!state.playing));
for (const a of document.querySelectorAll(".jump")) a.addEventListener("click", (e) => {
  e.preventDefault(); setPlaying(false); jump(Number(a.dataset.frame)); });
Promise.all([view3d(), sagittal(), series()]).then(() => {
  document.getElementById("series").on("plotly_click", (e) => { setPlaying(false); jump(frameAt(e.points[0].x)); });
  return render(0);
}).then(() => { state.ready = true; });
"""

LOADER = r"""
async function loadPlotly() {
  const b64 = document.getElementById("plotly-deflate").textContent.trim();
  const bin = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
  const text = await new Response(new Blob([bin]).stream().pipeThrough(new DecompressionStream("deflate"))).text();
  const s = document.createElement("script");
  s.textContent = text;
  document.head.appendChild(s);
}
"""

SCRIPT = LOADER + MESHES + "loadPlotly().then(() => {\n" + PANELS + CONTROLS + "}).catch((e) => { " \
    "document.getElementById('readout').textContent = 'the page could not draw: ' + e; throw e; });\n"
"""The whole script: plotly.js is inflated from the page (``loader``), then the panels are drawn."""
