"""From the rows of a run to the score, the statistics, the tables and the summary.

* **Score.** Each row gets ``score`` (:func:`auv_bench.protocol.normalised_score`) from the
  fixed-gain row of the same (scenario, episode seed): of this run, or of the committed
  reference rows when only a user's controller was run.
* **Statistics** (:mod:`auv_bench.stats`). Per scenario and controller, every metric's mean with
  a 95 % two-level bootstrap interval over training seeds and episodes; over the test scenarios,
  the IQM and the mean of the score with a stratified bootstrap (runs are training seeds, the
  same agent in every scenario); the probability that each RL agent improves on each MRAC; the
  performance profile. The reproduction rows (the exact paper schedules, deterministic) are
  reported apart and never enter an interval.
* **Failures are counted where they happen:** terminated episodes "k/n" per cell, and the
  buoyancy-event recovery as "recovered k/n" next to the mean time of those that did.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_bench import stats
from auv_bench.controllers import MODEL_BASED, RL_AGENTS, SCORE_REFERENCE
from auv_bench.protocol import (
    FIN_RATE_LIMIT_DPS,
    REPRODUCTION_SCENARIOS,
    SUITE,
    TEST_SCENARIOS,
    TUNING_EPISODES,
    normalised_score,
    reward_upper_bound_per_step,
)

__all__ = [
    "add_scores",
    "read_rows",
    "summarise",
    "write_csv",
    "write_tables",
    "TABLE_METRICS",
]

#: (metric, label, unit, digits, higher is better): every metric of the tables, in order
TABLE_METRICS: tuple[tuple[str, str, str, int, bool], ...] = (
    ("score", "score", "0 = fixed gain, 1 = ideal", 3, True),
    ("episode_return", "env return", "", 0, True),
    ("mean_error_norm_ref", "‖e‖ vs ref. model", "rad, rad/s", 4, False),
    ("mean_error_norm_cmd", "‖attitude − command‖", "°", 2, False),
    ("rms_roll_deg", "RMS roll error", "°", 2, False),
    ("rms_pitch_deg", "RMS pitch error", "°", 2, False),
    ("rms_yaw_deg", "RMS yaw error", "°", 2, False),
    ("overshoot_pitch_pct", "pitch overshoot", "%", 1, False),
    ("overshoot_yaw_pct", "yaw overshoot", "%", 1, False),
    ("settling_pitch_s", "pitch settling (5 %)", "s", 1, False),
    ("settling_yaw_s", "yaw settling (5 %)", "s", 1, False),
    ("event_peak_pitch_dev_deg", "event peak pitch dev.", "°", 2, False),
    ("event_recovery_s", "event recovery", "s", 1, False),
    ("rms_fin_deg", "RMS fin", "°", 2, False),
    ("mean_fin_rate_dps", "fin rate", "°/s", 1, False),
    ("saturated_fraction", "saturated", "fraction", 3, False),
    ("mean_function_error", "‖f̂ − f‖", "rad", 4, False),
    ("compute_us_per_step", "compute per step", "µs", 0, False),
)


# ------------------------------------------------------------------ rows
def read_rows(
    path: str | Path, text: Sequence[str] = ("scenario", "controller")
) -> list[dict[str, Any]]:
    """Rows of a metrics.csv (or of a robustness.csv, with ``text=("stressor", "controller")``):
    the ``text`` columns as strings, ``seed`` and ``training_seed`` as int (or ""), the rest as
    numbers (NaN where empty): an integer as written (``4000``) back as an int, so that rows
    read and written again (``--keep-rows``) keep their columns' form, anything else a float."""
    rows = []
    with open(path, newline="", encoding="utf-8") as handle:
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = {}
            for key, value in raw.items():
                if key in text:
                    row[key] = value
                elif key in ("seed", "training_seed"):
                    row[key] = int(value) if value not in ("", None) else ""
                elif value in ("", None):
                    row[key] = float("nan")
                else:
                    row[key] = int(value) if value.lstrip("-").isdigit() else float(value)
            rows.append(row)
    return rows


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """One row per episode run, in the order given."""
    fields = list(rows[0])
    for row in rows:
        fields += [k for k in row if k not in fields]
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)


