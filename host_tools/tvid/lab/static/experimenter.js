// SPDX-License-Identifier: MIT
// The experimenter's page: the session's protocol and progress, and the live identification of
// the run in flight (Ke, Kedot with their one-sigma band under --sigma, each detector's band and
// its detections, the true change time, the participant's press), where the estimates come from
// (in-process or tvid-fw over the bus), runs flown again after an incomplete attempt and runs
// not saved. It sends only start and abort, over its own key-guarded socket.
"use strict";
(function () {
  const key = new URLSearchParams(location.search).get("key") || "";
  const $ = (id) => document.getElementById(id);
  let ws = null, status = null, trace = [], presses = [], confirmedAt = {};

  function send(obj) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); }
  $("start").onclick = () => send({type: "start"});
  $("abort").onclick = () => send({type: "abort"});
  const fmt = (v, d) => (v === null || v === undefined) ? "–" : Number(v).toFixed(d === undefined ? 2 : d);

  function renderStatus() {
    const s = status;
    $("phase").textContent = `phase: ${s.phase}` + (s.phase === "rest" ? ` (${fmt(s.rest_left, 0)} s)` : "") +
      ` · participant page ${s.participant ? "connected" : "not connected"}` +
      ` · estimates: ${(s.config && s.config.estimates) || "in-process"}` +
      (s.unsaved && s.unsaved.length ? ` · NOT SAVED yet: ${s.unsaved.join(", ")}` : "");
    const n = s.next;
    $("next").textContent = s.current ? `flying ${s.current.label} (${s.current.condition}, run-in ${s.current.run_in} s, ` +
      `change at ${fmt(s.t_change)} s)` : n ? `next: ${n.label} — ${n.condition}, run-in ${n.run_in} s` +
      (n.training ? " (training)" : "") + (n.attempt ? ` — the same run again: the last attempt was incomplete` : "") +
      ` · ${s.finished.length} of ${s.runs} runs done` : "session complete";
    const body = $("runs").tBodies[0];
    body.innerHTML = "";
    for (const f of s.finished) {
      const tr = body.insertRow();
      const det = f.detections.filter((d) => d.confirmed).map((d) => `${d.name} ${fmt(d.confirmation_time)}`).join(", ") || "none";
      const t = f.timing;
      const state = (f.complete ? "complete" : `incomplete: ${f.end_reason}` + (f.again ? ` → again as ${f.again}` : "")) +
        (f.saved ? "" : " · NOT SAVED (kept in memory)");
      const cells = [f.label, f.condition + (f.training ? " (training)" : ""), f.run_in, state,
        f.t_press.length ? fmt(f.t_press[0]) : "none", det, fmt(t.jitter_ms.p99), `${t.late} / ${t.missed}`,
        fmt(t.input_to_display_ms.p50, 1)];
      for (const c of cells) tr.insertCell().textContent = c;
      if (f.error) tr.insertCell().textContent = f.error;
    }
    const r = Object.entries(s.refused).map(([k, v]) => `${k} ${v}`).join(", ");
    $("refused").textContent = r ? `refused messages and clients: ${r}` : "";
  }

  function plot(param) {
    const c = $("plot-" + param), g = c.getContext("2d"), w = c.width, h = c.height;
    g.clearRect(0, 0, w, h);
    if (!status || !status.current || trace.length === 0) return;
    const tEnd = trace[trace.length - 1].n * 0.01, tx = (t) => 40 + (w - 50) * t / tEnd;
    const vals = trace.map((p) => p[param]).filter((v) => v !== null);
    const dets = status.detectors.map((d, i) => [d, i]).filter(([d]) => d.param === param);
    let lo = Math.min(...vals, 0), hi = Math.max(...vals, 0.01);
    const pad = (hi - lo) * 0.1; lo -= pad; hi += pad;
    const ty = (v) => h - 15 - (h - 25) * (v - lo) / (hi - lo);
    g.fillStyle = "#000"; g.fillText(param, 4, 12);
    for (const [d, i] of dets) {                       // the band of each detector
      g.fillStyle = "rgba(80,120,255,0.15)";
      for (const p of trace) if (p.centre[i] !== null) {
        g.fillRect(tx(p.t), ty(p.centre[i] + d.delta), 2, ty(p.centre[i] - d.delta) - ty(p.centre[i] + d.delta));
      }
      g.fillStyle = "#c00";
      for (const p of trace) if (p.raw[i]) g.fillRect(tx(p.t), h - 12, 2, 4);
      if (confirmedAt[i] !== undefined) { g.fillRect(tx(confirmedAt[i]), 0, 2, h); g.fillText(d.name, tx(confirmedAt[i]) + 3, 24 + 12 * i); }
    }
    const sk = "sigma_" + param;                       // with --sigma: the estimate +- one sigma
    g.fillStyle = "rgba(0,0,0,0.12)";
    for (const p of trace) if (p.valid && p[param] !== null && p[sk] !== null && p[sk] !== undefined) {
      g.fillRect(tx(p.t), ty(p[param] + p[sk]), 2, ty(p[param] - p[sk]) - ty(p[param] + p[sk]));
    }
    g.strokeStyle = "#000"; g.beginPath();
    let first = true;
    for (const p of trace) if (p[param] !== null && p.valid) {
      if (first) { g.moveTo(tx(p.t), ty(p[param])); first = false; } else g.lineTo(tx(p.t), ty(p[param]));
    }
    g.stroke();
    g.fillStyle = "#080"; g.fillRect(tx(status.t_change), 0, 2, h); g.fillText("change", tx(status.t_change) + 3, h - 18);
    g.fillStyle = "#a0a";
    for (const t of presses) { g.fillRect(tx(t), 0, 2, h); g.fillText("press", tx(t) + 3, 36); }
  }

  function connect() {
    ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host +
                       "/ws/experimenter?key=" + encodeURIComponent(key));
    ws.onmessage = function (ev) {
      const m = JSON.parse(ev.data);
      if (m.type === "status") {
        if (status && status.current && !m.current) { /* keep the last run's plot */ }
        if (m.current && (!status || !status.current || status.current.label !== m.current.label)) {
          trace = []; presses = []; confirmedAt = {};
        }
        status = m; renderStatus(); $("msg").textContent = "";
      } else if (m.type === "live") {
        trace.push(m); presses = m.presses;
        m.confirmed.forEach((c, i) => { if (c && confirmedAt[i] === undefined) confirmedAt[i] = m.t; });
        $("live").textContent = `t ${fmt(m.t)} s of ${fmt(m.n * 0.01)} · Ke ${fmt(m.Ke, 4)} · Kedot ${fmt(m.Kedot, 4)}` +
          (m.valid ? "" : " (not valid)") +
          (m.converging === null ? "" : ` · σ Ke ${fmt(m.sigma_Ke, 4)} · σ Kedot ${fmt(m.sigma_Kedot, 4)}` +
           (m.converging ? " · converging" : " · converged")) + ` · late samples ${m.late}`;
        plot("Ke"); plot("Kedot");
      } else if (m.type === "error") {
        $("msg").textContent = m.message;
      }
    };
    ws.onclose = (ev) => { $("phase").textContent = "disconnected: " + (ev.reason || ev.code); };
  }
  connect();
})();
