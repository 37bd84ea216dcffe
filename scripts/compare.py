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
    def build(env, args: Args, **extra):
        import controllers

        cls = {
            "rkhs": controllers.RKHSMRAC,
            "classic": controllers.ClassicMRAC,
            "fixed": controllers.FixedGain,
        }[kind]
        return cls.from_env(env, **settings, **extra)

    return build


#: RL controllers of the table -> their folder under --agents (agents/<folder>/, with every
#: training seed's policy in seeds/seed<k>/); each training seed runs on every episode seed
RL_AGENTS = {"ppo": "ppo", "sac": "sac", "ppo-adaptive": "ppo_adaptive"}


def _rl(name: str):
    def build(env, args: Args, training_seed: int | None = None):
        from auv_env.rl import RLPolicy, load_metadata

        directory = args.agents / RL_AGENTS[name]
        if training_seed is not None:
            directory = directory / "seeds" / f"seed{training_seed}"
        if not (directory / "policy.json").exists():
            raise FileNotFoundError(
                f"no shipped {name} agent in {directory} (train and ship: scripts/train_rl.py "
                f"--train --agent {RL_AGENTS[name]} --seeds 0 1 2 --ship-to {directory})"
            )
        return RLPolicy.load(load_metadata(args.agents / RL_AGENTS[name])["algo"], directory)

    return build


def training_seeds(name: str, args: Args) -> list[int | None]:
    """The training seeds whose policies a controller runs: every shipped seed for an RL
    agent (None if the folder has no per-seed policies), [None] for the others."""
    if name not in RL_AGENTS:
        return [None]
    folder = args.agents / RL_AGENTS[name]
    found = sorted(
        int(p.parent.name[len("seed") :]) for p in folder.glob("seeds/seed*/policy.json")
    )
    return found or [None]


def shipped_seed(name: str, args: Args) -> int | None:
    """The training seed of the agent shipped at agents/<folder>/ (the figures show it)."""
    path = args.agents / RL_AGENTS.get(name, "-") / "metadata.json"
    return json.loads(path.read_text()).get("shipped_seed") if path.is_file() else None


#: the committed result of ``scripts/search.py --target mrac``: the "rkhs-mrac (best)" settings
SEARCH_RESULT = ROOT / "results" / "search" / "mrac.json"


def _searched_mrac(path: Path):
    """RKHSMRAC.from_env with the best settings of a search. The file is read once, when this
    script loads, so Ray tasks carry the settings (a small dict), not the file."""
    kwargs = json.loads(path.read_text())["best"]["controller_kwargs"] if path.is_file() else None

    def build(env, args: Args, **extra):
        if kwargs is None:
            raise FileNotFoundError(
                f"no search result {path}; regenerate it with: python scripts/search.py "
                "--target mrac (README, 'Tuning')"
            )
        return _mrac("rkhs", **kwargs)(env, args, **extra)

    return build


CONTROLLERS = {
    # the paper's law only (no projection, gain box, hedging or leakage: strict_paper=True)
    "rkhs-mrac (paper)": _mrac("rkhs", n_centers=1458, strict_paper=True),
    # the paper's settings with this package's safeguards on (the RKHSMRAC defaults)
    "rkhs-mrac (defaults)": _mrac("rkhs", n_centers=1458),
    # best of the Ray Tune/Optuna search of scripts/search.py on held-out seeds and shortened
    # episodes (README, "Tuning"), read from its committed result
    "rkhs-mrac (best)": _searched_mrac(SEARCH_RESULT),
    "classic-mrac": _mrac("classic"),
    "fixed-gain": _mrac("fixed"),
    "ppo": _rl("ppo"),
    "sac": _rl("sac"),
    "ppo-adaptive": _rl("ppo-adaptive"),
}
#: Fairness: in these scenarios the model-based controllers design from the nominal vehicle
#: (the RL agents only ever saw vt690_rev12), not from the scenario's true coefficients.
DESIGN_VEHICLE = {"vt690-avl": "vt690_rev12"}
#: Controllers whose design takes the env's sensor noise (the noise-aware dead zone).
NOISE_AWARE = ("rkhs-mrac (paper)", "rkhs-mrac (defaults)", "rkhs-mrac (best)", "classic-mrac")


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


