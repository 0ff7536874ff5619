"""The report's charts as SVG text (matplotlib, Agg, no display): the paper's figures for one run.

- :func:`horizon_plot` — n_h of each subgoal over the run (Fig. 5);
- :func:`robustness_plot` — RRT use, restarts and computation time over the run (Fig. 3);
- :func:`bound_plot` — wall time per bound (the columns of Table III);
- :func:`psi_plot` — ψ of the partial structure along the sequence (§IV-C).
"""

from __future__ import annotations

import io
from typing import Any, cast

import numpy as np

from planner.plan import Plan
from planner.report.facts import bound_seconds

#: Width of a chart: the text width of an A4 page with 18 mm margins, in inches.
WIDTH_IN = 6.9
#: Colours of the charts: the ramp's dark end for data, its middle for references, red flags.
INK, REFERENCE, FLAG = "#31446b", "#35b779", "#dc3330"
STYLE: dict[str, Any] = {
    "font.size": 7.5,
    "axes.titlesize": 8.0,
    "axes.labelsize": 7.5,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.fonttype": "path",
    "svg.hashsalt": "montage",  # the same plan gives the same SVG
}


def _figure(height_in: float, ncols: int = 1) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, axes


def _svg(fig: Any) -> str:
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": "montage"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def _empty(ax: Any, words: str) -> None:
    ax.text(0.5, 0.5, words, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _styled(fn: Any) -> Any:
    def wrapper(plan: Plan) -> str:
        import matplotlib

        with matplotlib.rc_context(cast(Any, STYLE)):
            out: str = fn(plan)
            return out

    wrapper.__doc__ = fn.__doc__
    wrapper.__name__ = fn.__name__
    return wrapper


@_styled
def horizon_plot(plan: Plan) -> str:
    """SVG: the horizon n_h of each subgoal through the run, its mean dashed (Fig. 5)."""
    fig, (ax,) = _figure(1.9)
    horizon = plan.summary.horizon
    n_max = int(plan.parameters.get("n_max", max(horizon, default=1)))
    if not horizon:
        _empty(ax, "no subgoal recorded")
    else:
        x = np.arange(len(horizon))
        ax.step(x, horizon, where="post", color=INK, lw=1.2, label="n_h")
        ax.axhline(float(np.mean(horizon)), color=INK, lw=0.8, ls="--", label="mean")
        ax.set_ylim(0.5, max(n_max, max(horizon)) + 0.5)
        ax.set_yticks(range(1, max(n_max, max(horizon)) + 1))
        ax.set_xlim(0, max(len(horizon) - 1, 1))
        ax.set_xlabel("subgoal")
        ax.set_ylabel("horizon n_h")
        ax.legend(loc="lower right", frameon=False, ncols=2)
    ax.set_title(f"Horizon length through the run (n_max = {n_max})", loc="left")
    return _svg(fig)


@_styled
def robustness_plot(plan: Plan) -> str:
    """SVG: RRT use, restarts and computation time over the run (Fig. 3 a–c)."""
    fig, axes = _figure(2.0, ncols=3)
    steps = plan.steps
    titles = ("(a) RRT used", "(b) steps that restarted", "(c) computation time")
    if not steps:
        for ax, title in zip(axes, titles, strict=True):
            _empty(ax, "no step yet")
            ax.set_title(title, loc="left")
        return _svg(fig)
    n = np.arange(1, len(steps) + 1)
    rrt = 100.0 * np.cumsum([s.used_rrt for s in steps]) / n
    restarted = 100.0 * np.cumsum([s.restarts > 0 for s in steps]) / n
    seconds = np.cumsum([sum(t.seconds for t in s.timings) for s in steps])
    scale, unit = (
        (3600.0, "h") if seconds[-1] > 7200 else (60.0, "min") if seconds[-1] > 120 else (1.0, "s")
    )
    series = (rrt, restarted, seconds / scale)
    labels = ("share of steps so far, %", "share of steps so far, %", f"bounds' time, {unit}")
    for ax, y, title, label in zip(axes, series, titles, labels, strict=True):
        ax.plot(n, y, color=INK, lw=1.2)
        ax.set_title(title, loc="left")
        ax.set_xlabel("parts placed")
        ax.set_ylabel(label)
        ax.set_xlim(1, max(len(steps), 2))
    axes[0].set_ylim(0, 100)
    axes[1].set_ylim(0, 100)
    axes[0].axhline(plan.summary.rrt_percent, color=REFERENCE, lw=0.8, ls="--")
    return _svg(fig)


@_styled
def bound_plot(plan: Plan) -> str:
    """SVG: wall time of each bound over the run (the time columns of Table III)."""
    fig, (ax,) = _figure(1.7)
    b = bound_seconds(plan)
    names = [k for k in ("stab", "pose", "seq", "full", "rrt") if k in b]
    if not names:
        _empty(ax, "no bound timed")
    else:
        values = [b[k] for k in names]
        y = np.arange(len(names))
        ax.barh(y, values, color=INK, height=0.6)
        ax.set_yticks(y, [f"P_{k}" for k in names])
        ax.invert_yaxis()
        ax.set_xlabel("wall time, s")
        for yi, v in zip(y, values, strict=True):
            ax.text(v, yi, f"  {v:.1f} s", va="center", fontsize=6.5)
        ax.set_xlim(0, max(values) * 1.18 or 1.0)
    ax.set_title("Time per bound", loc="left")
    return _svg(fig)


@_styled
def psi_plot(plan: Plan) -> str:
    """SVG: ψ of the partial structure after each step; steps needing support in red."""
    fig, (ax,) = _figure(1.9)
    pts = [(s.order + 1, s.psi) for s in plan.steps if s.psi is not None]
    if not pts:
        _empty(ax, "no ψ recorded")
    else:
        x, y = np.array(pts, dtype=float).T
        ax.plot(x, y, color=INK, lw=1.0, marker="o", ms=2.0)
        flagged = [
            (s.order + 1, s.psi) for s in plan.steps if s.needs_support and s.psi is not None
        ]
        if flagged:
            fx, fy = np.array(flagged, dtype=float).T
            ax.scatter(fx, fy, color=FLAG, s=12, zorder=3, label="needs support")
            ax.legend(loc="best", frameon=False)
        ax.set_xlabel("step")
        ax.set_ylabel("ψ after the step")
    psi = plan.parameters.get("stability", "neighbors")
    ax.set_title(f"Stability ψ_{psi} along the sequence (lower is more stable)", loc="left")
    return _svg(fig)
