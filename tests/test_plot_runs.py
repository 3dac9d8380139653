"""scripts/plot_runs.py overlays run curves and refuses folders without metrics."""

import subprocess
import sys
from pathlib import Path

from mjcov.runlog import MetricsLog

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "plot_runs.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True)


def test_overlays_two_runs(tmp_path: Path) -> None:
    for name in ("td3", "ddpg"):
        (tmp_path / name).mkdir()
        log = MetricsLog(tmp_path / name)
        for step in (10, 20):
            log.append({"step": step, "coverage": step / 100, "path_length": 1.0, "return": 2.0})
    out = tmp_path / "both.png"
    r = _run(str(tmp_path / "td3"), str(tmp_path / "ddpg"), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_missing_metrics_is_one_line(tmp_path: Path) -> None:
    r = _run(str(tmp_path / "nothing"), "--out", str(tmp_path / "x.png"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"plot_runs: error: no metrics.csv in {tmp_path / 'nothing'}"


def test_by_algo_gives_each_algorithm_one_colour(tmp_path: Path) -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import plot_runs
    finally:
        sys.path.pop(0)
    runs = []
    for name, algo in (("a", "td3"), ("b", "ddpg"), ("c", "td3")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text('{"td3": {"algo": "%s"}}' % algo)
        runs.append(tmp_path / name)
    runs.append(tmp_path / "no-config")
    styles = plot_runs.line_styles(runs, by_algo=True)
    assert [s["color"] for s in styles] == ["C0", "C1", "C0", "C2"]
    assert [s["linestyle"] for s in styles] == ["-", "-", "--", "-"]
    assert styles[2]["label"] == "td3: c" and styles[3]["label"] == "?: no-config"
    assert [s["color"] for s in plot_runs.line_styles(runs, by_algo=False)] == [
        "C0", "C1", "C2", "C3"]


def test_by_name_gives_the_seeds_of_one_variant_one_colour() -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import plot_runs
    finally:
        sys.path.pop(0)
    runs = [Path(n) for n in ("td3-map8-s0", "td3-ref-s0", "td3-map8-s1", "td3-map8-s12x")]
    styles = plot_runs.line_styles(runs, by_algo=False, by_name=True)
    assert [s["color"] for s in styles] == ["C0", "C1", "C0", "C2"]
    assert [s["linestyle"] for s in styles] == ["-", "-", "--", "-"]
    assert styles[2]["label"] == "td3-map8-s1"
