# SPDX-License-Identifier: MIT
"""Tests of the ``tvid`` command line (tvid.cli), its CSV input checks (tvid.csvio) and plots.

Most tests call ``tvid.cli.main([...])`` in-process (it returns the exit status, never raises
SystemExit); one runs the installed console script in a subprocess.
"""
import csv
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import tvid
from tvid import csvio
from tvid.cli import main

T = 0.01
EST_COLUMNS = ["t", "a1", "a2", "b0", "b1", "Ke", "Kedot", "zeta", "omega", "valid"]


def _read(path):
    """Independent reader (csv module) of a header + numbers file: dict of float arrays."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    names = rows[0]
    data = np.array([[float(c) for c in r] for r in rows[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def _write_text(path, text):
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def ti_run(tmp_path_factory):
    """A noise-free time-invariant run written by ``tvid simulate`` (Ke 0.09 throughout)."""
    d = tmp_path_factory.mktemp("ti")
    path = str(d / "ti.csv")
    assert main(["simulate", "--condition", "TI", "--run-in", "10", "--seed", "3",
                 "--remnant", "0", "--out", path]) == 0
    return path


@pytest.fixture(scope="module")
def tv_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("tv")
    path = str(d / "tv.csv")
    assert main(["simulate", "--condition", "TV12F", "--run-in", "10", "--seed", "1",
                 "--out", path]) == 0
    return path


def _good_rows(n=5):
    return "t,e,u\n" + "".join(f"{k * T!r},{0.1 * k},{-0.2 * k}\n" for k in range(n))


# --- simulate -> identify ----------------------------------------------------------------

def test_simulate_writes_the_documented_columns(ti_run):
    cols = _read(ti_run)
    assert list(cols) == ["t", "ft", "e", "u", "y", "ke_true", "kedot_true", "zeta_true", "omega_true"]
    assert cols["t"].size == 9192
    np.testing.assert_array_equal(cols["t"], np.arange(9192) / 100.0)


def test_simulate_csv_round_trip_is_exact(tmp_path):
    from tvid.sim.plant import PilotParams, Scenario, simulate
    path = str(tmp_path / "r.csv")
    assert main(["simulate", "--condition", "TV12S", "--seed", "5", "--run-in", "2",
                 "--out", path]) == 0
    ref = simulate(Scenario("TV12S", run_in=2.0, seed=5), PilotParams.default("TV12S"))
    cols = csvio.read_run(path, ("t", "e", "u", "y", "ke_true"))
    for name, arr in (("t", ref.t), ("e", ref.e), ("u", ref.u), ("y", ref.y), ("ke_true", ref.ke)):
        assert np.array_equal(cols[name], arr), name      # bit-exact, not approximately


def test_simulate_constant_pilot_does_not_adapt(tmp_path, capsys):
    path = str(tmp_path / "c.csv")
    assert main(["simulate", "--condition", "TV12F", "--constant", "--out", path]) == 0
    assert "pilot constant" in capsys.readouterr().out
    cols = _read(path)
    assert np.all(cols["ke_true"] == 0.09) and np.all(cols["kedot_true"] == 0.036)


def test_identify_round_trip_columns_and_values(ti_run, tmp_path, capsys):
    out = str(tmp_path / "est.csv")
    js = str(tmp_path / "est.json")
    assert main(["identify", "--in", ti_run, "--out", out, "--summary-json", js]) == 0
    printed = capsys.readouterr().out
    assert "MA-Ke" in printed and "MA-Kedot" in printed and "onset" in printed
    est = _read(out)
    names = list(est)
    assert names[:10] == EST_COLUMNS
    for det in ("MA-Ke", "MA-Kedot"):
        assert f"{det}_centre" in names and f"{det}_raw" in names
    run = _read(ti_run)
    np.testing.assert_array_equal(est["t"], run["t"])
    late = (est["t"] >= 60.0) & (est["valid"] == 1)
    assert late.sum() > 0.9 * np.count_nonzero(est["t"] >= 60.0)
    ke_true = run["ke_true"][late]
    rel = abs(np.median(est["Ke"][late]) - np.median(ke_true)) / np.median(ke_true)
    assert rel < 0.10, rel
    assert np.all(np.isin(est["MA-Ke_raw"], (0.0, 1.0)))
    summary = json.loads(open(js).read())
    assert [d["name"] for d in summary["detectors"]] == ["MA-Ke", "MA-Kedot"]
    assert summary["samples"] == 9192 and summary["precision"] == "double"


def test_identify_float_precision_matches_double(ti_run, tmp_path):
    a, b = str(tmp_path / "d.csv"), str(tmp_path / "f.csv")
    assert main(["identify", "--in", ti_run, "--out", a]) == 0
    assert main(["identify", "--in", ti_run, "--out", b, "--precision", "float"]) == 0
    d, f = _read(a), _read(b)
    assert list(d) == list(f)
    late = (d["t"] >= 60.0) & (d["valid"] == 1) & (f["valid"] == 1)
    assert late.sum() > 1000
    np.testing.assert_allclose(f["Ke"][late], d["Ke"][late], atol=2e-3)
    np.testing.assert_allclose(f["Kedot"][late], d["Kedot"][late], atol=2e-3)


def test_identify_tica_from_reference_and_explicit_centres(ti_run, tv_run, tmp_path, capsys):
    out = str(tmp_path / "est.csv")
    assert main(["identify", "--in", tv_run, "--out", out, "--method", "MA", "TICA",
                 "--reference", ti_run]) == 0
    printed = capsys.readouterr().out
    assert "TICA centres from" in printed and "TICA-Kedot" in printed
    est = _read(out)
    c = est["TICA-Ke_centre"]
    assert np.nanmin(c) == np.nanmax(c)
    assert abs(np.nanmax(c) - 0.09) < 0.01          # noise-free reference: close to the truth
    assert main(["identify", "--in", tv_run, "--out", out, "--method", "TICA",
                 "--centre-ke", "0.08", "--centre-kedot", "0.05"]) == 0
    est = _read(out)
    assert np.nanmax(est["TICA-Ke_centre"]) == 0.08 and np.nanmax(est["TICA-Kedot_centre"]) == 0.05
    assert "MA-Ke_raw" not in est


def test_identify_confirmed_column_matches_printed_time(tv_run, tmp_path, capsys):
    js = str(tmp_path / "s.json")
    out = str(tmp_path / "e.csv")
    assert main(["identify", "--in", tv_run, "--out", out, "--summary-json", js]) == 0
    est = _read(out)
    for d in json.loads(open(js).read())["detectors"]:
        conf = est[f"{d['name']}_confirmed"]
        if d["confirmed"]:
            k = int(np.argmax(conf))
            assert abs(est["t"][k] - d["confirmation_time"]) < 1e-9
            assert np.all(conf[k:] == 1) and np.all(conf[:k] == 0)
        else:
            assert not conf.any()


def test_identify_reports_times_on_the_input_time_base(tv_run, tmp_path):
    cols = csvio.read_run(tv_run)
    shifted = str(tmp_path / "shifted.csv")
    csvio.write_columns(shifted, {"t": cols["t"] + 100.0, "e": cols["e"], "u": cols["u"]})
    a, b = str(tmp_path / "a.json"), str(tmp_path / "b.json")
    assert main(["identify", "--in", tv_run, "--summary-json", a]) == 0
    assert main(["identify", "--in", shifted, "--summary-json", b]) == 0
    da, db = (json.loads(open(p).read())["detectors"] for p in (a, b))
    assert any(d["confirmed"] for d in da)
    for x, y in zip(da, db):
        assert x["confirmed"] == y["confirmed"]
        if x["confirmed"]:
            assert abs(y["onset_time"] - x["onset_time"] - 100.0) < 1e-9


# --- bad input ------------------------------------------------------------------------------

BAD_INPUTS = [
    # (file text or None for a missing file, strings the message must contain)
    (None, ["no such file"]),
    ("", ["empty"]),
    ("t,e\n0,1\n0.01,2\n", ["line 1", "'u'"]),
    ("t,x,y\n0,1,2\n0.01,2,3\n", ["'e'", "'u'"]),
    ("t,e,u\n0,1,2\n0.01,abc,2\n0.02,1,1\n", ["line 3", "column 'e'", "abc"]),
    ("t,e,u\n0,1,2\n0.01,1,2\n0.02,1,\n", ["line 4", "column 'u'", "empty"]),
    ("t,e,u\n0,1,2\n0.01,nan,1\n", ["line 3", "column 'e'", "nan"]),
    ("t,e,u\n0,1,2\n0.01,1,inf\n", ["line 3", "column 'u'", "non-finite"]),
    ("t,e,u\n0,1,2\n0.01,1,1\n0.03,1,1\n0.04,1,1\n", ["line 4", "column 't'", "0.02"]),
    ("t,e,u\n0,1,2\n0.01,1,1\n0.0200011,1,1\n", ["line 4", "column 't'"]),         # jitter
    ("t,e,u\n0,1,2\n0.01,1,1\n0.01,1,1\n", ["line 4", "column 't'"]),              # repeat
    ("t,e,u\n0,1,2\n", ["at least 2 data rows", "found 1"]),
    ("t,e,u\n", ["at least 2 data rows", "found 0"]),
    ("t,e,u\n0,1,2\n0.01,1\n", ["line 3", "expected 3", "found 2"]),
]


@pytest.mark.parametrize("text,needles", BAD_INPUTS)
def test_bad_input_exits_2_with_located_message(tmp_path, capsys, text, needles):
    path = str(tmp_path / "in.csv")
    if text is not None:
        _write_text(tmp_path / "in.csv", text)
    rc = main(["identify", "--in", path, "--out", str(tmp_path / "est.csv")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("tvid: error:"), err
    for n in needles:
        assert n in err, (n, err)
    assert not (tmp_path / "est.csv").exists()


def test_drift_is_caught_at_the_first_bad_line(tmp_path, capsys):
    # Each step is 1.5e-7 s too long: no single spacing is off by 1e-6 s, but t leaves the grid.
    rows = "".join(f"{k * 0.01000015!r},0,0\n" for k in range(30))
    path = _write_text(tmp_path / "drift.csv", "t,e,u\n" + rows)
    assert main(["identify", "--in", path, "--out", str(tmp_path / "o.csv")]) == 2
    # k = 7 is the first sample more than 1e-6 s off (1.05e-6 s): file line 9.
    assert "line 9, column 't'" in capsys.readouterr().err


def test_extra_columns_are_ignored_even_if_not_numeric(tmp_path):
    text = "label,t,e,u\n" + "".join(f"run{k},{k * T!r},{np.sin(k)},{np.cos(k)}\n" for k in range(400))
    path = _write_text(tmp_path / "x.csv", text)
    assert main(["identify", "--in", path, "--out", str(tmp_path / "o.csv")]) == 0


def test_input_with_other_sample_time(tmp_path):
    text = "t,e,u\n" + "".join(f"{k * 0.02!r},{np.sin(k)},{np.cos(k)}\n" for k in range(100))
    path = _write_text(tmp_path / "x.csv", text)
    assert main(["identify", "--in", path, "--out", str(tmp_path / "o.csv")]) == 2
    assert main(["identify", "--in", path, "--out", str(tmp_path / "o.csv"), "--T", "0.02"]) == 0


def test_invalid_hyperparameters_name_the_option(ti_run, tmp_path, capsys):
    out = str(tmp_path / "o.csv")
    assert main(["identify", "--in", ti_run, "--out", out, "--nk", "100000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tvid: error:") and "--nk" in err
    assert main(["identify", "--in", ti_run, "--out", out, "--method", "TICA"]) == 2
    assert "--centre-ke" in capsys.readouterr().err
    assert main(["identify", "--in", ti_run, "--out", out, "--T", "0"]) == 2
    assert "--T" in capsys.readouterr().err


def test_unwritable_output_exits_2(ti_run, tmp_path, capsys):
    bad = str(tmp_path / "no" / "such" / "dir" / "o.csv")
    assert main(["identify", "--in", ti_run, "--out", bad]) == 2
    assert capsys.readouterr().err.startswith("tvid: error: cannot write")
    assert main(["simulate", "--out", bad]) == 2


def test_simulate_rejects_impossible_remnant(tmp_path, capsys):
    assert main(["simulate", "--remnant", "1.0", "--out", str(tmp_path / "x.csv")]) == 2
    assert "remnant" in capsys.readouterr().err


# --- csvio directly -------------------------------------------------------------------------

def test_write_columns_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(0)
    cols = {"t": np.arange(50) * T, "a": rng.standard_normal(50) * 10.0 ** rng.integers(-300, 300, 50),
            "b": rng.standard_normal(50)}
    path = tmp_path / "x.csv"
    csvio.write_columns(path, cols)
    back = csvio.read_run(path, ("t", "a", "b"))
    for k in cols:
        assert np.array_equal(back[k], cols[k]), k


def test_read_run_accepts_commented_header_and_trailing_blank_lines(tmp_path):
    path = _write_text(tmp_path / "x.csv", "# t,e,u\n" + _good_rows(4)[len("t,e,u\n"):] + "\n\n")
    got = csvio.read_run(path)
    assert got["t"].size == 4


def test_csv_error_carries_line_and_column(tmp_path):
    path = _write_text(tmp_path / "x.csv", "t,e,u\n0,1,1\n0.01,x,1\n")
    with pytest.raises(csvio.CsvError) as ei:
        csvio.read_run(path)
    assert ei.value.line == 3 and ei.value.column == "e"


# --- help, version, bench -------------------------------------------------------------------

@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"], ["identify", "--help"],
                                  ["demo", "--help"], ["--version"]])
def test_help_and_version_exit_0(argv, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: tvid") or out.startswith("tvid ")


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().err


def test_bench_help(capsys):
    assert main(["bench", "--help"]) == 0
    assert "padasip" in capsys.readouterr().out


def test_bench_quick_agrees_with_padasip_and_numpy(tmp_path, capsys):
    """The benchmark's correctness half (its timings are figures, not assertions): the C
    pipeline it times, compiled here, ends on the same theta as padasip's FilterRLS and the
    numpy loop fed the same regressors."""
    report = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--self-build", "--cache-dir", str(tmp_path / "cache"),
                 "--json", str(report)]) == 0
    doc = json.loads(report.read_text())
    assert doc["rounds"] == 1
    assert doc["c_double"]["meta"]["estimating"] == doc["python"]["padasip"]["calls"] > 8000
    for name in ("pipeline_est", "rls_est", "d2c", "detect2"):
        assert doc["c_double"]["results"][name]["median_ns"] > 0
    assert doc["c_float"]["results"]["pipeline_est"]["median_ns"] > 0
    for name in ("padasip", "numpy"):
        assert doc["python"][name]["max_abs_theta_diff"] < 1e-9
    out = capsys.readouterr().out
    assert "padasip / C full step" in out
    from tvid import bench_report    # the printed report is the JSON document's, figure for figure
    assert bench_report.render(doc) in out


# --- demo ---------------------------------------------------------------------------------

def test_demo_writes_png_and_prints_summary(tmp_path, capsys):
    out_dir = tmp_path / "demo"
    assert main(["demo", "--out-dir", str(out_dir)]) == 0
    printed = capsys.readouterr().out
    png = out_dir / "demo.png"
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    for needle in ("CE change at t = 50.96 s", "button press at 52.96 s", "MA-Ke", "MA-Kedot",
                   "TICA-Ke", "TICA-Kedot", "true before", "ident. after"):
        assert needle in printed, needle
    rows = {ln.split()[0]: ln.split() for ln in printed.splitlines() if ln.startswith(("MA-", "TICA-"))}
    # Seed 1 is deterministic: the paper's Kedot detectors catch the adaptation within the TP
    # window, confirmed dT = 3 s after their onset; its Ke band (0.06) is wider than the Ke change.
    assert {n: r[-1] for n, r in rows.items()} == {"MA-Ke": "FN", "MA-Kedot": "TP", "TICA-Ke": "FN",
                                                 "TICA-Kedot": "TP"}
    for name in ("MA-Kedot", "TICA-Kedot"):
        onset, confirmed = float(rows[name][2]), float(rows[name][3])
        assert 50.96 < confirmed < 70.0 and confirmed - onset == pytest.approx(3.0)
    assert (out_dir / "run.csv").exists() and (out_dir / "estimates.csv").exists()
    # the uncertainty flags the start-up transient as converging, and only that
    m = re.search(r"uncertainty: (\d+) valid estimates flagged converging .*the last at t = ([\d.]+) s", printed)
    assert m and int(m.group(1)) > 0 and 3.0 < float(m.group(2)) < 5.0, printed
    est = np.genfromtxt(out_dir / "estimates.csv", delimiter=",", names=True)
    conv = est["converging"].astype(bool)
    assert conv.sum() >= int(m.group(1)) and not conv[est["t"] > 5.0].any()
    assert np.isfinite(est["sigma_Ke"][est["t"] > 5.0]).mean() > 0.95


def test_demo_no_plot_float(tmp_path, capsys):
    assert main(["demo", "--out-dir", str(tmp_path), "--no-plot", "--precision", "float"]) == 0
    assert not (tmp_path / "demo.png").exists()
    assert "float precision" in capsys.readouterr().out


def test_score_rule_in_recording_time():
    """The demo's and hil's scoring: recording times through scoring.window_time.
    TV run, run-in 10 s: change at 50.96 s, TP window (50.96, 70) s."""
    from tvid.experiment.scoring import classify, window_time

    def score(t_d):
        return classify(window_time(t_d, 10.0))
    assert [score(t) for t in (None, 55.0, 50.96, 70.0, 20.0)] == ["FN", "TP", "FP", "FP", "FP"]


# --- plots ----------------------------------------------------------------------------------

def test_confirmed_run_continues_across_invalid_samples():
    from tvid.experiment.plots import confirmed_run, raw_runs
    raw = np.array([0, 1, 1, 0, 0, 1, 1, 0, 1], bool)
    valid = np.array([1, 1, 1, 0, 0, 1, 1, 1, 1], bool)
    assert raw_runs(raw) == [(1, 3), (5, 7), (8, 9)]
    assert confirmed_run(raw, 1, valid) == (1, 7)
    assert confirmed_run(raw, 1) == (1, 3)
    assert confirmed_run(raw, None) is None


def test_plot_run_without_signals(tmp_path, tv_run):
    from tvid.experiment.plots import plot_run
    cols = csvio.read_run(tv_run, ("t", "e", "u"))
    res = tvid.Pipeline().run(cols["e"], cols["u"])
    path = tmp_path / "p.png"
    fig = plot_run(None, res, path, t_change=50.96)
    assert path.read_bytes()[:4] == b"\x89PNG" and len(fig.axes) == 4


# --- the installed console script -----------------------------------------------------------

def test_console_script_subprocess(tmp_path):
    exe = shutil.which("tvid", path=os.path.dirname(sys.executable))
    assert exe is not None, "the tvid console script is not installed next to this interpreter"
    run = str(tmp_path / "run.csv")
    est = str(tmp_path / "est.csv")
    p = subprocess.run([exe, "simulate", "--condition", "TI", "--remnant", "0", "--out", run],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("wrote ")
    p = subprocess.run([exe, "identify", "--in", run, "--out", est], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert list(_read(est))[:10] == EST_COLUMNS
    _write_text(tmp_path / "bad.csv", "t,e,u\n0,1,2\n0.01,oops,1\n")
    p = subprocess.run([exe, "identify", "--in", str(tmp_path / "bad.csv"), "--out", est],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.startswith("tvid: error:") and "line 3" in p.stderr and "'e'" in p.stderr


def test_identify_settings_runs_the_tuned_bank_as_trace_detector(ti_run, tv_run, tmp_path, capsys):
    """`tvid identify --settings` (a Setting.to_json file: all six detectors, one- and two-sided,
    CUSUM, and one gated on the uncertainty) writes per detector the _raw/_confirmed columns of
    libtvid's TraceDetector on the same identified trace, with the TICA centres of --reference
    and the gated one fed the samples tvid.gate_mask keeps of the written sigma columns."""
    from dataclasses import replace

    from tvid.experiment.runner import Setting
    from tvid.lib.pipeline import Detector
    from tvid.lib.trace import TraceDetector, gate_mask

    dets = {("TICA", "Ke"): Detector("Ke", "TICA", 0.0175, 5.0, side="below"),
            ("TICA", "Kedot"): Detector("Kedot", "TICA", 0.02, 0.25, side="above"),
            ("MA", "Ke"): Detector("Ke", "MA", 0.015, 5.0, 1500, side="below"),
            ("MA", "Kedot"): Detector("Kedot", "MA", 0.016, 1.0, 1000, side="above"),
            ("CUSUM", "Ke"): Detector("Ke", "CUSUM", 0.0075, 2.0, 1500, side="below", h=16.0),
            ("CUSUM", "Kedot"): Detector("Kedot", "CUSUM", 0.015, 0.0, 500, h=0.75),
            ("MA-REL", "Kedot"): Detector("Kedot", "MA-REL", 0.2, 0.5, 500, gate=0.08)}
    settings = tmp_path / "tuned.json"
    settings.write_text(json.dumps(Setting("tuned", dets).to_json()))
    out = str(tmp_path / "est.csv")
    assert main(["identify", "--in", tv_run, "--out", out, "--settings", str(settings),
                 "--reference", ti_run, "--detect-from", "5"]) == 0
    printed = capsys.readouterr().out
    est = _read(out)
    watch = (est["valid"] == 1) & (np.arange(est["t"].size) >= int(round(5.0 / T)))
    n_confirmed = 0
    for (m, p), d in dets.items():
        name = f"{m}-{p}"
        assert name in printed
        if m == "TICA":
            c = est[f"{name}_centre"]
            assert np.nanmin(c) == np.nanmax(c)
            d = replace(d, centre=float(np.nanmax(c)))
        keep = gate_mask(d.gate, p, est, {q: est[f"sigma_{q}"] for q in ("Ke", "Kedot")})
        assert d.gate == 0 or 0 < (watch & ~keep).sum() < 0.5 * watch.sum()   # it shuts some
        ref = TraceDetector(d, T).run(est[p], watch & keep)
        assert np.array_equal(est[f"{name}_raw"] == 1, ref.raw), name
        conf = est[f"{name}_confirmed"] == 1
        if ref.confirmed:
            n_confirmed += 1
            assert int(np.argmax(conf)) == ref.confirmation and conf[ref.confirmation:].all(), name
        else:
            assert not conf.any(), name
    assert n_confirmed >= 3                        # the comparison is not vacuous
    # the bank comes from the file alone; TICA without centres is a usage error
    assert main(["identify", "--in", tv_run, "--out", out, "--settings", str(settings),
                 "--reference", ti_run, "--method", "MA"]) == 2
    assert "--settings gives the detector bank" in capsys.readouterr().err
    assert main(["identify", "--in", tv_run, "--out", out, "--settings", str(settings)]) == 2
    assert main(["identify", "--in", tv_run, "--out", out, "--settings",
                 str(tmp_path / "missing.json")]) == 2


# --- the forcing function ft and MATLAB .mat runs ----------------------------------------------

def _savemat(path, **variables):
    import scipy.io
    fmt = variables.pop("_format", "5")
    compress = variables.pop("_compress", False)
    scipy.io.savemat(str(path), variables, format=fmt, do_compression=compress)
    return str(path)


def test_identify_passes_ft_and_estimates_do_not_change(tv_run, tmp_path, capsys):
    cols = csvio.read_run(tv_run, ("t", "e", "u", "ft"))
    no_ft = str(tmp_path / "no_ft.csv")
    csvio.write_columns(no_ft, {"t": cols["t"], "e": cols["e"], "u": cols["u"]})
    a, b = str(tmp_path / "a.csv"), str(tmp_path / "b.csv")
    ja = str(tmp_path / "a.json")
    assert main(["identify", "--in", tv_run, "--out", a, "--summary-json", ja]) == 0
    assert "ft passed" in capsys.readouterr().out
    assert main(["identify", "--in", no_ft, "--out", b]) == 0
    assert "ft passed" not in capsys.readouterr().out
    assert open(a).read() == open(b).read()            # ft carried, not used: same estimates
    assert json.loads(open(ja).read())["ft"] is True
    # A bad ft rejects its sample in the pipeline (the CSV reader lets a finite 2e4 through).
    big = str(tmp_path / "big_ft.csv")
    ft = cols["ft"].copy()
    ft[[500, 900]] = 2e4
    csvio.write_columns(big, {"t": cols["t"], "e": cols["e"], "u": cols["u"], "ft": ft})
    jb = str(tmp_path / "big.json")
    assert main(["identify", "--in", big, "--summary-json", jb]) == 0
    assert json.loads(open(jb).read())["rejected"] == 2


@pytest.mark.parametrize("fmt,compress,column", [("5", False, "column"), ("5", True, "row"),
                                                 ("4", False, "column")])
def test_identify_reads_mat_runs_like_csv(tv_run, tmp_path, fmt, compress, column):
    cols = csvio.read_run(tv_run, ("t", "e", "u", "ft"))
    shape = (lambda v: v[:, None]) if column == "column" else (lambda v: v[None, :])
    # format 5 with compression is what MATLAB's save -v7 writes; struct-free: plain vectors.
    mat = _savemat(tmp_path / "run.mat", _format=fmt, _compress=compress,
                   **{k: shape(v) for k, v in cols.items()}, other=np.eye(3))
    back = csvio.read_run_file(mat, ("t", "e", "u"), optional=("ft",))
    for k in ("t", "e", "u", "ft"):
        np.testing.assert_array_equal(back[k], cols[k])
    a, b = str(tmp_path / "from_mat.csv"), str(tmp_path / "from_csv.csv")
    assert main(["identify", "--in", mat, "--out", a]) == 0
    assert main(["identify", "--in", tv_run, "--out", b]) == 0
    assert open(a).read() == open(b).read()


def test_mat_without_ft_and_1d_vectors(tmp_path):
    t = np.arange(50) * T
    mat = _savemat(tmp_path / "r.MAT", t=t, e=np.sin(t), u=np.cos(t))
    got = csvio.read_run_file(mat, optional=("ft",))
    assert set(got) == {"t", "e", "u"}
    np.testing.assert_array_equal(got["e"], np.sin(t))


def _bad_mats():
    t = np.arange(20) * T
    e, u = np.sin(t), np.cos(t)
    drift = t.copy()
    drift[7:] += 0.005
    nan_u = u.copy()
    nan_u[4] = np.nan
    return [
        ("missing", None, ["no such file"]),
        ("no_u", dict(t=t, e=e), ["missing variable 'u'", "'e', 't'"]),
        ("none", dict(x=t), ["missing variables 't', 'e', 'u'"]),
        ("matrix", dict(t=t, e=np.vstack([e, e]), u=u), ["variable 'e'", "2 x 20", "vector"]),
        ("struct", dict(t=t, e={"a": e}, u=u), ["variable 'e'", "struct or cell"]),
        ("cell", dict(t=t, e=e, u=np.array([e, "x"], dtype=object)), ["variable 'u'", "struct or cell"]),
        ("string", dict(t=t, e="hello", u=u), ["variable 'e'", "real numeric vector"]),
        ("complex", dict(t=t, e=e + 1j, u=u), ["variable 'e'", "complex"]),
        ("length", dict(t=t, e=e[:-1], u=u), ["variable 'e'", "19 elements", "'t' has 20"]),
        ("short", dict(t=t[:1], e=e[:1], u=u[:1]), ["at least 2 samples", "found 1"]),
        ("nan", dict(t=t, e=e, u=nan_u), ["variable 'u'", "element 5", "non-finite"]),
        ("grid", dict(t=drift, e=e, u=u), ["variable 't'", "element 8"]),
        ("ft_shape", dict(t=t, e=e, u=u, ft=np.ones((2, 20))), ["variable 'ft'", "2 x 20"]),
        ("not_mat", b"t,e,u\n0,1,2\n0.01,1,1\n", ["not a readable MAT file"]),
        ("hdf5", b"\x89HDF\r\n\x1a\n" + b"\0" * 600, ["not a readable MAT file"]),
    ]


@pytest.mark.parametrize("name,content,needles", _bad_mats(), ids=[b[0] for b in _bad_mats()])
def test_bad_mat_exits_2_with_located_message(tmp_path, capsys, name, content, needles):
    path = tmp_path / f"{name}.mat"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        _savemat(path, **content)
    rc = main(["identify", "--in", str(path), "--out", str(tmp_path / "est.csv")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("tvid: error:"), err
    for n in needles:
        assert n in err, (n, err)
    assert not (tmp_path / "est.csv").exists()


def test_mat_v73_is_a_clear_error(tmp_path, monkeypatch):
    import scipy.io

    def v73(*a, **k):
        raise NotImplementedError("Please use HDF reader for matlab v7.3 files")
    monkeypatch.setattr(scipy.io, "loadmat", v73)
    path = _savemat(tmp_path / "x.mat", t=np.arange(3) * T, e=np.zeros(3), u=np.zeros(3))
    with pytest.raises(csvio.MatError, match="v7.3"):
        csvio.read_mat_run(path)


def test_identify_with_the_iv_estimator_reads_ft_and_refuses_a_run_without(tmp_path, capsys):
    run = str(tmp_path / "run.csv")
    assert main(["simulate", "--condition", "TV12F", "--run-in", "10", "--seed", "2", "--remnant-at", "stick",
                 "--out", run]) == 0
    est = str(tmp_path / "est.csv")
    assert main(["identify", "--in", run, "--out", est, "--estimator", "iv"]) == 0
    got = _read(est)
    sim = _read(run)
    res = tvid.Pipeline(tvid.Config(estimator="iv")).run(sim["e"], sim["u"], sim["ft"])
    assert np.array_equal(got["Kedot"], res.Kedot, equal_nan=True)
    noft = str(tmp_path / "noft.csv")
    csvio.write_columns(noft, {"t": sim["t"], "e": sim["e"], "u": sim["u"]})
    capsys.readouterr()
    assert main(["identify", "--in", noft, "--out", est, "--estimator", "iv"]) == 2
    assert "needs the forcing function" in capsys.readouterr().err
