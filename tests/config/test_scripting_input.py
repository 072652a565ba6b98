"""Probes, the scene-key reference and set= overrides: validated as the command line is."""

import pytest
from conftest import ROOT, SCENES
from test_config import assert_one_line, run_cli

import snake_taichi as st
from snake_taichi.apps.cli import main
from snake_taichi.config.keys import markdown, scene_keys

FLUID_BOX = SCENES / "fluid_box.toml"
TANK = SCENES / "hydrostatic_tank.toml"


@pytest.mark.parametrize(
    "scene,probe,fragments",
    [
        (FLUID_BOX, "[{at = [11.0, 0.5]}]", ["probes.0.at", "outside the domain", "[0.0, 0.0]"]),
        (TANK, "[{at = [0.2, -0.01]}]", ["probes.0.at", "inside the y_min wall"]),
        (FLUID_BOX, "[{at = [1.0]}]", ["probes.0.at", "allowed: 2"]),
        (FLUID_BOX, "[{body = 0, offset = [0.1, 0.0]}]", ["probes.0.body", "no bodies"]),
        (FLUID_BOX, "[{at = [1.0, 0.5], offset = [0.1, 0.0]}]", ["probes.0.offset", "without"]),
        (SCENES / "sea_snake.toml", "[{body = 1, offset = [0.1, 0.0]}]", ["probes.0.body", "0..0"]),
        (SCENES / "sea_snake.toml", "[{body = 0, offset = [0.1]}]", ["probes.0.offset", "2"]),
    ],
)
def test_bad_probe_is_one_line_exit_2(capsys, tmp_path, scene, probe, fragments) -> None:
    argv = ["run", str(scene), "--no-render", "--set", f"probes={probe}"]
    code, err = run_cli(capsys, tmp_path, argv)
    assert code == 2
    assert_one_line(err, *fragments)


def test_set_mapping_raises_the_command_lines_error(capsys, tmp_path) -> None:
    for key, value, text in [
        ("bodies.0.gait.frequncy", 1.5, "1.5"),
        ("bodies.0.gait.frequency", -1.0, "-1.0"),
        ("fluid.spacing", "fine", '"fine"'),
    ]:
        with pytest.raises(st.ConfigError) as err:
            st.load_scene("sea_snake", set={key: value})
        code, cli_err = run_cli(
            capsys, tmp_path, ["run", "sea_snake", "--no-render", "--set", f"{key}={text}"]
        )
        assert code == 2
        assert cli_err.strip() == f"snake-taichi: error: {err.value}"


def test_set_mapping_equals_the_command_lines_overrides() -> None:
    sets = {"bodies.0.gait.frequency": 1.5, "run.duration": 4.0, "domain.upper": (10.0, 1.0)}
    scene = st.load_scene("sea_snake", set=sets)
    assert scene == st.load_scene(
        "sea_snake", ["bodies.0.gait.frequency=1.5", "run.duration=4.0", "domain.upper=[10, 1]"]
    )
    assert st.load_scene(scene) == scene  # a Scene loads as itself
    assert st.load_scene(scene, set={"run.duration": 2.0}).run.duration == 2.0


def test_scene_key_reference_is_current() -> None:
    path = ROOT / "docs" / "scene-keys.md"
    assert path.read_text() == markdown(scene_keys()), (
        "docs/scene-keys.md is stale: snake-taichi keys --markdown > docs/scene-keys.md"
    )


def test_every_key_is_documented_with_its_unit_and_rules(capsys) -> None:
    keys = {k.key: k for k in scene_keys()}
    assert not [k for k, v in keys.items() if not v.meaning]
    assert keys["fluid.spacing"].unit == "m" and keys["fluid.spacing"].allowed == "> 0"
    assert keys["bodies.N.gait.mode"].allowed == "force | curvature | prescribed"
    assert main(["keys", "bodies.gait"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 + sum(k.startswith("bodies.N.gait.") for k in keys)
    assert main(["keys", "sph.nope"]) == 2
    assert_one_line(capsys.readouterr().err, "sph.nope", "no such section", "bodies.N.gait")
