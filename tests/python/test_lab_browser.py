# SPDX-License-Identifier: MIT
"""tvid lab in a real browser: Playwright driving Debian's chromium headless. The simulator's
pilot (tvid/lab/static/pilot.js) flies one full TV12F run through the participant's page --
it reads the error the page displays and moves the mouse and presses Space with events
dispatched into the page, so the stick reaches the server only through the page's own input
path -- while the experimenter's page starts the run. The recording must re-identify offline
bit-identically to the live estimates, with the same detections.

Chromium missing: under CI (env CI set) this fails; elsewhere it skips with the reason. Set
TVID_LAB_SCREENSHOTS=DIR to save both pages mid-run (docs/lab_*.png were made so). The timing
figures are printed, not judged: they depend on the machine."""
import json
import os
import shutil
import time

import numpy as np
import pytest

from tvid.cli import main
from tvid.csvio import read_run_file
from tvid.lab.pilot import SyntheticPilot
from tvid.lab.protocol import RunPlan
from tvid.lab.record import read_meta


def _missing(why):
    if os.environ.get("CI"):
        pytest.fail(f"the lab's browser test cannot run under CI: {why}")
    pytest.skip(why)


def _chromium():
    path = os.environ.get("TVID_CHROMIUM") or shutil.which("chromium")
    if not path:
        _missing("Debian's chromium is not installed (make deps-browser, as root, installs it)")
    try:
        import playwright.sync_api  # noqa: F401
        import starlette  # noqa: F401
    except ImportError as exc:
        _missing(f"{exc.name} is not installed (make .venv/.installed installs the lab extra)")
    return path


def test_synthetic_pilot_flies_tv12f_through_the_page(tmp_path, capsys):
    exe = _chromium()
    from playwright.sync_api import sync_playwright

    from lab_server import KEY, LabServer
    from tvid.lab.server import STATIC

    plan = [RunPlan(1, "TV12F", 5.0, False)]
    lab = LabServer(tmp_path, plan=plan)
    shots = os.environ.get("TVID_LAB_SCREENSHOTS")
    pilot = SyntheticPilot("TV12F", 5.0 + 40.96)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, headless=True)
            part = browser.new_context(viewport={"width": 900, "height": 700}).new_page()
            part.add_init_script(f"window.__tvidPilot = {json.dumps(pilot.js_params())};")
            part.add_init_script(path=os.path.join(STATIC, "pilot.js"))
            part.goto(lab.url("/"))
            lab.wait(lambda s: s["participant"], what="the participant's page to connect")
            exp = browser.new_context(viewport={"width": 1000, "height": 900}).new_page()
            exp.goto(lab.url(f"/experimenter?key={KEY}"))
            exp.wait_for_selector("text=participant page connected", timeout=30000)
            exp.click("#start")
            lab.wait(lambda s: s["phase"] == "running", what="the run to start")
            if shots:
                time.sleep(60)               # past the change and the press
                part.screenshot(path=os.path.join(shots, "lab_participant.png"))
                exp.screenshot(path=os.path.join(shots, "lab_experimenter.png"))
            # 86.92 s of run; the limit is a backstop for a stuck loop, not a timing verdict
            st = lab.wait(lambda s: s["finished"], timeout=600, what="the run to end")
            browser.close()
    finally:
        lab.stop()
    fin = st["finished"][0]
    assert fin["complete"], fin
    meta = read_meta(str(tmp_path / "run001_TV12F.json"))
    csv = tmp_path / "run001_TV12F.csv"
    rec = read_run_file(csv, ("t", "e", "u", "ft", "Ke_live", "Kedot_live", "valid_live"))
    assert rec["t"].size == meta["samples"] == 8692 and meta["device"]["kind"] == "mouse"
    assert np.count_nonzero(rec["u"]) > 8000, "the page's input moved the stick"
    # the page's timers run late on a loaded machine: a backstop, not a timing verdict
    assert meta["t_press"] == pytest.approx(pilot.t_press, abs=2.0)

    est, summ = tmp_path / "est.csv", tmp_path / "summary.json"
    assert main(["identify", "--in", str(csv), "--out", str(est), "--summary-json", str(summ)]) == 0
    off = read_run_file(est, ("Ke", "Kedot", "valid"))
    assert np.array_equal(off["Ke"], rec["Ke_live"]) and np.array_equal(off["Kedot"], rec["Kedot_live"])
    # How much of the run gives gains depends on how well the page's pilot tracks, which follows
    # the machine's load (measured: 64 % valid beside a tune, above 90 % otherwise); what is
    # checked is that live and offline agree on a run with estimates to compare.
    assert np.array_equal(off["valid"], rec["valid_live"]) and off["valid"].sum() > 1000
    offline = [(d["name"], d["confirmed"], d["onset_time"], d["confirmation_time"])
               for d in json.loads(summ.read_text())["detectors"]]
    live = [(d["name"], d["confirmed"], d["onset_time"], d["confirmation_time"]) for d in meta["live_detections"]]
    assert offline == live
    tm = meta["timing"]
    assert tm["frame_ms"]["n"] > 100 and tm["input_to_display_ms"]["n"] > 100
    with capsys.disabled():
        print("\n" + next(line for line in lab.logs if "clock jitter" in line))
        print(f"live detections: {live}")


