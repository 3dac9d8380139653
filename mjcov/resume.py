"""Resuming a run: the settings it continues with, what each resume changed, and the
run's history of where (and with what) each part of it trained."""

from __future__ import annotations

import dataclasses
from typing import Any

import mjcov
from mjcov import checkpoint, runlog
from mjcov.agent import TD3Config
from mjcov.config import POLICY_ARGS, EnvConfig
from mjcov.machine import LIBRARIES, describe_machine, library_versions
from mjcov.runconfig import INVOCATION_ONLY, LEARNING_OPTIONS, TrainConfig


def load_to_continue(path: str, cfg: TrainConfig, env_kwargs: dict[str, Any], obs_dim: int,
                     act_dim: int, td3: TD3Config) -> dict[str, Any]:
    """The checkpoint at ``path``, its saved configs filled with today's defaults (so a
    checkpoint older than a setting resumes); a one-line CheckpointError if this run cannot
    continue it (another env or network shape, or a policy-only file). With change_task,
    only the env arguments the policy senses (POLICY_ARGS) must match."""
    ckpt = checkpoint.load(path)
    if cfg.env_id == mjcov.ENV_ID:
        ckpt["env_kwargs"] = EnvConfig.with_defaults(ckpt["env_kwargs"])
    ckpt["td3_config"] = TD3Config.with_defaults(ckpt["td3_config"])
    checkpoint.check_compatible(ckpt, path, env_id=cfg.env_id, env_kwargs=env_kwargs,
                                obs_dim=obs_dim, act_dim=act_dim,
                                td3_config=dataclasses.asdict(td3),
                                env_keys=POLICY_ARGS if cfg.change_task else None)
    checkpoint.check_resumable(ckpt, path)
    return ckpt


def setting_changes(saved: dict[str, Any], current: dict[str, Any]) -> dict[str, list[Any]]:
    """The settings that differ between a checkpoint and this run: name -> [old, new]."""
    return {k: [checkpoint.plain(saved.get(k)), checkpoint.plain(current.get(k))]
            for k in checkpoint.differences(saved, current)}


def option_changes(saved: dict[str, Any], cfg: TrainConfig) -> dict[str, list[Any]]:
    """The runconfig.LEARNING_OPTIONS that ``cfg`` changes from a checkpoint's saved train
    config: name -> [old, new]. An option added since that config was written ran at its
    default there; a checkpoint without a train config records nothing."""
    if not saved:
        return {}
    before, current = dataclasses.asdict(TrainConfig()) | saved, dataclasses.asdict(cfg)
    return setting_changes({k: before[k] for k in LEARNING_OPTIONS},
                           {k: current[k] for k in LEARNING_OPTIONS})


def learner_changes(saved: dict[str, Any], td3: TD3Config) -> dict[str, list[Any]]:
    """The TD3Config fields that ``td3`` changes from a checkpoint's saved one: name ->
    [old, new]. A field added since the checkpoint was written ran at its default there;
    a field removed since is gone."""
    current = dataclasses.asdict(td3)
    kept = {k: v for k, v in saved.items() if k in current}
    return setting_changes(TD3Config.with_defaults(kept), current)


def describe_changes(changes: dict[str, list[Any]]) -> str:
    """'name old -> new, ...' ("" if nothing changed)."""
    return ", ".join(f"{k} {old!r} -> {new!r}" for k, (old, new) in changes.items())


def merge_changes(first: dict[str, list[Any]],
                  then: dict[str, list[Any]]) -> dict[str, list[Any]]:
    """The changes of two resumes in a row as one: name -> [before both, after both]."""
    merged = dict(first) | {k: [first.get(k, [old])[0], new] for k, (old, new) in then.items()}
    return {k: v for k, v in merged.items() if v[0] != v[1]}


UNRECORDED = "unrecorded"
"""Every field (machine, versions, device, dtype) of a run's part trained before mjcov
kept a run's history."""
PLACE = ("machine", "mjcov_version", *(f"{name}_version" for name in LIBRARIES), "device",
         "obs_matmul_dtype")
"""What a history entry records about where (and with what) its part of the run trained."""


def segment(step: int, changed: dict[str, list[Any]], device: str,
            obs_matmul: str) -> dict[str, Any]:
    """One entry of a run's history: the step this process (re)started it at, the
    machine, versions, device and first-layer matmul dtype it runs with, and the settings
    its resume changed. Training is bit for bit only on one kind of CPU (--obs-matmul
    auto is bfloat16 where the CPU has AMX) with the same mujoco and torch (mjcov.machine),
    so a run says where each part was made."""
    versions = tuple(v for _, v in library_versions())
    place = (describe_machine(), mjcov.__version__, *versions, device, obs_matmul)
    return {"from_step": step, **dict(zip(PLACE, place, strict=True)), "changed": changed}


