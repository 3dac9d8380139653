"""House rules checked by machine: no line of the package, the scripts or the tests is
longer than 100 characters, and every script has a --help that writes nothing."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("mjcov", "scripts", "tests")
MAX_LINE = 100


def test_no_python_line_is_longer_than_100_characters() -> None:
    long_lines = []
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            lines = path.read_text(encoding="utf-8").splitlines()
            for number, line in enumerate(lines, start=1):
                if len(line) > MAX_LINE:
                    long_lines.append(f"{path.relative_to(ROOT)}:{number} ({len(line)} chars)")
    assert not long_lines, (f"{len(long_lines)} lines longer than {MAX_LINE} characters:\n"
                            + "\n".join(long_lines))


SCRIPTS_WITH_OPTIONS = sorted(p.name for p in (ROOT / "scripts").glob("*.py")
                              if not p.name.startswith("_"))
"""Every script a user runs: each has --help, and --help writes nothing."""
SHIPPED = ("assets", "docs", "mjcov", "scripts")
"""The folders (with the files at the top) that a script's --help must leave alone."""


@pytest.mark.parametrize("script", SCRIPTS_WITH_OPTIONS)
def test_every_script_has_help_and_help_changes_no_file(script: str) -> None:
    def files() -> dict[Path, int]:
        found = [p for folder in SHIPPED for p in (ROOT / folder).rglob("*")]
        return {p: p.stat().st_mtime_ns for p in found + list(ROOT.glob("*"))
                if p.is_file() and "__pycache__" not in p.parts}

    before = files()
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / script), "--help"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.startswith("usage:"), r.stdout + r.stderr
    after = files()
    assert after == before, sorted(str(p) for p in before.keys() | after.keys()
                                   if after.get(p) != before.get(p))


def test_int_in_names_the_bad_value_and_the_range() -> None:
    import argparse

    from mjcov.cli._args import int_in

    count = int_in(1, 10)
    assert count("3") == 3
    for bad, message in (("0", "0 is out of range: accepted [1, 10]"),
                         ("x", "invalid value 'x': expected an integer in [1, 10]")):
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(message)):
            count(bad)
