// gcs-planner's browser view: draws the whole frames the server sends over /ws.
// No library, nothing fetched from elsewhere. Coordinates are mission-frame metres
// (x east, y north, origin at the area's south-west corner), drawn with north up.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const PALETTE = ["#2e90fa", "#f79009", "#12b76a", "#ee46bc", "#7a5af8", "#06aed4",
                 "#a15c07", "#dd2590", "#4e5ba6", "#66c61c"];
const $ = (id) => document.getElementById(id);
const view = { frame: null, frames: 0, ws: null, layer: "", dragging: false, mission: null };
window.gcsView = view;  // for scripts and tests: the last frame and a frame count

function colour(id) {
  const uavs = view.mission ? view.mission.uavs : [];
  const k = Math.max(0, uavs.indexOf(id));
  return PALETTE[k % PALETTE.length];
}

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function decodeBytes(b64) {
  const s = atob(b64);
  const out = new Uint8Array(s.length);
  for (let k = 0; k < s.length; k++) out[k] = s.charCodeAt(k);
  return out;
}

function pct(v) { return v == null ? "–" : (100 * v).toFixed(2) + " %"; }

function fmtTime(s) {
  if (s == null) return "–";
  const m = Math.floor(s / 60);
  return (m ? m + " min " : "") + (s - 60 * m).toFixed(m ? 0 : 1) + " s";
}

// ---------------------------------------------------------------- the map
function setupStage(m) {
  const W = m.cols * m.cell_size, H = m.rows * m.cell_size;
  const stage = $("stage");
  stage.style.aspectRatio = `${m.cols} / ${m.rows}`;
  stage.style.setProperty("--aspect", String(m.cols / m.rows));
  $("overlay").setAttribute("viewBox", `0 0 ${W} ${H}`);
  const canvas = $("cells");
  canvas.width = m.cols;
  canvas.height = m.rows;
}

