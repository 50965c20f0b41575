// gcsplan serve: the map page. It edits one mission document (the mission YAML schema) and re-plans it on
// the server after every edit; the latest edit wins (older requests are aborted, the server discards them).
"use strict";

const EARTH_M = 6371000.0;
const HANDLE_PX = 55;
const S = {            // the page's state (window.gcsplan, read by the browser test)
  doc: null, source: "mission.yaml", autopilot: "ardupilot", config: null,
  client: Math.random().toString(36).slice(2) + Date.now().toString(36),
  seq: 0, drawnSeq: -1, planCount: 0, inFlight: null, lastPlan: null, lastError: "",
  editStart: {}, lastDragToDrawMs: null, dragToDrawMs: [], serverMs: [], roundTripMs: [], selected: null, mode: null,
  tileErrors: 0, tileLoads: 0, baseMap: "none",
  liveDrag: new URLSearchParams(location.search).get("live") !== "0",   // plan while dragging too
};
window.gcsplan = S;

// --- geometry on the sphere -------------------------------------------------------------------------------
const rad = (d) => d * Math.PI / 180, deg = (r) => r * 180 / Math.PI;
function destination(lat, lon, bearingDeg, distM) {
  const d = distM / EARTH_M, b = rad(bearingDeg), p1 = rad(lat), l1 = rad(lon);
  const p2 = Math.asin(Math.sin(p1) * Math.cos(d) + Math.cos(p1) * Math.sin(d) * Math.cos(b));
  const l2 = l1 + Math.atan2(Math.sin(b) * Math.sin(d) * Math.cos(p1), Math.cos(d) - Math.sin(p1) * Math.sin(p2));
  return [deg(p2), ((deg(l2) + 540) % 360) - 180];
}
function bearing(lat1, lon1, lat2, lon2) {
  const p1 = rad(lat1), p2 = rad(lat2), dl = rad(lon2 - lon1);
  const y = Math.sin(dl) * Math.cos(p2), x = Math.cos(p1) * Math.sin(p2) - Math.sin(p1) * Math.cos(p2) * Math.cos(dl);
  return (deg(Math.atan2(y, x)) + 360) % 360;
}
function distance(lat1, lon1, lat2, lon2) {
  const p1 = rad(lat1), p2 = rad(lat2), dp = p2 - p1, dl = rad(lon2 - lon1);
  const a = Math.sin(dp / 2) ** 2 + Math.cos(p1) * Math.cos(p2) * Math.sin(dl / 2) ** 2;
  return 2 * EARTH_M * Math.asin(Math.min(1, Math.sqrt(a)));
}
const round = (v, n) => Math.round(v * 10 ** n) / 10 ** n;
const fmtM = (m) => (m == null ? "-" : (Math.abs(m) >= 10000 ? (m / 1000).toFixed(2) + " km" : m.toFixed(1) + " m"));

// --- the map ------------------------------------------------------------------------------------------------
const map = L.map("map", { zoomControl: true, preferCanvas: false });
map.createPane("zones").style.zIndex = 350;   // under the path, the waypoints and the track
const graticule = L.layerGroup();
const resultLayer = L.layerGroup().addTo(map);
const editLayer = L.layerGroup().addTo(map);
const $ = (id) => document.getElementById(id);

function metresPerPixel(lat) {
  return 40075016.686 * Math.cos(rad(lat)) / 2 ** (map.getZoom() + 8);
}

function drawGraticule() {
  graticule.clearLayers();
  const b = map.getBounds(), span = Math.max(b.getNorth() - b.getSouth(), 1e-6);
  const steps = [30, 10, 5, 2, 1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0005];
  const step = steps.find((s) => span / s >= 4) || 0.0005;
  const style = { color: "#999", weight: 1, opacity: 0.6, interactive: false };
  for (let la = Math.floor(b.getSouth() / step) * step; la <= b.getNorth(); la += step) {
    graticule.addLayer(L.polyline([[la, b.getWest()], [la, b.getEast()]], style));
  }
  for (let lo = Math.floor(b.getWest() / step) * step; lo <= b.getEast(); lo += step) {
    graticule.addLayer(L.polyline([[b.getSouth(), lo], [b.getNorth(), lo]], style));
  }
}

