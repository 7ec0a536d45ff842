"""Figures of the generalized isostaticity line (:mod:`fricjam.analysis.isostaticity`): z against p
with the line z_iso^m = 3 + n_m per mu and preparation, the distance from the line against p with
its fits, and n_m against mu at the lowest pressure; of the spectrum near the line, omega* and the
plateau ratio against the distance from the line."""

import numpy as np

#: marker per preparation: filled for the gentle, open for the others
_MARKERS = {"gentle": ("o", "full"), "fast": ("s", "none"), "default": ("^", "none")}


def _num(values):
    """Values read back from fits.json, where a missing number is null, as floats (NaN)."""
    return [np.nan if v is None else float(v) for v in values]


def _marker(prep):
    return _MARKERS.get(prep, ("D", "none"))


def _state_points(ax, rows, key, prep, color, **kw):
    """States of one (preparation, mu) with their errors of ``key`` against p; returns p."""
    p = np.array([r["pressure"] for r in rows])
    m, fill = _marker(prep)
    ax.errorbar(p, _num(r[key] for r in rows), _num(r[key + "_error"] for r in rows), marker=m,
                fillstyle=fill, color=color, **kw)
    return p


def _finish(fig, ax, xlabel, ylabel, legend):
    """Log x axis, labels, the legend outside; returns the figure."""
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    legend(ax, fontsize="small")
    return fig


def _groups(iso):
    out = {}
    for s in iso["states"]:
        out.setdefault((s["preparation"], s["mu"]), []).append(s)
    return out


def line_figures(iso, colors, legend):
    """The three figures as ``{name: Figure}`` (empty without states).

    Parameters
    ----------
    iso : dict
        :func:`fricjam.analysis.isostaticity.isostaticity_claims` (``fits.json["isostaticity"]``).
    colors : sequence of str
        Colours, one per mu in order of appearance.
    legend : callable
        ``legend(ax, **kw)``: the report's legend outside the axes.
    """
    from matplotlib.figure import Figure

    if not iso or not iso["states"]:
        return {}
    groups = _groups(iso)
    mus = list(dict.fromkeys(s["mu"] for s in iso["states"]))
    color = {mu: colors[k % len(colors)] for k, mu in enumerate(mus)}
    figs = {}

    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    for (prep, mu), rows in groups.items():
        p = _state_points(ax, rows, "z", prep, color[mu], ls="-", label=f"{prep}, mu = {mu}")
        ax.plot(p, [3 + r["n_m"] for r in rows], ls=":", color=color[mu])
    figs["line_z"] = _finish(fig, ax, "p", "z (markers), 3 + n_m (dotted)", legend)

    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    fits = {(f["preparation"], f["mu"]): f["fit"] for f in iso["fits"]}
    for (prep, mu), rows in groups.items():
        p = _state_points(ax, rows, "distance", prep, color[mu], ls="none",
                          label=f"{prep}, mu = {mu}")
        f = fits.get((prep, mu))
        if f and f["d0"] is not None:
            x = np.geomspace(p.min(), p.max(), 50)
            ax.plot(x, f["d0"] + f["a"] * x ** (1 / 3), ls="-" if prep == "gentle" else "--",
                    color=color[mu], lw=1)
    ax.axhline(0.0, color="0.3", lw=0.8)
    figs["line_distance"] = _finish(fig, ax, "p", "z - 3 - n_m", legend)

    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    for prep in dict.fromkeys(s["preparation"] for s in iso["states"]):
        rows = [s for s in iso["states"] if s["preparation"] == prep]
        p0 = min(r["pressure_target"] for r in rows)
        low = [r for r in rows if r["pressure_target"] == p0]
        m, fill = _marker(prep)
        ax.errorbar([float(r["mu"]) for r in low], _num(r["n_m"] for r in low),
                    _num(r["n_m_error"] for r in low), marker=m, fillstyle=fill, color="0.2",
                    label=f"{prep}, p = {p0:g}")
    figs["n_m_mu"] = _finish(fig, ax, "mu", "n_m (mobilized contacts per grain)", legend)
    rate = _rate_figure(iso, color, legend)
    if rate is not None:
        figs["n_m_rate"] = rate
    return figs


