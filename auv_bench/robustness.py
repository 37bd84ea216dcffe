"""Robustness margins: every controller under growing delay, fin damage, currents, noise and
model error (``auv-bench robustness``).

**Episodes.** Every cell (stressor, level) runs the same episodes: the protocol's first
:data:`EPISODES` ``paper-like`` test seeds (the jittered pitch and yaw commands of the paper's
experiment), cut to :data:`DURATION_S` with one buoyancy schedule for all (:data:`BUOYANCY_AT`):
neutral until 100 s, +b until 250 s, then -b (the paper's +1 % -> -1 % change at b = 1 %, the
nominal). The stressor of a cell is unknown to the controllers: their design env is the nominal one (with the sensor's
published noise, as in the suite).

**Score.** The benchmark score of :func:`auv_bench.protocol.normalised_score`, with one
reference for every level: the fixed-gain controller's return on the same episode in the nominal
cell. So the fixed-gain controller scores 0 at the nominal level and below 0 when it degrades,
and every controller's drop is measured in the same units (a fraction of the span from that
reference to a perfect episode).

**Margin.** For one controller and one stressor, the largest level L at or above the nominal
such that at every level from the nominal up to L the mean score stays within
:data:`MARGIN_TOLERANCE` of the controller's own nominal mean score and no episode
terminated. Its 95 % interval comes from the two-level bootstrap of :mod:`auv_bench.stats`
(training seeds and episodes resampled, the same episodes at every level), the margin recomputed
on every replicate. A margin at the largest level is shown as ">= L": nothing broke.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from auv_bench.controllers import (
    REFERENCE_CONTROLLERS,
    SCORE_REFERENCE,
    ControllerSpec,
    from_factory,
    reference_specs,
)
from auv_bench.protocol import (
    QUICK_SEED_OFFSET,
    SEED_RANGES,
    SUITE,
    BenchScenario,
    require_purpose,
)
from auv_bench.report import score_against_reference

__all__ = [
    "MARGIN_TOLERANCE",
    "STRESSORS",
    "Stressor",
    "cells",
    "margins",
    "run_sweep",
    "score_rows",
]

#: episodes per cell, and their length, s (``--quick``: 2 episodes of 60 s)
EPISODES, DURATION_S = 10, 400.0
QUICK_EPISODES, QUICK_DURATION_S = 2, 60.0
#: the base episodes' buoyancy schedule, as fractions of the episode: neutral, +b from a quarter
#: (100 s of 400), -b from 0.625 (250 s)
BUOYANCY_AT = (0.25, 0.625)
NOMINAL_BUOYANCY = 0.01
#: the largest drop of the mean score below a controller's own nominal mean within its margin
MARGIN_TOLERANCE = 0.10
BASE_SCENARIO = "paper-like"


@dataclass(frozen=True)
class Stressor:
    """One stress axis: its levels in order of severity (levels before the nominal one are milder
    than it), the nominal one among them, and how a
    level becomes env keyword arguments (``env(level)``) and a buoyancy size (``buoyancy``)."""

    name: str
    label: str
    unit: str
    levels: tuple[float, ...]
    env: Callable[[float], dict[str, Any]]
    nominal: float = 0.0
    buoyancy: Callable[[float], float] | None = None
    description: str = ""
    short: str = ""  # the column header of the margin table

    def quick_levels(self) -> tuple[float, ...]:
        """The nominal level and the worst (``--quick``, a smoke test of the whole sweep)."""
        return (self.nominal, self.levels[-1])


def _none(level: float) -> dict[str, Any]:
    return {}


def _current(direction_deg: float) -> Callable[[float], dict[str, Any]]:
    def env(level: float) -> dict[str, Any]:
        return {"current": {"speed_mps": level, "direction_deg": direction_deg}} if level else {}

    return env


STRESSORS: dict[str, Stressor] = {
    s.name: s
    for s in (
        Stressor(
            "delay",
            "transport delay",
            "control periods (0.1 s)",
            (0, 1, 2, 3, 5, 8),
            lambda d: {"action_delay_steps": int(d)} if d else {},
            description="the fins receive the command of d periods earlier",
            short="delay (periods of 0.1 s)",
        ),
        Stressor(
            "fin-effectiveness",
            "fin effectiveness",
            "fraction of each fin's force",
            (1.0, 0.8, 0.6, 0.4, 0.3, 0.2),
            lambda e: {"fin_effectiveness": e} if e != 1.0 else {},
            nominal=1.0,
            description="every fin's force and moment scaled by e (damage)",
            short="fin effectiveness",
        ),
        Stressor(
            "stuck-fin",
            "top fin stuck",
            "deg",
            (0.0, 2.5, 5.0, 10.0, 15.0, 20.0),
            lambda a: {"stuck_fin": {"fin": "top", "angle_deg": a, "at_s": 50.0}} if a else {},
            description="the top fin held at the angle from 50 s on (0: no stuck fin)",
            short="stuck fin (°)",
        ),
        Stressor(
            "buoyancy",
            "buoyancy change",
            "% of weight",
            (0.0, 1.0, 2.0, 3.0, 4.0, 5.0),
            _none,
            nominal=1.0,
            buoyancy=lambda b: b / 100.0,
            description="neutral, +b at 100 s, -b at 250 s (beyond about 3.5 % no level trim)",
            short="buoyancy (%)",
        ),
        Stressor(
            "model-error",
            "hydrodynamic error",
            "relative (each coefficient x U(1-p, 1+p))",
            (0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
            lambda p: {"hydro_perturbation": p} if p else {},
            description="every hydrodynamic coefficient perturbed per episode",
            short="model error (±)",
        ),
        Stressor(
            "noise",
            "sensor noise",
            "x (0.2 deg, 0.2 deg/s, 0.01 m/s)",
            (0.0, 1.0, 2.0, 3.0, 4.0, 5.0),
            lambda k: {"sensor_noise": k} if k else {},
            description="Gaussian noise on attitude, rates and velocities",
            short="noise (×)",
        ),
        Stressor(
            "current-across",
            "current across the track",
            "m/s",
            (0.0, 0.25, 0.5, 0.75, 1.0),
            _current(90.0),
            description="a constant current towards east (the mean heading is north)",
            short="current across (m/s)",
        ),
        Stressor(
            "current-along",
            "current against the track",
            "m/s",
            (0.0, 0.25, 0.5, 0.75, 1.0),
            _current(180.0),
            description="a constant current towards south, against the vehicle",
            short="current against (m/s)",
        ),
    )
}


@dataclass(frozen=True)
class Cell:
    """One (stressor, level): its scenario (env keyword arguments, design env) and reset
    options. The nominal cell is shared by every stressor (stressor ``"nominal"``)."""

    stressor: str
    level: float
    scenario: BenchScenario
    options: dict[str, Any]


def _options(buoyancy: float, duration_s: float) -> dict[str, Any]:
    t1, t2 = (duration_s * f for f in BUOYANCY_AT)
    return {
        "duration_s": duration_s,
        "buoyancy": [[0.0, 0.0], [t1, buoyancy], [t2, -buoyancy]],
    }


def _cell(stressor: Stressor | None, level: float, quick: bool) -> Cell:
    base = dict(SUITE[BASE_SCENARIO].env_kwargs)
    extra = stressor.env(level) if stressor else {}
    buoyancy = stressor.buoyancy(level) if stressor and stressor.buoyancy else NOMINAL_BUOYANCY
    name = "nominal" if stressor is None else stressor.name
    design = {
        **base,
        **({"sensor_noise": extra["sensor_noise"]} if "sensor_noise" in extra else {}),
    }
    scenario = BenchScenario(
        f"{name}@{level:g}",
        {**base, **extra},
        QUICK_EPISODES if quick else EPISODES,
        stressor.description if stressor else "the nominal episodes",
        design_env_kwargs=design,
    )
    return Cell(
        name, float(level), scenario, _options(buoyancy, QUICK_DURATION_S if quick else DURATION_S)
    )


def cells(stressors: Sequence[str] | None = None, quick: bool = False) -> list[Cell]:
    """The nominal cell, then every stressor's other levels, in order."""
    out = [_cell(None, 0.0, quick)]
    for name in stressors or STRESSORS:
        s = STRESSORS[name]
        for level in s.quick_levels() if quick else s.levels:
            if level != s.nominal:
                out.append(_cell(s, level, quick))
    return out


