// The backseat map (daemon/src/web): a canvas map in local metres (x east, y north) of
// the vehicles, their trails and the VIEW_* drawings, the command buttons, a variables
// panel, a plot, and the replay controls of `backseat view`. The server parses every
// MOOS string; this script only draws what it is sent (see scene.rs for the messages).
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const canvas = $("map");
  const ctx = canvas.getContext("2d");

  const S = {
    hello: null,
    connected: false,
    ws: null,
    time: 0,
    seq: 0,
    frames: 0,
    nodes: new Map(), // name -> node
    trails: new Map(), // name -> [[x, y], ...]
    shapes: new Map(), // key -> shape
    vars: new Map(), // "veh|name" -> {veh, name, val, src, time}
    varNames: new Set(),
    watch: [],
    history: new Map(), // "veh|name" -> [[t, v], ...] (live plot)
    view: { cx: 0, cy: 0, scale: 2 },
    userMoved: false,
    follow: null,
    measure: { on: false, a: null, b: null },
    acks: [],
    plot: null, // {var, veh, pts, live}
    seriesId: 0,
    dragging: null,
    sliderBusy: false,
    dirty: true,
    image: null,
    drawTimes: [],
    handleTimes: [],
    renders: 0,
    nodeUpdates: 0,
  };
  const MAX_TRAIL = 20000;
  const MAX_HISTORY = 5000;

  // ---------------------------------------------------------------- colours
  const colorCache = new Map();
  const probe = document.createElement("canvas").getContext("2d");
  // A MOOS colour name (dodger_blue, gray70, hex:ff0000, 0xff0000) as CSS; null = off.
  function css(c, fallback) {
    if (c === undefined || c === null || c === "") return fallback;
    if (colorCache.has(c)) return colorCache.get(c) ?? fallback;
    let s = String(c).trim().toLowerCase().replace(/[_\s]/g, "");
    let out;
    let m;
    if (s === "off" || s === "invisible" || s === "empty") out = null;
    else if ((m = s.match(/^gr[ae]y(\d{1,3})$/))) {
      const v = Math.round((Math.min(100, +m[1]) / 100) * 255);
      out = `rgb(${v},${v},${v})`;
    } else if ((m = s.match(/^(?:hex:|0x|#)([0-9a-f]{6})$/))) out = "#" + m[1];
    else {
      probe.fillStyle = "#010203";
      probe.fillStyle = s;
      out = probe.fillStyle === "#010203" && s !== "#010203" ? undefined : probe.fillStyle;
    }
    colorCache.set(c, out);
    return out === undefined ? fallback : out;
  }
  function alpha(color, a) {
    probe.fillStyle = color;
    const c = probe.fillStyle;
    if (c.startsWith("#") && c.length === 7) {
      const r = parseInt(c.slice(1, 3), 16), g = parseInt(c.slice(3, 5), 16), b = parseInt(c.slice(5, 7), 16);
      return `rgba(${r},${g},${b},${a})`;
    }
    return c;
  }

  // ---------------------------------------------------------------- view
  function size() {
    const r = canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    return { w: r.width, h: r.height, dpr };
  }
  function toScreen(x, y, z) {
    const v = S.view;
    return [z.w / 2 + (x - v.cx) * v.scale, z.h / 2 - (y - v.cy) * v.scale];
  }
  function toWorld(px, py) {
    const r = canvas.getBoundingClientRect();
    const v = S.view;
    return [v.cx + (px - r.width / 2) / v.scale, v.cy - (py - r.height / 2) / v.scale];
  }
  function bounds() {
    let b = null;
    const add = (x, y) => {
      if (!isFinite(x) || !isFinite(y)) return;
      if (!b) b = { x0: x, x1: x, y0: y, y1: y };
      b.x0 = Math.min(b.x0, x); b.x1 = Math.max(b.x1, x);
      b.y0 = Math.min(b.y0, y); b.y1 = Math.max(b.y1, y);
    };
    for (const n of S.nodes.values()) add(n.x, n.y);
    for (const s of S.shapes.values()) {
      if (s.pts) for (const p of s.pts) add(p[0], p[1]);
      else if (s.r !== undefined) { add(s.x - s.r, s.y - s.r); add(s.x + s.r, s.y + s.r); }
      else add(s.x, s.y);
    }
    for (const t of S.trails.values()) for (let i = 0; i < t.length; i += 10) add(t[i][0], t[i][1]);
    return b;
  }
  function fit() {
    const b = bounds();
    const z = size();
    if (!b) return false;
    const w = Math.max(40, b.x1 - b.x0), h = Math.max(40, b.y1 - b.y0);
    S.view.cx = (b.x0 + b.x1) / 2;
    S.view.cy = (b.y0 + b.y1) / 2;
    S.view.scale = Math.max(0.01, Math.min(z.w / (w * 1.25), z.h / (h * 1.25)));
    S.dirty = true;
    return true;
  }
  function allVisible() {
    const b = bounds();
    if (!b) return true;
    const z = size();
    const [x0, y0] = toScreen(b.x0, b.y1, z), [x1, y1] = toScreen(b.x1, b.y0, z);
    return x0 >= 0 && y0 >= 0 && x1 <= z.w && y1 <= z.h;
  }
  function zoom(f, px, py) {
    S.userMoved = true;
    const before = px === undefined ? null : toWorld(px, py);
    S.view.scale = Math.max(0.005, Math.min(500, S.view.scale * f));
    if (before) {
      const after = toWorld(px, py);
      S.view.cx += before[0] - after[0];
      S.view.cy += before[1] - after[1];
    }
    S.dirty = true;
  }

  // ---------------------------------------------------------------- drawing
  function niceStep(pxPerM) {
    const target = 90 / pxPerM;
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    for (const m of [1, 2, 5, 10]) if (p * m >= target) return p * m;
    return p * 10;
  }
  function drawGrid(z) {
    const step = niceStep(S.view.scale);
    const [x0, y1] = toWorld(0, 0), [x1, y0] = toWorld(z.w, z.h);
    ctx.lineWidth = 1;
    ctx.strokeStyle = "rgba(140,180,210,0.10)";
    ctx.fillStyle = "rgba(160,190,210,0.45)";
    ctx.font = "10px sans-serif";
    ctx.beginPath();
    for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
      const [sx] = toScreen(x, 0, z);
      ctx.moveTo(Math.round(sx) + 0.5, 0); ctx.lineTo(Math.round(sx) + 0.5, z.h);
    }
    for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
      const [, sy] = toScreen(0, y, z);
      ctx.moveTo(0, Math.round(sy) + 0.5); ctx.lineTo(z.w, Math.round(sy) + 0.5);
    }
    ctx.stroke();
    // Scale bar.
    const len = step * S.view.scale;
    ctx.strokeStyle = "rgba(220,230,240,0.8)";
    ctx.beginPath();
    ctx.moveTo(z.w - 20 - len, z.h - 18); ctx.lineTo(z.w - 20, z.h - 18);
    ctx.moveTo(z.w - 20 - len, z.h - 22); ctx.lineTo(z.w - 20 - len, z.h - 14);
    ctx.moveTo(z.w - 20, z.h - 22); ctx.lineTo(z.w - 20, z.h - 14);
    ctx.stroke();
    ctx.fillStyle = "rgba(220,230,240,0.9)";
    ctx.textAlign = "center";
    ctx.fillText(`${step} m`, z.w - 20 - len / 2, z.h - 24);
    ctx.textAlign = "left";
    // Datum.
    const [ox, oy] = toScreen(0, 0, z);
    ctx.strokeStyle = "rgba(255,255,255,0.35)";
    ctx.beginPath();
    ctx.moveTo(ox - 6, oy); ctx.lineTo(ox + 6, oy); ctx.moveTo(ox, oy - 6); ctx.lineTo(ox, oy + 6);
    ctx.stroke();
  }
  function label(text, sx, sy, color) {
    if (!$("show-labels").checked || !text) return;
    ctx.font = "11px sans-serif";
    ctx.fillStyle = color || "rgba(230,235,240,0.9)";
    ctx.fillText(text, sx + 6, sy - 6);
  }
  function dot(sx, sy, r, color) {
    ctx.fillStyle = color;
    ctx.beginPath();
    ctx.arc(sx, sy, r, 0, 2 * Math.PI);
    ctx.fill();
  }
  function path(pts, closed, z) {
    ctx.beginPath();
    pts.forEach((p, i) => {
      const [sx, sy] = toScreen(p[0], p[1], z);
      if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
    });
    if (closed) ctx.closePath();
  }
  function rotated(x, y, angDeg, dx, dy) {
    // Offset (dx right, dy ahead) of a heading angDeg (clockwise from north).
    const a = (angDeg * Math.PI) / 180;
    return [x + dx * Math.cos(a) + dy * Math.sin(a), y - dx * Math.sin(a) + dy * Math.cos(a)];
  }
  function drawShape(s, z) {
    const edge = css(s.edge_color, s.kind === "polygon" ? "#e8c547" : "#6fb7e8");
    const vert = css(s.vertex_color, s.kind === "point" ? "#ffd24a" : edge);
    const lab = css(s.label_color, "rgba(230,235,240,0.85)");
    const vsize = s.vertex_size ?? (s.kind === "point" ? 4 : 2);
    ctx.lineWidth = Math.max(1, s.edge_size ?? 1);
    const text = s.msg || s.label;
    switch (s.kind) {
      case "polygon":
      case "seglist": {
        if (!s.pts || s.pts.length === 0) return;
        path(s.pts, s.kind === "polygon", z);
        const fill = css(s.fill_color, null);
        if (fill && s.kind === "polygon") {
          ctx.fillStyle = alpha(fill, s.fill_transparency ?? 0.1);
          ctx.fill();
        }
        if (edge) { ctx.strokeStyle = edge; ctx.stroke(); }
        if (vert && vsize > 0) for (const p of s.pts) {
          const [sx, sy] = toScreen(p[0], p[1], z);
          dot(sx, sy, Math.max(1, vsize / 2), vert);
        }
        const [lx, ly] = toScreen(s.pts[0][0], s.pts[0][1], z);
        label(text, lx, ly, lab);
        break;
      }
      case "point": {
        const [sx, sy] = toScreen(s.x, s.y, z);
        if (vert) dot(sx, sy, Math.max(1.5, vsize / 2 + 1), vert);
        label(text, sx, sy, lab);
        break;
      }
      case "circle": {
        const [sx, sy] = toScreen(s.x, s.y, z);
        ctx.beginPath();
        ctx.arc(sx, sy, Math.max(1, s.r * S.view.scale), 0, 2 * Math.PI);
        const fill = css(s.fill_color, null);
        if (fill) { ctx.fillStyle = alpha(fill, s.fill_transparency ?? 0.1); ctx.fill(); }
        const e = css(s.edge_color, "#f0a040");
        if (e) { ctx.strokeStyle = e; ctx.stroke(); }
        label(text, sx + s.r * S.view.scale * 0.7, sy - s.r * S.view.scale * 0.7, lab);
        break;
      }
      case "marker": {
        const [sx, sy] = toScreen(s.x, s.y, z);
        const r = Math.max(5, (s.width * S.view.scale) / 2);
        const c1 = css(s.color, "#ff9a3c"), c2 = css(s.color2, "#222");
        ctx.fillStyle = c1;
        ctx.strokeStyle = c2;
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        const t = (s.mtype || "circle").toLowerCase();
        if (t === "square" || t === "gateway") ctx.rect(sx - r, sy - r, 2 * r, 2 * r);
        else if (t === "diamond") { ctx.moveTo(sx, sy - r); ctx.lineTo(sx + r, sy); ctx.lineTo(sx, sy + r); ctx.lineTo(sx - r, sy); ctx.closePath(); }
        else if (t === "triangle") { ctx.moveTo(sx, sy - r); ctx.lineTo(sx + r, sy + r); ctx.lineTo(sx - r, sy + r); ctx.closePath(); }
        else ctx.arc(sx, sy, r, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
        if (t === "efield" || t === "gateway") { dot(sx, sy, r / 2.5, c2); }
        label(text, sx + r, sy, lab);
        break;
      }
      case "arrow": {
        const hb = s.blen / 2, hw = s.bwid / 2, tip = hb + s.hlen, hh = s.hwid / 2;
        const pts = [
          rotated(s.x, s.y, s.ang, -hw, -hb), rotated(s.x, s.y, s.ang, hw, -hb),
          rotated(s.x, s.y, s.ang, hw, hb), rotated(s.x, s.y, s.ang, hh, hb),
          rotated(s.x, s.y, s.ang, 0, tip), rotated(s.x, s.y, s.ang, -hh, hb),
          rotated(s.x, s.y, s.ang, -hw, hb),
        ];
        path(pts, true, z);
        const fill = css(s.fill_color, "#ffd24a");
        if (fill) { ctx.fillStyle = alpha(fill, s.fill_transparency ?? 0.2); ctx.fill(); }
        const e = css(s.edge_color, null);
        if (e) { ctx.strokeStyle = e; ctx.stroke(); }
        const [sx, sy] = toScreen(s.x, s.y, z);
        label(text, sx, sy, lab);
        break;
      }
    }
  }
  function hullPoints(n) {
    const len = Math.max(n.length || 4, 18 / S.view.scale);
    const w = len * 0.32;
    return [
      [0, len * 0.55], [w / 2, len * 0.15], [w / 2, -len * 0.45], [-w / 2, -len * 0.45], [-w / 2, len * 0.15],
    ].map(([dx, dy]) => rotated(n.x, n.y, n.hdg, dx, dy));
  }
  function vehState(name) {
    const v = S.vars.get(name + "|IVPHELM_STATE");
    return v ? String(v.val) : "";
  }
  function drawVehicles(z) {
    for (const n of S.nodes.values()) {
      const color = css(n.color, "#ffd24a");
      path(hullPoints(n), true, z);
      ctx.fillStyle = color;
      ctx.fill();
      ctx.lineWidth = S.follow === n.name ? 2.5 : 1;
      ctx.strokeStyle = S.follow === n.name ? "#5fd68a" : "#111";
      ctx.stroke();
      const [sx, sy] = toScreen(n.x, n.y, z);
      ctx.font = "bold 12px sans-serif";
      ctx.fillStyle = "#fff";
      const st = vehState(n.name);
      ctx.fillText(n.name + (st ? ` (${st})` : ""), sx + 12, sy + 14);
    }
  }
  function drawTrails(z) {
    if (!$("show-trails").checked) return;
    ctx.lineWidth = 1.2;
    for (const [name, t] of S.trails) {
      if (t.length < 2) continue;
      const n = S.nodes.get(name);
      ctx.strokeStyle = alpha(css(n && n.color, "#ffd24a"), 0.55);
      ctx.beginPath();
      let last = null;
      for (let i = 0; i < t.length; i++) {
        const [sx, sy] = toScreen(t[i][0], t[i][1], z);
        if (last && Math.abs(sx - last[0]) < 0.7 && Math.abs(sy - last[1]) < 0.7 && i !== t.length - 1) continue;
        if (!last) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
        last = [sx, sy];
      }
      ctx.stroke();
    }
  }
  function drawMeasure(z) {
    const m = S.measure;
    if (!m.on || !m.a) return;
    const b = m.b || m.hover;
    if (!b) return;
    const [ax, ay] = toScreen(m.a[0], m.a[1], z), [bx, by] = toScreen(b[0], b[1], z);
    ctx.strokeStyle = "#ffd24a";
    ctx.lineWidth = 1.5;
    ctx.setLineDash([6, 4]);
    ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    ctx.setLineDash([]);
    dot(ax, ay, 3, "#ffd24a"); dot(bx, by, 3, "#ffd24a");
  }
  function measureText() {
    const m = S.measure;
    if (!m.on) return "";
    if (!m.a) return "measure: click the first point";
    const b = m.b || m.hover;
    if (!b) return "measure: click the second point";
    const dx = b[0] - m.a[0], dy = b[1] - m.a[1];
    const d = Math.hypot(dx, dy);
    const brg = ((Math.atan2(dx, dy) * 180) / Math.PI + 360) % 360;
    return `distance ${d.toFixed(1)} m, bearing ${brg.toFixed(1)}°`;
  }
  function draw() {
    const t0 = performance.now();
    const z = size();
    if (S.follow && S.nodes.has(S.follow)) {
      const n = S.nodes.get(S.follow);
      S.view.cx = n.x; S.view.cy = n.y;
    }
    ctx.setTransform(z.dpr, 0, 0, z.dpr, 0, 0);
    ctx.fillStyle = "#0a2236";
    ctx.fillRect(0, 0, z.w, z.h);
    if (S.image && S.image.complete && S.hello && S.hello.image) {
      const b = S.hello.image;
      const [x0, y0] = toScreen(b.west, b.north, z), [x1, y1] = toScreen(b.east, b.south, z);
      ctx.drawImage(S.image, x0, y0, x1 - x0, y1 - y0);
    }
    drawGrid(z);
    const order = { polygon: 0, circle: 1, seglist: 2, arrow: 3, marker: 4, point: 5 };
    const shapes = [...S.shapes.values()].sort((a, b) => order[a.kind] - order[b.kind]);
    for (const s of shapes) drawShape(s, z);
    drawTrails(z);
    drawVehicles(z);
    drawMeasure(z);
    $("measure-out").textContent = measureText();
    $("follow-out").textContent = S.follow ? `following ${S.follow} (drag to stop)` : "";
    const dt = performance.now() - t0;
    S.drawTimes.push(dt);
    if (S.drawTimes.length > 2000) S.drawTimes.splice(0, 1000);
    S.renders++;
  }
  function loop() {
    if (S.dirty) {
      S.dirty = false;
      draw();
    }
    requestAnimationFrame(loop);
  }

  // ---------------------------------------------------------------- panels
  function fmtVal(v) {
    if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toFixed(3).replace(/0+$/, "").replace(/\.$/, "");
    return String(v);
  }
  function el(tag, attrs, text) {
    const e = document.createElement(tag);
    if (attrs) for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    return e;
  }
  // One entry per vehicle, kept (only its contents are rebuilt): a click whose press and
  // release straddle a redraw still lands on the same element (style.css makes the
  // entry itself the target of every click inside it).
  const vehDivs = new Map();
  function vehDiv(name) {
    let d = vehDivs.get(name);
    if (!d) {
      d = el("div", { class: "veh", id: "veh-" + name, "data-name": name });
      d.addEventListener("click", () => { S.follow = S.follow === name ? null : name; S.dirty = true; renderVehicles(); });
      vehDivs.set(name, d);
    }
    return d;
  }
  function renderVehicles() {
    const box = $("vehicles");
    const names = [...S.nodes.keys()].sort();
    for (const [name, d] of vehDivs) if (!S.nodes.has(name)) { d.remove(); vehDivs.delete(name); }
    names.forEach((name, i) => {
      const n = S.nodes.get(name);
      const d = vehDiv(name);
      d.className = "veh" + (S.follow === name ? " followed" : "");
      const sw = el("span", { class: "swatch" });
      sw.style.background = css(n.color, "#ffd24a");
      const top = el("div");
      top.append(sw, el("span", { class: "name" }, name), " ");
      const st = vehState(n.veh || name) || vehState(name);
      if (st) top.append(el("span", { class: "state " + st.replace(/\W/g, "") }, st));
      top.append(" ", el("span", { class: "kv" }, n.type));
      const kv = el("div", { class: "kv" },
        `x ${n.x.toFixed(1)}  y ${n.y.toFixed(1)}  hdg ${n.hdg.toFixed(0)}°  spd ${n.spd.toFixed(2)} m/s` + (n.dep ? `  dep ${n.dep.toFixed(1)}` : ""));
      const v = (k) => { const e = S.vars.get((n.veh || name) + "|" + k); return e ? fmtVal(e.val) : ""; };
      const mode = n.mode || v("MODE");
      const lines = [];
      if (mode) lines.push(`mode ${mode}`);
      const act = v("IVPHELM_BHV_ACTIVE");
      if (act) lines.push(`active ${act}`);
      const stop = v("IVPHELM_ALLSTOP") || n.allstop;
      if (stop) lines.push(`allstop ${stop}`);
      const bs = v("BACKSEAT_STATE");
      if (bs) lines.push(`backseat ${bs}`);
      d.replaceChildren(top, kv, ...lines.map((l) => el("div", { class: "kv" }, l)));
      // Moved only when out of order (a move would cancel a click in progress).
      if (box.children[i] !== d) box.insertBefore(d, box.children[i] || null);
    });
    // Keep the target and plot selectors in step with the vehicles.
    const vehicles = new Set([...(S.hello ? S.hello.vehicles : []), ...[...S.nodes.values()].map((n) => n.veh || n.name)]);
    for (const sel of [$("target"), $("plot-veh")]) {
      const have = new Set([...sel.options].map((o) => o.value));
      for (const v of vehicles) if (!have.has(v)) sel.append(el("option", { value: v }, v));
    }
  }
  function renderVars() {
    const body = $("vars").tBodies[0];
    body.replaceChildren();
    for (const name of S.watch) {
      const rows = [...S.vars.values()].filter((v) => v.name === name).sort((a, b) => a.veh.localeCompare(b.veh));
      if (rows.length === 0) rows.push({ veh: "", name, val: "", src: "", time: null });
      for (const v of rows) {
        const tr = el("tr", { "data-var": name });
        const val = fmtVal(v.val);
        tr.append(el("td", { title: name }, name), el("td", {}, v.veh), el("td", { title: val }, val), el("td", { title: v.src }, v.src),
          el("td", {}, v.time === null ? "" : Math.max(0, S.time - v.time).toFixed(1)));
        const x = el("td", { class: "x", title: "stop watching" }, "×");
        x.addEventListener("click", () => { S.watch = S.watch.filter((w) => w !== name); sendWatch(); renderVars(); });
        tr.append(x);
        body.append(tr);
      }
    }
  }
  let namesPending = false;
  function renderNames() {
    namesPending = false;
    const dl = $("varnames");
    dl.replaceChildren(...[...S.varNames].sort().map((n) => el("option", { value: n })));
  }
  let panelsPending = false;
  function panelsSoon() {
    if (panelsPending) return;
    panelsPending = true;
    setTimeout(() => { panelsPending = false; renderVehicles(); renderVars(); renderPlot(); }, 250);
  }
  function showAck(ok, text) {
    const a = $("ack");
    a.textContent = text;
    a.className = ok ? "" : "bad";
  }
  function clock() {
    if (!S.hello) return "";
    if (S.hello.mode === "replay" && S.hello.range) {
      const [a, b] = S.hello.range;
      return `t = ${(S.time - a).toFixed(1)} s of ${(b - a).toFixed(1)} s`;
    }
    const d = new Date(S.time * 1000);
    return isFinite(d) && S.time > 0 ? `MOOS time ${d.toISOString().slice(11, 21)}` : "";
  }

  // ---------------------------------------------------------------- plot
  function renderPlot() {
    const c = $("plot");
    const g = c.getContext("2d");
    const W = c.width, H = c.height;
    g.fillStyle = "#0a1a28";
    g.fillRect(0, 0, W, H);
    const p = S.plot;
    if (!p) { $("plot-info").textContent = "choose a numeric variable"; return; }
    const pts = p.live ? (S.history.get(p.veh + "|" + p.var) || []) : p.pts;
    if (pts.length === 0) { $("plot-info").textContent = `${p.var}${p.veh ? " on " + p.veh : ""}: no numeric samples yet`; return; }
    let t0 = pts[0][0], t1 = pts[pts.length - 1][0];
    let v0 = Infinity, v1 = -Infinity;
    for (const [, v] of pts) { if (v < v0) v0 = v; if (v > v1) v1 = v; }
    if (t1 <= t0) t1 = t0 + 1;
    if (v1 <= v0) { v1 = v0 + 1; v0 -= 1; }
    const L = 44, R = 6, T = 8, B = 18;
    const X = (t) => L + ((t - t0) / (t1 - t0)) * (W - L - R);
    const Y = (v) => T + (1 - (v - v0) / (v1 - v0)) * (H - T - B);
    g.strokeStyle = "#2f5675";
    g.strokeRect(L, T, W - L - R, H - T - B);
    g.fillStyle = "#9fb6c8";
    g.font = "10px sans-serif";
    g.fillText(fmtVal(+v1.toPrecision(4)), 2, T + 8);
    g.fillText(fmtVal(+v0.toPrecision(4)), 2, H - B);
    const base = S.hello && S.hello.range ? S.hello.range[0] : t0;
    g.fillText(`${(t0 - base).toFixed(0)} s`, L, H - 5);
    g.textAlign = "right";
    g.fillText(`${(t1 - base).toFixed(0)} s`, W - R, H - 5);
    g.textAlign = "left";
    g.strokeStyle = "#5fd68a";
    g.lineWidth = 1.2;
    g.beginPath();
    pts.forEach(([t, v], i) => { if (i === 0) g.moveTo(X(t), Y(v)); else g.lineTo(X(t), Y(v)); });
    g.stroke();
    if (S.time >= t0 && S.time <= t1) {
      g.strokeStyle = "rgba(255,210,74,0.7)";
      g.beginPath(); g.moveTo(X(S.time), T); g.lineTo(X(S.time), H - B); g.stroke();
    }
    $("plot-info").textContent = `${p.var} on ${p.veh}: ${pts.length} samples, ${fmtVal(+v0.toPrecision(4))} … ${fmtVal(+v1.toPrecision(4))}`;
  }
  function startPlot(name, veh) {
    if (!name) return;
    if (!veh) {
      const first = [...S.vars.values()].find((v) => v.name === name);
      veh = first ? first.veh : (S.hello && S.hello.vehicles[0]) || "";
    }
    if (S.hello && S.hello.mode === "replay") {
      S.plot = { var: name, veh, pts: [], live: false };
      send({ type: "series", id: ++S.seriesId, var: name, veh: veh || undefined });
    } else {
      S.plot = { var: name, veh, pts: [], live: true };
      if (!S.watch.includes(name)) { S.watch.push(name); sendWatch(); renderVars(); }
    }
    renderPlot();
  }

  // ---------------------------------------------------------------- feed
  function send(m) {
    if (S.ws && S.ws.readyState === WebSocket.OPEN) S.ws.send(JSON.stringify(m));
  }
  function sendWatch() { send({ type: "watch", vars: S.watch }); }
  function target() {
    const t = $("target").value;
    return t === "all" ? undefined : t;
  }
  function onHello(h) {
    S.hello = h;
    document.title = `backseat map — ${h.title}`;
    $("title").textContent = h.title ? `backseat — ${h.title}` : "backseat";
    $("mode").textContent = h.mode === "replay" ? "replay" : "live";
    const viewOnly = h.view_only;
    $("command-panel").hidden = viewOnly;
    $("viewonly-panel").hidden = !(viewOnly && h.mode !== "replay");
    const box = $("buttons");
    box.replaceChildren();
    h.buttons.forEach((b, i) => {
      const e = el("button", { id: "button-" + i, class: "cmd", title: b.posts.map(([k, v]) => `${k}=${v}`).join(", ") }, b.label);
      e.addEventListener("click", () => send({ type: "button", index: i, target: target() }));
      box.append(e);
    });
    const acts = $("actions");
    acts.replaceChildren(el("option", { value: "" }, h.actions.length ? "Actions…" : "(no actions)"));
    h.actions.forEach((a, i) => acts.append(el("option", { value: String(i), title: a.posts.map(([k, v]) => `${k}=${v}`).join(", ") }, a.label)));
    $("allstop").title = "Posts " + h.allstop.map(([k, v]) => `${k}=${v}`).join(", ") + " to every vehicle: the helm parks and the thrusters stop";
    if (S.watch.length === 0) S.watch = h.scope.filter((v) => !v.startsWith("VIEW_") && !v.startsWith("MVIEWER_"));
    if (S.watch.length === 0) S.watch = ["NAV_SPEED", "NAV_HEADING", "DESIRED_SPEED", "DESIRED_HEADING"];
    sendWatch();
    if (h.mode === "replay") {
      $("replay-bar").hidden = false;
      const [a, b] = h.range;
      const sl = $("slider");
      sl.min = String(a); sl.max = String(b); sl.step = "0.1"; sl.value = String(a);
    }
    if (h.image && !S.image) {
      S.image = new Image();
      S.image.onload = () => { S.dirty = true; };
      S.image.src = h.image.url;
    }
    renderVehicles();
    renderVars();
  }
  function onFrame(f) {
    if (f.reset) {
      S.nodes.clear(); S.shapes.clear(); S.trails.clear(); S.vars.clear();
      if (S.hello && S.hello.mode === "replay") S.history.clear();
    }
    S.time = f.time;
    S.seq = f.seq;
    S.frames++;
    for (const n of f.nodes) S.nodes.set(n.name, n);
    S.nodeUpdates += f.nodes.length;
    for (const [name, pts] of Object.entries(f.trails)) {
      let t = S.trails.get(name);
      if (!t) { t = []; S.trails.set(name, t); }
      for (const p of pts) t.push(p);
      if (t.length > MAX_TRAIL) t.splice(0, t.length - MAX_TRAIL);
    }
    for (const s of f.shapes) S.shapes.set(s.key, s);
    for (const k of f.erase) S.shapes.delete(k);
    for (const v of f.vars) {
      const key = v.veh + "|" + v.name;
      S.vars.set(key, v);
      if (typeof v.val === "number" && S.hello && S.hello.mode !== "replay") {
        let h = S.history.get(key);
        if (!h) { h = []; S.history.set(key, h); }
        if (!h.length || h[h.length - 1][0] !== v.time) h.push([v.time, v.val]);
        if (h.length > MAX_HISTORY) h.splice(0, h.length - MAX_HISTORY);
      }
    }
    let newNames = false;
    for (const [, name] of f.names) if (!S.varNames.has(name)) { S.varNames.add(name); newNames = true; }
    if (newNames && !namesPending) { namesPending = true; setTimeout(renderNames, 500); }
    if (f.replay) {
      $("play").innerHTML = f.replay.playing ? "&#10074;&#10074;" : "&#9654;";
      if (!S.sliderBusy) $("slider").value = String(f.time);
    }
    $("rtime").textContent = clock();
    $("clock").textContent = clock();
    // Until the operator pans or zooms, keep everything in view.
    if (!S.userMoved && (S.nodes.size || S.shapes.size) && !allVisible()) fit();
    S.dirty = true;
    panelsSoon();
  }
  function onMessage(ev) {
    const t0 = performance.now();
    let m;
    try { m = JSON.parse(ev.data); } catch (e) { return; }
    if (m.type === "hello") onHello(m);
    else if (m.type === "frame") onFrame(m);
    else if (m.type === "ack") {
      S.acks.push(m);
      if (S.acks.length > 50) S.acks.shift();
      showAck(m.ok, `${m.what}: ${m.msg}`);
    } else if (m.type === "series") {
      if (S.plot && !S.plot.live && S.plot.var === m.var) { S.plot.pts = m.points; S.plot.veh = m.veh; renderPlot(); }
    }
    S.handleTimes.push(performance.now() - t0);
    if (S.handleTimes.length > 2000) S.handleTimes.splice(0, 1000);
  }
  function connect() {
    const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
    S.ws = ws;
    ws.onopen = () => { S.connected = true; const c = $("conn"); c.textContent = "connected"; c.className = "badge ok"; };
    ws.onmessage = onMessage;
    ws.onclose = () => {
      S.connected = false;
      const c = $("conn"); c.textContent = "disconnected — retrying"; c.className = "badge bad";
      setTimeout(connect, 1000);
    };
  }

  // ---------------------------------------------------------------- input
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const r = canvas.getBoundingClientRect();
    zoom(e.deltaY < 0 ? 1.2 : 1 / 1.2, e.clientX - r.left, e.clientY - r.top);
  }, { passive: false });
  canvas.addEventListener("mousedown", (e) => {
    const r = canvas.getBoundingClientRect();
    const px = e.clientX - r.left, py = e.clientY - r.top;
    if (S.measure.on) {
      const w = toWorld(px, py);
      if (!S.measure.a || S.measure.b) { S.measure.a = w; S.measure.b = null; } else S.measure.b = w;
      S.dirty = true;
      return;
    }
    S.dragging = { px, py, cx: S.view.cx, cy: S.view.cy, moved: false };
  });
  window.addEventListener("mousemove", (e) => {
    const r = canvas.getBoundingClientRect();
    const px = e.clientX - r.left, py = e.clientY - r.top;
    if (px >= 0 && py >= 0 && px <= r.width && py <= r.height) {
      const [x, y] = toWorld(px, py);
      $("cursor").textContent = `x ${x.toFixed(1)} m, y ${y.toFixed(1)} m`;
      if (S.measure.on && S.measure.a && !S.measure.b) { S.measure.hover = [x, y]; S.dirty = true; }
    }
    const d = S.dragging;
    if (d) {
      if (Math.abs(px - d.px) + Math.abs(py - d.py) > 3) { d.moved = true; S.follow = null; S.userMoved = true; }
      S.view.cx = d.cx - (px - d.px) / S.view.scale;
      S.view.cy = d.cy + (py - d.py) / S.view.scale;
      S.dirty = true;
    }
  });
  window.addEventListener("mouseup", () => { S.dragging = null; });
  window.addEventListener("resize", () => { S.dirty = true; });
  $("zoom-in").addEventListener("click", () => zoom(1.5));
  $("zoom-out").addEventListener("click", () => zoom(1 / 1.5));
  $("fit").addEventListener("click", () => { S.follow = null; S.userMoved = false; fit(); });
  $("measure").addEventListener("click", () => {
    S.measure = { on: !S.measure.on, a: null, b: null };
    $("measure").classList.toggle("on", S.measure.on);
    canvas.classList.toggle("measuring", S.measure.on);
    S.dirty = true;
  });
  $("show-trails").addEventListener("change", () => { S.dirty = true; });
  $("show-labels").addEventListener("change", () => { S.dirty = true; });
  $("clear-trails").addEventListener("click", () => { for (const t of S.trails.values()) t.length = 0; S.dirty = true; });
  $("allstop").addEventListener("click", () => send({ type: "allstop" }));
  $("actions").addEventListener("change", (e) => {
    const v = e.target.value;
    if (v !== "") send({ type: "action", index: +v, target: target() });
    e.target.value = "";
  });
  $("poke").addEventListener("submit", (e) => {
    e.preventDefault();
    const v = $("poke-var").value.trim();
    if (v) send({ type: "poke", var: v, value: $("poke-val").value, target: target() });
  });
  $("watch-form").addEventListener("submit", (e) => {
    e.preventDefault();
    const v = $("watch-var").value.trim();
    if (v && !S.watch.includes(v)) { S.watch.push(v); sendWatch(); renderVars(); }
    $("watch-var").value = "";
  });
  $("plot-form").addEventListener("submit", (e) => {
    e.preventDefault();
    startPlot($("plot-var").value.trim(), $("plot-veh").value);
  });
  $("play").addEventListener("click", () => {
    const playing = $("play").innerHTML.charCodeAt(0) !== 9654;
    send({ type: playing ? "pause" : "play" });
  });
  $("speed").addEventListener("change", (e) => send({ type: "speed", x: +e.target.value }));
  const slider = $("slider");
  slider.addEventListener("input", () => { S.sliderBusy = true; send({ type: "seek", time: +slider.value }); });
  slider.addEventListener("change", () => { send({ type: "seek", time: +slider.value }); S.sliderBusy = false; });

  // ---------------------------------------------------------------- for tests
  function pct(a, p) {
    if (!a.length) return 0;
    const s = [...a].sort((x, y) => x - y);
    return s[Math.min(s.length - 1, Math.floor(p * s.length))];
  }
  window.bsmap = {
    state() {
      return {
        connected: S.connected,
        mode: S.hello ? S.hello.mode : null,
        viewOnly: S.hello ? S.hello.view_only : null,
        buttons: S.hello ? S.hello.buttons.map((b) => b.label) : [],
        time: S.time,
        seq: S.seq,
        frames: S.frames,
        nodes: [...S.nodes.values()],
        shapes: [...S.shapes.values()],
        trails: Object.fromEntries([...S.trails].map(([k, v]) => [k, v.length])),
        vars: [...S.vars.values()],
        watch: S.watch,
        acks: S.acks,
        follow: S.follow,
        view: S.view,
        plot: S.plot ? { var: S.plot.var, veh: S.plot.veh, n: S.plot.live ? (S.history.get(S.plot.veh + "|" + S.plot.var) || []).length : S.plot.pts.length } : null,
        measure: measureText(),
      };
    },
    stats() {
      return {
        renders: S.renders,
        frames: S.frames,
        node_updates: S.nodeUpdates,
        draw_ms_p50: pct(S.drawTimes, 0.5),
        draw_ms_p95: pct(S.drawTimes, 0.95),
        draw_ms_max: S.drawTimes.length ? Math.max(...S.drawTimes) : 0,
        handle_ms_p50: pct(S.handleTimes, 0.5),
        handle_ms_p95: pct(S.handleTimes, 0.95),
        samples: S.drawTimes.length,
      };
    },
    resetStats() { S.drawTimes = []; S.handleTimes = []; S.renders = 0; S.nodeUpdates = 0; },
    world(x, y) { const z = size(); return toScreen(x, y, z); },
    redraw() { S.dirty = true; },
  };

  connect();
  requestAnimationFrame(loop);
})();
