"""The package's shape: layers that import downwards only, config and setup without
Taichi, small modules, and presets that ship with the package."""

import ast
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT

PACKAGE = ROOT / "snake_taichi"
# bottom to top: a module may import its own layer and the layers before it
LAYERS = ("errors", "data", "config", "setup", "physics", "render", "run", "studies", "apps")
MAX_LINES = 400


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The snake_taichi modules that ``path`` imports, at any depth of the file."""
    mod = _module(path)
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]
            found |= {t for t in [target, *names] if t.startswith("snake_taichi")}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("snake_taichi")}
    return found


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def _graph() -> dict[str, set[str]]:
    files = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for mod, path in files.items():
        deps = set()
        for target in _imports(path):
            while target and target not in files:  # `from .x import name`: the module x
                target = target.rpartition(".")[0]
            if target and target != mod and not target.startswith(mod + "."):
                deps.add(target)
        graph[mod] = deps
    return graph


def test_layers_import_downwards_only() -> None:
    wrong = []
    for mod, deps in _graph().items():
        here = _layer(mod)
        if here is None:
            continue
        for dep in deps:
            there = _layer(dep)
            if there is not None and LAYERS.index(there) > LAYERS.index(here):
                wrong.append(f"{mod} -> {dep}")
    assert not wrong, wrong


def test_no_import_cycles() -> None:
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in graph.get(node, ()):
            if state.get(dep) == 1:
                cycles.append(path[path.index(dep) :] + [dep] if dep in path else [node, dep])
            elif dep not in state:
                visit(dep, path + [dep])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [node])
    assert not cycles, cycles


def test_the_layer_check_sees_a_wrong_import(tmp_path) -> None:
    """The checks above can fail: an import of physics from config is caught."""
    probe = PACKAGE / "config" / "_probe_wrong_import.py"
    probe.write_text("from ..physics import model\n")
    try:
        deps = _graph()["snake_taichi.config._probe_wrong_import"]
        assert "snake_taichi.physics.model" in deps
        with pytest.raises(AssertionError):
            test_layers_import_downwards_only()
    finally:
        probe.unlink()


def test_modules_stay_small() -> None:
    big = {
        str(p.relative_to(ROOT)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert not big, big


def _python(code: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=120,
    )


def test_config_and_setup_load_without_taichi(tmp_path) -> None:
    code = (
        "import sys\n"
        "from snake_taichi import load_scene\n"
        "from snake_taichi.config import derive\n"
        "from snake_taichi.setup.layout import build_layout\n"
        "scene = load_scene('sea_snake_hd')\n"
        "layout = build_layout(scene, derive(scene))\n"
        "print(scene.scene.name, layout.n, 'taichi' in sys.modules)\n"
    )
    out = _python(code, tmp_path)  # a preset by name from an empty folder
    assert out.returncode == 0, out.stderr
    name, n, taichi = out.stdout.split()
    assert name == "sea_snake_hd" and int(n) > 1000 and taichi == "False"


def test_check_and_the_vulkan_probe_load_no_solver(tmp_path) -> None:
    code = (
        "import sys\n"
        "from snake_taichi.apps.cli import main\n"
        "from snake_taichi.render.vulkan import vulkan_available\n"
        "vulkan_available()\n"
        "code = main(['check', 'sea_snake'])\n"
        "print(code, 'taichi' in sys.modules)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1].split() == ["0", "False"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel that ``pip install .`` would install."""
    out = tmp_path_factory.mktemp("wheel")
    # from a copy without build/ (a stale build/lib would hide a package left out)
    src = out / "src"
    skip = shutil.ignore_patterns("build", ".venv", "renders", ".git", "*.egg-info", "__pycache__")
    shutil.copytree(ROOT, src, ignore=skip)
    res = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-w"] + [str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    (path,) = out.glob("snake_taichi-*.whl")
    return path


def test_wheel_ships_the_presets_and_the_data(wheel) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    presets = {p.name for p in (ROOT / "scenes").glob("*.toml")}
    assert {f"snake_taichi/scenes/{p}" for p in presets} <= names
    assert "snake_taichi/data/martin_moyce_1952_surge_front.csv" in names
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "snake_taichi").rglob("*.py")}
    assert not modules - names, "modules the wheel leaves out (pyproject's packages)"


def test_installed_package_runs_presets_from_an_empty_folder(wheel, tmp_path) -> None:
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)  # the installed files, without the checkout
    empty = tmp_path / "empty"
    empty.mkdir()
    code = "import sys; from snake_taichi.apps.cli import main; sys.exit(main(sys.argv[1:]))"
    for args in (["scenes"], ["check", "sea_snake"]):
        res = subprocess.run(
            [sys.executable, "-c", code, *args],
            cwd=empty,
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONPATH": str(site)},
            timeout=120,
        )
        assert res.returncode == 0, res.stderr
        assert "sea_snake" in res.stdout
    probe = "import snake_taichi; print(snake_taichi.__file__)"
    res = _python(probe, empty, PYTHONPATH=str(site))
    assert res.stdout.strip().startswith(str(site))  # the wheel's copy, not the checkout