def _build_controller(
    name: str, env, args: Args, training_seed: int | None = None, scenario: str = ""
):
    """The controller ``name``: an RL agent's training seed, or a model-based controller
    designed from the nominal vehicle (DESIGN_VEHICLE) and, for the noise-aware ones, from the
    env's sensor noise (as a user who knows their sensor would)."""
    try:
        if name in RL_AGENTS:
            return CONTROLLERS[name](env, args, training_seed)
        design_env = env
        if scenario in DESIGN_VEHICLE:
            design_env = gym.make("AUVAttitude-v0", vehicle=DESIGN_VEHICLE[scenario])
        noise = float(SCENARIOS[scenario][0].get("sensor_noise", 0.0)) if scenario else 0.0
        if noise > 0 and name in NOISE_AWARE:
            return CONTROLLERS[name](design_env, args, sensor_noise=noise)
        return CONTROLLERS[name](design_env, args)
    except FileNotFoundError as err:
        raise ControllerUnavailable(str(err)) from err


def run_one(
    scenario: str,
    controller: str,
    seed: int,
    settings: Args,
    training_seed: int | None = None,
    keep_trace: bool | None = None,
) -> tuple[dict, object]:
    """One seeded episode of ``controller`` (for an RL agent: of its ``training_seed``) on
    ``scenario``: its metrics row and, for seed 0 (the figures' seed) or ``keep_trace``, its
    trace (None for the others).

    Builds its env and controller from names, so it runs the same in-process and as a Ray task.

    :raises ControllerUnavailable: the controller's files are missing.
    """
    env_kwargs, options, _ = SCENARIOS[scenario]
    options = _shorten(scenario, dict(options), _duration(settings))
    env = gym.make("AUVAttitude-v0", **env_kwargs)
    try:
        policy = _build_controller(controller, env, settings, training_seed, scenario)
        est = _function_estimate if _has_f_hat(policy) else None
        t0 = time.perf_counter()
        trace = run_episode(env, policy, seed=seed, options=options, function_estimate=est)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    m = episode_metrics(trace, *reference_matrices())
    row = {
        "scenario": scenario,
        "controller": controller,
        "seed": seed,
        "training_seed": "" if training_seed is None else training_seed,
        "wall_s": wall,
        **m,
    }
    keep = seed == 0 if keep_trace is None else keep_trace
    return row, (trace if keep else None)