def episode_seeds(quick: bool = False) -> list[int]:
    """The protocol's first paper-like test seeds (``--quick``: its quick block's)."""
    start = SEED_RANGES["test"][0] + SUITE[BASE_SCENARIO].seed_offset
    start += QUICK_SEED_OFFSET if quick else 0
    n = QUICK_EPISODES if quick else EPISODES
    return require_purpose(range(start, start + n), "test", "robustness episodes")


# ---------------------------------------------------------------------------- running
#: the policies built in this process, per (controller, run, design env): the cells of one
#: design env share a policy instead of building it again (an MRAC's basis costs about a second);
#: a policy keeps its adaptive state in ``state``, so a reused one acts as a new one (tested)
_POLICIES: dict[tuple[str, Any, str], Any] = {}


class _Built:
    """A spec's build that returns the policy already built for this design env."""

    def __init__(self, spec: ControllerSpec, key: str) -> None:
        self.spec, self.key = spec, key

    def __call__(self, env: Any, run: Any = None) -> Any:
        key = (self.spec.name, run, self.key)
        if key not in _POLICIES:
            _POLICIES[key] = self.spec.build(env, run)
        return _POLICIES[key]


def _run_cell(spec: ControllerSpec, run: Any, cell: Cell, seeds: list[int]) -> list[dict]:
    from auv_bench.runner import run_episodes

    design = repr(sorted(cell.scenario.design_env_kwargs.items()))
    cached = ControllerSpec(
        spec.name, _Built(spec, design), spec.runs, spec.family, spec.env_kwargs
    )
    rows, _ = run_episodes(cached, run, cell.scenario, seeds, cell.options)
    keep = ("episode_return", "full_steps", "steps", "terminated", "mean_error_norm_ref")
    keep += ("rms_pitch_deg", "rms_yaw_deg", "mean_fin_rate_dps", "saturated_fraction")
    return [
        {
            "stressor": cell.stressor,
            "level": cell.level,
            "controller": row["controller"],
            "training_seed": row["training_seed"],
            "seed": row["seed"],
            "duration_s": cell.options["duration_s"],
            **{k: row[k] for k in keep},
        }
        for row in rows
    ]


