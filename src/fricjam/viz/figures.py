"""The seed paper's figures from a collected study (stored results only), PNG and PDF.

===========  =====================================================================
fig1a        z against p^(1/3) per mu, with the fitted z_J + A p^(1/3)
fig1b-e      DOS per mu (0, 0+, an intermediate mu, the largest mu) at several p,
             frequencies scaled by p^(1/6)
fig2a        omega* against the upper edge of the overlap window
fig2b        the collapsed integrated DOS, I(x omega*) / omega* against x
fig3a        omega* against p per frictional mu
fig3b        z - 3 against p per frictional mu
fig3c        omega* against Delta z = z - 3
fig3d, 3e    frictionless omega* against p and against z - 4
fig4a        K / p^(1/3) and G / p^(1/3) (stress-strain and energy G) against p
fig4b        G / K against Delta z (both conventions)
forces       P(f_n / <f_n>) per mu at the lowest and the highest pressure
mobilization P(|f_t| / (mu f_n)) per finite frictional mu at the lowest and highest pressure
===========  =====================================================================

Beside them, :func:`make_figures` draws one figure per claim (``claim_<key>``: the data that test
it and their local slopes, :mod:`fricjam.viz.claim_figures`), and for studies with several N
``finite_size`` and ``n_delta_z``; and :data:`PICTURES`: one packing per mu at the lowest
pressure (``packing_mu<mu>.png``, :func:`fricjam.viz.draw.draw_packing`) and the lowest mode of
one frictional one (``mode.png``), from the study's packing files.  A figure with nothing to
show (a mu the study does not have) is not drawn.

Dashed lines in the paper's figures are the pure windowed power laws of ``fits.json`` over the
states each was fitted on (the claim figures show the asymptotic fits).  With several system
sizes the paper's figures show the largest.  Legends sit outside the axes.  The style is the
package's own (:data:`STYLE`), applied in a context so that a user's settings are untouched.
"""

from pathlib import Path

import numpy as np

from ..analysis.claims import STATEMENTS
from .claim_figures import SHARED, log_ticks, claim_figure, figure_name, finite_size, n_delta_z
from .isostaticity_figures import line_figures, spectrum_figures

#: the package's matplotlib style
STYLE = {
    "figure.figsize": (5.6, 3.3), "figure.dpi": 100, "savefig.dpi": 200,
    "font.size": 9, "axes.labelsize": 10, "axes.titlesize": 10, "legend.fontsize": 7,
    "legend.frameon": False, "axes.spines.top": False, "axes.spines.right": False,
    "lines.linewidth": 1.3, "lines.markersize": 4, "xtick.direction": "in",
    "ytick.direction": "in", "axes.prop_cycle": None,
}
_COLORS = ["#1b5e9e", "#d9541e", "#2a9d55", "#8e44ad", "#c0392b", "#7f8c8d", "#b8860b",
           "#16a085", "#34495e", "#e67e22"]


def _style():
    import matplotlib as mpl
    from cycler import cycler

    return mpl.rc_context({**{k: v for k, v in STYLE.items() if v is not None},
                           "axes.prop_cycle": cycler(color=_COLORS)})


def _new():
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained")
    return fig, fig.add_subplot()


class _View:
    """The results of one system size (the largest: the paper's figures are single-N)."""

    def __init__(self, res, n=None):
        sizes = sorted(int(v) for v in res.dos["n"].values)
        self.n = sizes[-1] if n is None else n
        self.sizes = sizes
        self.study, self.fits, self.root = res.study, res.fits, res.root
        self.dos = res.dos.sel(n=self.n)
        self.table = res.table[res.table["n"] == self.n]
        om = res.omega_star
        self.omega_star = om[om["n"] == self.n] if "n" in om else om
        self.all = res


