// swarmot live page: reads /events (server-sent snapshots, swarmot/live/model.py), draws the
// map on a canvas and fills the status grid, channel panel and timeline. No framework, no CDN.
"use strict";

const TOKEN = document.querySelector('meta[name="swarmot-token"]').content;
const TRACK_MAX = 600;      // as the model keeps (model.TRACK_MAX_POINTS)
const TIMELINE_MAX = 400;   // newest first; older ones drop off the page (not the model)
const COLORS = { free: "#ffffff", claimed: "#ffc247", visited: "#43a047", found: "#8e24aa" };
const EDGES = { free: "#5f6b78", claimed: "#b07a00", visited: "#1b5e20", found: "#4a148c" };

const S = {              // everything the page knows; window.swarmot for tests and the curious
  mission: null, t: null, elapsed: null, strategy: "", visited: 0, total: 0,
  drones: new Map(), waypoints: new Map(), channel: null, events: [], messages: 0, fulls: 0, bytes: 0,
};
window.swarmot = S;

function droneColor(id) {       // distinct, stable hues (golden angle), dark enough for white text
  const h = (id * 137.508) % 360;
  return `hsl(${h.toFixed(0)}, 70%, 38%)`;
}

function fmt(v, digits = 0, unit = "") {
  return v === null || v === undefined ? "–" : `${Number(v).toFixed(digits)}${unit}`;
}

function apply(snap) {
  S.messages += 1;
  if (snap.full) {
    S.fulls += 1;
    S.mission = snap.mission;
    S.drones = new Map();
    S.events = [];
    document.getElementById("timeline").textContent = "";
    rowsFor = null;
  }
  S.t = snap.t; S.elapsed = snap.elapsed_s; S.strategy = snap.strategy;
  S.visited = snap.visited; S.total = snap.total; S.channel = snap.channel;
  for (const d of snap.drones) {
    const old = S.drones.get(d.id);
    let track = d.track;
    if (old && !snap.full) {
      track = old.track.concat(d.track);
      if (track.length > TRACK_MAX) track = track.slice(track.length - TRACK_MAX);
    }
    S.drones.set(d.id, Object.assign({}, d, { track }));
  }
  S.waypoints = new Map(snap.waypoints.map((w) => [w.id, w]));
  if (snap.events.length) {
    S.events = S.events.concat(snap.events);
    addTimeline(snap.events);
  }
  render();
}

// ------------------------------------------------------------------------------ the map

const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
let view = null;  // {scale, cx, cy, w, h}: mission metres -> canvas pixels

function bounds(m) {
  const xs = [], ys = [];
  for (const z of m.fence.zones) {
    if (z.points) for (const [e, n] of z.points) { xs.push(e); ys.push(n); }
    else { xs.push(z.center[0] - z.radius_m, z.center[0] + z.radius_m); ys.push(z.center[1] - z.radius_m, z.center[1] + z.radius_m); }
  }
  for (const w of m.waypoints) { xs.push(w.east); ys.push(w.north); }
  for (const l of m.launch) { xs.push(l.east); ys.push(l.north); }
  return { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) };
}

function fit() {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  if (!S.mission) return null;
  const b = bounds(S.mission);
  const pad = 36;
  const spanX = Math.max(b.x1 - b.x0, 1), spanY = Math.max(b.y1 - b.y0, 1);
  const scale = Math.min((w - 2 * pad) / spanX, (h - 2 * pad) / spanY);
  return { scale, cx: (b.x0 + b.x1) / 2, cy: (b.y0 + b.y1) / 2, w, h };
}

function px(e, n) {
  return [view.w / 2 + (e - view.cx) * view.scale, view.h / 2 - (n - view.cy) * view.scale];
}

function niceStep(metres) {
  const p = Math.pow(10, Math.floor(Math.log10(metres)));
  for (const k of [1, 2, 5, 10]) if (k * p >= metres) return k * p;
  return 10 * p;
}

