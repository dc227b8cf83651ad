"""What a world's far obstacles cost: TIAGo's avoidance scenario with 10,000 obstacles far away against none.

The scenario of ``mobman avoidance`` (TIAGo, circle at 0.3 m/s, URDF limits, the avoiding law), 2 s, built with
four worlds: empty, the scenario's cylinder, and each of these with 10,000 cylinders 20 to 100 m away. The far
obstacles are outside every pair's influence and every detour radius, so the runs must be the same (printed:
the largest difference of the logged q) and, with the broad phase (``mobman.core.distances.broad_phase``), cost
the same. Each run is timed three times, alternating, and the median is kept; the build (the grid and the
obstacles' bodies) is timed apart.

    python benchmarks/dense_world.py             # 2 s runs, about 1 minute with the compiled kernels
    python benchmarks/dense_world.py --json out.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from mobman.description.obstacles import CylinderObstacle, World, load_world
from mobman.studies.avoidance import CYLINDER_WORLD, build_case

FAR_COUNT = 10_000


def far_obstacles(count: int = FAR_COUNT, seed: int = 0) -> tuple[CylinderObstacle, ...]:
    """``count`` cylinders of radius 0.1 m at 20 to 100 m from the origin, in random directions."""
    rng = np.random.default_rng(seed)
    angle, distance = rng.uniform(0, 2 * np.pi, count), rng.uniform(20.0, 100.0, count)
    return tuple(
        CylinderObstacle((float(r * np.cos(a)), float(r * np.sin(a))), 0.1, 0.5) for a, r in zip(angle, distance)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time per run [s]")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args()
    far = far_obstacles()
    cylinder = load_world(CYLINDER_WORLD).obstacles
    worlds = {
        "empty": World(()),
        "empty + 10,000 far": World(far),
        "cylinder": World(cylinder),
        "cylinder + 10,000 far": World(cylinder + far),
    }
    builds = {name: [] for name in worlds}
    runs = {name: [] for name in worlds}
    logs = {}
    for _ in range(args.repeats):
        for name, world in worlds.items():
            start = time.perf_counter()
            sim = build_case("avoidance", world=world, duration_s=args.duration)
            builds[name].append(time.perf_counter() - start)
            start = time.perf_counter()
            logs[name] = sim.run()
            runs[name].append(time.perf_counter() - start)
    table = {}
    print(f"TIAGo avoidance scenario, {args.duration:g} s, median of {args.repeats} (build and run timed apart)")
    print(f"{'world':24s} {'build [s]':>10s} {'run [s]':>9s} {'x real time':>12s} {'vs without far':>15s}")
    for name in worlds:
        run_s = statistics.median(runs[name])
        base = name.replace(" + 10,000 far", "")
        ratio = run_s / statistics.median(runs[base])
        table[name] = {"build_s": statistics.median(builds[name]), "run_s": run_s, "ratio": ratio}
        print(f"{name:24s} {table[name]['build_s']:10.2f} {run_s:9.2f} {args.duration / run_s:12.2f} {ratio:15.3f}")
    for base in ("empty", "cylinder"):
        dq = float(np.abs(logs[base + " + 10,000 far"]["q"] - logs[base]["q"]).max())
        table[base]["max_dq_with_far"] = dq
        print(f"{base}: largest |q difference| with the far obstacles {dq:.1e}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(table, f, indent=2)


if __name__ == "__main__":
    main()
