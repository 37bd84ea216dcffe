"""Compare RKHS-MRAC, classical MRAC, fixed gain, PPO and SAC on the same seeded episodes.

Every controller runs through one evaluation loop (``auv_env.evaluation.run_episode``) on the
same raw observations, fin limits, sensor noise and seeds; the metrics are those of
``auv_env.evaluation.METRIC_DOC``. Results: ``metrics.csv`` (one row per run), ``summary.json``
(mean and std over seeds), ``table.md``, ``traces.npz`` and the figures ``fig_*.png``.

    python scripts/compare.py --quick          # short version of everything (< ~3 min)
    python scripts/compare.py                  # the full comparison (see README for its wall time)
    python scripts/compare.py --ray [ADDRESS]  # the same runs as Ray tasks (README, "Scale-out")
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import auv_env  # noqa: E402, F401
from auv_env.evaluation import METRIC_DOC, episode_metrics, run_episode  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Args:
    """Command-line arguments."""

    out: Path = ROOT / "results"  # where results go
    quick: bool = False  # short episodes, one seed, small sweep
    seeds: int = 3  # seeds per (controller, scenario)
    controllers: list[str] = field(default_factory=list)  # subset (default: all available)
    scenarios: list[str] = field(default_factory=list)  # subset (default: all)
    agents: Path = ROOT / "agents"  # shipped RL agents
    sweep: list[int] = field(default_factory=lambda: [243, 729, 1458, 4374])
    ray: str | None = None  # None: in-process; "": Ray's default (RAY_ADDRESS or local); address


def parse_args(argv: list[str] | None = None) -> Args:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: results/, or results/quick/ with --quick)",
    )
    p.add_argument("--quick", action="store_true", help="short version of everything (smoke test)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per controller and scenario")
    p.add_argument("--controllers", nargs="*", default=[], help=f"subset of {list(CONTROLLERS)}")
    p.add_argument("--scenarios", nargs="*", default=[], help=f"subset of {list(SCENARIOS)}")
    p.add_argument(
        "--agents", type=Path, default=Args.agents, help="directory of the shipped agents"
    )
    p.add_argument(
        "--sweep",
        type=int,
        nargs="*",
        default=[243, 729, 1458, 4374],
        help="numbers of kernel centres for the Fig. 1 sweep (empty: skip)",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run every episode and sweep point as a Ray task (needs the [ray] extra): on the "
        "cluster at ADDRESS ('auto', 'HOST:6379', 'ray://HOST:10001'), or without ADDRESS on "
        "the cluster in RAY_ADDRESS if set, else on a new local Ray. Default: in-process",
    )
    ns = p.parse_args(argv)
    if ns.seeds < 1:
        p.error(f"--seeds must be >= 1, got {ns.seeds}")
    for name in ns.controllers:
        if name not in CONTROLLERS:
            p.error(f"--controllers: unknown {name!r}; choose from {list(CONTROLLERS)}")
    for name in ns.scenarios:
        if name not in SCENARIOS:
            p.error(f"--scenarios: unknown {name!r}; choose from {list(SCENARIOS)}")
    if ns.ray is not None and importlib.util.find_spec("ray") is None:
        p.error(f"--ray {ns.ray!r} needs Ray: pip install 'auv-rkhs-mrac[ray]' (or omit --ray)")
    out = ns.out if ns.out is not None else (Args.out / "quick" if ns.quick else Args.out)
    return Args(
        out=out,
        quick=ns.quick,
        seeds=ns.seeds,
        controllers=ns.controllers,
        scenarios=ns.scenarios,
        agents=ns.agents,
        sweep=ns.sweep,
        ray=ns.ray,
    )


# ----------------------------------------------------------------------------- scenarios
#: name -> (env kwargs, reset options, description). The last four are out of distribution for
#: the RL agents (trained on ``random`` with the nominal vt690_rev12, +-1 % buoyancy, no noise).
SCENARIOS: dict[str, tuple[dict, dict, str]] = {
    "paper-exp1": (
        dict(scenario="paper-exp1"),
        {},
        "paper experiment 1: +-5 deg pitch, +-10 deg yaw, +1 %",
    ),
    "paper-exp2": (dict(scenario="paper-exp2"), {}, "experiment 2: buoyancy +1 % -> -1 % at 650 s"),
    "random": (
        dict(scenario="random"),
        {},
        "the RL training distribution (random steps and events)",
    ),
    "buoyancy-2pct": (
        dict(scenario="paper-exp2"),
        {"buoyancy": [[0.0, 0.02], [650.0, -0.02]]},
        "OOD: +2 % -> -2 % at 650 s",
    ),
    "vt690-avl": (
        dict(scenario="paper-exp2", vehicle="vt690_avl"),
        {},
        "OOD: the AVL coefficient set as a different vehicle",
    ),
    "hydro-30pct": (
        dict(scenario="paper-exp2", hydro_perturbation=0.3),
        {},
        "OOD: every hydrodynamic coefficient x U(0.7, 1.3), per seed",
    ),
    "sensor-noise": (
        dict(scenario="paper-exp2", sensor_noise=2.0),
        {},
        "OOD: sensor noise 0.4 deg, 0.4 deg/s, 0.02 m/s (1 sigma)",
    ),
}


# ----------------------------------------------------------------------------- controllers
def _mrac(kind: str, **settings):
    def build(env, args: Args):
        import controllers

        cls = {
            "rkhs": controllers.RKHSMRAC,
            "classic": controllers.ClassicMRAC,
            "fixed": controllers.FixedGain,
        }[kind]
        return cls.from_env(env, **settings)

    return build


def _rl(algo: str):
    def build(env, args: Args):
        from auv_env.rl import RLPolicy

        directory = args.agents / algo
        if not (directory / "model.zip").exists():
            raise FileNotFoundError(
                f"no shipped {algo} agent in {directory} (train: scripts/train_rl.py --train)"
            )
        return RLPolicy.load(algo, directory)

    return build


CONTROLLERS = {
    "rkhs-mrac (paper)": _mrac("rkhs", n_centers=1458),
    # best of a small search on shortened paper-exp2 and random episodes (README, "Tuning"):
    # the paper's grid and kernel with a 4x larger adaptation gain gamma_f
    "rkhs-mrac (best)": _mrac("rkhs", n_centers=1458, gamma_f=80.0),
    "classic-mrac": _mrac("classic"),
    "fixed-gain": _mrac("fixed"),
    "ppo": _rl("ppo"),
    "sac": _rl("sac"),
}


def _function_estimate(policy, state, obs):
    """f_hat at the current kernel input, with the state the policy will use next (f_hat = 0
    before the first step, as the coefficients start at zero)."""
    if state is None:
        return np.zeros(3)
    return policy.f_hat(state, policy.kernel_input(obs))


def _has_f_hat(policy) -> bool:
    return getattr(policy, "basis", None) is not None


def reference_matrices():
    """The common reference model (the MRAC controllers' default reference model (7), exactly
    discretised over the 0.1 s step) as (A_d, B_d): every controller is measured against it.
    Computed once per process (a plain dict cache: Ray ships this script's functions by value)."""
    import controllers

    if not _REFERENCE:
        env = gym.make("AUVAttitude-v0")
        reference = controllers.FixedGain.from_env(env).discrete_reference
        _REFERENCE.update(a_d=reference.a_d, b_d=reference.b_d_r)
    return _REFERENCE["a_d"], _REFERENCE["b_d"]


_REFERENCE: dict = {}


# ----------------------------------------------------------------------------- running
def _shorten(scen: str, options: dict, duration: float | None) -> dict:
    """Options for a shortened run (``--quick``): the buoyancy change moves to mid-run."""
    if duration is None:
        return options
    options["duration_s"] = 200.0 if scen == "random" else duration
    if scen not in ("paper-exp1", "random"):
        before, after = (
            (options["buoyancy"][0][1], options["buoyancy"][-1][1])
            if "buoyancy" in options
            else (0.01, -0.01)
        )
        options["buoyancy"] = [[0.0, before], [duration / 2, after]]
    return options


def _duration(args: Args) -> float | None:
    """Episode length of the shortened runs (``--quick``), None for the full scenarios."""
    return 300.0 if args.quick else None


class ControllerUnavailable(Exception):
    """A controller whose files (shipped agent, search result) are missing: its runs are skipped."""


def _build_controller(name: str, env, args: Args):
    try:
        return CONTROLLERS[name](env, args)
    except FileNotFoundError as err:
        raise ControllerUnavailable(str(err)) from err


def run_one(scenario: str, controller: str, seed: int, settings: Args) -> tuple[dict, object]:
    """One seeded episode of ``controller`` on ``scenario``: its metrics row and, for seed 0
    (the figures' seed), its trace (None for the others).

    Builds its env and controller from names, so it runs the same in-process and as a Ray task.

    :raises ControllerUnavailable: the controller's files are missing.
    """
    env_kwargs, options, _ = SCENARIOS[scenario]
    options = _shorten(scenario, dict(options), _duration(settings))
    env = gym.make("AUVAttitude-v0", **env_kwargs)
    try:
        policy = _build_controller(controller, env, settings)
        est = _function_estimate if _has_f_hat(policy) else None
        t0 = time.perf_counter()
        trace = run_episode(env, policy, seed=seed, options=options, function_estimate=est)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    m = episode_metrics(trace, *reference_matrices())
    row = {"scenario": scenario, "controller": controller, "seed": seed, "wall_s": wall, **m}
    return row, (trace if seed == 0 else None)


def _episode_task(scenario: str, controller: str, seed: int, settings: Args):
    """:func:`run_one`, or ``(None, reason)`` when the controller is unavailable."""
    try:
        return run_one(scenario, controller, seed, settings)
    except ControllerUnavailable as err:
        return None, str(err)


def sweep_point(n_centers: int, settings: Args) -> dict:
    """Fig. 1, one point: state and function error norms of the RKHS-MRAC with ``n_centers``
    grid centres on paper-exp1 (seed 0)."""
    import controllers

    duration = _duration(settings)
    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=n_centers)
    options = {"duration_s": duration} if duration else {}
    trace = run_episode(env, policy, seed=0, options=options, function_estimate=_function_estimate)
    env.close()
    m = episode_metrics(trace, *reference_matrices())
    return {
        "n_centers": policy.n_centres,
        "mean_error_norm_ref": m["mean_error_norm_ref"],
        "mean_function_error": m["mean_function_error"],
        "compute_us_per_step": m["compute_us_per_step"],
    }


