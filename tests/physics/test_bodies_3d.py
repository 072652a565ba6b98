"""3D metaball chains: spheres with free spin, the gait in a chosen plane, momentum
kept by an internal gait, a towed sphere's momentum balance with the fluid, and the
mirror control (the reversed wave swims backwards)."""

import numpy as np
import pytest
import taichi as ti
from conftest import restarted, scene_from, towing_impulse
from physics.test_prescribed import L0, A, F, N, _fit_residual, _shape, _vacuum

from snake_taichi.apps.cli import main
from snake_taichi.physics.model import Simulation
from snake_taichi.setup.kernel_shapes import shape_numpy, sigma, surface_kernel
from snake_taichi.setup.kinds import FLUID
from snake_taichi.setup.spheres import fibonacci_sphere, link_frame_3d, sphere_offsets

PERIODIC = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")


def chain_3d(fluid: bool = False, **gait) -> dict:
    """Seven spheres of R = 0.04 m along x in a periodic 3D box, curvature gait (c0 = 4
    m/s: a coarse control, at Ma up to 0.35 near the tail)."""
    return {
        "domain": {
            "lower": [0.0, 0.0, 0.0],
            "upper": [1.0, 0.3, 0.18],
            "walls": dict.fromkeys(PERIODIC, "periodic"),
        },
        "fluid": {"spacing": 0.02, "enabled": fluid},
        "sph": {
            "reference_speed": 0.4,
            "alpha": 0.02,
            "viscosity": 1e-3,
            "background_pressure": 1000.0,
            "gravity": [0.0, 0.0, 0.0],
        },
        "bodies": [
            {
                "count": 7,
                "radius": [0.04],
                "mass": 0.268,
                "head": [0.71, 0.15, 0.09],
                "direction": [1.0, 0.0, 0.0],
                "spacing": 0.082,
                "stiffness": 1e4,
                "bending": 27.0,
                "gait": {
                    "mode": "curvature",
                    "curvature": 6.0,
                    "frequency": 2.0,
                    "start": "ramp",
                    "ramp_cycles": 0.5,
                    **gait,
                },
            }
        ],
        "run": {"duration": 1.0},
        "render": {"enabled": False},
    }


