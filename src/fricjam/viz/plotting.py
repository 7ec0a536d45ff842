"""Small matplotlib helpers for vibrational spectra.

They draw on a given ``Axes`` or on a new ``matplotlib.figure.Figure`` (no pyplot state, so they
work headless and in worker processes).
"""

import numpy as np


def _axes(ax):
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(figsize=(5.0, 3.6), layout="constrained").add_subplot()


def plot_dos(states, ax=None, labels=None, integrated=False, bin_width=None):
    """Plot DOS curves, one per state.

    Parameters
    ----------
    states : DensityOfStates or KPMDensity, or a sequence of them
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure's by default.
    labels : sequence of str, optional
        Legend entries (default: mu and the mean pressure of each state).
    integrated : bool
        Draw the integrated DOS I(omega) on log-log axes instead of the histogram D(omega).
    bin_width : float, optional
        Histogram bin width (:meth:`DensityOfStates.histogram`).

    Returns
    -------
    matplotlib.axes.Axes
    """
    from ..analysis.dos import DensityOfStates, KPMDensity

    if isinstance(states, (DensityOfStates, KPMDensity)):
        states = [states]
    ax = _axes(ax)
    if labels is None:
        labels = [f"mu={s.meta['mu']}, p={np.mean(s.meta['pressure']):.2g}" for s in states]
    for s, label in zip(states, labels):
        if integrated:
            omega, value = s.curve()
            keep = (omega > getattr(s, "bottom", 0.0)) & (value > 0)  # KPM: its resolved range
            ax.loglog(omega[keep], value[keep], label=label,
                      drawstyle="default" if s.method == "kpm" else "steps-post")
        else:
            edges, density = s.histogram(bin_width=bin_width)
            ax.stairs(density, edges, label=label)
    scaled = all(s.scaled for s in states)
    ax.set_xlabel(r"$\omega / p^{1/6}$" if scaled else r"$\omega$")
    ax.set_ylabel(r"$I(\omega)$" if integrated else r"$D(\omega)$")
    if len(states) > 1 or labels[0]:
        ax.legend(frameon=False, fontsize="small")
    return ax


def plot_collapse(result, states, ax=None):
    """The collapsed integrated DOS, I(x omega*) / omega* against x = omega / omega* (log-log),
    with the overlap window shaded (the seed paper's Fig. 2b).

    Parameters
    ----------
    result : fricjam.analysis.collapse.OmegaStar
    states : sequence
        The states ``result`` was fitted on (anything :func:`fricjam.analysis.collapse.omega_star` takes).
    """
    from ..analysis.spectrum import as_spectrum

    states = list(states)
    if len(states) != len(result.labels):
        raise ValueError(f"{len(states)} states for a result of {len(result.labels)}")
    ax = _axes(ax)
    for sp, w, b, label in zip(map(as_spectrum, states), result.omega_star, result.offset,
                               result.labels):
        i = sp.idos()
        keep = i > 0
        x = np.exp(sp.ln_grid[keep]) / w
        ax.loglog(x, i[keep] / w * np.exp(-b), label=f"{label} ($\\omega^*$={w:.3g})")
    ax.axvspan(*result.window, color="0.9", zorder=0)
    ax.set_xlabel(r"$\omega / \omega^*$")
    ax.set_ylabel(r"$I(\omega) / \omega^*$")
    ax.legend(frameon=False, fontsize="small")
    return ax


def plot_window_scan(overlaps, omega_star, labels, ax=None, lower=1.0):
    """omega* of each state against the upper edge of the overlap window (the seed paper's Fig. 2a).

    Parameters
    ----------
    overlaps : ndarray, shape (W,)
    omega_star : ndarray, shape (S, W)
        From :func:`fricjam.analysis.collapse.window_scan`.
    labels : sequence of str
    """
    ax = _axes(ax)
    for row, label in zip(omega_star, labels):
        ax.semilogy(overlaps, row, "o-", ms=3, label=label)
    ax.set_xlabel(rf"$\omega_{{\rm overlap}}$ (window ${lower:g} < \omega/\omega^* < \omega_{{\rm overlap}}$)")
    ax.set_ylabel(r"$\omega^*$")
    ax.legend(frameon=False, fontsize="small")
    return ax


def save_figure(ax, path):
    """Write the figure of ``ax`` to ``path`` atomically (format from the suffix)."""
    from pathlib import Path

    from ..core.store import atomic_write

    path = Path(path)
    with atomic_write(path) as tmp:
        ax.figure.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=150)
    return path
