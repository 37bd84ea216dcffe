"""Figures in the style of the paper's Figs. 1-7, from the comparison's traces."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auv_bench.evaluation import reference_response  # noqa: E402

DEG = np.pi / 180.0


def _save(fig, path: Path) -> None:
    """Lay out, write at the figures' resolution and close."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _legend_below(ax, ncol: int = 4) -> None:
    """The legend under the axes, where it cannot hide the data."""
    ax.legend(fontsize=7, ncol=ncol, loc="upper center", bbox_to_anchor=(0.5, -0.22), frameon=False)


def _axis_figure(
    traces: dict, scen: str, axis: int, label: str, path: Path, span: str = ""
) -> None:
    fig, ax = plt.subplots(figsize=(9, 4.2))
    first = None
    for (s, ctrl), tr in traces.items():
        if s != scen:
            continue
        ax.plot(tr.time_s, tr.attitude[:, axis] / DEG, lw=1.0, label=ctrl)
        first = tr
    if first is None:
        plt.close(fig)
        return
    ax.plot(first.time_s, first.command[:, axis] / DEG, "k:", lw=1.2, label="command")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{label} (deg)")
    ax.set_title(f"{scen}: vehicle {label}{span}")
    _legend_below(ax)
    ax.grid(alpha=0.3)
    _save(fig, path)


