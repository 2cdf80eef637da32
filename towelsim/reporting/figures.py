"""Figures of a reproduction (matplotlib, headless Agg backend).

* :func:`grasp_pictures` — one try's grasp: the cloud with wrinkles and grasp (Figure 9 b/e
  style) and the grasp on the depth image (Figure 9 c/f, 13 b/f); drawn by
  ``towelsim.planners.viz``, where the runs that keep such pictures take it from.
* :func:`gn_distribution` — the share of tries with GN = 0, 1, 2 per table, beside the paper's.
* :func:`success_per_experiment` — each experiment's success rate with its Wilson interval,
  beside the paper's.
* :func:`gallery` — successes and failures side by side, from the kept grasp pictures.
* :func:`comparison` — ``towelsim compare``: each planner's GN shares and success rate, and
  every pairwise difference (paired by pile) with its interval against zero.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from towelsim.planners.viz import grasp_pictures  # noqa: F401  (drawn where the planners are)
from towelsim.reporting.stats import wilson

SIM_COLOUR, PAPER_COLOUR = "tab:blue", "tab:grey"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def gn_distribution(sim: dict, paper: dict, path: Path) -> Path:
    """``sim`` and ``paper``: table label -> (gn0, gn1, gn2) counts."""
    plt = _pyplot()
    labels = list(sim)
    fig, axes = _grid(plt, len(labels), 3.2, 3.0)
    x = np.arange(3)
    for ax, label in zip(axes, labels, strict=False):
        for offset, counts, colour, name in (
            (-0.2, sim[label], SIM_COLOUR, "towelsim"),
            (0.2, paper.get(label), PAPER_COLOUR, "paper"),
        ):
            if counts is None or sum(counts) == 0:
                continue
            ax.bar(x + offset, np.asarray(counts) / sum(counts), 0.4, color=colour, label=name)
        ax.set_xticks(x, ["GN=0", "GN=1", "GN=2"])
        ax.set_ylim(0, 1)
        ax.set_title(label)
    axes[0].set_ylabel("share of tries")
    axes[0].legend(fontsize=8)
    return _save(plt, fig, path)


def success_per_experiment(sim: dict, paper: dict, path: Path) -> Path:
    """``sim`` and ``paper``: table label -> list of (successes, tries) per experiment."""
    plt = _pyplot()
    labels = list(sim)
    fig, axes = _grid(plt, len(labels), 3.6, 3.0)
    for ax, label in zip(axes, labels, strict=False):
        _rates(ax, paper.get(label, []), PAPER_COLOUR, "paper", -0.15)
        _rates(ax, sim[label], SIM_COLOUR, "towelsim", 0.15)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("experiment")
        ax.set_title(label)
    axes[0].set_ylabel("success rate (GN = 1)")
    axes[0].legend(fontsize=8)
    return _save(plt, fig, path)


def _grid(plt, panels: int, width: float, height: float, columns: int = 3):
    """Panels in rows of ``columns``; unused axes hidden; returns (figure, flat axes)."""
    cols = min(columns, max(panels, 1))
    rows = -(-max(panels, 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[panels:]:
        ax.axis("off")
    return fig, flat


def _rates(ax, rows, colour: str, name: str, offset: float) -> None:
    """One point per experiment with tries, at its own experiment number (an experiment
    without tries, e.g. one that failed, leaves a gap rather than renumbering the rest)."""
    numbered = [(k + 1, s, n) for k, (s, n) in enumerate(rows) if n > 0]
    if not numbered:
        return
    cis = [wilson(s, n) for _, s, n in numbered]
    x = np.array([k for k, _, _ in numbered], dtype=float) + offset
    y = np.array([c.estimate for c in cis])
    err = np.array([[c.estimate - c.low for c in cis], [c.high - c.estimate for c in cis]])
    err = np.maximum(err, 0.0)
    ax.errorbar(x, y, yerr=err, fmt="o", color=colour, ms=4, capsize=2, label=name)


def gallery(entries: list[dict], run_dir: Path, path: Path, per_outcome: int = 3) -> Path | None:
    """Up to ``per_outcome`` successes and failures, each as cloud + image panels, spread
    over the entries' groups (``entry["group"]``: the table or the planner).

    Entries whose pictures are gone are left out; if that leaves none and ``path`` exists,
    it is kept as it is: a packed run (``towelsim.runs.runfiles``) keeps the sheet, not the
    pictures it was drawn from."""
    present = [e for e in entries if _has_pictures(e, run_dir)]
    if entries and not present and Path(path).exists():
        return Path(path)
    entries = present
    chosen = _spread(entries, "success", per_outcome) + _spread(entries, "failure", per_outcome)
    if not chosen:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(len(chosen), 2, figsize=(8, 3.3 * len(chosen)), squeeze=False)
    for row, entry in zip(axes, chosen, strict=True):
        for ax, key in zip(row, ("cloud_png", "image_png"), strict=True):
            ax.imshow(plt.imread(Path(run_dir) / entry[key]))
            ax.axis("off")
        row[0].set_title(_caption(entry), fontsize=9, loc="left")
    return _save(plt, fig, path)


def _spread(entries: list[dict], outcome: str, count: int) -> list[dict]:
    """Up to ``count`` entries of ``outcome``, taken in turn from each ``group`` (a table,
    a planner) in the order the groups first appear, so that every group is shown before
    any shows twice; entries without a group form one."""
    groups: dict = {}
    for e in entries:
        if e["outcome"] == outcome:
            groups.setdefault(e.get("group"), []).append(e)
    chosen, queues = [], [list(v) for v in groups.values()]
    while len(chosen) < count and any(queues):
        for queue in queues:
            if queue and len(chosen) < count:
                chosen.append(queue.pop(0))
    return chosen


def _has_pictures(entry: dict, run_dir: Path) -> bool:
    return all((Path(run_dir) / entry[key]).is_file() for key in ("cloud_png", "image_png"))


def comparison(data: dict, path: Path) -> Path:
    """``data``: what ``towelsim compare`` writes to ``compare.json``."""
    plt = _pyplot()
    rows, pairs = data["planners"], data["differences"]
    height = 0.45 * max(len(rows), len(pairs)) + 2.0
    fig, axes = plt.subplots(1, 3, figsize=(15, height), width_ratios=(1, 0.8, 0.8))
    y = np.arange(len(rows))[::-1]
    names = [f"{r['planner']} ({r['tries']})" for r in rows]
    left = np.zeros(len(rows))
    for k, colour in enumerate(("tab:red", "tab:green", "tab:orange")):
        shares = np.array([(r["gn_shares"][k] or 0.0) for r in rows])
        axes[0].barh(y, shares, left=left, color=colour, label=f"GN = {k}" + "+" * (k == 2))
        left += shares
    axes[0].set_yticks(y, names)
    axes[0].set_xlim(0, 1)
    axes[0].set_xlabel("share of tries (tries in brackets)")
    axes[0].legend(fontsize=8, ncol=3, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    for yy, r in zip(y, rows, strict=True):
        _interval(axes[1], yy, r["success"], SIM_COLOUR)
    axes[1].set_yticks(y, [])
    axes[1].set_ylim(axes[0].get_ylim())
    axes[1].set_xlim(-0.02, 1.02)
    axes[1].set_xlabel("success rate (GN = 1), Wilson 95 %")
    yp = np.arange(len(pairs))[::-1]
    for yy, pair in zip(yp, pairs, strict=True):
        _interval(axes[2], yy, pair["paired_by_pile"], "black")
    axes[2].axvline(0.0, color="grey", lw=0.8)
    bounds = [abs(v) for p in pairs for v in p["paired_by_pile"].values() if v is not None]
    reach = max([0.05, *bounds]) * 1.15
    axes[2].set_xlim(-reach, reach)
    axes[2].set_ylim(-0.6, len(pairs) - 0.4)
    axes[2].set_yticks(yp, [f"{p['b']} − {p['a']}" for p in pairs])
    axes[2].yaxis.tick_right()
    axes[2].set_xlabel("difference in success (paired by pile), 95 %")
    cfg = data["config"]
    fig.suptitle(
        f"{cfg['towels']} {cfg['towel']} towels on the {cfg['scene']}, piles of "
        f"{cfg['tries_per_pile']} tries, physics {cfg['physics']}",
        fontsize=10,
    )
    return _save(plt, fig, path)


def _interval(ax, y: float, interval: dict, colour: str) -> None:
    """A dot with its error bar; a dot alone where there is no interval (None)."""
    e, lo, hi = interval["estimate"], interval["low"], interval["high"]
    if e is None:
        return
    err = None if lo is None else [[max(e - lo, 0.0)], [max(hi - e, 0.0)]]
    ax.errorbar([e], [y], xerr=err, fmt="o", color=colour, ms=5, capsize=3)


def _caption(entry: dict) -> str:
    outcome = "success" if entry["outcome"] == "success" else f"failure: {entry['failure']}"
    return f"{entry['label']} try {entry['try_index'] + 1}: GN = {entry['gn']} ({outcome})"


def _save(plt, fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