def sweep_sizes(args: Args) -> list[int]:
    """The numbers of centres of the Fig. 1 sweep (``--quick`` drops those above 1458)."""
    return [n for n in args.sweep if not (args.quick and n > 1458)]


def warm_up() -> None:
    """Load (or, without a cache, compile) the numba-compiled env and MRAC steps in this process;
    run once per Ray worker."""
    import controllers

    env = gym.make("AUVAttitude-v0")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=27)
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(3):
        action, state = policy.predict(obs, state=state)
        obs, *_ = env.step(action)
    env.close()
    reference_matrices()


@dataclass
class Results:
    """Everything :func:`run_all` computes, in the serial order."""

    rows: list[dict]  # one per (scenario, controller, seed) run, scenario-major
    traces: dict  # (scenario, controller) -> Trace of seed 0
    sweep: list[dict]  # Fig. 1 points, in --sweep order
    bound: dict  # ultimate_bound_check


def run_all(args: Args) -> Results:
    """Every episode, every sweep point and the ultimate-bound check: in this process, or as Ray
    tasks with ``--ray`` (same results, apart from the timing columns).

    The sweep and bound runs are submitted first because they are the longest (better packing
    on Ray); the results are put back in the serial order."""
    from auv_env.parallel import run_in_order

    seeds = list(range(1 if args.quick else args.seeds))
    names = args.controllers or list(CONTROLLERS)
    episodes = [
        (scen, name, seed)
        for scen in args.scenarios or list(SCENARIOS)
        for name in names
        for seed in seeds
    ]
    sizes = sweep_sizes(args) if args.sweep else []
    calls = [(ultimate_bound_check, (args,))]
    calls += [(sweep_point, (n, args)) for n in sizes]
    calls += [(_episode_task, (*episode, args)) for episode in episodes]
    results = run_in_order(calls, ray_address=args.ray, warm_up=warm_up)
    bound = _print_bound(next(results))
    sweep = [_print_sweep(next(results)) for _ in sizes]
    rows, traces, skipped = [], {}, set()
    for (scen, name, seed), (row, trace) in zip(episodes, results, strict=True):
        if row is None:
            if (scen, name) not in skipped:
                print(f"  skip {name}: {trace}", file=sys.stderr)
            skipped.add((scen, name))
            continue
        rows.append(row)
        if trace is not None:
            traces[(scen, name)] = trace
        print(
            f"{scen:14s} {name:18s} seed {seed}: ||e|| {row['mean_error_norm_ref']:.4f} "
            f"rms pitch {row['rms_pitch_deg']:.2f} yaw {row['rms_yaw_deg']:.2f} deg "
            f"({row['wall_s']:.1f} s)",
            flush=True,
        )
    return Results(rows, traces, sweep, bound)


