"""PNG figures in the style of the paper: bars with SE error bars, trust over sites, the agent's ŵ.

matplotlib is imported lazily with the Agg backend, so importing ``trustgame.analysis`` stays cheap
and works without a display.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from trustgame.analysis.measures import MEASURE_BY_KEY, STRATEGY_LABELS, trust_by_site
from trustgame.analysis.report import fmt_test
from trustgame.analysis.study_analysis import MeasureOutcome

COLORS: dict[str, str] = {"non_learner": "#4c72b0", "non_adaptive_learner": "#dd8452", "adaptive_learner": "#55a868"}
LINESTYLES: dict[str, str] = {"non_adaptive_learner": "--"}
"""NAL dashed so that NL stays visible where the two coincide (both keep ŵ at the prior mean)."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else ""


def bar_chart(outcome: MeasureOutcome, path: Path) -> Path | None:
    """Mean ± SE per strategy, with brackets over Bonferroni-significant pairs; None if not analysed."""
    r = outcome.result
    if r is None:
        return None
    plt = _pyplot()
    m = MEASURE_BY_KEY.get(outcome.measure)
    fig, ax = plt.subplots(figsize=(4.2, 3.6), dpi=120)
    xs = list(range(len(r.levels)))
    ax.bar(xs, r.means, yerr=r.ses, capsize=6, color=[COLORS.get(lv, "#888888") for lv in r.levels],
           edgecolor="black", linewidth=0.6)
    ax.set_xticks(xs, [STRATEGY_LABELS.get(lv, lv) for lv in r.levels])
    ax.set_ylabel(f"{m.label} ({m.unit})" if m else outcome.measure, fontsize=9)
    top = max(mu + se for mu, se in zip(r.means, r.ses))
    step = 0.08 * (top if top > 0 else 1.0)
    y = top + step
    index = {lv: i for i, lv in enumerate(r.levels)}
    for t in r.posthoc:
        if t.p_bonf < 0.05:
            i, j = index[t.a], index[t.b]
            ax.plot([i, i, j, j], [y, y + step / 3, y + step / 3, y], color="black", linewidth=0.8)
            ax.text((i + j) / 2, y + step / 3, _stars(t.p_bonf), ha="center", va="bottom")
            y += step
    ax.set_ylim(0, y + step)
    ax.set_title(fmt_test(r), fontsize=9)
    ax.spines[["top", "right"]].set_visible(False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def trajectory_chart(trials: pd.DataFrame, column: str, scale: float, ylabel: str, title: str,
                     path: Path, strategies: Sequence[str]) -> Path | None:
    """Mean over participants per site and strategy with a ±1 SE band; None if there is no data."""
    if trials.empty or column not in trials.columns:
        return None
    summary = trust_by_site(trials, column, scale)
    if summary["mean"].isna().all():
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=120)
    for s in strategies:
        d = summary[summary["strategy"] == s].sort_values("site")
        if d.empty:
            continue
        color = COLORS.get(s, None)
        lab = f"{STRATEGY_LABELS.get(s, s)} (n = {int(d['n'].max())})"
        ax.plot(d["site"], d["mean"], color=color, label=lab, linewidth=1.6, linestyle=LINESTYLES.get(s, "-"))
        se = d["se"].fillna(0.0)
        ax.fill_between(d["site"], d["mean"] - se, d["mean"] + se, color=color, alpha=0.2, linewidth=0)
    ax.set_xlabel("Site")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1)
    ax.set_title(title, fontsize=10)
    ax.legend(frameon=False, fontsize=8)
    ax.spines[["top", "right"]].set_visible(False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_figures(outcomes: Mapping[str, MeasureOutcome], trials: pd.DataFrame, out_dir: Path,
                  strategies: Sequence[str]) -> list[tuple[str, str]]:
    """All figures of the report; returns (caption, file name) of those written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[tuple[str, str]] = []
    for key, outcome in outcomes.items():
        name = f"bar_{key}.png"
        if bar_chart(outcome, out_dir / name):
            m = MEASURE_BY_KEY.get(key)
            written.append((f"{m.label if m else key} by strategy (mean ± SE)", name))
    if trajectory_chart(trials, "trust_after", 100.0, "Trust (0–1)", "Trust after each site (mean ± SE)",
                        out_dir / "trust_over_sites.png", strategies):
        written.append(("Trust rating after each site by strategy (mean ± SE band)", "trust_over_sites.png"))
    if trajectory_chart(trials, "agent_wh_mean", 1.0, r"Agent's estimate $\hat{w}_h$", r"Agent's $\hat{w}_h$ over sites (mean ± SE)",
                        out_dir / "agent_wh_over_sites.png", strategies):
        written.append(("Agent's estimate of the participant's health weight ŵ_h after each site", "agent_wh_over_sites.png"))
    return written