def _power(ax, fit, x, **kw):
    states = (fit or {}).get("states")
    fit = (fit or {}).get("pure", fit)  # a claim: its pure windowed fit, over its states
    if not fit or "error" in fit or fit.get("exponent") is None:
        return
    if states:
        x = [s["x"] for s in states]
    x = np.geomspace(np.nanmin(x), np.nanmax(x), 50)
    ax.plot(x, fit.get("offset", 0.0) + fit["prefactor"] * x ** fit["exponent"], "--",
            color=kw.pop("color", "0.4"), lw=1, label=kw.pop("label", f"exponent {fit['exponent']:.2f}"))


def _legend(ax, **kw):
    """The legend outside the axes, so that it never covers data; readable log ticks."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**{"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0,
                     **kw})
    log_ticks(ax)


def _by_state(table, col):
    ok = table[table["status"] == "ok"]
    g = ok.groupby(["mu", "pressure_target"])[col]
    return g.mean().reset_index(), g.sem().reset_index()


def make_figures(results, out=None, formats=("png", "pdf")):
    """Write every figure of a collected study; returns the written paths.

    Parameters
    ----------
    results : StudyResults or path
        A collected study (:func:`fricjam.studies.results.load_results`).
    out : path, optional
        Output directory (default ``<study>/figures``).
    formats : sequence of str
        File formats (the report embeds the PNGs only, and draws no PDF: half the drawing
        time; ``fricjam figures`` writes both).
    """
    from ..core.store import atomic_write
    from ..studies.results import StudyResults, load_results

    res = results if isinstance(results, StudyResults) else load_results(results)
    out = Path(out) if out else res.root / "figures"
    out.mkdir(parents=True, exist_ok=True)
    view = _View(res)  # the paper's figures are of the largest system size
    written = []

    def save(name, fig):
        for ext in formats:
            path = out / f"{name}.{ext}"
            with atomic_write(path) as tmp:
                fig.savefig(tmp, format=ext)
            written.append(path)

    with _style():
        for name, draw in FIGURES.items():
            fig, ax = _new()
            if draw(view, ax) is not False:
                save(name, fig)
        view.fits = res.fits
        for key in (k for k in STATEMENTS if k not in SHARED):
            fig = claim_figure(view, key)
            if fig is not None:
                save(figure_name(key), fig)
        for name, draw in (("finite_size", finite_size), ("n_delta_z", n_delta_z)):
            fig = draw(res)
            if fig is not None:
                save(name, fig)
        for name, fig in {**line_figures(res.fits.get("isostaticity"), _COLORS, _legend),
                          **spectrum_figures(res.fits.get("spectrum_near_line"), _COLORS,
                                             _legend)}.items():
            save(name, fig)
    written += list(pictures(res, out).values())
    return written


def _mus(res, frictional=None):
    mus = res.study["mu"]
    if frictional is True:
        return [m for m in mus if m != "0"]
    if frictional is False:
        return [m for m in mus if m == "0"]
    return mus


def fig1a(res, ax):
    mean, sem = _by_state(res.table, "z")
    for mu in _mus(res):
        m, e = mean[mean["mu"] == mu], sem[sem["mu"] == mu]
        x = m["pressure_target"].values ** (1 / 3)
        ax.errorbar(x, m["z"], yerr=e["z"].fillna(0), fmt="o-", label=f"mu={mu}")
        fit = res.fits["z"].get(mu, {}).get("beta_fixed", {})
        window = res.fits["z"].get(mu, {}).get("window", {})
        if fit.get("z_J") is not None:  # z_J + A p^(1/3) on its window
            p = np.geomspace(m["pressure_target"].min(),
                             min(m["pressure_target"].max(), window.get("p_max") or np.inf), 50)
            ax.plot(p ** (1 / 3), fit["z_J"] + fit["A"] * p ** fit["beta"], "--", color="0.5",
                    lw=0.8)
    ax.set_xlabel(r"$p^{1/3}$")
    ax.set_ylabel("$z$ (rattlers removed)")
    _legend(ax)


def _dos_panel(res, ax, mu):
    ds = res.dos
    if mu is None or mu not in list(ds["mu"].values):
        return False
    colour, _ = _by_pressure(res, ax, styles=False)
    for p in ds["pressure"].values:
        d = ds["dos"].sel(mu=mu, pressure=p).values
        if np.all(np.isnan(d)):
            continue
        ax.stairs(d, _edges(ds["omega"].values), color=colour(p))
    ax.set_title(f"mu = {mu}")
    ax.set_xlabel(r"$\omega / p^{1/6}$")
    ax.set_ylabel(r"$D(\omega)$")


def _edges(centres):
    w = centres[1] - centres[0]
    return np.append(centres - w / 2, centres[-1] + w / 2)


def _selected(res):
    """(0, 0+, an intermediate mu, the largest mu) among the study's values (numeric order)."""
    mus = res.study["mu"]
    frictional = sorted((m for m in mus if m not in ("0", "0+")), key=float)
    large = frictional[-1] if frictional else None
    rest = frictional[:-1]
    mid = rest[len(rest) // 2] if rest else None
    return ["0" if "0" in mus else None, "0+" if "0+" in mus else None, mid, large]


def fig1b(res, ax):
    return _dos_panel(res, ax, _selected(res)[0])


def fig1c(res, ax):
    return _dos_panel(res, ax, _selected(res)[1])


def fig1d(res, ax):
    return _dos_panel(res, ax, _selected(res)[2])


def fig1e(res, ax):
    return _dos_panel(res, ax, _selected(res)[3])


_STYLES = ("-", "--", ":", "-.")


def _by_pressure(res, ax, styles=True):
    """Colour by pressure (a log colour bar) and line style by mu, for the figures with one curve
    per state: returns ``(colour(p), style(mu))`` and adds the colour bar and (``styles``) a
    legend of mu."""
    import matplotlib as mpl
    from matplotlib.lines import Line2D

    ps = res.study["pressure"]
    norm = mpl.colors.LogNorm(min(ps), max(ps) if max(ps) > min(ps) else 10 * min(ps))
    cmap = mpl.colormaps["viridis"]
    mus = list(res.study["mu"])
    ax.figure.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="$p$",
                       pad=0.02)
    if styles:
        handles = [Line2D([], [], color="0.3", ls=_STYLES[k % len(_STYLES)], label=f"mu = {mu}")
                   for k, mu in enumerate(mus)]
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                  ncol=min(len(handles), 4), borderaxespad=0.0)
    return (lambda p: cmap(norm(p))), (lambda mu: _STYLES[mus.index(mu) % len(_STYLES)])


