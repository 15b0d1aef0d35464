// vinum dashboard: draws the JSON frames of vinum_bt/trial.py (see docs/dashboard.md).
//
// The server sends {type:"hello"}, then {type:"tree"}, then one {type:"tick"} frame per
// tick (each self-contained: statuses, mission values, vines, counters, last events).
// The page keeps every frame it gets, so the timeline can scrub back through the run;
// in a replay the whole trial arrives at once and the page plays it back itself.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const SVG = "http://www.w3.org/2000/svg";
  const SYMBOL = { RUNNING: "●", SUCCESS: "✔", FAILURE: "✘", INVALID: "·" };
  const VINE_COLOUR = { pending: "#cfd8dc", reached: "#4fc3f7", pruned: "#66bb6a", skipped: "#ffca28", failed: "#ef5350", suspected_missing: "#ab47bc" }; // vinum_bt.types.VIEW_COLOURS
  const EVENT_COLOUR = { vine_confirmed: "#cfd8dc", row_fitted: "#9ccc65", goal_sent: "#ff7043", arrived: "#4fc3f7",
    pruned: "#66bb6a", skipped: "#ffca28", fault: "#ef5350", failed: "#ef5350" };
  const BOX_W = 150, BOX_H = 40, GAP = 34, ROW_H = 50, PAD = 16;
  const READABLE = 0.8; // the smallest scale follow uses: 13 px names stay above 10 px

  const S = {
    mode: "live", tree: null, nodes: new Map(), rootId: null, frames: [], cursor: -1,
    follow: true, playing: false, playClock: 0, collapsed: new Set(), selected: null,
    bounds: null, dirty: true, layoutDirty: true, nodeEls: new Map(), edgeEls: new Map(),
    followTree: true, view: null, target: null, ended: null, controls: false, bbIndex: new Map(),
    cost: { frames: 0, ms: 0, layoutMs: 0 }, // main-thread time spent drawing (benchmarks/dashboard_big_tree.py)
  };
  window.vinumDashboard = S; // for the curious (and the browser tests)

  // ---------------------------------------------------------------- connection
  function connect() {
    const token = new URLSearchParams(location.search).get("token");
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${scheme}//${location.host}/ws${token ? "?token=" + encodeURIComponent(token) : ""}`);
    ws.onopen = () => setConnection(true);
    ws.onclose = () => { setConnection(false); setTimeout(connect, 1500); };
    ws.onmessage = (message) => receive(JSON.parse(message.data));
    S.ws = ws;
  }

  // ---------------------------------------------------------------- operator controls
  // Shown only while the run is live and has an operator, and only the ones that apply
  // now; the confirmation is a prompt over the page with a countdown in the operator's
  // time (the frame's left_s, counted down on the wall clock until the next frame).
  function sendOperator(what) {
    if (!S.ws || S.ws.readyState !== 1) return;
    const vine = S.operator && S.operator.waiting_for;
    S.ws.send(JSON.stringify({ type: "operator", what, vine_id: (what === "confirm" || what === "skip") ? vine : null }));
    if (what === "confirm" || what === "skip") S.answered = vine;
  }

  function paintOperator() {
    const latest = S.frames[S.frames.length - 1];
    const m = (latest && latest.mission) || {};
    const op = m.operator || null;
    const live = S.mode === "live" && S.controls && !S.ended;
    S.operator = op;
    $("controls").hidden = !live || !op;
    const ask = m.confirm && op && op.waiting_for !== null && op.waiting_for !== undefined ? m.confirm : null;
    const prompt = $("prompt");
    prompt.hidden = !live || !ask || S.answered === ask.vine_id;
    if (!op) return;
    const show = { pause: !op.paused && !op.estopped, resume: op.paused && !op.estopped, estop: !op.estopped, clear_estop: op.estopped };
    document.querySelectorAll("#controls [data-op]").forEach((b) => { b.hidden = !show[b.dataset.op]; });
    $("op-state").textContent = op.estopped ? "E-STOPPED" : op.paused ? "paused" : "running";
    if (prompt.hidden) return;
    $("prompt-text").textContent = `Prune vine ${ask.vine_id}?`;
    if (ask.left_s === null || ask.left_s === undefined) {
      $("prompt-left").textContent = "no time limit"; $("prompt-bar").style.width = "100%";
      return;
    }
    const left = Math.max(0, ask.left_s - (performance.now() - S.latestAt) / 1000);
    $("prompt-left").textContent = `${Math.ceil(left)} s left, then ${S.policy || "skip"}`;
    $("prompt-bar").style.width = `${(100 * left / ask.timeout_s).toFixed(1)}%`;
  }

  function setConnection(up) {
    const el = $("conn");
    el.className = "conn " + (up ? "up" : "down");
    el.textContent = up ? "connected" : "offline";
  }

  function receive(frame) {
    if (frame.type === "hello") {
      S.mode = frame.mode;
      S.frames = []; S.cursor = -1; S.bounds = null;
      S.follow = S.mode === "live"; S.playing = false;
      $("mode").textContent = S.mode;
      $("mode").className = "badge " + S.mode;
      document.body.dataset.mode = S.mode;
      S.controls = !!frame.controls; S.ended = null;
    } else if (frame.type === "operator_error") {
      $("op-state").textContent = frame.message;
    } else if (frame.type === "tree") {
      S.tree = frame;
      S.nodes = new Map(frame.nodes.map((n) => [n.id, { ...n, label: frame.labels[n.id], shortPath: frame.paths[n.id] }]));
      S.rootId = (frame.nodes.find((n) => n.parent === null) || {}).id || null;
      S.bbIndex = new Map((frame.blackboard_keys || []).map((k, i) => [k, i]));
      S.layoutDirty = true; S.view = null; S.ended = null;
      $("tree-name").textContent = frame.tree_name;
      $("tree-name").title = frame.source || "";
      document.title = `vinum · ${frame.tree_name}`;
    } else if (frame.type === "tick") {
      S.frames.push(frame);
      growBounds(frame);
      if (S.follow || S.cursor < 0) S.cursor = S.frames.length - 1;
      S.latestAt = performance.now();
      for (const e of frame.new_events || []) if (e.name === "confirm_requested") S.policy = e.data.on_timeout;
    } else if (frame.type === "ended") {
      S.ended = frame;
      $("ended").hidden = false;
      $("ended").textContent = `run ended · ${frame.status}`;
    }
    S.dirty = true;
  }

  // ---------------------------------------------------------------- helpers
  function el(tag, attrs, parent, text) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (text !== undefined) node.textContent = text;
    if (parent) parent.appendChild(node);
    return node;
  }
  const fmt = (v, digits = 1, unit = "") => (v === null || v === undefined || Number.isNaN(v) ? "–" : `${Number(v).toFixed(digits)}${unit}`);
  const clip = (text, n) => (text.length > n ? text.slice(0, n - 1) + "…" : text);
  const frame = () => (S.cursor >= 0 ? S.frames[S.cursor] : null);
  function escapeHtml(text) {
    return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  }
  function statusOf(f) {
    const map = new Map();
    if (f) for (const [id, status, feedback] of f.nodes) map.set(id, { status, feedback });
    return map;
  }

  // ---------------------------------------------------------------- tree
  // Laid out once per tree (or fold), drawn in one <g id="viewport"> whose transform
  // pans and zooms; every tick only changes classes and texts of nodes that changed.
  // "follow" (on by default, off once the user pans or zooms) keeps the running leaf
  // in view at a readable scale, like Groot2's monitor; "fit" shows the whole tree.
  function descendants(id) {
    const node = S.nodes.get(id);
    let count = 0;
    for (const c of (node && node.children) || []) if (S.nodes.has(c)) count += 1 + descendants(c);
    return count;
  }

  const boxWidth = (node) => Math.max(BOX_W, 44 + Math.max(node.label.length * 7.8, node.type.length * 6));

  function layoutTree() {
    const root = $("viewport");
    root.replaceChildren();
    S.nodeEls.clear(); S.edgeEls.clear(); S.boxes = new Map();
    if (!S.rootId) return;
    const depthOf = new Map(), rowOf = new Map(), colW = [];
    let row = 0;
    const place = (id, depth) => {
      const node = S.nodes.get(id);
      colW[depth] = Math.max(colW[depth] || 0, boxWidth(node));
      depthOf.set(id, depth);
      const kids = S.collapsed.has(id) ? [] : (node.children || []).filter((c) => S.nodes.has(c));
      let y;
      if (!kids.length) y = row++;
      else { const ys = kids.map((k) => place(k, depth + 1)); y = (ys[0] + ys[ys.length - 1]) / 2; }
      rowOf.set(id, y);
      return y;
    };
    place(S.rootId, 0);
    const colX = [PAD];
    for (let d = 1; d < colW.length; d++) colX[d] = colX[d - 1] + colW[d - 1] + GAP;
    S.treeSize = { w: colX[colW.length - 1] + colW[colW.length - 1] + PAD + 60, h: PAD * 2 + Math.max(row, 1) * ROW_H };
    const edges = el("g", {}, root), boxes = el("g", {}, root);
    for (const [id, depth] of depthOf) {
      const node = S.nodes.get(id), w = boxWidth(node);
      const p = { x: colX[depth], y: PAD + rowOf.get(id) * ROW_H, w };
      S.boxes.set(id, p);
      if (node.parent && depthOf.has(node.parent)) {
        const q = S.boxes.get(node.parent);
        const x1 = q.x + q.w, y1 = q.y + BOX_H / 2, x2 = p.x, y2 = p.y + BOX_H / 2, mx = (x1 + x2) / 2;
        S.edgeEls.set(id, el("path", { class: "edge", d: `M${x1},${y1} C${mx},${y1} ${mx},${y2} ${x2},${y2}` }, edges));
      }
      const g = el("g", { class: "node invalid", transform: `translate(${p.x},${p.y})`, "data-id": id, "data-name": node.label }, boxes);
      el("title", {}, g, `${node.shortPath}\n${node.type}`);
      el("rect", { class: "box", width: w, height: BOX_H }, g);
      const sym = el("text", { class: "sym", x: 10, y: 25 }, g, SYMBOL.INVALID);
      el("text", { class: "name", x: 28, y: 17 }, g, node.label);
      const sub = el("text", { class: "type", x: 28, y: 31 }, g, node.type);
      const kids = (node.children || []).filter((c) => S.nodes.has(c));
      if (kids.length) {
        const fold = el("g", { class: "fold", transform: `translate(${w},${BOX_H / 2})`, "data-fold": id }, g);
        el("circle", { r: 8 }, fold);
        el("text", { x: -4, y: 4 }, fold, S.collapsed.has(id) ? "+" : "−");
        fold.addEventListener("click", (e) => { e.stopPropagation(); toggleFold(id); });
        if (S.collapsed.has(id)) el("text", { class: "hidden-count", x: w + 14, y: BOX_H / 2 + 4 }, g, `${descendants(id)} hidden`);
      }
      g.addEventListener("click", () => { if (!S.dragged) { S.selected = id; S.dirty = true; } });
      S.nodeEls.set(id, { g, sym, sub, type: node.type, feedbackChars: Math.floor((w - 34) / 5.6) });
    }
    S.layoutDirty = false;
    panel(true);
    if (!S.view) fitView(true);
  }

  // --- the view: translate (x, y) and scale k of the viewport group
  // the panel's size, read once per layout or resize: reading it after a tick's writes would force a relayout
  function panel(fresh) {
    if (fresh || !S.panelSize) { const r = $("tree-scroll"); S.panelSize = { w: r.clientWidth, h: r.clientHeight }; }
    return S.panelSize;
  }
  function fitScale() { const p = panel(); return S.treeSize ? Math.min(p.w / S.treeSize.w, p.h / S.treeSize.h, 1.2) : 1; }
  function applyView() {
    if (S.view) $("viewport").setAttribute("transform", `translate(${S.view.x.toFixed(1)},${S.view.y.toFixed(1)}) scale(${S.view.k.toFixed(4)})`);
  }
  function fitView(now) {
    if (!S.treeSize) return;
    const p = panel(), k = fitScale();
    setTarget({ x: (p.w - S.treeSize.w * k) / 2, y: Math.max(0, (p.h - S.treeSize.h * k) / 2), k }, now);
  }
  function setTarget(target, now) {
    S.target = target;
    if (now || !S.view) { S.view = { ...target }; applyView(); }
  }
  // Where "follow" wants the view: the whole tree when it fits readably, else the
  // running tips (their bounding box) centred at a readable scale.
  function followTarget(tips) {
    if (!S.treeSize || !S.boxes) return null;
    const p = panel(), fit = fitScale();
    if (fit >= READABLE || !tips.length) {
      if (fit >= READABLE) return { x: (p.w - S.treeSize.w * fit) / 2, y: Math.max(0, (p.h - S.treeSize.h * fit) / 2), k: fit };
      return null;
    }
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (const id of tips) {
      const b = S.boxes.get(id);
      if (!b) continue;
      x0 = Math.min(x0, b.x); y0 = Math.min(y0, b.y); x1 = Math.max(x1, b.x + b.w); y1 = Math.max(y1, b.y + BOX_H);
    }
    if (!Number.isFinite(x0)) return null;
    const k = Math.max(READABLE, Math.min(1, (p.w - 40) / (x1 - x0), (p.h - 40) / (y1 - y0)));
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    // centred; tips wider than the panel: the first one's left edge 20 px in
    const left = (x1 - x0) * k <= p.w - 40 ? p.w / 2 - cx * k : 20 - x0 * k;
    return { x: left, y: p.h / 2 - cy * k, k };
  }
  function animateView() {
    if (!S.view || !S.target) return;
    const v = S.view, t = S.target, a = 0.3;
    if (Math.abs(v.x - t.x) < 0.5 && Math.abs(v.y - t.y) < 0.5 && Math.abs(v.k - t.k) < 1e-3) {
      if (v.x !== t.x || v.y !== t.y || v.k !== t.k) { S.view = { ...t }; applyView(); }
      S.settled = true; // the view shows what it aims at (the browser tests wait for this)
      return;
    }
    S.settled = false;
    S.view = { x: v.x + (t.x - v.x) * a, y: v.y + (t.y - v.y) * a, k: v.k + (t.k - v.k) * a };
    applyView();
  }
  function zoomAt(factor, px, py) {
    const v = S.target || S.view;
    if (!v) return;
    const k = Math.max(0.1, Math.min(3, v.k * factor));
    setFollowTree(false);
    setTarget({ x: px - (px - v.x) * (k / v.k), y: py - (py - v.y) * (k / v.k), k }, true);
  }
  function setFollowTree(on) {
    S.followTree = on;
    $("tree-follow").classList.toggle("following", on);
    if (on) S.dirty = true;
  }
  function initTreeView() {
    const box = $("tree-scroll");
    box.addEventListener("wheel", (e) => {
      e.preventDefault();
      const r = box.getBoundingClientRect();
      zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX - r.left, e.clientY - r.top);
    }, { passive: false });
    let drag = null;
    box.addEventListener("pointerdown", (e) => {
      if (e.button !== 0 || !S.view) return;
      drag = { x: e.clientX, y: e.clientY, vx: S.view.x, vy: S.view.y, moved: false };
      S.dragged = false;
    });
    window.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (!drag.moved && Math.hypot(dx, dy) < 4) return;
      drag.moved = true; S.dragged = true;
      box.classList.add("dragging");
      setFollowTree(false);
      setTarget({ x: drag.vx + dx, y: drag.vy + dy, k: S.view.k }, true);
    });
    window.addEventListener("pointerup", () => { drag = null; box.classList.remove("dragging"); setTimeout(() => { S.dragged = false; }, 0); });
    $("tree-follow").addEventListener("click", () => setFollowTree(true));
    $("tree-fit").addEventListener("click", () => { setFollowTree(false); fitView(false); });
    $("tree-in").addEventListener("click", () => { const p = panel(); zoomAt(1.25, p.w / 2, p.h / 2); });
    $("tree-out").addEventListener("click", () => { const p = panel(); zoomAt(0.8, p.w / 2, p.h / 2); });
  }

  function toggleFold(id) {
    if (S.collapsed.has(id)) S.collapsed.delete(id); else S.collapsed.add(id);
    S.layoutDirty = true; S.dirty = true;
  }

  function hiddenRunning(id, statuses) {
    for (const c of S.nodes.get(id).children || []) {
      if (!S.nodes.has(c)) continue;
      if ((statuses.get(c) || {}).status === "RUNNING" || hiddenRunning(c, statuses)) return true;
    }
    return false;
  }

  // The drawn nodes that show the running path's tips: RUNNING, no drawn child RUNNING.
  function runningTips(statuses) {
    const tips = [];
    for (const id of S.nodeEls.keys()) {
      const running = (statuses.get(id) || {}).status === "RUNNING" || (S.collapsed.has(id) && hiddenRunning(id, statuses));
      if (!running) continue;
      const kids = S.collapsed.has(id) ? [] : (S.nodes.get(id).children || []).filter((c) => S.nodeEls.has(c));
      if (!kids.some((c) => (statuses.get(c) || {}).status === "RUNNING" || (S.collapsed.has(c) && hiddenRunning(c, statuses)))) tips.push(id);
    }
    return tips;
  }

  function paintTree(statuses) {
    // every write is skipped when its value did not change: a big tree costs its changes only
    const tips = new Set(runningTips(statuses));
    for (const [id, parts] of S.nodeEls) {
      const st = (statuses.get(id) || { status: "INVALID", feedback: "" });
      let status = st.status;
      if (status !== "RUNNING" && S.collapsed.has(id) && hiddenRunning(id, statuses)) status = "RUNNING";
      const cls = `node ${status.toLowerCase()}${tips.has(id) ? " tip" : ""}${S.selected === id ? " selected" : ""}`;
      const shown = st.feedback && st.status !== "INVALID";
      const sub = shown ? clip(st.feedback, parts.feedbackChars) : parts.type;
      const edge = `edge ${st.status === "RUNNING" ? "running" : st.status === "INVALID" ? "" : st.status.toLowerCase()}`;
      const last = parts.last || (parts.last = {});
      if (last.cls !== cls) { parts.g.setAttribute("class", cls); last.cls = cls; }
      if (last.status !== st.status) { parts.g.dataset.status = st.status; last.status = st.status; }
      if (last.sym !== status) { parts.sym.textContent = SYMBOL[status] || "?"; last.sym = status; }
      if (last.sub !== sub) { parts.sub.textContent = sub; parts.sub.setAttribute("class", shown ? "fb" : "type"); last.sub = sub; }
      const edgeEl = S.edgeEls.get(id);
      if (edgeEl && last.edge !== edge) { edgeEl.setAttribute("class", edge); last.edge = edge; }
    }
    if (S.followTree) {
      const target = followTarget([...tips]);
      if (target) setTarget(target, false);
    }
    return [...tips];
  }

  // ---------------------------------------------------------------- details
  function lastFeedback(id) {
    for (let i = S.cursor; i >= 0; i--) {
      for (const [nid, , fb] of S.frames[i].nodes) if (nid === id && fb) return { fb, t: S.frames[i].t };
    }
    return null;
  }

  function paintDetails(statuses) {
    const body = $("details-body");
    const node = S.selected && S.nodes.get(S.selected);
    if (!node) { body.className = "details empty"; body.textContent = "Click a node in the tree."; return; }
    const st = statuses.get(node.id) || { status: "INVALID", feedback: "" };
    const last = lastFeedback(node.id);
    const ports = Object.entries(node.ports || {});
    const values = (frame() || {}).blackboard || [];
    const portRows = ports.length
      ? ports.map(([port, key]) => {
          const i = S.bbIndex.get(key), value = i === undefined ? null : values[i];
          const where = key.endsWith("__const") ? "literal" : key.split("/").filter(Boolean).slice(-2).join("/");
          return `<tr><th>${escapeHtml(port)}</th><td class="value">${escapeHtml(value ?? "–")}</td><td><code title="${escapeHtml(key)}">${escapeHtml(where)}</code></td></tr>`;
        }).join("")
      : `<tr><td colspan="3" class="muted">no ports</td></tr>`;
    const html = `
      <h3>${escapeHtml(SYMBOL[st.status] || "")} ${escapeHtml(node.label)}</h3>
      <table>
        <tr><th>type</th><td>${escapeHtml(node.type)}</td></tr>
        <tr><th>status</th><td class="status">${escapeHtml(st.status)}</td></tr>
        <tr><th>feedback</th><td>${escapeHtml(st.feedback || "–")}</td></tr>
        <tr><th>last feedback</th><td>${last ? `${escapeHtml(last.fb)} <span class="muted">(t ${fmt(last.t)} s)</span>` : "–"}</td></tr>
        <tr><th>path</th><td>${escapeHtml(node.shortPath)}</td></tr>
        <tr><th>name</th><td>${escapeHtml(node.name)}</td></tr>
        <tr><th>id</th><td><code>${escapeHtml(node.id)}</code></td></tr>
      </table>
      <h3 class="sub">ports · value now · blackboard key</h3>
      <table class="ports">${portRows}</table>`;
    if (body.dataset.html !== html) { body.innerHTML = html; body.dataset.html = html; }
    body.className = "details";
  }

  // ---------------------------------------------------------------- map
  function points(f) {
    const m = f.mission || {};
    const out = [];
    if (m.pose) out.push([m.pose.x, m.pose.y]);
    for (const v of f.vines || []) if (v.x !== undefined && v.x !== null) out.push([v.x, v.y]);
    for (const d of m.detections || []) out.push([d.x, d.y]);
    const g = goalPose(m.goal);
    if (g) out.push([g.x, g.y]);
    return out.filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y));
  }

  function growBounds(f) {
    for (const [x, y] of points(f)) {
      if (!S.bounds) S.bounds = { x0: x, x1: x, y0: y, y1: y };
      const b = S.bounds;
      b.x0 = Math.min(b.x0, x); b.x1 = Math.max(b.x1, x); b.y0 = Math.min(b.y0, y); b.y1 = Math.max(b.y1, y);
    }
  }

  function goalPose(goal) {
    if (goal && typeof goal === "object" && goal.goal && typeof goal.goal === "object") goal = goal.goal;
    return goal && Number.isFinite(goal.x) && Number.isFinite(goal.y) ? goal : null;
  }

  function paintMap(f) {
    const canvas = $("map");
    const dpr = window.devicePixelRatio || 1;
    const { w, h } = S.sizes.map;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    if (!f || !S.bounds || w < 10 || h < 10) return;
    const b = S.bounds, margin = 1.0;
    const spanX = Math.max(b.x1 - b.x0, 2) + 2 * margin, spanY = Math.max(b.y1 - b.y0, 2) + 2 * margin;
    const scale = Math.min(w / spanX, h / spanY);
    const cx = (b.x0 + b.x1) / 2, cy = (b.y0 + b.y1) / 2;
    const X = (x) => w / 2 + (x - cx) * scale, Y = (y) => h / 2 - (y - cy) * scale;
    const m = f.mission || {};

    // grid, one line per metre (or per 5 m when zoomed out)
    const step = scale > 25 ? 1 : 5;
    ctx.strokeStyle = "#1d2a22"; ctx.lineWidth = 1; ctx.fillStyle = "#4e6155"; ctx.font = "10px sans-serif";
    for (let gx = Math.floor((cx - w / 2 / scale) / step) * step; X(gx) < w; gx += step) {
      ctx.beginPath(); ctx.moveTo(X(gx), 0); ctx.lineTo(X(gx), h); ctx.stroke(); ctx.fillText(`${gx} m`, X(gx) + 3, h - 4);
    }
    for (let gy = Math.floor((cy - h / 2 / scale) / step) * step; Y(gy) > 0; gy += step) {
      ctx.beginPath(); ctx.moveTo(0, Y(gy)); ctx.lineTo(w, Y(gy)); ctx.stroke(); ctx.fillText(`${gy} m`, 3, Y(gy) - 3);
    }
    $("map-scale").textContent = `grid ${step} m · ${b.x1 - b.x0 > 0 ? fmt(b.x1 - b.x0) : "0"} × ${fmt(b.y1 - b.y0)} m seen`;

    // the fitted row line
    if (m.row && m.row.point && m.row.direction) {
      const [px, py] = m.row.point, [dx, dy] = m.row.direction, L = spanX + spanY;
      ctx.strokeStyle = "#9ccc65"; ctx.lineWidth = 2; ctx.setLineDash([8, 6]);
      ctx.beginPath(); ctx.moveTo(X(px - dx * L), Y(py - dy * L)); ctx.lineTo(X(px + dx * L), Y(py + dy * L)); ctx.stroke();
      ctx.setLineDash([]);
    }
    // detections of this tick, and tracks not yet confirmed
    ctx.fillStyle = "rgba(144,164,174,.75)";
    for (const d of m.detections || []) { ctx.beginPath(); ctx.arc(X(d.x), Y(d.y), 2.5, 0, 2 * Math.PI); ctx.fill(); }
    ctx.strokeStyle = "rgba(207,216,220,.5)"; ctx.lineWidth = 1;
    for (const t of m.tracks || []) if (!t.confirmed) { ctx.beginPath(); ctx.arc(X(t.x), Y(t.y), 6, 0, 2 * Math.PI); ctx.stroke(); }

    // the robot's path up to this tick
    ctx.strokeStyle = "#4fc3f7"; ctx.lineWidth = 2; ctx.beginPath();
    let started = false;
    for (let i = 0; i <= S.cursor; i++) {
      const p = S.frames[i].mission && S.frames[i].mission.pose;
      if (!p) continue;
      if (!started) { ctx.moveTo(X(p.x), Y(p.y)); started = true; } else ctx.lineTo(X(p.x), Y(p.y));
    }
    ctx.stroke();

    // vines with ids and status
    const current = f.summary ? f.summary.current_vine : null;
    const r = Math.max(6, 0.12 * scale);
    ctx.font = "bold 12px sans-serif"; ctx.textAlign = "center";
    for (const v of f.vines || []) {
      if (!Number.isFinite(v.x) || !Number.isFinite(v.y)) continue;
      if (v.id === current) {
        ctx.strokeStyle = "#ffb300"; ctx.lineWidth = 3; ctx.beginPath(); ctx.arc(X(v.x), Y(v.y), r + 5, 0, 2 * Math.PI); ctx.stroke();
      }
      ctx.fillStyle = VINE_COLOUR[v.status] || "#cfd8dc"; ctx.strokeStyle = "#0b110d"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(X(v.x), Y(v.y), r, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = "#e3e8ee"; ctx.fillText(`#${v.id}`, X(v.x), Y(v.y) - r - 6);
    }
    ctx.textAlign = "start";

    // the current goal
    const g = goalPose(m.goal);
    if (g) {
      const gx = X(g.x), gy = Y(g.y), s = 7;
      ctx.strokeStyle = "#ff7043"; ctx.lineWidth = 2.5;
      ctx.beginPath(); ctx.moveTo(gx - s, gy - s); ctx.lineTo(gx + s, gy + s); ctx.moveTo(gx + s, gy - s); ctx.lineTo(gx - s, gy + s); ctx.stroke();
      const yaw = g.yaw || 0;
      ctx.beginPath(); ctx.moveTo(gx, gy); ctx.lineTo(gx + Math.cos(yaw) * 18, gy - Math.sin(yaw) * 18); ctx.stroke();
    }
    // the robot
    if (m.pose) {
      const px = X(m.pose.x), py = Y(m.pose.y), yaw = m.pose.yaw || 0, L = Math.max(14, 0.45 * scale), W = L * 0.6;
      ctx.save(); ctx.translate(px, py); ctx.rotate(-yaw);
      ctx.fillStyle = "#e3f2fd"; ctx.strokeStyle = "#1565c0"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(L * 0.6, 0); ctx.lineTo(-L * 0.4, W / 2); ctx.lineTo(-L * 0.25, 0); ctx.lineTo(-L * 0.4, -W / 2); ctx.closePath();
      ctx.fill(); ctx.stroke(); ctx.restore();
    }
  }

  function paintChips(f) {
    const box = $("vine-chips");
    const current = f && f.summary ? f.summary.current_vine : null;
    const html = ((f && f.vines) || []).map((v) => {
      const err = v.error_m !== undefined && v.error_m !== null ? ` · ${fmt(v.error_m * 100, 1)} cm` : "";
      return `<span class="chip ${escapeHtml(v.status)}${v.id === current ? " current" : ""}" data-vine="${v.id}" data-status="${escapeHtml(v.status)}">#${v.id} ${escapeHtml(v.status)}${err}</span>`;
    }).join("");
    if (box.dataset.html !== html) { box.innerHTML = html; box.dataset.html = html; }
  }

  // ---------------------------------------------------------------- counters, events, timeline
  function paintCounters(f) {
    const s = (f && f.summary) || {};
    $("c-confirmed").textContent = s.confirmed ?? 0;
    $("c-visited").textContent = s.visited ?? 0;
    $("c-total").textContent = s.total ?? 0;
    $("c-pruned").textContent = s.pruned ?? 0;
    const progress = Math.max(0, Math.min(1, s.progress || 0));
    $("progress-bar").style.width = `${(progress * 100).toFixed(1)}%`;
    $("progress-label").textContent = s.row_length_m
      ? `row ${fmt(Math.max(0, s.along_m || 0))} / ${fmt(s.row_length_m)} m · ${s.visited ?? 0}/${s.total ?? 0} vines`
      : `${s.visited ?? 0}/${s.total ?? 0} vines visited`;
    $("f-vine").textContent = s.current_vine ?? "–";
    $("f-heading").textContent = fmt(s.row_heading_deg, 1, "°");
    $("f-walked").textContent = fmt(s.distance_m, 1, " m");
    $("f-elapsed").textContent = fmt(s.elapsed_s, 1, " s");
    $("f-detections").textContent = s.detections ?? "–";
    $("f-running").textContent = (s.active || []).map((p) => p.split("/").pop()).join(", ") || "–";
    $("f-running").title = (s.active || []).join("\n");
    const status = S.ended && S.cursor === S.frames.length - 1 ? S.ended.status : f ? f.status : "INVALID";
    const pill = $("root-status");
    pill.className = `pill ${status.toLowerCase()}`;
    pill.textContent = `${SYMBOL[status] || ""} ${status}`;
    $("clock-t").textContent = f ? `t ${fmt(f.t)} s` : "t –";
    $("clock-seq").textContent = f ? `tick ${f.seq}` : "tick –";
  }

  function paintEvents(f) {
    const list = $("event-list");
    const recent = ((f && f.recent_events) || []).slice();
    if (S.ended && S.cursor === S.frames.length - 1) recent.push(S.ended.event);
    const events = recent.reverse();
    const html = events.length
      ? events.map((e) => `<li class="${escapeHtml(e.name)}"><time>${fmt(e.t)}</time><span>${escapeHtml(e.text)}</span></li>`).join("")
      : `<li class="empty">no mission events yet</li>`;
    if (list.dataset.html !== html) { list.innerHTML = html; list.dataset.html = html; }
  }

  function paintTimeline() {
    const scrub = $("scrub");
    const max = Math.max(0, S.frames.length - 1);
    if (Number(scrub.max) !== max) scrub.max = max;
    if (Number(scrub.value) !== S.cursor) scrub.value = Math.max(0, S.cursor);
    const f = frame();
    const last = S.frames[S.frames.length - 1];
    $("scrub-label").textContent = f ? `tick ${f.seq} / ${last.seq} · ${fmt(f.t)} s` : "–";
    $("play").textContent = S.playing ? "❚❚" : "▶";
    const live = $("live");
    live.classList.toggle("following", S.follow && S.mode === "live");
    live.style.display = S.mode === "live" ? "" : "none";
    const canvas = $("markers");
    const { w, h } = S.sizes.markers, dpr = window.devicePixelRatio || 1;
    if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr); S.markersFor = -1; }
    if (S.markersFor === S.frames.length) return;
    S.markersFor = S.frames.length;
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    S.frames.forEach((fr, i) => {
      for (const e of fr.new_events || []) {
        ctx.fillStyle = EVENT_COLOUR[e.name] || "#8a97a6";
        ctx.fillRect((max ? i / max : 0) * (w - 2), 1, 2, h - 2);
      }
    });
  }

  // ---------------------------------------------------------------- playback
  function setCursor(i) {
    S.cursor = Math.max(0, Math.min(S.frames.length - 1, i));
    S.follow = S.mode === "live" && S.cursor === S.frames.length - 1 && !S.playing;
    S.dirty = true;
  }

  function step(now) {
    if (S.playing && S.frames.length) {
      const dt = S.lastNow ? (now - S.lastNow) / 1000 : 0;
      S.playClock += dt * Number($("speed").value);
      while (S.cursor < S.frames.length - 1 && S.frames[S.cursor + 1].t <= S.playClock) S.cursor++;
      if (S.cursor >= S.frames.length - 1) {
        S.playing = false;
        S.follow = S.mode === "live";
      }
      S.dirty = true;
    }
    S.lastNow = now;
    if (S.layoutDirty) { const t0 = performance.now(); layoutTree(); S.cost.layoutMs += performance.now() - t0; }
    if (S.dirty) {
      const t0 = performance.now();
      S.dirty = false;
      // every size this frame needs, read before anything is written (no forced relayout)
      const size = (id) => { const c = $(id); return { w: c.clientWidth, h: c.clientHeight }; };
      S.sizes = { map: size("map"), markers: size("markers") };
      const f = frame();
      const statuses = statusOf(f);
      paintTree(statuses);
      paintDetails(statuses);
      paintMap(f);
      paintChips(f);
      paintCounters(f);
      paintEvents(f);
      paintTimeline();
      S.cost.frames += 1; S.cost.ms += performance.now() - t0;
    }
    paintOperator();
    animateView();
    requestAnimationFrame(step);
  }

  function togglePlay() {
    if (!S.frames.length) return;
    if (S.playing) { S.playing = false; S.follow = false; }
    else {
      if (S.cursor >= S.frames.length - 1) S.cursor = 0;
      S.playing = true; S.follow = false; S.playClock = S.frames[S.cursor].t;
    }
    S.dirty = true;
  }

  function init() {
    $("play").addEventListener("click", togglePlay);
    document.querySelectorAll("[data-op]").forEach((b) => b.addEventListener("click", () => sendOperator(b.dataset.op)));
    $("scrub").addEventListener("input", (e) => { S.playing = false; setCursor(Number(e.target.value)); });
    $("live").addEventListener("click", () => { S.playing = false; S.follow = true; S.cursor = S.frames.length - 1; S.dirty = true; });
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "INPUT" && e.key !== " ") return;
      if (e.key === " ") { e.preventDefault(); togglePlay(); }
      else if (e.key === "ArrowLeft") { S.playing = false; setCursor(S.cursor - 1); }
      else if (e.key === "ArrowRight") { S.playing = false; setCursor(S.cursor + 1); }
    });
    window.addEventListener("resize", () => { S.dirty = true; S.markersFor = -1; panel(true); if (!S.followTree) fitView(true); });
    initTreeView();
    connect();
    requestAnimationFrame(step);
  }

  init();
})();
