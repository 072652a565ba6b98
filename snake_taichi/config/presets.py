"""The scene presets: ``scenes/*.toml``, shipped in the wheel as ``snake_taichi.scenes``.

A name such as ``sea_snake`` is looked up in ``./scenes`` first (a user's own
presets), then in the package's copy, so that an installed ``snake-taichi`` runs its
presets from any working directory.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import ConfigError

# a source checkout: the top-level scenes/ beside the package (an editable install)
_CHECKOUT_SCENES = Path(__file__).resolve().parents[2] / "scenes"


def package_scenes() -> Path | None:
    """The presets folder that ships with the package, if there is one."""
    if _CHECKOUT_SCENES.is_dir():
        return _CHECKOUT_SCENES
    try:
        shipped = Path(str(resources.files("snake_taichi") / "scenes"))
    except (ModuleNotFoundError, TypeError):
        return None
    return shipped if shipped.is_dir() else None


def scene_dirs() -> list[Path]:
    """Where presets are looked up: ./scenes, then the package's own."""
    dirs = [Path("scenes")]
    shipped = package_scenes()
    if shipped is not None and shipped.resolve() != Path("scenes").resolve():
        dirs.append(shipped)
    return [d for d in dirs if d.is_dir()]


def preset_names() -> list[str]:
    """The preset names, sorted, each once (./scenes shadows the package's)."""
    return sorted({p.stem for d in scene_dirs() for p in d.glob("*.toml")})


def preset_paths() -> list[Path]:
    """One file per preset name: the first found along :func:`scene_dirs`."""
    seen: dict[str, Path] = {}
    for d in scene_dirs():
        for path in sorted(d.glob("*.toml")):
            seen.setdefault(path.stem, path)
    return [seen[name] for name in sorted(seen)]


def resolve_scene(name: str) -> Path:
    """A scene path, or a preset name such as ``sea_snake``."""
    path = Path(name)
    if path.suffix == ".toml" or path.exists():
        return path
    for d in scene_dirs():
        if (d / f"{name}.toml").exists():
            return d / f"{name}.toml"
    names = ", ".join(preset_names())
    raise ConfigError(
        name, "(scene)", f"no such scene file or preset; allowed: a .toml path or one of {names}"
    )
