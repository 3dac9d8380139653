"""Checkpoints: atomic writes, weights-only loads, one-line errors, compatibility checks.

A checkpoint is data, never code: it is read with ``torch.load(weights_only=True)``, which
accepts only tensors, dicts, lists, tuples and primitive values. The replay buffer, large,
goes to a separate ``.npz`` (read with ``allow_pickle=False``) that the checkpoint names.
"""

from __future__ import annotations

import warnings
import zipfile
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mjcov.atomic import atomic_write, stale_temporaries

FORMAT = "mjcov-checkpoint"
"""The marker every mjcov checkpoint carries under the key "format"."""
FORMAT_VERSION = 1
"""Bumped whenever the layout of a checkpoint changes incompatibly."""
REQUIRED_KEYS = ("mjcov_version", "env_id", "env_kwargs", "obs_dim", "act_dim", "obs_layout",
                 "td3_config", "networks", "optimisers", "counters", "rng")
"""Keys every version-1 checkpoint holds besides the format marker and version."""
SHAPE_FIELDS = ("algo", "hidden_sizes", "critic_layer_norm", "map_conv_channels")
"""TD3Config fields that decide the networks' shapes: they must match to resume."""


NETWORKS = ("actor", "critic", "actor_target", "critic_target")
"""The networks a trainer's checkpoint holds, by name."""
OPTIMISERS = ("actor", "critic")
"""The optimisers a trainer's checkpoint holds, by the network they train."""


ZIP_MAGIC, PICKLE_MAGIC = b"PK\x03\x04", b"\x80"
"""How a torch.save file starts: a zip archive, or (legacy format) a pickle's protocol."""


def _head(path: str | Path) -> bytes:
    """A file's first four bytes: which kind of file it is (ZIP_MAGIC, PICKLE_MAGIC)."""
    with Path(path).open("rb") as f:
        return f.read(4)


class CheckpointError(Exception):
    """A checkpoint that is missing, unreadable, foreign or does not fit; one-line message."""


def save(path: str | Path, payload: dict[str, Any]) -> Path:
    """Atomically save ``payload`` (plain data and tensors), stamped with the format marker."""
    path = Path(path)
    stamped = {"format": FORMAT, "format_version": FORMAT_VERSION, **payload}
    atomic_write(path, lambda f: torch.save(stamped, f))
    return path


def save_replay(path: str | Path, state: dict[str, np.ndarray]) -> Path:
    """Atomically save a replay buffer's state_dict as an uncompressed .npz."""
    path = Path(path)
    atomic_write(path, lambda f: np.savez(f, **state))
    return path


def replay_name(step: int) -> str:
    """The name of the replay file saved at ``step``. Named by step, so the file an older
    latest.pt names is still there if the run dies before the next latest.pt is written."""
    return f"replay-{step}.npz"


def remove_replays_except(folder: str | Path, keep: str) -> None:
    """Delete the replay files in ``folder`` (``replay-<step>.npz``, and the ``replay.npz``
    of older runs) other than ``keep``, the one the folder's latest.pt now names, and the
    partial ones that a run killed while saving its buffer left behind."""
    folder = Path(folder)
    partial = stale_temporaries(folder, "replay*.npz")
    for f in [*folder.glob("replay-*.npz"), folder / "replay.npz", *partial]:
        if f.name != keep:
            f.unlink(missing_ok=True)


