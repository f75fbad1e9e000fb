# SPDX-License-Identifier: MIT
"""Figures of runs and detections, in the style of the paper's Figs. 5-7.

``plot_run(sim, run, "fig.png")`` draws the tracking signals (``ft``, ``y``, ``e``; ``u``), then for
each parameter the identified trace (red) against the true trace (black) with each detector's
reference band (centre +- delta, shaded), and under it a detection strip: raw detections (blue),
the confirmed detection (green, from its onset; the triangle marks the confirmation time,
onset + dT), and the samples the detectors ignored because retrieval was invalid (grey).
Dashed black: the CE change; dash-dot magenta: the button press (subjective detection).

No pyplot: figures are built on ``matplotlib.figure.Figure`` and rendered by Agg, so nothing here
needs a display or touches matplotlib's global backend (safe inside a notebook session too).
"""
from __future__ import annotations

import math
from typing import List, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = ["plot_run", "raw_runs", "confirmed_run", "robust_limits", "plot_average_traces",
           "plot_lag_distributions"]

_TRUE_KEYS = {"Ke": ("ke", "ke_true"), "Kedot": ("kedot", "kedot_true"),
              "zeta": ("zeta", "zeta_true"), "omega": ("omega", "omega_true")}
_LABEL = {"Ke": r"$K_e$ [-]", "Kedot": r"$K_{\dot e}$ [s]", "zeta": r"$\zeta_{nm}$ [-]",
          "omega": r"$\omega_{nm}$ [rad/s]"}
_BAND_COLOUR = {"TICA": "tab:blue", "MA": "tab:purple"}
_C_RAW, _C_CONF, _C_ID, _C_INVALID = "tab:blue", "tab:green", "tab:red", "0.75"
_C_BUTTON = "m"     # not red: red is the identified trace (as in the paper's figures)


def raw_runs(raw: np.ndarray) -> List[Tuple[int, int]]:
    """Runs of True in a boolean array as half-open index pairs ``(start, stop)``."""
    r = np.asarray(raw, dtype=bool).astype(np.int8)
    d = np.diff(np.concatenate(([0], r, [0])))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def confirmed_run(raw: np.ndarray, onset: Optional[int],
                  valid: Optional[np.ndarray] = None) -> Optional[Tuple[int, int]]:
    """Half-open ``(start, stop)`` of the run of raw detections that starts at ``onset`` (the
    confirmed one), or None. Samples with ``valid`` False do not end the run: the detectors skip
    invalid samples (raw is False there) without resetting their dwell count."""
    if onset is None:
        return None
    raw = np.asarray(raw, dtype=bool)
    cont = raw if valid is None else raw | ~np.asarray(valid, dtype=bool)
    stop = onset
    while stop < raw.size and cont[stop]:
        stop += 1
    while stop > onset + 1 and not raw[stop - 1]:     # do not end on skipped samples
        stop -= 1
    return (onset, max(stop, onset + 1))


def robust_limits(*series: np.ndarray, lo: float = 1.0, hi: float = 99.0,
                  pad: float = 0.12) -> Optional[Tuple[float, float]]:
    """y-limits from percentiles of the finite values, so start-up transients do not flatten
    the interesting part of a trace."""
    vals = [np.asarray(s, dtype=float).ravel() for s in series if s is not None]
    vals = [v[np.isfinite(v)] for v in vals]
    vals = [v for v in vals if v.size]
    if not vals:
        return None
    a, b = np.percentile(np.concatenate(vals), [lo, hi])
    if not b > a:
        a, b = a - 0.5 * abs(a) - 1e-3, b + 0.5 * abs(b) + 1e-3
    span = b - a
    return float(a - pad * span), float(b + pad * span)


def _get(sim, *names):
    """First of ``names`` present in ``sim`` (SimResult attribute or mapping key), else None."""
    if sim is None:
        return None
    for n in names:
        if isinstance(sim, Mapping):
            if n in sim:
                return np.asarray(sim[n], dtype=float)
        elif hasattr(sim, n):
            return np.asarray(getattr(sim, n), dtype=float)
    return None


