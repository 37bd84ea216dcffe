"""Hyperparameter search on Ray Tune with the Optuna sampler: the RKHS-MRAC's or an RL agent's.

Every trial, whatever its target, is scored with the benchmark's one objective on the
benchmark's tuning episodes (``auv_bench.tuning.tuning_score``): the mean normalised score
(0 = the fixed-gain controller on the same episode, 1 = the reward's upper bound; higher is
better) over ``auv_bench.protocol.TUNING_EPISODES`` (two jittered paper-like episodes and six
``random`` ones, all from the tuning seed range, none of them a test episode), with the
benchmark's fin servo. The test episodes are refused by ``auv_bench.protocol.require_purpose``.

* ``--target mrac`` (default) samples the settings of ``RKHSMRAC.from_env`` (:data:`MRAC_SPACE`:
  gamma_f, dead zone, number of grid centres and the extent of their box, gain box, M_x). The
  paper's settings and the defaults are the first trials.
* ``--target ppo`` samples PPO's learning rate, rollout length, number of minibatches, network
  width, gSDE's initial log std, the training-only shaping weights of
  ``auv_env.rl.TrackingRewardShaping`` and the rate-command step of ``VecIncrementalAction``
  (:data:`PPO_SPACE`) on top of ``hyperparams/ppo.yml`` (everything else as the file says: its
  32 envs, gSDE, normalisation, wrappers, schedule). The file's own setting is the first
  trial. A trial trains as ``scripts/train_rl.py`` does (its ``make_train_env`` and
  ``sb3_policy``; CPU, one torch thread) for up to ``--timesteps`` env steps and reports the
  tuning score of its current policy every ``--report-every`` steps; asynchronous successive
  halving (ASHA, Li et al. 2020; :func:`asha_scheduler`, Tune's ``ASHAScheduler`` rule with rungs that a
  resumed search fills from its earlier run; time attribute: env steps) stops the trials that are
  behind at the rungs ``--grace-steps`` x ``--reduction-factor``^k.

  The other RL targets search their own files the same way: ``sac`` (:data:`SAC_SPACE`), the
  adaptive PPO files (frame stack, history encoder, oracle, RecurrentPPO), on the episodes of
  their randomised distribution too. A file that starts from a shipped agent's seeds
  (``warm_start:``, the oracle's) is searched without the keys its source fixes and with the
  length of the critic-only phase (:func:`space_of`); its trials start as train_rl's do.
  ``--target ppo_rma`` searches the RMA student's distillation (:data:`RMA_SPACE`,
  :func:`score_student`): each trial distils from the teacher seed of ``--seed`` and scores its
  safe student on the teacher's randomised tuning episodes.

  Defaults: rungs at 100k and 300k steps, full budget 900k. The shipped PPO's held-out return
  (``agents/ppo/metadata.json``, 3M steps) is at about 55 % of its final value after 100k steps
  and at 97 % after 900k, so 900k ranks settings near their plateau at under a third of the
  shipped budget, and 100k already separates a learning setting from one that is not; a
  reduction factor of 3 keeps a third of the trials at each rung, so 20 trials cost about
  20 x 100k + 7 x 200k + 2 x 600k = 4.6M steps (about an hour on one core) instead of 18M.

Stopping rule (both targets): the search ends when the best score of the finished trials has
improved by no more than ``--plateau-delta`` over the last ``--plateau-trials`` finished trials,
or when ``--time-budget-s`` of wall time has passed since this run started (a resumed search
gets its budget afresh), or after ``--trials`` trials, whichever comes first (the running trial
is cut; it is recorded as such and not counted as finished).

Resuming: ``--resume <out>/<target>.json`` continues a search that stopped (on its time budget,
say, at the end of a session): the earlier finished trials are not run again, Optuna is told
their configurations and scores, they count for the stopping rule and stay first in the curve,
and the new report lists every run (``runs``) and their total wall time. ASHA's rungs start
with the earlier trials' scores there (every trial that reached a rung, cut ones included, as
the earlier run's scheduler had recorded them): a new trial is compared at a rung with the
earlier ones too, instead of passing every rung while the rungs are empty.

Re-scoring (RL targets): every trial of an RL search trains on the one seed ``--seed``, so
the search ranks each setting together with that seed's luck (a setting of the gated oracle
scored 0.560 on seed 0 and -0.006 on seed 1). ``--rescore <out>/<target>.json`` runs no search:
it trains the best ``--rescore-top`` trials that reached the full budget again on each of
``--rescore-seeds``, exactly as the search trained them, and makes the setting with the best
mean tuning score over all its seeds the report's ``best`` (and its yml); the report gains
``rescoring`` with every finalist's score per seed, and the benchmark's budget table adds its
CPU-hours to the search's. It runs on Ray with ``--concurrent`` calls at once (``--concurrent 1``:
one after the other, in this process).

Results: ``<out>/<target>.json`` (objective, search space, tuning episodes, scheduler, stopping
rule and why the search stopped, every trial with its status and, for ppo, its curve of scores,
the best-so-far curve against finished trials and against the trials' CPU seconds, the best
configuration and, for mrac, the ``controller_kwargs`` that the benchmark's "rkhs-mrac (tuned)"
row reads), a short ``<out>/<target>.md``, the figure ``<out>/<target>_curve.png`` and, for ppo,
the best setting as a zoo file ``<out>/ppo_searched.yml`` that ``scripts/train_rl.py`` trains:

    python scripts/search.py --time-budget-s 1800                   # the MRAC search (docs/benchmark.md)
    python scripts/search.py --target ppo --concurrent 1 --time-budget-s 3400   # committed run
    python scripts/train_rl.py --train --agent ppo_searched --hyperparams results/search \\
        --seeds 0 1 2 3 4                                           # train the best PPO setting
    python scripts/search.py --target sac --concurrent 2 --time-budget-s 4800
    python scripts/search.py --target sac --resume results/search/sac.json   # go on
    python scripts/search.py --rescore results/search/sac.json --concurrent 2   # top 3 on seeds 1, 2
    python scripts/search.py --redraw results/search/mrac.json      # .md, figure, yml again
    python scripts/search.py --ray auto ...                         # on a running cluster
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEG = math.pi / 180.0
ENV_ID = "AUVAttitude-v0"
SHAPING = "auv_env.rl.TrackingRewardShaping"
#: the zoo files' name of the rate-command wrapper (auv_env.sb3_wrappers is auv_env.rl's)
INCREMENTAL = "auv_env.sb3_wrappers.VecIncrementalAction"
#: the file an RL search writes its best setting to (an agent name for train_rl.py)
PPO_BEST_YML = "ppo_searched.yml"


def best_yml(target: str) -> str:
    """``<target>_searched.yml``: the zoo file of an RL search's best setting."""
    return f"{target}_searched.yml"


#: name -> (Ray Tune distribution, its arguments, meaning). One source for the search and its
#: report. ``box_scale`` multiplies the centre box's half-widths and ``normalised_halfwidth``
#: together, so the centres spread wider or narrower while the kernel's width in physical units
#: stays the paper's.
MRAC_SPACE: dict[str, tuple[str, tuple, str]] = {
    "gamma_f": ("loguniform", (5.0, 320.0), "adaptation gain gamma_f of (12)/(28), 1/s"),
    "dead_zone": ("loguniform", (2e-4, 1e-2), "dead zone eps of (10)-(12) on ‖e‖"),
    "n_centers": ("choice", ([243, 729, 1458],), "number of grid centres (layout grid_counts)"),
    "box_scale": ("uniform", (0.5, 2.0), "extent of the centre box, x the default box"),
    "gain_box": ("uniform", (0.25, 2.0), "Kx, Kr box half-width / largest ideal gain"),
    "m_x": ("loguniform", (0.3, 30.0), "diagonal of M_x in (10)"),
    "servo_aware": ("choice", ([True, False],), "the hedge models the fin servo's rate limit"),
}
#: the first trials: the paper's settings and the best of the previous search (on its own
#: objective, before the benchmark score and the fin servo)
MRAC_POINTS = [
    {"gamma_f": 20.0, "dead_zone": 0.002, "n_centers": 1458, "box_scale": 1.0, "gain_box": 1.0,
     "m_x": 3.0, "servo_aware": True},
    {"gamma_f": 108.11, "dead_zone": 3.202e-4, "n_centers": 243, "box_scale": 0.733,
     "gain_box": 1.5715, "m_x": 0.6061, "servo_aware": True},
]  # fmt: skip