def fig2a(res, ax):
    ds = res.dos
    if not np.isfinite(ds["omega_star_scan"].values).any():
        return False
    colour, style = _by_pressure(res, ax)
    for mu in ds["mu"].values:
        for p in ds["pressure"].values:
            row = ds["omega_star_scan"].sel(mu=mu, pressure=p).values
            if np.any(np.isfinite(row)):
                ax.semilogy(ds["overlap"].values, row, marker="o", ls=style(str(mu)), ms=2.5,
                            color=colour(p))
    ax.set_xlabel(r"$\omega_{\rm overlap}$")
    ax.set_ylabel(r"$\omega^* / p^{1/6}$")


def fig2b(res, ax):
    ds, om = res.dos, res.omega_star
    if not len(om):
        return False
    x = ds["omega_grid"].values
    colour, style = _by_pressure(res, ax)
    for _, r in om.iterrows():
        i = ds["idos"].sel(mu=r["mu"], pressure=r["pressure_target"]).values
        w = r["omega_star"]
        keep = i > 0
        ax.loglog(x[keep] / w, i[keep] / w * np.exp(-r["offset"]), lw=1, ls=style(r["mu"]),
                  color=colour(r["pressure_target"]))
    ax.axvspan(1, 3, color="0.92", zorder=0)
    ax.set_xlabel(r"$\omega / \omega^*$")
    ax.set_ylabel(r"$I(\omega) / \omega^*$")


