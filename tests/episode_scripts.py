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
