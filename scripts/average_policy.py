"""Average the actors of several checkpoints of one run into one policy file.

Weight averaging over checkpoints (Izmailov et al. 2018; in RL, Nikishin et al. 2018):
the mean of the actor's parameters at, say, the last five kept checkpoints
(``mjcov-train --keep-checkpoints``) smooths the swings between neighbouring checkpoints.
``--net actor_target`` averages the target actors instead (each already a Polyak
average with tau); one source with it gives the target actor alone. The output is a slim
policy file like scripts/export_policy.py's: ``mjcov-eval --policy td3:PATH`` and
``mjcov-render --checkpoint`` take it, training cannot resume from it. Its metadata are
the last source's; it records its sources under "averaged_from".

    python scripts/average_policy.py runs/td3-a/checkpoints/step-{600000,625000,650000,\\
675000,700000}.pt runs/td3-a/avg-600k-700k.pt
"""

from __future__ import annotations

import argparse
import sys

from mjcov import checkpoint
from mjcov.agent import TD3Config
from mjcov.config import EnvConfig

MATCHING = ("env_id", "obs_dim", "act_dim", "obs_layout")
"""Checkpoint keys every source must share with the first (besides the env settings and
the networks' shape)."""


def _check_same_run(path: str, ck: dict, first_path: str, first: dict) -> None:
    """CheckpointError naming the first thing in which ``ck`` differs from ``first``."""
    env = [EnvConfig.with_defaults(c["env_kwargs"]) for c in (ck, first)]
    nets = [TD3Config.with_defaults(c["td3_config"]) for c in (ck, first)]
    differ = [k for k in MATCHING if checkpoint.plain(ck[k]) != checkpoint.plain(first[k])]
    seeds = [c.get("train_config", {}).get("seed") for c in (ck, first)]
    differ += ["training seed"] if seeds[0] != seeds[1] else []  # other seeds: other optima
    differ += [f"env setting {k}" for k in checkpoint.differences(*env)]
    differ += [f"network {k}" for k in checkpoint.differences(*nets, checkpoint.SHAPE_FIELDS)]
    if differ:
        raise checkpoint.CheckpointError(f"{path}: {differ[0]} differs from {first_path}'s: "
                                         "only checkpoints of one run can be averaged")


def average(sources: list[str], net: str) -> dict:
    """The slim policy checkpoint whose actor is the mean of the sources' ``net``."""
    ckpts = [checkpoint.load(p) for p in sources]
    for path, ck in zip(sources, ckpts):
        _check_same_run(path, ck, sources[0], ckpts[0])
        if net not in ck["networks"]:
            raise checkpoint.CheckpointError(f"{path}: has no {net} (a policy-only file holds "
                                             "the actor only); use --net actor")
    try:
        actor = checkpoint.mean_state([ck["networks"][net] for ck in ckpts])
    except ValueError as e:
        raise checkpoint.CheckpointError(f"{sources[0]}...: cannot average: {e}") from None
    slim = checkpoint.policy_only(ckpts[-1], actor)
    slim["averaged_from"] = {"net": net, "sources": list(sources)}
    return slim


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sources", nargs="+", metavar="SRC",
                   help="checkpoints of one run (mjcov-train's latest.pt, best.pt or kept "
                        "checkpoints/step-<N>.pt)")
    p.add_argument("dst", help="where to write the averaged policy file")
    p.add_argument("--net", choices=("actor", "actor_target"), default="actor",
                   help="which network of each source to average (default: actor)")
    a = p.parse_args(argv)
    if a.dst in a.sources:
        p.error(f"dst {a.dst} is one of the sources: write the average elsewhere")
    try:
        path = checkpoint.save(a.dst, average(a.sources, a.net))
    except checkpoint.CheckpointError as e:
        print(f"average_policy: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path}: the mean {a.net} of {len(a.sources)} checkpoint(s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