def _omega_vs(res, ax, mus, xcol, fit):
    om = res.omega_star
    if not len(om) or not om["mu"].isin(mus).any():
        return False
    for mu in mus:
        w = om[om["mu"] == mu]
        if len(w):
            ax.errorbar(w[xcol], w["omega_star"], yerr=w["error"].fillna(0), fmt="o", label=f"mu={mu}")
    sub = om[om["mu"].isin(mus)]
    if len(sub):
        _power(ax, fit, sub[xcol].values)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylabel(r"$\omega^* / p^{1/6}$")
    _legend(ax)


def fig3a(res, ax):
    if _omega_vs(res, ax, _mus(res, True), "pressure_target", None) is False:
        return False
    om = res.omega_star
    for k, mu in enumerate(_mus(res, True)):
        w = om[om["mu"] == mu]
        if len(w):
            _power(ax, res.fits["omega_star_vs_p"].get(mu), w["pressure_target"].values,
                   color=_COLORS[k % len(_COLORS)], label="_fit")
    ax.set_xlabel("$p$")


def fig3b(res, ax):
    mean, _ = _by_state(res.table, "z")
    for mu in _mus(res, True):
        m = mean[mean["mu"] == mu]
        ax.loglog(m["pressure_target"], m["z"] - 3, "o-", label=f"mu={mu}")
    ax.set_xlabel("$p$")
    ax.set_ylabel("$z - 3$")
    _legend(ax)


def fig3c(res, ax):
    if _omega_vs(res, ax, _mus(res, True), "delta_z", res.fits.get("omega_star_vs_delta_z")) is False:
        return False
    ax.set_xlabel(r"$\Delta z = z - 3$")


def fig3d(res, ax):
    if _omega_vs(res, ax, _mus(res, False), "pressure_target",
                 res.fits.get("frictionless_omega_star_vs_p")) is False:
        return False
    ax.set_xlabel("$p$ (frictionless)")


def fig3e(res, ax):
    if _omega_vs(res, ax, _mus(res, False), "delta_z",
                 res.fits.get("frictionless_omega_star_vs_delta_z")) is False:
        return False
    ax.set_xlabel("$z - 4$ (frictionless)")


def fig4a(res, ax):
    ok = res.table[res.table["status"] == "ok"].copy()
    ok["Ks"] = ok["K"] / ok["pressure"] ** (1 / 3)
    ok["Gs"] = ok["G"] / ok["pressure"] ** (1 / 3)
    ok["GUs"] = ok["G_energy"] / ok["pressure"] ** (1 / 3)
    g = ok.groupby(["mu", "pressure_target"])[["Ks", "Gs", "GUs"]].mean().reset_index()
    for k, mu in enumerate(_mus(res)):
        m = g[g["mu"] == mu]
        c = _COLORS[k % len(_COLORS)]
        ax.semilogx(m["pressure_target"], m["Ks"], "o-", color=c, label=f"K, mu={mu}")
        ax.semilogx(m["pressure_target"], m["Gs"], "s--", color=c, mfc="none",
                    label="G (stress-strain)" if k == 0 else "_G")
        ax.semilogx(m["pressure_target"], m["GUs"], "^:", color=c, mfc="none",
                    label="G (energy)" if k == 0 else "_GU")
    ax.set_xlabel("$p$")
    ax.set_ylabel(r"$K / p^{1/3}$, $G / p^{1/3}$")
    _legend(ax)


def fig4b(res, ax):
    ok = res.table[res.table["status"] == "ok"]
    g = ok.groupby(["mu", "pressure_target"])[["G/K", "G/K_energy", "delta_z"]].mean().reset_index()
    for k, mu in enumerate(_mus(res)):
        m = g[g["mu"] == mu]
        c = _COLORS[k % len(_COLORS)]
        ax.plot(m["delta_z"], m["G/K"], "o", color=c, label=f"mu={mu}")
        ax.plot(m["delta_z"], m["G/K_energy"], "^", color=c, mfc="none",
                label="energy G" if k == 0 else "_e")
    fr = g[(g["mu"] != "0") & (g["G/K"] > 0)]
    if len(fr):
        _power(ax, res.fits.get("G/K_vs_delta_z"), fr["delta_z"].values)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\Delta z$ ($z - 3$; $z - 4$ at mu = 0)")
    ax.set_ylabel("$G / K$")
    _legend(ax)


