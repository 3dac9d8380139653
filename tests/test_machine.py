"""mjcov.machine: where a measurement was made, from a hand-written /proc/cpuinfo."""

from __future__ import annotations

from pathlib import Path

import mujoco
import torch

from mjcov.machine import (cpu_model, describe_libraries, describe_machine, library_versions,
                           usable_cpus)
from mjcov.report import machines

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 9B14
flags\t\t: fpu avx2

processor\t: 1
model name\t: AMD EPYC 9B14
"""


def test_the_cpu_model_comes_from_cpuinfo(tmp_path: Path) -> None:
    (tmp_path / "cpuinfo").write_text(CPUINFO)
    assert cpu_model(tmp_path / "cpuinfo") == "AMD EPYC 9B14"
    n = usable_cpus()
    assert describe_machine(tmp_path / "cpuinfo") == f"AMD EPYC 9B14, {n} CPU{'s' * (n > 1)}"


def test_without_cpuinfo_the_model_is_still_a_name(tmp_path: Path) -> None:
    (tmp_path / "empty").write_text("processor\t: 0\nmodel name\t:\n")
    for path in (tmp_path / "missing", tmp_path / "empty"):
        name = cpu_model(path)
        assert name and "model name" not in name and ":" not in name


def test_results_say_which_machines_ran_them() -> None:
    a, b = {"machine": "AMD EPYC, 2 CPUs"}, {"machine": "Intel Xeon, 2 CPUs"}
    assert machines([a, a]) == "AMD EPYC, 2 CPUs"
    assert machines([b, a, a, {}]) == ("AMD EPYC, 2 CPUs (2 episodes); "
                                      "Intel Xeon, 2 CPUs (1 episode); unrecorded (1 episode)")


def test_the_library_versions_are_the_imported_ones() -> None:
    """What a record says it ran with is what this process runs with."""
    assert dict(library_versions()) == {"mujoco": mujoco.__version__,
                                        "torch": str(torch.__version__)}
    assert describe_libraries() == f"mujoco {mujoco.__version__}, torch {torch.__version__}"


def test_results_say_which_library_versions_ran_them() -> None:
    a, b = {"libraries": "mujoco 4.1.0, torch 2.13.0"}, {"libraries": "mujoco 4.2.0, torch 2.13.0"}
    assert machines([a, b, b], "libraries") == ("mujoco 4.2.0, torch 2.13.0 (2 episodes); "
                                                "mujoco 4.1.0, torch 2.13.0 (1 episode)")
    assert machines([{"machine": "AMD EPYC, 2 CPUs"}], "libraries") == "unrecorded"