def _episode_task(
    scenario: str,
    controller: str,
    seed: int,
    settings: Args,
    training_seed: int | None = None,
    keep_trace: bool | None = None,
):
    """:func:`run_one`, or ``(None, reason)`` when the controller is unavailable."""
    try:
        return run_one(scenario, controller, seed, settings, training_seed, keep_trace)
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
    episodes = []
    for scen in args.scenarios or list(SCENARIOS):
        for name in names:
            shown = shipped_seed(name, args)
            for tseed in training_seeds(name, args):
                # the figures show the shipped training seed's episode 0
                trace = tseed is None or tseed == shown
                episodes += [(scen, name, seed, tseed, trace and seed == 0) for seed in seeds]
    sizes = sweep_sizes(args) if args.sweep else []
    calls = [(ultimate_bound_check, (args,))]
    calls += [(sweep_point, (n, args)) for n in sizes]
    calls += [
        (_episode_task, (scen, name, seed, args, tseed, keep))
        for scen, name, seed, tseed, keep in episodes
    ]
    results = run_in_order(calls, ray_address=args.ray, warm_up=warm_up)
    bound = _print_bound(next(results))
    sweep = [_print_sweep(next(results)) for _ in sizes]
    rows, traces, skipped = [], {}, set()
    for (scen, name, seed, tseed, _), (row, trace) in zip(episodes, results, strict=True):
        if row is None:
            if (scen, name) not in skipped:
                print(f"  skip {name}: {trace}", file=sys.stderr)
            skipped.add((scen, name))
            continue
        rows.append(row)
        if trace is not None:
            traces[(scen, name)] = trace
        trained = "" if tseed is None else f" (training seed {tseed})"
        print(
            f"{scen:14s} {name:18s} seed {seed}{trained}: return {row['episode_return']:.0f} "
            f"||e|| {row['mean_error_norm_ref']:.4f} rms pitch {row['rms_pitch_deg']:.2f} "
            f"yaw {row['rms_yaw_deg']:.2f} deg ({row['wall_s']:.1f} s)",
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
    """Mean and std of every metric per (scenario, controller).

    Model-based controllers: over episode seeds. RL agents: each training seed is first
    averaged over the episode seeds (all controllers run the same episode seeds), then mean
    and std are taken over training seeds (``n`` counts training seeds), as RL papers report."""
    groups: dict = {}
    for row in rows:
        key = (row["scenario"], row["controller"])
        groups.setdefault(key, {}).setdefault(row.get("training_seed", ""), []).append(row)
    out: dict = {}
    for (scen, ctrl), by_seed in groups.items():
        trained = list(by_seed) != [""]
        stats = {}
        for k in METRIC_DOC:
            if trained:
                values = [_nanmean([r[k] for r in runs]) for runs in by_seed.values()]
            else:
                values = [r[k] for r in by_seed[""]]
            values = np.asarray(values, dtype=float)
            finite = np.any(np.isfinite(values))
            stats[k] = {
                "mean": float(np.nanmean(values)) if finite else float("nan"),
                "std": float(np.nanstd(values)) if finite else float("nan"),
                "n": len(values),
            }
        stats["n_training_seeds"] = len(by_seed) if trained else 0
        out.setdefault(scen, {})[ctrl] = stats
    return out


def _nanmean(values: list[float]) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.nanmean(values)) if np.any(np.isfinite(values)) else float("nan")


def aggregate(rows: list[dict], n_boot: int = 2000) -> dict:
    """Across scenarios, per controller: the interquartile mean (IQM) with a 95 % stratified
    bootstrap confidence interval (Agarwal et al. 2021, rliable) of two scores per run:
    the env return per step (the RL objective, in [-0.15, 1]) and the tracking error
    ``mean_error_norm_ref``. A run is one (training seed, episode seed) pair; the bootstrap
    resamples runs within each scenario."""
    from auv_env.stats import iqm_interval

    scenarios = sorted({r["scenario"] for r in rows})
    out: dict = {}
    for ctrl in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == ctrl]
        if {r["scenario"] for r in mine} != set(scenarios):
            continue  # the aggregate needs every scenario
        per_scen = [[r for r in mine if r["scenario"] == s] for s in scenarios]
        n_runs = min(len(runs) for runs in per_scen)
        entry = {"scenarios": scenarios, "runs_per_scenario": n_runs}
        for score, fn in (
            ("return_per_step", lambda r: r["episode_return"] / r["steps"]),
            ("mean_error_norm_ref", lambda r: r["mean_error_norm_ref"]),
        ):
            matrix = np.array([[fn(r) for r in runs[:n_runs]] for runs in per_scen]).T
            entry[score] = iqm_interval(matrix, n_boot=n_boot, seed=0)
        out[ctrl] = entry
    return out


TABLE_METRICS = [
    "episode_return",
    "mean_error_norm_ref",
    "rms_pitch_deg",
    "rms_yaw_deg",
    "overshoot_pitch_pct",
    "settling_yaw_s",
    "event_peak_pitch_dev_deg",
    "event_recovery_s",
    "rms_fin_deg",
    "mean_fin_rate_dps",
    "saturated_fraction",
    "mean_function_error",
    "compute_us_per_step",
]