def run_sweep(
    specs: Sequence[ControllerSpec],
    stressors: Sequence[str] | None = None,
    quick: bool = False,
    ray: str | None = None,
    progress: bool = True,
) -> list[dict]:
    """Every controller (every run) on every cell: one row per episode, scored."""
    from auv_bench.parallel import run_in_order
    from auv_bench.runner import _progress, _warm_up

    seeds = episode_seeds(quick)
    grid = cells(stressors, quick)
    jobs = [(spec, run, cell) for spec in specs for run in spec.runs for cell in grid]
    if not any(spec.name == SCORE_REFERENCE for spec in specs):  # the score's reference returns
        reference = reference_specs([SCORE_REFERENCE])[0]
        jobs.append((reference, None, grid[0]))
    calls = [(_run_cell, (spec, run, cell, seeds)) for spec, run, cell in jobs]
    bar = _progress(len(calls) * len(seeds), progress)
    rows: list[dict] = []
    try:
        for (spec, _, cell), out in zip(
            jobs, run_in_order(calls, ray_address=ray, warm_up=_warm_up), strict=True
        ):
            rows += out
            bar.set_postfix_str(f"{cell.scenario.name} / {spec.name}", refresh=False)
            bar.update(len(out))
    finally:
        bar.close()
    score_rows(rows)
    return rows


def score_rows(rows: list[dict], references: Sequence[dict] = ()) -> None:
    """Set ``reference_return`` and ``score`` of every row (in place): the reference is the
    fixed-gain controller's return on the same episode seed in the nominal cell, from ``rows``
    or else ``references``.

    :raises ValueError: an episode seed with no such reference return
    """
    score_against_reference(
        rows,
        [
            r
            for r in (*references, *rows)
            if r["controller"] == SCORE_REFERENCE and r["stressor"] == "nominal"
        ],
        key=lambda r: int(r["seed"]),
        missing=lambda seed: (
            f"no nominal {SCORE_REFERENCE} return for episode seed {seed}: run "
            f"{SCORE_REFERENCE!r} on the nominal cell too"
        ),
    )


# ---------------------------------------------------------------------------- margins
def _levels_of(stressor: str, rows: list[dict]) -> list[float]:
    s = STRESSORS[stressor]
    found = {float(r["level"]) for r in rows if r["stressor"] == stressor} | {s.nominal}
    return [v for v in s.levels if v in found]


