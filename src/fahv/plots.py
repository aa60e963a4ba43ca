"""Figures styled for a paper: the paper's Fig. 3 and Fig. 4, and Monte Carlo summaries.

Every figure function takes results and returns a matplotlib ``Figure``; :func:`save_figure` writes
PNG and PDF atomically. Angles are shown in degrees.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["paper_style", "figure_tracking", "figure_states", "save_figure",
           "figure_error_envelope", "figure_histograms", "SUBSTITUTE_NOTE"]

SUBSTITUTE_NOTE = ("model data: public curve fit + SUBSTITUTE canard and flexible coupling "
                   "(docs/provenance.md)")

_CASE_STYLE = {
    "nominal": dict(color="#1b4f9c", ls="-"),
    "plus30": dict(color="#c0392b", ls="--"),
    "minus30": dict(color="#1e8449", ls="-."),
}
_RAD2DEG = 180.0 / math.pi


def paper_style() -> dict:
    """Matplotlib rc settings for a two-column paper figure."""
    return {
        "font.family": "serif", "font.size": 8, "axes.labelsize": 8, "axes.titlesize": 8,
        "legend.fontsize": 7, "xtick.labelsize": 7, "ytick.labelsize": 7,
        "lines.linewidth": 1.0, "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5,
        "axes.linewidth": 0.6, "savefig.bbox": "tight", "savefig.dpi": 200,
        "mathtext.fontset": "dejavuserif",
    }


def _style(case: str, k: int) -> dict:
    if case in _CASE_STYLE:
        return dict(_CASE_STYLE[case])
    cyc = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return dict(color=cyc[k % len(cyc)], ls="-")


def _label(case: str) -> str:
    return {"nominal": "0 % uncertainty", "plus30": "+30 % uncertainty",
            "minus30": "-30 % uncertainty"}.get(case, case)


def _note_text(note: bool | str | None) -> str | None:
    """``True``: the substitute-data note; ``False``/``None``: none; a string: that text."""
    if note is True:
        return SUBSTITUTE_NOTE
    return note or None


def _footer(fig, note: bool | str | None) -> None:
    text = _note_text(note)
    if text:
        fig.text(0.5, -0.01, text, ha="center", va="top", fontsize=6, color="0.35")


def _points_in(a, box) -> int:
    """How many points of the axis's curves fall into ``box`` (axes coordinates)."""
    a.autoscale_view()
    x0, y0, w, h = box
    n = 0
    for line in a.get_lines():
        xy = a.transLimits.transform(np.column_stack(line.get_data()).astype(float))
        n += int(np.sum((xy[:, 0] >= x0) & (xy[:, 0] <= x0 + w)
                        & (xy[:, 1] >= y0) & (xy[:, 1] <= y0 + h)))
    return n


def _zoom_inset(a, zoom: float | None, t_end: float):
    """An inset of the axis's curves over the first ``zoom`` seconds (where the transient is).

    Drawn only when the run is clearly longer than ``zoom``; returns the inset axis or None.
    """
    if zoom is None or not t_end > 1.5 * zoom:
        return None
    boxes = ([0.58, 0.50, 0.39, 0.44], [0.58, 0.06, 0.39, 0.44])   # upper or lower right
    ins = a.inset_axes(min(boxes, key=lambda b: _points_in(a, b)))
    for line in a.get_lines():
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        keep = x <= zoom
        ins.plot(x[keep], y[keep], color=line.get_color(), ls=line.get_linestyle(),
                 lw=0.8 * line.get_linewidth(), alpha=line.get_alpha())
    ins.set_xlim(0.0, zoom)
    ins.tick_params(labelsize=5, length=2, pad=1)
    ins.set_title(f"first {zoom:g} s", fontsize=5, pad=1)
    ins.ticklabel_format(axis="y", useOffset=False)
    ins.set_facecolor("white")
    ins.set_label(f"zoom-{zoom:g}s")
    return ins


