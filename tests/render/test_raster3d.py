"""The 3D rasteriser's pictures against a pinhole camera's geometry, and its two
depth-test paths against each other (no GGUI: the kernels alone)."""

import math

import numpy as np
import pytest
from conftest import scene_from
from test_render3d import sphere_before_slab

from snake_taichi.physics.model import Simulation
from snake_taichi.render.body_mesh import BodyMesh, has_marching_cubes
from snake_taichi.render.raster3d import Raster3D, camera_basis
from snake_taichi.setup.kinds import FLUID

W, H, FOV = 160, 120, 30.0
EYE, LOOK = (0.5, 0.5, 3.0), (0.5, 0.5, 0.5)


def lone_drop(centre, radius: float = 0.05) -> Simulation:
    """One fluid particle at ``centre`` in the unit box, drawn as a sphere of ``radius``."""
    lo = [c - 0.01 for c in centre]
    hi = [c + 0.01 for c in centre]
    return Simulation(
        scene_from(
            {
                "domain": {"lower": [0.0, 0.0, 0.0], "upper": [1.0, 1.0, 1.0]},
                "fluid": {
                    "spacing": 0.02,
                    "fill_domain": False,
                    "blocks": [{"lower": lo, "upper": hi}],
                },
                "sph": {"reference_speed": 1.0, "gravity": [0.0, 0.0, 0.0]},
            }  # fmt: skip
        )
    )


def painted(sim: Simulation, radius: float, packed: bool, mesh=None, balls: int = 0):
    """(owners, RGBA image) of ``sim`` seen from EYE, the whole fluid drawn."""
    raster = Raster3D(sim, W, H, radius, packed=packed)
    raster.set_camera(EYE, LOOK, (0.0, 1.0, 0.0), FOV)
    mb = sim.metaballs()
    raster.load(sim, mb["X"], mb["R"], (-math.inf, math.inf))
    raster.paint(mesh, balls)
    return raster.top.to_numpy(), raster.image.to_numpy()


@pytest.mark.parametrize("packed", [True, False])
def test_a_sphere_projects_to_its_pinhole_disc(packed: bool) -> None:
    """A sphere off the axis covers the disc of radius f r / sqrt(z^2 - r^2) pixels
    about its centre's projection, to the pixel; nothing else is drawn."""
    sim = lone_drop((0.7, 0.4, 0.5))
    x = sim.positions()[0]
    r = 0.05
    rows, focal = camera_basis(EYE, LOOK, (0.0, 1.0, 0.0), FOV, H)
    q = x - rows[0]
    z = q @ rows[1]
    cx, cy = W / 2 + focal * (q @ rows[2]) / z, H / 2 + focal * (q @ rows[3]) / z
    rp = focal * r / math.sqrt(z * z - r * r)
    top, image = painted(sim, r, packed)
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5, indexing="ij")
    dist = np.hypot(px - cx, py - cy)
    drawn = top >= 0
    assert drawn[dist < rp - 1].all() and not drawn[dist > rp + 1].any()
    assert (top[drawn] == 0).all()
    assert cx > W / 2 and cy < H / 2  # right of the axis and below it, y up
    lit = image[drawn][:, :3].astype(float).sum(axis=1)
    # lit from 1 m above the camera: the disc's upper half brighter than its lower
    upper = lit[(py[drawn] > cy)].mean()
    lower = lit[(py[drawn] < cy)].mean()
    assert upper > lower


@pytest.mark.parametrize("surface", ["spheres", "mesh"])
def test_one_pass_and_two_pass_depth_tests_agree(surface: str) -> None:
    """The 64-bit one-pass path (CPU, CUDA) and the portable two-pass path give every
    pixel the same owner and colour, the body's mesh or spheres included."""
    if surface == "mesh" and not has_marching_cubes():
        pytest.skip("scikit-image (the 3d extra) is not installed")
    sim = Simulation(sphere_before_slab())
    mb = sim.metaballs()
    mesh, balls = None, len(mb["X"])
    if surface == "mesh":
        mesh, balls = BodyMesh(), 0
        assert mesh.update(mb["X"], mb["R"]) > 0
    r = 0.025
    one = painted(sim, r, True, mesh, balls)
    two = painted(sim, r, False, mesh, balls)
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])
    top = one[0]
    body = top >= sim.n_particles
    assert 0.005 < body.mean() < 0.05  # the ball, 20 px across
    assert ((top >= 0) & ~body).mean() > 0.05  # the fluid around it
    bare = painted(sim, r, True)[0][body]  # without the body: the far block behind it
    # touching spheres on a square lattice seen along its axis leave 1 - pi/4 of it
    assert (bare >= 0).mean() > 0.75