def _error_figure(traces: dict, scen: str, a_d, b_d, path: Path, span: str = "") -> None:
    fig, (ax_e, ax_f) = plt.subplots(2, 1, figsize=(9, 6.2), sharex=True)
    found = False
    for (s, ctrl), tr in traces.items():
        if s != scen:
            continue
        found = True
        x = np.concatenate([tr.attitude, tr.rates], axis=1)
        err = np.linalg.norm(x - reference_response(tr, a_d, b_d), axis=1)
        ax_e.plot(tr.time_s, err, lw=0.9, label=ctrl)
        if tr.f_hat is not None:
            ax_f.plot(tr.time_s, np.linalg.norm(tr.f_hat - tr.f_true, axis=1), lw=0.9, label=ctrl)
    if not found:
        plt.close(fig)
        return
    ax_e.set_ylabel("||x - x_r|| (rad, rad/s)")
    ax_e.set_title(f"{scen}: state error norm and function error norm{span}")
    ax_e.legend(fontsize=7, ncol=3, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax_f.set_ylabel("||f_hat - f|| (rad of fin)")
    ax_f.set_xlabel("time (s)")
    if ax_f.get_legend_handles_labels()[0]:  # only controllers that estimate f draw here
        ax_f.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    for ax in (ax_e, ax_f):
        ax.grid(alpha=0.3)
    _save(fig, path)


def _event_figure(traces: dict, scen: str, a_d, b_d, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(9, 3.6))
    found = False
    for (s, ctrl), tr in traces.items():
        if s != scen:
            continue
        events = np.flatnonzero(np.abs(np.diff(tr.buoyancy)) > 1e-12) + 1
        if events.size == 0:
            continue
        found = True
        k0 = events[0]
        t = tr.time_s - tr.time_s[k0]
        window = (t > -60) & (t < 200)
        dev = (tr.attitude[:, 1] - reference_response(tr, a_d, b_d)[:, 1]) / DEG
        ax.plot(t[window], dev[window], lw=1.0, label=ctrl)
    if not found:
        plt.close(fig)
        return
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time after the buoyancy change (s)")
    ax.set_ylabel("pitch - reference model (deg)")
    ax.set_title(f"{scen}: before and after the buoyancy change")
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    _save(fig, path)


def _centers_figure(sweep: list[dict], path: Path) -> None:
    if not sweep:
        return
    n = [row["n_centers"] for row in sweep]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(n, [row["mean_error_norm_ref"] for row in sweep], "o-", label="average ||e||")
    ax.plot(n, [row["mean_function_error"] for row in sweep], "s-", label="average ||f_hat - f||")
    ax.set_xscale("log")
    ax.set_xlabel("number of kernel centres N")
    ax.set_ylabel("error norm")
    ax.set_title("paper-exp1: error against the number of centres (Fig. 1)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)


def learning_curves(agents: Path, path: Path, names: dict[str, str]) -> bool:
    """Every shipped agent's periodic evaluation return (held-out ``random`` seeds, the env's
    own reward) against env steps: mean over training seeds and the min-max band.

    :param agents: the agents folder (``<agents>/<folder>/metadata.json``)
    :param names: table name -> folder
    :returns: False when no agent has evaluation histories
    """
    import json

    fig, ax = plt.subplots(figsize=(8, 4.4))
    drawn = False
    for label, folder in names.items():
        meta_path = Path(agents) / folder / "metadata.json"
        if not meta_path.is_file():
            continue
        seeds = json.loads(meta_path.read_text()).get("training_seeds", [])
        histories = [s["eval_history"] for s in seeds if s.get("eval_history")]
        if not histories:
            continue
        grid = np.array(sorted({r["timesteps"] for h in histories for r in h}), dtype=float)
        curves = np.array(
            [
                np.interp(
                    grid, [r["timesteps"] for r in h], [r["mean_reward"] for r in h], right=np.nan
                )
                for h in histories
            ]
        )
        mean = np.nanmean(curves, axis=0)
        line = ax.plot(grid, mean, lw=1.4, label=f"{label} ({len(histories)} seeds)")[0]
        ax.fill_between(
            grid,
            np.nanmin(curves, axis=0),
            np.nanmax(curves, axis=0),
            color=line.get_color(),
            alpha=0.2,
            lw=0,
        )
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return (200 s episodes)")
    ax.set_title("Learning curves on held-out random episodes: mean and min-max over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    _save(fig, path)
    return True


def make_figures(
    traces: dict, sweep: list[dict], a_d, b_d, out: Path, span_s: float | None = None
) -> None:
    """Write fig_pitch_*, fig_yaw_*, fig_errors_*, fig_event_* and fig_centers.png into ``out``.

    :param span_s: the episodes' length when shortened (``--quick``), said in the titles
    """
    out = Path(out)
    span = f" (first {span_s:.0f} s only)" if span_s else ""
    for scen in ("paper-exp1", "paper-exp2"):
        _axis_figure(traces, scen, 1, "pitch", out / f"fig_pitch_{scen}.png", span)
        _axis_figure(traces, scen, 2, "yaw", out / f"fig_yaw_{scen}.png", span)
        _error_figure(traces, scen, a_d, b_d, out / f"fig_errors_{scen}.png", span)
    _event_figure(traces, "paper-exp2", a_d, b_d, out / "fig_event_paper-exp2.png")
    _centers_figure(sweep, out / "fig_centers.png")


def profile_figure(summary: dict, path: Path) -> bool:
    """The performance profile of the benchmark score: for each controller, the fraction of its
    test episodes (every scenario weighted alike) that score above tau, with its 95 % band."""
    profile = summary.get("profile") or {}
    if not profile:
        return False
    fig, ax = plt.subplots(figsize=(8, 4.4))
    for ctrl, prof in profile.items():
        taus = np.asarray(prof["taus"])
        line = ax.plot(taus, prof["fraction"], lw=1.4, label=ctrl)[0]
        ax.fill_between(taus, prof["low"], prof["high"], color=line.get_color(), alpha=0.18, lw=0)
    ax.set_xlabel("benchmark score tau (0 = fixed gain, 1 = ideal)")
    ax.set_ylabel("fraction of episodes with score > tau")
    ax.set_title("Performance profile over the test scenarios (95 % bootstrap bands)")
    ax.set_xlim(-0.5, 1.0)
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    _save(fig, path)
    return True


def scores_figure(summary: dict, path: Path) -> bool:
    """Mean benchmark score per test scenario and controller with its 95 % interval."""
    from auv_bench.protocol import TEST_SCENARIOS

    per = summary.get("per_scenario") or {}
    scenarios = [s for s in TEST_SCENARIOS if s in per]
    if not scenarios:
        return False
    controllers = list(dict.fromkeys(c for s in scenarios for c in per[s]))
    fig, ax = plt.subplots(figsize=(10, 4.4))
    width = 0.8 / max(1, len(controllers))
    x = np.arange(len(scenarios))
    for k, ctrl in enumerate(controllers):
        cells = [per[s].get(ctrl, {}).get("score") for s in scenarios]
        mean = np.array([c["mean"] if c and c["mean"] is not None else np.nan for c in cells])
        low = np.array([c["low"] if c and c["low"] is not None else np.nan for c in cells])
        high = np.array([c["high"] if c and c["high"] is not None else np.nan for c in cells])
        ax.bar(x + (k - (len(controllers) - 1) / 2) * width, mean, width, label=ctrl,
               yerr=[mean - low, high - mean], capsize=2, error_kw={"lw": 0.8})  # fmt: skip
    ax.set_xticks(x, scenarios)
    ax.set_ylabel("mean score (0 = fixed gain, 1 = ideal)")
    ax.set_title("Benchmark score per test scenario (95 % bootstrap intervals)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    _save(fig, path)
    return True


def search_curve_figure(report: dict, path: Path) -> bool:
    """A search's best score so far (``scripts/search.py``) against the finished trials and
    against the finished trials' cumulative CPU hours, with each trial's own score (hollow: a
    trial the scheduler stopped early, scored at that point) and the score of the first trial
    to start (the zoo file's own setting, ``first_points_scores``); False (no figure) when the
    report does not record the order in which its trials finished.

    Scores below -1.2 (a setting the controller refuses scores -10; failing every episode
    scores about -1) are drawn on the lower edge."""
    from matplotlib.ticker import MaxNLocator

    curve = report.get("curve")
    if not curve:
        return False
    status = {t["trial_id"]: t["status"] for t in report["trials"]}
    early = np.array([status[r["trial_id"]] == "stopped by ASHA" for r in curve])
    score = np.array([r["score"] for r in curve], dtype=float)
    best = np.array([r["best_score"] for r in curve], dtype=float)
    low = max(score.min(), -1.2)
    low -= 0.05 * max(best[-1] - low, 0.02)
    shown = np.maximum(score, low)
    # the zoo file's own setting, the first trial to start (under ASHA often not the first to
    # finish); a report without first_points_scores: the first trial to finish
    started = report.get("first_points_scores") or []
    first, first_label = (
        (float(started[0]["score"]), "the file's setting (the first trial)")
        if started
        else (score[0], "first trial")
    )
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    x_axes = (
        (np.array([r["finished"] for r in curve]), "finished trials"),
        (np.array([r["cumulative_trial_cpu_s"] for r in curve]) / 3600, "trial CPU hours"),
    )
    for ax, (x, label) in zip(axes, x_axes, strict=True):
        ax.plot(x[~early], shown[~early], "o", ms=4, color="0.45", label="trial's final score")
        if early.any():
            ax.plot(x[early], shown[early], "o", ms=4, mfc="none", color="0.45",
                    label="score when ASHA stopped it")  # fmt: skip
        ax.step(x, best, where="post", color="C0", lw=1.6, label="best so far")
        ax.axhline(first, color="C1", ls="--", lw=0.9, label=first_label)
        ax.set_xlabel(label)
        ax.set_ylim(low, best[-1] + 0.05 * (best[-1] - low))
        ax.grid(alpha=0.3)
    axes[0].xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0].set_ylabel("tuning score (0 = fixed gain, 1 = ideal)")
    rule = report.get("stopping_rule", {}).get("stopped_by", "")
    fig.suptitle(f"{report['target']} search: best tuning score so far ({rule})", fontsize=9)
    _legend_below(axes[0], ncol=2)
    _save(fig, path)
    return True