def _rate_figure(iso, color, legend):
    """n_m at the lowest pressure against the gentle recipe's rate kappa, per mu, with the
    default recipe's as a dotted level; None with fewer than two rates."""
    from matplotlib.figure import Figure

    from ..studies.study import preparation_fields

    kappa = {prep: preparation_fields(prep).get("kappa")
             for prep in dict.fromkeys(s["preparation"] for s in iso["states"])}
    if sum(k is not None for k in kappa.values()) < 2:
        return None
    p0 = min(s["pressure_target"] for s in iso["states"])
    low = [s for s in iso["states"] if s["pressure_target"] == p0]
    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    for mu in dict.fromkeys(s["mu"] for s in low):
        rows = sorted((s for s in low if s["mu"] == mu and kappa[s["preparation"]] is not None),
                      key=lambda s: kappa[s["preparation"]])
        ax.errorbar([kappa[s["preparation"]] for s in rows], _num(s["n_m"] for s in rows),
                    _num(s["n_m_error"] for s in rows), marker="o", color=color[mu],
                    label=f"mu = {mu}")
        for s in low:
            if s["mu"] == mu and kappa[s["preparation"]] is None:
                ax.axhline(s["n_m"], color=color[mu], ls=":", lw=1)
    return _finish(fig, ax, f"kappa (gentle recipe's rate), p = {p0:g}",
                   "n_m (dotted: the default recipe)", legend)


#: the distance from the line, per treatment of fully mobilized contacts
_DISTANCE = {"stick": "z - 3 (z - 4 at mu = 0)", "slip": "z - 3 - n_m (z - 4 at mu = 0)",
             "held": "z - 3 - n_m (z - 4 at mu = 0)"}


def spectrum_figures(near, colors, legend):
    """omega* and the plateau ratio against the distance from the line, per mu, as
    ``{"omega_line": Figure, "plateau_line": Figure}`` (empty without states).

    Parameters
    ----------
    near : dict
        :func:`fricjam.analysis.isostaticity.spectrum_claims` (``fits.json["spectrum_near_line"]``).
    colors, legend
        As :func:`line_figures`.
    """
    from matplotlib.figure import Figure

    if not near or not near["states"]:
        return {}
    mus = list(dict.fromkeys(s["mu"] for s in near["states"]))
    xlabel = _DISTANCE.get(near["mobilized"], "distance from the line")
    figs = {}
    for name, key, ylabel in (("omega_line", "omega_star", "omega* / p^(1/6)"),
                              ("plateau_line", "plateau", "R (DOS below 0.1 over 0.1 to 0.4)")):
        fig = Figure(layout="constrained")
        ax = fig.add_subplot()
        for k, mu in enumerate(mus):
            rows = [s for s in near["states"] if s["mu"] == mu and s[key] is not None
                    and s["distance"] is not None and np.isfinite(s[key])]
            if rows:
                ax.errorbar(_num(r["distance"] for r in rows), _num(r[key] for r in rows),
                            _num(r[key + "_error"] for r in rows),
                            _num(r["distance_error"] for r in rows),
                            marker="o" if mu != "0" else "s", ls="none",
                            color=colors[k % len(colors)], label=f"mu = {mu}")
        pl = near["plateau"]
        if key == "plateau" and pl["R0"] is not None:
            x = np.linspace(0.0, max(s["distance"] for s in near["states"]
                                     if s["distance"] is not None), 50)
            ax.plot(x, pl["R0"] + pl["b"] * x, color="0.3", lw=1, label="R0 + b d")
            ax.axhline(pl["level"], color="0.6", lw=0.8, ls=":")
        ax.set_xlim(left=min([0.0] + [s["distance"] for s in near["states"]
                                      if s["distance"] is not None and np.isfinite(s["distance"])]))
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        legend(ax, fontsize="small")
        figs[name] = fig
    return figs