// cells layer: searched shading, or one UAV's map as a heat map
function drawCells(f) {
  const m = f.mission, canvas = $("cells"), ctx = canvas.getContext("2d");
  const img = ctx.createImageData(m.cols, m.rows);
  const px = img.data;
  const chosen = view.layer ? view.layer.split(":") : null;
  const maps = chosen && f.maps ? f.maps[chosen[0]] : null;
  const values = maps ? decodeBytes(maps[chosen[1]]) : null;
  const bits = decodeBytes(f.searched);
  for (let i = 0; i < m.cols; i++) {
    for (let j = 0; j < m.rows; j++) {
      const k = i * m.rows + j, p = 4 * ((m.rows - 1 - j) * m.cols + i);
      let r, g, b;
      if (values) {
        const v = values[k] / 255;
        // blue (low) .. white .. red (high)
        if (v < 0.5) { const u = v / 0.5; r = 40 + 215 * u; g = 90 + 165 * u; b = 200 + 55 * u; }
        else { const u = (v - 0.5) / 0.5; r = 255; g = 255 - 190 * u; b = 255 - 215 * u; }
      } else if ((bits[k >> 3] >> (7 - (k & 7))) & 1) {
        r = 190; g = 226; b = 196;
      } else {
        r = 233; g = 236; b = 240;
      }
      px[p] = r; px[p + 1] = g; px[p + 2] = b; px[p + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  const note = $("layer-note");
  if (!f.maps_available) note.textContent = "per-UAV maps: give replay --mission";
  else if (chosen && !maps) note.textContent = "waiting for the map …";
  else note.textContent = "";
}

function drawOverlay(f) {
  const m = f.mission, c = m.cell_size, H = m.rows * c, W = m.cols * c;
  const svg = $("overlay");
  svg.replaceChildren();
  const size = Math.max(W, H) / 55;  // marker size, whatever the area's scale
  const line = Math.max(W, H) / 700;
  // grid lines every 10 cells
  const grid = el("g", { stroke: "#0000001a", "stroke-width": line }, svg);
  for (let i = 10; i < m.cols; i += 10) el("line", { x1: i * c, y1: 0, x2: i * c, y2: H }, grid);
  for (let j = 10; j < m.rows; j += 10) el("line", { x1: 0, y1: j * c, x2: W, y2: j * c }, grid);
  for (const [x, y, r] of f.threats) {
    el("circle", { cx: x, cy: H - y, r, fill: "#f0443833", stroke: "#d92d20",
                   "stroke-width": 2 * line, class: "threat" }, svg);
  }
  for (const [i, j, real] of f.confirmed) {
    const cx = (i + 0.5) * c, cy = H - (j + 0.5) * c, s = Math.max(0.6 * c, size * 0.45);
    const fill = real === true ? "#12b76a" : real === false ? "#f04438" : "#fdb022";
    el("path", { d: `M ${cx} ${cy - s} L ${cx + s} ${cy} L ${cx} ${cy + s} L ${cx - s} ${cy} Z`,
                 fill, stroke: "#101828", "stroke-width": line, class: "target",
                 "data-cell": `${i},${j}`, "data-real": String(real) }, svg);
  }
  for (const v of f.vehicles) {
    if (v.x == null) continue;
    const col = colour(v.id);
    if (v.trail.length > 1) {
      el("polyline", { points: v.trail.map(([x, y]) => `${x},${H - y}`).join(" "), fill: "none",
                       stroke: col, "stroke-opacity": 0.55, "stroke-width": 2.5 * line }, svg);
    }
    if (v.target) {
      const tx = (v.target[0] + 0.5) * c, ty = H - (v.target[1] + 0.5) * c;
      el("line", { x1: v.x, y1: H - v.y, x2: tx, y2: ty, stroke: col, "stroke-width": line,
                   "stroke-dasharray": `${4 * line} ${3 * line}` }, svg);
      el("rect", { x: tx - 0.45 * c, y: ty - 0.45 * c, width: 0.9 * c, height: 0.9 * c,
                   fill: "none", stroke: col, "stroke-width": 2 * line, class: "target-cell" },
         svg);
    }
    const g = el("g", { class: "uav", "data-id": v.id, "data-x": v.x, "data-y": v.y,
                        "data-state": v.state,
                        transform: `translate(${v.x} ${H - v.y}) rotate(${v.heading})` }, svg);
    const gone = v.state === "lost" || v.state === "failed";
    el("path", { d: `M 0 ${-size} L ${0.62 * size} ${0.7 * size} L 0 ${0.35 * size} ` +
                    `L ${-0.62 * size} ${0.7 * size} Z`,
                 fill: gone ? "#98a2b3" : v.state === "done" ? "#fff" : col,
                 stroke: "#101828", "stroke-width": 1.5 * line }, g);
    if (gone) {
      el("path", { d: `M ${-size} ${-size} L ${size} ${size} M ${size} ${-size} L ${-size} ${size}`,
                   stroke: "#b42318", "stroke-width": 3 * line }, g);
    }
    const label = el("text", { x: v.x + 0.8 * size, y: H - v.y - 0.8 * size,
                               "font-size": 1.1 * size, fill: "#101828",
                               "paint-order": "stroke", stroke: "#fff",
                               "stroke-width": 3 * line }, svg);
    label.textContent = String(v.id);
  }
}

function legend(f) {
  const items = [["#bee2c4", "searched"], ["#e9ecf0", "not searched"],
                 ["#f0443855", "known threat"], ["#fdb022", "confirmed target"]];
  if (f.final || f.confirmed.some((t) => t[2] !== null)) {
    items.push(["#12b76a", "true target"], ["#f04438", "false target"]);
  }
  if (view.layer) items.push(["linear-gradient(90deg,#285ac8,#fff,#ff4128)", "map 0 … 1"]);
  $("legend").innerHTML = items.map(([c, t]) =>
    `<span><i style="background:${c}"></i>${t}</span>`).join("");
}

// ---------------------------------------------------------------- the side panels
function drawChart(f) {
  const svg = $("chart"), W = 320, H = 150, L = 34, B = 18, T = 6, R = 6;
  svg.replaceChildren();
  const steps = f.mission.steps || 1;
  const X = (k) => L + (W - L - R) * k / steps, Y = (v) => H - B - (H - B - T) * v;
  const axes = el("g", { stroke: "#98a2b3", "stroke-width": 1, fill: "none" }, svg);
  el("path", { d: `M ${L} ${T} L ${L} ${H - B} L ${W - R} ${H - B}` }, axes);
  for (const v of [0, 0.25, 0.5, 0.75, 1]) {
    const t = el("text", { x: L - 4, y: Y(v) + 4, "font-size": 10, "text-anchor": "end",
                           fill: "#667085" }, svg);
    t.textContent = `${100 * v}`;
    el("line", { x1: L, x2: W - R, y1: Y(v), y2: Y(v), stroke: "#eaecf0" }, svg);
  }
  const xl = el("text", { x: W - R, y: H - 4, "font-size": 10, "text-anchor": "end",
                          fill: "#667085" }, svg);
  xl.textContent = `step ${steps}`;
  const sp = f.spread;
  if (sp) {
    const n = Math.min(sp.mean.length, steps + 1);
    const up = [], down = [];
    for (let k = 0; k < n; k++) {
      up.push(`${X(k)},${Y(Math.min(1, sp.mean[k] + sp.sd[k]))}`);
      down.unshift(`${X(k)},${Y(Math.max(0, sp.mean[k] - sp.sd[k]))}`);
    }
    el("polygon", { points: up.concat(down).join(" "), fill: "#98a2b333" }, svg);
    el("polyline", { points: sp.mean.slice(0, n).map((v, k) => `${X(k)},${Y(v)}`).join(" "),
                     fill: "none", stroke: "#667085", "stroke-dasharray": "4 3" }, svg);
  }
  if (f.curve.length) {
    el("polyline", { points: f.curve.map((v, k) => `${X(k)},${Y(v)}`).join(" "), fill: "none",
                     stroke: "#1570ef", "stroke-width": 2, id: "curve" }, svg);
  }
  $("chart-legend").textContent = "blue: this run, % of cells searched" +
    (sp ? `; grey: ${sp.label}, mean ± sd` : "; no headless spread given (--spread)");
}

function drawRules(f) {
  const total = Object.values(f.rules).reduce((a, b) => a + b, 0) || 1;
  $("rules").innerHTML = Object.entries(f.rules).map(([name, n]) =>
    `<div class="rule"><span>${name}</span><span class="bar" style="width:${
      Math.round(160 * n / total)}px"></span><span>${n} (${(100 * n / total).toFixed(0)
    } %)</span></div>`).join("");
}

function cellText(c) { return c ? `(${c[0]}, ${c[1]})` : "–"; }

function drawTables(f) {
  $("vehicles").tBodies[0].innerHTML = f.vehicles.map((v) =>
    `<tr data-id="${v.id}"><td><span class="swatch" style="background:${colour(v.id)}"></span>${
      v.id}</td><td class="state-${v.state}">${v.state}</td><td>${v.mode}${
      v.armed ? " armed" : ""}</td><td>${v.step}</td><td>${cellText(v.cell)} → ${
      cellText(v.target)}</td><td>${v.alt.toFixed(0)} m</td></tr>`).join("");
  $("links-panel").hidden = !f.links.length;
  $("links").tBodies[0].innerHTML = f.links.map((k) =>
    `<tr><td>${k.name}</td><td>${k.rx}</td><td>${k.tx}</td><td>${k.lost}</td><td>${
      k.garbage}</td></tr>`).join("");
}

function fillLayers(m, available) {
  const sel = $("layer");
  if (sel.options.length > 1 || !available) { sel.disabled = !available; return; }
  for (const id of m.uavs) {
    for (const [key, name] of [["tpm", "target probability"], ["pheromone", "pheromone"]]) {
      const o = document.createElement("option");
      o.value = `${id}:${key}`;
      o.textContent = `UAV ${id}: ${name}`;
      sel.appendChild(o);
    }
  }
}

// ---------------------------------------------------------------- a frame
function draw(f) {
  if (!view.mission || view.mission.name !== f.mission.name ||
      view.mission.cols !== f.mission.cols) {
    view.mission = f.mission;
    setupStage(f.mission);
  }
  const m = f.mission;
  $("title").textContent = `${m.name} · ` +
    (m.method === "acoapf" ? `ACOAPF case ${m.case}` : m.method);
  const kind = $("kind");
  kind.textContent = f.kind === "live" ? (f.final ? "live: over" : "live") : "replay";
  kind.className = "badge " + f.kind;
  $("t").textContent = fmtTime(f.t);
  $("step").textContent = `${f.step} / ${f.mission.steps}`;
  $("coverage").textContent = pct(f.coverage);
  $("confirmed-count").textContent = String(f.confirmed.length);
  const fin = f.final;
  $("final").textContent = fin ? `summary: coverage ${pct(fin.coverage)}` +
    (fin.targets_total != null ? `, targets ${fin.targets_found} of ${fin.targets_total}, ` +
      `false ${fin.false_targets}` : "") : "";
  fillLayers(f.mission, f.maps_available);
  drawCells(f);
  drawOverlay(f);
  legend(f);
  drawChart(f);
  drawRules(f);
  drawTables(f);
  if (f.kind === "replay") {
    $("replay").hidden = false;
    document.body.classList.add("replay");
    const s = $("slider");
    s.max = String(f.span);
    if (!view.dragging) s.value = String(f.t);
    $("slider-time").textContent = `${fmtTime(f.t)} of ${fmtTime(f.span)}`;
    if (f.cursor) {
      $("play").textContent = f.cursor.playing ? "Pause" : "Play";
      view.playing = f.cursor.playing;
    }
  }
}

// ---------------------------------------------------------------- the connection
function send(obj) {
  if (view.ws && view.ws.readyState === WebSocket.OPEN) view.ws.send(JSON.stringify(obj));
}

function connect() {
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws";
  const ws = new WebSocket(url);
  view.ws = ws;
  ws.onopen = () => {
    $("conn").textContent = "connected";
    $("conn").className = "conn";
    if (view.layer) send({ maps: Number(view.layer.split(":")[0]) });
  };
  ws.onmessage = (ev) => {
    const f = JSON.parse(ev.data);
    view.frame = f;
    view.frames += 1;
    draw(f);
  };
  ws.onclose = () => {
    const over = view.frame && view.frame.final;
    $("conn").textContent = over ? "run over: the server has stopped" :
      "disconnected: retrying …";
    $("conn").className = "conn down";
    if (!over) setTimeout(connect, 2000);
  };
}

$("layer").addEventListener("change", (ev) => {
  view.layer = ev.target.value;
  send({ maps: view.layer ? Number(view.layer.split(":")[0]) : null });
  if (view.frame) { drawCells(view.frame); legend(view.frame); }
});
$("play").addEventListener("click", () => send({ cmd: view.playing ? "pause" : "play" }));
$("speed").addEventListener("change", (ev) => send({ cmd: "speed", value: Number(ev.target.value) }));
const slider = $("slider");
slider.addEventListener("pointerdown", () => { view.dragging = true; });
slider.addEventListener("pointerup", () => { view.dragging = false; });
slider.addEventListener("input", () => send({ cmd: "seek", value: Number(slider.value) }));
slider.addEventListener("change", () => {
  view.dragging = false;
  send({ cmd: "seek", value: Number(slider.value) });
});
connect();
