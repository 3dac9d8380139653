"""Which machine measured a number: its CPU model and count, recorded beside results.

Training and evaluation are deterministic on one machine, not across CPUs (the float
kernels differ, and ``--obs-matmul auto`` picks bfloat16 only where the CPU has AMX), so
every record of a measurement says where it was made.
"""

from __future__ import annotations

import functools
import os
import platform
from pathlib import Path

CPUINFO = Path("/proc/cpuinfo")
"""Where Linux names the CPU model."""


@functools.cache  # read once per process: every episode record asks
def cpu_model(cpuinfo: Path = CPUINFO) -> str:
    """The CPU's model name ("AMD EPYC"), or the platform's architecture where unknown."""
    try:
        lines = cpuinfo.read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:
        key, sep, value = line.partition(":")
        if sep and key.strip() == "model name" and value.strip():
            return value.strip()
    return platform.processor() or platform.machine() or "unknown CPU"


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity, not the machine's count)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def describe_machine(cpuinfo: Path = CPUINFO) -> str:
    """The CPU model and how many CPUs this process may use, e.g. "AMD EPYC, 2 CPUs"."""
    n = usable_cpus()
    return f"{cpu_model(cpuinfo)}, {n} CPU{'s' * (n != 1)}"