def _arrays(rows: list[dict], controller: str, stressor: str) -> tuple[list[float], Any, Any]:
    """Levels, scores (levels, runs, episodes) and terminated flags of one controller on one
    stressor; the nominal level's entries come from the shared nominal cell."""
    mine = [r for r in rows if r["controller"] == controller]
    runs = sorted({r["training_seed"] for r in mine}, key=lambda s: (s == "", s))
    seeds = sorted({int(r["seed"]) for r in mine})
    levels = _levels_of(stressor, mine)
    nominal = STRESSORS[stressor].nominal
    index = {}
    for r in mine:
        if r["stressor"] == "nominal":
            key = nominal
        elif r["stressor"] == stressor:
            key = float(r["level"])
        else:
            continue
        index[(key, r["training_seed"], int(r["seed"]))] = r
    shape = (len(levels), len(runs), len(seeds))
    scores, failed = np.full(shape, np.nan), np.zeros(shape, dtype=bool)
    for a, level in enumerate(levels):
        for b, run in enumerate(runs):
            for c, seed in enumerate(seeds):
                row = index.get((level, run, seed))
                if row is not None:
                    scores[a, b, c] = float(row["score"])
                    failed[a, b, c] = float(row["terminated"]) > 0
    return levels, scores, failed


def _margin_index(means: np.ndarray, fails: np.ndarray, nominal_at: int) -> int:
    """The last level index from ``nominal_at`` on that every level up to it passes."""
    last = nominal_at
    for k in range(nominal_at + 1, means.shape[0]):
        if fails[k] or means[k] < means[nominal_at] - MARGIN_TOLERANCE:
            break
        last = k
    return last


def margins(rows: list[dict], n_boot: int = 2000, seed: int = 0) -> dict[str, dict[str, Any]]:
    """Per stressor and controller: the margin, its 95 % bootstrap interval, and the mean
    score with its interval and the terminated count at every level."""
    from auv_bench import stats

    controllers = [c for c in REFERENCE_CONTROLLERS if any(r["controller"] == c for r in rows)]
    controllers += sorted({r["controller"] for r in rows} - set(controllers))
    out: dict[str, dict[str, Any]] = {}
    for stressor in STRESSORS:
        if not any(r["stressor"] == stressor for r in rows):
            continue
        out[stressor] = {}
        for ctrl in controllers:
            levels, scores, failed = _arrays(rows, ctrl, stressor)
            if np.isnan(scores).any():  # a level this controller did not run
                continue
            at = levels.index(STRESSORS[stressor].nominal)
            means = scores.mean(axis=(1, 2))
            margin = levels[_margin_index(means, failed.any(axis=(1, 2)), at)]
            rng = np.random.default_rng(seed)
            n_runs, n_eps = scores.shape[1:]
            boot = []
            for _ in range(n_boot):
                r = rng.integers(0, n_runs, n_runs)
                e = rng.integers(0, n_eps, n_eps)
                sub = scores[:, r][:, :, e]
                fails = failed[:, r][:, :, e].any(axis=(1, 2))
                boot.append(levels[_margin_index(sub.mean(axis=(1, 2)), fails, at)])
            low, high = np.percentile(boot, [2.5, 97.5], method="nearest")
            per_level = []
            for k, level in enumerate(levels):
                cell = stats.mean_interval(scores[k], n_boot=n_boot, seed=seed)
                per_level.append(
                    {
                        "level": level,
                        "mean": cell["mean"],
                        "low": cell["low"],
                        "high": cell["high"],
                        "terminated": int(failed[k].sum()),
                        "episodes": int(failed[k].size),
                    }
                )
            out[stressor][ctrl] = {
                "margin": margin,
                "margin_low": float(low),
                "margin_high": float(high),
                "unbroken": margin == levels[-1],
                "runs": n_runs,
                "levels": per_level,
            }
    return out


