# SPDX-License-Identifier: MIT
"""tvid lab's faults in a real server: a full disk mid-save (ENOSPC raised by the writer after
the CSV is on disk) and incomplete runs flown again. A run that cannot be written is kept in
memory, marked not saved, its partial files removed, and written once space is back; the
session goes on; an incomplete run's condition and run-in are the next run."""
import errno
import json
import math
import os

import numpy as np
import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
import scipy.io  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

from lab_server import KEY, LabServer  # noqa: E402
from tvid.csvio import read_run_file  # noqa: E402
from tvid.lab.protocol import RunPlan, session_plan  # noqa: E402
from tvid.lab.record import read_meta  # noqa: E402


def recv_type(ws, kind, timeout=10.0):
    import time
    deadline = time.monotonic() + timeout
    while True:
        m = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
        if m["type"] == kind:
            return m


def fly_and_abort(lab, exp, part, sticks=20):
    """Start the next run, move the stick ``sticks`` times, abort; the status once recorded."""
    n = len(lab.status()["finished"])
    exp.send('{"type": "start"}')
    lab.wait(lambda s: s["phase"] == "running", what="the run to start")
    for i in range(sticks):
        part.send(json.dumps({"type": "stick", "x": 0.2 * math.sin(i), "seq": i + 1, "t": float(i)}))
        recv_type(part, "state")
    exp.send('{"type": "abort"}')
    return lab.wait(lambda s: len(s["finished"]) > n and s["phase"] != "running", what="the run to be recorded")


def test_full_disk_mid_save_keeps_the_run_and_the_session(tmp_path, monkeypatch):
    real_savemat = scipy.io.savemat
    full = {"on": True}

    def savemat(path, *a, **kw):                # the CSV is written; the MAT hits a full disk
        if full["on"]:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real_savemat(path, *a, **kw)
    monkeypatch.setattr(scipy.io, "savemat", savemat)
    lab = LabServer(tmp_path, plan=session_plan(2, ["TI"], 0, 1))
    try:
        with connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp, \
                connect(lab.url("/ws/participant", ws=True)) as part:
            recv_type(part, "config")
            recv_type(exp, "status")
            st = fly_and_abort(lab, exp, part)
            f = st["finished"][0]
            assert f["saved"] is False and f["files"] == []
            assert "No space left on device" in f["error"] and "kept in memory" in f["error"]
            assert f["error"] in lab.logs and st["unsaved"] == ["run001_TI"]
            assert not any(p.name.startswith("run001_TI") for p in tmp_path.iterdir()), \
                "the partial CSV of the failed save is removed: the folder holds whole runs only"
            assert f["again"] == "run001_TI_again1" and st["next"]["label"] == "run001_TI_again1"
            assert st["next"]["condition"] == "TI" and st["next"]["run_in"] == f["run_in"]
            assert st["phase"] == "ready", "the session goes on"
            full["on"] = False                  # space is back: the next run's end writes both
            st = fly_and_abort(lab, exp, part, sticks=30)
    finally:
        lab.stop()
    assert st["unsaved"] == [] and [f["saved"] for f in st["finished"]] == [True, True]
    assert st["finished"][0]["error"] is None and any(x.endswith("run001_TI.json") for x in st["finished"][0]["files"])
    assert "run001_TI: written now into " + str(tmp_path) in lab.logs
    first = read_meta(str(tmp_path / "run001_TI.json"))
    assert not first["complete"] and first["end_reason"] == "aborted by the experimenter"
    rec = read_run_file(tmp_path / "run001_TI.csv", ("t", "u"))
    assert rec["t"].size == first["samples"] >= 20 and np.count_nonzero(rec["u"]) > 0, "the run kept in memory is whole"
    again = read_meta(str(tmp_path / "run001_TI_again1.json"))
    assert again["plan"]["attempt"] == 1 and again["condition"] == "TI"
    assert st["next"]["label"] == "run001_TI_again2"


def test_a_run_still_unsaved_at_shutdown_is_said(tmp_path, monkeypatch):
    def savemat(path, *a, **kw):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    monkeypatch.setattr(scipy.io, "savemat", savemat)
    lab = LabServer(tmp_path, plan=[RunPlan(1, "TV12S", 10.0, False)])
    try:
        with connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp, \
                connect(lab.url("/ws/participant", ws=True)) as part:
            recv_type(part, "config")
            recv_type(exp, "status")
            fly_and_abort(lab, exp, part)
    finally:
        lab.stop()
    assert "run001_TV12S: NOT SAVED (the disk refused it to the end)" in lab.logs
    assert list(tmp_path.iterdir()) == []



def test_a_run_cut_short_by_the_server_stopping_says_so_and_is_not_flown_again(tmp_path):
    lab = LabServer(tmp_path, plan=session_plan(1, ["TV12F"], 0, 1))
    with connect(lab.url(f"/ws/experimenter?key={KEY}", ws=True)) as exp, \
            connect(lab.url("/ws/participant", ws=True)) as part:
        recv_type(part, "config")
        recv_type(exp, "status")
        exp.send('{"type": "start"}')
        lab.wait(lambda s: s["phase"] == "running", what="the run to start")
        recv_type(part, "state")
        lab.stop()
    meta = read_meta(str(tmp_path / "run001_TV12F.json"))
    assert not meta["complete"] and meta["end_reason"] == "server stopped"
    assert [p.label for p in lab.session.plan] == ["run001_TV12F"], "nothing is re-queued on the way down"
    assert not any("is next" in line for line in lab.logs)
