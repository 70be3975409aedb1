"""The HTML, CSS and script of the viewer page (`flock_env.viewer` fills the placeholders).

Placeholders: __TITLE__ (escaped text), __META__ (JSON: frames, events, gamma,
the index of the packed arrays, ...), __DATA__ (base64 of the gzip of the
float32 arrays) and __PLOTLY__ (base64 of the gzip of plotly.min.js).

The script exposes `window.flockViewer` = {ready, frame, flock, setFrame(i),
setFlock(b), setColour(key)} so that a test (tests/test_viewer_browser.py) can
wait for the page and check what it draws.
"""

# ruff: noqa: E501  (the lines below are JavaScript and HTML inside one string)

PAGE_TEMPLATE = r"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>__TITLE__ - flock-opt viewer</title>
<style>
  body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
         color: #1d2330; background: #fafbfc; }
  header { padding: 10px 16px 6px 16px; background: #eef1f6; border-bottom: 1px solid #d6dbe4; }
  h1 { font-size: 18px; margin: 0 0 4px 0; }
  #headline { font-size: 13px; line-height: 1.5; }
  #headline b { font-weight: 600; }
  #controls { padding: 6px 16px; font-size: 13px; border-bottom: 1px solid #e3e6ec; }
  #controls .row { display: flex; align-items: center; gap: 14px; padding: 3px 0; flex-wrap: wrap; }
  #slider { flex: 1 1 300px; min-width: 200px; }
  #play { width: 84px; font-size: 13px; padding: 3px 6px; }
  #time { font-variant-numeric: tabular-nums; min-width: 330px; }
  #main { display: flex; gap: 8px; padding: 8px 16px; }
  #view3d { flex: 3 1 0; height: 600px; min-width: 420px; background: #fff;
           border: 1px solid #e3e6ec; }
  #side { flex: 2 1 0; min-width: 320px; display: flex; flex-direction: column; gap: 8px; }
  #timeline { height: 420px; background: #fff; border: 1px solid #e3e6ec; }
  #events { font-size: 12px; max-height: 250px; overflow-y: auto; background: #fff;
            border: 1px solid #e3e6ec; padding: 6px 8px; }
  #events button { font-size: 12px; margin: 1px 0; text-align: left; border: none;
                   background: none; cursor: pointer; color: #234; padding: 1px 2px; }
  #events button:hover { background: #eef1f6; }
  .coll { color: #c62828; } .brk { color: #e08000; }
  footer { font-size: 11px; color: #667; padding: 4px 16px 12px 16px; }
  #error { color: #b00020; font-weight: 600; padding: 8px 16px; }
</style>
</head>
<body>
<header>
  <h1 id="title">__TITLE__ <span style="font-weight:400;color:#667;font-size:14px">flock-opt episode viewer</span></h1>
  <div id="headline">loading ...</div>
</header>
<div id="controls">
  <div class="row">
    <button id="play" type="button" title="play / pause (space)">&#9654; play</button>
    <input id="slider" type="range" min="0" max="0" step="1" value="0"
           title="time (left/right arrow keys step)">
    <span id="time">t = 0.00 s</span>
  </div>
  <div class="row">
    <label>flock <select id="flock"></select></label>
    <label>colour <select id="colour"></select></label>
    <label title="fit the box to the flock at this time instead of the whole episode"><input id="zoom" type="checkbox"> zoom</label>
    <label>&gamma;<sub>t</sub>(n) on the timeline: n = <select id="rank"></select></label>
  </div>
</div>
<div id="error"></div>
<div id="main">
  <div id="view3d"></div>
  <div id="side">
    <div id="timeline"></div>
    <div id="events"></div>
  </div>
</div>
<footer id="footer"></footer>
<script id="meta" type="application/json">__META__</script>
<script id="data" type="text/plain">__DATA__</script>
<script id="plotly-gz" type="text/plain">__PLOTLY__</script>
<script>
"use strict";
(async function main() {
  const $ = (id) => document.getElementById(id);
  const META = JSON.parse($("meta").textContent);
  window.flockViewer = { ready: false };

  async function inflate(id) {
    // base64 -> gzip -> bytes, with the browser's own DecompressionStream (no network).
    const text = atob($(id).textContent.trim());
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return await new Response(stream).arrayBuffer();
  }
  if (typeof DecompressionStream === "undefined") {
    $("error").textContent = "This browser has no DecompressionStream (it needs Chrome 80+, " +
      "Firefox 113+ or Safari 16.4+).";
    return;
  }
  const T0 = performance.now();
  const lib = await inflate("plotly-gz");
  const T1 = performance.now();
  const tag = document.createElement("script");
  tag.textContent = new TextDecoder().decode(lib);
  document.head.appendChild(tag);
  const T2 = performance.now();
  const BUF = new Float32Array(await inflate("data"));

  const FR = META.frame_rate, FRAMES = META.frames, NF = FRAMES.length;
  const DRAWN = META.drawn, ND = DRAWN.length, K = META.K;
  let HW = META.flocks[0].half_width;
  const TIMES = FRAMES.map((f) => f / FR);
  const STIMES = META.sample_frames.map((f) => f / FR);
  const TMAX = Math.max(TIMES[NF - 1], META.sample_every / FR);
  const POS = new Map(DRAWN.map((a, i) => [a, i]));
  const state = { flock: 0, frame: 0, colour: "dn", zoom: false, n: META.n_max > 1 ? META.n_max : 1,
                  playing: false, timer: null };
  if (META.rank > 1) state.n = META.rank;

  function arr(b, name) {
    const [o, n] = META.index[META.flocks[b].arrays[name]];
    return BUF.subarray(o, o + n);
  }
  const fmt = (v, d = 3) => (v === null || v === undefined) ? "n/a" : Number(v).toFixed(d);

  // ------------------------------------------------------------------ controls
  $("slider").max = String(NF - 1);
  META.flocks.forEach((f, b) => {
    const o = document.createElement("option");
    o.value = String(b);
    o.textContent = `${b}` + (f.seed === null ? "" : ` (seed ${f.seed})`);
    $("flock").appendChild(o);
  });
  const COLOURS = [["speed", "speed (m/s)"],
                   ["dn", `distance to neighbour n = ${META.rank} (m)`]];
  for (let k = 0; k < K; k++) {
    COLOURS.push([`J${k}`, `J${k + 1} ${META.weight_names[k]}` +
                  (META.per_agent ? " (per agent)" : " (shared)")]);
  }
  for (const [key, label] of COLOURS) {
    const o = document.createElement("option");
    o.value = key; o.textContent = label;
    $("colour").appendChild(o);
  }
  for (let n = 1; n <= META.n_max; n++) {
    const o = document.createElement("option");
    o.value = String(n); o.textContent = String(n);
    $("rank").appendChild(o);
  }
  $("rank").value = String(state.n);
  $("colour").value = state.colour;

  // ------------------------------------------------------------------ header
  function header() {
    const f = META.flocks[state.flock], h = f.headline;
    const names = META.weight_names;
    let J;
    if (META.steps === 0) {
      J = "J: no step yet";
    } else if (f.J0) {
      J = "J = (" + f.J0.map((v) => fmt(v, 3)).join(", ") + ") <span style='color:#667'>(" +
          names.join(", ") + ")</span>";
    } else {
      J = "J per agent (colour the agents by J<sub>k</sub> to see it)";
    }
    const env = META.model + " model";
    const seed = f.seed === null ? "not recorded" : f.seed;
    const g1 = fmt(h.gamma[0]), gn = fmt(h.gamma[state.n - 1]);
    const coll = h.collisions === 0 ? "none" :
      `<span class="coll">${h.collisions} interval(s), first at t = ${fmt(h.first_collision_s, 2)} s</span>`;
    const brk = h.breakups === 0 ? "none" :
      `<span class="brk">${h.breakups} interval(s), first at t = ${fmt(h.first_breakup_s, 2)} s</span>`;
    let extra = "";
    const hl = (META.info && META.info.headline) || null;
    if (hl) {
      extra = "<br>the whole run: " + Object.entries(hl).map(([k, v]) =>
        `${k} <b>${typeof v === "number" && !Number.isInteger(v) ? fmt(v, 4) : v}</b>`)
        .join(" &middot; ");
    }
    $("headline").innerHTML =
      `<b>${env}</b> &middot; ${META.n_agents} agents &middot; ${J} &middot; seed <b>${seed}</b>` +
      `<br>this trial: &gamma;(1) = <b>${g1}</b> &middot; &gamma;(${state.n}) = <b>${gn}</b>` +
      ` (mean of ${META.sample_frames.length} samples, ${h.dropped[0]} dropped) &middot; ` +
      `collisions: ${coll} &middot; break-up: ${brk}` + extra;
  }

  // ------------------------------------------------------------------ 3D scene
  function intervalOf(i) {  // index of the interval that leads to recorded frame i
    return Math.max(0, Math.ceil(FRAMES[i] / META.sample_every) - 1);
  }
  function colourValues(b, i) {
    if (state.colour === "speed" || state.colour === "dn") {
      return Array.from(arr(b, state.colour).subarray(i * ND, (i + 1) * ND));
    }
    const k = Number(state.colour.slice(1));
    const J = arr(b, "J"), nJ = META.per_agent ? ND : 1, t = intervalOf(i);
    const out = new Array(ND);
    for (let a = 0; a < ND; a++) out[a] = J[(t * nJ + (nJ === 1 ? 0 : a)) * K + k];
    return out;
  }
  function colourRange(b) {
    if (state.colour === "speed" || state.colour === "dn") return META.flocks[b].range[state.colour];
    const k = Number(state.colour.slice(1)), J = arr(b, "J");
    let lo = Infinity, hi = -Infinity;
    for (let j = k; j < J.length; j += K) { lo = Math.min(lo, J[j]); hi = Math.max(hi, J[j]); }
    if (!(hi > lo)) { lo -= 0.5; hi += 0.5; }
    return [lo, hi];
  }
  function involved(b, i) {  // agents of the events in (previous recorded frame, this frame]
    const lo = i > 0 ? FRAMES[i - 1] : -1, hi = FRAMES[i], out = new Set();
    for (const e of META.events) {
      if (e.flock === b && e.frame > lo && e.frame <= hi) e.agents.forEach((a) => out.add(a));
    }
    return [...out].filter((a) => POS.has(a));
  }
  function boxHalfWidth() {  // the episode's box, or with "zoom" the flock's radius now
    if (!state.zoom) return HW;
    const i = state.frame, Y = arr(state.flock, "Y").subarray(i * ND * 3, (i + 1) * ND * 3);
    let r2 = 0;
    for (let a = 0; a < ND; a++) {
      r2 = Math.max(r2, Y[3 * a] ** 2 + Y[3 * a + 1] ** 2 + Y[3 * a + 2] ** 2);
    }
    return Math.max(1.15 * Math.sqrt(r2), 4 * META.body_length);
  }
  function sceneTraces() {
    const b = state.flock, i = state.frame, BOX = boxHalfWidth();
    const Y = arr(b, "Y").subarray(i * ND * 3, (i + 1) * ND * 3);
    const H = arr(b, "H").subarray(i * ND * 3, (i + 1) * ND * 3);
    const x = new Array(ND), y = new Array(ND), z = new Array(ND);
    const hx = [], hy = [], hz = [], L = 0.5 * META.R0;  // half the separation radius: shorter than the spacing
    for (let a = 0; a < ND; a++) {
      x[a] = Y[3 * a]; y[a] = Y[3 * a + 1]; z[a] = Y[3 * a + 2];
      hx.push(x[a], x[a] + L * H[3 * a], null);
      hy.push(y[a], y[a] + L * H[3 * a + 1], null);
      hz.push(z[a], z[a] + L * H[3 * a + 2], null);
    }
    const [cmin, cmax] = colourRange(b);
    const label = COLOURS.find((c) => c[0] === state.colour)[1];
    const hot = involved(b, i).map((a) => POS.get(a));
    const vh = arr(b, "vhat").subarray(3 * i, 3 * i + 3), W = arr(b, "W").subarray(3 * i, 3 * i + 3);
    const A = 0.85 * BOX;  // long enough to stand out of the flock
    const size = ND > 400 ? 2.5 : 4;
    return [
      { type: "scatter3d", mode: "markers", name: "agents", x, y, z,
        text: DRAWN.map((a) => `agent ${a}`), hoverinfo: "text",
        marker: { size, color: colourValues(b, i), colorscale: "Viridis", cmin, cmax,
                  colorbar: { title: { text: label, side: "right" }, len: 0.55, thickness: 12,
                              x: 0.98 } } },
      { type: "scatter3d", mode: "lines", name: "agent headings", x: hx, y: hy, z: hz,
        hoverinfo: "skip", line: { color: "#556070", width: 2 } },
      { type: "scatter3d", mode: "markers", name: "in a collision / break-up",
        x: hot.map((j) => x[j]), y: hot.map((j) => y[j]), z: hot.map((j) => z[j]),
        text: hot.map((j) => `agent ${DRAWN[j]}`), hoverinfo: "text",
        marker: { size: size + 8, color: "#d50000", symbol: "circle-open",
                  line: { color: "#d50000", width: 2 } } },
      { type: "scatter3d", mode: "lines+markers", name: "flock heading V\u0302",
        x: [0, A * vh[0]], y: [0, A * vh[1]], z: [0, A * vh[2]], hoverinfo: "name",
        line: { color: "#e53935", width: 7 }, marker: { size: [0, 6], color: "#e53935",
        symbol: "diamond" } },
      { type: "scatter3d", mode: "lines", name: `axis W of \u03b3\u209c(${META.rank})`,
        x: [-A * W[0], A * W[0]], y: [-A * W[1], A * W[1]], z: [-A * W[2], A * W[2]],
        hoverinfo: "name", line: { color: "#2e7d32", width: 7, dash: "solid" } },
    ];
  }
  const axis = (t, w) => ({ range: [-w, w], title: { text: t }, autorange: false,
                         backgroundcolor: "#f6f7fa", showbackground: true, zeroline: false });
  const sceneLayout = (w = boxHalfWidth()) => ({
    uirevision: "keep", margin: { l: 0, r: 0, t: 24, b: 0 },
    title: { text: "agents relative to the centre of mass (camera follows it)",
             font: { size: 12 }, x: 0.02, y: 0.985 },
    legend: { x: 0.01, y: 0.95, bgcolor: "rgba(255,255,255,0.7)", font: { size: 11 } },
    scene: { aspectmode: "cube", xaxis: axis("x \u2212 x<sub>c</sub> (m)", w),
             yaxis: axis("y \u2212 y<sub>c</sub> (m)", w), zaxis: axis("z \u2212 z<sub>c</sub> (m)", w),
             camera: { eye: { x: 1.35, y: 1.35, z: 0.85 } } },
  });
  const CONFIG = { responsive: true, displaylogo: false };

  // ------------------------------------------------------------------ timeline
  function timelineTraces() {
    const f = META.flocks[state.flock];
    const ev = META.events.filter((e) => e.flock === state.flock);
    const coll = ev.filter((e) => e.kind === 0), brk = ev.filter((e) => e.kind === 1);
    const traces = [
      { type: "scatter", mode: "lines", name: "\u03b3\u209c(1)", x: STIMES, y: f.gamma[0],
        line: { color: "#1f4e99", width: 1.6 } },
    ];
    if (state.n !== 1) {
      traces.push({ type: "scatter", mode: "lines", name: `\u03b3\u209c(${state.n})`, x: STIMES,
                    y: f.gamma[state.n - 1], line: { color: "#f28e2b", width: 1.6 } });
    }
    traces.push(
      { type: "scatter", mode: "lines", name: "isotropy 1/3", x: [0, TMAX], y: [1 / 3, 1 / 3],
        hoverinfo: "skip", line: { color: "#999", width: 1, dash: "dash" } },
      { type: "scatter", mode: "markers", name: "collision", x: coll.map((e) => e.frame / FR),
        y: coll.map(() => -0.04), text: coll.map((e) => `collision, agents ${e.agents.join(", ")}`),
        hoverinfo: "x+text", marker: { symbol: "x", size: 9, color: "#d50000" } },
      { type: "scatter", mode: "markers", name: "break-up", x: brk.map((e) => e.frame / FR),
        y: brk.map(() => -0.04), text: brk.map((e) => `break-up, ${e.agents.length} agents out`),
        hoverinfo: "x+text", marker: { symbol: "triangle-up", size: 9, color: "#e08000" } });
    return traces;
  }
  function timelineLayout() {
    const t = TIMES[state.frame];
    return {
      margin: { l: 52, r: 12, t: 26, b: 40 },
      title: { text: "anisotropy over time (click to jump)", font: { size: 12 }, x: 0.02 },
      xaxis: { title: { text: "t (s)" }, range: [0, TMAX], zeroline: false },
      yaxis: { title: { text: "\u03b3\u209c(n)" }, range: [-0.09, 1.02], zeroline: false },
      legend: { orientation: "h", y: -0.22, font: { size: 11 } },
      shapes: [{ type: "line", xref: "x", yref: "paper", x0: t, x1: t, y0: 0, y1: 1,
                 line: { color: "#222", width: 1.5 } }],
      uirevision: "keep",
    };
  }

  // ------------------------------------------------------------------ events list
  function eventsList() {
    const ev = META.events.filter((e) => e.flock === state.flock);
    const box = $("events");
    box.innerHTML = "";
    const head = document.createElement("div");
    head.innerHTML = ev.length === 0 ? "<b>events:</b> no collision or break-up in this flock" :
      `<b>events</b> (${ev.length}; click to jump):`;
    box.appendChild(head);
    for (const e of ev.slice(0, 200)) {
      const btn = document.createElement("button");
      const kind = e.kind === 0 ? "collision" : "break-up";
      const who = e.agents.length <= 8 ? "agents " + e.agents.join(", ") : `${e.agents.length} agents`;
      btn.innerHTML = `<span class="${e.kind === 0 ? "coll" : "brk"}">${kind}</span> ` +
        `t = ${(e.frame / FR).toFixed(3)} s (frame ${e.frame}): ${who}`;
      btn.onclick = () => setFrame(nearestFrame(e.frame, true));
      box.appendChild(btn); box.appendChild(document.createElement("br"));
    }
    if (ev.length > 200) box.appendChild(document.createTextNode(`... and ${ev.length - 200} more`));
  }
  function nearestFrame(frame, atOrAfter) {
    let best = 0;
    for (let i = 0; i < NF; i++) {
      if (atOrAfter ? FRAMES[i] >= frame : Math.abs(FRAMES[i] - frame) < Math.abs(FRAMES[best] - frame)) {
        if (atOrAfter) return i;
        best = i;
      }
    }
    return atOrAfter ? NF - 1 : best;
  }

  // ------------------------------------------------------------------ drawing
  const SCENE = $("view3d"), TL = $("timeline");
  function drawScene() { return Plotly.react(SCENE, sceneTraces(), sceneLayout(), CONFIG); }
  function drawTimeline() { return Plotly.react(TL, timelineTraces(), timelineLayout(), CONFIG); }
  function label() {  // the time, and gamma of the last sample at or before it
    let text = `t = ${TIMES[state.frame].toFixed(2)} s \u00b7 frame ` +
      `${FRAMES[state.frame]} of ${FRAMES[NF - 1]}`;
    const t = Math.floor(FRAMES[state.frame] / META.sample_every) - 1;
    if (t >= 0) {
      const g = META.flocks[state.flock].gamma;
      text += ` \u00b7 \u03b3\u209c(1) = ${fmt(g[0][t])}`;
      if (state.n !== 1) text += `, \u03b3\u209c(${state.n}) = ${fmt(g[state.n - 1][t])}`;
    }
    $("time").textContent = text;
  }
  async function setFrame(i) {
    state.frame = Math.max(0, Math.min(NF - 1, Math.round(i)));
    $("slider").value = String(state.frame);
    label();
    const t = TIMES[state.frame];
    await Promise.all([drawScene(), Plotly.relayout(TL, { "shapes[0].x0": t, "shapes[0].x1": t })]);
    window.flockViewer.frame = state.frame;
  }
  async function setFlock(b) {
    state.flock = Number(b); $("flock").value = String(b);
    HW = META.flocks[state.flock].half_width;
    header(); eventsList(); label();
    await Promise.all([drawScene(), drawTimeline()]);
    window.flockViewer.flock = state.flock;
  }
  async function setColour(key) { state.colour = key; $("colour").value = key; await drawScene(); }

  const dtRec = NF > 1 ? (FRAMES[1] - FRAMES[0]) / FR : 0.1;
  const STEP = Math.max(1, Math.round(0.04 / dtRec));  // real time, at most 25 draws per second
  function play(on) {
    state.playing = on;
    $("play").innerHTML = on ? "&#10074;&#10074; pause" : "&#9654; play";
    if (state.timer) { clearInterval(state.timer); state.timer = null; }
    if (on) {
      if (state.frame >= NF - 1) setFrame(0);
      state.timer = setInterval(() => {
        if (state.frame >= NF - 1) { play(false); return; }
        setFrame(state.frame + STEP);
      }, STEP * dtRec * 1000);
    }
  }
  $("slider").addEventListener("input", (e) => setFrame(Number(e.target.value)));
  $("play").addEventListener("click", () => play(!state.playing));
  $("flock").addEventListener("change", (e) => setFlock(e.target.value));
  $("colour").addEventListener("change", (e) => setColour(e.target.value));
  $("zoom").addEventListener("change", (e) => { state.zoom = e.target.checked; drawScene(); });
  $("rank").addEventListener("change", (e) => {
    state.n = Number(e.target.value); header(); label(); drawTimeline();
  });
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT") return;
    if (e.key === "ArrowRight") { setFrame(state.frame + 1); e.preventDefault(); }
    if (e.key === "ArrowLeft") { setFrame(state.frame - 1); e.preventDefault(); }
    if (e.key === " ") { play(!state.playing); e.preventDefault(); }
  });

  const every = NF > 1 ? FRAMES[1] - FRAMES[0] : META.sample_every;
  $("footer").textContent =
    `Recorded every ${every} frame(s) (${(every / FR * 1000).toFixed(1)} ms) at ${FR} Hz; ` +
    `gamma sampled every ${META.sample_every} frames, border "${META.border}". ` +
    `Drawn: ${ND} of ${META.n_agents} agents` +
    (META.subsample > 1 ? ` (every k-th agent, k = ${META.subsample}, plus those in events); ` : "; ") +
    `measurements use all agents. Without zoom the box is 1.15 x the flock's largest radius (at most ` +
    `1.1 R_break, R_break = ${META.break_radius.toFixed(2)} m): agents leaving it have broken up. ` +
    `Agents in an event are circled at the first recorded frame at or after it. plotly.js ${META.plotly_version}.`;

  header(); eventsList(); label();
  const T3 = performance.now();
  await Promise.all([drawScene(), drawTimeline()]);
  const T4 = performance.now();
  TL.on("plotly_click", (ev) => {
    if (ev.points && ev.points.length) setFrame(nearestFrame(ev.points[0].x * FR, false));
  });
  Object.assign(window.flockViewer, { ready: true, frame: 0, flock: 0, setFrame, setFlock,
                                      setColour, drawn: DRAWN, frames: FRAMES,
                                      timing: { start_ms: T0, unpack_plotly_ms: T1 - T0,
                                                eval_plotly_ms: T2 - T1, unpack_data_ms: T3 - T2,
                                                first_draw_ms: T4 - T3, ready_ms: performance.now() } });
})().catch((err) => {
  document.getElementById("error").textContent = "viewer error: " + err;
  console.error(err);
});
</script>
</body>
</html>
"""