#: PPO's searched keys; everything else comes from the zoo file (:func:`ppo_entry`). The
#: rollout (n_steps x n_envs) is cut into ``n_minibatches`` equal minibatches, so batch_size
#: always divides it (n_steps are multiples of 32, every n_minibatches divides 32).
PPO_SPACE: dict[str, tuple[str, tuple, str]] = {
    "learning_rate": ("loguniform", (5e-5, 2e-3),
                      "initial Adam step size (the file's lin_ schedule: to 0 at the budget)"),
    "n_steps": ("choice", ([64, 128, 256, 512],), "rollout length per env"),
    "n_minibatches": ("choice", ([4, 8, 16, 32],),
                      "minibatches per epoch: batch_size = n_steps x n_envs / n_minibatches"),
    "net_width": ("choice", ([64, 128, 256],), "width of the hidden layers of pi and vf"),
    "log_std_init": ("uniform", (-3.0, -0.5), "initial log std of the gSDE exploration"),
    "coarse_weight": ("uniform", (0.0, 2.0), "shaping: weight of the wide tracking kernel"),
    "extra_effort": ("uniform", (0.0, 8.0), "shaping: extra weight of the effort term"),
    "rate_weight": ("uniform", (0.0, 1.0), "shaping: weight of the unsquared fin-rate term"),
    # at most 0.1 of the fin limit per 0.1 s step (20 deg/s per channel, 40 deg/s for a fin
    # driven by two): the benchmark's servo passes that unclipped and clips anything faster,
    # which the agents' training envs (no servo) would not see. Searches before this bound
    # ranged to 0.2 (ppo_history's best, 0.132, is one such).
    "max_step": ("uniform", (0.05, 0.1),
                 "rate commands: largest command change per step (at most the servo's rate)"),
}  # fmt: skip
#: SAC's searched keys, on top of ``hyperparams/sac.yml`` (its 16 envs, gSDE, automatic
#: entropy coefficient, buffer, normalisation and wrappers as the file says). ``gradient_steps``
#: per env step of the 16 envs sets the updates per transition, SAC's counterpart of PPO's
#: rollout and epochs; the shaping and rate-command keys are PPO's.
SAC_SPACE: dict[str, tuple[str, tuple, str]] = {
    # a narrower range than PPO's; the same meaning (the file's schedule applies)
    "learning_rate": ("loguniform", (1e-4, 2e-3), PPO_SPACE["learning_rate"][2]),
    "batch_size": ("choice", ([128, 256, 512, 1024],), "minibatch of each gradient step"),
    "gradient_steps": ("choice", ([1, 2, 4],), "gradient steps per step of the 16 envs"),
    "tau": ("loguniform", (0.002, 0.05), "Polyak rate of the target critics"),
    "net_width": ("choice", ([64, 128, 256],), "width of the hidden layers of actor and critics"),
    "log_std_init": ("uniform", (-4.0, -1.0), "initial log std of the gSDE exploration"),
    **{k: PPO_SPACE[k] for k in ("coarse_weight", "extra_effort", "rate_weight", "max_step")},
}  # fmt: skip
#: RecurrentPPO's keys: PPO's, and the width of its LSTM (actor and critic alike)
RECURRENT_PPO_SPACE: dict[str, tuple[str, tuple, str]] = {
    **PPO_SPACE,
    "lstm_hidden_size": ("choice", ([32, 64, 128],), "hidden units of the LSTM"),
}
#: the searched shaping keys (TrackingRewardShaping's keyword arguments of the same names)
SHAPING_KEYS = ("coarse_weight", "extra_effort", "rate_weight")
#: A warm-started file (``warm_start:``, ``auv_env.rl.warm_start``) fixes what its source's
#: actor fixes: the hidden widths (its layers are copied) and the rate-command step (the copied
#: actor's actions mean steps of that size, and the observation holds the previous command).
#: Its search drops those keys and gains the length of the critic-only phase.
WARM_START_FIXED = ("net_width", "max_step")
CRITIC_STEPS: tuple[str, tuple, str] = (
    "choice",
    ([0, 100_000, 200_000, 400_000],),
    "warm start: env steps at the start that train the new critic alone (the copied actor frozen)",
)
#: The RMA student's keys (``auv_env.rl.rma.DistillSettings``) on top of
#: ``hyperparams/ppo_rma.yml`` (its teacher, teacher seed, activations, rollout shape and
#: schedule as the file says). A distillation is a regression, not a reward maximisation: its
#: step size, epochs, minibatch and data (on-policy or an aggregate) are its optimiser's keys,
#: the history length and the module's widths its capacity. The widths scale the file's layers
#: so that the first is this wide (the file's hidden [128, 64] -> [w, w/2]).
RMA_SPACE: dict[str, tuple[str, tuple, str]] = {
    "learning_rate": ("loguniform", (1e-4, 3e-3),
                      "initial Adam step size of the regression (the file's lin_ schedule)"),
    "n_epochs": ("choice", ([2, 4, 8],), "passes over the kept data per iteration"),
    "batch_size": ("choice", ([256, 1024, 4096],), "minibatch of the regression"),
    "keep_rollouts": ("choice", ([1, 2, 4],),
                      "rollouts the data hold (1: the last, RMA's on-policy data; more: "
                      "DAgger's aggregate)"),
    "history": ("choice", ([50, 100],), "observations in the history (5 s or 10 s)"),
    "embed_width": ("choice", ([8, 16, 32],), "width of the per-step embedding"),
    "hidden_width": ("choice", ([64, 128, 256],),
                     "width of the first dense layer (the others scaled with it)"),
}  # fmt: skip


@dataclass(frozen=True)
class RLTarget:
    """An RL agent the search tunes: its SB3 algorithm, the zoo file searched around, its
    space and ASHA's defaults (env steps: a trial's full budget, the first rung, the steps
    between reports)."""

    algo: str
    hyperparams: str
    space: dict[str, tuple[str, tuple, str]]
    timesteps: int
    grace_steps: int
    report_every: int
    #: a distillation (``distill: rma`` in its file; :func:`score_student`), not an SB3 algorithm
    distill: bool = False


#: The RL targets. PPO: 100k steps already separate a learning setting from one that is not
#: (the shipped PPO is at 55 % of its final held-out return there). SAC learns later: its
#: shipped seeds are at 14-24 % of their final return after 100k steps, 37-42 % after 150k
#: and 98-107 % after 900k (``agents/sac/metadata.json``), so its first rung is 150k.
#: The adaptive agents (frame-stacked PPO, RecurrentPPO) train on a randomised distribution and
#: are searched on it too (``auv_bench.protocol.tuning_episodes_for``); their budgets follow
#: PPO's, scaled to their 4M-step files. The RMA student (a distillation of the shipped oracle,
#: each trial from the teacher seed of the search's ``--seed``) is searched on its teacher's
#: distribution at its file's 600k steps; its first rung is the oracle's.
RL_TARGETS: dict[str, RLTarget] = {
    "ppo": RLTarget("ppo", "ppo.yml", PPO_SPACE, 900_000, 100_000, 50_000),
    "sac": RLTarget("sac", "sac.yml", SAC_SPACE, 900_000, 150_000, 50_000),
    "ppo_adaptive": RLTarget("ppo", "ppo_adaptive.yml", PPO_SPACE, 1_200_000, 150_000, 50_000),
    "ppo_oracle": RLTarget("ppo", "ppo_oracle.yml", PPO_SPACE, 1_200_000, 150_000, 50_000),
    "ppo_history": RLTarget("ppo", "ppo_history.yml", PPO_SPACE, 1_200_000, 150_000, 50_000),
    "recurrent_ppo": RLTarget(
        "recurrent_ppo", "recurrent_ppo.yml", RECURRENT_PPO_SPACE, 1_200_000, 150_000, 50_000
    ),
    "ppo_rma": RLTarget("rma", "ppo_rma.yml", RMA_SPACE, 600_000, 150_000, 50_000, distill=True),
}


# ---------------------------------------------------------------------- MRAC trials
def mrac_kwargs(config: dict) -> dict:
    """``RKHSMRAC.from_env`` keyword arguments of a sampled configuration (JSON-ready)."""
    from controllers.mrac import MRACSettings

    defaults = MRACSettings()
    scale = float(config["box_scale"])
    return {
        "n_centers": int(config["n_centers"]),
        "gamma_f": float(config["gamma_f"]),
        "dead_zone": float(config["dead_zone"]),
        "gain_box": float(config["gain_box"]),
        "m_x": float(config["m_x"]),
        "box_halfwidth": [h * scale for h in defaults.box_halfwidth],
        # None: the hedge does not model the servo (else from_env takes the env's limit)
        **({} if config.get("servo_aware", True) else {"fin_rate_limit_dps": None}),
        "normalised_halfwidth": defaults.normalised_halfwidth * scale,
    }


def _episodes(settings: dict):
    """The tuning episodes a trial runs: the protocol's, as recorded in ``settings``."""
    from auv_bench.protocol import TuningEpisodes

    return TuningEpisodes(
        tuple((e["scenario"], tuple(e["seeds"]), e["options"]) for e in settings["episodes"])
    )


def score_mrac(config: dict, settings: dict) -> dict:
    """The tuning objective of the RKHS-MRAC of ``config`` (``auv_bench.tuning``).

    :param config: a point of :data:`MRAC_SPACE`
    :param settings: ``episodes``: the tuning episodes (:func:`trial_settings`)
    """
    from auv_bench.controllers import _MRAC, ControllerSpec
    from auv_bench.tuning import tuning_score

    start = time.perf_counter()
    spec = ControllerSpec("trial", _MRAC("rkhs", True, **mrac_kwargs(config)))
    try:
        out = tuning_score(spec, episodes=_episodes(settings))
    except ValueError as err:  # e.g. gamma_f above the sampled-data limit
        return _rejected(str(err), time.perf_counter() - start)
    out.pop("episodes")
    out["episode_wall_s"] = time.perf_counter() - start
    return out


def _rejected(reason: str, wall_s: float) -> dict:
    """The score of a configuration the controller refuses to build: below any real trial (a
    controller that fails every episode scores about -1), with the reason, so the search
    learns to avoid it."""
    return {
        "score": -10.0,
        "saturated_fraction": 1.0,
        "terminated_fraction": 1.0,
        "episode_wall_s": wall_s,
        "rejected": reason,
    }


# ---------------------------------------------------------------------- RL trials
def rl_point(target: str, base: dict) -> dict:
    """The setting of the zoo entry ``base`` (``hyperparams/<target>.yml``'s) as a point of the
    target's space: the search's first trial.

    :raises ValueError: the file's setting lies outside the space (naming key, value, space)
    """
    if RL_TARGETS[target].distill:
        return _inside(target, base, _student_point(base))
    entry = copy.deepcopy(base)
    space = space_of(target, base)
    kwargs = _policy_kwargs(entry)
    shaping = _wrapper_kwargs(entry, "env_wrapper", SHAPING)
    point: dict[str, Any] = {
        "learning_rate": float(str(entry["learning_rate"]).removeprefix("lin_")),
        "net_width": _first_width(kwargs.get("net_arch")),
        "log_std_init": float(kwargs.get("log_std_init", 0.0)),
        **{k: float(shaping.get(k, 0.0)) for k in SHAPING_KEYS},
        "max_step": float(_wrapper_kwargs(entry, "vec_env_wrapper", INCREMENTAL)["max_step"]),
    }
    if "n_steps" in space:
        n_envs, n_steps = int(entry["n_envs"]), int(entry["n_steps"])
        minibatches = n_steps * n_envs / int(entry["batch_size"])
        point["n_steps"] = n_steps
        point["n_minibatches"] = (
            int(minibatches) if minibatches == int(minibatches) else minibatches
        )
    for name in ("batch_size", "gradient_steps"):
        if name in space:
            point[name] = int(entry[name])
    if "tau" in space:
        point["tau"] = float(entry["tau"])
    if "lstm_hidden_size" in space:
        point["lstm_hidden_size"] = int(kwargs.get("lstm_hidden_size", 256))  # sb3-contrib's
    if "critic_steps" in space:
        from auv_env.rl.warm_start import parse_warm_start

        point["critic_steps"] = parse_warm_start(entry["warm_start"]).critic_steps
    return _inside(target, base, point)


def _inside(target: str, base: dict, point: dict) -> dict:
    """``point`` in the order of the target's space around ``base``, checked to lie inside it."""
    space = space_of(target, base)
    point = {name: point[name] for name in space}  # the space's order
    for name, value in point.items():
        kind, arguments, _ = space[name]
        inside = (
            value in arguments[0] if kind == "choice" else arguments[0] <= value <= arguments[1]
        )
        if not inside:
            raise ValueError(
                f"the zoo file's {name}={value!r} is outside the {target} search space "
                f"{_space({'distribution': kind, 'arguments': list(arguments)})}"
            )
    return point


def _student_point(base: dict) -> dict:
    """The RMA file's setting as a point of :data:`RMA_SPACE` (the file's omitted keys take
    ``DistillSettings``' defaults, as the trainer does)."""
    from auv_env.rl.rma import DistillSettings

    settings = DistillSettings.from_entry(base)
    if not settings.embed:
        raise ValueError("the RMA file's embed is empty: the search scales its first width")
    return {
        "learning_rate": settings.learning_rate_at(1.0),
        "n_epochs": settings.n_epochs,
        "batch_size": settings.batch_size,
        "keep_rollouts": settings.keep_rollouts,
        "history": settings.history,
        "embed_width": settings.embed[0],
        "hidden_width": settings.hidden[0],
    }


