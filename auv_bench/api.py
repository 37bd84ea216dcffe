"""The benchmark's entry points: :func:`evaluate` (Python) and :func:`main` (``auv-bench``)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from auv_bench.controllers import (
    REFERENCE_CONTROLLERS,
    RL_AGENTS,
    SCORE_REFERENCE,
    ControllerSpec,
    from_factory,
    reference_specs,
)
from auv_bench.protocol import (
    FIN_RATE_LIMIT_DPS,
    QUICK_DURATION_S,
    SEED_RANGES,
    SUITE,
    episode_seeds,
)

__all__ = ["BenchResult", "evaluate", "main", "reference_dir", "reference_rows"]


def reference_dir(quick: bool = False) -> Path:
    """The committed reference results (package data): the full run's, or ``--quick``'s."""
    base = Path(str(resources.files("auv_bench") / "data" / "reference"))
    return base / "quick" if quick else base


def reference_rows(quick: bool = False) -> list[dict[str, Any]]:
    """The committed reference rows (metrics.csv of the full or quick benchmark run).

    :raises FileNotFoundError: no committed reference for that mode
    """
    from auv_bench.report import read_rows

    path = reference_dir(quick) / "metrics.csv"
    if not path.is_file():
        mode = "auv-bench --quick" if quick else "auv-bench"
        raise FileNotFoundError(
            f"no reference results {path}; make them with {mode} --save-reference"
        )
    return read_rows(path)


@dataclass
class BenchResult:
    """What a benchmark run returns: every row (the run's and the reference rows it was put
    beside) and the statistics of :func:`auv_bench.report.summarise`."""

    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    traces: dict
    out: Path | None


def _jobs(specs: Sequence[ControllerSpec], scenarios: Sequence[str], quick: bool) -> list:
    from auv_bench.runner import Job

    shown = _shown_runs(specs)
    jobs = []
    for scen in scenarios:
        keep = tuple(episode_seeds(scen, quick)[:1]) if SUITE[scen].reproduction else ()
        for spec in specs:
            for run in spec.runs:
                keep_here = keep if run == shown.get(spec.name) else ()
                jobs.append(Job(scen, spec, run, quick, keep_here))
    return jobs


def _shown_runs(specs: Sequence[ControllerSpec]) -> dict[str, Any]:
    """The run each controller's figures show: an RL agent's shipped training seed."""
    from auv_env.rl import agents_dir

    out = {}
    for spec in specs:
        out[spec.name] = spec.runs[0]
        if spec.name in RL_AGENTS:
            meta = agents_dir() / RL_AGENTS[spec.name] / "metadata.json"
            if meta.is_file():
                out[spec.name] = json.loads(meta.read_text()).get("shipped_seed", spec.runs[0])
    return out


def evaluate(
    factory: Callable[..., Any] | str | None = None,
    *,
    name: str | None = None,
    runs: Sequence[Any] | None = None,
    controllers: Sequence[str] | None = None,
    scenarios: Sequence[str] | None = None,
    quick: bool = False,
    out: str | Path | None = None,
    ray: str | None = None,
    with_reference: bool = True,
    progress: bool = True,
    n_boot: int = 2000,
    extra_specs: Sequence[ControllerSpec] = (),
) -> BenchResult:
    """Put a controller through the benchmark's episodes, beside the reference rows.

    :param factory: ``factory(env)`` (or ``factory(env, run)`` with ``runs``) returning a
        policy with the SB3 ``predict`` contract on batches; or ``"MODULE:FACTORY"``; None to
        run only reference controllers
    :param name: the row label (default: the factory's name)
    :param runs: independent runs (training seeds) of the factory
    :param controllers: reference controllers to RUN (default: none when a factory is given,
        all otherwise); the committed reference rows of the others are read, not re-run
    :param scenarios: a subset of the suite (default: all of it)
    :param quick: the short version (a few 200 s episodes per scenario)
    :param out: write metrics.csv, summary.json, table.md and the figures there
    :param ray: run the jobs on Ray (``""``: local or RAY_ADDRESS; or an address)
    :param with_reference: put the committed reference rows beside the run's rows
    """
    specs = list(extra_specs)
    if factory is not None:
        specs.append(from_factory(factory, name=name, runs=runs))
    if controllers is None:
        controllers = [] if specs else list(REFERENCE_CONTROLLERS)
    specs = reference_specs(controllers) + specs if controllers else specs
    if not specs:
        raise ValueError("nothing to run: give a factory or name reference controllers")
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"controller names must be unique, got {names}")
    chosen = list(scenarios) if scenarios else list(SUITE)
    for scen in chosen:
        if scen not in SUITE:
            raise ValueError(f"scenario {scen!r} is not in the suite; choose from {list(SUITE)}")
    from auv_bench import report
    from auv_bench.runner import run_jobs

    t0 = time.perf_counter()
    rows, traces = run_jobs(_jobs(specs, chosen, quick), ray_address=ray, progress=progress)
    wall = time.perf_counter() - t0
    references: list[dict[str, Any]] = []
    ran = {r["controller"] for r in rows}
    if with_reference and ran - set(REFERENCE_CONTROLLERS) or SCORE_REFERENCE not in ran:
        committed = reference_rows(quick)
        references = [
            r for r in committed if r["scenario"] in chosen and r["controller"] not in ran
        ]
    report.add_scores(rows, references)
    shown = rows + (references if with_reference else [])
    summary = report.summarise(shown, n_boot=n_boot)
    result = BenchResult(shown, summary, traces, Path(out) if out else None)
    if out is not None:
        _write(result, quick, wall, sorted(ran))
    return result


def _provenance(quick: bool, wall: float, ran: list[str]) -> dict[str, Any]:
    import numpy as np

    return {
        "quick": quick,
        "wall_time_s": round(wall, 1),
        "controllers_run": ran,
        "fin_rate_limit_dps": FIN_RATE_LIMIT_DPS,
        "quick_duration_s": QUICK_DURATION_S if quick else None,
        "seed_ranges": {k: list(v) for k, v in SEED_RANGES.items()},
        "scenarios": {
            k: {
                "description": s.description,
                "env_kwargs": dict(s.env_kwargs),
                "seeds": episode_seeds(s, quick),
                "reproduction": s.reproduction,
            }
            for k, s in SUITE.items()
        },
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
        },
    }


def _write(result: BenchResult, quick: bool, wall: float, ran: list[str]) -> None:
    from auv_bench import figures, report
    from auv_bench.runner import reference_matrices

    out = result.out
    assert out is not None
    out.mkdir(parents=True, exist_ok=True)
    report.write_csv(result.rows, out / "metrics.csv")
    meta = _provenance(quick, wall, ran)
    report.write_summary(result.summary, out / "summary.json", run=meta)
    preamble = report.protocol_note()
    report.write_tables(result.summary, out / "table.md", preamble)
    figures.profile_figure(result.summary, out / "fig_profile.png")
    figures.scores_figure(result.summary, out / "fig_scores.png")
    if not quick:  # the shipped agents' training curves (from their metadata), beside their rows
        from auv_bench.controllers import RL_AGENTS
        from auv_env.rl import agents_dir

        names = {name: folder for name, folder in RL_AGENTS.items() if name in ran}
        if names:
            figures.learning_curves(agents_dir(), out / "learning_curves.png", names)
    if result.traces:  # the reproduction rows' traces (an RL agent's shipped seed)
        traces = {(scen, ctrl): tr for (scen, ctrl, _, _), tr in result.traces.items()}
        a_d, b_d = reference_matrices()
        figures.make_figures(traces, [], a_d, b_d, out, QUICK_DURATION_S if quick else None)


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="auv-bench",
        description="The AUVAttitude-v0 benchmark: every controller (or yours) through the "
        "protocol's test episodes, scored, with bootstrap intervals, tables and figures. "
        "`auv-bench robustness` sweeps every controller over growing stressors (its own --help).",
    )
    p.add_argument("--quick", action="store_true", help="short version (about a minute)")
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (default: results/ or results/quick/)"
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the jobs as Ray tasks (needs the [ray] extra): at ADDRESS, or without it on "
        "RAY_ADDRESS or a new local Ray",
    )
    p.add_argument(
        "--policy",
        action="append",
        default=[],
        metavar="[NAME=]MODULE:FACTORY",
        help="your controller: FACTORY(env) returns an object with the SB3 predict contract "
        "(repeatable); its rows are put beside the committed reference rows",
    )
    p.add_argument(
        "--controllers",
        nargs="*",
        default=None,
        help=f"reference controllers to run (default: all, or none with --policy); of "
        f"{list(REFERENCE_CONTROLLERS)}",
    )
    p.add_argument("--scenarios", nargs="*", default=None, help=f"a subset of {list(SUITE)}")
    p.add_argument(
        "--save-reference",
        action="store_true",
        help="also write metrics.csv and summary.json as the package's reference results",
    )
    p.add_argument(
        "--readme",
        type=Path,
        default=None,
        metavar="PATH",
        help="also put the headline table (all test scenarios) into PATH's generated block "
        "(the project's README.md); table.md keeps every table",
    )
    p.add_argument(
        "--from-rows",
        type=Path,
        default=None,
        metavar="CSV",
        help="run nothing: recompute the statistics, tables and score figures of --out from the "
        "rows of an earlier run (its metrics.csv)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--n-boot", type=int, default=2000, help="bootstrap replications")
    ns = p.parse_args(argv)
    if ns.ray is not None and importlib.util.find_spec("ray") is None:
        p.error(f"--ray {ns.ray!r} needs Ray: pip install 'auv-rkhs-mrac[ray]'")
    if ns.n_boot < 1:
        p.error(f"--n-boot must be >= 1, got {ns.n_boot}")
    for name in ns.controllers or []:
        if name not in REFERENCE_CONTROLLERS:
            p.error(f"--controllers: unknown {name!r}; choose from {list(REFERENCE_CONTROLLERS)}")
    for name in ns.scenarios or []:
        if name not in SUITE:
            p.error(f"--scenarios: unknown {name!r}; choose from {list(SUITE)}")
    return ns


def _from_rows(path: Path, out: Path, n_boot: int) -> BenchResult:
    """The statistics, tables and score figures of an earlier run's rows (its trace figures
    and provenance stay as that run wrote them)."""
    from auv_bench import figures, report

    rows = report.read_rows(path)
    summary = report.summarise(rows, n_boot=n_boot)
    out.mkdir(parents=True, exist_ok=True)
    previous = out / "summary.json"
    run = json.loads(previous.read_text()).get("run") if previous.is_file() else None
    report.write_summary(summary, out / "summary.json", run=run)
    report.write_tables(summary, out / "table.md", report.protocol_note())
    figures.profile_figure(summary, out / "fig_profile.png")
    figures.scores_figure(summary, out / "fig_scores.png")
    return BenchResult(rows, summary, {}, out)


def main(argv: Sequence[str] | None = None) -> int:
    """``auv-bench``: see ``auv-bench --help`` (and ``auv-bench robustness --help``)."""
    # one BLAS thread, set before numpy is first imported (OpenBLAS reads it when it loads): the
    # jobs are small and run one per core; on a loaded machine two BLAS threads made the MRAC's
    # Gram factorisation 10x slower
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["robustness"]:
        from auv_bench import robustness

        return robustness.main(args[1:])
    ns = _parse(args)
    out = ns.out or Path("results") / ("quick" if ns.quick else "")
    sys.path.append(os.getcwd())  # MODULE of --policy may be a file in the current folder
    specs = []
    for item in ns.policy:
        label, _, target = item.rpartition("=") if "=" in item else ("", "", item)
        try:
            specs.append(from_factory(target, name=label or None))
        except ValueError as err:
            print(f"auv-bench: error: {err}", file=sys.stderr)
            return 2
    if ns.from_rows is not None:
        result = _from_rows(ns.from_rows, out, ns.n_boot)
    else:
        result = evaluate(
            controllers=ns.controllers,
            scenarios=ns.scenarios,
            quick=ns.quick,
            out=out,
            ray=ns.ray,
            progress=not ns.no_progress,
            n_boot=ns.n_boot,
            extra_specs=specs,
        )
    if ns.save_reference:
        from auv_bench import report

        ref = reference_dir(ns.quick)
        ref.mkdir(parents=True, exist_ok=True)
        ran = [r for r in result.rows if r["controller"] in REFERENCE_CONTROLLERS]
        report.write_csv(ran, ref / "metrics.csv")
        if ns.quick and (out / "summary.json").is_file():  # the full run keeps it in --out
            shutil.copyfile(out / "summary.json", ref / "summary.json")  # the run's provenance
        print(f"wrote the reference results {ref}/metrics.csv and summary.json")
    if ns.readme is not None:
        from auv_bench import report

        head = "\n".join(report.headline(result.summary)).strip()
        spent = "\n".join(report.budgets(result.summary)).strip()
        report.splice_readme(ns.readme, f"{head}\n\n{spent}")
        print(f"updated the headline and budget tables of {ns.readme}")
    from auv_bench.protocol import TEST_SCENARIOS
    from auv_bench.report import aggregate_table

    print()
    if result.summary["aggregate"]:
        print("\n".join(aggregate_table(result.summary)))
    else:  # a reproduction scenario alone: its tables, but no aggregate score
        print(
            "no aggregate score: it is taken over the test scenarios, and this run had none "
            f"(they are {', '.join(TEST_SCENARIOS)}); the per-scenario tables are in table.md"
        )
    print(f"wrote {out}/metrics.csv, summary.json, table.md and the figures")
    return 0