function drawGrid() {
  const step = niceStep(80 / view.scale);  // a line every >= 80 px
  ctx.strokeStyle = "#e6eaee"; ctx.lineWidth = 1; ctx.beginPath();
  const e0 = view.cx - view.w / 2 / view.scale, e1 = view.cx + view.w / 2 / view.scale;
  const n0 = view.cy - view.h / 2 / view.scale, n1 = view.cy + view.h / 2 / view.scale;
  for (let e = Math.ceil(e0 / step) * step; e <= e1; e += step) { const [x] = px(e, 0); ctx.moveTo(x, 0); ctx.lineTo(x, view.h); }
  for (let n = Math.ceil(n0 / step) * step; n <= n1; n += step) { const [, y] = px(0, n); ctx.moveTo(0, y); ctx.lineTo(view.w, y); }
  ctx.stroke();
  // scale bar and north arrow
  const bar = step * view.scale, x = view.w - bar - 20, y = view.h - 18;
  ctx.strokeStyle = "#1d2733"; ctx.lineWidth = 2; ctx.beginPath();
  ctx.moveTo(x, y); ctx.lineTo(x + bar, y); ctx.moveTo(x, y - 4); ctx.lineTo(x, y + 4); ctx.moveTo(x + bar, y - 4); ctx.lineTo(x + bar, y + 4);
  ctx.stroke();
  ctx.fillStyle = "#1d2733"; ctx.font = "11px system-ui, sans-serif"; ctx.textAlign = "center";
  ctx.fillText(`${step} m`, x + bar / 2, y - 6);
  ctx.fillText("N ↑", view.w - 24, 18);
}