def _scaled(widths: tuple[int, ...], first: int) -> list[int]:
    """Layer ``widths`` scaled so that the first is ``first`` (each at least 1)."""
    return [max(1, round(w * first / widths[0])) for w in widths]


def _student_entry(base: dict, config: dict, n_envs: int, timesteps: int) -> dict:
    """:func:`rl_entry` of the RMA student: the file's entry with the keys of
    :data:`RMA_SPACE` set from ``config``."""
    from auv_env.rl.rma import DistillSettings

    settings = DistillSettings.from_entry(base)
    linear = str(settings.learning_rate).startswith("lin_")
    rate = float(config["learning_rate"])
    entry = copy.deepcopy(base)
    entry.update(
        learning_rate=f"lin_{rate!r}" if linear else rate,
        n_envs=int(n_envs),
        n_timesteps=int(timesteps),
        n_epochs=int(config["n_epochs"]),
        batch_size=int(config["batch_size"]),
        keep_rollouts=int(config["keep_rollouts"]),
        history=int(config["history"]),
        embed=_scaled(settings.embed, int(config["embed_width"])),
        hidden=_scaled(settings.hidden, int(config["hidden_width"])),
    )
    DistillSettings.from_entry(entry)  # a setting the trainer accepts
    return entry


def rl_entry(target: str, base: dict, config: dict, n_envs: int, timesteps: int) -> dict:
    """The zoo entry an RL trial trains with: ``base`` (as :func:`auv_env.rl.load_hyperparams`
    returns it) with the keys of the target's space set from ``config``, ``n_envs`` envs and a
    budget of ``timesteps`` env steps (a ``lin_`` learning rate decays to 0 over it). The
    best trial's entry is what ``<out>/<target>_searched.yml`` holds.

    :raises ValueError: ``base`` lacks the shaping wrapper or the rate-command wrapper
    """
    if RL_TARGETS[target].distill:
        return _student_entry(base, config, n_envs, timesteps)
    entry = copy.deepcopy(base)
    space = space_of(target, base)
    rate = float(config["learning_rate"])
    kwargs = _policy_kwargs(entry)
    if "net_width" in space:  # else a warm start's source fixes it (the file's)
        width = int(config["net_width"])
        arch = kwargs.get("net_arch") or [64, 64]  # SB3's default depth for PPO
        if isinstance(arch, dict):  # the file's depth, every layer of pi and vf this wide
            kwargs["net_arch"] = {k: [width] * len(layers) for k, layers in arch.items()}
        else:
            kwargs["net_arch"] = [width] * len(arch)
    kwargs["log_std_init"] = float(config["log_std_init"])
    if "lstm_hidden_size" in space:
        kwargs["lstm_hidden_size"] = int(config["lstm_hidden_size"])
    entry.update(
        n_envs=int(n_envs),
        n_timesteps=int(timesteps),
        learning_rate=f"lin_{rate!r}" if str(base["learning_rate"]).startswith("lin_") else rate,
        policy_kwargs=_zoo_literal(kwargs),
    )
    if "n_steps" in space:
        n_steps = int(config["n_steps"])
        entry.update(
            n_steps=n_steps, batch_size=n_steps * int(n_envs) // int(config["n_minibatches"])
        )
    for name in ("batch_size", "gradient_steps"):
        if name in space:
            entry[name] = int(config[name])
    if "tau" in space:
        entry["tau"] = float(config["tau"])
    _wrapper_kwargs(entry, "env_wrapper", SHAPING).update(
        {k: float(config[k]) for k in SHAPING_KEYS}
    )
    if "max_step" in space:
        _wrapper_kwargs(entry, "vec_env_wrapper", INCREMENTAL)["max_step"] = float(
            config["max_step"]
        )
    if "critic_steps" in space:
        entry["warm_start"] = {**entry["warm_start"], "critic_steps": int(config["critic_steps"])}
    return entry


def ppo_point(base: dict) -> dict:
    """:func:`rl_point` of PPO."""
    return rl_point("ppo", base)


def ppo_entry(base: dict, config: dict, n_envs: int, timesteps: int) -> dict:
    """:func:`rl_entry` of PPO."""
    return rl_entry("ppo", base, config, n_envs, timesteps)


def _policy_kwargs(entry: dict) -> dict:
    from auv_env.rl import parse_zoo_expression

    value = entry.get("policy_kwargs") or {}
    return dict(parse_zoo_expression(value) if isinstance(value, str) else value)


def _first_width(arch: Any) -> int:
    layers = arch.get("pi") if isinstance(arch, dict) else arch
    if not layers:
        raise ValueError(f"the zoo file's net_arch {arch!r} has no hidden layer to search")
    return int(layers[0])


def _wrapper_kwargs(entry: dict, key: str, name: str) -> dict:
    """The keyword arguments of wrapper ``name`` in ``entry[key]``, a dict that edits the entry
    (a bare wrapper name is rewritten as ``{name: {}}``)."""
    items = entry.get(key) or []
    items = items if isinstance(items, list) else [items]
    for index, item in enumerate(items):
        if item == name:
            items[index] = item = {name: {}}
        if isinstance(item, dict) and name in item:
            entry[key] = items
            item[name] = dict(item[name] or {})
            return item[name]
    raise ValueError(f"the zoo entry's {key} has no {name}, whose arguments the PPO search tunes")


