"""The README's and the guides' promises: their library examples run exactly as printed, from
any folder, and the README's set-up block is what CI runs.

The examples a user copies live where they are explained: ``docs/getting-started.md`` (the
library tour), ``docs/how-to/task-path.md`` (a task path and streamed targets),
``docs/how-to/own-controller.md`` (a controller of one's own); the README keeps a short one.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _block(marker: str, page: str = "README.md") -> str:
    text = (ROOT / page).read_text(encoding="utf-8")
    match = re.search(re.escape(marker) + r"\s*```(?:python)?\n(.*?)```", text, re.S)
    assert match, f"no code block after {marker} in {page}"
    return match.group(1)


def _run_elsewhere(code: str, folder: Path) -> subprocess.CompletedProcess:
    """The code in a fresh interpreter whose working folder is not the repository."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-c", code], cwd=folder, capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.mark.slow
def test_readme_example_runs_as_printed(tmp_path) -> None:
    proc = _run_elsewhere(_block("<!-- readme-example -->"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    rmse = float(re.search(r"RMSE after 5 s: ([0-9.]+) mm", proc.stdout).group(1))
    assert rmse < 3.5  # the reference case: 2.99 mm
    assert "first torque [N·m]: [" in proc.stdout


@pytest.mark.slow
def test_library_example_runs_as_printed(tmp_path) -> None:
    proc = _run_elsewhere(_block("<!-- api-example -->", "docs/getting-started.md"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "q2 = 0" in proc.stdout and "q2 = π" in proc.stdout
    rmse = float(re.search(r"task RMSE ([0-9.]+) mm, diverged: False", proc.stdout).group(1))
    assert rmse < 5.0
    assert "first torque:" in proc.stdout


@pytest.mark.slow
def test_path_example_runs_as_printed(tmp_path) -> None:
    proc = _run_elsewhere(_block("<!-- path-example -->", "docs/how-to/task-path.md"), tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "the reference can be followed" in proc.stdout
    rmse = float(re.search(r"circle: RMSE ([0-9.]+) mm", proc.stdout).group(1))
    streamed = float(re.search(r"streamed: tool ([0-9.]+) mm", proc.stdout).group(1))
    assert rmse < 5.0 and streamed < 5.0


def test_setup_commands_are_what_ci_runs() -> None:
    block = _block("<!-- ci:begin -->")
    lines = [ln for ln in block.splitlines() if ln.strip()]
    assert lines == ['pip install -e ".[test]" && elregion simulate', 'python -m pytest']
    assert "<!-- ci:begin -->" in (ROOT / ".ci" / "run").read_text()


@pytest.mark.slow
def test_add_your_own_controller_runs_as_printed(capsys) -> None:
    import types

    import elregion.scenario.registry as registry

    code = _block("<!-- controller-example -->", "docs/how-to/own-controller.md")
    assert len(code.strip().splitlines()) <= 30
    module = types.ModuleType("readme_example")  # dataclasses look their module up
    sys.modules[module.__name__] = module
    try:
        exec(compile(code, "docs/how-to/own-controller.md", "exec"), module.__dict__)
    finally:
        registry._unregister("joint_pd")
        sys.modules.pop(module.__name__, None)
    rmse = float(capsys.readouterr().out.strip())
    assert rmse < 0.05  # a plain joint PD tracks, if not as well as the region controllers