def figure_tracking(results: Mapping[str, object], *, title: str | None = None,
                    note: bool | str | None = True, zoom: float | None = 20.0):
    """The paper's Fig. 3: V and h with their references, and the tracking errors.

    Each panel has an inset of the first ``zoom`` seconds, where the transient is.

    Parameters
    ----------
    results : mapping
        Case name -> :class:`~fahv.sim.results.SimulationResult`.
    title : str, optional
        Figure title (none by default).
    note : bool or str
        Footer: ``True`` the substitute-data note (:data:`SUBSTITUTE_NOTE`), ``False`` none, or a
        text of your own.
    zoom : float, optional
        Length of the inset window, s; ``None`` for no insets (none either for runs shorter
        than 1.5 ``zoom``).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    with plt.rc_context(paper_style()):
        fig, ax = plt.subplots(2, 2, figsize=(7.0, 4.6), sharex=True)
        for k, (case, r) in enumerate(results.items()):
            st = _style(case, k)
            t = r.t
            ax[0, 0].plot(t, r["V"], label=_label(case), **st)
            ax[0, 1].plot(t, r["h"], label=_label(case), **st)
            ax[1, 0].plot(t, r["e_V"], **st)
            ax[1, 1].plot(t, r["e_h"], **st)
        first = next(iter(results.values()))
        ax[0, 0].plot(first.t, first["V_d"], color="k", ls=":", lw=1.2, label="reference $V_d$")
        ax[0, 1].plot(first.t, first["h_d"], color="k", ls=":", lw=1.2, label="reference $h_d$")
        ax[0, 0].set_ylabel("$V$ (ft/s)")
        ax[0, 1].set_ylabel("$h$ (ft)")
        ax[1, 0].set_ylabel("$e_V = V - V_d$ (ft/s)")
        ax[1, 1].set_ylabel("$e_h = h - h_d$ (ft)")
        for a in ax[1]:
            a.set_xlabel("time (s)")
        ax[0, 0].legend(loc="upper left")
        ax[0, 1].legend(loc="upper left")
        t_end = max(float(r.t[-1]) for r in results.values() if len(r.t))
        for a in ax.flat:
            a.ticklabel_format(axis="y", useOffset=False)
            _zoom_inset(a, zoom, t_end)
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        _footer(fig, note)
    return fig


def figure_states(results: Mapping[str, object], *, title: str | None = None,
                  note: bool | str | None = True, zoom: float | None = 20.0):
    """The paper's Fig. 4: gamma, alpha (with their estimates), q, phi, delta_e and the bending
    states eta_1..3, one curve per case, each panel with an inset of the first ``zoom`` s.

    Parameters
    ----------
    results : mapping
        Case name -> :class:`~fahv.sim.results.SimulationResult`.
    title : str, optional
        Figure title (none by default).
    note : bool or str
        Footer: ``True`` the substitute-data note (:data:`SUBSTITUTE_NOTE`), ``False`` none, or a
        text of your own.
    zoom : float, optional
        Length of the inset window, s; ``None`` for no insets (none either for runs shorter
        than 1.5 ``zoom``).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    with plt.rc_context(paper_style()):
        fig, ax = plt.subplots(4, 2, figsize=(7.0, 7.6), sharex=True)
        panels = [
            ("gamma", "gamma_hat", r"$\gamma$, $\hat\gamma$ (deg)", _RAD2DEG),
            ("alpha", "alpha_hat", r"$\alpha$, $\hat\alpha$ (deg)", _RAD2DEG),
            ("q", None, r"$q$ (deg/s)", _RAD2DEG),
            ("phi", None, r"$\phi$", 1.0),
            ("delta_e", None, r"$\delta_e$ (deg)", _RAD2DEG),
            ("eta1", None, r"$\eta_1$", 1.0),
            ("eta2", None, r"$\eta_2$", 1.0),
            ("eta3", None, r"$\eta_3$", 1.0),
        ]
        for k, (case, r) in enumerate(results.items()):
            st = _style(case, k)
            for a, (sig, est, _, sc) in zip(ax.flat, panels):
                a.plot(r.t, r[sig] * sc, label=_label(case), **st)
                if est:
                    a.plot(r.t, r[est] * sc, color=st["color"], ls=":", lw=1.4, alpha=0.9,
                           label=f"estimate, {_label(case)}" if k == 0 else None)
        t_end = max(float(r.t[-1]) for r in results.values() if len(r.t))
        for a, (_, _, lab, _) in zip(ax.flat, panels):
            a.set_ylabel(lab)
            a.ticklabel_format(axis="y", useOffset=False)
            _zoom_inset(a, zoom, t_end)
        for a in ax[-1]:
            a.set_xlabel("time (s)")
        fig.tight_layout()
        # above the panels, where it hides neither a curve nor an inset
        handles, labels = ax[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 1.0),
                   ncol=min(len(labels), 4), frameon=False,
                   title="dotted: observer estimates", title_fontsize=6)
        if title:
            fig.suptitle(title, y=1.045)
        _footer(fig, note)
    return fig