# The gamepad: navigator.getGamepads stubbed in the page before its scripts run, so the page's
# own Gamepad API path (polled every frame) turns the pad's axis into stick messages and
# button A into a press; what the server received is checked, then what it recorded.
PAD_STUB = """
window.__pad = {id: "tvid test pad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
                timestamp: 0, axes: [0, 0, 0, 0],
                buttons: Array.from({length: 16}, () => ({pressed: false, touched: false, value: 0}))};
window.__pad_polls = 0;   // how often the page has read the pad: a state it has seen
Object.defineProperty(Navigator.prototype, "getGamepads",
                      {configurable: true, value: function () { window.__pad_polls += 1;
                                                                return [window.__pad, null, null, null]; }});
"""


def _until(cond, what, timeout=30.0):
    """Poll ``cond`` (the server's state, read in this process); a backstop, not a verdict."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_gamepad_axis_and_button_reach_the_server_through_the_page(tmp_path):
    exe = _chromium()
    from playwright.sync_api import sync_playwright
    from websockets.sync.client import connect

    from lab_server import KEY, LabServer
    from tvid.lab.liverun import STICK_GAIN

    lab = LabServer(tmp_path, plan=[RunPlan(1, "TI", 5.0, False)])
    try:
        with sync_playwright() as pw, connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp:
            browser = pw.chromium.launch(executable_path=exe, headless=True)
            page = browser.new_context(viewport={"width": 900, "height": 700}).new_page()
            page.add_init_script(PAD_STUB)
            page.goto(lab.url("/"))
            lab.wait(lambda s: s["participant"], what="the participant's page to connect")
            exp.send('{"type": "start"}')
            lab.wait(lambda s: s["phase"] == "running", what="the run to start")
            run = lab.session.current
            set_axis = "v => { window.__pad.axes[1] = v; window.__pad.timestamp += 1; }"
            page.evaluate(set_axis, -0.5)           # forward is negative on axis 1: stick +0.5
            _until(lambda: run.x == 0.5, "the pad's axis to reach the server as the stick")
            assert run.device == {"kind": "gamepad", "id": "tvid test pad (STANDARD GAMEPAD)"}
            page.evaluate(set_axis, 0.75)           # back: stick -0.75
            _until(lambda: run.x == -0.75, "the second axis value")
            assert run.presses == []
            page.evaluate("() => { window.__pad.buttons[0].pressed = true; window.__pad.buttons[0].value = 1; }")
            _until(lambda: len(run.presses) == 1, "button A to reach the server as a press")
            page.evaluate("() => { window.__pad.buttons[0].pressed = false; window.__pad.buttons[0].value = 0; }")
            # the release must be seen by the page's own polling before the next press (a loaded
            # machine may not poll between two evaluate calls)
            polls = page.evaluate("() => window.__pad_polls")
            page.wait_for_function(f"() => window.__pad_polls >= {polls + 2}", timeout=30000)
            page.evaluate("() => { window.__pad.buttons[0].pressed = true; }")
            _until(lambda: len(run.presses) == 2, "a second press after the button was released")
            time.sleep(0.2)
            exp.send('{"type": "abort"}')
            st = lab.wait(lambda s: s["finished"], what="the run to be recorded")
            browser.close()
    finally:
        lab.stop()
    meta = read_meta(str(tmp_path / "run001_TI.json"))
    assert meta["device"] == {"kind": "gamepad", "id": "tvid test pad (STANDARD GAMEPAD)"}
    assert len(meta["presses"]) == 2 and st["finished"][0]["t_press"] == meta["presses"][:1]
    u = read_run_file(tmp_path / "run001_TI.csv", ("t", "u"))["u"]
    assert set(np.unique(u)) <= {0.0, 0.5 * STICK_GAIN, -0.75 * STICK_GAIN}
    assert np.count_nonzero(u == 0.5 * STICK_GAIN) > 0 and u[-1] == -0.75 * STICK_GAIN
