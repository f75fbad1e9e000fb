// SPDX-License-Identifier: MIT
// The simulator's pilot (tvid.lab.pilot.SyntheticPilot, no remnant) flying the participant's page
// through its own input path: it reads the displayed error as the page announces it (the
// 'tvid-state' event), and moves the "mouse" and presses Space with events dispatched into the
// page, as a person's hand would. window.__tvidPilot holds SyntheticPilot.js_params(). The
// participant's page never loads it: the browser benchmark and test inject it (add_init_script).
"use strict";
(function () {
  const P = window.__tvidPilot;
  const e = new Array(P.nk + 2).fill(0);       // e(k - nk - 1) .. e(k)
  let u1 = 0, u2 = 0, k = 0, pressed = false;
  function weight(t) {
    if (!P.adapts) return 0;
    const z = -P.rate * (t - P.t_mid);
    return z > 700 ? 0 : 1 / (1 + Math.exp(z));
  }
  window.addEventListener("tvid-state", function (ev) {
    e.shift(); e.push(ev.detail.e);
    const w = weight(k * P.T);
    const b0 = P.before[2] + w * (P.after[2] - P.before[2]);
    const b1 = P.before[3] + w * (P.after[3] - P.before[3]);
    const u = -P.before[0] * u1 - P.before[1] * u2 + b0 * e[1] + b1 * e[0];
    u2 = u1; u1 = u; k = ev.detail.k;
    const gain = window.tvidLab.stickGain() || 0.4;
    const x = Math.max(-1, Math.min(1, u / gain));
    document.dispatchEvent(new PointerEvent("pointermove", {clientX: window.innerWidth / 2,
      clientY: window.tvidLab.clientYFor(x), bubbles: true}));
    if (P.t_press !== null && !pressed && k * P.T >= P.t_press) {
      pressed = true;
      document.dispatchEvent(new KeyboardEvent("keydown", {code: "Space", key: " ", bubbles: true}));
    }
  });
})();