# ---------------------------------------------------------------------------- tables, figures
def margin_table(result: dict[str, dict[str, Any]]) -> list[str]:
    """The leaderboard: one row per controller, one column per stressor."""
    stressors = list(result)
    controllers: list[str] = []
    for per in result.values():
        controllers += [c for c in per if c not in controllers]
    head = "| controller | " + " | ".join(STRESSORS[s].short for s in stressors)
    lines = [head + " |", "|---|" + "---|" * len(stressors)]
    for ctrl in controllers:
        cells_ = []
        for s in stressors:
            m = result[s].get(ctrl)
            if m is None:
                cells_.append("–")
                continue
            sign = "≥ " if m["unbroken"] else ""
            cells_.append(f"{sign}{m['margin']:g} [{m['margin_low']:g}, {m['margin_high']:g}]")
        lines.append(f"| {ctrl} | " + " | ".join(cells_) + " |")
    return lines


def level_table(result: dict[str, dict[str, Any]], stressor: str) -> list[str]:
    """Mean score [95 % interval] per level of one stressor, terminated episodes counted."""
    per = result[stressor]
    levels = [lv["level"] for lv in next(iter(per.values()))["levels"]]
    nominal = STRESSORS[stressor].nominal
    head = " | ".join(f"{v:g}{' (nominal)' if v == nominal else ''}" for v in levels)
    lines = [f"| controller | {head} |", "|---|" + "---|" * len(levels)]
    for ctrl, m in per.items():
        entries = []
        for lv in m["levels"]:
            fail = f", terminated {lv['terminated']}/{lv['episodes']}" if lv["terminated"] else ""
            entries.append(f"{lv['mean']:.3f} [{lv['low']:.3f}, {lv['high']:.3f}]{fail}")
        lines.append(f"| {ctrl} | " + " | ".join(entries) + " |")
    return lines


def headline(result: dict[str, dict[str, Any]], meta: dict[str, Any]) -> list[str]:
    """The rule and the leaderboard (what the README shows)."""
    seeds = meta["episode_seeds"]
    return [
        f"Margins (largest level with the mean score within {MARGIN_TOLERANCE:g} of the "
        "controller's own nominal score and no terminated episode at any level up to it; "
        "95 % bootstrap interval over training seeds and episodes; ≥: nothing broke up to the "
        f"largest level). {len(seeds)} `{BASE_SCENARIO}` test episodes per level (seeds "
        f"{seeds[0]}-{seeds[-1]}), {meta['duration_s']:g} s each, buoyancy 0 -> +b at "
        f"{meta['duration_s'] * BUOYANCY_AT[0]:g} s -> -b at "
        f"{meta['duration_s'] * BUOYANCY_AT[1]:g} s (b = "
        f"{NOMINAL_BUOYANCY:.0%}, or the level on the buoyancy axis); score 0 = the fixed-gain "
        "controller's nominal return on the same episode, 1 = a perfect episode.",
        "",
        *margin_table(result),
        "",
    ]


def write_tables(result: dict[str, dict[str, Any]], path: Path, meta: dict[str, Any]) -> str:
    """``robustness.md``: the rule, the leaderboard and the per-level scores."""
    lines = ["<!-- generated by `auv-bench robustness`; do not edit -->", ""]
    lines += headline(result, meta)
    for stressor in result:
        s = STRESSORS[stressor]
        lines += [
            f"**{s.label}** ({s.unit}): {s.description}.",
            "",
            *level_table(result, stressor),
            "",
        ]
    text = "\n".join(lines)
    path.write_text(text, encoding="utf-8")
    return text


