// desim run viewer: draws the run data of the page (#run-data) with Plotly.
// Per frame only the data of a few traces change (Plotly.animate with redraw off, on
// those traces): the axes, legend and layout are not drawn again.
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("run-data").textContent);
  const F = D.frames;
  const MODE_COLOURS = {
    search: "#1f77b4", prosecute: "#d62728", avoiding: "#ff7f0e", avoid: "#ff7f0e",
    rendezvous: "#9467bd", homing: "#2ca02c", idle: "#7f7f7f",
  };
  const HOP_COLOURS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02",
    "#a6761d", "#666666", "#1f78b4", "#b15928"];
  const DROP_SYMBOLS = {
    duplicate: "circle-open", out_of_range: "x", ttl: "square-open", lost: "x-thin-open",
    failed: "diamond-open", not_invariant: "star-open",
  };
  const TAIL = 10;       // samples of track behind each UAV
  const GL_FROM = 1000;  // UAVs in a frame beyond which the map draws with WebGL
  const MAX_LABELS = 60; // UAVs in a frame (the most of any) beyond which ids are only hovered
  const GLYPH_PX = [13, 10]; // a UAV's triangle (filled shapes of a large run), length, width
  const MAX_LINKS = 400; // UAVs beyond which radio links are not drawn
  const TABLE_ROWS = 200;         // trace rows shown around the clock when paused
  const TABLE_ROWS_PLAYING = 40;  // and while playing (redrawn at most 4 times a second)

  function unpack(b64, Type) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  const T = F.t;
  const nF = T.length;
  const off = unpack(F.offsets, Int32Array);
  const R = F.rows ? {
    x: unpack(F.rows.x, Float32Array), y: unpack(F.rows.y, Float32Array),
    angle: unpack(F.rows.angle, Int16Array), mode: unpack(F.rows.mode, Uint8Array),
    uav: unpack(F.rows.uav, Int32Array), prev: unpack(F.rows.prev, Int32Array),
    z: F.rows.z ? unpack(F.rows.z, Float32Array) : null,
  } : null;

  // -- time ---------------------------------------------------------------
  const events = D.events.slice();
  const tEnd = Math.max(nF ? T[nF - 1] : 0, events.length ? events[events.length - 1] : 0);
  // with no samples the slider steps through the event times
  const grid = nF ? T : (events.length ? events : [0]);
  const state = { frame: 0, t: grid[0], playing: false, speed: 1, uav: null, msg: null,
    coalition: null, lastWall: null, frames: 0, redrawn: 0, drawn: false, fpsT0: null,
    fps: null, redrawFps: null };

  function frameAt(t) { // last frame with T <= t
    let lo = 0, hi = grid.length - 1;
    if (t <= grid[0]) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (grid[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  function rowOf(frame, uav) {
    if (!R) return -1;
    for (let i = off[frame]; i < off[frame + 1]; i++) if (R.uav[i] === uav) return i;
    return -1;
  }
  function posAt(t, uav) {
    if (!R) return null;
    const i = rowOf(frameAt(t), uav);
    return i < 0 ? null : [R.x[i], R.y[i]];
  }

  // -- page furniture --------------------------------------------------------
  const title = `${D.name}: ${D.kind || "run"}, seed ${D.seed}` +
    (R ? `, ${F.uavs} UAVs, ${nF} frames` : "");
  document.getElementById("title").textContent = title;
  if (D.missing) {
    const m = document.getElementById("missing");
    m.hidden = false;
    m.textContent = D.missing;
  }
  const notes = document.getElementById("notes");
  let most = 0; // the most UAVs in one frame
  for (let f = 0; f < nF; f++) most = Math.max(most, off[f + 1] - off[f]);
  // the moving traces: SVG for a small fleet (crisp, cheap), WebGL beyond
  const GL = most > GL_FROM;
  const DYN = GL ? "scattergl" : "scatter";
  if (R && nF) {
    if (most > MAX_LABELS) D.notes.push(`up to ${most} UAVs in a frame: ids are not drawn ` +
      `beyond ${MAX_LABELS} (hover over a UAV for its id)`);
    if (D.comm_range && most > 400) D.notes.push("radio links are drawn for at most 400 UAVs");
  }
  for (const n of D.notes) {
    const d = document.createElement("div");
    d.textContent = n;
    notes.appendChild(d);
  }
  const slider = document.getElementById("slider");
  slider.max = String(grid.length - 1);
  const speedSel = document.getElementById("speed");
  const span = Math.max(tEnd - grid[0], 1);
  const base = Math.max(1, Math.round(span / 60)); // the whole run in about a minute
  for (const k of [0.1, 0.25, 0.5, 1, 2, 5, 10, 30]) {
    const v = Math.max(0.1, +(base * k).toPrecision(2));
    const o = document.createElement("option");
    o.value = String(v);
    o.textContent = `${v} s/s`;
    if (k === 1) o.selected = true;
    speedSel.appendChild(o);
  }
  state.speed = +speedSel.value;
  const msgSel = document.getElementById("msg-select");
  const byMsg = new Map();
  for (const m of D.messages) {
    byMsg.set(m.msg, m);
    const o = document.createElement("option");
    o.value = String(m.msg);
    o.textContent = `#${m.msg} ${m.mtype} from U${m.origin} at ${m.t} s (${m.hops} hops)`;
    msgSel.appendChild(o);
  }

  // -- the map -----------------------------------------------------------------
  const ext = F.extent || [0, 1, 0, 1];
  let [x0, x1, y0, y1] = ext;
  for (const tg of D.targets) {
    x0 = Math.min(x0, tg.x); x1 = Math.max(x1, tg.x);
    y0 = Math.min(y0, tg.y); y1 = Math.max(y1, tg.y);
  }
  if (D.region) { x0 = Math.min(x0, 0); y0 = Math.min(y0, 0);
    x1 = Math.max(x1, D.region[0]); y1 = Math.max(y1, D.region[1]); }
  const pad = 0.05 * Math.max(x1 - x0, y1 - y0, 1);
  const modeNames = F.modes;
  const threeD = F.three_d;
  // beyond MAX_LABELS UAVs (no ids) on a planar SVG map, the UAVs are filled triangles,
  // one path per mode colour, not one marker element each: a frame sets a few path
  // attributes instead of a transform and a style per UAV (the triangles' vertices
  // carry the hover text and the id; threeD runs keep markers, coloured by altitude)
  const SHAPES = !!R && !GL && !threeD && most > MAX_LABELS;

  // the map's traces: only those the run needs (each trace costs its share of every
  // frame's update, drawn or not); a message's drops and hops are added while it is
  // selected, after the others; the region is a shape, the modes' legend is HTML
  const I = {};
  const data = [];
  function addTrace(key, tr) { I[key] = data.length; data.push(tr); }
  if (D.targets.length) {
    addTrace("targets", { type: DYN, mode: "markers+text", name: "targets", x: [], y: [],
      text: [], textposition: "bottom center", textfont: { size: 9, color: "#800" },
      marker: { symbol: "diamond", size: 10, color: "#ff3030", line: { width: 1, color: "#600" } },
      hovertext: [], hoverinfo: "text" });
  }
  addTrace("tails", { type: DYN, mode: "lines", name: "tails", x: [], y: [],
    line: { color: "rgba(80,80,80,0.45)", width: 1 }, hoverinfo: "skip" });
  if (D.comm_range) {
    addTrace("links", { type: DYN, mode: "lines", name: "radio links", x: [], y: [],
      line: { color: "rgba(0,150,0,0.35)", width: 1 }, hoverinfo: "skip" });
  }
  if (D.sensor_range || D.comm_range) {
    addTrace("circles", { type: DYN, mode: "lines", name: "sensor / radio range", x: [],
      y: [], line: { color: "#444", width: 1, dash: "dash" }, hoverinfo: "skip" });
  }
  if (D.near_misses.length) {
    addTrace("near", { type: DYN, mode: "markers", name: "near misses", x: [], y: [],
      marker: { symbol: "star", size: 12, color: "rgba(255,0,0,0.15)",
        line: { color: "red", width: 1.5 } }, hovertext: [], hoverinfo: "text" });
  }
  const glyph = { symbol: "triangle-up", size: 13, angle: 0, color: threeD ? 0 : "#000",
    line: { width: 0.5, color: "#000" } };
  if (threeD) {
    glyph.cmin = ext[4]; glyph.cmax = ext[5]; glyph.colorscale = "Viridis";
    glyph.colorbar = { title: { text: "altitude (m)" }, len: 0.6, thickness: 12 };
  }
  const SHAPE_KEYS = []; // per mode drawn as filled triangles: [trace key, mode number]
  if (SHAPES) {
    const usedModes = [...new Set(R.mode)].sort((a, b) => a - b);
    for (const k of usedModes) {
      SHAPE_KEYS.push([`uavs${k}`, k]);
      addTrace(`uavs${k}`, { type: DYN, mode: "lines", name: `UAVs, ${modeNames[k]}`,
        showlegend: false, x: [], y: [], fill: "toself",
        fillcolor: MODE_COLOURS[modeNames[k]] || "#000", line: { width: 0.5, color: "#000" },
        hoveron: "points", customdata: [], hovertext: [], hoverinfo: "text" });
    }
  } else {
    addTrace("uavs", { type: DYN, mode: most <= MAX_LABELS ? "markers+text" : "markers",
      name: "UAVs", x: [], y: [],
      text: [], textposition: "top right", textfont: { size: 9 }, marker: glyph,
      customdata: [], hovertext: [], hoverinfo: "text" });
  }
  const UAV_TRACES = new Set(SHAPES ? SHAPE_KEYS.map(([key]) => I[key]) : [I.uavs]);
  I.drops = data.length; // the selected message's traces: its drops, then one per hop
  I.hop0 = data.length + 1;
  function messageTraces(nHops) {
    const out = [{ type: DYN, mode: "markers", name: "drops", x: [null], y: [null],
      marker: { symbol: "x", size: 11, color: "#b00", line: { color: "#b00", width: 1.5 } },
      hovertext: [], hoverinfo: "text" }];
    for (let h = 0; h < nHops; h++) {
      out.push({ type: DYN, mode: "lines+markers", x: [null], y: [null],
        name: h + 1 < HOP_COLOURS.length ? `hop ${h + 1}` : `hop >= ${h + 1}`,
        line: { color: HOP_COLOURS[h], width: 2.5 }, marker: { size: 5, color: HOP_COLOURS[h] },
        hoverinfo: "skip" });
    }
    return out;
  }
  const mapLayout = {
    margin: { l: 50, r: 10, t: 30, b: 40 },
    xaxis: { range: [x0 - pad, x1 + pad], title: { text: "x (m)" }, zeroline: false },
    yaxis: { range: [y0 - pad, y1 + pad], title: { text: "y (m)" }, zeroline: false,
      scaleanchor: "x", scaleratio: 1 },
    legend: { orientation: "h", y: -0.12, font: { size: 10 } },
    uirevision: "keep", hovermode: "closest",
    shapes: D.region ? [{ type: "rect", x0: 0, y0: 0, x1: D.region[0], y1: D.region[1],
      layer: "below", line: { color: "#bbb", width: 1, dash: "dot" } }] : [],
  };
  const mapDiv = document.getElementById("map");
  // the legend of the modes (not in threeD, where the colour is the altitude)
  const used = new Set(R ? R.mode : []);
  const modeLegend = document.getElementById("mode-legend");
  if (!threeD) {
    for (const [k, m] of modeNames.entries()) {
      if (!used.has(k)) continue;
      const item = document.createElement("span");
      const glyphEl = document.createElement("span");
      glyphEl.textContent = "\u25B2";
      glyphEl.style.color = MODE_COLOURS[m] || "#000";
      item.append(glyphEl, ` ${m}`);
      modeLegend.appendChild(item);
    }
  }
  // a point-less entry each, so that every trace has its legend item from the start
  // (the per-frame updates do not redraw the legend)
  for (const tr of data) if (!tr.x.length) { tr.x = [null]; tr.y = [null]; }
  Plotly.newPlot(mapDiv, data, mapLayout, { responsive: false, displaylogo: false });

  function circle(cx, cy, r, xs, ys) {
    for (let k = 0; k <= 48; k++) {
      const a = (2 * Math.PI * k) / 48;
      xs.push(cx + r * Math.cos(a)); ys.push(cy + r * Math.sin(a));
    }
    xs.push(null); ys.push(null);
  }

  function targetPos(tg, t) { // constant motion, turned back at the region's edges
    let tt = tg.destroyed !== null ? Math.min(t, tg.destroyed) : t;
    tt = Math.max(tt, 0);
    let x = tg.x + tg.vx * tt, y = tg.y + tg.vy * tt;
    if (D.region) {
      const fold = (v, w) => { const p = ((v % (2 * w)) + 2 * w) % (2 * w);
        return p > w ? 2 * w - p : p; };
      x = fold(x, D.region[0]); y = fold(y, D.region[1]);
    }
    return [x, y];
  }

  const BASE = ["targets", "tails", "links", "circles", "near", "uavs",
    ...SHAPE_KEYS.map(([key]) => key)].filter((k) => I[k] !== undefined).map((k) => I[k]);
  let DYNAMIC = BASE;
  let msgHops = 0; // hop traces of the selected message
  function setMessageTraces(m) { // the selected message's drops and hops, or none
    const n = mapDiv.data.length;
    if (n > I.drops) {
      const gone = [];
      for (let k = I.drops; k < n; k++) { gone.push(k); sent.delete(k); }
      Plotly.deleteTraces(mapDiv, gone);
    }
    msgHops = 0;
    DYNAMIC = BASE;
    if (!m) return;
    msgHops = Math.min(HOP_COLOURS.length, Math.max(1, ...m.recv.map((e) => e[3])));
    Plotly.addTraces(mapDiv, messageTraces(msgHops));
    DYNAMIC = BASE.concat([I.drops], Array.from({ length: msgHops }, (v, h) => I.hop0 + h));
  }
  function drawMap() {
    const f = state.frame, t = state.t;
    const G = {};
    for (const k of DYNAMIC) G[k] = {};
    const g = (k) => G[k] || {}; // a trace the run does not have takes nothing
    // UAVs and tails
    const ux = [], uy = [], ua = [], uc = [], ut = [], uh = [], ud = [];
    const tx = [], ty = [];
    if (R && nF) {
      for (let i = off[f]; i < off[f + 1]; i++) {
        ux.push(R.x[i]); uy.push(R.y[i]); ua.push(R.angle[i]);
        const mode = modeNames[R.mode[i]];
        uc.push(threeD ? R.z[i] : (MODE_COLOURS[mode] || "#000"));
        ut.push(String(R.uav[i])); ud.push(R.uav[i]);
        uh.push(`U${R.uav[i]} ${mode}` + (threeD ? ` z=${R.z[i].toFixed(1)} m` : ""));
        let j = i, k = 0;
        tx.push(R.x[i]); ty.push(R.y[i]);
        while (k < TAIL && R.prev[j] >= 0) { j = R.prev[j]; tx.push(R.x[j]); ty.push(R.y[j]); k++; }
        tx.push(null); ty.push(null);
      }
    }
    if (SHAPES) drawShapes(G, f, ux, uy, ua, uh, ud);
    else {
      g(I.uavs).x = ux; g(I.uavs).y = uy; g(I.uavs).customdata = ud;
      if (most <= MAX_LABELS) g(I.uavs).text = ut; // else the trace draws no text at all
      g(I.uavs).hovertext = uh;
      g(I.uavs).marker = { angle: ua, color: uc };
    }
    g(I.tails).x = tx; g(I.tails).y = ty;
    // radio links
    const lx = [], ly = [];
    if (D.comm_range && ux.length <= MAX_LINKS) {
      const r2 = D.comm_range * D.comm_range;
      for (let a = 0; a < ux.length; a++) for (let b = a + 1; b < ux.length; b++) {
        const dx = ux[a] - ux[b], dy = uy[a] - uy[b];
        if (dx * dx + dy * dy <= r2) { lx.push(ux[a], ux[b], null); ly.push(uy[a], uy[b], null); }
      }
    }
    g(I.links).x = lx; g(I.links).y = ly;
    // the selected UAV's sensor and radio circles
    const cx = [], cy = [];
    if (state.uav !== null) {
      const p = posAt(t, state.uav);
      if (p) {
        if (D.sensor_range) circle(p[0], p[1], D.sensor_range, cx, cy);
        if (D.comm_range) circle(p[0], p[1], D.comm_range, cx, cy);
      }
    }
    g(I.circles).x = cx; g(I.circles).y = cy;
    // targets
    const gx = [], gy = [], gc = [], gt = [], gh = [];
    for (const tg of D.targets) {
      const [x, y] = targetPos(tg, t);
      const dead = tg.destroyed !== null && tg.destroyed <= t;
      const seen = tg.detected !== null && tg.detected <= t;
      gx.push(x); gy.push(y); gt.push(`T${tg.id}`);
      gc.push(dead ? "#bbbbbb" : (seen ? "#ff3030" : "#ffb0b0"));
      gh.push(`T${tg.id} ${dead ? "destroyed" : (seen ? "detected" : "not yet detected")}` +
        (tg.requires ? ` requires ${JSON.stringify(tg.requires)}` : ""));
    }
    g(I.targets).x = gx; g(I.targets).y = gy; g(I.targets).text = gt;
    g(I.targets).hovertext = gh;
    g(I.targets).marker = { color: gc };
    // near misses so far
    const nx = [], ny = [], nh = [];
    for (const n of D.near_misses) if (n[0] <= t) {
      nx.push(n[1]); ny.push(n[2]);
      nh.push(`near miss U${n[3]}-U${n[4]} at ${n[0]} s` + (n[5] !== null ? `, ${n[5].toFixed(1)} m` : ""));
    }
    g(I.near).x = nx; g(I.near).y = ny; g(I.near).hovertext = nh;
    // the selected message's flood up to now
    const hx = [], hy = [];
    for (let h = 0; h < msgHops; h++) { hx.push([]); hy.push([]); }
    const dx = [], dy = [], ds = [], dh = [];
    const m = state.msg !== null ? byMsg.get(state.msg) : null;
    if (m) {
      for (const [tr, u, s, hop] of m.recv) {
        if (tr > t) break;
        const a = posAt(tr, s), b = posAt(tr, u);
        if (!a || !b) continue;
        const h = Math.min(Math.max(hop, 1), msgHops) - 1;
        hx[h].push(a[0], b[0], null); hy[h].push(a[1], b[1], null);
      }
      for (const [td, u, s, hop, why] of m.drop) {
        if (td > t) break;
        const p = posAt(td, u);
        if (!p) continue;
        dx.push(p[0]); dy.push(p[1]); ds.push(DROP_SYMBOLS[why] || "x");
        dh.push(`drop at U${u} from U${s} (hop ${hop}) at ${td} s: ${why}`);
      }
    }
    for (let h = 0; h < msgHops; h++) { g(I.hop0 + h).x = hx[h]; g(I.hop0 + h).y = hy[h]; }
    g(I.drops).x = dx; g(I.drops).y = dy; g(I.drops).hovertext = dh;
    g(I.drops).marker = { symbol: ds };
    // an empty trace gets a point-less entry, which keeps its legend item through the
    // full redraws (a message selected, a zoom)
    for (const k of DYNAMIC) if (G[k].x && !G[k].x.length) { G[k].x = [null]; G[k].y = [null]; }
    // only the traces whose data differ from what was last sent; the targets move slowly
    // and continuously, and are sent again once one has moved half a pixel on the map
    const changed = DYNAMIC.filter((k) => (k === I.targets ? !nearlySame(sent.get(k), G[k])
      : !same(sent.get(k), G[k])));
    state.drawn = changed.length > 0;
    if (!changed.length) return;
    for (const k of changed) sent.set(k, G[k]);
    if (GL) {
      // WebGL: one restyle of those traces (their buffers are replaced, nothing else is
      // drawn again); an undefined entry leaves that trace's attribute as it is
      const upd = {};
      changed.forEach((k, n) => {
        for (const [attr, v] of Object.entries(flat(G[k]))) {
          if (!upd[attr]) upd[attr] = new Array(changed.length).fill(undefined);
          upd[attr][n] = v;
        }
      });
      Plotly.restyle(mapDiv, upd, changed);
    } else { // SVG: the animation path redraws only those traces' points
      Plotly.animate(mapDiv, { data: changed.map((k) => G[k]), traces: changed },
        { transition: { duration: 0 }, frame: { duration: 0, redraw: false }, mode: "immediate" });
    }
  }
  function drawShapes(G, f, ux, uy, ua, uh, ud) {
    // each UAV a triangle pointing along its heading (the marker's angle: degrees
    // clockwise from +y), its centroid at the UAV, GLYPH_PX long and wide on screen
    const xa = mapDiv._fullLayout.xaxis;
    const m = 1 / Math.abs(xa._m || 1); // metres per pixel (both axes: the same scale)
    const len = GLYPH_PX[0] * m, half = 0.5 * GLYPH_PX[1] * m;
    const per = new Map(SHAPE_KEYS.map(([key, k]) => [k, G[I[key]] = { x: [], y: [],
      hovertext: [], customdata: [] }]));
    for (let n = 0, i = off[f]; i < off[f + 1]; n++, i++) {
      const out = per.get(R.mode[i]);
      const a = (ua[n] * Math.PI) / 180, ux1 = Math.sin(a), uy1 = Math.cos(a);
      const px = ux[n], py = uy[n];
      const bx = px - (len / 3) * ux1, by = py - (len / 3) * uy1; // the base's middle
      const tipX = px + ((2 * len) / 3) * ux1, tipY = py + ((2 * len) / 3) * uy1;
      out.x.push(tipX, bx + half * uy1, bx - half * uy1, tipX, null);
      out.y.push(tipY, by - half * ux1, by + half * ux1, tipY, null);
      for (let k = 0; k < 5; k++) { out.hovertext.push(uh[n]); out.customdata.push(ud[n]); }
    }
  }
  const sent = new Map();
  function nearlySame(a, b) { // the same but for moves of less than half a pixel
    if (!a || !same({ ...a, x: null, y: null }, { ...b, x: null, y: null })) return false;
    const xa = mapDiv._fullLayout && mapDiv._fullLayout.xaxis;
    const ya = mapDiv._fullLayout && mapDiv._fullLayout.yaxis;
    if (!xa || !ya || !xa._m || !ya._m || a.x.length !== b.x.length) return same(a, b);
    const hx = 0.5 / Math.abs(xa._m), hy = 0.5 / Math.abs(ya._m); // half a pixel, in m
    for (let i = 0; i < a.x.length; i++) {
      if (Math.abs(a.x[i] - b.x[i]) >= hx || Math.abs(a.y[i] - b.y[i]) >= hy) return false;
    }
    return true;
  }
  function same(a, b) { // equal update objects: the same keys, arrays equal element by element
    if (a === b) return true;
    if (!a || !b || typeof a !== "object" || typeof b !== "object") return false;
    if (Array.isArray(a) !== Array.isArray(b)) return false;
    if (Array.isArray(a)) {
      if (a.length !== b.length) return false;
      for (let i = 0; i < a.length; i++) if (a[i] !== b[i] && !same(a[i], b[i])) return false;
      return true;
    }
    const ka = Object.keys(a), kb = Object.keys(b);
    return ka.length === kb.length && ka.every((k) => same(a[k], b[k]));
  }
  function flat(obj, prefix = "", out = {}) {
    for (const [k, v] of Object.entries(obj)) {
      if (v && typeof v === "object" && !Array.isArray(v)) flat(v, `${prefix}${k}.`, out);
      else out[prefix + k] = v;
    }
    return out;
  }

  // -- coalition timeline ----------------------------------------------------------
  const tlDiv = document.getElementById("timeline");
  const C = D.coalitions;
  if (C.length) {
    const lanes = C.map((c, i) => i);
    const steps = [
      ["request", "circle", "#1f77b4", (c) => (c.alone ? [] : [c.request_t])],
      ["proposal", "line-ns-open", "#17becf", (c) => c.proposals],
      ["decision", "square", "#9467bd", (c) => [c.decision_t]],
      ["go-ahead deadline", "line-ns-open", "#000", (c) => (c.alone ? [] : [c.window])],
      ["go-ahead sent", "triangle-right", "#ff7f0e", (c) => [c.go_ahead_t]],
      ["strike", "x", "#d62728", (c) => c.strikes],
      ["target destroyed", "star", "#000", (c) => [c.destroyed_t]],
      ["missed deadline", "x-open", "#ff0000", (c) => (c.deadline_met === false && c.members.length ? [c.window] : [])],
    ];
    const tl = [];
    const bx = [], by = [], bc = [];
    C.forEach((c, i) => {
      const ends = [c.request_t, c.decision_t, c.go_ahead_t, c.destroyed_t, ...c.strikes]
        .filter((v) => v !== null);
      bx.push(c.request_t, Math.max(...ends), null); by.push(i, i, null);
      bc.push(c.succeeded);
    });
    tl.push({ type: "scatter", mode: "lines", x: bx, y: by, name: "process", hoverinfo: "skip",
      line: { color: "rgba(44,160,44,0.4)", width: 6 } });
    for (const [name, symbol, colour, get] of steps) {
      const xs = [], ys = [], cd = [], ht = [];
      C.forEach((c, i) => {
        for (const v of get(c)) if (v !== null && v !== undefined) {
          xs.push(v); ys.push(i); cd.push(i);
          ht.push(`U${c.leader}->T${c.target} ${name} at ${(+v).toFixed(2)} s (${c.outcome})`);
        }
      });
      tl.push({ type: "scatter", mode: "markers", name, x: xs, y: ys, customdata: cd,
        hovertext: ht, hoverinfo: "text",
        marker: { symbol, color: colour, size: name === "missed deadline" ? 14 : 9,
          line: { color: colour, width: 2 } } });
    }
    const tlLayout = {
      margin: { l: 110, r: 10, t: 20, b: 35 }, height: Math.max(220, 18 * C.length + 80),
      xaxis: { title: { text: "t (s)" }, range: [grid[0], tEnd] },
      yaxis: { tickvals: lanes, autorange: "reversed", zeroline: false,
        ticktext: C.map((c) => `U${c.leader}->T${c.target}${c.alone ? " (S1)" : ""}`),
        tickfont: { size: 9 } },
      legend: { orientation: "h", y: 1.12, font: { size: 10 } },
      hovermode: "closest",
    };
    Plotly.newPlot(tlDiv, tl, tlLayout, { displaylogo: false });
    tlDiv.on("plotly_click", (ev) => {
      const p = ev.points && ev.points[0];
      if (!p || p.customdata === undefined) return;
      const c = C[p.customdata];
      state.coalition = p.customdata;
      if (c.msg >= 0 && byMsg.has(c.msg)) selectMessage(c.msg);
      else { state.uav = c.leader; setTime(c.request_t !== null ? c.request_t : p.x); }
    });
  } else {
    tlDiv.style.height = "auto";
    tlDiv.textContent = "No coalition process in this run (no coalition_request or " +
      "coalition_decision rows in the trace).";
  }
  // the timeline's cursor is a positioned element over the plot: moving it redraws nothing
  const cursor = document.createElement("div");
  cursor.id = "timeline-cursor";
  // moved by a transform on its own compositor layer: the timeline under it is neither
  // laid out nor painted again as it moves
  cursor.style.cssText = "position:absolute;left:0;width:0;border-left:1.5px solid #333;" +
    "pointer-events:none;display:none;will-change:transform";
  tlDiv.style.position = "relative";
  tlDiv.appendChild(cursor);
  let cursorKey = null;
  function drawTimelineCursor() {
    const L = tlDiv._fullLayout;
    if (!C.length || !L || !L.xaxis) return;
    const xa = L.xaxis, ya = L.yaxis;
    const px = Math.round(xa._offset + xa.l2p(state.t));
    const show = px >= xa._offset && px <= xa._offset + xa._length ? "block" : "none";
    const key = `${show}|${px}|${ya._offset}|${ya._length}`;
    if (key === cursorKey) return; // unchanged: no style is touched
    cursorKey = key;
    cursor.style.display = show;
    cursor.style.transform = `translateX(${px}px)`;
    cursor.style.top = `${ya._offset}px`;
    cursor.style.height = `${ya._length}px`;
  }

  // -- the trace table ---------------------------------------------------------------
  const TR = D.trace;
  const nRows = TR.t.length;
  const tbody = document.querySelector("#trace-table tbody");
  const tableInfo = document.getElementById("table-info");
  let tableKey = null;
  function selectedRows() {
    const out = [];
    for (let i = 0; i < nRows; i++) {
      if (state.msg !== null) { if (TR.msg[i] === state.msg) out.push(i); }
      else if (state.uav !== null) {
        if (TR.uav[i] === state.uav || TR.other[i] === state.uav) out.push(i);
      } else out.push(i);
    }
    return out;
  }
  let rowsSel = selectedRows();
  function drawTable() {
    // the rows around the current time: 200 when paused, fewer while playing (laying out
    // 200 new rows took longer than a frame)
    let lo = 0, hi = rowsSel.length;
    while (lo < hi) { const mid = (lo + hi) >> 1; if (TR.t[rowsSel[mid]] <= state.t) lo = mid + 1; else hi = mid; }
    const n = state.playing ? TABLE_ROWS_PLAYING : TABLE_ROWS;
    const start = Math.max(0, lo - n / 2), end = Math.min(rowsSel.length, start + n);
    const key = `${state.msg}|${state.uav}|${start}|${end}|${lo}`;
    if (key === tableKey) return;
    tableKey = key;
    const html = [];
    for (let k = start; k < end; k++) {
      const i = rowsSel[k];
      const cls = k === lo - 1 ? ' class="now"' : "";
      const cell = (v) => (v < 0 ? "" : v);
      html.push(`<tr${cls}><td>${TR.t[i]}</td><td>${TR.kind[i]}</td><td>${cell(TR.uav[i])}</td>` +
        `<td>${cell(TR.other[i])}</td><td>${cell(TR.target[i])}</td><td>${cell(TR.msg[i])}</td>` +
        `<td>${esc(TR.mtype[i])}</td><td>${cell(TR.hops_left[i])}</td><td>${esc(TR.data[i])}</td></tr>`);
    }
    tbody.innerHTML = html.join("");
    const what = state.msg !== null ? `message #${state.msg}` :
      (state.uav !== null ? `UAV ${state.uav}` : "the run");
    tableInfo.textContent = `${rowsSel.length} trace rows of ${what}; rows ${start + 1}-${end} shown` +
      (state.playing ? ` (${TABLE_ROWS_PLAYING} around the clock while playing, ` +
        `${TABLE_ROWS} when paused)` : "");
  }
  function esc(s) {
    return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
  }

  // -- selection -------------------------------------------------------------------
  const msgInfo = document.getElementById("msg-info");
  const selInfo = document.getElementById("sel-info");
  function describe() {
    const m = state.msg !== null ? byMsg.get(state.msg) : null;
    if (m) {
      const reasons = {};
      for (const d of m.drop) reasons[d[4]] = (reasons[d[4]] || 0) + 1;
      const drops = Object.entries(reasons).map(([k, v]) => `${k} ${v}`).join(", ") || "none";
      msgInfo.textContent = `message #${m.msg} (${m.mtype}) from U${m.origin} at ${m.t} s\n` +
        `hops: ${m.hops} (hmax ${m.hmax}), reached: ${m.reached} UAVs, ` +
        `accepted: ${m.accepted}, relays: ${m.relay.length}\ndrops: ${drops}`;
    } else msgInfo.textContent = "";
    selInfo.textContent = state.uav !== null ? `selected UAV ${state.uav}` +
      (D.sensor_range ? `, sensor range ${D.sensor_range.toFixed(0)} m` : "") +
      (D.comm_range ? `, radio range ${D.comm_range.toFixed(0)} m` : "") : "";
  }
  function selectMessage(id) {
    if (id !== state.msg) setMessageTraces(id !== null ? byMsg.get(id) : null);
    state.msg = id;
    msgSel.value = id === null ? "" : String(id);
    rowsSel = selectedRows();
    tableKey = null;
    describe();
    if (id !== null) {
      const m = byMsg.get(id);
      state.uav = m.origin;
      setTime(m.t);
    } else render();
  }
  msgSel.addEventListener("change", () => selectMessage(msgSel.value === "" ? null : +msgSel.value));
  document.getElementById("clear").addEventListener("click", () => {
    state.uav = null; state.coalition = null; selectMessage(null);
  });
  // a zoom changes the metres per pixel: the triangles are drawn again at their size
  if (SHAPES) mapDiv.on("plotly_relayout", () => render());
  mapDiv.on("plotly_click", (ev) => {
    const p = ev.points && ev.points.find((q) => UAV_TRACES.has(q.curveNumber));
    if (!p) return;
    state.uav = p.customdata;
    if (state.msg === null) { rowsSel = selectedRows(); tableKey = null; }
    describe();
    render();
  });

  // -- playing -----------------------------------------------------------------------
  function setTime(t) {
    state.t = Math.min(Math.max(t, grid[0]), tEnd);
    state.frame = frameAt(state.t);
    slider.value = String(state.frame);
    render();
  }
  let tableWall = 0;
  function render() {
    const m = state.msg !== null ? byMsg.get(state.msg) : null;
    document.getElementById("clock").textContent = `t = ${state.t.toFixed(1)} s / ` +
      `${tEnd.toFixed(0)} s` + (m ? `  message #${m.msg}` : "");
    drawMap();
    drawTimelineCursor();
    const now = performance.now();
    if (!state.playing || now - tableWall > 250) { tableWall = now; drawTable(); }
  }
  slider.addEventListener("input", () => { state.t = grid[+slider.value]; state.frame = +slider.value; render(); });
  speedSel.addEventListener("change", () => { state.speed = +speedSel.value; });
  const playBtn = document.getElementById("play");
  function setPlaying(on) {
    state.playing = on;
    playBtn.innerHTML = on ? "&#10074;&#10074; pause" : "&#9654; play";
    state.lastWall = null; state.frames = 0; state.redrawn = 0; state.fpsT0 = null;
    if (on) { if (state.t >= tEnd) setTime(grid[0]); requestAnimationFrame(tick); }
    else drawTable(); // the full table again
  }
  playBtn.addEventListener("click", () => setPlaying(!state.playing));
  function tick(now) {
    if (!state.playing) return;
    if (state.lastWall !== null) {
      state.t = Math.min(tEnd, state.t + ((now - state.lastWall) / 1000) * state.speed);
      const f = frameAt(state.t);
      state.frame = f;
      slider.value = String(f);
      render();
      // frames: every frame drawn (the map as of the clock); redrawn: those in which the
      // map changed (a new sample, a target moved half a pixel, a copy received, ...)
      state.frames += 1;
      if (state.drawn) state.redrawn += 1;
      if (state.fpsT0 === null) state.fpsT0 = now;
      else if (now - state.fpsT0 > 1000) {
        state.fps = (1000 * state.frames) / (now - state.fpsT0);
        state.redrawFps = (1000 * state.redrawn) / (now - state.fpsT0);
        document.getElementById("fps").textContent = `${state.fps.toFixed(0)} frames/s, ` +
          `${state.redrawFps.toFixed(0)} with a change on the map` +
          (state.fps < 30 ? " (below 30: frames are skipped, the speed is kept)" : "");
        state.frames = 0; state.redrawn = 0; state.fpsT0 = now;
      }
      if (state.t >= tEnd) { setPlaying(false); return; }
    }
    state.lastWall = now;
    requestAnimationFrame(tick);
  }
  function eventTimes() {
    const m = state.msg !== null ? byMsg.get(state.msg) : null;
    if (m) return [m.t, ...m.recv.map((e) => e[0]), ...m.drop.map((e) => e[0])].sort((a, b) => a - b);
    if (state.uav !== null) return rowsSel.map((i) => TR.t[i]);
    return events;
  }
  function stepEvent(dir) {
    const ts = eventTimes();
    const eps = 1e-9;
    let next = null;
    if (dir > 0) { for (const v of ts) if (v > state.t + eps) { next = v; break; } }
    else { for (let k = ts.length - 1; k >= 0; k--) if (ts[k] < state.t - eps) { next = ts[k]; break; } }
    if (next !== null) setTime(next);
  }
  document.addEventListener("keydown", (ev) => {
    if (ev.target === msgSel || ev.target === speedSel) return;
    if (ev.key === "ArrowRight") { stepEvent(1); ev.preventDefault(); }
    else if (ev.key === "ArrowLeft") { stepEvent(-1); ev.preventDefault(); }
    else if (ev.key === ".") setTime(grid[Math.min(grid.length - 1, state.frame + 1)]);
    else if (ev.key === ",") setTime(grid[Math.max(0, state.frame - 1)]);
    else if (ev.key === " ") { setPlaying(!state.playing); ev.preventDefault(); }
  });

  // for scripts driving the page (and the tests)
  window.desimViewer = {
    data: D, state, setTime, selectMessage, setPlaying,
    uavPositions() { // [id, x, y] of every UAV drawn (a filled triangle's: its centroid)
      if (!SHAPES) {
        const G = mapDiv.data[I.uavs];
        return G.x.map((x, k) => [G.customdata[k], x, G.y[k]]).filter((u) => u[1] !== null);
      }
      const out = [];
      for (const [key] of SHAPE_KEYS) {
        const G = mapDiv.data[I[key]];
        for (let k = 0; k + 4 < G.x.length; k += 5) {
          out.push([G.customdata[k], (G.x[k] + G.x[k + 1] + G.x[k + 2]) / 3,
            (G.y[k] + G.y[k + 1] + G.y[k + 2]) / 3]);
        }
      }
      return out;
    },
    shapes: SHAPES,
    traces: I,
  };
  describe();
  render();
})();