def _pdfs(res, ax, var, coord, mus):
    ds = res.dos
    if var not in ds:  # collected by an older fricjam: 'fricjam study collect' again
        return False
    x = ds[coord].values
    ps = res.study["pressure"]
    for k, mu in enumerate(res.study["mu"]):
        if mu not in mus:
            continue
        for p, ls in ((min(ps), "-"), (max(ps), "--")):
            y = ds[var].sel(mu=mu, pressure=p).values
            if np.isfinite(y).any() and np.nansum(y) > 0:
                ax.plot(x, np.where(y > 0, y, np.nan), ls, color=_COLORS[k % len(_COLORS)],
                        label=f"mu={mu}" if ls == "-" else "_")
    if not ax.lines:
        return False
    ax.set_yscale("log")
    ax.set_title(f"solid p = {min(ps):g}, dashed p = {max(ps):g}", fontsize=8)
    return True


def forces(res, ax):
    """P(f_n / <f_n>) of the network contacts (mu = 0+ shares the mu = 0 packings)."""
    if not _pdfs(res, ax, "force_pdf", "force", [m for m in res.study["mu"] if m != "0+"]):
        return False
    ax.set_xlabel(r"$f_n / \langle f_n \rangle$")
    ax.set_ylabel("PDF")
    _legend(ax)


def mobilization(res, ax):
    """P(|f_t| / (mu f_n)): the peak at 1 is the fully mobilized (sliding) contacts."""
    finite = [m for m in res.study["mu"] if m not in ("0", "0+", "inf")]
    if not _pdfs(res, ax, "mobilization_pdf", "mobilization", finite):
        return False
    ax.set_xlabel(r"$|f_t| / (\mu f_n)$")
    ax.set_ylabel("PDF")
    _legend(ax)


FIGURES = {"fig1a": fig1a, "fig1b": fig1b, "fig1c": fig1c, "fig1d": fig1d, "fig1e": fig1e,
           "fig2a": fig2a, "fig2b": fig2b, "fig3a": fig3a, "fig3b": fig3b, "fig3c": fig3c,
           "fig3d": fig3d, "fig3e": fig3e, "fig4a": fig4a, "fig4b": fig4b, "forces": forces,
           "mobilization": mobilization}


def pictures(res, out):
    """Draw one packing per mu at the lowest pressure and the lowest mode of one frictional packing
    (the first finite mu > 0, else any); returns ``{name: path}`` of the PNGs written."""
    from ..core.packing import load_packing
    from ..studies.study import friction_mode
    from .draw import draw_mode, draw_packing, save_picture

    t = res.table
    ok = t[(t["status"] == "ok") & (t["n"] == t["n"].max())]
    p0 = min(res.study["pressure"])
    written, first = {}, {}
    for mu in res.study["mu"]:
        rows = ok[(ok["mu"] == mu) & (ok["pressure_target"] == p0)].sort_values("realization")
        if not len(rows):
            continue
        pk = load_packing(res.root / "packings" / f"{rows['packing'].iloc[0]}.h5")
        first[mu] = pk
        name = f"packing_mu{mu}"
        fig = draw_packing(pk, friction=friction_mode(mu), size=6.0)
        written[name] = save_picture(fig, out / f"{name}.png")
    frictional = [m for m in first if m not in ("0", "0+", "inf")] or list(first)
    if frictional:
        mu = frictional[0]
        fig = draw_mode(first[mu], lowest=True, friction=friction_mode(mu), size=6.0)
        written["mode"] = save_picture(fig, out / "mode.png")
    return written