def add_scores(rows: list[dict[str, Any]], references: Iterable[dict[str, Any]] = ()) -> None:
    """Set every row's ``reference_return`` and ``score`` in place, from the fixed-gain row of
    the same (scenario, seed) among ``rows`` or else ``references``.

    :raises ValueError: a row whose episode has no fixed-gain return anywhere
    """
    score_against_reference(
        rows,
        [r for r in (*references, *rows) if r["controller"] == SCORE_REFERENCE],
        key=lambda r: (r["scenario"], int(r["seed"])),
        missing=lambda k: (
            f"no {SCORE_REFERENCE} return for scenario {k[0]!r}, seed {k[1]}: run "
            f"{SCORE_REFERENCE!r} too, or add rows to the reference results it can read"
        ),
    )


def score_against_reference(
    rows: list[dict[str, Any]],
    reference_rows: Iterable[dict[str, Any]],
    key: Callable[[dict[str, Any]], Any],
    missing: Callable[[Any], str],
) -> None:
    """Set ``reference_return`` and ``score`` (:func:`~auv_bench.protocol.normalised_score`)
    of every row in place, the reference being the return of the reference row with the same
    ``key(row)`` (a later reference row of a key wins).

    :raises ValueError: ``missing(key)``, for a row whose key no reference row has
    """
    ref = {key(r): float(r["episode_return"]) for r in reference_rows}
    upper = reward_upper_bound_per_step()
    for row in rows:
        k = key(row)
        if k not in ref:
            raise ValueError(missing(k))
        row["reference_return"] = ref[k]
        row["score"] = normalised_score(
            float(row["episode_return"]), ref[k], int(row["full_steps"]), upper
        )