function useGraticule(why) {
  S.baseMap = "graticule";
  if (!map.hasLayer(graticule)) graticule.addTo(map);
  drawGraticule();
  map.on("moveend", drawGraticule);
  map.attributionControl.addAttribution("graticule" + (why ? " (" + why + ")" : ""));
}

function setupBaseMap(cfg) {
  if (!cfg.tiles_url) { useGraticule("no tile source"); return; }
  const tiles = L.tileLayer(cfg.tiles_url, {
    attribution: cfg.tiles_attribution, maxZoom: cfg.tiles_max_zoom || 19, minZoom: cfg.tiles_min_zoom || 0,
  });
  S.baseMap = "tiles";
  tiles.on("tileload", () => { S.tileLoads += 1; });
  tiles.on("tileerror", () => {
    S.tileErrors += 1;
    if (S.tileLoads === 0 && S.tileErrors >= 2 && S.baseMap === "tiles") {
      map.removeLayer(tiles);
      useGraticule("tiles unreachable");
    }
  });
  tiles.addTo(map);
}

// the wind arrow (the direction the wind blows to)
const WindControl = L.Control.extend({
  onAdd() { this._div = L.DomUtil.create("div", "wind-arrow"); this._div.id = "wind"; return this._div; },
  show(wind) {
    if (!wind) { this._div.innerHTML = "no wind"; return; }
    const to = (wind.from_deg + 180) % 360;
    this._div.innerHTML = `<svg width="40" height="40" viewBox="-20 -20 40 40"><g transform="rotate(${to})">` +
      `<line x1="0" y1="14" x2="0" y2="-12" stroke="#1e5ac8" stroke-width="3"/>` +
      `<polygon points="0,-17 -6,-7 6,-7" fill="#1e5ac8"/></g></svg><br>${wind.speed_m_s} m/s from ${wind.from_deg}°`;
  },
});
const windControl = new WindControl({ position: "topleft" });
windControl.addTo(map);

// --- the editable mission -----------------------------------------------------------------------------------
function poseIcon(kind) {
  return L.divIcon({ className: "pose-icon pose-" + kind, iconSize: [16, 16], iconAnchor: [8, 8] });
}
const handleIcon = (kind) => L.divIcon({ className: "handle-icon heading-" + kind, iconSize: [10, 10],
  iconAnchor: [5, 5] });
const zoneHandleIcon = (cls) => L.divIcon({ className: "zone-handle " + cls, iconSize: [12, 12], iconAnchor: [6, 6] });

function zones() { return S.doc.no_fly_zones || (S.doc.no_fly_zones = []); }
function margin() { return Number(S.doc.safety_margin_m) || 0; }
function uniqueName(base) {
  const used = new Set(zones().map((z) => z.name));
  for (let i = 1; ; i++) { if (!used.has(base + "-" + i)) return base + "-" + i; }
}

function editStarted(key) { S.editStart[key] = performance.now(); }

function commit(t0) {
  renderEdit();
  requestPlan(t0);
}
S.replan = () => commit(performance.now());   // after an edit of S.doc from outside (the tools, the console)