function drawFence() {
  for (const z of S.mission.fence.zones) {
    ctx.beginPath();
    if (z.points) {
      z.points.forEach(([e, n], i) => { const [x, y] = px(e, n); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      ctx.closePath();
    } else {
      const [x, y] = px(z.center[0], z.center[1]);
      ctx.arc(x, y, z.radius_m * view.scale, 0, 2 * Math.PI);
    }
    ctx.setLineDash([7, 5]); ctx.lineWidth = 2;
    ctx.strokeStyle = z.inclusion ? "#2e7d32" : "#c62828";
    ctx.fillStyle = z.inclusion ? "rgba(46,125,50,0.04)" : "rgba(198,40,40,0.10)";
    ctx.fill(); ctx.stroke(); ctx.setLineDash([]);
  }
}

function wpState(w) {
  if (w.state === "visited") return w.reading !== null && w.reading > 0 ? "found" : "visited";
  return w.state;
}

function minSpacingPx(points) {
  let best = Infinity;
  for (let i = 0; i < points.length; i++)
    for (let j = i + 1; j < points.length; j++)
      best = Math.min(best, Math.hypot(points[i][0] - points[j][0], points[i][1] - points[j][1]));
  return best;
}

let spacingCache = { key: "", value: Infinity };

function drawWaypoints() {
  const ws = S.mission.waypoints;
  const pts = ws.map((w) => px(w.east, w.north));
  const key = `${view.w}x${view.h}`;
  if (spacingCache.key !== key) spacingCache = { key, value: minSpacingPx(pts) };
  const r = Math.max(4, Math.min(9, spacingCache.value * 0.28));
  const labels = spacingCache.value >= 13;
  ctx.font = `${spacingCache.value >= 20 ? 11 : 9}px system-ui, sans-serif`;
  ws.forEach((w, i) => {
    const live = S.waypoints.get(w.id) || { state: "free", reading: null };
    const st = wpState(live);
    const [x, y] = pts[i];
    const rr = r * (0.75 + 0.25 * Math.min(2, w.importance || 1));
    ctx.beginPath(); ctx.arc(x, y, rr, 0, 2 * Math.PI);
    ctx.fillStyle = COLORS[st]; ctx.fill();
    ctx.lineWidth = st === "free" ? 1.2 : 1.6; ctx.strokeStyle = EDGES[st]; ctx.stroke();
    if (st === "claimed" && live.claimed_by && live.claimed_by.length) {
      ctx.beginPath(); ctx.arc(x, y, rr + 2.5, 0, 2 * Math.PI);
      ctx.lineWidth = 2; ctx.strokeStyle = droneColor(live.claimed_by[0]); ctx.stroke();
    }
    if (labels) {
      ctx.fillStyle = "#3b4754"; ctx.textAlign = "left"; ctx.textBaseline = "middle";
      ctx.fillText(String(w.id), x + rr + 2, y - rr);
    }
  });
}

function drawLaunch() {
  ctx.fillStyle = "#9aa5b1";
  for (const l of S.mission.launch) { const [x, y] = px(l.east, l.north); ctx.fillRect(x - 2, y - 2, 4, 4); }
}

function drawTracks() {
  for (const d of S.drones.values()) {
    const t = d.track;
    if (!t || t.length < 2) continue;
    ctx.strokeStyle = droneColor(d.id); ctx.lineWidth = 2;
    const chunks = 6, per = Math.ceil(t.length / chunks);  // older chunks fainter
    for (let c = 0; c < chunks; c++) {
      const a = c * per, b = Math.min(t.length - 1, (c + 1) * per);
      if (b <= a) continue;
      ctx.globalAlpha = 0.12 + 0.6 * ((c + 1) / chunks);
      ctx.beginPath();
      for (let i = a; i <= b; i++) { const [x, y] = px(t[i][0], t[i][1]); if (i === a) ctx.moveTo(x, y); else ctx.lineTo(x, y); }
      ctx.stroke();
    }
    ctx.globalAlpha = 1;
  }
}

function drawDrones() {
  const wps = new Map(S.mission.waypoints.map((w) => [w.id, w]));
  // heading lines first, then markers on top
  for (const d of S.drones.values()) {
    if (d.east === null || d.target === null || d.target === undefined) continue;
    const w = wps.get(d.target);
    if (!w) continue;
    const [x0, y0] = px(d.east, d.north), [x1, y1] = px(w.east, w.north);
    ctx.setLineDash([4, 4]); ctx.lineWidth = 1.3; ctx.strokeStyle = droneColor(d.id);
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke(); ctx.setLineDash([]);
  }
  ctx.font = "bold 10px system-ui, sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
  for (const d of S.drones.values()) {
    if (d.east === null) continue;
    const [x, y] = px(d.east, d.north);
    const label = String(d.id);
    const wBox = Math.max(16, ctx.measureText(label).width + 6);
    ctx.globalAlpha = d.in_air ? 1 : 0.55;
    ctx.fillStyle = droneColor(d.id);
    ctx.strokeStyle = d.link === "lost" || d.radio_quiet ? "#ff1744" : "#ffffff";
    ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.roundRect(x - wBox / 2, y - 8, wBox, 16, 4); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#ffffff"; ctx.fillText(label, x, y + 0.5);
    ctx.globalAlpha = 1;
  }
}

function drawMap() {
  view = fit();
  ctx.clearRect(0, 0, canvas.clientWidth, canvas.clientHeight);
  if (!view) return;
  drawGrid(); drawFence(); drawLaunch(); drawTracks(); drawWaypoints(); drawDrones();
}

// ------------------------------------------------------------------------------ panels

let rowsFor = null;  // the drone ids the grid has rows for

function buildGrid() {
  const body = document.querySelector("#grid tbody");
  body.textContent = "";
  const ids = [...S.drones.keys()].sort((a, b) => a - b);
  for (const id of ids) {
    const tr = document.createElement("tr");
    tr.dataset.drone = String(id);
    for (const k of ["uav", "phase", "target", "batt", "link", "alt", "done", "companion"]) {
      const td = document.createElement("td"); td.className = k; tr.appendChild(td);
    }
    tr.children[0].textContent = String(id);
    tr.children[0].style.borderLeftColor = droneColor(id);
    const td = document.createElement("td");
    const b = document.createElement("button");
    b.type = "button"; b.className = "land"; b.textContent = "land";
    b.addEventListener("click", () => {
      if (confirm(`Land UAV ${id} where it is now?`)) command("/control/land", { drone: id });
    });
    td.appendChild(b); tr.appendChild(td);
    body.appendChild(tr);
  }
  rowsFor = ids.join(",");
  document.body.classList.toggle("many", ids.length > 20);  // compact rows: 50 drones fit
}

function renderGrid() {
  const ids = [...S.drones.keys()].sort((a, b) => a - b).join(",");
  if (ids !== rowsFor) buildGrid();
  for (const tr of document.querySelectorAll("#grid tbody tr")) {
    const d = S.drones.get(Number(tr.dataset.drone));
    if (!d) continue;
    const c = tr.children;
    c[1].textContent = d.phase || (d.mode ? d.mode.toLowerCase() : "–");
    c[2].textContent = d.target === null || d.target === undefined ? "–" : `WP${d.target}`;
    c[3].textContent = fmt(d.battery_pct, 0, "%");
    c[3].classList.toggle("low", d.battery_pct !== null && d.battery_pct < 25);
    const quiet = d.radio_quiet ? `quiet ${fmt(d.radio_age_s, 0, " s")}` : null;
    c[4].textContent = d.link === "lost" ? "LOST" : quiet || (d.link || "–");
    c[4].classList.toggle("lost", d.link === "lost" || !!d.radio_quiet);
    c[5].textContent = fmt(d.up, 1, " m");
    c[6].textContent = String(d.visited);
    const companion = d.in_swarm === false && d.companion === "running" ? "out of swarm" : d.companion;
    c[7].textContent = companion.replace(/ \(.*$/, "");  // "exit 10"; the reason on hover
    c[7].title = companion;
    tr.classList.toggle("quiet", d.companion.startsWith("exit"));
  }
}

function renderChannel() {
  const c = S.channel;
  if (!c) return;
  const rej = Object.entries(c.rejected);
  const closest = c.closest ? `${c.closest.distance_m.toFixed(1)} m (UAV ${c.closest.drones.join(" & ")}, +${fmt(c.closest.t - (S.t - (S.elapsed || 0)), 0, " s")})` : "–";
  const items = [
    ["datagrams/s", fmt(c.datagrams_per_s, 1) + (c.heard_age_s > 2 ? ` (last ${fmt(c.heard_age_s, 0, " s")} ago)` : "")],
    ["accepted", String(c.accepted)],
    ["latency p50", fmt(c.latency.p50_s === null ? null : c.latency.p50_s * 1000, 1, " ms")],
    ["latency p99", fmt(c.latency.p99_s === null ? null : c.latency.p99_s * 1000, 1, " ms")],
    ["rejected", rej.length ? rej.map(([k, v]) => `${k} ${v}`).join(", ") : "none"],
    ["silent", c.silent.length ? c.silent.map((d) => `UAV ${d}`).join(", ") : "none"],
    ["closest", closest], ["latency max", fmt(c.latency_all.max_s === null ? null : c.latency_all.max_s * 1000, 0, " ms")],
  ];
  const dl = document.getElementById("channel-stats");
  dl.textContent = "";
  for (const [k, v] of items) {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = v; dd.dataset.key = k;
    dl.append(dt, dd);
  }
}

function addTimeline(events) {
  const ol = document.getElementById("timeline");
  const t0 = S.t - (S.elapsed || 0);
  for (const e of events) {
    const li = document.createElement("li");
    li.className = `k-${e.kind}`;
    const when = document.createElement("span"); when.className = "when"; when.textContent = `+${(e.t - t0).toFixed(1)} s`;
    li.append(when, document.createTextNode(" " + e.text));
    ol.insertBefore(li, ol.firstChild);
  }
  while (ol.children.length > TIMELINE_MAX) ol.removeChild(ol.lastChild);
}

function renderHeader() {
  const m = S.mission;
  document.getElementById("mission").textContent = m ? `${m.name}${S.strategy ? " · " + S.strategy : ""}` : "–";
  document.getElementById("clock").textContent = S.elapsed === null ? "waiting" : `${S.elapsed.toFixed(0)} s`;
  document.getElementById("progress").textContent = `visited ${S.visited}/${S.total}`;
  const n = { free: 0, claimed: 0, visited: 0 };
  for (const w of S.waypoints.values()) n[w.state] = (n[w.state] || 0) + 1;
  const air = [...S.drones.values()].filter((d) => d.in_air).length;
  document.getElementById("wpcounts").textContent = `free ${n.free} · claimed ${n.claimed} · visited ${n.visited} · ${air}/${S.drones.size} airborne`;
}

function render() {
  renderHeader(); drawMap(); renderGrid(); renderChannel();
}

// ------------------------------------------------------------------------------ commands

async function command(path, body) {
  const out = document.getElementById("command-result");
  out.className = ""; out.textContent = "sending…";
  try {
    const r = await fetch(path, {
      method: "POST", headers: { "Content-Type": "application/json", "X-Swarmot-Token": TOKEN },
      body: JSON.stringify(body),
    });
    const j = await r.json().catch(() => ({ ok: false, text: `HTTP ${r.status}` }));
    out.className = r.ok && j.ok ? "ok" : "fail";
    out.textContent = j.text || `HTTP ${r.status}`;
  } catch (err) {
    out.className = "fail"; out.textContent = `not sent: ${err}`;
  }
}

document.getElementById("return-all").addEventListener("click", () => {
  if (confirm("Send every drone back to launch now?")) command("/control/return_all", {});
});

// ------------------------------------------------------------------------------ the stream

function connect() {
  const conn = document.getElementById("conn");
  const es = new EventSource("/events");
  es.onopen = () => { conn.textContent = "live"; conn.className = "ok"; };
  es.onmessage = (m) => { S.bytes += m.data.length + 8; apply(JSON.parse(m.data)); };  // + "data: " and "\n\n"
  es.onerror = () => { conn.textContent = "reconnecting…"; conn.className = "bad"; };
}

window.addEventListener("resize", () => { spacingCache.key = ""; if (S.mission) drawMap(); });
connect();
