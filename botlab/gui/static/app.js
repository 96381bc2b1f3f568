// botgui: the page. Draws what the server sends over /ws on one canvas, and sends the person's commands.
// No framework and no build step: plain DOM and canvas 2D, so the robot needs nothing from the internet.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const canvas = $("scene");
  const ctx = canvas.getContext("2d");
  const params = new URLSearchParams(location.search);
  const token = params.get("token");

  const COLORS = {
    robot: "#1e90ff", robotEdge: "#ffffff", truth: "#00c853", odometry: "#ff9800", reference: "#e040fb",
    particles: "#ff1744", lidar: "rgba(0, 230, 118, 0.22)", lidarHit: "#00e676", path: "#ff6d00",
    trail: "#2979ff", frontier: "#00e5ff", target: "#ffd600", goal: "#d500f9", tags: "#ffea00",
  };
  const LAYERS = ["map", "frontiers", "trail", "particles", "lidar", "path", "truth", "odometry", "tags"];
  const DEFAULT_OFF = new Set(["odometry"]);
  const ROBOT_RADIUS = 0.1; // m, as the planner's

  const S = {
    map: null, poses: {}, particles: null, lidar: null, path: null, frontiers: null, goal: null, trail: [],
    layers: {}, mode: "live", authed: false, gui: {}, drive: { vx: 0, wz: 0, source: "-" },
  };
  const view = { cx: 0, cy: 0, scale: 60, fitted: false };
  const stats = { frames: 0, fpsFrames: 0, fpsT0: performance.now(), fps: 0, bytes: 0, messages: 0,
                  latencies: [], received: [], drawMs: [], pendingRx: [], started: performance.now() };
  let ws = null;
  let dirty = true;

  // ---------- world <-> screen ----------
  function worldToScreen(x, y) {
    return [canvas.width / 2 + (x - view.cx) * view.scale, canvas.height / 2 - (y - view.cy) * view.scale];
  }
  function screenToWorld(px, py) {
    return [view.cx + (px - canvas.width / 2) / view.scale, view.cy - (py - canvas.height / 2) / view.scale];
  }
  function resize() {
    const r = canvas.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width)), h = Math.max(1, Math.round(r.height));
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; dirty = true; }
  }
  function fitMap() {
    // fit the known part of the map (at least 5 m across), not its whole, mostly unknown, extent
    const m = S.map;
    if (!m) return;
    let x0 = m.width, y0 = m.height, x1 = -1, y1 = -1;
    for (let i = 0; i < m.cells.length; i++) {
      if (m.cells[i] === 0) continue;
      const x = i % m.width, y = (i / m.width) | 0;
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
    if (x1 < 0) { x0 = 0; y0 = 0; x1 = m.width - 1; y1 = m.height - 1; }
    const cx = m.origin[0] + (x0 + x1 + 1) / 2 * m.res, cy = m.origin[1] + (y0 + y1 + 1) / 2 * m.res;
    const wm = Math.max(5, (x1 - x0 + 1) * m.res * 1.2), hm = Math.max(5, (y1 - y0 + 1) * m.res * 1.2);
    view.cx = cx; view.cy = cy;
    view.scale = Math.min(canvas.width / wm, canvas.height / hm);
    view.fitted = true; dirty = true;
  }

  // ---------- frames from the server ----------
  function parseBinary(buf) {
    const dv = new DataView(buf);
    const n = dv.getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    let off = 4 + n; off += (4 - (off % 4)) % 4;
    return [header, off];
  }

  function onMap(h, buf, off) {
    if (h.full) {
      const cells = new Int8Array(buf.slice(off, off + h.width * h.height));
      const layer = document.createElement("canvas");
      layer.width = h.width; layer.height = h.height;
      const lctx = layer.getContext("2d");
      const img = lctx.createImageData(h.width, h.height);
      S.map = { width: h.width, height: h.height, origin: h.origin, res: h.res, cells, layer, lctx, img, utime: h.utime };
      for (let i = 0; i < cells.length; i++) paintCell(i, cells[i]);
      lctx.putImageData(img, 0, 0);
      S.map.version = 0;
      if (!view.fitted) fitMap();
    } else if (S.map) {
      const m = S.map;
      const idx = new Uint32Array(buf, off, h.n);
      const vals = new Int8Array(buf, off + 4 * h.n, h.n);
      for (let k = 0; k < h.n; k++) { m.cells[idx[k]] = vals[k]; paintCell(idx[k], vals[k]); }
      m.lctx.putImageData(m.img, 0, 0);
      m.utime = h.utime; m.version++;
    }
  }
  function paintCell(i, v) {
    // row y = 0 is the bottom of the world, the top row of an image is the top: flip
    const m = S.map, x = i % m.width, y = (i / m.width) | 0;
    const p = 4 * ((m.height - 1 - y) * m.width + x);
    const g = 127 - v; // -128 free: white, 0 unknown: grey, 127 occupied: black
    m.img.data[p] = g; m.img.data[p + 1] = g; m.img.data[p + 2] = g; m.img.data[p + 3] = 255;
  }

  function handle(h, buf, off) {
    switch (h.t) {
      case "hello":
        S.mode = h.mode; S.authed = h.authed; S.limits = h.limits;
        $("player").hidden = h.mode !== "log";
        document.body.classList.toggle("log-mode", h.mode === "log");
        if (h.limits) $("drive-speed").max = h.limits.max_linear_speed;
        if (token) send({ t: "auth", token });
        if (h.mode === "log") loadLogList();
        setConn(); break;
      case "auth": S.authed = h.authed; setConn(); break;
      case "reset":
        S.map = null; S.poses = {}; S.particles = null; S.lidar = null; S.path = null; S.frontiers = null;
        S.goal = null; S.trail = []; break;
      case "map": onMap(h, buf, off); break;
      case "pose":
        S.poses[h.role] = h;
        if (h.role === "slam") {
          const last = S.trail[S.trail.length - 1];
          if (!last || Math.hypot(last[0] - h.x, last[1] - h.y) > 0.02) S.trail.push([h.x, h.y]);
          if (S.trail.length > 20000) S.trail.splice(0, 5000);
        }
        break;
      case "trail": S.trail = h.points; break;
      case "particles": S.particles = new Float32Array(buf, off, 4 * h.n); break;
      case "lidar": S.lidar = { h, pts: new Float32Array(buf, off, 2 * h.n) }; break;
      case "frontiers": S.frontiers = new Float32Array(buf, off, 2 * h.n); S.frontiersVersion = (S.frontiersVersion || 0) + 1; break;
      case "path": S.path = h; break;
      case "goal": S.goal = h; break;
      case "explore": $("explore-state").textContent = `${h.state} (${h.status})`; break;
      case "slam": $("slam-state").textContent = `${h.mode}${h.map_path ? " on " + h.map_path : ""}`; break;
      case "drive": S.drive = h; showDrive(); break;
      case "gui": S.gui = h; showGui(); break;
      case "rates": showRates(h.rates); break;
      case "board": showBoard(h); break;
      case "tags":
        if (h.frame === "world") S.tags = h;
        else $("tags").textContent = "tags in view: " + (h.tags.map((t) => `#${t.id} ${t.z.toFixed(2)} m`).join(", ") || "none");
        break;
      case "event": addEvent(h.text, h.level); break;
      case "camera": showCamera(h, buf, off); break;
      case "player": showPlayer(h); break;
      default: break;
    }
    if (h.rx) { stats.pendingRx.push(h.rx); stats.received.push(Date.now() - h.rx); }
    dirty = true;
  }

  function connect() {
    const q = token ? "?token=" + encodeURIComponent(token) : "";
    ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws" + q);
    ws.binaryType = "arraybuffer";
    ws.onopen = setConn;
    ws.onmessage = (ev) => {
      stats.messages++;
      if (typeof ev.data === "string") { stats.bytes += ev.data.length; handle(JSON.parse(ev.data), null, 0); }
      else { stats.bytes += ev.data.byteLength; const [h, off] = parseBinary(ev.data); handle(h, ev.data, off); }
    };
    ws.onclose = () => { releaseKeys(false); setConn(); setTimeout(connect, 1000); };
  }
  function send(obj) {
    if (ws && ws.readyState === WebSocket.OPEN) { ws.send(JSON.stringify(obj)); return true; }
    return false;
  }

  // ---------- drawing ----------
  // the map and the frontiers change about once a second: drawn into a screen-sized layer only when they or
  // the view change, so a frame is one blit plus what moves
  const bg = document.createElement("canvas");
  const bgctx = bg.getContext("2d");
  let bgKey = "";
  function drawBackground() {
    const m = S.map, L = S.layers, s = view.scale;
    const key = [canvas.width, canvas.height, view.cx, view.cy, s, L.map, L.frontiers, m && m.version, S.frontiersVersion].join();
    if (key === bgKey) return;
    bgKey = key;
    if (bg.width !== canvas.width || bg.height !== canvas.height) { bg.width = canvas.width; bg.height = canvas.height; }
    bgctx.fillStyle = "#7f7f7f"; bgctx.fillRect(0, 0, bg.width, bg.height);
    if (m && L.map) {
      const [x0, y1] = worldToScreen(m.origin[0], m.origin[1] + m.height * m.res);
      bgctx.imageSmoothingEnabled = false;
      bgctx.drawImage(m.layer, x0, y1, m.width * m.res * s, m.height * m.res * s);
    }
    if (S.frontiers && L.frontiers && m) {
      bgctx.fillStyle = COLORS.frontier;
      const f = S.frontiers, half = Math.max(1, m.res * s / 2);
      for (let i = 0; i < f.length; i += 2) { const [px, py] = worldToScreen(f[i], f[i + 1]); bgctx.fillRect(px - half, py - half, 2 * half, 2 * half); }
    }
  }

  function draw() {
    resize();
    drawBackground();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(bg, 0, 0);
    const L = S.layers;
    if (L.trail && S.trail.length > 1) polyline(S.trail, COLORS.trail, 2);
    if (S.lidar && L.lidar) {
      const { h, pts } = S.lidar;
      const o = h.frame === "world" ? h.origin : robotPose();
      if (o) {
        const [ox, oy] = h.frame === "world" ? worldToScreen(o[0], o[1]) : worldToScreen(o.x, o.y);
        const c = h.frame === "world" ? 1 : Math.cos(o.theta), sn = h.frame === "world" ? 0 : Math.sin(o.theta);
        ctx.strokeStyle = COLORS.lidar; ctx.lineWidth = 1; ctx.beginPath();
        const ends = [];
        for (let i = 0; i < pts.length; i += 2) {
          let x = pts[i], y = pts[i + 1];
          if (h.frame !== "world") { const rx = o.x + c * x - sn * y, ry = o.y + sn * x + c * y; x = rx; y = ry; }
          const [px, py] = worldToScreen(x, y); ctx.moveTo(ox, oy); ctx.lineTo(px, py); ends.push(px, py);
        }
        ctx.stroke();
        ctx.fillStyle = COLORS.lidarHit; ctx.beginPath();
        for (let i = 0; i < ends.length; i += 2) ctx.rect(ends[i] - 1, ends[i + 1] - 1, 2, 2);
        ctx.fill();
      }
    }
    if (S.particles && L.particles) {
      ctx.fillStyle = COLORS.particles;
      const p = S.particles;
      ctx.beginPath();
      for (let i = 0; i < p.length; i += 4) { const [px, py] = worldToScreen(p[i], p[i + 1]); ctx.rect(px - 1, py - 1, 3, 3); }
      ctx.fill();
    }
    if (S.path && L.path && S.path.poses.length > 1) {
      polyline(S.path.poses, COLORS.path, 2);
      const end = S.path.poses[S.path.poses.length - 1];
      marker(end[0], end[1], COLORS.target, 7);
    }
    if (S.goal) marker(S.goal.x, S.goal.y, COLORS.goal, 9, S.goal.theta);
    if (L.tags && S.tags && S.tags.tags.length) drawTags();
    if (L.odometry && S.poses.odometry) robot(S.poses.odometry, COLORS.odometry, false);
    if (S.poses.reference) robot(S.poses.reference, COLORS.reference, false);
    if (L.truth && S.poses.truth) robot(S.poses.truth, COLORS.truth, false);
    if (S.poses.slam) robot(S.poses.slam, COLORS.robot, true);
    if (drag && drag.kind === "goal") {
      const [ax, ay] = worldToScreen(drag.wx, drag.wy);
      ctx.strokeStyle = COLORS.goal; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(drag.px, drag.py); ctx.stroke();
    }
  }
  function robotPose() { return S.poses.slam || null; }
  function polyline(points, color, width) {
    ctx.strokeStyle = color; ctx.lineWidth = width; ctx.beginPath();
    for (let i = 0; i < points.length; i++) { const [px, py] = worldToScreen(points[i][0], points[i][1]); if (i) ctx.lineTo(px, py); else ctx.moveTo(px, py); }
    ctx.stroke();
  }
  function marker(x, y, color, r, theta) {
    const [px, py] = worldToScreen(x, y);
    ctx.strokeStyle = color; ctx.lineWidth = 3; ctx.beginPath(); ctx.arc(px, py, r, 0, 2 * Math.PI); ctx.stroke();
    if (theta !== undefined && theta !== null) { ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(px + 2 * r * Math.cos(theta), py - 2 * r * Math.sin(theta)); ctx.stroke(); }
  }
  function robot(p, color, filled) {
    const [px, py] = worldToScreen(p.x, p.y);
    const r = Math.max(6, ROBOT_RADIUS * view.scale);
    ctx.beginPath(); ctx.arc(px, py, r, 0, 2 * Math.PI);
    if (filled) { ctx.fillStyle = color; ctx.fill(); ctx.strokeStyle = COLORS.robotEdge; ctx.lineWidth = 1.5; ctx.stroke(); }
    else { ctx.strokeStyle = color; ctx.lineWidth = 2.5; ctx.stroke(); }
    // the heading: from half the radius to the rim, so the centre keeps the robot's colour
    const c = Math.cos(p.theta), sn = Math.sin(p.theta);
    ctx.strokeStyle = filled ? COLORS.robotEdge : color; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(px + 0.5 * r * c, py - 0.5 * r * sn); ctx.lineTo(px + 1.3 * r * c, py - 1.3 * r * sn); ctx.stroke();
  }
  function drawTags() {
    ctx.fillStyle = COLORS.tags; ctx.font = "11px sans-serif";
    for (const t of S.tags.tags) { // in the world frame (MBOT_APRILTAG_ARRAY_WORLD)
      const [px, py] = worldToScreen(t.x, t.y);
      ctx.fillRect(px - 4, py - 4, 8, 8); ctx.fillText("#" + t.id, px + 6, py - 6);
    }
  }

  const continuous = params.get("continuous") === "1"; // redraw every frame (the benchmark), not only on news
  function frame(now) {
    requestAnimationFrame(frame);
    if (!dirty && !continuous) return;
    const t0 = performance.now();
    draw();
    stats.drawMs.push(performance.now() - t0);
    if (stats.drawMs.length > 5000) stats.drawMs.splice(0, 2500);
    stats.frames++; stats.fpsFrames++;
    if (now - stats.fpsT0 >= 1000) { stats.fps = stats.fpsFrames * 1000 / (now - stats.fpsT0); stats.fpsFrames = 0; stats.fpsT0 = now; showPerf(); }
    if (stats.pendingRx.length) {
      const t = Date.now();
      for (const rx of stats.pendingRx) stats.latencies.push(t - rx);
      stats.pendingRx = [];
      if (stats.latencies.length > 5000) stats.latencies.splice(0, 2500);
      if (stats.received.length > 5000) stats.received.splice(0, 2500);
    }
    dirty = false;
  }

  // ---------- panel ----------
  function setConn() {
    const el = $("conn");
    if (!ws || ws.readyState !== WebSocket.OPEN) { el.textContent = "disconnected"; el.className = "bad"; return; }
    if (S.mode === "log") { el.textContent = "log"; el.className = "ok"; return; }
    el.textContent = S.authed ? "connected" : "watch only"; el.className = S.authed ? "ok" : "watch";
  }
  function showDrive() {
    const d = S.drive;
    $("drive-state").textContent = `vx ${d.vx.toFixed(2)} m/s, wz ${d.wz.toFixed(2)} rad/s (${d.source})`;
  }
  function showGui() {
    const g = S.gui;
    $("estop").classList.toggle("engaged", !!g.estop);
    $("release").hidden = !g.estop;
    $("explore-pause").disabled = !!g.hold;
  }
  function showRates(rates) {
    const rows = Object.keys(rates).sort().map((ch) => `<tr><td>${esc(ch)}</td><td>${rates[ch].toFixed(1)} Hz</td></tr>`);
    $("rates").innerHTML = rows.join("");
  }
  let cameraUrl = null;
  function showCamera(h, buf, off) {
    const url = URL.createObjectURL(new Blob([new Uint8Array(buf, off)], { type: "image/jpeg" }));
    const img = $("camera");
    img.onload = () => { if (cameraUrl && cameraUrl !== url) URL.revokeObjectURL(cameraUrl); cameraUrl = url; };
    img.src = url;
    $("camera-box").hidden = false;
    S.camera = h;
  }
  function showBoard(h) {
    const v = h.volts && h.volts[0];
    $("board").textContent = "battery: " + (v === null || v === undefined ? "-" : v.toFixed(2) + " V");
  }
  function showPerf() {
    const l = stats.latencies.slice(-500).sort((a, b) => a - b);
    const p95 = l.length ? l[Math.floor(0.95 * (l.length - 1))] : NaN;
    const secs = (performance.now() - stats.started) / 1000;
    $("perf").textContent = `${stats.fps.toFixed(0)} fps, latency p95 ${isNaN(p95) ? "-" : p95.toFixed(0) + " ms"}, ` +
      `${(stats.bytes / 1024 / Math.max(secs, 1)).toFixed(0)} KiB/s`;
  }
  function addEvent(text, level) {
    const li = document.createElement("li");
    li.textContent = text; li.className = level || "info";
    const list = $("events"); list.insertBefore(li, list.firstChild);
    while (list.children.length > 60) list.removeChild(list.lastChild);
  }
  function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]); }
  function buildLayers() {
    const box = $("layers");
    for (const name of LAYERS) {
      S.layers[name] = !DEFAULT_OFF.has(name);
      const label = document.createElement("label");
      const cb = document.createElement("input");
      cb.type = "checkbox"; cb.checked = S.layers[name]; cb.id = "layer-" + name;
      cb.onchange = () => { S.layers[name] = cb.checked; dirty = true; };
      label.appendChild(cb); label.appendChild(document.createTextNode(" " + name)); box.appendChild(label);
    }
  }

  // ---------- keyboard teleop with a dead-man ----------
  const held = new Set();
  let repeatTimer = null;
  const DRIVE_KEYS = new Set(["w", "a", "s", "d", "q", "e"]);
  function wanted() {
    const v = parseFloat($("drive-speed").value);
    const maxW = S.limits ? S.limits.max_angular_speed : 3.0, maxV = S.limits ? S.limits.max_linear_speed : 0.8;
    const w = Math.min(maxW, v / maxV * maxW * 1.5);
    const fwd = (held.has("w") ? 1 : 0) - (held.has("s") ? 1 : 0);
    const turn = Math.max(-1, Math.min(1, (held.has("a") ? 1 : 0) - (held.has("d") ? 1 : 0) + (held.has("q") ? 1 : 0) - (held.has("e") ? 1 : 0)));
    return { vx: Math.min(maxV, v) * fwd, wz: w * turn };
  }
  function sendDrive() { const c = wanted(); send({ t: "drive", vx: c.vx, wz: c.wz }); }
  function releaseKeys(notify) {
    const was = held.size > 0;
    if (was) stats.lastRelease = Date.now();
    held.clear();
    if (repeatTimer) { clearInterval(repeatTimer); repeatTimer = null; }
    if (was && notify) send({ t: "stop" });
  }
  function typing(ev) { const t = ev.target; return t && (t.tagName === "INPUT" && t.type === "text"); }
  window.addEventListener("keydown", (ev) => {
    if (typing(ev)) return;
    const k = ev.key.toLowerCase();
    if (k === " ") { ev.preventDefault(); estop(); return; }
    if (!DRIVE_KEYS.has(k) || ev.repeat) return;
    held.add(k); sendDrive();
    if (!repeatTimer) repeatTimer = setInterval(sendDrive, 100); // the server stops us if these stop coming
  });
  window.addEventListener("keyup", (ev) => {
    const k = ev.key.toLowerCase();
    if (!held.has(k)) return;
    stats.lastRelease = Date.now();
    held.delete(k);
    if (held.size === 0) { releaseKeys(false); send({ t: "stop" }); } else sendDrive();
  });
  window.addEventListener("blur", () => releaseKeys(true));
  document.addEventListener("visibilitychange", () => { if (document.hidden) releaseKeys(true); });
  $("drive-speed").oninput = () => { $("drive-speed-text").textContent = parseFloat($("drive-speed").value).toFixed(2) + " m/s"; if (held.size) sendDrive(); };

  // ---------- buttons ----------
  function estop() { releaseKeys(false); stats.lastEstop = Date.now(); send({ t: "estop", on: true }); }
  $("estop").onclick = estop;
  $("release").onclick = () => send({ t: "estop", on: false });
  $("explore-pause").onclick = () => send({ t: "explore", run: false });
  $("explore-run").onclick = () => send({ t: "explore", run: true });
  $("slam-full").onclick = () => send({ t: "slam", mode: "full" });
  $("slam-mapping").onclick = () => send({ t: "slam", mode: "mapping" });
  $("slam-loc").onclick = () => send({ t: "slam", mode: "localization", map: $("slam-map").value.trim() });
  $("save-map").onclick = () => send({ t: "save_map", name: $("map-name").value.trim() });

  // ---------- log player ----------
  let seeking = false;
  $("play").onclick = () => send({ t: "player", action: S.player && S.player.playing ? "pause" : "play" });
  $("speed").onchange = () => send({ t: "player", action: "speed", value: parseFloat($("speed").value) });
  $("timeline").oninput = () => { seeking = true; };
  $("timeline").onchange = () => {
    const d = S.player ? S.player.duration : 0;
    send({ t: "player", action: "seek", value: d * $("timeline").value / 1000 }); seeking = false;
  };
  $("open").onclick = () => { const name = $("logs").value; if (name) send({ t: "player", action: "open", name }); };
  function showPlayer(h) {
    S.player = h;
    $("play").textContent = h.playing ? "pause" : "play";
    const sel = $("speed");
    if (document.activeElement !== sel && parseFloat(sel.value) !== h.speed) {
      if (![...sel.options].some((o) => parseFloat(o.value) === h.speed)) sel.add(new Option(h.speed + "x", String(h.speed)));
      sel.value = String(h.speed);
    }
    $("clock").textContent = `${h.time.toFixed(1)} / ${h.duration.toFixed(1)} s` + (h.file ? " " + h.file : "");
    if (!seeking && h.duration > 0) $("timeline").value = Math.round(1000 * h.time / h.duration);
  }
  function loadLogList() {
    fetch("/logs").then((r) => r.json()).then((j) => {
      const sel = $("logs"); sel.innerHTML = "";
      for (const name of j.logs) { const o = document.createElement("option"); o.value = name; o.textContent = name; sel.appendChild(o); }
    }).catch(() => {});
  }

  // ---------- mouse: goal by click / drag for heading, pan, zoom ----------
  let drag = null;
  canvas.addEventListener("contextmenu", (ev) => ev.preventDefault());
  canvas.addEventListener("mousedown", (ev) => {
    canvas.focus();
    const pan = ev.button !== 0 || ev.shiftKey || !$("goal-mode").checked;
    const [wx, wy] = screenToWorld(ev.offsetX, ev.offsetY);
    drag = { kind: pan ? "pan" : "goal", sx: ev.offsetX, sy: ev.offsetY, px: ev.offsetX, py: ev.offsetY, wx, wy, cx: view.cx, cy: view.cy };
  });
  canvas.addEventListener("mousemove", (ev) => {
    if (!drag) return;
    drag.px = ev.offsetX; drag.py = ev.offsetY;
    if (drag.kind === "pan") { view.cx = drag.cx - (ev.offsetX - drag.sx) / view.scale; view.cy = drag.cy + (ev.offsetY - drag.sy) / view.scale; }
    dirty = true;
  });
  window.addEventListener("mouseup", (ev) => {
    if (!drag) return;
    const d = drag; drag = null; dirty = true;
    if (d.kind !== "goal") return;
    const dx = ev.offsetX - d.sx, dy = ev.offsetY - d.sy;
    const goal = { t: "goal", x: d.wx, y: d.wy };
    if (Math.hypot(dx, dy) > 8) goal.theta = Math.atan2(-dy, dx);
    send(goal);
  });
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    const [wx, wy] = screenToWorld(ev.offsetX, ev.offsetY);
    view.scale = Math.min(2000, Math.max(2, view.scale * Math.exp(-ev.deltaY * 0.0015)));
    const [nx, ny] = screenToWorld(ev.offsetX, ev.offsetY);
    view.cx += wx - nx; view.cy += wy - ny; dirty = true;
  }, { passive: false });
  canvas.addEventListener("dblclick", fitMap);

  // ---------- what tests and the benchmark read ----------
  window.botgui = {
    worldToScreen, screenToWorld, fitMap, state: S, view,
    knownCells() { if (!S.map) return 0; let n = 0; for (const v of S.map.cells) if (v !== 0) n++; return n; },
    stats() {
      const quantile = (values, f) => {
        const l = values.slice().sort((a, b) => a - b);
        return l.length ? l[Math.min(l.length - 1, Math.floor(f * l.length))] : null;
      };
      return { fps: stats.fps, frames: stats.frames, bytes: stats.bytes, messages: stats.messages,
               latency_p50: quantile(stats.latencies, 0.5), latency_p95: quantile(stats.latencies, 0.95),
               latency_n: stats.latencies.length, received_p50: quantile(stats.received, 0.5),
               received_p95: quantile(stats.received, 0.95), draw_p50: quantile(stats.drawMs, 0.5),
               draw_p95: quantile(stats.drawMs, 0.95) };
    },
    resetStats() { stats.latencies = []; stats.received = []; stats.drawMs = []; stats.bytes = 0; stats.messages = 0; stats.frames = 0; stats.started = performance.now(); },
    connected() { return !!ws && ws.readyState === WebSocket.OPEN; },
    send, // what the buttons send, for tests of the server's answers
    lastRelease() { return stats.lastRelease || null; }, // wall ms when the page last let go of the drive
    lastEstop() { return stats.lastEstop || null; },
  };

  window.addEventListener("resize", () => { dirty = true; });
  buildLayers();
  resize();
  connect();
  requestAnimationFrame(frame);
})();
