"""Where the bundled robots (``robots/``) and configurations (``configs/``) are.

In a source checkout they are the top-level ``robots/`` and ``configs/`` folders; an installed
wheel carries copies of them inside the package, under ``elregion/_data/``.
"""

from __future__ import annotations

from pathlib import Path

from elregion.exceptions import ConfigError

__all__ = ["bundled_configs", "bundled_robots", "data_dir"]

_PACKAGE = Path(__file__).resolve().parent


def data_dir(kind: str) -> Path:
    """The folder of bundled ``"robots"`` or ``"configs"``."""
    for candidate in (_PACKAGE / "_data" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    raise ConfigError(f"bundled {kind!r} folder not found next to {_PACKAGE}; reinstall elregion")


def bundled_robots() -> dict[str, Path]:
    """Bundled robot names mapped to their URDF files (``robots/<name>/<name>.urdf``)."""
    root = data_dir("robots")
    return {p.parent.name: p for p in sorted(root.glob("*/*.urdf")) if p.stem == p.parent.name}


def bundled_configs() -> dict[str, Path]:
    """Bundled configuration names (file stems) mapped to their YAML files."""
    return {p.stem: p for p in sorted(data_dir("configs").glob("*.yaml"))}
