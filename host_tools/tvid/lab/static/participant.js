// SPDX-License-Identifier: MIT
// The participant's page: a compensatory display (fixed reference marker, the error indicator
// moving with y - ft = -e) drawn at display rate, and the stick streamed to the server, which
// runs the vehicle and the 100 Hz clock. Every input carries a sequence number and its time; the
// server returns the last number it applied with each state, so the page measures the delay from
// an input to the first frame that shows its effect. Frame times and those delays go back about
// once a second. Input events are the page's only way in: a test pilot drives it through them too.
"use strict";
(function () {
  const PX_PER_DEG = 60;          // display scale: 1 deg of error = 60 px
  const MOUSE_SPAN = 0.45;        // full stick at 45 % of the window height from its centre
  const canvas = document.getElementById("display");
  const overlay = document.getElementById("overlay");
  const ctx = canvas.getContext("2d");
  let ws = null, stickGain = null, x = 0, seq = 0, state = null, shownSeq = -1;
  let device = "mouse", lastFrame = null, padPressed = false, padAxis = null;
  const sentAt = new Map();       // seq -> performance.now() when sent
  let frames = [], delays = [];

  function send(obj) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); }
  function clamp(v) { return Math.max(-1, Math.min(1, v)); }

  function setStick(v) {
    x = clamp(v);
    seq += 1;
    const t = performance.now();
    sentAt.set(seq, t);
    if (sentAt.size > 2000) sentAt.delete(sentAt.keys().next().value);
    send({type: "stick", x: x, seq: seq, t: t});
  }
  function setDevice(kind, id) {
    if (device === kind) return;
    device = kind;
    send({type: "device", kind: kind, id: id || ""});
  }
  function press() { send({type: "press", t: performance.now()}); }

  // The mouse's vertical position: up from the window's centre = stick forward (+).
  function mouseStick(clientY) { return (window.innerHeight / 2 - clientY) / (MOUSE_SPAN * window.innerHeight); }
  function clientYFor(v) { return window.innerHeight / 2 - v * MOUSE_SPAN * window.innerHeight; }
  document.addEventListener("pointermove", function (ev) {
    if (device === "gamepad") return;
    setStick(mouseStick(ev.clientY));
  });
  document.addEventListener("keydown", function (ev) {
    if (ev.code === "Space" && !ev.repeat) { ev.preventDefault(); press(); }
  });

  function pollGamepad() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    for (const gp of pads) {
      if (!gp || gp.axes.length < 2) continue;
      const a = -gp.axes[1];                 // forward is negative on the Gamepad API's axis 1
      if (padAxis === null) padAxis = a;
      if (device !== "gamepad" && Math.abs(a - padAxis) > 0.05) setDevice("gamepad", gp.id);
      if (device === "gamepad" && a !== x) setStick(a);
      const b = gp.buttons.length > 0 && gp.buttons[0].pressed;
      if (b && !padPressed) press();
      padPressed = b;
      return;
    }
  }

  function draw(ts) {
    if (lastFrame !== null) frames.push(ts - lastFrame);
    lastFrame = ts;
    pollGamepad();
    const w = canvas.width = canvas.clientWidth, h = canvas.height = canvas.clientHeight;
    ctx.fillStyle = "#000"; ctx.fillRect(0, 0, w, h);
    const cx = w / 2, cy = h / 2;
    ctx.strokeStyle = "#4a4"; ctx.lineWidth = 3;          // the fixed reference marker
    ctx.beginPath(); ctx.moveTo(cx - 90, cy); ctx.lineTo(cx - 30, cy);
    ctx.moveTo(cx + 30, cy); ctx.lineTo(cx + 90, cy); ctx.stroke();
    if (state !== null) {
      const off = Math.max(-cy, Math.min(cy, -state.e * PX_PER_DEG));   // y - ft, up positive
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 4;          // the error indicator
      ctx.beginPath(); ctx.moveTo(cx - 60, cy - off); ctx.lineTo(cx + 60, cy - off); ctx.stroke();
      if (state.seq !== shownSeq && sentAt.has(state.seq)) {
        delays.push(performance.now() - sentAt.get(state.seq));
        shownSeq = state.seq;
      }
    }
    requestAnimationFrame(draw);
  }

  setInterval(function () {
    if (frames.length || delays.length) {
      send({type: "timing", frames: frames.slice(-256), delays: delays.slice(-256)});
      frames = []; delays = [];
    }
  }, 1000);

  function connect() {
    ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws/participant");
    ws.onmessage = function (ev) {
      const m = JSON.parse(ev.data);
      if (m.type === "state") {
        state = m;
        window.dispatchEvent(new CustomEvent("tvid-state", {detail: {k: m.k, e: m.e}}));
      } else if (m.type === "config") {
        stickGain = m.stick_gain;
      } else if (m.type === "phase") {
        overlay.textContent = m.phase === "running" ? "" :
          m.phase === "done" ? "Session complete. Thank you!" :
          m.phase === "rest" ? "Rest. The next run starts soon." : `Ready for run ${m.run + 1} of ${m.runs}.`;
        if (m.phase !== "running") state = null;
      } else if (m.type === "refused") {
        overlay.textContent = "This page was refused: " + m.message;
      } else if (m.type === "error") {
        console.warn("tvid lab:", m.message);
      }
    };
    ws.onclose = function (ev) {
      if (ev.code !== 4409) overlay.textContent = "Disconnected from the lab server.";
    };
  }
  // For a test pilot and the curious: the mapping of a stick value to the mouse's position.
  window.tvidLab = {clientYFor: clientYFor, stickGain: function () { return stickGain; }};
  connect();
  requestAnimationFrame(draw);
})();