def _zoo_literal(value: Any) -> str:
    """``value`` as a zoo hyperparameter string that ``auv_env.rl.parse_zoo_expression`` reads
    back as the same value (literals, lists, tuples, ``dict(...)``, ``nn.<activation>``, the
    features extractor ``auv_env.rl.PrivilegedEncoder``)."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={_zoo_literal(v)}" for k, v in value.items()) + ")"
    if isinstance(value, list):
        return "[" + ", ".join(_zoo_literal(v) for v in value) + "]"
    if isinstance(value, tuple):
        return "(" + "".join(_zoo_literal(v) + ", " for v in value).rstrip() + ")"
    if isinstance(value, type) and value.__module__.startswith("torch.nn"):
        return f"nn.{value.__name__}"
    if isinstance(value, type) and value.__module__.startswith("auv_env.rl"):
        from auv_env.rl import _EXTRACTORS  # a features extractor, by the name the zoo reads

        for name, load in _EXTRACTORS.items():
            if load() is value:
                return name
    if value is None or isinstance(value, (bool, int, float, str)):
        return repr(value)
    raise ValueError(f"policy_kwargs value {value!r} has no zoo-string form")


def write_zoo_yml(entry: dict, path: Path, header: str) -> None:
    """``entry`` as a zoo file (key :data:`ENV_ID`) with ``header`` as its leading comment."""
    import yaml

    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    path.write_text(comment + yaml.safe_dump({ENV_ID: entry}, sort_keys=False, width=1000))


def score_rl(config: dict, settings: dict, report: Callable[[dict], None]) -> dict:
    """Train the RL agent of ``settings["target"]`` with ``config`` on top of its zoo file and
    score it on the tuning episodes, passing ``report`` the score of the current policy after
    every ``report_every`` env steps (PPO: at the next rollout's start, when the policy has been
    updated on them; SAC: at its next step, after that step's gradient steps) and at the end (Tune's ``report``: the scheduler
    may stop the trial at any of them).

    The training chain, the warm start of a file with ``warm_start`` (the critic alone for
    its ``critic_steps`` first) and the raw-observation evaluation policy are the training
    module's own (:func:`auv_bench.training.make_train_env`,
    :func:`auv_bench.training.warm_start_model`, :func:`auv_bench.training.sb3_policy`), so a
    trial trains exactly as ``scripts/train_rl.py`` does.

    :param config: a point of the target's space
    :param settings: ``target``, ``base_entry`` (the zoo file's entry), ``timesteps`` (the full
        budget), ``report_every``, ``n_envs`` (None: the file's), ``vec``, ``seed``,
        ``episodes``
    :return: the last report: the tuning-score metrics, ``timesteps``, ``cpu_s`` and
        ``wall_s`` of the trial so far
    """
    import torch

    import auv_env  # noqa: F401
    from auv_bench.controllers import observation_kwargs
    from auv_bench.training import make_train_env, sb3_policy, warm_start_model
    from auv_env.rl import algo_class, zoo_to_sb3

    torch.set_num_threads(1)
    cpu, wall = time.process_time(), time.perf_counter()
    target = settings.get("target", "ppo")
    n_envs = settings["n_envs"] or int(settings["base_entry"]["n_envs"])
    entry = rl_entry(target, settings["base_entry"], config, n_envs, settings["timesteps"])
    zoo = zoo_to_sb3(entry)
    train_env, vec_normalize = make_train_env(zoo, n_envs, settings["seed"], settings["vec"])
    algo = algo_class(RL_TARGETS[target].algo)
    model = algo(
        zoo.policy, train_env, seed=settings["seed"], device="cpu", verbose=0, **zoo.algo_kwargs
    )
    started = warm_start_model(model, vec_normalize, zoo, settings["seed"])
    episodes = _episodes(settings)
    seen = observation_kwargs(zoo.env_kwargs)  # an oracle's privileged observation

    def evaluate() -> dict:
        policy = sb3_policy(model, vec_normalize, zoo)
        out = _scored(policy, seen, episodes, model.num_timesteps, cpu, wall)
        report(out)
        return out

    every = _every_callback(settings["report_every"], evaluate)
    if started is not None:  # the critic learns alone first, as train_rl trains it
        from stable_baselines3.common.callbacks import CallbackList

        from auv_env.rl.warm_start import freeze_actor

        every = CallbackList([freeze_actor(zoo.warm_start.critic_steps), every])
    model.learn(total_timesteps=zoo.n_timesteps, callback=every)
    train_env.close()
    return evaluate()  # the final policy (the last update follows the last rollout)


def _scored(policy, seen: dict, episodes, steps: int, cpu: float, wall: float) -> dict:
    """A trial's report: the tuning-score metrics of ``policy`` (observing the env keyword
    arguments ``seen`` too), the env steps so far and the trial's CPU and wall seconds since
    ``cpu`` and ``wall``."""
    from auv_bench.controllers import ControllerSpec
    from auv_bench.tuning import tuning_score

    spec = ControllerSpec("trial", lambda env, run: policy, env_kwargs=seen)
    out = tuning_score(spec, episodes=episodes)
    out.pop("episodes")
    out["timesteps"] = int(steps)
    out["cpu_s"] = time.process_time() - cpu
    out["wall_s"] = time.perf_counter() - wall
    return out


def score_ppo(config: dict, settings: dict, report: Callable[[dict], None]) -> dict:
    """:func:`score_rl` of PPO."""
    return score_rl(config, {**settings, "target": "ppo"}, report)


def score_student(config: dict, settings: dict, report: Callable[[dict], None]) -> dict:
    """Distil the RMA student of ``settings["target"]`` (a distill target: its file's
    ``teacher``, the teacher seed that the file's ``teacher_seed`` gives the training seed
    ``settings["seed"]``) with ``config`` on top of its file, and score it as
    :func:`score_rl` scores an agent: the tuning score of its safe policy (what ships: the
    sensor entries alone) every ``report_every`` env steps, after the iteration that passes
    each multiple (the module is then fitted on every step counted), and at the end.

    The distillation is ``scripts/train_rl.py``'s (:class:`auv_env.rl.rma.Distillation` on
    the batched env of the teacher's distribution, CPU, one torch thread).

    :param config: a point of :data:`RMA_SPACE`
    :param settings: as :func:`score_rl`'s (but ``vec``: a distillation steps the batched env)
    :return: the last report
    """
    import torch

    from auv_env.rl.rma import Distillation, DistillSettings

    torch.set_num_threads(1)
    cpu, wall = time.process_time(), time.perf_counter()
    target = settings["target"]
    n_envs = settings["n_envs"] or int(settings["base_entry"].get("n_envs", 32))
    entry = rl_entry(target, settings["base_entry"], config, n_envs, settings["timesteps"])
    distill = DistillSettings.from_entry(entry)
    teacher = distill.teacher_for(int(settings["seed"]))
    run = Distillation(teacher, distill, int(settings["seed"]), n_envs)
    episodes = _episodes(settings)
    every, last = int(settings["report_every"]), {"steps": -1, "out": None}

    def evaluate() -> dict:
        # the safe student observes the sensor entries only
        out = _scored(run.student.to_numpy(), {}, episodes, run.num_timesteps, cpu, wall)
        report(out)
        last.update(steps=run.num_timesteps, out=out)
        return out

    def after_iteration(r: Distillation) -> None:
        if r.num_timesteps // every > max(last["steps"], 0) // every:
            evaluate()

    run.learn(callback=after_iteration)
    run.close()
    return last["out"] if last["steps"] == run.num_timesteps else evaluate()


def score_trial(config: dict, settings: dict, report: Callable[[dict], None]) -> dict:
    """:func:`score_student` for a distill target, else :func:`score_rl`."""
    if RL_TARGETS[settings["target"]].distill:
        return score_student(config, settings, report)
    return score_rl(config, settings, report)


def _every_callback(steps: int, action: Callable[[], Any]):
    """An SB3 callback that calls ``action`` at the start of the first rollout after the env
    steps pass each multiple of ``steps``: the policy then has been updated on every step
    counted in ``num_timesteps``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Every(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = steps

        def _on_rollout_start(self) -> None:
            if self.num_timesteps >= self.next:
                action()
                self.next = (self.num_timesteps // steps + 1) * steps

        def _on_step(self) -> bool:
            return True

    return Every()


def _trial(config: dict, target: str, settings: dict) -> None:
    """The Ray Tune trainable: mrac reports its one score, an RL target a score every
    ``report_every`` env steps (each report carries the trial's CPU and wall seconds so far)."""
    import numba
    from ray import tune

    # one trial per CPU: no numba thread pool inside a trial (set here, in the worker, not as an
    # environment variable of an importing process, which its own subprocesses would inherit)
    numba.set_num_threads(1)
    if target in RL_TARGETS:
        score_trial(config, {**settings, "target": target}, tune.report)
        return
    cpu, wall = time.process_time(), time.perf_counter()
    out = score_mrac(config, settings)
    tune.report({**out, "cpu_s": time.process_time() - cpu, "wall_s": time.perf_counter() - wall})


SPACES = {"mrac": MRAC_SPACE, **{name: t.space for name, t in RL_TARGETS.items()}}


def space_of(target: str, base: dict | None = None) -> dict[str, tuple[str, tuple, str]]:
    """The search space of ``target`` around its zoo entry ``base``: :data:`SPACES`'s, but a
    warm-started entry's (an SB3 target whose file has ``warm_start``) lacks the keys the
    source fixes (:data:`WARM_START_FIXED`) and has ``critic_steps`` (:data:`CRITIC_STEPS`)."""
    space = SPACES[target]
    if target not in RL_TARGETS or RL_TARGETS[target].distill or not (base or {}).get("warm_start"):
        return space
    return {
        **{k: v for k, v in space.items() if k not in WARM_START_FIXED},
        "critic_steps": CRITIC_STEPS,
    }


# ---------------------------------------------------------------------- stopping and records
class StoppingRule:
    """When the search ends: the best score of the finished trials has improved by no more
    than ``min_delta`` over the last ``window`` finished trials (at least ``window + 1``
    finished), or ``time_budget_s`` of wall time has passed, whichever first (``window`` 0 or
    ``time_budget_s`` None switch that part off; Tune's ``num_samples`` caps the trials).

    :param clock: seconds (``time.monotonic``; a test passes its own)
    """

    def __init__(
        self,
        window: int,
        min_delta: float,
        time_budget_s: float | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.window, self.min_delta = int(window), float(min_delta)
        self.time_budget_s = time_budget_s
        self.clock, self.start = clock, clock()
        self.scores: list[float] = []
        self.reason: str | None = None  # why the search stopped (None: it has not)

    def finished(self, score: float) -> None:
        """A trial finished (its full budget or stopped by the scheduler) with ``score``."""
        self.scores.append(float(score))

    def best_so_far(self) -> list[float]:
        """The best score after each finished trial."""
        best: list[float] = []
        for score in self.scores:
            best.append(score if not best else max(best[-1], score))
        return best

    def should_stop(self) -> bool:
        """Check the rule (once it has fired, it stays fired, with its :attr:`reason`)."""
        if self.reason is None:
            best = self.best_so_far()
            if self.window and len(best) > self.window:
                gain = best[-1] - best[-1 - self.window]
                if gain <= self.min_delta:
                    self.reason = (
                        f"plateau: the best score gained {gain:.5f} <= {self.min_delta:g} over "
                        f"the last {self.window} finished trials"
                    )
            elapsed = self.clock() - self.start
            if self.reason is None and self.time_budget_s is not None:
                if elapsed >= self.time_budget_s:
                    self.reason = f"time budget: {elapsed:.0f} s >= {self.time_budget_s:g} s"
        return self.reason is not None

    def describe(self, max_trials: int) -> str:
        parts = []
        if self.window:
            parts.append(
                f"the best score of the finished trials has improved by no more than "
                f"{self.min_delta:g} over the last {self.window} finished trials"
            )
        if self.time_budget_s is not None:
            parts.append(f"{self.time_budget_s:g} s of wall time have passed")
        parts.append(f"{max_trials} trials have started")
        return "stop when " + ", or ".join(parts) + ", whichever comes first"


#: statuses of a trial in the report; the first three count as finished
FULL, ASHA_STOPPED, DONE, CUT = "full budget", "stopped by ASHA", "finished", "cut by the stop"


class TrialRecords:
    """What the search keeps of its trials, on the driver, from Tune's callbacks: every report
    of every trial and the order and status in which they finish; finished trials go to the
    stopping rule.

    :param max_t: an RL trial's full budget in env steps (None: one report per trial, mrac)
    """

    def __init__(self, rule: StoppingRule, max_t: int | None) -> None:
        self.rule, self.max_t = rule, max_t
        self.trials: dict[str, dict] = {}
        self.order: list[str] = []  # trial ids as they finished
        self.start = time.perf_counter()

    def result(self, trial_id: str, config: dict, result: dict) -> None:
        record = self.trials.setdefault(
            trial_id, {"trial_id": trial_id, "config": dict(config), "reports": []}
        )
        record["reports"].append(_metrics(result))
        steps = f" at {result['timesteps']} steps" if "timesteps" in result else ""
        print(
            f"[{time.perf_counter() - self.start:6.0f} s] trial {trial_id}{steps}: score "
            f"{result['score']:.5f} ({', '.join(f'{k}={_fmt(v)}' for k, v in config.items())})",
            flush=True,
        )

    def complete(self, trial_id: str) -> None:
        """Tune ended the trial: it finished, the scheduler stopped it, or the search did."""
        record = self.trials.get(trial_id)
        if record is None:  # ended before its first report
            return
        last = record["reports"][-1]
        if self.max_t is None:
            record["status"] = DONE
        elif last.get("timesteps", 0) >= self.max_t:
            record["status"] = FULL
        else:
            record["status"] = CUT if self.rule.reason is not None else ASHA_STOPPED
        if record["status"] != CUT:
            record["finished_wall_s"] = time.perf_counter() - self.start
            self.order.append(trial_id)
            record["finish_order"] = len(self.order)
            self.rule.finished(last["score"])
        print(f"  trial {trial_id}: {record['status']}", flush=True)

    def error(self, trial_id: str) -> None:
        if trial_id in self.trials:
            self.trials[trial_id]["status"] = "error"

    def preload(self, previous: dict) -> None:
        """Take over the finished trials of an earlier run of the same search (its report), in
        the order they finished: they count for the stopping rule and the curve, and this run's
        wall-clock times continue after that run's."""
        old = sorted(
            previous["trials"],
            key=lambda t: (t.get("finish_order") is None, t.get("finish_order") or 0),
        )
        walls = {r["trial_id"]: r["search_wall_s"] for r in previous.get("curve", [])}
        offset = float(previous.get("wall_time_s", 0.0))
        self.start -= offset
        for trial in old:
            reports = trial.get("curve") or [_metrics(trial)]
            record = {
                "trial_id": trial["trial_id"],
                "config": dict(trial["config"]),
                "reports": [{**_metrics(trial), **r} for r in reports],
                "status": trial["status"],
                "finished_wall_s": float(walls.get(trial["trial_id"], offset)),
                "resumed": True,
            }
            record["reports"][-1] = _metrics(trial)  # the trial's own last report, whole
            self.trials[trial["trial_id"]] = record
            if trial.get("finish_order") is None:  # cut or failed: kept, not counted
                record.pop("finished_wall_s")
                continue
            self.order.append(trial["trial_id"])
            record["finish_order"] = len(self.order)
            self.rule.finished(trial["score"])

    def curve(self) -> list[dict]:
        """Best-so-far against finished trials and the finished trials' cumulative CPU s."""
        rows, cpu = [], 0.0
        for trial_id, best in zip(self.order, self.rule.best_so_far(), strict=True):
            last = self.trials[trial_id]["reports"][-1]
            cpu += float(last.get("cpu_s", 0.0))
            rows.append(
                {
                    "finished": len(rows) + 1,
                    "trial_id": trial_id,
                    "score": last["score"],
                    "best_score": best,
                    "cumulative_trial_cpu_s": round(cpu, 1),
                    "search_wall_s": round(self.trials[trial_id]["finished_wall_s"], 1),
                }
            )
        return rows


def _asha_class():
    """:class:`ASHA`, defined on first use: it subclasses Ray Tune's ``FIFOScheduler``, and Ray
    is an optional dependency imported only by a search."""
    from ray.tune.schedulers import FIFOScheduler, TrialScheduler

    class _ASHA(FIFOScheduler):
        """Asynchronous successive halving (Li et al., MLSys 2020) on one bracket: the rule of
        Ray Tune's ``ASHAScheduler`` (a trial's first report at or past a rung is recorded
        there; the trial stops if that score is below the ``1 - 1/reduction_factor`` quantile
        of the scores recorded at that rung before it; it stops at ``max_t``), with rungs that
        can start filled: :meth:`record_earlier` enters an earlier run's trials, so that a
        resumed search compares its new trials with them.

        :param rungs: the rungs' time values (env steps), ``grace_period * rf**k < max_t``
        """

        def __init__(
            self, *, time_attr: str, metric: str, mode: str, max_t: int, rungs, reduction_factor
        ) -> None:
            super().__init__()
            if mode not in ("max", "min"):
                raise ValueError(f"mode must be 'max' or 'min', got {mode!r}")
            if reduction_factor <= 1:
                raise ValueError(f"reduction_factor must be > 1, got {reduction_factor!r}")
            self._metric, self.mode, self.time_attr = metric, mode, time_attr
            self.max_t, self.reduction_factor = max_t, reduction_factor
            # highest rung first, as a report is recorded at the highest rung it has reached
            self.rungs: dict[float, dict[str, float]] = {
                float(r): {} for r in sorted(rungs, reverse=True)
            }

        def _signed(self, score: float) -> float:
            return score if self.mode == "max" else -score

        def _record(self, trial_id: str, t: float, score: float) -> bool:
            """Record a report at the highest rung it reaches, if the trial has not been
            recorded there; True if it is behind that rung's cutoff (a stop)."""
            for milestone, recorded in self.rungs.items():
                if t < milestone or trial_id in recorded:
                    continue
                quantile = (1 - 1 / self.reduction_factor) * 100
                behind = bool(recorded) and self._signed(score) < float(
                    np.nanpercentile(list(recorded.values()), quantile)
                )
                recorded[trial_id] = self._signed(score)
                return behind
            return False

        def record_earlier(self, trials) -> int:
            """Enter an earlier run's trials (``{"trial_id", "curve": [{time_attr, "score"}]}``)
            at the rungs their reports reached, as that run's scheduler recorded them, without
            deciding anything; returns how many rung entries were made."""
            before = sum(map(len, self.rungs.values()))
            for trial in trials:
                for r in trial.get("curve") or []:
                    if self.time_attr in r and math.isfinite(r["score"]):
                        self._record(f"earlier-{trial['trial_id']}", r[self.time_attr], r["score"])
            return sum(map(len, self.rungs.values())) - before

        def on_trial_result(self, tune_controller, trial, result: dict) -> str:
            if self.time_attr not in result or self._metric not in result:
                return TrialScheduler.CONTINUE
            if result[self.time_attr] >= self.max_t:
                return TrialScheduler.STOP
            behind = self._record(trial.trial_id, result[self.time_attr], result[self._metric])
            return TrialScheduler.STOP if behind else TrialScheduler.CONTINUE

        def debug_string(self) -> str:
            return "ASHA: " + ", ".join(f"{m:g}: {len(r)}" for m, r in self.rungs.items())

    _ASHA.__name__ = _ASHA.__qualname__ = "ASHA"
    return _ASHA


def asha_scheduler(**kwargs):
    """The search's ASHA scheduler (the class of :func:`_asha_class`); keyword arguments
    ``time_attr, metric, mode, max_t, rungs, reduction_factor``."""
    return _asha_class()(**kwargs)


def _tune_hooks(records: TrialRecords):
    """Tune's experiment stopper (the records' :class:`StoppingRule`) and the callback that
    fills ``records``."""
    from ray.tune import Callback, Stopper

    class Rule(Stopper):
        def __call__(self, trial_id, result) -> bool:
            return False  # the rule stops the whole search, never a single trial

        def stop_all(self) -> bool:
            return records.rule.should_stop()

    class Record(Callback):
        def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
            records.result(trial.trial_id, trial.config, result)

        def on_trial_complete(self, iteration, trials, trial, **info) -> None:
            records.complete(trial.trial_id)

        def on_trial_error(self, iteration, trials, trial, **info) -> None:
            records.error(trial.trial_id)

    return Rule(), Record()


# ---------------------------------------------------------------------- arguments
#: the RL targets' options and PPO's defaults (None on the command line: not given; each
#: target's own defaults are in :data:`RL_TARGETS`)
PPO_DEFAULTS = {
    "timesteps": 900_000,
    "grace_steps": 100_000,
    "reduction_factor": 3,
    "report_every": 50_000,
    "n_envs": None,
    "hyperparams": ROOT / "hyperparams" / "ppo.yml",
}


def rl_defaults(target: str) -> dict:
    """The RL options' defaults of ``target`` (PPO's for mrac, which takes none of them)."""
    spec = RL_TARGETS.get(target, RL_TARGETS["ppo"])
    return {
        **PPO_DEFAULTS,
        "timesteps": spec.timesteps,
        "grace_steps": spec.grace_steps,
        "report_every": spec.report_every,
        "hyperparams": ROOT / "hyperparams" / spec.hyperparams,
    }


#: --plateau-trials when not given: an RL search stops on a plateau of 20 finished trials
#: (twice Optuna's 10 random start-up trials, so the rule also judges as many model-based
#: samples, and no search ends before 21 trials); mrac runs its trials or its budget (as its
#: committed search did)
PLATEAU_DEFAULTS = {"mrac": 0, **dict.fromkeys(RL_TARGETS, 20)}


@dataclass
class Args:
    """Command-line arguments."""

    target: str = "mrac"  # what to tune: "mrac", "ppo" or "sac"
    trials: int = 200  # Optuna samples at most (the stopping rule may end the search earlier)
    time_budget_s: float | None = 900.0  # stop the search after this (None: no limit)
    plateau_trials: int = 0  # stop when the last N finished trials did not improve (0: off)
    plateau_delta: float = 0.005  # ... by more than this
    seed: int = 0  # Optuna sampler seed (and PPO's training seed)
    out: Path = ROOT / "results" / "search"  # <out>/<target>.json, .md, _curve.png
    ray: str = ""  # "": RAY_ADDRESS if set, else a new local Ray; or a cluster address
    concurrent: int | None = None  # trials at once (None: one per CPU of the cluster)
    tuning_duration_s: float | None = None  # shorten every tuning episode (smoke tests only)
    timesteps: int = PPO_DEFAULTS["timesteps"]  # RL: a trial's full budget (ASHA's max_t)
    grace_steps: int = PPO_DEFAULTS["grace_steps"]  # RL: ASHA's first rung
    reduction_factor: int = PPO_DEFAULTS["reduction_factor"]  # RL: ASHA's reduction factor
    report_every: int = PPO_DEFAULTS["report_every"]  # RL: env steps between tuning scores
    n_envs: int | None = PPO_DEFAULTS["n_envs"]  # RL: training envs (None: the zoo file's)
    hyperparams: Path = PPO_DEFAULTS["hyperparams"]  # RL: the zoo file searched around
    redraw: Path | None = None  # rewrite the .md, figure (and yml) of this report; no search
    resume: Path | None = None  # continue the search of this report (its finished trials)
    rescore: Path | None = None  # no search: train this RL report's finalists on more seeds
    rescore_top: int = 3  # --rescore: how many full-budget trials, best first
    rescore_seeds: list[int] = field(default_factory=lambda: [1, 2])  # --rescore: more seeds
    argv: list[str] = field(default_factory=list)  # as given, for the report


def parse_args(argv: list[str] | None = None) -> Args:
    defaults = Args()
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--target", choices=tuple(SPACES), default=defaults.target)
    p.add_argument("--trials", type=int, default=defaults.trials, help="number of trials (max)")
    p.add_argument(
        "--time-budget-s",
        type=float,
        default=defaults.time_budget_s,
        help="wall-time budget of this run in seconds, from its start (a --resume run gets it "
        "afresh; 0: none)",
    )
    p.add_argument(
        "--plateau-trials",
        type=int,
        default=None,
        help="stop when the best score has not improved by more than --plateau-delta over "
        f"this many finished trials (0: off; default {PLATEAU_DEFAULTS})",
    )
    p.add_argument(
        "--plateau-delta",
        type=float,
        default=defaults.plateau_delta,
        help="the improvement that counts (score units)",
    )
    p.add_argument("--seed", type=int, default=defaults.seed, help="sampler (and PPO) seed")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"directory of the results (default: {_shown(defaults.out)}; with --rescore: the "
        "report's own folder)",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default="",
        metavar="ADDRESS",
        help="Ray cluster address ('auto', 'HOST:6379', 'ray://HOST:10001'); default: "
        "RAY_ADDRESS if set, else a new local Ray on this machine's CPUs",
    )
    p.add_argument(
        "--concurrent",
        type=int,
        default=None,
        help="trials at once, and the CPUs of a new local Ray (default: one per CPU)",
    )
    p.add_argument(
        "--tuning-duration-s",
        type=float,
        default=None,
        help="shorten every tuning episode to this many seconds (a smoke test; the report "
        "records it; default: the protocol's episodes as they are)",
    )
    ppo = p.add_argument_group(f"RL targets only ({', '.join(RL_TARGETS)})")
    ppo.add_argument(
        "--timesteps",
        type=int,
        help="a trial's full budget in env steps, ASHA's max_t "
        f"({ {k: t.timesteps for k, t in RL_TARGETS.items()} })",
    )
    ppo.add_argument(
        "--grace-steps",
        type=int,
        help="ASHA's first rung in env steps "
        f"({ {k: t.grace_steps for k, t in RL_TARGETS.items()} })",
    )
    ppo.add_argument(
        "--reduction-factor",
        type=int,
        help=f"ASHA keeps 1 in this many trials per rung ({PPO_DEFAULTS['reduction_factor']})",
    )
    ppo.add_argument(
        "--report-every",
        type=int,
        help=f"env steps between a trial's tuning scores ({PPO_DEFAULTS['report_every']})",
    )
    ppo.add_argument("--n-envs", type=int, help="training envs (default: the zoo file's)")
    ppo.add_argument("--hyperparams", type=Path, help="the zoo file (hyperparams/<target>.yml)")
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="JSON",
        help="continue the search of this report: its finished trials count for the sampler "
        "(Optuna is told their scores), the stopping rule and the curve; the new trials are "
        "added (the same target, objective and tuning episodes)",
    )
    p.add_argument(
        "--redraw",
        type=Path,
        default=None,
        metavar="JSON",
        help="no search: rewrite the .md, the curve figure and (RL) the yml of this report",
    )
    again = p.add_argument_group(
        "re-scoring an RL search's finalists on more training seeds (no search)"
    )
    again.add_argument(
        "--rescore",
        type=Path,
        default=None,
        metavar="JSON",
        help="train the best --rescore-top full-budget trials of this RL report again on each "
        "of --rescore-seeds, as the search trained them, and select the setting with the best "
        "mean tuning score over the search's seed and these (the report gains 'rescoring'; "
        "'best' becomes the selected setting)",
    )
    again.add_argument(
        "--rescore-top",
        type=int,
        default=None,
        help=f"finalists: the best full-budget trials ({defaults.rescore_top})",
    )
    again.add_argument(
        "--rescore-seeds",
        type=int,
        nargs="+",
        default=None,
        help=f"training seeds besides the search's own ({' '.join(map(str, defaults.rescore_seeds))})",
    )
    ns = p.parse_args(argv)
    _check(p, ns)
    for name, value in rl_defaults(ns.target).items():
        if getattr(ns, name) is None:
            setattr(ns, name, value)
    if ns.plateau_trials is None:
        ns.plateau_trials = PLATEAU_DEFAULTS[ns.target]
    if ns.out is None:
        ns.out = defaults.out if ns.rescore is None else ns.rescore.parent
    budget = ns.time_budget_s if ns.time_budget_s and ns.time_budget_s > 0 else None
    given = list(sys.argv[1:] if argv is None else argv)
    values = {**vars(ns), "time_budget_s": budget, "argv": given}
    return Args(**{k: values[k] for k in asdict(defaults)})


def _check(p: argparse.ArgumentParser, ns: argparse.Namespace) -> None:
    """Errors that name the option, the value given and what is allowed."""
    if ns.trials < 1:
        p.error(f"--trials must be >= 1, got {ns.trials}")
    if ns.concurrent is not None and ns.concurrent < 1:
        p.error(f"--concurrent must be >= 1, got {ns.concurrent}")
    if ns.tuning_duration_s is not None and not ns.tuning_duration_s > 0:
        p.error(f"--tuning-duration-s must be > 0 seconds, got {ns.tuning_duration_s}")
    if ns.plateau_trials is not None and ns.plateau_trials < 0:
        p.error(f"--plateau-trials must be >= 0 (0: no plateau rule), got {ns.plateau_trials}")
    if not (math.isfinite(ns.plateau_delta) and ns.plateau_delta >= 0):
        p.error(f"--plateau-delta must be a finite number >= 0, got {ns.plateau_delta}")
    given = [name for name in PPO_DEFAULTS if getattr(ns, name) is not None]
    if ns.target not in RL_TARGETS and given:
        flags = ", ".join(f"--{name.replace('_', '-')}" for name in given)
        p.error(
            f"{flags} only apply to the RL targets {list(RL_TARGETS)}, got --target {ns.target}"
        )
    for name in ("timesteps", "grace_steps", "report_every", "n_envs"):
        value = getattr(ns, name)
        if value is not None and value < 1:
            p.error(f"--{name.replace('_', '-')} must be an integer >= 1, got {value}")
    if ns.reduction_factor is not None and ns.reduction_factor < 2:
        p.error(f"--reduction-factor must be an integer >= 2, got {ns.reduction_factor}")
    defaults = rl_defaults(ns.target)
    steps = {k: getattr(ns, k) or defaults[k] for k in ("report_every", "grace_steps", "timesteps")}
    if not steps["report_every"] <= steps["grace_steps"] <= steps["timesteps"]:
        p.error(
            f"{ns.target} needs --report-every <= --grace-steps <= --timesteps (a report at every rung), "
            f"got {steps['report_every']}, {steps['grace_steps']}, {steps['timesteps']}"
        )
    if ns.hyperparams is not None and not ns.hyperparams.is_file():
        p.error(
            f"--hyperparams {ns.hyperparams}: no such file (a zoo yml, e.g. hyperparams/sac.yml)"
        )
    if ns.redraw is not None and not ns.redraw.is_file():
        p.error(f"--redraw {ns.redraw}: no such report (a <target>.json of this script)")
    if ns.resume is not None and not ns.resume.is_file():
        p.error(f"--resume {ns.resume}: no such report (a <target>.json of this script)")
    if ns.resume is not None and ns.redraw is not None:
        p.error("--resume continues a search and --redraw runs none: give one of them")
    if ns.rescore is not None:
        if not ns.rescore.is_file():
            p.error(f"--rescore {ns.rescore}: no such report (a <target>.json of this script)")
        if ns.resume is not None or ns.redraw is not None:
            p.error("--rescore runs no search: give it without --resume and --redraw")
    for name in ("rescore_top", "rescore_seeds"):  # given only with --rescore, else defaults
        value = getattr(ns, name)
        if value is not None and ns.rescore is None:
            flag = "--" + name.replace("_", "-")
            p.error(f"{flag} {value} is a setting of --rescore, which was not given")
        if value is None:
            setattr(ns, name, getattr(Args(), name))
    if ns.rescore_top < 1:
        p.error(f"--rescore-top must be an integer >= 1, got {ns.rescore_top}")
    if min(ns.rescore_seeds) < 0 or len(set(ns.rescore_seeds)) < len(ns.rescore_seeds):
        p.error(f"--rescore-seeds must be distinct integers >= 0, got {ns.rescore_seeds}")


def trial_settings(args: Args) -> dict:
    """The plain settings every trial of ``args.target`` receives, and the tuning episodes
    (recorded in the report; the trials read them from the protocol)."""
    from auv_bench.protocol import FIN_RATE_LIMIT_DPS, TUNING_EPISODES, tuning_episodes_for
    from auv_env.rl import load_hyperparams

    base = None if args.target == "mrac" else load_hyperparams(args.hyperparams, ENV_ID)
    # an agent that trains on randomised buoyancy or hydrodynamics is searched on that too (a
    # student on its teacher's distribution, which it observes without the privileged entries)
    chosen = TUNING_EPISODES if base is None else tuning_episodes_for(_trains_on(args, base))
    episodes = chosen.as_dict()
    if args.tuning_duration_s is not None:
        for entry in episodes:
            entry["options"] = {**entry["options"], "duration_s": args.tuning_duration_s}
    common = {"episodes": episodes, "fin_rate_limit_dps": FIN_RATE_LIMIT_DPS}
    if args.target == "mrac":
        return common
    return {
        **common,
        "hyperparams": _shown(args.hyperparams),
        "target": args.target,
        "base_entry": base,
        "timesteps": args.timesteps,
        "report_every": args.report_every,
        "n_envs": args.n_envs,
        "vec": "batched",  # train_rl's default training env
        "seed": args.seed,
    }


def _trains_on(args: Args, base: dict) -> dict | None:
    """The env keyword arguments an RL target trains on: its file's, or a student's
    teacher's (less the privileged entries)."""
    if not RL_TARGETS[args.target].distill:
        return base.get("env_kwargs")
    from auv_env.rl.rma import DistillSettings, load_teacher

    return load_teacher(DistillSettings.from_entry(base).teacher).student_env_kwargs


def _shown(path: Path) -> str:
    """``path`` relative to the repository when inside it (reports name no local paths)."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


# ---------------------------------------------------------------------- the search
def first_points(args: Args, settings: dict) -> list[dict]:
    """The first trials: the paper's MRAC settings, or the zoo file's own RL setting."""
    if args.target == "mrac":
        return MRAC_POINTS
    return [rl_point(args.target, settings["base_entry"])]


def scheduler_settings(args: Args) -> dict | None:
    """ASHA's settings for an RL search (None for mrac: one report per trial, no scheduler)."""
    if args.target not in RL_TARGETS:
        return None
    rungs, rung = [], args.grace_steps
    while rung < args.timesteps:
        rungs.append(rung)
        rung *= args.reduction_factor
    return {
        "name": "ASHA (auv_bench.search.asha_scheduler: the rule of Ray Tune's ASHAScheduler), one bracket",
        "time_attr": "timesteps",
        "grace_period": args.grace_steps,
        "reduction_factor": args.reduction_factor,
        "max_t": args.timesteps,
        "rungs": rungs,
        "report_every": args.report_every,
    }


def run_search(args: Args) -> dict:
    """Run the search on Ray Tune and return the report written to ``<out>/<target>.json``."""
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    from auv_bench.parallel import connect, ship_scripts_by_value

    ray = connect(args.ray, num_cpus=args.concurrent)  # a new local Ray: --concurrent CPUs
    ship_scripts_by_value(_trial)
    settings = trial_settings(args)
    space = space_of(args.target, settings.get("base_entry"))
    previous = None
    param_space = {name: getattr(tune, kind)(*a) for name, (kind, a, _) in space.items()}
    if args.resume is None:
        points = first_points(args, settings)
        searcher = OptunaSearch(
            metric="score", mode="max", seed=args.seed, points_to_evaluate=points
        )
    else:
        previous = resumable(args, settings)
        if previous.get("rescoring"):
            # new trials may change the finalists, so the re-scored selection is not carried on
            print(
                f"--resume {args.resume}: its re-scoring is not carried over (the new trials may "
                "change the finalists); the resumed report's best is the search's own, run "
                "--rescore on it again",
                file=sys.stderr,
            )
        points = previous["first_points"]
        done = sorted(
            (t for t in previous["trials"] if t.get("finish_order") is not None),
            key=lambda t: t["finish_order"],
        )
        # Optuna is told the earlier trials and their scores. Its random start-up samples come
        # from its seed alone, whatever it is told: the seed moves on by the number of earlier
        # trials, so that a resumed search does not draw the earlier run's samples again.
        sampler_seed = args.seed + len(previous["trials"])
        searcher = OptunaSearch(
            space=optuna_space(space),
            metric="score",
            mode="max",
            seed=sampler_seed,
            points_to_evaluate=[t["config"] for t in done],
            evaluated_rewards=[t["score"] for t in done],
        )
        param_space = None  # the searcher holds the space
    asha = scheduler_settings(args)
    scheduler = None
    if asha is not None:
        scheduler = asha_scheduler(
            time_attr=asha["time_attr"],
            metric="score",
            mode="max",
            max_t=asha["max_t"],
            rungs=asha["rungs"],
            reduction_factor=asha["reduction_factor"],
        )
        if previous is not None:
            asha["earlier_rung_entries"] = scheduler.record_earlier(previous["trials"])
    rule = StoppingRule(args.plateau_trials, args.plateau_delta, args.time_budget_s)
    records = TrialRecords(rule, None if asha is None else asha["max_t"])
    if previous is not None:
        records.preload(previous)
    stopper, callback = _tune_hooks(records)
    storage = tempfile.mkdtemp(prefix="auv_search_")
    tuner = tune.Tuner(
        tune.with_parameters(_trial, target=args.target, settings=settings),
        param_space=param_space,
        tune_config=tune.TuneConfig(
            search_alg=searcher,
            scheduler=scheduler,
            num_samples=args.trials,
            max_concurrent_trials=args.concurrent,
            reuse_actors=True,
        ),
        run_config=tune.RunConfig(
            name=f"search_{args.target}",
            storage_path=storage,
            stop=stopper,
            verbose=0,
            callbacks=[callback],
        ),
    )
    start = time.perf_counter()
    grid = tuner.fit()
    wall = time.perf_counter() - start
    errors = [str(r.error).strip().splitlines()[-1] for r in grid if r.error is not None]
    if not records.order:
        raise RuntimeError(
            f"no trial of the {args.target} search finished ({errors}); see {storage}"
        )
    report = _report(args, points, settings, asha, records, errors, wall, ray.cluster_resources())
    if previous is not None:
        report["sampler"] = report["sampler"].replace(f"seed {args.seed}", f"seed {sampler_seed}")
    return _with_earlier_runs(report, previous)


def _with_earlier_runs(report: dict, previous: dict | None) -> dict:
    """``report`` with ``runs``: every run of the search (earlier ones from ``previous``, the
    report it resumed), and the search's total wall time."""
    this = {k: report[k] for k in ("command", "wall_time_s", "trials_started", "concurrent")}
    this["stopped_by"] = report["stopping_rule"]["stopped_by"]
    if previous is None:
        report["runs"] = [this]
        return report
    earlier = previous.get("runs") or [
        {
            "command": previous.get("command"),
            "wall_time_s": previous.get("wall_time_s"),
            "trials_started": previous.get("trials_started"),
            "concurrent": previous.get("concurrent"),
            "stopped_by": previous.get("stopping_rule", {}).get("stopped_by"),
        }
    ]
    this["trials_started"] -= previous.get("trials_started", 0)
    report["runs"] = [*earlier, this]
    report["wall_time_s"] = round(sum(float(r["wall_time_s"] or 0.0) for r in report["runs"]), 1)
    return report


def optuna_space(space: dict[str, tuple[str, tuple, str]]) -> dict:
    """A space of this module as Optuna distributions (what ``OptunaSearch`` needs when it is
    told earlier trials' scores)."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution

    out = {}
    for name, (kind, arguments, _) in space.items():
        if kind == "choice":
            out[name] = CategoricalDistribution(list(arguments[0]))
        elif kind in ("uniform", "loguniform"):
            out[name] = FloatDistribution(*arguments, log=kind == "loguniform")
        else:
            raise ValueError(f"{name}: no Optuna form of the distribution {kind!r}")
    return out


def space_record(space: dict[str, tuple[str, tuple, str]]) -> dict[str, dict]:
    """A search space as its report records it: per key, distribution, arguments, meaning."""
    return {
        k: {"distribution": kind, "arguments": list(a), "meaning": doc}
        for k, (kind, a, doc) in space.items()
    }


def _space_ranges(record: dict[str, dict]) -> dict[str, list]:
    """What makes two recorded spaces the same search: each key's distribution and arguments
    (as JSON gives them back), not the wording of its meaning."""
    return {k: json.loads(json.dumps([v.get("distribution"), v.get("arguments")]))
            for k, v in record.items()}  # fmt: skip


def resumable(args: Args, settings: dict) -> dict:
    """The report of ``--resume``, checked to be the same search: target, objective, space
    and tuning episodes.

    :raises ValueError: naming what differs
    """
    previous = json.loads(Path(args.resume).read_text(encoding="utf-8"))
    mine = {
        "target": args.target,
        "objective": _objective(),
        "space": _space_ranges(space_record(space_of(args.target, settings.get("base_entry")))),
        "episodes": settings["episodes"],
    }
    theirs = {
        "target": previous.get("target"),
        "objective": previous.get("objective"),
        "space": _space_ranges(previous.get("space") or {}),
        "episodes": previous.get("trial_settings", {}).get("episodes"),
    }
    for key, value in mine.items():
        if theirs[key] != value:
            raise ValueError(
                f"--resume {args.resume}: its {key} is {theirs[key]!r}, but this search's is "
                f"{value!r}; a search resumes only itself"
            )
    if not any(t.get("finish_order") is not None for t in previous["trials"]):
        raise ValueError(f"--resume {args.resume}: the report has no finished trial")
    return previous


def _metrics(metrics: dict) -> dict:
    keep = ("score", "mean_error_norm_ref", "saturated_fraction", "terminated_fraction")
    keep += ("timesteps", "cpu_s", "wall_s", "episode_wall_s", "rejected")
    return {k: metrics[k] for k in keep if k in metrics}


def _report(args, points, settings, asha, records, errors, wall, resources) -> dict:
    space = space_of(args.target, settings.get("base_entry"))
    trials = []
    for record in records.trials.values():
        reports = record["reports"]
        trial = {
            "trial_id": record["trial_id"],
            "config": {k: record["config"][k] for k in space},
            **reports[-1],
            "status": record.get("status", CUT),
            "finish_order": record.get("finish_order"),
            **({"earlier_run": True} if record.get("resumed") else {}),
        }
        if asha is not None:
            trial["curve"] = [{k: r[k] for k in ("timesteps", "score", "cpu_s")} for r in reports]
        trials.append(trial)
    trials.sort(key=lambda t: -t["score"])  # best first
    finished = [t for t in trials if t["finish_order"] is not None]
    best = finished[0]
    extra = {}
    if args.target == "mrac":
        extra["controller_kwargs"] = mrac_kwargs(best["config"])
    else:
        n_envs = settings["n_envs"] or int(settings["base_entry"]["n_envs"])
        extra["hyperparams"] = rl_entry(
            args.target, settings["base_entry"], best["config"], n_envs, args.timesteps
        )
    shown_settings = {k: v for k, v in settings.items() if k != "scripts"}
    report = {
        "target": args.target,
        "objective": _objective(),
        "space": space_record(space),
        "sampler": f"Optuna TPE via ray.tune.search.optuna.OptunaSearch, seed {args.seed}",
        "scheduler": asha,
        "stopping_rule": {"rule": records.rule.describe(args.trials),
                          "plateau_trials": args.plateau_trials,
                          "plateau_delta": args.plateau_delta,
                          "time_budget_s": args.time_budget_s,
                          "max_trials": args.trials,
                          "stopped_by": records.rule.reason or f"all {args.trials} trials ran"},
        "first_points": points,
        "trial_settings": shown_settings,
        "trials_requested": args.trials,
        "trials_started": len(trials),
        "trials_finished": len(finished),
        "trials_by_status": {s: sum(t["status"] == s for t in trials)
                             for s in dict.fromkeys(t["status"] for t in trials)},
        "errors": errors,
        "time_budget_s": args.time_budget_s,
        "wall_time_s": round(wall, 1),
        "trial_cpu_s": round(sum(_trial_seconds(t) for t in trials), 1),
        "cluster_cpus": resources.get("CPU"),
        "concurrent": args.concurrent,
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs on the driver",
        "best": {**best, **extra},
        "first_points_scores": [t for t in trials if t["config"] in points],
        "curve": records.curve(),
        "trials": trials,
        "command": "python scripts/search.py " + " ".join(args.argv),
    }  # fmt: skip
    return report


def _trial_seconds(trial: dict) -> float:
    """A trial's CPU seconds (older reports: its wall seconds, the only time they kept)."""
    return float(trial.get("cpu_s", trial.get("episode_wall_s", 0.0)))


def _objective() -> str:
    from auv_bench.tuning import OBJECTIVE

    return OBJECTIVE


# ---------------------------------------------------------------------- re-scoring
def finalists(report: dict, top: int) -> list[dict]:
    """The ``top`` best trials of an RL search report that trained to its full budget, best
    first (trials that ASHA stopped or the search cut are not finalists: their scores are
    from a shorter budget)."""
    full = [t for t in report["trials"] if t.get("status") == FULL]
    return sorted(full, key=lambda t: -t["score"])[:top]


def rescore_trial(config: dict, target: str, settings: dict) -> dict:
    """One setting trained as a search trial is (:func:`score_rl`, the full budget) with the
    training seed ``settings["seed"]``, scored once at the end: its final tuning-score metrics.

    Scoring along the way is skipped; it does not change the training (the scores only read
    the policy), so on the search's own seed this reproduces the trial's score."""
    import numba

    numba.set_num_threads(1)  # one call per CPU, as a trial
    quiet = {**settings, "target": target, "report_every": settings["timesteps"]}
    return score_trial(config, quiet, lambda out: None)


def rescore(report: dict, top: int, seeds: list[int], ray_address: str | None) -> dict:
    """``report`` with its finalists trained again on ``seeds`` and the setting with the best
    mean tuning score selected.

    Every trial of an RL search trains on one seed (``trial_settings.seed``), so the search
    ranks a setting together with that seed's luck; the re-scoring trains the best ``top``
    full-budget trials (:func:`finalists`) on each seed of ``seeds`` exactly as the search
    trained them and ranks them by their mean over all their seeds (the search's score
    counts as its seed's). The returned report gains ``rescoring`` (the rule, the finalists'
    scores per seed, their mean and minimum, the CPU and wall seconds) and its ``best`` is the
    selected setting, with ``mean_score`` and ``seed_scores``; the search's own best stays in
    ``trials`` and is named in ``rescoring.search_best``.

    :param ray_address: None trains the calls one after the other here; a string runs them on
        Ray (:func:`auv_bench.parallel.run_in_order`)
    :raises ValueError: not an RL report, a seed that is the search's own, or no full-budget
        trial
    """
    from auv_bench.parallel import run_in_order

    target, settings = report.get("target"), report["trial_settings"]
    if target not in RL_TARGETS:
        raise ValueError(
            f"--rescore: the report's target is {target!r}; re-scoring is for the RL targets "
            f"{list(RL_TARGETS)}, whose score depends on the training seed"
        )
    own = int(settings["seed"])
    if own in seeds:
        raise ValueError(
            f"--rescore-seeds {seeds}: seed {own} is the search's own (its trials' scores); "
            "give other seeds"
        )
    chosen = finalists(report, top)
    if not chosen:
        raise ValueError(f"--rescore: no trial of the {target} search trained to its full budget")
    calls = [
        (rescore_trial, (t["config"], target, {**settings, "seed": seed}))
        for t in chosen
        for seed in seeds
    ]
    start = time.perf_counter()
    outs = iter(list(run_in_order(calls, ray_address)))
    rows = []
    for trial in chosen:
        runs = {str(seed): _metrics(next(outs)) for seed in seeds}
        scores = {str(own): trial["score"], **{k: r["score"] for k, r in runs.items()}}
        rows.append({
            "trial_id": trial["trial_id"],
            "finish_order": trial["finish_order"],
            "config": trial["config"],
            "seed_scores": scores,
            "mean_score": float(np.mean(list(scores.values()))),
            "min_score": float(min(scores.values())),
            "runs": runs,
            "cpu_s": round(sum(r["cpu_s"] for r in runs.values()), 1),
        })  # fmt: skip
    selected = max(rows, key=lambda r: r["mean_score"])  # the better search score on a tie
    out = copy.deepcopy(report)
    out["rescoring"] = {
        "rule": (
            f"the best {top} trials that trained to the full budget, trained again on seeds "
            f"{seeds} as the search trained them (seed {own}); the setting with the best mean "
            "tuning score over its seeds is the best"
        ),
        "top": top,
        "seeds": [own, *seeds],
        "finalists": rows,
        "selected": selected["trial_id"],
        "search_best": {k: _search_best(report)[k] for k in ("trial_id", "score")},
        "cpu_s": round(sum(r["cpu_s"] for r in rows), 1),
        "wall_time_s": round(time.perf_counter() - start, 1),
        "concurrent": None if ray_address is None else _cluster_cpus(),
    }
    trial = next(t for t in report["trials"] if t["trial_id"] == selected["trial_id"])
    n_envs = settings["n_envs"] or int(settings["base_entry"]["n_envs"])
    out["best"] = {
        **trial,
        "mean_score": selected["mean_score"],
        "seed_scores": selected["seed_scores"],
        "hyperparams": rl_entry(
            target, settings["base_entry"], trial["config"], n_envs, settings["timesteps"]
        ),
    }
    return out


def _search_best(report: dict) -> dict:
    """The finished trial with the best score (the search's best before any re-scoring)."""
    return max(
        (t for t in report["trials"] if t.get("finish_order") is not None),
        key=lambda t: t["score"],
    )


def _cluster_cpus() -> float | None:
    import ray

    return ray.cluster_resources().get("CPU")


# ---------------------------------------------------------------------- outputs
def train_best(target: str, folder: str = "results/search") -> str:
    """The command that trains the best setting of an RL search (its yml in ``folder``) on
    five seeds."""
    return (
        f"python scripts/train_rl.py --train --agent {Path(best_yml(target)).stem} "
        f"--hyperparams {folder} --seeds 0 1 2 3 4"
    )


def write_outputs(report: dict, folder: Path) -> list[Path]:
    """The report's summary ``<target>.md``, its curve ``<target>_curve.png`` (when the report
    records the order of its trials) and, for an RL target, the best setting
    ``<target>_searched.yml``."""
    from auv_bench.figures import search_curve_figure

    target = report["target"]
    written = [folder / f"{target}.md"]
    write_markdown(report, written[0])
    if search_curve_figure(report, folder / f"{target}_curve.png"):
        written.append(folder / f"{target}_curve.png")
    if target in RL_TARGETS:
        written.append(folder / best_yml(target))
        write_best_yml(report, written[-1])
    return written


def _folder(path: Path) -> str:
    """Where a report's outputs are, as its yml's train command names them: the repository's
    ``results/search`` for the committed searches (wherever the package keeps them)."""
    from auv_bench.controllers import search_result_path

    if Path(path).resolve() == search_result_path("mrac").parent.resolve():
        return "results/search"
    return _shown(path)


def write_best_yml(report: dict, path: Path) -> None:
    """The best RL trial's zoo entry (``report["best"]["hyperparams"]``) as a zoo file."""
    best, first = report["best"], report["first_points_scores"]
    target = report["target"]
    baseline = f"; the file's own setting: {first[0]['score']:.4f}" if first else ""
    header = "\n".join([
        f"{target.upper()} for {ENV_ID}: the best trial of `python scripts/search.py --target {target}`, generated",
        f"from {report['target']}.json (rewrite with scripts/search.py --redraw); do not edit.",
        f"Tuning score {best['score']:.4f} after {best['timesteps']} env steps{baseline}."
        + _rescored_line(report),
        "n_timesteps is the budget the setting was scored at"
        + (" (the lin_ rate decays over it)." if str(best["hyperparams"]["learning_rate"]).startswith("lin_") else "."),
        f"Searched: {', '.join(report['space'])}; the rest is {report['trial_settings']['hyperparams']}.",
        f"Train it: {train_best(target, _folder(path.parent))}",
    ])  # fmt: skip
    write_zoo_yml(best["hyperparams"], path, header)


def _rescored_line(report: dict) -> str:
    """The yml header's words on the re-scoring ('' when the report has none)."""
    again = report.get("rescoring")
    if not again:
        return ""
    best = report["best"]
    seeds = ", ".join(f"{v:.4f} (seed {k})" for k, v in best["seed_scores"].items())
    return (
        f"\nSelected by re-scoring the best {again['top']} full-budget trials on seeds "
        f"{again['seeds']}: mean {best['mean_score']:.4f} over {seeds}."
    )


def write_markdown(report: dict, path: Path) -> None:
    """A short human-readable summary of a search report."""
    best = report["best"]
    lines = [
        f"# {report['target']} search (Ray Tune + Optuna)",
        "",
        f"Objective: {report['objective']}.",
        "",
        f"{report['trials_finished']} trials ({report['trials_requested']} requested, "
        f"{_budget(report['time_budget_s'])}) in {report['wall_time_s']:.0f} s wall time on "
        f"{report['cluster_cpus']:.0f} CPU{'' if report['cluster_cpus'] == 1 else 's'} "
        f"({report['trial_cpu_s']:.0f} s inside the trials); "
        f"{report['sampler']}. Command: `{report['command']}`.",
        "",
    ]
    rule = report.get("stopping_rule")
    if rule:
        statuses = ", ".join(f"{n} {s}" for s, n in report["trials_by_status"].items())
        lines += [
            f"Stopping rule: {rule['rule']}. Stopped by {rule['stopped_by']}. "
            f"{report['trials_started']} trials started ({statuses}).",
            "",
        ]
    asha = report.get("scheduler")
    if asha:
        lines += [
            f"Scheduler: {asha['name']} on env steps: a trial reports its tuning score every "
            f"{asha['report_every']} steps; at the rungs {', '.join(map(str, asha['rungs']))} "
            f"it continues only in the best 1/{asha['reduction_factor']} of the trials that "
            "reached that rung so far; "
            f"full budget {asha['max_t']} steps. A trial's score is its last report."
            + (
                f" This run's rungs started with the {asha['earlier_rung_entries']} scores that "
                "the earlier runs' trials had there."
                if asha.get("earlier_rung_entries")
                else ""
            ),
            "",
        ]
    if report.get("curve"):
        lines += [
            f"Best-so-far curve: `{report['target']}_curve.png` (the best score against "
            "finished trials and against the finished trials' cumulative CPU seconds; "
            "`curve` in the JSON).",
            "",
        ]
    else:
        lines += [
            "Best-so-far curve: not available. This search did not record the order in "
            "which its trials finished (its JSON lists the trials by score only), so no "
            "curve is drawn rather than one in an invented order.",
            "",
        ]
    if report["target"] in RL_TARGETS:
        first = report["first_points_scores"]
        versus = (
            f"; the zoo file's own setting (the first trial): {first[0]['score']:.5f} after "
            f"{first[0]['timesteps']} env steps ({first[0]['status']})"
            if first
            else ""
        )
        mean = (
            f" (selected by re-scoring: mean {best['mean_score']:.5f} over its training seeds)"
            if "mean_score" in best
            else ""
        )
        lines += [
            f"Best: {best['score']:.5f} after {best['timesteps']} env steps{mean}{versus}. The best "
            f"setting as a zoo file: `{best_yml(report['target'])}`; train it with "
            f"`{train_best(report['target'], _folder(path.parent))}`.",
            "",
        ]
    again = report.get("rescoring")
    if again:
        seeds = again["seeds"]
        lines += [
            f"Re-scoring (`{again.get('command', 'scripts/search.py --rescore')}`): "
            f"{again['rule']}. {again['cpu_s'] / 3600:.2f} CPU-h in "
            f"{again['wall_time_s'] / 60:.0f} min. Selected: {again['selected']} (the search's "
            f"best on its own seed: {again['search_best']['trial_id']}, "
            f"{again['search_best']['score']:.5f}).",
            "",
            "| finalist | finished | " + " | ".join(f"seed {s}" for s in seeds) + " | mean | min |",
            "|---" * (len(seeds) + 4) + "|",
        ]
        for row in again["finalists"]:
            cells = " | ".join(f"{row['seed_scores'][str(s)]:.5f}" for s in seeds)
            lines.append(
                f"| {row['trial_id']} | {row['finish_order']} | {cells} | "
                f"{row['mean_score']:.5f} | {row['min_score']:.5f} |"
            )
        lines.append("")
    lines += ["| parameter | space | best |", "|---|---|---|"]
    for name, spec in report["space"].items():
        lines.append(
            f"| {name} ({spec['meaning']}) | {_space(spec)} | {_fmt(best['config'][name])} |"
        )
    steps = report["target"] in RL_TARGETS
    columns = ["trial", "score", *(["env steps", "status"] if steps else []), "configuration"]
    lines += ["", "| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    shown = report["trials"][:5] + [
        t for t in report["first_points_scores"] if t not in report["trials"][:5]
    ]
    for t in shown:
        tag = " (first points)" if t in report["first_points_scores"] else ""
        config = ", ".join(f"{k}={_fmt(v)}" for k, v in t["config"].items())
        more = f" {t['timesteps']} | {t['status']} |" if steps else ""
        lines.append(
            f"| rank {report['trials'].index(t) + 1}{tag} | {t['score']:.5f} |{more} {config} |"
        )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _budget(seconds: float | None) -> str:
    return "no time budget" if seconds is None else f"time budget {seconds:.0f} s"


def _space(spec: dict) -> str:
    if spec["distribution"] == "choice":
        return "one of " + ", ".join(str(v) for v in spec["arguments"][0])
    low, high = spec["arguments"]
    return f"{spec['distribution']} [{low:g}, {high:g}]"


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def main(argv: list[str] | None = None) -> int:
    """``scripts/search.py``: a search, or ``--redraw`` of a report."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    args = parse_args(argv)
    if args.redraw is not None:
        report = json.loads(args.redraw.read_text(encoding="utf-8"))
        written = write_outputs(report, args.redraw.parent)
        print(f"wrote {', '.join(str(p) for p in written)}")
        if not report.get("curve"):
            print(f"{args.redraw} does not record the order of its trials: no curve drawn")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    if args.rescore is not None:
        return _main_rescore(args)
    report = run_search(args)
    (args.out / f"{args.target}.json").write_text(json.dumps(report, indent=1) + "\n")
    written = write_outputs(report, args.out)
    best = report["best"]
    print(
        f"{report['trials_finished']} trials in {report['wall_time_s']:.0f} s "
        f"({report['stopping_rule']['stopped_by']}); best score {best['score']:.5f}: "
        f"{best['config']}; wrote {args.out / args.target}.json, "
        f"{', '.join(p.name for p in written)}"
    )
    return 0


def _main_rescore(args: Args) -> int:
    """``--rescore``: the report with its finalists trained again, its .md, figure and yml."""
    from auv_bench.parallel import connect

    report = json.loads(args.rescore.read_text(encoding="utf-8"))
    address = None
    if args.ray or args.concurrent != 1:  # on Ray: one call per CPU (--concurrent of them)
        connect(args.ray, num_cpus=args.concurrent)
        address = args.ray
    out = rescore(report, args.rescore_top, args.rescore_seeds, address)
    out["rescoring"]["command"] = "python scripts/search.py " + " ".join(args.argv)
    path = args.out / f"{out['target']}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    written = write_outputs(out, args.out)
    for row in out["rescoring"]["finalists"]:
        print(
            f"trial {row['trial_id']} (finished {row['finish_order']}): "
            + ", ".join(f"seed {k} {v:.5f}" for k, v in row["seed_scores"].items())
            + f"; mean {row['mean_score']:.5f}"
        )
    print(
        f"selected {out['best']['trial_id']} (mean {out['best']['mean_score']:.5f}); wrote "
        f"{path}, {', '.join(p.name for p in written)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