#: Columns where higher is better (all others: lower is better).
HIGHER_IS_BETTER = ("episode_return",)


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
    aggregates: dict | None = None,
) -> None:
    lines = [
        "# RKHS-MRAC vs PPO/SAC on AUVAttitude-v0",
        "",
        "Model-based controllers: mean ± std over episode seeds (std 0 where the scenario and "
        "the controller are deterministic). RL agents (marked with their number of training "
        "seeds): each training seed averaged over the same episode seeds, then mean ± std over "
        "training seeds. `episode_return` is the env's own reward summed over the episode (the "
        "RL training objective, before any shaping; higher is better); lower is better for "
        "every other column. Units and definitions: `auv_env.evaluation.METRIC_DOC`.",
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
                pick = max if metric in HIGHER_IS_BETTER else min
                best[metric] = pick(vals, key=vals.get)
        for ctrl, stats in ctrls.items():
            cells = []
            for metric in TABLE_METRICS:
                cell = _fmt(stats[metric])
                cells.append(f"**{cell}**" if best.get(metric) == ctrl else cell)
            label = ctrl + (
                f" ({stats['n_training_seeds']} seeds)" if stats.get("n_training_seeds") else ""
            )
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    if aggregates:
        lines += [
            "## Aggregate over scenarios: interquartile mean, 95 % stratified bootstrap CI",
            "",
            "A run is one (training seed, episode seed) pair; scores per run: env return per "
            "step (higher is better, max 1) and mean ‖e‖ against the reference model (lower is "
            "better). Computed as rliable's IQM and stratified bootstrap "
            "(`auv_env.stats.iqm_interval`).",
            "",
        ]
        lines += _aggregate_lines(aggregates, return_digits=4, with_runs=True)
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


#: The README's compact columns: (metric, header, digits)
README_COLUMNS = [
    ("episode_return", "env return", 0),
    ("mean_error_norm_ref", "‖e‖ vs ref. model", 4),
    ("rms_pitch_deg", "RMS pitch (°)", 2),
    ("rms_yaw_deg", "RMS yaw (°)", 2),
    ("event_peak_pitch_dev_deg", "event peak (°)", 2),
    ("event_recovery_s", "recovery (s)", 1),
    ("mean_fin_rate_dps", "fin rate (°/s)", 1),
    ("saturated_fraction", "saturated", 3),
]


def _aggregate_lines(aggregates: dict, return_digits: int, with_runs: bool) -> list[str]:
    """The aggregate as a markdown table: IQM [95 % CI] of the return per step and of ‖e‖."""
    runs = " runs per scenario |" if with_runs else ""
    lines = [
        f"| controller |{runs} IQM return per step [95 % CI] | IQM mean ‖e‖ [95 % CI] |",
        "|---|---|---|" + ("---|" if with_runs else ""),
    ]
    d = return_digits
    for ctrl, agg in aggregates.items():
        r, e = agg["return_per_step"], agg["mean_error_norm_ref"]
        count = f" {agg['runs_per_scenario']} |" if with_runs else ""
        lines.append(
            f"| {ctrl} |{count} {r['iqm']:.{d}f} [{r['low']:.{d}f}, {r['high']:.{d}f}] | "
            f"{e['iqm']:.4f} [{e['low']:.4f}, {e['high']:.4f}] |"
        )
    return lines + [""]


def write_readme_tables(summary: dict, aggregates: dict, path: Path) -> None:
    """The README's per-scenario tables (fewer columns than table.md) and the aggregate."""
    lines = []
    for scen, ctrls in summary.items():
        lines += [f"**{scen}** ({SCENARIOS[scen][2]})", ""]
        lines.append("| controller | " + " | ".join(h for _, h, _ in README_COLUMNS) + " |")
        lines.append("|---" * (len(README_COLUMNS) + 1) + "|")
        best = {}
        for metric, _, _ in README_COLUMNS:
            vals = {
                c: s[metric]["mean"] for c, s in ctrls.items() if np.isfinite(s[metric]["mean"])
            }
            if vals and metric != "event_recovery_s":
                pick = max if metric in HIGHER_IS_BETTER else min
                best[metric] = pick(vals, key=vals.get)
        for ctrl, stats in ctrls.items():
            cells = []
            for metric, _, digits in README_COLUMNS:
                m, sd = stats[metric]["mean"], stats[metric]["std"]
                if not np.isfinite(m):
                    cells.append("–")
                    continue
                cell = f"{m:.{digits}f}" + (
                    f" ± {sd:.{digits}f}" if sd >= 0.5 * 10**-digits else ""
                )
                cells.append(f"**{cell}**" if best.get(metric) == ctrl else cell)
            n = stats.get("n_training_seeds")
            label = f"{ctrl} ({n} seed{'s' if n > 1 else ''})" if n else ctrl
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    if aggregates:
        lines += ["**All scenarios** (IQM over runs, 95 % stratified bootstrap CI)", ""]
        lines += _aggregate_lines(aggregates, return_digits=3, with_runs=False)
    path.write_text("\n".join(lines))


def training_note(args: Args) -> str:
    """Each controller's budget side by side: RL training (env steps, wall time, seeds), the
    search behind the tuned MRAC, and no training for the others (compute per step: table)."""
    notes = []
    for name, folder in RL_AGENTS.items():
        meta = args.agents / folder / "metadata.json"
        if not meta.exists():
            continue
        data = json.loads(meta.read_text())
        seeds = data.get("training_seeds", [])
        if not seeds:
            continue
        steps = int(np.mean([s["timesteps"] for s in seeds]))
        wall = float(np.mean([s["wall_time_s"] for s in seeds])) / 60
        hw = data.get("hardware", {})
        notes.append(
            f"{name}: {len(seeds)} training seeds x {steps:,} env steps, {wall:.0f} min each "
            f"on {hw.get('logical_cpus', '?')} shared CPU cores (1 torch thread; shipped: "
            f"seed {data.get('shipped_seed')})"
        )
    if SEARCH_RESULT.is_file():
        search = json.loads(SEARCH_RESULT.read_text())
        trials = search.get("trials_finished", "?")
        wall = search.get("wall_time_s")
        notes.append(
            f"rkhs-mrac (best): a Ray Tune/Optuna search of {trials} trials"
            + (f", {wall / 60:.0f} min" if isinstance(wall, (int, float)) else "")
            + " on held-out seeds (results/search/)"
        )
    mrac = (
        "The other MRAC controllers: no training or tuning; they adapt online within each "
        "episode from the design model (A, B) of eq. (27) of the nominal vehicle."
    )
    found = "; ".join(notes) if notes else "no RL agents found"
    return "Budgets: " + found + ". " + mrac


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    results = run_all(args)
    rows, traces, sweep, bound = results.rows, results.traces, results.sweep, results.bound
    a_d, b_d = reference_matrices()
    summary = summarise(rows)
    aggregates = aggregate(rows)
    with open(args.out / "metrics.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    wall = time.perf_counter() - t_start
    (args.out / "summary.json").write_text(
        json.dumps(
            {
                "summary": summary,
                "aggregate": aggregates,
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
    write_table(summary, args.out / "table.md", training_note(args), sweep, bound, aggregates)
    write_readme_tables(summary, aggregates, args.out / "readme_tables.md")
    np.savez_compressed(
        args.out / "traces.npz",
        **{
            f"{scen}|{ctrl}|{k}": v
            for (scen, ctrl), tr in traces.items()
            for k, v in tr.to_arrays().items()
        },
    )
    from figures import learning_curves, make_figures

    make_figures(traces, sweep, a_d, b_d, args.out, _duration(args))
    if learning_curves(args.agents, args.out / "learning_curves.png", RL_AGENTS):
        print(f"wrote {args.out}/learning_curves.png")
    print(f"\nwrote {args.out}/table.md, summary.json, metrics.csv, traces.npz, fig_*.png")
    print(f"wall time {wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    raise SystemExit(main())
