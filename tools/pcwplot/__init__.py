"""pcwplot: what the project's figures share (the demo's, the sweep's, `pcwtool plot`).

Rules every figure keeps (GUIDE.md, issue 14): runs told apart by line style as well as colour
(an overlapping pair stays visible: a wide pale solid line under a thin dashed one), errors that
span decades on a log axis, a curve that stops where its run aborted (marked, not dropped to 0),
both axes labelled with their unit, legends outside the data. `check_figure` tests the last three
mechanically (tests/python/test_figures.py runs it on every figure).

Imported by pcwsim and by pcwtool: it depends on matplotlib and numpy only.
"""
from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Sequence

import numpy as np

# Tableau colours, in matplotlib's order, and dash patterns that survive grey print.
COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
          "tab:pink", "tab:gray", "tab:olive", "tab:cyan")
DASHES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
# Four wheels (or joints of one kind): colour and dash both per wheel.
WHEEL_STYLES = tuple({"color": c, "ls": d} for c, d in zip(COLORS, DASHES[:4]))
UNIT = re.compile(r"\[[^\]]+\]")


def run_styles(names: Sequence[str]) -> dict[str, dict]:
    """One style per run: colour and dash pattern change from run to run, and the line width
    goes down from the first run (3 pt, pale) to the last (1 pt, on top), so runs that coincide
    show as nested lines instead of hiding each other."""
    n = len(names)
    out = {}
    for k, (name, c, d) in enumerate(zip(names, itertools.cycle(COLORS), itertools.cycle(DASHES))):
        frac = k / (n - 1) if n > 1 else 1.0
        out[name] = {"color": c, "ls": d, "lw": 3.0 - 2.0 * frac, "alpha": 0.5 + 0.5 * frac,
                     "zorder": 2 + k}
    return out


def paired_styles(pairs: Sequence[tuple[str, str]]) -> dict[str, dict]:
    """Styles for runs that are expected to overlap in pairs (e.g. MTN-1 and MIF-1): a pair shares
    a colour; the first is a wide pale solid line, the second a thin dashed one drawn on top, so
    where they coincide both still show."""
    out = {}
    for (a, b), colour in zip(pairs, itertools.cycle(COLORS)):
        out[a] = {"color": colour, "ls": "-", "lw": 3.0, "alpha": 0.45, "zorder": 2}
        out[b] = {"color": colour, "ls": (0, (4, 2)), "lw": 1.2, "zorder": 3}
    return out


def until(t: np.ndarray, t_stop: float | None) -> np.ndarray:
    """Mask of the samples up to t_stop (all when None): a run that aborted is drawn to its abort,
    not through what the recorder saw after it (a reset reference, zero torques)."""
    t = np.asarray(t, dtype=float)
    if t_stop is None or not np.isfinite(t_stop):
        return np.ones(t.shape, dtype=bool)
    return t <= t_stop + 1e-9


def mark_abort(ax, x: float, y: float, color=None, label: str | None = "aborted") -> None:
    """An x where a run aborted, on its curve's last point."""
    ax.plot([x], [y], marker="x", ms=8, mew=2, ls="none", color=color or "k", zorder=5,
            label=label)


def legend_outside(ax, where: str = "right", **kw):
    """The legend next to the axes (right) or above them (top), never over the data."""
    kw.setdefault("fontsize", 8)
    if where == "right":
        return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)
    if where == "top":
        return ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), borderaxespad=0.0, **kw)
    raise ValueError(where)


def figure_legend(fig, axes_or_handles, where: str = "lower", **kw):
    """One legend for the whole figure, below the axes (or above: where="upper"; under a
    suptitle that collides), constrained layout makes room for it.
    The entries: the labelled artists of the given axes, each label once."""
    kw.setdefault("fontsize", 8)
    handles, labels = [], []
    for ax in np.atleast_1d(axes_or_handles).ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    kw.setdefault("ncol", min(len(labels), 6) or 1)
    return fig.legend(handles, labels, loc=f"outside {where} center", **kw)


# ---- the checks -------------------------------------------------------------------------------

def _is_colorbar(ax) -> bool:
    return hasattr(ax, "_colorbar") or ax.get_label() == "<colorbar>"


def _has_data(ax) -> bool:
    return any(len(np.atleast_1d(line.get_xdata())) for line in ax.lines) or bool(ax.collections) \
        or bool(ax.patches)