def _band_centre(d, t: np.ndarray) -> np.ndarray:
    """Band centre for display. The detector reports no centre on invalid samples (it skips
    them), which would shred the band into slivers; its reference is unchanged there (TICA:
    fixed; MA: the mean of the previous valid samples), so hold the last centre across them."""
    c = np.asarray(d.centre, dtype=float).copy()
    ok = np.isfinite(c)
    if not ok.any():
        return c
    first = int(np.argmax(ok))
    if d.detector.kind.fixed_centre:
        c[first:] = d.detector.centre
        return c
    idx = np.where(ok, np.arange(c.size), 0)
    np.maximum.accumulate(idx, out=idx)
    c[first:] = c[idx[first:]]
    return c


def _event_lines(ax, t_change, t_button):
    if t_change is not None and math.isfinite(t_change):
        ax.axvline(t_change, color="k", ls="--", lw=1.0, zorder=5)
    if t_button is not None and math.isfinite(t_button):
        ax.axvline(t_button, color=_C_BUTTON, ls="-.", lw=1.4, zorder=5)


def plot_run(sim, run, path=None, *, params: Sequence[str] = ("Ke", "Kedot"),
             t_change: Optional[float] = None, t_button: Optional[float] = None,
             run_in: Optional[float] = None, tp_window: Optional[Tuple[float, float]] = None,
             title: Optional[str] = None, dpi: int = 110, t_from: Optional[float] = None):
    """Figure of one run; saved to ``path`` if given (format from its suffix). Returns the Figure.

    ``sim``: a ``tvid.sim.SimResult``, a mapping of CSV columns (``t, ft, e, u, y`` and optionally
    ``ke_true`` ...), or None (then only the parameter panels are drawn). ``run``: the
    ``tvid.RunResult`` of identifying it. Event times default to the SimResult's; ``run_in`` adds a
    measurement-window time axis on top; ``tp_window`` ``(t0, t1)`` shades where a detection counts
    as a true positive. ``t_from`` starts the time axis later (default: the first sample).
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if t_change is None and sim is not None and hasattr(sim, "t_change"):
        t_change = float(sim.t_change)
    if t_button is None and sim is not None and hasattr(sim, "t_button"):
        t_button = float(sim.t_button)
    if run_in is None and sim is not None and hasattr(sim, "scenario"):
        run_in = float(sim.scenario.run_in)

    t = np.asarray(run.t, dtype=float)
    ts = _get(sim, "t")
    if ts is None or ts.size != t.size:
        ts = t
    else:
        t = ts          # plot on the recorded time base (it may not start at 0)
    ft, e, u, y = (_get(sim, n) for n in ("ft", "e", "u", "y"))
    have_signals = e is not None and u is not None
    dets = {p: [d for d in run.detections if d.detector.param == p] for p in params}

    heights: List[float] = []
    if have_signals:
        heights += [2.0, 1.3]
    for p in params:
        heights.append(2.4)
        if dets[p]:
            heights.append(0.35 + 0.28 * (len(dets[p]) + 1))
    fig = Figure(figsize=(11.5, 2.0 + 1.45 * sum(heights)), dpi=dpi)
    gs = fig.add_gridspec(len(heights), 1, height_ratios=heights, hspace=0.12,
                          left=0.085, right=0.80, top=0.95 if run_in is None else 0.93,
                          bottom=0.05)
    axes = []
    row = 0

    def new_ax():
        nonlocal row
        ax = fig.add_subplot(gs[row], sharex=axes[0] if axes else None)
        row += 1
        axes.append(ax)
        ax.grid(True, lw=0.4, alpha=0.5)
        return ax

    legend_kw = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
                     borderaxespad=0.0)
    event_handles = []
    if t_change is not None and math.isfinite(t_change):
        event_handles.append(Line2D([], [], color="k", ls="--", lw=1.0,
                                    label=f"CE change {t_change:.2f} s"))
    if t_button is not None and math.isfinite(t_button):
        event_handles.append(Line2D([], [], color=_C_BUTTON, ls="-.", lw=1.4,
                                    label=f"button press {t_button:.2f} s"))

    if have_signals:
        ax = new_ax()
        if ft is not None:
            ax.plot(t, ft, color="0.55", lw=0.9, label=r"$f_t$ (target)")
        if y is not None:
            ax.plot(t, y, color="tab:blue", lw=0.9, label=r"$y$ (pitch)")
        ax.plot(t, e, color="tab:orange", lw=0.8, label=r"$e = f_t - y$")
        ax.set_ylabel(r"$f_t$, $y$, $e$ [deg]")
        _event_lines(ax, t_change, t_button)
        ax.legend(handles=ax.get_legend_handles_labels()[0] + event_handles, **legend_kw)
        ax = new_ax()
        ax.plot(t, u, color="tab:green", lw=0.7, label=r"$u$ (stick)")
        ax.set_ylabel(r"$u$ [-]")
        _event_lines(ax, t_change, t_button)
        ax.legend(**legend_kw)

    for p in params:
        trace = np.asarray(getattr(run, p), dtype=float)
        valid = np.asarray(run.valid_nm if p in ("zeta", "omega") else run.valid, dtype=bool)
        shown = np.where(valid, trace, np.nan)
        truth = _get(sim, *_TRUE_KEYS[p])
        ax = new_ax()
        lim_series = [shown]
        for d in dets[p]:
            c = _band_centre(d, t)
            col = _BAND_COLOUR.get(d.detector.method, "tab:cyan")
            lo = c - d.detector.delta
            hi = c + d.detector.delta
            # A one-sided detector only fires across one edge; draw the band anyway (it is the
            # reference range) but say which side is active in the label.
            side = {"both": "", "above": ", fires above", "below": ", fires below"}[d.detector.side]
            lbl = (f"{d.detector.method} band: "
                   + (f"{d.detector.centre:.3g}" if d.detector.kind.fixed_centre else "moving mean")
                   + f" ± {d.detector.delta:g}{side}")
            ax.fill_between(t, lo, hi, where=np.isfinite(c), color=col, alpha=0.16, lw=0,
                            label=lbl)
            ax.plot(t, c, color=col, lw=0.8, alpha=0.9)
            lim_series += [lo, hi]
        ax.plot(t, shown, color=_C_ID, lw=0.9, label=f"identified {p}")
        if truth is not None and truth.size == t.size:
            ax.plot(t, truth, color="k", lw=1.3, ls="-", alpha=0.85, label=f"true {p}")
            lim_series.append(truth)
        lim = robust_limits(*lim_series)
        if lim is not None:
            ax.set_ylim(*lim)
        ax.set_ylabel(_LABEL.get(p, p), fontsize=12)
        _event_lines(ax, t_change, t_button)
        ax.legend(**legend_kw)

        if not dets[p]:
            continue
        ax = new_ax()
        rows = ["invalid"] + [d.detector.name for d in dets[p]]
        h = 0.6
        if tp_window is not None:
            ax.axvspan(tp_window[0], tp_window[1], color=_C_CONF, alpha=0.07, lw=0)
        inv = [(t[a], t[min(b, t.size - 1)] - t[a] + (t[1] - t[0])) for a, b in raw_runs(~valid)]
        ax.broken_barh(inv, (0 - h / 2, h), facecolors=_C_INVALID, lw=0)
        for i, d in enumerate(dets[p], start=1):
            spans = [(t[a], t[b - 1] - t[a] + (t[1] - t[0])) for a, b in raw_runs(d.raw)]
            ax.broken_barh(spans, (i - h / 2, h), facecolors=_C_RAW, lw=0)
            cr = confirmed_run(d.raw, d.onset, valid)
            if cr is not None:
                a, b = cr
                ax.broken_barh([(t[a], t[b - 1] - t[a] + (t[1] - t[0]))], (i - h / 2, h),
                               facecolors=_C_CONF, lw=0)
                tc = t[min(d.confirmation, t.size - 1)] if d.confirmation is not None else None
                if tc is not None:
                    ax.plot([tc], [i + h / 2 + 0.12], marker="v", color="k", ms=6, ls="none",
                            clip_on=False, zorder=6)
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels(rows, fontsize=8)
        ax.set_ylim(-0.6, len(rows) - 0.2)
        ax.invert_yaxis()
        ax.grid(False)
        ax.grid(True, axis="x", lw=0.4, alpha=0.5)
        _event_lines(ax, t_change, t_button)
        handles = [Patch(color=_C_RAW, label="raw detection"),
                   Patch(color=_C_CONF, label="confirmed (first run ≥ dT)"),
                   Line2D([], [], marker="v", color="k", ls="none", label="confirmation time"),
                   Patch(color=_C_INVALID, label="invalid retrieval")]
        if tp_window is not None:
            handles.append(Patch(color=_C_CONF, alpha=0.15, label="TP window"))
        ax.legend(handles=handles, **legend_kw)

    x0 = t[0] if t_from is None else t_from
    axes[0].set_xlim(x0, t[-1])
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("time t [s]")
    if run_in is not None:
        top = axes[0].secondary_xaxis("top", functions=(lambda x: x - run_in, lambda x: x + run_in))
        top.set_xlabel("measurement-window time t − run-in [s]", fontsize=8)
        top.tick_params(labelsize=8)
    if title:
        fig.suptitle(title, fontsize=11, x=0.44, y=0.995 if run_in is not None else 0.985)
    fig.align_ylabels(axes)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


# --- experiment figures (tvid experiment / tvid report): paper Figs. 5 and 8 -----------------

_METHOD_COLOUR = {"SUBJ.": "tab:red", "TICA": "tab:blue", "MA": "tab:purple", "CUSUM": "tab:green"}


def plot_average_traces(decs: Sequence[Mapping[str, np.ndarray]], path=None, *, m: float = 40.96,
                        title: Optional[str] = None, dpi: int = 110):
    """Paper Fig. 5: average tracking signals and identified parameters over many runs.

    ``decs``: per run a mapping on a common measurement-window time grid ``t`` with ``ft``,
    ``y``, ``u`` and the identified ``Ke``, ``Kedot``, ``zeta``, ``omega`` (NaN where invalid),
    optionally ``ke_true`` ... (drawn black). Shaded: +-1 standard deviation across runs.
    """
    from matplotlib.figure import Figure

    if not decs:
        raise ValueError("no runs to average")
    n = min(len(d["t"]) for d in decs)
    t = np.asarray(decs[0]["t"][:n], dtype=float)

    def stack(key):
        return np.vstack([np.asarray(d[key][:n], dtype=float) for d in decs])

    def mean_sd(key):
        x = stack(key)
        ok = np.isfinite(x)
        cnt = ok.sum(axis=0)
        xs = np.where(ok, x, 0.0)
        mu = np.where(cnt > 0, xs.sum(axis=0) / np.maximum(cnt, 1), np.nan)
        var = np.where(cnt > 1, ((np.where(ok, x - mu, 0.0)) ** 2).sum(axis=0) / np.maximum(cnt - 1, 1), np.nan)
        return mu, np.sqrt(var)

    panels = [("signals", r"$f_t$, $y$ [deg]"), ("u", r"$u$ [-]"), ("Ke", _LABEL["Ke"]),
              ("Kedot", _LABEL["Kedot"]), ("zeta", _LABEL["zeta"]), ("omega", _LABEL["omega"])]
    fig = Figure(figsize=(10.5, 12.0), dpi=dpi)
    gs = fig.add_gridspec(len(panels), 1, hspace=0.12, left=0.1, right=0.97, top=0.95, bottom=0.05)
    axes = []
    for i, (key, lbl) in enumerate(panels):
        ax = fig.add_subplot(gs[i], sharex=axes[0] if axes else None)
        axes.append(ax)
        ax.grid(True, lw=0.4, alpha=0.5)
        if key == "signals":
            ax.plot(t, stack("ft").mean(axis=0), color="0.5", lw=1.0, label=r"$f_t$")
            ax.plot(t, stack("y").mean(axis=0), color="tab:blue", lw=1.0, label=r"$y$ (mean)")
            ax.legend(loc="upper right", fontsize=8, ncol=2)
        else:
            mu, sd = mean_sd(key)
            ax.fill_between(t, mu - sd, mu + sd, color=_C_ID, alpha=0.18, lw=0,
                            label="±1 sd across runs")
            ax.plot(t, mu, color=_C_ID, lw=1.0, label="mean" + (" identified" if key != "u" else ""))
            tk = {"Ke": "ke_true", "Kedot": "kedot_true", "zeta": "zeta_true",
                  "omega": "omega_true"}.get(key)
            tr = None
            if tk is not None and tk in decs[0]:
                tr = stack(tk).mean(axis=0)
                ax.plot(t, tr, color="k", lw=1.2, label="mean true")
            lim = robust_limits(mu - sd, mu + sd, tr, lo=0.5, hi=99.5, pad=0.08)
            if lim is not None:
                ax.set_ylim(*lim)
            ax.legend(loc="upper left", fontsize=8, ncol=3)
        ax.axvline(m, color="k", ls="--", lw=1.0)
        ax.set_ylabel(lbl)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlim(t[0], t[-1])
    axes[-1].set_xlabel("measurement-window time [s]")
    fig.suptitle(title or f"average of {len(decs)} runs", fontsize=11)
    fig.align_ylabels(axes)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_lag_distributions(lags: Mapping[Tuple[str, str], Mapping[str, Sequence[float]]], path=None, *,
                           title: Optional[str] = None, dpi: int = 110):
    """Paper Fig. 8: distributions of TP detection lags beside the subjective lags.

    ``lags[(condition, param)]`` maps a label ("SUBJ.", "TICA", "MA", "CUSUM") to lags [s]
    after the CE change. One panel per (condition, param): box plots with the points jittered
    on top and the count under each box.
    """
    from matplotlib.figure import Figure

    keys = list(lags.keys())
    conds = list(dict.fromkeys(k[0] for k in keys))
    params = list(dict.fromkeys(k[1] for k in keys))
    fig = Figure(figsize=(4.6 * len(conds), 3.6 * len(params)), dpi=dpi)
    rng = np.random.default_rng(0)
    for i, p in enumerate(params):
        for j, c in enumerate(conds):
            ax = fig.add_subplot(len(params), len(conds), i * len(conds) + j + 1)
            groups = lags.get((c, p), {})
            labels = list(groups.keys())
            data = [np.asarray([x for x in groups[k] if x is not None and np.isfinite(x)], dtype=float)
                    for k in labels]
            pos = np.arange(1, len(labels) + 1)
            nonempty = [k for k, d in enumerate(data) if d.size]
            if nonempty:
                bp = ax.boxplot([data[k] for k in nonempty], positions=pos[nonempty], widths=0.55,
                                showfliers=False, patch_artist=True)
                for patch, k in zip(bp["boxes"], nonempty):
                    patch.set_facecolor(_METHOD_COLOUR.get(labels[k], "0.7"))
                    patch.set_alpha(0.3)
                for med in bp["medians"]:
                    med.set_color("k")
            for k, d in enumerate(data):
                if d.size:
                    ax.plot(pos[k] + rng.uniform(-0.15, 0.15, d.size), d, ".", ms=3,
                            color=_METHOD_COLOUR.get(labels[k], "0.3"), alpha=0.7)
            ax.set_xticks(pos)
            ax.set_xticklabels([f"{lbl}\nn={d.size}" for lbl, d in zip(labels, data)], fontsize=8)
            ax.set_title(f"{c}, {p}", fontsize=10)
            ax.grid(True, axis="y", lw=0.4, alpha=0.5)
            if j == 0:
                ax.set_ylabel("lag after CE change [s]")
    fig.suptitle(title or "lags of true-positive detections vs subjective detection", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
