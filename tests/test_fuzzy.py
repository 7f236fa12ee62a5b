"""Tests of the elregion.fuzzy package as a whole, and the independent reference data.

The paper's tables and set parameters are typed here again, independently of the package, and
the per-module tests (tests/test_fuzzy_*.py) import them from here. This file checks what the
package promises as a whole: every name of the former single module still imports from
``elregion.fuzzy``, and the package imports nothing heavy. The surface plot of
elregion.viz.fuzzy_surface is tested here too.
"""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis import strategies as st

import elregion
from elregion import fuzzy
from elregion.exceptions import InvalidOutputPath, InvalidParameter
from elregion.fuzzy import basis, membership, rules, tables, tuners

SEED = 20261213
HYPO = settings(derandomize=True, database=None, deadline=None, max_examples=100)
PI = math.pi
finite = st.floats(allow_nan=False, allow_infinity=False)

# ---- the paper's Tables I and II and the designed k_p / k_x tables, typed from the brief ----
# rows q̇2 NH NL ZO PL PH, columns q2 NB NM NS ZO PS PM PB
TABLE_I = [
    "NA NA NA BA MA SA NA".split(),
    "NA NA NA MA MA NA NA".split(),
    "NA NA SA MA SA NA NA".split(),
    "NA NA MA MA NA NA NA".split(),
    "NA SA MA BA NA NA NA".split(),
]
TABLE_II = [
    "BA MA NA NA NA NA SA".split(),
    "BA SA NA NA NA NA SA".split(),
    "MA NA NA NA NA NA MA".split(),
    "SA NA NA NA NA SA BA".split(),
    "SA NA NA NA NA MA BA".split(),
]
# rows de NB NS ZO PS PB, columns e NB NS ZO PS PB
KP_TABLE = [
    "BA MA SA SA MA".split(),
    "BA MA NA SA MA".split(),
    "BA SA NA SA BA".split(),
    "MA SA NA MA BA".split(),
    "MA SA SA MA BA".split(),
]
KX_TABLE = [
    "NA NA BA MA SA".split(),
    "NA NA MA SA NA".split(),
    "NA SA MA SA NA".split(),
    "NA SA MA NA NA".split(),
    "SA MA BA NA NA".split(),
]
OUT = {"NA": 1.0, "SA": 4.0, "MA": 7.0, "BA": 10.0}
Q2_LABELS = "NB NM NS ZO PS PM PB".split()
DQ2_LABELS = "NH NL ZO PL PH".split()
FIVE = "NB NS ZO PS PB".split()
Q2_CENTRES = [-PI, -2 * PI / 3, -PI / 3, 0.0, PI / 3, 2 * PI / 3, PI]
DQ2_CENTRES = [-1.0, -0.5, 0.0, 0.5, 1.0]


# ------------------------------------------------------------------------------------------
# the package's public names
# ------------------------------------------------------------------------------------------

# elregion/fuzzy.py's __all__ before it became a package, and where each name lives now.
PUBLIC = {
    "triangular": membership, "gaussian": membership, "FuzzyVariable": membership,
    "RuleBase": rules,
    "TABLE_I": tables, "TABLE_II": tables, "KP_TABLE": tables, "KX_TABLE": tables,
    "table_i_system": tables, "table_ii_system": tables, "kp_system": tables,
    "kx_system": tables,
    "REGION_TABLES": tuners, "RegionInputs": tuners, "RegionTuner": tuners,
    "exoskeleton_region_inputs": tuners,
    "FuzzyBasis": basis, "PerJointBasis": basis, "JointGaussianBasis": basis,
}
# Public names of the former module outside its __all__ (type aliases).
ALIASES = {"FloatOrArray", "InputSpec"}


def test_every_former_public_name_imports_from_the_package():
    assert sorted(fuzzy.__all__) == sorted(PUBLIC)
    assert len(fuzzy.__all__) == len(set(fuzzy.__all__))
    for name, module in PUBLIC.items():
        assert getattr(fuzzy, name) is getattr(module, name), name
        assert name in module.__all__, name
    for name in ALIASES:
        assert hasattr(fuzzy, name), name
    namespace: dict[str, object] = {}
    exec("from elregion.fuzzy import *", namespace)  # the star-import sees __all__ alone
    assert set(namespace) - {"__builtins__"} == set(PUBLIC)