def load_replay(path: str | Path, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """Read a replay .npz written by save_replay (no pickles allowed): all of it, or only
    ``keys`` (those it has), without reading the rest."""
    if Path(path).is_file() and _head(path) != ZIP_MAGIC:  # np.load would try a pickle
        raise CheckpointError(f"{path}: unreadable replay buffer file (not an .npz "
                              "archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files if keys is None or k in keys}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise CheckpointError(f"{path}: unreadable replay buffer file ({_first_line(e)})") from None


EMPTY_REPLAY = ("; learning goes on from an empty buffer, which can undo much of what was "
                "learnt (docs/learning-log.md: from the shipped policy's checkpoint, 13.6 points "
                "lost in 100k steps); resume from the run's latest.pt to keep its buffer")
"""What a resume without its replay buffer adds to the log: a measured warning."""


def restore_replay(ckpt: dict[str, Any], path: str | Path, replay: Any,
                   step: int) -> tuple[str, int | None]:
    """Load the replay file that checkpoint ``path`` names into ``replay``: the one saved
    beside it at the checkpoint's ``replay_step`` (checkpoints without one: at its
    ``step``), which may be older than the checkpoint when the run died without exiting.
    Returns what happened, for the log, and the step the buffer is from (None: empty)."""
    if not ckpt.get("replay_file"):
        return "not restored (none was saved with this checkpoint)" + EMPTY_REPLAY, None
    file = Path(path).parent / ckpt["replay_file"]
    if not file.exists():
        return f"not restored ({file} is missing)" + EMPTY_REPLAY, None
    saved_at = int(load_replay(file, keys=("step",)).get("step", -1))  # the step alone, first
    named = ckpt.get("replay_step")
    expected = step if named is None else int(named)
    if saved_at != expected:
        return f"not restored ({file} is from step {saved_at}, not {expected})" + EMPTY_REPLAY, None
    replay.load_state_dict(load_replay(file))
    older = (f", saved {step - saved_at} steps before the checkpoint: the transitions since "
             "are lost" if saved_at < step else "")
    return f"restored ({len(replay)} transitions from {file}{older})", saved_at


def _unpickler_reason(e: BaseException) -> tuple[bool, str]:
    """(whether the file asked for Python objects, the useful line of torch's long error)."""
    lines = [line.strip() for line in str(e).splitlines() if line.strip()]
    for line in lines:
        if "global" in line.lower() or "unsupported class" in line.lower():
            return True, line
    marker = "WeightsUnpickler error:"
    for i, line in enumerate(lines):
        if marker in line:
            after = line.split(marker, 1)[1].strip()
            return False, after or (lines[i + 1] if i + 1 < len(lines) else "")
    return False, _first_line(e)


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def load(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read and validate a checkpoint; any problem is a CheckpointError naming the path."""
    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"{path}: no such checkpoint file")
    if path.is_dir():
        raise CheckpointError(f"{path}: is a directory, not a checkpoint file")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: checkpoint file is empty (0 bytes)")
    head = _head(path)
    if head != ZIP_MAGIC and head[:1] != PICKLE_MAGIC:
        raise CheckpointError(f"{path}: corrupt or truncated checkpoint, or not one at all "
                              f"(torch.save writes a zip archive; this file starts with "
                              f"{head!r})")
    try:
        with warnings.catch_warnings():  # e.g. "Detected pickle protocol 4": the error says it
            warnings.simplefilter("ignore")
            ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # torch raises many types for bad files: report them all alike
        objects, reason = _unpickler_reason(e)
        if objects:
            raise CheckpointError(f"{path}: not an mjcov checkpoint (it holds Python objects, "
                                  f"not plain data; refusing to load them: {reason})") from None
        raise CheckpointError(f"{path}: corrupt or truncated checkpoint, or not one at all "
                              f"({reason.split('. ')[0]})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an mjcov checkpoint (no {FORMAT!r} format marker)")
    if ckpt.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format version {ckpt.get('format_version')!r} "
                              f"is not supported (this mjcov reads version {FORMAT_VERSION})")
    missing = [k for k in REQUIRED_KEYS if k not in ckpt]
    if missing:
        raise CheckpointError(f"{path}: incomplete checkpoint (missing {', '.join(missing)})")
    return ckpt


def check_compatible(ckpt: dict[str, Any], path: str | Path, *, env_id: str,
                     env_kwargs: dict[str, Any], obs_dim: int, act_dim: int,
                     td3_config: dict[str, Any],
                     env_keys: Collection[str] | None = None) -> None:
    """Raise CheckpointError unless the checkpoint fits this env and these networks.

    ``env_keys``: the env arguments that must match (None: all of them)."""
    if ckpt["env_id"] != env_id:
        raise CheckpointError(f"{path}: incompatible checkpoint: trained on env "
                              f"{ckpt['env_id']!r}, not {env_id!r}")
    _refuse_difference(path, "env argument ", ckpt["env_kwargs"], env_kwargs, env_keys)
    for name, want in (("obs_dim", obs_dim), ("act_dim", act_dim)):
        have = ckpt[name]
        if have != want:
            raise CheckpointError(f"{path}: incompatible checkpoint: {name}={have} in the "
                                  f"checkpoint, {want} for this env")
    _refuse_difference(path, "", ckpt["td3_config"], td3_config, SHAPE_FIELDS)


def _refuse_difference(path: str | Path, what: str, saved: dict[str, Any],
                       current: dict[str, Any], keys: Collection[str] | None) -> None:
    """CheckpointError naming the first setting (of ``keys``) whose value differs."""
    if differ := differences(saved, current, keys):
        key = differ[0]
        raise CheckpointError(f"{path}: incompatible checkpoint: {what}{key}="
                              f"{plain(saved.get(key))!r} in the checkpoint, "
                              f"{plain(current.get(key))!r} here")


def policy_only(ckpt: dict[str, Any], actor: dict[str, Any]) -> dict[str, Any]:
    """A slim policy payload for ``save``: ckpt's metadata with ``actor`` as its only
    network, no optimisers and no replay buffer (mjcov-eval and mjcov-render take it)."""
    slim = {k: v for k, v in ckpt.items() if k not in ("format", "format_version")}
    slim["networks"], slim["optimisers"], slim["replay_file"] = {"actor": actor}, {}, None
    return slim


def check_resumable(ckpt: dict[str, Any], path: str | Path) -> None:
    """A checkpoint to resume must hold every network and optimiser; an exported policy
    (scripts/export_policy.py) holds the actor only."""
    missing = [n for n in NETWORKS if n not in ckpt["networks"]]
    missing += [f"{n} optimiser" for n in OPTIMISERS if n not in ckpt["optimisers"]]
    if missing:
        raise CheckpointError(f"{path}: cannot resume a policy-only checkpoint (it has no "
                              f"{', '.join(missing)}); mjcov-eval and mjcov-render take it")


def differences(saved: dict[str, Any], current: dict[str, Any],
                keys: Collection[str] | None = None) -> list[str]:
    """The settings (of ``keys``; None: all) whose values differ, sorted."""
    names = set(saved) | set(current)
    return sorted(k for k in (names if keys is None else names & set(keys))
                  if plain(saved.get(k)) != plain(current.get(k)))


def plain(value: Any) -> Any:
    """Tuples as lists, so configs compare equal before and after a save."""
    return list(value) if isinstance(value, tuple) else value


def load_state(module: torch.nn.Module | torch.optim.Optimizer, state: dict[str, Any],
               path: str | Path, name: str) -> None:
    """load_state_dict with any mismatch reported as a one-line CheckpointError."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, ValueError, KeyError) as e:
        raise CheckpointError(f"{path}: incompatible checkpoint: cannot load {name} "
                              f"({_first_line(e)})") from None


def learner_state(nets: Any, opts: Any) -> dict[str, dict[str, Any]]:
    """The "networks" and "optimisers" entries of a checkpoint: the state dicts of the
    NETWORKS and OPTIMISERS of ``nets`` and ``opts`` (what load_learner loads back)."""
    return {"networks": {n: getattr(nets, n).state_dict() for n in NETWORKS},
            "optimisers": {n: getattr(opts, n).state_dict() for n in OPTIMISERS}}


def load_learner(ckpt: dict[str, Any], path: str | Path, nets: Any, opts: Any) -> None:
    """Load every network and optimiser of ``ckpt`` into ``nets`` and ``opts`` (objects
    with the NETWORKS and OPTIMISERS as attributes). Each optimiser keeps the learning
    rates it was made with (this run's), not the saved ones, so a resume may change them."""
    for n in NETWORKS:
        load_state(getattr(nets, n), ckpt["networks"][n], path, n)
    for n in OPTIMISERS:
        opt = getattr(opts, n)
        rates = [group["lr"] for group in opt.param_groups]
        load_state(opt, ckpt["optimisers"][n], path, f"{n} optimiser")
        for group, lr in zip(opt.param_groups, rates):
            group["lr"] = lr


@torch.no_grad()
def mean_state(states: Sequence[Mapping[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """The parameter-wise mean of state dicts of one network (weight averaging over
    checkpoints, as Polyak averaging over updates); ValueError if they do not match."""
    if not states:
        raise ValueError("mean_state needs at least one state dict")
    first = states[0]
    for i, s in enumerate(states[1:], 1):
        if s.keys() != first.keys() or any(s[k].shape != first[k].shape for k in first):
            raise ValueError(f"state dict {i} does not match state dict 0 (keys or shapes)")
    return {k: torch.stack([s[k].float() for s in states]).mean(0).to(first[k].dtype)
            for k in first}