function addPose(pose, kind, label, index) {
  const marker = L.marker([pose.lat_deg, pose.lon_deg], { icon: poseIcon(kind), draggable: true, title: label,
    zIndexOffset: 1000, autoPan: true });
  marker.addTo(editLayer);
  let handle = null, line = null;
  const handlePos = () => destination(pose.lat_deg, pose.lon_deg, pose.heading_deg,
    metresPerPixel(pose.lat_deg) * HANDLE_PX);
  if (pose.heading_deg != null) {
    line = L.polyline([[pose.lat_deg, pose.lon_deg], handlePos()], { color: "#333", weight: 2, interactive: false })
      .addTo(editLayer);
    handle = L.marker(handlePos(), { icon: handleIcon(kind), draggable: true, title: label + " heading" })
      .addTo(editLayer);
    handle.on("drag", (e) => {
      const p = e.target.getLatLng();
      pose.heading_deg = round(bearing(pose.lat_deg, pose.lon_deg, p.lat, p.lng), 2) % 360;
      line.setLatLngs([[pose.lat_deg, pose.lon_deg], [p.lat, p.lng]]);
      livePlan();
    });
    handle.on("dragend", () => commit(performance.now()));
  }
  marker.on("drag", (e) => {
    const p = e.target.getLatLng();
    pose.lat_deg = round(p.lat, 7); pose.lon_deg = round(p.lng, 7);
    if (handle) { handle.setLatLng(handlePos()); line.setLatLngs([[pose.lat_deg, pose.lon_deg], handlePos()]); }
    livePlan();
  });
  marker.on("dragend", () => commit(performance.now()));
  if (kind === "via") {
    marker.on("contextmenu", () => { S.doc.via.splice(index, 1); if (!S.doc.via.length) delete S.doc.via; commit(); });
  }
  marker.bindTooltip(label + (pose.heading_deg != null ? ` ${pose.heading_deg}°` : ""), { direction: "top" });
}

function zoneCentre(z) {
  if (!z.vertices) return [z.lat_deg, z.lon_deg];
  const n = z.vertices.length;
  return [z.vertices.reduce((s, v) => s + v[0], 0) / n, z.vertices.reduce((s, v) => s + v[1], 0) / n];
}

function addZone(z, i) {
  const selected = S.selected === i;
  const style = { color: "#c00", weight: selected ? 3 : 2, fillColor: "#c00", fillOpacity: selected ? 0.3 : 0.18,
    className: "zone" + (selected ? " zone-selected" : ""), pane: "zones" };
  let shape, ring = null;
  if (z.vertices) {
    shape = L.polygon(z.vertices, style);
  } else {
    shape = L.circle([z.lat_deg, z.lon_deg], { ...style, radius: z.radius_m });
    if (margin() > 0) {
      ring = L.circle([z.lat_deg, z.lon_deg], { radius: z.radius_m + margin(), color: "#c00", weight: 1,
        dashArray: "4 4", fill: false, interactive: false, className: "margin-ring", pane: "zones" }).addTo(editLayer);
    }
  }
  shape.addTo(editLayer).bindTooltip(z.name, { sticky: true });
  shape.on("click", (e) => { L.DomEvent.stopPropagation(e); S.selected = i; renderEdit(); });
  if (!selected) return;
  const centre = L.marker(zoneCentre(z), { icon: zoneHandleIcon("zone-centre"), draggable: true,
    title: z.name + " centre" })
    .addTo(editLayer);
  let start = null, edge = null;
  centre.on("dragstart", () => { start = centre.getLatLng(); });
  centre.on("drag", () => {
    const p = centre.getLatLng();
    if (z.vertices) {
      const dlat = p.lat - start.lat, dlon = p.lng - start.lng;
      shape.setLatLngs(z.vertices.map((v) => [v[0] + dlat, v[1] + dlon]));
    } else {
      shape.setLatLng(p); if (ring) ring.setLatLng(p);
      if (edge) edge.setLatLng(destination(p.lat, p.lng, 90, z.radius_m));
    }
  });
  centre.on("dragend", () => {
    const p = centre.getLatLng();
    if (z.vertices) {
      const dlat = p.lat - start.lat, dlon = p.lng - start.lng;
      z.vertices = z.vertices.map((v) => [round(v[0] + dlat, 7), round(v[1] + dlon, 7)]);
    } else { z.lat_deg = round(p.lat, 7); z.lon_deg = round(p.lng, 7); }
    commit(performance.now());
  });
  if (!z.vertices) {
    edge = L.marker(destination(z.lat_deg, z.lon_deg, 90, z.radius_m), { icon: zoneHandleIcon("zone-radius"),
      draggable: true, title: z.name + " radius" }).addTo(editLayer);
    edge.on("drag", () => {
      const p = edge.getLatLng();
      z.radius_m = Math.max(1, round(distance(z.lat_deg, z.lon_deg, p.lat, p.lng), 1));
      shape.setRadius(z.radius_m); if (ring) ring.setRadius(z.radius_m + margin());
    });
    edge.on("dragend", () => commit(performance.now()));
  }
}