def unrecorded_segment() -> dict[str, Any]:
    """The history entry of a run's part trained before mjcov kept a history."""
    return {"from_step": 0, **dict.fromkeys(PLACE, UNRECORDED), "changed": {}}


def extend_history(history: list[dict[str, Any]] | None,
                   part: dict[str, Any]) -> list[dict[str, Any]]:
    """A resumed run's history with its new ``part``. A checkpoint from before the history
    was kept gets an unrecorded first part; a last part that trained no steps (it starts
    where ``part`` does) gives way to ``part``, which takes over its changes."""
    earlier = list(history or [unrecorded_segment()])
    if earlier[-1]["from_step"] == part["from_step"]:
        last = earlier.pop()
        part = part | {"changed": merge_changes(last["changed"], part["changed"])}
    return [*earlier, part]


SCHEDULE_OPTIONS = ("utd_ratio", "learning_starts")
"""The training options that set the update schedule (Trainer._updates_due)."""


def first_schedule(learning_starts: int) -> tuple[int, int]:
    """A new run's update schedule (origin, base): updates owed at step s are
    base + int((s - origin) * utd_ratio) + 1 from origin on."""
    return max(learning_starts, 1), 0


def resumed_schedule(ckpt: dict[str, Any], changed: dict[str, Any], learning_starts: int,
                     missing: int) -> tuple[tuple[int, int], bool]:
    """The update schedule (origin, base) a resumed run goes on with, and whether it starts
    afresh. The saved one, unless the resume changes SCHEDULE_OPTIONS or the replay buffer
    holds ``missing`` fewer transitions than learning needs: then a fresh one from where
    learning resumes, so the new settings apply from there on (not to the steps already
    trained) and a refilled buffer is not hit with the updates owed to the old one."""
    counters = ckpt["counters"]
    if not (set(SCHEDULE_OPTIONS) & set(changed) or missing):  # learning_starts as saved
        return tuple(counters.get("schedule", first_schedule(learning_starts))), False
    return (max(learning_starts, counters["step"] + missing, 1), counters["updates"]), True


def resume_configs(cfg: Any, td3: Any, env_cfg: EnvConfig,
                   explicit: set[str]) -> tuple[Any, Any, EnvConfig]:
    """For --resume: every option not in ``explicit`` (given on the command line) is
    taken from the checkpoint, so a run continues with the settings it started with.

    The run folder defaults to the checkpoint's folder. Explicit env or network options
    that differ from the checkpoint are then refused by the trainer's compatibility check,
    unless this invocation says --change-task (runconfig.INVOCATION_ONLY); a different
    --seed is refused here, since the restored RNG states would make it do nothing.
    """
    saved = checkpoint.load(cfg.resume)
    checkpoint.check_resumable(saved, cfg.resume)
    seed = saved.get("train_config", {}).get("seed", cfg.seed)
    if "seed" in explicit and cfg.seed != seed:
        raise ValueError(f"--seed {cfg.seed} would do nothing on resume: the run continues "
                         f"with the RNG states of seed {seed}; drop --seed, or start a new run")

    step = saved["counters"]["step"]
    if "total_steps" in explicit and cfg.total_steps <= step:
        raise ValueError(f"--total-steps {cfg.total_steps} is not past the checkpoint's step "
                         f"{step}: nothing to train; give --total-steps above {step}")

    def merged(current: Any, saved_fields: dict[str, Any], extra: dict[str, Any]) -> Any:
        names = {f.name for f in dataclasses.fields(current)}
        kwargs = {k: v for k, v in saved_fields.items() if k in names} | extra
        kwargs |= {k: getattr(current, k) for k in explicit & names}
        return type(current)(**kwargs)

    out = {} if "out" in explicit else {"out": str(runlog.resume_dir(cfg.resume))}
    train = merged(cfg, saved.get("train_config", {}), out)
    train = dataclasses.replace(train, **{k: getattr(cfg, k) for k in INVOCATION_ONLY})
    agent = merged(td3, saved["td3_config"], {})
    given_env = {k: v for k, v in env_cfg.to_kwargs().items() if k in explicit}
    env = EnvConfig.from_kwargs(**(dict(saved["env_kwargs"]) | given_env))
    return train, agent, env
