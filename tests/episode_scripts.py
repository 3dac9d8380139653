"""What the tests of the per-episode scripts (border_at_end.py, compass_agreement.py,
noisy_actions.py, where_it_stops.py) share: running one as a user would, and importing it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
"""The scripts' folder, on sys.path: they import _episodes from beside them."""
sys.path.insert(0, str(SCRIPTS))


def run_script(name: str, *args: str) -> subprocess.CompletedProcess:
    """``python scripts/<name> ARGS`` in a fresh interpreter, its output captured."""
    return subprocess.run([sys.executable, str(SCRIPTS / name), *args], capture_output=True,
                          text=True)


def assert_one_line_error(r: subprocess.CompletedProcess, named: str) -> None:
    """A bad input's exit: status 2, no traceback, the bad value named on stderr."""
    assert r.returncode == 2 and "Traceback" not in r.stderr and named in r.stderr, r.stderr


def assert_refuses_a_policy_without_the_compass(name: str, tmp_path: Path) -> None:
    """A script that reads the compass, given a policy trained without it: one line."""
    from policy_files import write_policy

    path = write_policy(tmp_path / "plain.pt", {"grid_size": 16})
    assert_one_line_error(run_script(name, f"td3:{path}", "--seeds", "1"),
                          "trained without --compass")