function renderEdit() {
  editLayer.clearLayers();
  if (!S.doc) return;
  zones().forEach(addZone);
  (S.doc.via || []).forEach((v, i) => addPose(v, "via", "via " + (i + 1), i));
  addPose(S.doc.start, "start", "start");
  addPose(S.doc.goal, "goal", "goal");
  $("delete-zone").disabled = S.selected == null;
  $("mission-name").textContent = S.doc.name || "";
  $("source").textContent = S.source;
  windControl.show(S.doc.wind);
}

// --- planning -----------------------------------------------------------------------------------------------
function headers() {
  return { "Content-Type": "application/json", "X-Gcsplan-Client": S.client, "X-Gcsplan-Seq": String(S.seq) };
}
function query() {
  return `autopilot=${encodeURIComponent(S.autopilot)}&source=${encodeURIComponent(S.source)}`;
}

function showError(message) {
  S.lastError = message || "";
  const box = $("error");
  box.textContent = message ? "error: " + message : "";
  box.hidden = !message;
}
function setStatus(text, cls) { const s = $("status"); s.textContent = text; s.className = "status " + (cls || ""); }

let lastLive = 0;
function livePlan() {   // while dragging: at most one plan in flight, a few per second
  const now = performance.now();
  if (!S.liveDrag || S.inFlight || now - lastLive < 150) return;
  lastLive = now;
  requestPlan(null);
}

async function requestPlan(t0) {
  const text = JSON.stringify(S.doc), key = query() + "\n" + text;
  if (S.inFlight && S.inFlightKey === key) {   // the plan of this very mission is on its way (a drag's last move)
    if (t0 != null) S.editStart[S.seq] = t0;
    return;
  }
  S.seq += 1;
  const seq = S.seq;
  if (t0 != null) S.editStart[seq] = t0;
  if (S.inFlight) S.inFlight.abort();
  const ctl = new AbortController();
  S.inFlight = ctl; S.inFlightKey = key;
  setStatus("planning", "busy");
  let resp, body;
  const sent = performance.now();
  try {
    resp = await fetch("/api/plan?geojson=lite&" + query(), { method: "POST", headers: headers(), body: text,
      signal: ctl.signal });
    body = await resp.json();
    S.lastRoundTripMs = performance.now() - sent;
  } catch (err) {
    if (err.name === "AbortError") return;
    if (S.inFlight === ctl) S.inFlight = null;
    showError("the server did not answer: " + err.message); setStatus("offline", "failed");
    return;
  }
  if (S.inFlight === ctl) S.inFlight = null;
  if (seq !== S.seq || (body && body.stale)) return;   // a later edit wins
  if (!resp.ok) {
    resultLayer.clearLayers();
    showError(body.error); setStatus("invalid", "failed"); S.drawnSeq = seq; S.planCount += 1;
    $("summary").innerHTML = "";
    return;
  }
  drawPlan(body, seq);
}

