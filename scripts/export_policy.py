"""Slim a training checkpoint to a shippable policy: the actor only, plus its metadata.

A training checkpoint carries both critics, their targets and the Adam moments (about
28 MB at the default widths); the renderer and the evaluator need only the actor. The
slim file is still a valid mjcov checkpoint (same format marker and keys) that
``mjcov-render --checkpoint`` and ``mjcov-eval --policy td3:PATH`` load; resuming
training from it fails with a clear error, since the critics are gone.

    python scripts/export_policy.py runs/td3-a/best.pt assets/checkpoints/td3_grid40.pt
"""

from __future__ import annotations

import argparse
import sys

from mjcov import checkpoint


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("src", help="a checkpoint written by mjcov-train (best.pt or latest.pt)")
    p.add_argument("dst", help="where to write the slim policy checkpoint")
    a = p.parse_args()
    try:
        ckpt = checkpoint.load(a.src)
    except checkpoint.CheckpointError as e:
        print(f"export_policy: error: {e}", file=sys.stderr)
        return 2
    path = checkpoint.save(a.dst, checkpoint.policy_only(ckpt, ckpt["networks"]["actor"]))
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB) from {a.src}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
