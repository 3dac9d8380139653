"""Which machine measured a number: its CPU model and count, and the versions of the
libraries that simulate and compute, recorded beside results.

Training and evaluation are deterministic on one machine, not across CPUs (the float
kernels differ, and ``--obs-matmul auto`` picks bfloat16 only where the CPU has AMX), nor
across mujoco versions (4.0.1, 4.1.0 and 4.2.0 drive the same robot differently,
docs/results.md), so every record of a measurement says where and with what it was made.
"""

from __future__ import annotations

import functools
import os
import platform
from importlib import metadata
from pathlib import Path

CPUINFO = Path("/proc/cpuinfo")
"""Where Linux names the CPU model."""
LIBRARIES = ("mujoco", "torch")
"""The libraries whose versions change what a run or an episode measures."""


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


@functools.cache  # read once per process: every episode record asks
def library_versions() -> tuple[tuple[str, str], ...]:
    """(name, installed version) of each of LIBRARIES, "not installed" where it is not."""
    def version(name: str) -> str:
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"
    return tuple((name, version(name)) for name in LIBRARIES)


def describe_libraries() -> str:
    """The versions of LIBRARIES, e.g. "mujoco 4.1.0, torch 2.13.0+cpu"."""
    return ", ".join(f"{name} {v}" for name, v in library_versions())