def _print_sweep(point: dict) -> dict:
    print(
        f"sweep N={point['n_centers']}: ||e|| {point['mean_error_norm_ref']:.4f}, "
        f"||f~|| {point['mean_function_error']:.4f}",
        flush=True,
    )
    return point


def ultimate_bound_check(args: Args) -> dict:
    """The dead-zone bound (16) with C from Corollary 1 and from the sampled true f, along the
    paper-exp1 trajectory of the paper-setting RKHS-MRAC, next to the tracking error reached."""
    import dataclasses

    import controllers

    env = gym.make("AUVAttitude-v0", scenario="paper-exp1")
    policy = controllers.RKHSMRAC.from_env(env, n_centers=1458)
    options = {"duration_s": 300.0} if args.quick else {}
    obs, info = env.reset(seed=0, options=options)
    state, start, done = None, np.array([True]), False
    z, f, e = [], [], []
    while not done:
        action, state = policy.predict(obs[None, :], state=state, episode_start=start)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action[0])
        done = terminated or truncated
        z.append(policy.kernel_input(obs))
        f.append(info["f_true"].copy())
        e.append(np.linalg.norm(policy.tracking_error(state, obs)))
    z, f, e = np.array(z), np.array(f), np.array(e)
    bound = policy.ultimate_bound(z[::5], f_samples=f[::5])
    # Corollary 1 over the class B_R with R the RKHS-norm bound the controller's projection uses
    apriori = policy.ultimate_bound(z[::5])
    out = dataclasses.asdict(bound)
    out.update(
        {
            "rkhs_norm_R_used_for_apriori": apriori.rkhs_norm_bound,
            "c_apriori": apriori.c_apriori,
            "dead_zone_apriori": apriori.dead_zone_apriori,
            "ultimate_bound_apriori": apriori.ultimate_bound_apriori,
            "max_error_second_half": float(np.max(e[e.size // 2 :])),
            "mean_error": float(np.mean(e)),
        }
    )
    return out


def _print_bound(out: dict) -> dict:
    print(
        f"ultimate bound: dead zone used {out['dead_zone']:.4g}; (16) needs >= "
        f"{out['dead_zone_empirical']:.4g} (empirical C = {out['c_empirical']:.4g}) or >= "
        f"{out['dead_zone_apriori']:.4g} (Corollary 1, R = "
        f"{out['rkhs_norm_R_used_for_apriori']:.3g}); "
        f"max ||e|| over the second half {out['max_error_second_half']:.4g}",
        flush=True,
    )
    return out


# ----------------------------------------------------------------------------- outputs
def summarise(rows: list[dict]) -> dict:
    summary: dict = {}
    for row in rows:
        key = f"{row['scenario']}|{row['controller']}"
        summary.setdefault(key, {k: [] for k in METRIC_DOC})
        for k in METRIC_DOC:
            summary[key][k].append(row[k])
    out = {}
    for key, metrics in summary.items():
        scen, ctrl = key.split("|")
        out.setdefault(scen, {})[ctrl] = {
            k: {
                "mean": float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("nan"),
                "std": float(np.nanstd(v)) if np.any(np.isfinite(v)) else float("nan"),
                "n": len(v),
            }
            for k, v in metrics.items()
        }
    return out


TABLE_METRICS = [
    "mean_error_norm_ref",
    "rms_pitch_deg",
    "rms_yaw_deg",
    "overshoot_pitch_pct",
    "settling_yaw_s",
    "event_peak_pitch_dev_deg",
    "event_recovery_s",
    "rms_fin_deg",
    "saturated_fraction",
    "mean_function_error",
    "compute_us_per_step",
]


def _fmt(stat: dict) -> str:
    mean, std = stat["mean"], stat["std"]
    if not np.isfinite(mean):
        return "-"
    digits = 4 if abs(mean) < 1 else 2 if abs(mean) < 100 else 0
    return f"{mean:.{digits}f} ± {std:.{digits}f}" if stat["n"] > 1 else f"{mean:.{digits}f}"


def write_table(
    summary: dict,
    path: Path,
    training_note: str,
    sweep: list[dict] | None = None,
    bound: dict | None = None,
) -> None:
    lines = [
        "# RKHS-MRAC vs PPO/SAC on AUVAttitude-v0",
        "",
        "Mean ± std over seeds (std 0 where the scenario and controller are deterministic). "
        "Lower is better for every column. Units and definitions: `auv_env.evaluation.METRIC_DOC`.",
        "",
        training_note,
        "",
    ]
    for scen, ctrls in summary.items():
        lines += [
            f"## {scen}: {SCENARIOS[scen][2]}",
            "",
            "| controller | " + " | ".join(TABLE_METRICS) + " |",
            "|---" * (len(TABLE_METRICS) + 1) + "|",
        ]
        best = {}
        for metric in TABLE_METRICS:
            vals = {
                c: s[metric]["mean"] for c, s in ctrls.items() if np.isfinite(s[metric]["mean"])
            }
            if vals and metric not in ("compute_us_per_step",):
                best[metric] = min(vals, key=vals.get)
        for ctrl, stats in ctrls.items():
            cells = []
            for metric in TABLE_METRICS:
                cell = _fmt(stats[metric])
                cells.append(f"**{cell}**" if best.get(metric) == ctrl else cell)
            lines.append(f"| {ctrl} | " + " | ".join(cells) + " |")
        lines.append("")
    if sweep:
        lines += [
            "## Error against the number of kernel centres (paper-exp1, Fig. 1)",
            "",
            "| N | mean ‖e‖ | mean ‖f̂ − f‖ | µs per predict |",
            "|---|---|---|---|",
        ]
        lines += [
            f"| {r['n_centers']} | {r['mean_error_norm_ref']:.5f} | "
            f"{r['mean_function_error']:.5f} | {r['compute_us_per_step']:.0f} |"
            for r in sweep
        ]
        lines.append("")
    if bound:
        lines += [
            "## Dead zone and ultimate bound (16), Corollary 1 (paper-exp1, RKHS-MRAC paper)",
            "",
            f"- ||PB|| = {bound['pb_norm']:.4g}, lambda_min(Q) = {bound['lambda_min_q']:.4g}, "
            f"level-set factor sqrt(lambda_max(P)/lambda_min(P)) = {bound['level_set_factor']:.4g}",
            f"- sup over {bound['n_samples']} trajectory samples of the power function: "
            f"P_s = {bound['sup_power_function']:.4g}, operator-valued "
            f"{bound['sup_operator_power_function']:.4g} (<= sqrt(k(0) lambda_max(Bk)) = "
            f"{np.sqrt(0.1 * 1.5):.4g})",
            f"- empirical C = max ||f - f_N*|| = {bound['c_empirical']:.4g} "
            f"({bound['comparison']} comparison element, ||f_N*||_H = "
            f"{bound['comparison_rkhs_norm']:.4g}) -> dead zone (16) >= "
            f"{bound['dead_zone_empirical']:.4g}",
            f"- a priori C (Corollary 1, R = {bound['rkhs_norm_R_used_for_apriori']:.4g}) = "
            f"{bound['c_apriori']:.4g} -> dead zone (16) >= {bound['dead_zone_apriori']:.4g}",
            f"- dead zone used: {bound['dead_zone']:.4g}; tracking error reached: max ||e|| over "
            f"the second half {bound['max_error_second_half']:.4g}, mean {bound['mean_error']:.4g}",
            f"- ultimate bound on ||e|| implied by the empirical C (dead zone x level-set factor): "
            f"{bound['ultimate_bound_empirical']:.4g}",
            "",
        ]
    path.write_text("\n".join(lines))


def training_note(args: Args) -> str:
    notes = []
    for algo in ("ppo", "sac"):
        meta = args.agents / algo / "metadata.json"
        if meta.exists():
            data = json.loads(meta.read_text())
            hw = data.get("hardware", {})
            cpus = hw.get("logical_cpus", "?") if isinstance(hw, dict) else hw
            notes.append(
                f"{algo.upper()}: {data.get('timesteps', '?'):,} env steps, "
                f"{data.get('wall_time_s', float('nan')) / 60:.0f} min on {cpus} shared CPU cores "
                f"(1 torch thread), seed {data.get('seed', '?')}"
            )
    mrac = (
        "MRAC controllers: no training; they adapt online within each episode from the design "
        "model (A, B) of eq. (27)."
    )
    found = "; ".join(notes) if notes else "no RL agents found"
    return "Training compute: " + found + ". " + mrac


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    results = run_all(args)
    rows, traces, sweep, bound = results.rows, results.traces, results.sweep, results.bound
    a_d, b_d = reference_matrices()
    summary = summarise(rows)
    with open(args.out / "metrics.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    wall = time.perf_counter() - t_start
    (args.out / "summary.json").write_text(
        json.dumps(
            {
                "summary": summary,
                "centers_sweep": sweep,
                "ultimate_bound": bound,
                "wall_time_s": wall,
                "quick": args.quick,
                "metric_doc": METRIC_DOC,
                "scenarios": {k: v[2] for k, v in SCENARIOS.items()},
            },
            indent=1,
        )
    )
    write_table(summary, args.out / "table.md", training_note(args), sweep, bound)
    np.savez_compressed(
        args.out / "traces.npz",
        **{
            f"{scen}|{ctrl}|{k}": v
            for (scen, ctrl), tr in traces.items()
            for k, v in tr.to_arrays().items()
        },
    )
    from figures import make_figures

    make_figures(traces, sweep, a_d, b_d, args.out)
    print(f"\nwrote {args.out}/table.md, summary.json, metrics.csv, traces.npz, fig_*.png")
    print(f"wall time {wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    raise SystemExit(main())