function drawPlan(plan, seq) {
  S.lastPlan = plan;
  resultLayer.clearLayers();
  if (plan.trajectory.length) {
    L.polyline(plan.trajectory, { color: "#1e5ac8", weight: 3, className: "plan-path", interactive: false })
      .addTo(resultLayer);
  }
  if (plan.flown.length) {
    L.polyline(plan.flown, { color: "#e08a00", weight: 2, dashArray: "6 4", className: "flown-track",
      interactive: false }).addTo(resultLayer);
  }
  for (const it of plan.items) {
    if (it.lat_deg === 0 && it.lon_deg === 0) continue;
    L.circleMarker([it.lat_deg, it.lon_deg], { radius: 4, color: "#111", weight: 1, fillColor: "#ffd400",
      fillOpacity: 1, className: "waypoint" }).bindTooltip(`${it.seq} ${it.command_name}`).addTo(resultLayer);
  }
  for (const f of (plan.geojson ? plan.geojson.features : [])) {
    const p = f.properties;
    if (p.kind === "final_loiter") {
      L.geoJSON(f, { style: { color: "#1e5ac8", weight: 1, dashArray: "2 4" }, interactive: false }).addTo(resultLayer);
    } else if (p.kind === "margin" && p.shape === "polygon") {
      L.geoJSON(f, { style: { color: "#c00", weight: 1, dashArray: "4 4", fill: false }, interactive: false })
        .addTo(resultLayer);
    }
  }
  const m = plan.metrics;
  if (m && m.min_clearance_lat_deg != null) {
    L.circleMarker([m.min_clearance_lat_deg, m.min_clearance_lon_deg], { radius: 7, color: "#c00", weight: 2,
      fill: false, className: "min-clearance" })
      .bindTooltip(`min clearance ${fmtM(m.min_clearance_m)} to ${m.min_clearance_zone}`).addTo(resultLayer);
  }
  showError(plan.error);
  setStatus(plan.status, plan.solved && plan.exported ? "solved" : "failed");
  $("summary").innerHTML = "";
  for (const [k, v] of plan.summary) {
    const tr = document.createElement("tr");
    const a = document.createElement("td"), b = document.createElement("td");
    a.textContent = k; b.textContent = v; tr.append(a, b); $("summary").append(tr);
  }
  $("warnings").innerHTML = "";
  for (const w of plan.warnings) { const li = document.createElement("li"); li.textContent = w; $("warnings").append(li); }
  S.drawnSeq = seq;
  S.planCount += 1;
  const t0 = S.editStart[seq];
  if (t0 != null) {
    requestAnimationFrame(() => setTimeout(() => {
      S.lastDragToDrawMs = performance.now() - t0; S.dragToDrawMs.push(S.lastDragToDrawMs);
      S.serverMs.push(plan.time_ms); S.roundTripMs.push(S.lastRoundTripMs);
    }, 0));
  }
}

// --- files: drop, open, download, upload --------------------------------------------------------------------
async function dropFile(file) {
  const ac = S.doc.aircraft || {};
  const params = new URLSearchParams({ name: file.name });
  for (const z of zones()) params.append("taken", z.name);
  if (ac.min_turn_radius_m != null) params.set("min_turn_radius_m", ac.min_turn_radius_m);
  if (ac.cruise_speed_m_s != null) params.set("cruise_speed_m_s", ac.cruise_speed_m_s);
  if (S.doc.safety_margin_m != null) params.set("safety_margin_m", S.doc.safety_margin_m);
  const resp = await fetch("/api/drop?" + params, { method: "POST", body: await file.arrayBuffer() });
  const body = await resp.json();
  if (!resp.ok) { showError(body.error); setStatus("file refused", "failed"); return; }
  if (body.kind === "mission") {
    S.doc = body.document; S.source = body.source; S.selected = null;
    fitMission();
  } else {
    zones().push(...body.zones);
  }
  $("warnings").innerHTML = "";
  commit(performance.now());
}

async function dropFiles(files) { for (const f of files) await dropFile(f); }

window.addEventListener("dragover", (e) => { e.preventDefault(); $("drop-overlay").hidden = false; });
window.addEventListener("dragleave", () => { $("drop-overlay").hidden = true; });
window.addEventListener("drop", (e) => {
  e.preventDefault(); $("drop-overlay").hidden = true;
  if (e.dataTransfer && e.dataTransfer.files.length) dropFiles(Array.from(e.dataTransfer.files));
});
$("file-input").addEventListener("change", (e) => { dropFiles(Array.from(e.target.files)); e.target.value = ""; });