def figure_error_envelope(t: np.ndarray, e_V: np.ndarray, e_h: np.ndarray, *,
                          worst: int | None = None, title: str | None = None,
                          worst_label: str | None = None, note: bool | str | None = True):
    """Envelope (min/max and 5-95 % band) of the V and h tracking errors over Monte Carlo runs.

    ``e_V``, ``e_h`` are (runs, samples) arrays (NaN after a run stopped); ``worst`` is a row
    index drawn on top.
    """
    with plt.rc_context(paper_style()):
        fig, ax = plt.subplots(1, 2, figsize=(7.0, 2.6), sharex=True)
        for a, e, lab in ((ax[0], e_V, "$e_V$ (ft/s)"), (ax[1], e_h, "$e_h$ (ft)")):
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                lo, hi = np.nanmin(e, axis=0), np.nanmax(e, axis=0)
                p5, p95 = np.nanpercentile(e, 5, axis=0), np.nanpercentile(e, 95, axis=0)
            a.fill_between(t, lo, hi, color="#9bb7d4", alpha=0.6, lw=0, label="min-max")
            a.fill_between(t, p5, p95, color="#1b4f9c", alpha=0.6, lw=0, label="5-95 %")
            if worst is not None:
                a.plot(t, e[worst], color="#c0392b", lw=0.8,
                       label=worst_label or f"worst run ({worst})")
            a.set_ylabel(lab)
            a.set_xlabel("time (s)")
        ax[0].legend(loc="best")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        _footer(fig, note)
    return fig


def figure_histograms(columns: Mapping[str, np.ndarray], *, limits: Mapping[str, float] | None = None,
                      note: bool | str | None = True):
    """Histograms of per-run measures (name -> values), with the bound as a vertical line."""
    names = list(columns)
    n = len(names)
    ncol = 3
    nrow = max(1, math.ceil(n / ncol))
    with plt.rc_context(paper_style()):
        fig, axs = plt.subplots(nrow, ncol, figsize=(7.0, 1.9 * nrow), squeeze=False)
        for a, name in zip(axs.flat, names):
            v = np.asarray(columns[name], dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                a.hist(v, bins=30, color="#1b4f9c", alpha=0.8)
            if limits and name in limits:
                a.axvline(limits[name], color="#c0392b", ls="--", lw=1.0, label="bound")
                a.legend(loc="best")
            a.set_xlabel(name)
            a.set_ylabel("runs")
        for a in list(axs.flat)[n:]:
            a.set_visible(False)
        fig.tight_layout()
        _footer(fig, note)
    return fig


def save_figure(fig, path_stem: str | Path, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Save a figure as ``<stem>.png`` and ``<stem>.pdf`` (written to a temporary name first)."""
    from fahv.sim.results import atomic_write_via

    stem = Path(path_stem)
    out = []
    for fmt in formats:
        p = stem.with_suffix("." + fmt)
        atomic_write_via(p, lambda tmp, f=fmt: fig.savefig(tmp, format=f, dpi=200,
                                                             bbox_inches="tight"))
        out.append(p)
    plt.close(fig)
    return out