def _categorical(labels) -> bool:
    """Tick labels that are names (joints, outcomes), not numbers."""
    texts = [t.get_text() for t in labels if t.get_text()]
    if not texts:
        return False
    number = re.compile(r"^[\u2212\-+]?[\d.,]+(e[\u2212\-+]?\d+)?$|^\$.*\$$")
    return not all(number.match(t) for t in texts)


def _line_points(line) -> np.ndarray:
    """Display coordinates along a drawn line, its segments sampled every ~2 px."""
    xy = np.asarray(line.get_xydata(), dtype=float)
    no_line = line.get_linestyle() in ("None", "none", "", " ")
    no_marker = line.get_marker() in ("None", "none", "", " ", None)
    if xy.ndim != 2 or len(xy) == 0 or (no_line and no_marker):
        return np.empty((0, 2))
    pts = line.get_transform().transform(xy)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 2 or no_line:
        return pts
    seg = np.diff(pts, axis=0)
    n = np.clip(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / 2.0), 1, 400).astype(int)
    starts = np.repeat(pts[:-1], n, axis=0)
    steps = np.repeat(seg / n[:, None], n, axis=0)
    k = np.concatenate([np.arange(m) for m in n])[:, None]
    return np.vstack([starts + k * steps, pts[-1:]])


def _collection_points(coll) -> np.ndarray:
    """Display coordinates of a scatter's markers (other collections: bands, meshes, skipped)."""
    from matplotlib.collections import PathCollection

    if not isinstance(coll, PathCollection):
        return np.empty((0, 2))
    offs = np.asarray(coll.get_offsets(), dtype=float)
    if offs.size == 0:
        return np.empty((0, 2))
    pts = coll.get_offset_transform().transform(offs)
    return pts[np.isfinite(pts).all(axis=1)]


def legend_overlaps(fig) -> list[str]:
    """Legends that cover a visible data point of any axes (lines, markers, scatter)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None]
    legends += [(None, leg) for leg in fig.legends]
    problems = []
    for owner, leg in legends:
        box = leg.get_window_extent(renderer).padded(-1.0)
        for ax in fig.axes:
            clip = ax.bbox
            pts = [_line_points(line) for line in ax.lines if line.get_visible()]
            pts += [_collection_points(c) for c in ax.collections if c.get_visible()]
            pts = np.vstack(pts) if pts else np.empty((0, 2))
            if not len(pts):
                continue
            seen = ((pts[:, 0] >= clip.x0) & (pts[:, 0] <= clip.x1)
                    & (pts[:, 1] >= clip.y0) & (pts[:, 1] <= clip.y1))
            inside = seen & (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) \
                & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)
            if inside.any():
                where = "figure legend" if owner is None else f"legend of '{owner.get_title()}'"
                problems.append(f"{where} covers {int(inside.sum())} data points of axes "
                                f"'{ax.get_title() or ax.get_ylabel()}'")
    return problems


def unlabelled_axes(fig) -> list[str]:
    """Axes with data whose x or y axis has no label with a unit in brackets ("[mm]", "[-]").
    A shared x axis may carry its label on one of its siblings only (the bottom row); an axis of
    named ticks (joints, outcomes) needs a label, not a unit."""
    problems = []
    for ax in fig.axes:
        if _is_colorbar(ax) or not ax.get_visible() or not _has_data(ax):
            continue
        name = ax.get_title() or ax.get_ylabel() or repr(ax)
        for axis, get_label, ticks in (("x", ax.get_xlabel, ax.get_xticklabels),
                                       ("y", ax.get_ylabel, ax.get_yticklabels)):
            label = get_label()
            if axis == "x" and not label:
                siblings = ax.get_shared_x_axes().get_siblings(ax)
                label = next((s.get_xlabel() for s in siblings if s.get_xlabel()), "")
            if not label:
                problems.append(f"axes '{name}': no {axis} label")
            elif not UNIT.search(label) and not _categorical(ticks()):
                problems.append(f"axes '{name}': {axis} label {label!r} has no unit in brackets")
    return problems


def check_figure(fig) -> list[str]:
    """Everything check-able about a figure: [] when it keeps the rules."""
    return unlabelled_axes(fig) + legend_overlaps(fig)


def lines_labelled(fig, label: str) -> list:
    """Every line of the figure with this legend label (for tests)."""
    return [ln for ax in fig.axes for ln in ax.lines if ln.get_label() == label]


def finite_max(values: Iterable[float], default: float = 1.0) -> float:
    vals = [v for v in values if np.isfinite(v)]
    return max(vals) if vals else default
