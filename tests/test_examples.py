"""The scripts of examples/ run as they are, from a folder outside the repository, and say what
their text claims (the site's gallery renders the same scripts)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
GALLERY = ["own_urdf", "robot_by_name", "task_circle", "own_loop", "own_controller",
           "mujoco_plant", "sweep"]


def run_example(name: str, folder: Path) -> str:
    """Run ``examples/<name>.py`` headless in ``folder``; its standard output."""
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, str(EXAMPLES / f"{name}.py")], cwd=folder,
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in:\n{text}"
    return float(match.group(1))


def test_the_gallery_is_every_script_of_examples() -> None:
    import runpy

    order = runpy.run_path(str(ROOT / "docs" / "gallery_conf.py"))["ORDER"]
    scripts = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    assert scripts == sorted(GALLERY)
    assert order == [f"{name}.py" for name in GALLERY]
    assert len(scripts) >= 6
    for name in scripts:  # each opens with its page's title
        assert re.match(r'"""\n# \S', (EXAMPLES / f"{name}.py").read_text()), name


def test_task_circle(tmp_path) -> None:
    out = run_example("task_circle", tmp_path)
    assert "the reference can be followed" in out
    assert number(r"RMSE after 5 s: ([0-9.]+) mm position", out) < 5.0


@pytest.mark.slow
def test_own_urdf(tmp_path) -> None:
    out = run_example("own_urdf", tmp_path)
    assert "Robot('arm3', n=3" in out and "external  outer     j2, j3" in out
    assert number(r"task RMSE after 5 s ([0-9.]+) mm", out) < 5.0
    assert "status ok" in out


@pytest.mark.slow
def test_robot_by_name(tmp_path) -> None:
    out = run_example("robot_by_name", tmp_path)
    assert "elbow_joint = 0" in out and "wrist_2_joint = 0" in out
    afrbc = number(r"afrbc\s+RMSE after 3 s\s+([0-9.]+) mm", out)
    dls = number(r"dls\s+RMSE after 3 s\s+([0-9.]+) mm", out)
    assert afrbc < 5.0 and afrbc < dls


@pytest.mark.slow
def test_own_loop(tmp_path) -> None:
    out = run_example("own_loop", tmp_path)
    # 150 ms without samples: 20 periods held, then the brake until the sensor is back.
    assert number(r"hold\s*:\s+([0-9]+) ms", out) == 20
    assert number(r"brake\s*:\s+([0-9]+) ms", out) == 130
    assert "sensor back after missed_sample, resume" in out


@pytest.mark.slow
def test_own_controller(tmp_path) -> None:
    out = run_example("own_controller", tmp_path)
    inside_pd = number(r"joint_pd .*time in the singular region ([0-9.]+) s", out)
    inside_afrbc = number(r"afrbc .*time in the singular region ([0-9.]+) s", out)
    assert inside_pd > 1.0 and inside_afrbc < 0.1


@pytest.mark.slow
def test_mujoco_plant(tmp_path) -> None:
    pytest.importorskip("mujoco")
    out = run_example("mujoco_plant", tmp_path)
    assert number(r"between the two plants: ([0-9.e+-]+) rad", out) < 1e-9
    afrbc = number(r"afrbc .*dry friction: RMSE after 5 s ([0-9.]+) mm", out)
    dls = number(r"dls .*dry friction: RMSE after 5 s ([0-9.]+) mm", out)
    assert afrbc < 5.0 and dls > 20.0


@pytest.mark.slow
def test_sweep(tmp_path) -> None:
    pytest.importorskip("distributed")
    out = run_example("sweep", tmp_path)
    assert "4 settings x 2 samples = 8 runs" in out
    assert "8 of 8 runs: 8 ok, 0 diverged, 0 failed" in out
    assert "sweep.csv and sweep.csv.json written" in out
