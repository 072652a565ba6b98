"""Study specs: every mistake is one line naming the key, exit 2, before anything runs."""

import pytest
from conftest import SCENES

from snake_taichi.apps.cli import main
from snake_taichi.studies.plots import sweep_axes
from snake_taichi.studies.spec import load_study

SWEEP = """base = "fluid_box"
set = ["run.duration=0.1"]
[grid]
"time.cfl" = [0.25, 5.0]
"sph.alpha" = [0.05, 0.1]
"""
OPTIMISE = """base = "sea_snake"
set = ["run.duration=0.2"]
[optimise]
objective = "mean_speed"
budget = 4
popsize = 2
[optimise.params]
"bodies.0.gait.frequency" = [0.5, 2.0]
"bodies.0.count" = [4, 6]
"""


def write(tmp_path, text: str):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


def test_a_sweep_is_the_product_of_its_grid_and_zips(tmp_path) -> None:
    text = SWEEP + '[[zip]]\n"bodies.0.count" = [4, 5, 6]\n"bodies.0.spacing" = [0.5, 0.45, 0.4]\n'
    text = text.replace("fluid_box", "sea_snake")
    study = load_study(write(tmp_path, text), "sweep")
    assert len(study.cases) == 2 * 2 * 3
    assert study.cases[0] == {"time.cfl": 0.25, "sph.alpha": 0.05, "bodies.0.count": 4,
                              "bodies.0.spacing": 0.5}  # fmt: skip
    assert {(c["bodies.0.count"], c["bodies.0.spacing"]) for c in study.cases} == {
        (4, 0.5),
        (5, 0.45),
        (6, 0.4),
    }
    assert study.scene(study.cases[-1]).bodies[0].count == 6
    assert sweep_axes(study) == ["time.cfl", "sph.alpha", "bodies.0.count"]
    assert study.case_overrides(study.cases[0])[:1] == ["run.duration=0.1"]


def test_optimiser_parameters_map_the_unit_box(tmp_path) -> None:
    opt = load_study(write(tmp_path, OPTIMISE), "optimise").optimiser
    assert opt.values([0.0, 1.0]) == {"bodies.0.gait.frequency": 0.5, "bodies.0.count": 6}
    assert opt.values([0.5, 0.3]) == {"bodies.0.gait.frequency": 1.25, "bodies.0.count": 5}
    assert opt.values([-1.0, 2.0]) == {"bodies.0.gait.frequency": 0.5, "bodies.0.count": 6}


@pytest.mark.parametrize(
    "kind,text,fragments",
    [
        ("sweep", "bogus = 1\n" + SWEEP, ["bogus", "unknown key", "grid"]),
        ("sweep", SWEEP + '"sph.alpah" = [0.1]\n', ["case 0: sph.alpah", "did you mean 'alpha'"]),
        ("sweep", SWEEP.replace("[0.25, 5.0]", "[]"), ["grid.time.cfl", "non-empty array"]),
        ("sweep", SWEEP + '"fluid.spacing" = [-0.1]\n', ["fluid.spacing", "> 0.0"]),
        (
            "sweep",
            SWEEP + '[[zip]]\n"sph.gamma" = [7.0, 6.0]\n"time.dt_min" = [1e-9]\n',
            ["zip.0.time.dt_min", "1 values against 2", "equal lengths"],
        ),  # fmt: skip
        ("sweep", SWEEP.replace("fluid_box", "no_such_scene"), ["base", "no_such_scene"]),
        ("sweep", SWEEP + '[cluster]\nscheduler = "host:8786"\n', ["cluster.scheduler", "tcp://"]),
        ("sweep", SWEEP + "[cluster]\nthreads_per_run = 0\n", ["cluster.threads_per_run", ">= 1"]),
        (
            "optimise",
            OPTIMISE.replace("[0.5, 2.0]", "[2.0, 0.5]"),
            ["optimise.params.bodies.0.gait.frequency", "low < high"],
        ),  # fmt: skip
        (
            "optimise",
            OPTIMISE.replace('"mean_speed"', '"speed"'),
            ["optimise.objective", "numeric run.json key", "mean_speed"],
        ),  # fmt: skip
        ("optimise", OPTIMISE.replace("budget = 4", "budget = 1"), ["optimise.budget", "popsize"]),
        (
            "optimise",
            OPTIMISE.replace("popsize = 2", 'popsize = 2\nconstraints = ["power < 1"]'),
            ["optimise.constraints.0", "KEY OP NUMBER"],
        ),  # fmt: skip
        (
            "optimise",
            OPTIMISE.replace("[4, 6]", "[4, 300]"),
            ["optimise.params", "count", "<= 256"],
        ),
        ("optimise", OPTIMISE.replace("[optimise]", "[optimize]"), ["optimize", "unknown key"]),
    ],
)
def test_bad_spec_is_one_line_exit_2(tmp_path, capsys, kind, text, fragments) -> None:
    spec = write(tmp_path, text)
    out = tmp_path / "out"
    assert main([kind, str(spec), "--out", str(out)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert str(spec) in err[0]
    for frag in fragments:
        assert frag in err[0], (frag, err[0])
    assert not out.exists()  # nothing ran, nothing was written


def test_bad_scheduler_flag(tmp_path, capsys) -> None:
    spec = write(tmp_path, SWEEP)
    assert main(["sweep", str(spec), "--scheduler", "somewhere"]) == 2
    assert "--scheduler" in capsys.readouterr().err


def test_a_scene_file_beside_the_spec_is_the_base(tmp_path) -> None:
    (tmp_path / "box.toml").write_text((SCENES / "fluid_box.toml").read_text())
    study = load_study(write(tmp_path, SWEEP.replace('"fluid_box"', '"box.toml"')), "sweep")
    assert study.base == tmp_path / "box.toml"


def test_the_shipped_studies_load() -> None:
    from conftest import ROOT

    sweep = load_study(ROOT / "studies" / "gait_map.toml", "sweep")
    assert len(sweep.cases) == 12 and sweep_axes(sweep) == list(sweep.swept)
    opt = load_study(ROOT / "studies" / "optimise_speed.toml", "optimise").optimiser
    assert opt.budget // opt.popsize == 4 and opt.objective == "mean_speed"