def momenta(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """The chain's linear momentum and its angular momentum about the origin (orbital
    plus the spheres' spin)."""
    mb = sim.metaballs()
    m, x, v = mb["M"][:, None], mb["X"], mb["V"]
    inertia = sim.bodies.I.to_numpy().astype(np.float64)[:, None]
    return (m * v).sum(0), (np.cross(x, m * v) + inertia * mb["omega"]).sum(0)


def test_fibonacci_shells_fill_a_sphere_evenly() -> None:
    """Unit points on the lattice; the shells' points at their radii, about dx apart."""
    u = fibonacci_sphere(400)
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    assert np.abs(u.mean(axis=0)).max() < 0.01  # evenly spread: the mean near the centre
    pts = sphere_offsets(0.05, 0.01, 0.03)
    r = np.linalg.norm(pts, axis=1)
    assert set(np.round(r, 6)) == {0.045, 0.035, 0.025}
    outer = pts[np.isclose(r, 0.045)]
    gaps = np.sort(np.linalg.norm(outer[:, None] - outer[None], axis=2), axis=1)[:, 1]
    assert 0.6 * 0.01 < np.median(gaps) < 1.2 * 0.01


@pytest.mark.parametrize(
    "gait, bend",
    [
        ({}, 0.005),  # curvature gait in the x-y plane
        ({"plane_normal": [0.0, 1.0, 1.0]}, 0.005),  # ... in a tilted plane
        # the paper's force gait, which the bending springs hold nearly straight
        ({"mode": "force", "amplitude": 0.02, "internal": True, "direction": "normal"}, 2e-4),
    ],
)
def test_an_internal_gait_keeps_a_free_chains_momenta_zero(gait: dict, bend: float) -> None:
    """In vacuum the gait bends the chain in its plane, and neither the momentum nor
    the angular momentum moves from zero (to f32 round-off of M v L)."""
    scene = scene_from(chain_3d(**gait))
    sim = Simulation(scene)
    x0 = sim.metaballs()["X"].copy()
    normal = np.asarray(gait.get("plane_normal", [0.0, 0.0, 1.0]))
    normal = normal / np.linalg.norm(normal)
    lateral = np.cross(normal, [1.0, 0.0, 0.0])
    peak = 0.0
    for _ in range(300):
        sim.step()
        sim.check()
        d = sim.metaballs()["X"] - x0
        peak = max(peak, float(np.abs(d @ lateral).max()))
        assert np.abs(d @ normal).max() < 1e-5  # it stays in its plane
    speed = np.abs(sim.metaballs()["V"]).max()
    p, ang = momenta(sim)
    scale = 7 * 0.268 * speed
    assert peak > bend  # it does bend
    assert np.abs(p).max() < 1e-4 * scale
    assert np.abs(ang).max() < 1e-4 * scale * 1.2


@pytest.mark.parametrize("kind", ["cubic", "wendland"])
def test_the_3d_rim_kernel_is_the_kernels_mass_beyond_a_plane(kind: str) -> None:
    """Phi(s), the kernel-mode sphere's smoothed indicator across its rim, against the
    3D kernel's mass beyond the plane z = s summed on a fine grid."""
    h, n = 1.0, 80
    u = (np.arange(n) + 0.5) * 4 * h / n - 2 * h
    x, y, z = np.meshgrid(u, u, u, indexing="ij")
    w = sigma(kind, 3) * shape_numpy(kind, np.sqrt(x * x + y * y + z * z) / h) * (4 * h / n) ** 3
    assert w.sum() == pytest.approx(1.0, abs=2e-3)  # the normalisation in 3D
    phi, _ = surface_kernel(kind, h, 257, 3)
    s = np.linspace(-2 * h, 2 * h, 257)
    for m in (10, 25, 40, 50, 65):  # the plane on the grid's cell faces
        face = -2 * h + m * 4 * h / n
        beyond = w[:, :, u > face].sum() / w.sum()
        assert np.interp(face, s, phi) == pytest.approx(beyond, abs=2e-3)


def towed_sphere_box() -> dict:
    return {
        "domain": {
            "lower": [0.0, 0.0, 0.0],
            "upper": [0.48, 0.28, 0.28],
            "walls": dict.fromkeys(PERIODIC, "periodic"),
        },
        "fluid": {"spacing": 0.02},
        "sph": {"reference_speed": 1.0, "alpha": 0.02, "viscosity": 1e-3, "gravity": [0.0] * 3},
        "bodies": [
            {
                "count": 1,
                "radius": [0.05],
                "mass": 1.0,
                "head": [0.15, 0.14, 0.14],
                "direction": [1.0, 0.0, 0.0],
                "motion": "towed",
                "tow_velocity": [0.2, 0.0, 0.0],
                "gait": {"amplitude": 0.0},
            }
        ],
        "render": {"enabled": False},
    }


@pytest.mark.parametrize("coupling", ["boundary", "kernel"])
def test_a_towed_spheres_drag_is_the_impulse_the_fluid_gains(coupling: str) -> None:
    """In a periodic box the fluid's momentum grows by exactly the impulse the towed
    sphere gives it, -sum F dt (the kicks' weighting), to f32 round-off, with boundary
    particles or the paper's kernel coupling; the sphere holds its prescribed motion
    whatever the force."""
    data = towed_sphere_box()
    data["bodies"][0]["coupling"] = coupling
    if coupling == "kernel":
        data["sph"]["density"] = "summation"
    sim = Simulation(scene_from(data))
    x0 = sim.metaballs()["X"][0].copy()
    gained, impulse, scale = towing_impulse(sim, 100)
    assert impulse[0] > 10 * 1e-4 * scale  # the sphere pushes the fluid along the tow
    assert np.allclose(gained, impulse, atol=1e-4 * scale)
    assert np.allclose(sim.metaballs()["X"][0], x0 + [0.2 * sim.t, 0.0, 0.0], atol=2e-6)


def swim_speeds(gaits: list[dict]) -> list[float]:
    """Mean x velocity of the chain's centre from t = 0.25 s (after the half-cycle
    ramp) to 0.5 s, in fluid, for each gait: half a gait cycle, one period of the
    surge (at 2 f), so the surge averages out; all on one Simulation
    (conftest.restarted)."""
    scenes = [scene_from(chain_3d(fluid=True, head_amplitude=1.0, **g)) for g in gaits]
    speeds = []
    for sim in restarted(scenes):
        while sim.t < 0.25:
            sim.step()
        t0, x0 = sim.t, float(sim.metaballs()["X"][:, 0].mean())
        while sim.t < 0.5:
            sim.step()
            if sim.steps % 50 == 0:
                sim.check()
        speeds.append((float(sim.metaballs()["X"][:, 0].mean()) - x0) / (sim.t - t0))
    return speeds


def test_the_reversed_wave_swims_backwards() -> None:
    """The 3D mirror control on a fore-aft symmetric chain (equal spheres, a uniform
    envelope, periodic along its axis): the forward wave swims +x, the reversed wave
    -x at the same speed within 30% (the Fibonacci shells are not mirror symmetric, and
    the coarse flow's chaos moves the 2D pair by up to 25%). Measured, with fast and
    full kernels alike: +0.0917 / -0.0791 m/s over t = 0.25 to 0.5 s, +0.0759 /
    -0.0717 to 0.75 s."""
    forward, backward = swim_speeds([{}, {"phase_lag": -0.5235987755982988}])
    assert forward > 0.005
    assert backward < -0.005
    assert abs(backward) == pytest.approx(forward, rel=0.3)


@pytest.mark.parametrize(
    "sets, key",
    [
        (["bodies.0.gait.plane_normal=[1.0,0.0,0.0]"], "bodies.0.gait.plane_normal"),
        (["bodies.0.gait.plane_normal=[0.0,0.0,0.0]"], "bodies.0.gait.plane_normal"),
        (["bodies.0.tow_velocity=[0.1,0.0]", 'bodies.0.motion="towed"'], "bodies.0"),
        (["bodies.0.head=[1.7,0.4]"], "bodies.0.head"),
    ],
)
def test_bad_3d_body_input_is_one_line_exit_2(capsys, tmp_path, sets, key) -> None:
    args = ["run", "sea_snake_3d", "--out", str(tmp_path / "run")]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("key", ["gait.plane_normal=[0.0,0.0,1.0]", "twist=1.0"])
def test_3d_keys_in_2d_are_refused(capsys, tmp_path, key: str) -> None:
    args = ["run", "sea_snake_hd", "--out", str(tmp_path / "run")]
    args += ["--set", f"bodies.0.{key}"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key.split("=")[0] in err


@pytest.mark.parametrize(
    "direction, heading, axis, sign",
    [
        ([1.0, 0.0, 0.0], 0.3, 1, -1.0),  # the course 0.3 rad to the left: yaw
        ([1.0, 0.0, 0.2], 0.0, 2, +1.0),  # the body pitched up out of its plane
    ],
)
def test_the_heading_hold_bends_towards_its_course(direction, heading, axis, sign) -> None:
    """In vacuum, with no gait wave, the hold alone bends the chain into an arc whose
    sense turns the head towards the course: for a course to the left (yaw) the body
    bends so that the head, swimming along it, turns left, its middle bulging right of
    the chord (-y); for a body pitched up it bends to turn the head down, its middle
    above the chord (+z). The other axis stays straight."""
    body = {"direction": direction, "head": [0.71, 0.15, 0.06]}
    data = chain_3d(curvature=0.0, heading_gain=4.0, heading=heading)
    data["bodies"][0].update(body)
    sim = Simulation(scene_from(data))
    for _ in range(700):
        sim.step()
    x = sim.metaballs()["X"]
    bulge = x[3] - 0.5 * (x[0] + x[-1])
    other = 2 if axis == 1 else 1
    assert sign * bulge[axis] > 1e-3
    assert abs(bulge[other]) < 1e-5


def test_a_3d_chain_restarts_bit_for_bit_from_its_state() -> None:
    """The spheres' quaternions and spin vectors are part of the saved state: a
    restored simulation steps on exactly as the original."""
    sim = Simulation(scene_from(chain_3d(fluid=True)))
    for _ in range(10):
        sim.step()
    state = sim.get_state()
    for _ in range(10):
        sim.step()
    want = sim.metaballs()
    sim.set_state(state)
    for _ in range(10):
        sim.step()
    got = sim.metaballs()
    for key in ("X", "V", "phi", "omega"):
        assert np.array_equal(got[key], want[key]), key
    assert got["phi"].shape == (7, 4)
    assert np.allclose(np.linalg.norm(got["phi"], axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("axis", [0, 1])
def test_the_joints_resist_twist_and_relative_spin(axis: int) -> None:
    """A spin given to the head sphere alone, about the body's axis (x: twist) or
    across it (y), spreads along the chain through the joints (the head's share falls,
    the next spheres turn), and the chain's angular momentum stays what it was given."""
    sim = Simulation(scene_from(chain_3d(curvature=0.0)))
    omega = np.zeros((7, 3), dtype=np.float32)
    omega[0, axis] = 20.0  # rad/s
    sim.bodies.omega.from_numpy(omega)
    _, ang0 = momenta(sim)
    for _ in range(400):
        sim.step()
    spin = sim.metaballs()["omega"][:, axis]
    _, ang = momenta(sim)
    assert spin[0] < 0.6 * 20.0  # the head lost most of its spin ...
    assert spin[1] > 0.05 * 20.0 and spin[2] > 0.0  # ... to its neighbours
    assert np.allclose(ang, ang0, atol=1e-3 * abs(ang0[axis]))


def skin_points(sim: Simulation, x: np.ndarray) -> np.ndarray:
    """The skin particles' positions for metaball centres ``x``, from the layout's
    (sigma, q1, q2) in each link's frame (numpy, as ``setup.spheres.link_frame_3d``)."""
    skin = sim.layout.link >= 0
    link, off = sim.layout.link[skin], sim.layout.offset[skin]
    out = np.zeros((len(off), 3))
    for i, (k, sq) in enumerate(zip(link, off, strict=True)):
        _, n1, n2, _ = link_frame_3d(x[k], x[k + 1], np.array([0.0, 0.0, 1.0]))
        out[i] = x[k] + sq[0] * (x[k + 1] - x[k]) + sq[1] * n1 + sq[2] * n2
    return out


def test_a_skinned_3d_chain_carries_its_skin_and_keeps_momentum() -> None:
    """The skin between spheres rides on its links, the body pitched out of its gait
    plane as well: each skin particle sits where its link's frame puts it and moves at
    that place's rate (the numpy formula, differentiated along the metaballs'
    velocities), outside both spheres; and the fluid and the swimming chain together
    keep their momentum (the skin passes every particle's force on to the spheres)."""
    data = chain_3d(fluid=True, head_amplitude=1.0)
    data["bodies"][0].update(skin=True, direction=[1.0, 0.0, 0.3])
    sim = Simulation(scene_from(data))
    skin = sim.layout.link >= 0
    assert skin.sum() > 100

    def momentum() -> np.ndarray:
        fluid = sim.kinds() == FLUID
        p = (sim.masses()[fluid, None] * sim.velocities()[fluid].astype(np.float64)).sum(0)
        mb = sim.metaballs()
        return p + (mb["M"][:, None] * mb["V"]).sum(0)

    for _ in range(60):
        sim.step()
    p0 = momentum()
    for _ in range(60):
        sim.step()
    mb = sim.metaballs()
    forces = np.abs(mb["Ff"]).sum() * sim.dt * 60
    assert np.abs(momentum() - p0).max() < 1e-4 * max(forces, 1e-12)
    bodies = sim.bodies

    @ti.kernel
    def place():  # the skin at the metaballs' current X and V
        bodies.place_particles(sim.grid, False)

    place()
    x, v = mb["X"], mb["V"]
    got = sim.positions()[skin]
    box = np.array([1.0, 0.3, 0.18])
    off = got - skin_points(sim, x)
    assert np.abs(off - box * np.round(off / box)).max() < 1e-6  # across the seams too
    eps = 1e-4
    rate = (skin_points(sim, x + eps * v) - skin_points(sim, x - eps * v)) / (2 * eps)
    assert np.abs(sim.velocities()[skin] - rate).max() < 1e-5 * np.abs(rate).max()
    for k in range(6):
        pts = got[sim.layout.link[skin] == k]
        for j in (k, k + 1):
            d = pts - x[j]
            d -= box * np.round(d / box)
            assert np.linalg.norm(d, axis=1).min() > 0.8 * mb["R"][j]


def test_a_3d_prescribed_midline_follows_its_formula_with_no_net_momentum() -> None:
    """In vacuum, in a tilted gait plane: the metaballs keep the prescribed planar shape
    (to 1e-6 m after the best rigid fit, as in 2D), in that plane; the momentum and
    the angular momentum (orbital and spin) stay zero, and the frame recoils against
    the deformation's own angular momentum."""
    normal = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    data = _vacuum(3, plane_normal=list(normal))
    sim = Simulation(scene_from(data))
    x0 = sim.metaballs()["X"][0]
    lateral = np.cross(normal, [1.0, 0.0, 0.0])
    scale_p = 0.5 * N * A * 2 * np.pi * F
    worst_fit = worst_p = worst_l = worst_plane = turned = 0.0
    inertia = sim.bodies.I.to_numpy().astype(np.float64)[:, None]
    for step in range(1500):
        sim.step()
        if step % 25:
            continue
        mb = sim.metaballs()
        x, v, m = mb["X"], mb["V"], mb["M"][:, None]
        planar = np.stack([(x - x0) @ [1.0, 0.0, 0.0], (x - x0) @ lateral], axis=1)
        worst_fit = max(worst_fit, _fit_residual(_shape(sim.t), planar))
        worst_plane = max(worst_plane, float(np.abs((x - x0) @ normal).max()))
        c = (m * x).sum(0) / m.sum()
        worst_p = max(worst_p, float(np.abs((m * v).sum(0)).max()))
        ang = (np.cross(x - c, m * v) + inertia * mb["omega"]).sum(0)
        worst_l = max(worst_l, float(np.abs(ang).max()))
        head = x[0] - x[-1]
        turned = max(turned, abs(np.arctan2(head @ lateral, head[0])))
    assert worst_fit < 1e-6
    assert worst_plane < 1e-6  # a planar gait leaves no torque out of its plane
    assert worst_p < 1e-5 * scale_p
    assert worst_l < 1e-5 * scale_p * L0 * N
    assert turned > 1e-3