def degradation_figures(result: dict[str, dict[str, Any]], out: Path) -> list[Path]:
    """One figure per stressor: every controller's mean score and 95 % interval against the
    level, a cross where an episode terminated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for stressor, per in result.items():
        s = STRESSORS[stressor]
        fig, ax = plt.subplots(figsize=(7.0, 4.2))
        for ctrl, m in per.items():
            x = [lv["level"] for lv in m["levels"]]
            y = [lv["mean"] for lv in m["levels"]]
            (line,) = ax.plot(x, y, marker="o", ms=3, label=ctrl)
            ax.fill_between(
                x,
                [lv["low"] for lv in m["levels"]],
                [lv["high"] for lv in m["levels"]],
                color=line.get_color(),
                alpha=0.12,
            )
            bad = [(lv["level"], lv["mean"]) for lv in m["levels"] if lv["terminated"]]
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color=line.get_color(), ms=8, mew=2)
        ax.axvline(s.nominal, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel(f"{s.label} ({s.unit})")
        ax.set_ylabel("benchmark score (0: fixed gain, nominal)")
        ax.set_title(f"{s.label}: mean score, 95 % interval; x: an episode terminated")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left", ncol=2)
        fig.tight_layout()
        path = out / f"fig_robustness_{stressor}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------- command
def reference_path(quick: bool = False) -> Path:
    """The committed sweep rows (package data)."""
    folder = resources.files("auv_bench") / "data" / "reference"
    return Path(str((folder / "quick" if quick else folder) / "robustness.csv"))


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="auv-bench robustness",
        description="Every controller under growing stress (delay, fin damage, a stuck fin, "
        "buoyancy, model error, noise, currents): scores per level, margins, figures.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="smoke test: nominal and worst levels, 2 episodes of 100 s",
    )
    p.add_argument("--out", type=Path, default=None, help="output folder (default: results/)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS")
    p.add_argument("--controllers", nargs="*", default=None, help="reference controllers")
    p.add_argument("--stressors", nargs="*", default=None, help=f"a subset of {list(STRESSORS)}")
    p.add_argument("--policy", action="append", default=[], metavar="[NAME=]MODULE:FACTORY")
    p.add_argument("--save-reference", action="store_true", help="write the package's rows")
    p.add_argument("--from-rows", type=Path, default=None, metavar="CSV")
    p.add_argument(
        "--keep-rows",
        type=Path,
        default=None,
        metavar="CSV",
        help="run only --controllers and keep every other controller's rows from this "
        "robustness.csv (a new agent beside a full run); the wall time adds that run's",
    )
    p.add_argument("--readme", type=Path, default=None, metavar="PATH")
    p.add_argument("--n-boot", type=int, default=2000)
    p.add_argument("--no-progress", action="store_true")
    ns = p.parse_args(argv)
    for name in ns.stressors or []:
        if name not in STRESSORS:
            p.error(f"--stressors: unknown {name!r}; choose from {list(STRESSORS)}")
    for name in ns.controllers or []:
        if name not in REFERENCE_CONTROLLERS:
            p.error(f"--controllers: unknown {name!r}; choose from {list(REFERENCE_CONTROLLERS)}")
    if ns.n_boot < 1:
        p.error(f"--n-boot must be >= 1, got {ns.n_boot}")
    if ns.keep_rows is not None:
        if ns.from_rows is not None or not ns.controllers:
            p.error("--keep-rows needs --controllers (the ones to run) and no --from-rows")
        if not ns.keep_rows.is_file():
            p.error(f"--keep-rows: no file {ns.keep_rows}")
    return ns


def main(argv: Sequence[str] | None = None) -> int:
    """``auv-bench robustness``: see its ``--help``."""
    from auv_bench import report

    ns = _parse(argv)
    out = ns.out or Path("results") / ("quick" if ns.quick else "")
    out.mkdir(parents=True, exist_ok=True)
    sys.path.append(os.getcwd())
    if ns.keep_rows is not None:  # checked before the run, not after it
        try:
            kept = kept_rows(ns.keep_rows, ns.controllers, ns.stressors, ns.quick)
        except ValueError as err:
            print(f"auv-bench robustness: error: {err}", file=sys.stderr)
            return 2
    start = time.perf_counter()
    if ns.from_rows is not None:
        rows = read_rows(ns.from_rows)
    else:
        specs = []
        for item in ns.policy:
            label, _, target = item.rpartition("=") if "=" in item else ("", "", item)
            specs.append(from_factory(target, name=label or None))
        if ns.controllers is not None or not specs:
            specs = reference_specs(ns.controllers) + specs
        rows = run_sweep(specs, ns.stressors, ns.quick, ns.ray, not ns.no_progress)
        if ns.policy and ns.controllers is None:  # a user's rows beside the committed ones
            ran = {_cell_key(r) for r in rows}
            path = reference_path(ns.quick)
            if not path.is_file():
                print(
                    f"auv-bench robustness: error: no committed rows {path} to put yours beside; "
                    "add --controllers to run the reference controllers too",
                    file=sys.stderr,
                )
                return 2
            committed = read_rows(path)
            rows += [r for r in committed if _cell_key(r) not in ran]
            score_rows(rows)
    wall = time.perf_counter() - start
    previous = out / "robustness.json"
    if ns.from_rows is not None and previous.is_file():  # the run that made the rows
        wall = json.loads(previous.read_text(encoding="utf-8"))["run"]["wall_time_s"]
    if ns.keep_rows is not None:  # a run's extra reference rows give way to the kept ones
        rows = kept + [r for r in rows if r["controller"] in ns.controllers]
        score_rows(rows)
        beside = ns.keep_rows.with_suffix(".json")
        if beside.is_file():  # the full run's wall time plus this one's
            wall += json.loads(beside.read_text(encoding="utf-8"))["run"]["wall_time_s"]
        else:
            print(
                f"auv-bench robustness: no {beside.name} beside --keep-rows {ns.keep_rows}: "
                "the recorded wall time counts this run only, not the run that made the kept "
                "rows (copy its robustness.json beside the CSV to add it)",
                file=sys.stderr,
            )
    if ns.from_rows is None or ns.from_rows.resolve() != (out / "robustness.csv").resolve():
        report.write_csv(rows, out / "robustness.csv")
    result = margins(rows, n_boot=ns.n_boot)
    meta = {
        "episode_seeds": sorted({int(r["seed"]) for r in rows}),
        "duration_s": max(_duration_s(r) for r in rows),
        "wall_time_s": round(wall, 1),
        "rows": len(rows),
        "tolerance": MARGIN_TOLERANCE,
    }
    (out / "robustness.json").write_text(
        json.dumps({"run": meta, "margins": result}, indent=1) + "\n", encoding="utf-8"
    )
    write_tables(result, out / "robustness.md", meta)
    degradation_figures(result, out)
    if ns.save_reference:
        report.write_csv(
            [r for r in rows if r["controller"] in REFERENCE_CONTROLLERS],
            reference_path(ns.quick),
        )
        if ns.quick:  # the quick run's provenance (its wall time) beside its rows
            shutil.copyfile(out / "robustness.json", reference_path(True).with_suffix(".json"))
    if ns.readme is not None:
        splice(ns.readme, "\n".join(headline(result, meta)).strip())
    print("\n".join(margin_table(result)))
    print(f"wrote {out}/robustness.csv, robustness.json, robustness.md and the figures")
    return 0


def kept_rows(path: Path, names: Sequence[str], stressors, quick: bool) -> list[dict]:
    """The rows of every controller but ``names`` in the robustness.csv at ``path``
    (``--keep-rows``), checked to cover exactly the cells and episodes that this run's
    ``stressors`` and ``quick`` give, so that the merged table compares like with like.

    :raises ValueError: no such rows, or other cells or episodes than this run's
    """
    run = set(names)
    kept = [r for r in read_rows(path) if r["controller"] not in run]
    if not kept:
        raise ValueError(f"--keep-rows {path}: it holds no rows of a controller outside {names}")
    want = {
        (c.stressor, float(c.level), s)
        for c in cells(stressors, quick)
        for s in episode_seeds(quick)
    }
    have = {(r["stressor"], float(r["level"]), int(r["seed"])) for r in kept}
    if have != want:
        odd = sorted(have ^ want)[:3]
        raise ValueError(
            f"--keep-rows {path}: its (stressor, level, episode seed) cells are not this run's "
            f"({len(have)} against {len(want)}; e.g. {odd}); give the --stressors and --quick "
            "of the run that wrote it"
        )
    return kept


def _duration_s(row: dict) -> float:
    """An episode's length: its ``duration_s`` or, in rows written before that column, its
    steps times the control period every cell uses (the env's default, 0.1 s)."""
    value = row.get("duration_s", math.nan)
    return float(value) if math.isfinite(float(value)) else 0.1 * float(row["full_steps"])


def _cell_key(row: dict) -> tuple[str, str, float]:
    return row["controller"], row["stressor"], float(row["level"])


def read_rows(path: Path) -> list[dict]:
    """The rows of a robustness.csv (numbers as floats, training_seed as int or "")."""
    from auv_bench.report import read_rows as read

    return read(path, text=("stressor", "controller"))


BEGIN, END = "<!-- robustness:begin -->", "<!-- robustness:end -->"


def splice(readme: Path, text: str) -> None:
    """Put ``text`` between the README's robustness markers."""
    body = Path(readme).read_text(encoding="utf-8")
    if BEGIN not in body or END not in body:
        raise ValueError(f"{readme} has no {BEGIN} ... {END} block for the robustness tables")
    head, rest = body.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    Path(readme).write_text(f"{head}{BEGIN}\n\n{text}\n\n{END}{tail}", encoding="utf-8")
