"""Fingerprints of everything the batched env returns, step by step, to check that a change
leaves its outputs unchanged bit for bit.

Each case steps ``AUVAttitudeVectorEnv`` under seeded random actions (some far out of range,
some float32), with masked resets, a reseed halfway and, in ``blowup_53``, sub-envs whose
integration diverges; every line holds a sha256 prefix of the step's observations, rewards,
flags and of each info entry, and of the previous step's observations (which must not have
changed). Run it under two checkouts and compare the files::

    PYTHONPATH=<old checkout> python scripts/hash_vector_env.py old.txt
    PYTHONPATH=<new checkout> python scripts/hash_vector_env.py new.txt
    cmp old.txt new.txt

``python scripts/hash_vector_env.py OUT.txt [CASE ...]`` runs the cases named (all by default,
about two minutes). The fingerprints hold on one machine: another CPU's BLAS and libm may
differ in the last bits.
"""

import hashlib
import sys

import numpy as np

import auv_env
from auv_env.vector_env import AUVAttitudeVectorEnv


def digest(value) -> str:
    h = hashlib.sha256()
    _feed(h, value)
    return h.hexdigest()[:16]


def _feed(h, value):
    if isinstance(value, dict):
        h.update(b"{")
        for k in value:  # key order matters too
            h.update(repr(k).encode())
            _feed(h, value[k])
        h.update(b"}")
    elif isinstance(value, np.ndarray):
        h.update(f"nd{value.dtype.str}{value.shape}".encode())
        if value.dtype == object:
            for v in value.ravel():
                _feed(h, v)
        else:
            h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (tuple, list)):
        h.update(f"seq{type(value).__name__}{len(value)}".encode())
        for v in value:
            _feed(h, v)
    else:
        h.update(f"{type(value).__name__}:{value!r}".encode())


CASES = {
    # name: (num_envs, kwargs, steps)
    "random_1024": (1024, dict(scenario="random", max_episode_steps=250), 3000),
    "noise_2pct_1024": (
        1024,
        dict(
            scenario="random-2pct", sensor_noise=1.0, hydro_perturbation=0.2, max_episode_steps=300
        ),
        2000,
    ),
    "noise_37": (37, dict(scenario="random-2pct", sensor_noise=1.5, max_episode_steps=200), 4000),
    "lag_rate_37_same": (
        37,
        dict(
            scenario="random",
            fin_time_constant=0.05,
            fin_rate_limit_dps=60.0,
            sensor_noise=0.5,
            autoreset_mode="SameStep",
            max_episode_steps=150,
        ),
        3000,
    ),
    "stressed_19": (
        19,
        dict(
            scenario="paper-like",
            action_delay_steps=2,
            sensor_noise=1.0,
            stuck_fin={"fin": "port", "angle_deg": 5.0, "at_s": 3.0},
            current={
                "speed_mps": 0.3,
                "direction_deg": 40.0,
                "variation_std_mps": 0.05,
                "time_constant_s": 5.0,
            },
            privileged_obs=True,
            max_episode_steps=120,
        ),
        2000,
    ),
    "full_600_256": (256, dict(scenario="random"), 1300),
    # every 37th step, a few sub-envs get an absurd roll rate: their integration diverges
    "blowup_53": (53, dict(scenario="random", sensor_noise=0.5, max_episode_steps=200), 1500),
}


def run(name, out):
    n, kwargs, steps = CASES[name]
    env = AUVAttitudeVectorEnv(n, **kwargs)
    rng = np.random.default_rng(12345)
    obs, info = env.reset(seed=7)
    out.write(f"{name} reset {digest(obs)} {digest(info)}\n")
    previous = None
    for k in range(steps):
        scale = 3.0 if k % 97 < 5 else 1.2  # some far out-of-range actions
        actions = rng.uniform(-scale, scale, (n, 3))
        if k % 11 == 3:
            actions = actions.astype(np.float32)
        if name.startswith("blowup") and k % 37 == 5:
            env._states[rng.integers(0, n, 3), 10] = 1e12
        result = env.step(actions)
        line = " ".join(digest(x) for x in result)
        # every info entry separately, so that a mismatch names its key
        line += " | " + " ".join(f"{key}={digest(v)}" for key, v in result[4].items())
        if previous is not None:  # what the previous step returned must not have changed
            line += f" | prev={digest(previous[0])}"
        out.write(f"{name} {k} {line}\n")
        previous = (result, digest(result))
        previous = (previous[0],)
        if k % 173 == 50:
            mask = rng.random(n) < 0.3
            mask[0] = True
            o, i = env.reset(options={"reset_mask": mask})
            out.write(f"{name} reset_mask {k} {digest(o)} {digest(i)}\n")
        if k == steps // 2:
            o, i = env.reset(seed=[int(s) for s in rng.integers(0, 10**6, n)])
            out.write(f"{name} reseed {digest(o)} {digest(i)}\n")
    out.write(f"{name} states {digest(env.states)}\n")
    env.close()


if __name__ == "__main__":
    if len(sys.argv) < 2 or any(name not in CASES for name in sys.argv[2:]):
        sys.exit(f"usage: {sys.argv[0]} OUT.txt [CASE ...]; cases: {', '.join(CASES)}")
    print("auv_env from", auv_env.__file__, file=sys.stderr)  # which checkout is measured
    names = sys.argv[2:] or list(CASES)
    with open(sys.argv[1], "w") as out:
        for name in names:
            run(name, out)
            print("done", name, file=sys.stderr, flush=True)
