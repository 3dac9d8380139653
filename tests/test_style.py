"""No line of the package, the scripts or the tests is longer than 100 characters."""

from pathlib import Path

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
