"""mjcov.machine: where a measurement was made, from a hand-written /proc/cpuinfo."""

from __future__ import annotations

from pathlib import Path

from mjcov.machine import cpu_model, describe_machine, usable_cpus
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
