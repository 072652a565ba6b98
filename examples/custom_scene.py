"""A scene built in Python rather than TOML: a nine-metaball eel in a periodic channel.

    python examples/custom_scene.py [--tiny] [--out DIR]

The table has the TOML file's shape (``snake-taichi keys`` lists every key), and
``st.scene_from_dict`` validates it as a file would be: a bad key or value raises
``st.ConfigError`` with the same one-line message. ``--tiny``: a coarse fluid for 0.3 s.
"""

import argparse
import math

import snake_taichi as st

RADIUS = 0.04  # m
RHO = 1000.0  # kg/m^3


def eel(spacing: float, duration: float) -> st.Scene:
    """The eel's scene at fluid spacing ``spacing`` (m), run for ``duration`` (s)."""
    walls = {"x_min": "periodic", "x_max": "periodic", "y_min": "particles", "y_max": "particles"}
    table = {
        "scene": {"name": "custom_eel", "description": "nine metaballs, curvature gait"},
        "domain": {
            "lower": [0.0, 0.0],
            "upper": [2.4, 0.9],
            "walls": walls | {"slip": "free_slip"},
            "sponge": {"length": 0.8, "time": 0.2},
        },
        "fluid": {"spacing": spacing},
        "sph": {
            "reference_speed": 0.6,
            "background_pressure": 2500.0,
            "alpha": 0.02,
            "viscosity": 2e-4,
        },
        "bodies": [
            {
                "count": 9,
                "radius": [RADIUS],
                "mass": RHO * math.pi * RADIUS**2,  # neutrally buoyant, per metre of depth
                "head": [1.6, 0.45],
                "spacing": 0.082,
                "stiffness": 5e5,
                "bending": 500.0,
                "skin": True,
                "gait": {
                    "mode": "curvature",
                    "curvature": 6.0,
                    "head_amplitude": 0.2,
                    "frequency": 1.2,
                    "start": "ramp",
                    "heading_gain": 4.0,
                },
            }
        ],
        "run": {"duration": duration, "output_interval": 0.02},
        "render": {"width": 960, "height": 360, "range": [0.0, 0.8], "particle_scale": 2.0},
    }
    return st.scene_from_dict(table, "custom_scene.py")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="the test suite's size")
    parser.add_argument("--out", default="renders/custom_eel", help="a new folder")
    args = parser.parse_args()
    scene = eel(0.02, 0.3) if args.tiny else eel(0.01, 6.0)
    run = st.run(scene, out=args.out, render=True)
    s = run.summary
    print(f"{s['scene']}: {s['n_fluid']} fluid particles, U = {s['mean_speed']:.4g} m/s")
    print(f"video: {run.video}")


if __name__ == "__main__":
    main()