def _matrix(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    """(runs, episodes) of ``metric``: runs = training seeds in order, episodes = seeds."""
    runs = sorted({r["training_seed"] for r in rows}, key=lambda s: (s == "", s))
    seeds = sorted({int(r["seed"]) for r in rows})
    index = {(r["training_seed"], int(r["seed"])): float(r[metric]) for r in rows}
    return np.array([[index.get((run, s), np.nan) for s in seeds] for run in runs])


def _groups(rows: Iterable[dict[str, Any]]) -> dict[str, dict[str, list[dict[str, Any]]]]:
    out: dict[str, dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        out[row["scenario"]][row["controller"]].append(row)
    return out


def _cell(rows: list[dict[str, Any]], metric: str, n_boot: int) -> dict[str, Any]:
    """A metric's mean and 95 % interval over the finite episodes of a group (an episode with a
    NaN metric, e.g. no command step or no event, is left out and counted)."""
    x = _matrix(rows, metric)
    finite = np.isfinite(x)
    n_total = int(x.size)
    n_finite = int(finite.sum())
    if n_finite == 0:
        return {"mean": None, "low": None, "high": None, "n": 0, "n_total": n_total}
    if n_finite < n_total:
        # keep the episodes that are finite in every run (pairing), else pool per run
        cols = finite.all(axis=0)
        x = x[:, cols] if cols.any() else x[:, finite.any(axis=0)]
        x = np.where(np.isfinite(x), x, np.nanmean(x))
    if x.size == 1 or n_boot == 0:
        m = float(np.mean(x))
        return {"mean": m, "low": m, "high": m, "n": n_finite, "n_total": n_total}
    out = stats.mean_interval(x, n_boot=n_boot, seed=0)
    return {
        "mean": out["mean"],
        "low": out["low"],
        "high": out["high"],
        "n": n_finite,
        "n_total": n_total,
    }


def summarise(rows: list[dict[str, Any]], n_boot: int = 2000) -> dict[str, Any]:
    """Everything the tables show, JSON-ready: per (scenario, controller) every metric's
    interval, the failure counts, and over the test scenarios the aggregate score, the
    probabilities of improvement and the performance profile."""
    groups = _groups(rows)
    per: dict[str, dict[str, Any]] = {}
    for scen in _ordered(groups):
        per[scen] = {}
        for ctrl, group in groups[scen].items():
            reproduction = SUITE[scen].reproduction if scen in SUITE else False
            boot = 0 if reproduction else n_boot
            entry: dict[str, Any] = {
                metric: _cell(group, metric, boot) for metric, *_ in TABLE_METRICS
            }
            runs = sorted({r["training_seed"] for r in group}, key=lambda s: (s == "", s))
            entry["runs"] = [r for r in runs if r != ""]
            entry["episodes"] = len({int(r["seed"]) for r in group})
            entry["terminated"] = int(sum(r["terminated"] > 0 for r in group))
            with_event = [r for r in group if math.isfinite(r["event_peak_pitch_dev_deg"])]
            entry["events"] = len(with_event)
            entry["recovered"] = int(sum(math.isfinite(r["event_recovery_s"]) for r in with_event))
            per[scen][ctrl] = entry
    return {
        "per_scenario": per,
        "aggregate": _aggregate(groups, n_boot),
        "improvement": _improvement(groups, n_boot),
        "profile": _profile(groups, n_boot),
    }


def _ordered(groups: dict[str, Any]) -> list[str]:
    known = [s for s in SUITE if s in groups]
    return known + sorted(s for s in groups if s not in SUITE)


def _score_sets(groups: dict[str, Any]) -> dict[str, dict[str, np.ndarray]]:
    """controller -> {test scenario: (runs, episodes) scores}, for the controllers that ran
    every test scenario present (none when no test scenario ran: a reproduction alone has no
    aggregate)."""
    scenarios = [s for s in TEST_SCENARIOS if s in groups]
    if not scenarios:
        return {}
    controllers = [c for c in _controllers(groups) if all(c in groups[s] for s in scenarios)]
    return {c: {s: _matrix(groups[s][c], "score") for s in scenarios} for c in controllers}


def _controllers(groups: dict[str, Any]) -> list[str]:
    seen: dict[str, None] = {}
    for scen in _ordered(groups):
        for ctrl in groups[scen]:
            seen.setdefault(ctrl)
    return list(seen)


def _aggregate(groups: dict[str, Any], n_boot: int) -> dict[str, Any]:
    out = {}
    for ctrl, scores in _score_sets(groups).items():
        out[ctrl] = {
            st: stats.aggregate_interval(scores, statistic=st, n_boot=n_boot, seed=0)
            for st in ("iqm", "mean")
        }
    return out


def _improvement(groups: dict[str, Any], n_boot: int) -> dict[str, dict[str, Any]]:
    """P(X > Y) of each RL agent X over each model-based controller Y (and of each other
    controller over the others when no RL agent ran)."""
    sets = _score_sets(groups)
    learned = [c for c in sets if c in RL_AGENTS or c not in MODEL_BASED]
    model = [c for c in sets if c in MODEL_BASED]
    out: dict[str, dict[str, Any]] = {}
    for x in learned:
        for y in model:
            out.setdefault(x, {})[y] = stats.probability_of_improvement(
                sets[x], sets[y], n_boot=n_boot, seed=0
            )
    return out


#: thresholds of the performance profile
PROFILE_TAUS = tuple(np.round(np.linspace(-0.5, 1.0, 61), 3).tolist())


def _profile(groups: dict[str, Any], n_boot: int) -> dict[str, Any]:
    return {
        ctrl: stats.performance_profile(scores, list(PROFILE_TAUS), n_boot=n_boot, seed=0)
        for ctrl, scores in _score_sets(groups).items()
    }


# ------------------------------------------------------------------ tables
def _fmt(value: float | None, digits: int) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value:.{digits}f}"


def _fmt_cell(cell: dict[str, Any], digits: int, interval: bool) -> str:
    if cell["mean"] is None:
        return "–"
    text = _fmt(cell["mean"], digits)
    if interval and cell["low"] != cell["high"]:
        text += f" [{_fmt(cell['low'], digits)}, {_fmt(cell['high'], digits)}]"
    if 0 < cell["n"] < cell["n_total"]:
        text += f" ({cell['n']}/{cell['n_total']})"
    return text


def _label(ctrl: str, entry: dict[str, Any]) -> str:
    n = len(entry.get("runs", []))
    return f"{ctrl} ({n} seeds)" if n > 1 else ctrl


def scenario_table(scen: str, ctrls: dict[str, Any], interval: bool = True) -> list[str]:
    """One scenario: metrics as rows, controllers as columns (every metric, every failure)."""
    names = list(ctrls)
    lines = [
        "| metric | " + " | ".join(_label(c, ctrls[c]) for c in names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for metric, label, unit, digits, higher in TABLE_METRICS:
        means = {c: ctrls[c][metric]["mean"] for c in names if ctrls[c][metric]["mean"] is not None}
        best = None
        if means and metric != "compute_us_per_step":
            best = (max if higher else min)(means, key=means.get)
        cells = []
        for c in names:
            text = _fmt_cell(ctrls[c][metric], digits, interval)
            cells.append(f"**{text}**" if c == best and len(means) > 1 else text)
        head = f"{label} ({unit})" if unit else label
        lines.append(f"| {head} | " + " | ".join(cells) + " |")
    lines.append(
        "| terminated | "
        + " | ".join(f"{ctrls[c]['terminated']}/{_n_runs(ctrls[c])}" for c in names)
        + " |"
    )
    if any(ctrls[c]["events"] for c in names):
        lines.append(
            "| recovered from the event | "
            + " | ".join(f"{ctrls[c]['recovered']}/{ctrls[c]['events']}" for c in names)
            + " |"
        )
    return lines + [""]


def _n_runs(entry: dict[str, Any]) -> int:
    return max(1, len(entry["runs"])) * entry["episodes"]


def aggregate_table(summary: dict[str, Any]) -> list[str]:
    agg = summary["aggregate"]
    lines = [
        "| controller | IQM score [95 % CI] | mean score [95 % CI] | runs × scenarios |",
        "|---|---|---|---|",
    ]
    order = sorted(agg, key=lambda c: -agg[c]["iqm"]["estimate"])
    for ctrl in order:
        iqm, mean = agg[ctrl]["iqm"], agg[ctrl]["mean"]
        lines.append(
            f"| {ctrl} | {iqm['estimate']:.3f} [{iqm['low']:.3f}, {iqm['high']:.3f}] | "
            f"{mean['estimate']:.3f} [{mean['low']:.3f}, {mean['high']:.3f}] | "
            f"{iqm['n_runs']} × {iqm['n_tasks']} |"
        )
    return lines + [""]


def improvement_table(summary: dict[str, Any]) -> list[str]:
    imp = summary["improvement"]
    if not imp:
        return []
    others = list(next(iter(imp.values())))
    lines = [
        "| P(row > column) [95 % CI] | " + " | ".join(others) + " |",
        "|---" * (len(others) + 1) + "|",
    ]
    for x, row in imp.items():
        cells = [
            f"{row[y]['estimate']:.2f} [{row[y]['low']:.2f}, {row[y]['high']:.2f}]" for y in others
        ]
        lines.append(f"| {x} | " + " | ".join(cells) + " |")
    return lines + [""]


def _search_budget(report: dict[str, Any]) -> str:
    """One search report's spend: trials, CPU-hours inside the trials, wall time, and why it
    stopped (a report from before the stopping rule ran its trials or its time budget)."""
    rule = (report.get("stopping_rule") or {}).get("stopped_by")
    if rule is None:
        ran = report["trials_finished"] >= report.get("trials_requested", 0)
        how = "all its trials ran" if ran else "its time budget ended it"
    elif rule.startswith("all "):
        how = "all its trials ran"
    else:
        how = f"stopped by its {rule.split(':')[0]}"  # "plateau" or "time budget"
    runs = len(report.get("runs") or []) or 1
    # the CPUs of each run (a resumed search may run on more or fewer than the first run)
    each = sorted({r["concurrent"] for r in report.get("runs") or [] if r.get("concurrent")})
    each = each or [report["cluster_cpus"]]
    cpus = f"{each[0]:.0f}" + (f"-{each[-1]:.0f}" if len(each) > 1 else "")
    common = {s for _, seeds, _ in TUNING_EPISODES.entries for s in seeds}
    own = [
        s
        for entry in (report.get("trial_settings") or {}).get("episodes") or []
        for s in entry["seeds"]
        if s not in common
    ]
    where = "the tuning episodes" + (
        f" and {len(own)} of its randomised distribution" if own else ""
    )
    again = report.get("rescoring")
    rescored = (
        f", then its best {again['top']} re-scored on {len(again['seeds']) - 1} more training "
        f"seeds, {again['cpu_s'] / 3600:.2f} CPU-h"
        if again
        else ""
    )
    return (
        f"{report['trials_finished']} search trials on {where}, "
        f"{report['trial_cpu_s'] / 3600:.2f} CPU-h ({report['wall_time_s'] / 60:.0f} min on "
        f"{cpus} CPU{'' if cpus == '1' else 's'}{f', {runs} runs' if runs > 1 else ''}), {how}"
        f"{rescored}"
    )


def _row_of(agent: str) -> str:
    """The benchmark row of a shipped agent's folder name (``ppo_oracle`` -> ``ppo-oracle``)."""
    return next((row for row, name in RL_AGENTS.items() if name == agent), agent)


def _setting_from(meta: dict[str, Any], own: dict[str, Any] | None) -> str:
    """The tuning cell's tail for an agent shipped with a setting built on another search's
    (its metadata's ``setting_from``; its file says what changed): whose setting, and, when the
    agent's own search was re-scored, how the two compare on the re-scoring's seeds, each scored
    as the re-scoring scores its finalists (the final model's tuning score, the last evaluation
    of each seed's run). When its own search (not re-scored) found its file's setting, the first
    trial, the best, the setting is that search's too, and the cell says so."""
    from auv_bench.controllers import search_result_path

    source = meta.get("setting_from")
    if not source:
        return ""
    label = _row_of(source)
    best = (own or {}).get("best", {}).get("config")
    if best is not None and not own.get("rescoring") and best == own.get("first_points", [None])[0]:
        # its own search kept its file's setting (the first trial): the setting is both
        return f"; its best is its file's setting, built on {label}'s searched one"
    found = search_result_path(source)
    text = f"; ships instead a setting built on {label}'s searched one"
    if found.is_file():
        text += f" (its search: {json.loads(found.read_text())['trials_finished']} trials)"
    again = (own or {}).get("rescoring")
    if not again:
        return text
    final = {
        int(s["seed"]): s["eval_history"][-1].get("tuning_score")
        for s in meta["training_seeds"]
        if s.get("eval_history")
    }
    seeds = [int(k) for k in again["seeds"]]
    if any(final.get(k) is None for k in seeds):
        return text
    selected = max(again["finalists"], key=lambda f: f["mean_score"])
    mean = float(np.mean([final[k] for k in seeds]))
    span = (
        f"{seeds[0]}-{seeds[-1]}"
        if seeds == list(range(seeds[0], seeds[-1] + 1))
        else ", ".join(map(str, seeds))
    )
    return (
        f"{text}, whose seeds {span} score {mean:.3f} on average against "
        f"{selected['mean_score']:.3f} for the re-scored best"
    )


def _mean_steps(source: str | Path) -> float | None:
    """The mean env steps of the training seeds of the shipped agent ``source`` (an
    ``agents/<name>`` path or a folder), None when it is not there."""
    from auv_env.rl import load_metadata, resolve_agent_path

    try:
        seeds = load_metadata(resolve_agent_path(source))["training_seeds"]
    except FileNotFoundError:
        return None
    return float(np.mean([s["timesteps"] for s in seeds]))


def _started_from(meta: dict[str, Any]) -> str:
    """The training cell's tail for a warm-started agent (its file's ``warm_start``): whose
    seeds it started from, and their own training, which its budget adds to."""
    spec = (meta.get("hyperparameters") or {}).get("warm_start")
    if not spec:
        return ""
    source = str(spec["policy"])
    label = _row_of(Path(source).name)
    steps = _mean_steps(source)
    if steps is None:
        return f", each started from {label}'s seed of its number"
    return (
        f", each started from {label}'s seed of its number (trained {steps / 1e6:.1f}M env "
        "steps before)"
    )


def _teacher_seeds(meta: dict[str, Any]) -> str:
    """Which of its teacher's seeds a distilled agent's seeds learned from: ``seed of its
    number`` (each student seed from the teacher seed of the same number), ``seed k`` (all from
    one) or ``seeds``."""
    pairs = [
        (s.get("seed"), (s.get("distillation") or {}).get("teacher", {}).get("seed"))
        for s in meta["training_seeds"]
    ]
    taught = {teacher for _, teacher in pairs}
    if None not in taught and len(pairs) > 1 and all(a == b for a, b in pairs):
        return "seed of its number"
    return f"seed {taught.pop()}" if len(taught) == 1 and None not in taught else "seeds"


def _distilled_from(meta: dict[str, Any]) -> str:
    """The training cell's tail for a distilled agent (an RMA student, ``distill`` in its
    file): whose seed taught it, and that teacher's own training, which its budget adds to."""
    from auv_env.rl import load_metadata, resolve_agent_path

    spec = meta.get("hyperparameters") or {}
    source = str(spec.get("teacher", ""))
    label = _row_of(Path(source).name)
    which = _teacher_seeds(meta)
    steps = _mean_steps(source)
    if steps is None:
        return f", each distilled from {label}'s {which}"
    after = ""
    start = (load_metadata(resolve_agent_path(source)).get("hyperparameters") or {}).get(
        "warm_start"
    )
    if start:
        first = Path(str(start["policy"]))
        before = _mean_steps(first)
        prior = "" if before is None else f", itself {before / 1e6:.1f}M"
        after = f" after {_row_of(first.name)}'s seed of its number{prior}"
    return f", each distilled from {label}'s {which} (trained {steps / 1e6:.1f}M env steps{after})"


def budget_table(summary: dict[str, Any]) -> list[str]:
    """What was spent on each controller before the test, from the committed files: the
    searches (``data/search/<target>.json``: the MRAC's and each RL agent's), the RL agents'
    training (``metadata.json``), and the compute per step of this run."""
    from auv_bench.controllers import SEARCH_RESULT, search_result_path
    from auv_env.rl import agents_dir

    per = summary["per_scenario"]
    compute: dict[str, list[float]] = defaultdict(list)
    for scen in TEST_SCENARIOS:
        for ctrl, entry in per.get(scen, {}).items():
            if entry["compute_us_per_step"]["mean"] is not None:
                compute[ctrl].append(entry["compute_us_per_step"]["mean"])
    lines = [
        "| controller | tuning before the test | training before the test | compute per step "
        "(µs, batched) |",
        "|---|---|---|---|",
    ]
    search = json.loads(SEARCH_RESULT.read_text()) if SEARCH_RESULT.is_file() else None
    for ctrl in _controllers(per):
        tuning, training = "none", "none (adapts online from the design model (27))"
        if ctrl == "rkhs-mrac (tuned)" and search:
            tuning = _search_budget(search)
        if ctrl == "fixed-gain":
            training = "none (the ideal gains (14))"
        if ctrl == "rkhs-mrac (paper)":
            tuning = "none: the paper's settings"
        if ctrl in ("rkhs-mrac (defaults)", "classic-mrac"):
            tuning = "the package defaults, set by hand on paper-exp1 (300 s)"
        if ctrl in RL_AGENTS:
            found = search_result_path(RL_AGENTS[ctrl])
            tuning = (
                _search_budget(json.loads(found.read_text()))
                if found.is_file()
                else "none (zoo-style settings chosen by hand on the selection episodes)"
            )
            meta_path = agents_dir() / RL_AGENTS[ctrl] / "metadata.json"
            if meta_path.is_file():
                meta = json.loads(meta_path.read_text())
                own = json.loads(found.read_text()) if found.is_file() else None
                tuning += _setting_from(meta, own)
                seeds = meta["training_seeds"]
                steps = np.mean([s["timesteps"] for s in seeds])
                hours = sum(s["wall_time_s"] for s in seeds) / 3600
                flat = sum(bool(s["plateau"].get("flat")) for s in seeds)
                distilled = bool((meta.get("hyperparameters") or {}).get("distill"))
                if distilled and not found.is_file():
                    tuning = "none: a distillation, its settings set by hand (not searched)"
                training = (
                    f"{len(seeds)} seeds × {steps / 1e6:.1f}M env steps"
                    f"{' of distillation' if distilled else ''}, {hours:.1f} h of "
                    f"wall time in all (runs sharing 2 cores); {flat} of {len(seeds)} flat "
                    "both ways"
                ) + (_distilled_from(meta) if distilled else _started_from(meta))
        us = compute.get(ctrl)
        lines.append(
            f"| {ctrl} | {tuning} | {training} | {np.mean(us):.0f} |"
            if us
            else f"| {ctrl} | {tuning} | {training} | – |"
        )
    return lines + [""]


def budgets(summary: dict[str, Any]) -> list[str]:
    """The budgets table with its caption (in ``table.md``, and under the headline in the
    README: both sides' search CPU-hours side by side)."""
    return [
        "**Budgets** (before the test; compute per step is this run's mean over the test "
        "scenarios, one predict call for the batch of a scenario's episodes divided by their "
        "number)",
        "",
        *budget_table(summary),
    ]


def headline(summary: dict[str, Any]) -> list[str]:
    """The headline of a run: the aggregate table over the test scenarios with its caption (the
    "All test scenarios" part of :func:`write_tables`, and what ``auv-bench --readme`` puts into
    the README); no lines when the run has no aggregate."""
    if not summary["aggregate"]:
        return []
    return [
        "**All test scenarios** (the benchmark score: 0 = fixed gain on the same episode, "
        "1 = the reward's upper bound; interquartile mean and mean over runs × scenarios "
        "with 95 % stratified bootstrap intervals; a run is a training seed)",
        "",
        *aggregate_table(summary),
    ]


def write_tables(summary: dict[str, Any], path: str | Path, preamble: Sequence[str] = ()) -> str:
    """The markdown report of a run (and return it): the aggregate, the probabilities of
    improvement, then one table per scenario with every metric, the reproduction rows last."""
    per = summary["per_scenario"]
    lines = list(preamble) + headline(summary)
    imp = improvement_table(summary)
    if imp:
        lines += [
            "**Probability of improvement** (the chance that the row scores higher than the "
            "column on a test episode drawn at random, training seeds drawn at random; "
            "averaged over the test scenarios)",
            "",
            *imp,
        ]
    lines += [
        *budgets(summary),
    ]
    for scen, ctrls in per.items():
        desc = SUITE[scen].description if scen in SUITE else ""
        n = max(e["episodes"] for e in ctrls.values())
        if scen in REPRODUCTION_SCENARIOS:
            head = f"**{scen}** ({desc}; one deterministic episode, no interval)"
        else:
            head = f"**{scen}** ({desc}; {n} episodes, mean [95 % CI])"
        lines += [head, ""]
        lines += scenario_table(scen, ctrls, interval=scen not in REPRODUCTION_SCENARIOS)
    text = "\n".join(lines)
    Path(path).write_text(text, encoding="utf-8")
    return text


def protocol_note() -> list[str]:
    """What every table was run under, in two sentences."""
    return [
        f"Every controller ran with the same actuator: fins within ±20° and a servo rate limit of "
        f"{FIN_RATE_LIMIT_DPS:g} °/s per fin (`fin_rate_limit_dps`), the same raw observations, "
        "noise and episodes. Intervals: 95 % bootstrap over training seeds and episodes "
        "(`auv_bench.stats`); a cell's (k/n) counts the episodes where the metric exists.",
        "",
    ]


README_START = "<!-- auv-bench tables: start (generated by auv-bench --readme; do not edit) -->"
README_END = "<!-- auv-bench tables: end -->"


def splice_readme(readme: str | Path, tables: str) -> None:
    """Replace the generated block of ``readme`` (between :data:`README_START` and
    :data:`README_END`) with ``tables``, so the README's table is the benchmark's own
    (``auv-bench --readme`` passes :func:`headline`; ``table.md`` keeps every table).

    :raises ValueError: the file has no such block
    """
    path = Path(readme)
    text = path.read_text(encoding="utf-8")
    if README_START not in text or README_END not in text:
        raise ValueError(f"{path} has no block between {README_START!r} and {README_END!r}")
    head, rest = text.split(README_START, 1)
    _, tail = rest.split(README_END, 1)
    path.write_text(f"{head}{README_START}\n\n{tables.strip()}\n\n{README_END}{tail}", "utf-8")


def write_summary(summary: dict[str, Any], path: str | Path, **extra: Any) -> None:
    Path(path).write_text(json.dumps({**summary, **extra}, indent=1, default=_json), "utf-8")


def _json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON-serialisable: {value!r}")