def test_names_other_modules_import_from_the_package():
    # Every `from elregion.fuzzy import ...` and `fuzzy.<name>` in the library and the tests
    # (found by parsing them, so a new use is checked too) resolves on the package.
    root = Path(elregion.__file__).resolve().parent
    used: set[str] = set()
    sources = [*root.rglob("*.py"), *Path(__file__).resolve().parent.glob("*.py")]
    for path in sources:
        if root / "fuzzy" in path.parents:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "elregion.fuzzy":
                used.update(alias.name for alias in node.names)
            elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                  and node.value.id == "fuzzy"):
                used.add(node.attr)
    used -= {"__file__", "__all__", "__path__", "__name__"}
    assert {"FuzzyBasis", "JointGaussianBasis", "RegionTuner", "table_i_system"} <= used
    missing = sorted(name for name in used if not hasattr(fuzzy, name))
    assert not missing


# ------------------------------------------------------------------------------------------
# package hygiene and the surface plot
# ------------------------------------------------------------------------------------------

MODULES = {"__init__", "_arrays", "membership", "rules", "tables", "tuners", "basis"}


def test_fuzzy_package_imports_only_numpy_and_stdlib():
    files = sorted(Path(fuzzy.__file__).parent.glob("*.py"))
    assert {p.stem for p in files} >= MODULES  # every module is checked, none is missed
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        modules: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                modules.update(alias.name.split(".")[0] for alias in node.names)
                assert not any(a.name.startswith("elregion") for a in node.names), path.name
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0 and node.module, path.name  # absolute imports only
                modules.add(node.module.split(".")[0])
                if node.module.startswith("elregion"):
                    # within elregion, only the package itself and the exception types
                    assert node.module == "elregion.exceptions" or node.module.startswith(
                        "elregion.fuzzy"
                    ), (path.name, node.module)
        assert modules <= {"__future__", "math", "bisect", "collections", "dataclasses",
                           "operator", "types", "typing", "numpy", "elregion"}, path.name


def test_importing_the_package_loads_nothing_heavy():
    code = ("import sys, elregion.fuzzy; "
            "print('\\n'.join(sorted({m.split('.')[0] for m in sys.modules}))); "
            "print('\\n'.join(sorted(m for m in sys.modules if m.startswith('elregion.'))))")
    env = dict(os.environ, PYTHONPATH=str(Path(fuzzy.__file__).resolve().parents[2])
               + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, env=env, check=True)
    loaded = set(proc.stdout.split())
    heavy = {"pinocchio", "scipy", "matplotlib", "yaml", "dask", "distributed", "meshcat",
             "tqdm", "yourdfpy", "example_robot_data", "simpful", "hypothesis"}
    assert "numpy" in loaded and not loaded & heavy
    allowed = {"elregion.exceptions", "elregion.fuzzy"}
    allowed |= {f"elregion.fuzzy.{m}" for m in MODULES - {"__init__"}}
    assert {m for m in loaded if m.startswith("elregion.")} <= allowed


def test_plot_fuzzy_surface_writes_png(tmp_path):
    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    out = tmp_path / "table_i.png"
    plot_fuzzy_surface("table_i", out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table_i.png"]  # no temp file left


def test_plot_fuzzy_surface_errors(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from elregion.viz.fuzzy_surface import plot_fuzzy_surface

    with pytest.raises(InvalidParameter, match="table_i, table_ii, kp, kx"):
        plot_fuzzy_surface("table_iii", tmp_path / "x.png")
    with pytest.raises(InvalidOutputPath, match="missing"):
        plot_fuzzy_surface("kp", tmp_path / "nope" / "kp.png")

    def broken_savefig(self, fh, **kwargs):
        fh.write(b"\x89PNG half a file")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        plot_fuzzy_surface("kx", tmp_path / "kx.png")
    assert list(tmp_path.iterdir()) == []  # a failed plot leaves no file, not even a temp one

    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"pip install 'matplotlib"):
        plot_fuzzy_surface("kx", tmp_path / "kx.png")
    assert not os.listdir(tmp_path)
