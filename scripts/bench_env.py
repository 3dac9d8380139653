"""Benchmark MjCoverage-v0: env steps/s against the raw physics of the same trajectory.

For each grid size and obstacle setting, one run records an env episode under seeded
random actions, then replays the same actions through ``mj_step`` on a fresh MjData of
the same model (same substeps): the ratio env step / raw physics is the env's overhead.
Also: reset time per grid size, and the native vector env against one env.
Medians over --reps repetitions (the ratio: the median of the per-repetition ratios, each
measured side by side, so that load that comes and goes between repetitions cancels);
prints a table and JSON.

    python scripts/bench_env.py            # full run, about 2 minutes on 2 cores
    python scripts/bench_env.py --quick    # smoke run
    python scripts/bench_env.py --vector-only   # the vector env against one env only
    python scripts/bench_env.py --grids 40 --env open_map=true   # with the open channel
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import mjcov
from mjcov.cli._args import int_in
from mjcov.env import CoverageEnv
from mjcov.machine import describe_machine
from mjcov.vector import CoverageVectorEnv

HOLD = 10
"""Env steps each random action is held for (a drive-and-turn pattern, not jitter)."""


def actions(n: int, seed: int) -> np.ndarray:
    """Seeded random wheel torques, each held for HOLD steps."""
    rng = np.random.default_rng(seed)
    return np.repeat(rng.uniform(-1, 1, (n // HOLD + 1, 2)), HOLD, axis=0)[:n].astype(np.float32)


def time_env_and_raw(kwargs: dict, steps: int, seed: int) -> dict[str, float]:
    """us per env step and per raw physics step of the same trajectory, and the reset time."""
    env = CoverageEnv(**kwargs)
    t = time.perf_counter()
    env.reset(seed=seed)
    reset_s = time.perf_counter() - t
    acts = actions(steps, seed)
    qpos0 = env.data.qpos.copy()
    t = time.perf_counter()
    for a in acts:
        env.step(a)
    env_us = (time.perf_counter() - t) / steps * 1e6
    m, d = env.model, mujoco.MjData(env.model)
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    ctrl = d.ctrl
    t = time.perf_counter()
    for left, right in acts.tolist():
        ctrl[0], ctrl[1] = left, right
        mujoco.mj_step(m, d, nstep=env.frame_skip)
    raw_us = (time.perf_counter() - t) / steps * 1e6
    return {"env_us": env_us, "raw_us": raw_us, "ratio": env_us / raw_us, "reset_s": reset_s}


def time_vector(num_envs: int, steps: int, seed: int, warmup: int = 50) -> dict[str, float]:
    """Env steps/s of one env and of the native vector env, side by side, each after
    ``warmup`` untimed steps (a fresh worker's first steps fault its pages in)."""
    n = steps // num_envs * 2  # vector steps timed
    single = CoverageEnv()
    single.reset(seed=seed)
    acts = actions(warmup + max(steps, n), seed)
    for a in acts[:warmup]:
        single.step(a)
    t = time.perf_counter()
    for a in acts[warmup:warmup + steps]:
        _, _, te, tr, _ = single.step(a)
        if te or tr:
            single.reset()
    one = steps / (time.perf_counter() - t)
    venv = gym.make_vec(mjcov.ENV_ID, num_envs=num_envs)
    assert isinstance(venv.unwrapped, CoverageVectorEnv)
    venv.reset(seed=seed)
    batch = np.repeat(acts[:, None, :], num_envs, axis=1)
    for a in batch[:warmup]:
        venv.step(a)
    t = time.perf_counter()
    for a in batch[warmup:warmup + n]:
        venv.step(a)
    vec = n * num_envs / (time.perf_counter() - t)
    venv.close()
    return {"single_sps": one, "vector_sps": vec, "vector_over_single": vec / one}


def env_arg(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` with a JSON value (``open_map=true``, ``map_scales=[1,2,4]``)."""
    key, sep, value = text.partition("=")
    if key in ("grid_size", "num_obstacles"):
        raise argparse.ArgumentTypeError(f"--env {text!r}: set {key} with --grids or "
                                         f"--obstacles, not --env")
    try:
        if not sep:
            raise ValueError
        return key, json.loads(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--env {text!r}: expected KEY=VALUE with a JSON "
                                         f"value, e.g. open_map=true") from None


def median_of(fn, reps: int, *args) -> dict[str, float]:
    runs = [fn(*args, seed) for seed in range(reps)]
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int_in(1, 1000), default=5,
                   help="repetitions per setting (median)")
    p.add_argument("--steps", type=int_in(1, 10**7), default=1000, help="env steps per repetition")
    p.add_argument("--num-envs", type=int_in(1, 1024), default=8, help="worlds in the vector env")
    p.add_argument("--quick", action="store_true", help="3 reps of 200 steps")
    p.add_argument("--vector-steps", type=int_in(1, 10**7), default=4000,
                   help="env steps of one env per repetition of the vector comparison (the "
                        "vector env steps twice as many, over its worlds)")
    p.add_argument("--grids", type=int_in(8, 500), nargs="+", default=[40, 100, 500],
                   help="grid sizes of the per-grid table")
    p.add_argument("--obstacles", nargs="+", choices=("equal", "default"),
                   default=["equal", "default"],
                   help="obstacle settings of the per-grid table: 4 boxes at every grid size "
                        "(equal), or the area-scaled default")
    p.add_argument("--no-vector", action="store_true",
                   help="skip the vector env comparison (e.g. to compare two checkouts: "
                        "PYTHONPATH=OTHER_CHECKOUT python scripts/bench_env.py ...)")
    p.add_argument("--vector-only", action="store_true",
                   help="only the vector env against one env (no per-grid table)")
    p.add_argument("--env", type=env_arg, action="append", default=[], metavar="KEY=VALUE",
                   help="an env argument for the per-grid table, JSON value (repeatable), "
                        "e.g. --env open_map=true --env map_size=6")
    a = p.parse_args()
    reps, steps = (3, 200) if a.quick else (a.reps, a.steps)
    vsteps = 400 if a.quick else a.vector_steps
    if a.vector_only:
        vec = median_of(time_vector, reps, a.num_envs, vsteps)
        print(f"vector env ({a.num_envs} worlds) {vec['vector_sps']:.0f} steps/s vs one env "
              f"{vec['single_sps']:.0f}: {vec['vector_over_single']:.2f}x "
              f"(median of {reps} ratios)")
        print(json.dumps({"machine": describe_machine(), "reps": reps,
                          "vector_steps": vsteps, "num_envs": a.num_envs, **vec}))
        return
    rows = []
    for obstacles in a.obstacles:
        for g in a.grids:
            kwargs = ({"grid_size": g} | ({"num_obstacles": 4} if obstacles == "equal" else {})
                      | dict(a.env))
            r = median_of(time_env_and_raw, reps, kwargs, steps)
            n = CoverageEnv(**kwargs).config.world.obstacle_count
            rows.append({"grid_size": g, "obstacles": obstacles, "num_obstacles": n,
                         "env_steps_per_s": 1e6 / r["env_us"], "env_us": r["env_us"],
                         "raw_us": r["raw_us"], "ratio": r["ratio"],
                         "reset_s": r["reset_s"]})
    vec = {} if a.no_vector else median_of(time_vector, reps, a.num_envs, vsteps)
    equal = {r["grid_size"]: r["env_steps_per_s"] for r in rows if r["obstacles"] == "equal"}
    summary = {**vec, "num_envs": a.num_envs} if vec else {}
    if 40 in equal and 500 in equal:
        summary["ratio_500_over_40_equal_obstacles"] = equal[500] / equal[40]
    print(f"{'grid':>5} {'obstacles':>10} {'n':>4} {'steps/s':>9} {'env us':>8} "
          f"{'raw us':>8} {'ratio':>6} {'reset s':>8}")
    for r in rows:
        print(f"{r['grid_size']:>5} {r['obstacles']:>10} {r['num_obstacles']:>4} "
              f"{r['env_steps_per_s']:>9.0f} {r['env_us']:>8.1f} {r['raw_us']:>8.1f} "
              f"{r['ratio']:>6.3f} {r['reset_s']:>8.3f}")
    if "ratio_500_over_40_equal_obstacles" in summary:
        print(f"steps/s at 500 / at 40 (equal obstacles): "
              f"{summary['ratio_500_over_40_equal_obstacles']:.3f}")
    if vec:
        print(f"vector env ({a.num_envs} worlds) {vec['vector_sps']:.0f} steps/s vs one env "
              f"{vec['single_sps']:.0f}: {vec['vector_over_single']:.2f}x "
              f"(median of {reps} ratios)")
    print(json.dumps({"machine": describe_machine(),
                      "reps": reps, "steps": steps, "env": dict(a.env), "rows": rows,
                      "summary": summary}))


if __name__ == "__main__":
    main()