async function download(kind) {
  const resp = await fetch(`/api/export/${kind}?` + query(), { method: "POST", headers: headers(),
    body: JSON.stringify(S.doc) });
  if (!resp.ok) { const body = await resp.json(); showError(body.error); return; }
  const cd = resp.headers.get("Content-Disposition") || "";
  const name = (cd.match(/filename="([^"]+)"/) || [null, "download"])[1];
  const url = URL.createObjectURL(await resp.blob());
  const a = document.createElement("a");
  a.href = url; a.download = name; document.body.append(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
document.querySelectorAll("button.download").forEach((b) => b.addEventListener("click", () => download(b.dataset.kind)));

$("upload").addEventListener("click", async () => {
  $("upload-result").textContent = "uploading to " + S.config.connect + " …";
  const resp = await fetch("/api/upload?" + query(), { method: "POST", headers: headers(), body: JSON.stringify(S.doc) });
  const body = await resp.json();
  if (!resp.ok) {
    showError(body.error + (body.vehicle_state ? "; vehicle mission: " + body.vehicle_state : ""));
    $("upload-result").textContent = "upload failed";
    return;
  }
  $("upload-result").textContent = `uploaded ${body.mission_items} items to ${body.url}; read-back: ${body.readback}`;
});

// --- editing modes ------------------------------------------------------------------------------------------
$("add-zone").addEventListener("click", () => { S.mode = "zone"; setStatus("click to place a zone", "busy"); });
$("add-via").addEventListener("click", () => { S.mode = "via"; setStatus("click to place a via point", "busy"); });
$("delete-zone").addEventListener("click", deleteSelected);
document.addEventListener("keydown", (e) => { if (e.key === "Delete" && S.selected != null) deleteSelected(); });
function deleteSelected() {
  if (S.selected == null) return;
  zones().splice(S.selected, 1); S.selected = null; commit(performance.now());
}
map.on("click", (e) => {
  const { lat, lng } = e.latlng;
  if (S.mode === "zone") {
    const r = Number((S.doc.aircraft || {}).min_turn_radius_m) || 100;
    zones().push({ name: uniqueName("zone"), lat_deg: round(lat, 7), lon_deg: round(lng, 7), radius_m: round(2 * r, 1) });
    S.selected = zones().length - 1;
  } else if (S.mode === "via") {
    (S.doc.via || (S.doc.via = [])).push({ lat_deg: round(lat, 7), lon_deg: round(lng, 7) });
  } else {
    if (S.selected != null) { S.selected = null; renderEdit(); }
    return;
  }
  S.mode = null;
  commit(performance.now());
});
$("autopilot").addEventListener("change", (e) => { S.autopilot = e.target.value; requestPlan(null); });

function fitMission() {
  const pts = [[S.doc.start.lat_deg, S.doc.start.lon_deg], [S.doc.goal.lat_deg, S.doc.goal.lon_deg]];
  for (const z of zones()) {
    if (z.vertices) pts.push(...z.vertices);
    else {
      pts.push(destination(z.lat_deg, z.lon_deg, 0, z.radius_m), destination(z.lat_deg, z.lon_deg, 180, z.radius_m));
    }
  }
  for (const v of S.doc.via || []) pts.push([v.lat_deg, v.lon_deg]);
  map.fitBounds(L.latLngBounds(pts), { padding: [30, 30] });
}

async function start() {
  const cfg = await (await fetch("/api/config")).json();
  S.config = cfg; S.doc = cfg.document; S.source = cfg.source; S.autopilot = cfg.autopilot;
  for (const a of cfg.autopilots) {
    const o = document.createElement("option"); o.value = a; o.textContent = a; $("autopilot").append(o);
  }
  $("autopilot").value = S.autopilot;
  $("upload").hidden = !cfg.upload;
  if (cfg.upload) $("upload").title = "upload to " + cfg.connect + " and read it back";
  fitMission();
  setupBaseMap(cfg);
  renderEdit();
  map.on("zoomend", renderEdit);   // the heading handles keep their length on the screen
  requestPlan(performance.now());
}
start();