@pytest.mark.parametrize("packed", [True, False])
def test_the_drawing_order_does_not_change_the_owners(packed: bool) -> None:
    """Spheres drawn nearest first (as ``paint`` orders them for this camera) or
    farthest first leave every pixel the same owner: the plain read before each
    atomic only skips hits that would lose."""
    sim = Simulation(sphere_before_slab())
    mb = sim.metaballs()
    raster = Raster3D(sim, W, H, 0.025, packed=packed)
    raster.set_camera(EYE, LOOK, (0.0, 1.0, 0.0), FOV)
    raster.load(sim, mb["X"], mb["R"], (-math.inf, math.inf))
    owners = []
    for back in (0, 1):
        raster.clear()
        for second in (False,) if packed else (False, True):
            raster.spheres(len(mb["X"]), back, second)
        raster.shade(raster.no_verts, raster.no_verts, raster.no_index)  # owners into top
        owners.append(raster.top.to_numpy())
    assert (owners[0] >= 0).mean() > 0.05
    assert np.array_equal(owners[0], owners[1])


@pytest.mark.parametrize("packed", [True, False])
def test_a_second_frame_is_painted_afresh(packed: bool) -> None:
    """A raster that painted one frame paints the next as a new raster would: no hit
    of the first frame is left in the depth keys (shade clears them on the one-pass
    path)."""
    sim = Simulation(sphere_before_slab())
    mb = sim.metaballs()
    used = Raster3D(sim, W, H, 0.025, packed=packed)
    used.set_camera(EYE, LOOK, (0.0, 1.0, 0.0), FOV)
    used.load(sim, mb["X"], mb["R"], (-math.inf, math.inf))
    used.paint(None, len(mb["X"]))
    first = used.top.to_numpy()
    moved = np.asarray(mb["X"]) + np.array([0.2, 0.0, 0.0])  # the sphere shifted right
    pictures = []
    for raster in (used, Raster3D(sim, W, H, 0.025, packed=packed)):
        raster.set_camera(EYE, LOOK, (0.0, 1.0, 0.0), FOV)
        raster.load(sim, moved, mb["R"], (-math.inf, math.inf))
        raster.paint(None, len(mb["X"]))
        pictures.append((raster.top.to_numpy(), raster.image.to_numpy()))
    assert not np.array_equal(first, pictures[1][0])  # the move shows
    assert np.array_equal(pictures[0][0], pictures[1][0])
    assert np.array_equal(pictures[0][1], pictures[1][1])


def nearest_sphere(sim: Simulation, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """numpy's (owner, margin) per pixel of ``painted``'s camera: the sphere whose
    impostor lies nearest there (fluid particles by pid, then the metaballs), and the
    relative gap to the next nearest (inf where none is), in float64."""
    rows, focal = camera_basis(EYE, LOOK, (0.0, 1.0, 0.0), FOV, H)
    fluid = np.flatnonzero(sim.kinds() == FLUID)
    mb = sim.metaballs()
    centres = np.concatenate([sim.positions()[fluid], mb["X"]])
    radii = np.concatenate([np.full(len(fluid), radius), mb["R"]])
    ids = np.concatenate([fluid, sim.n_particles + np.arange(len(mb["R"]))])
    px, py = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5, indexing="ij")
    best = np.full((W, H), np.inf)
    second = np.full((W, H), np.inf)
    owner = np.full((W, H), -1)
    for c, r, i in zip(centres, radii, ids, strict=True):
        q = c - rows[0]
        z = q @ rows[1]
        rp = max(focal * r / math.sqrt(z * z - r * r), 0.7072)
        e = (
            (px - W / 2 - focal * (q @ rows[2]) / z) ** 2
            + (py - H / 2 - focal * (q @ rows[3]) / z) ** 2
        ) / rp**2
        t = np.where(e <= 1.0, np.linalg.norm(q) - r * np.sqrt(np.clip(1.0 - e, 0.0, 1.0)), np.inf)
        nearer = t < best
        second = np.where(nearer, best, np.minimum(second, t))
        owner = np.where(nearer, i, owner)
        best = np.where(nearer, t, best)
    with np.errstate(invalid="ignore"):  # no sphere there: clear as well
        return owner, np.where(np.isinf(best), np.inf, (second - best) / best)


@pytest.mark.parametrize("packed", [True, False])
def test_each_pixel_shows_the_nearest_sphere(packed: bool) -> None:
    """The sphere pass against numpy: every pixel where one impostor is nearest by a
    clear margin shows that one, the metaball in front and the fluid slab behind it
    (the pass skips a pixel's square root where the sphere's nearest point already
    loses, and loops over the fluid's pids alone)."""
    sim = Simulation(sphere_before_slab())
    r = 0.025
    top = painted(sim, r, packed, None, len(sim.metaballs()["R"]))[0]
    owner, margin = nearest_sphere(sim, r)
    clear = margin > 1e-4  # not a tie that float32 may break either way
    assert clear.mean() > 0.5 and (owner[clear] >= sim.n_particles).any()
    assert (owner[clear] >= 0).mean() > 0.1  # fluid and body, not just the background
    assert np.array_equal(top[clear], owner[clear])
