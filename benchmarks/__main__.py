"""``python -m benchmarks``: print every benchmark figure, its target, and the machine it ran on."""
from __future__ import annotations

import os
import platform
import sys


def machine() -> str:
    import numba
    import numpy
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"numba {numba.__version__}")


def _print(rows, label="target"):
    width = max(len(r[0]) for r in rows)
    for what, value, unit, target in rows:
        fmt = f"{value:>12,.0f}" if abs(value) >= 100 else f"{value:>12.3g}"
        print(f"{what:<{width}}  {fmt} {unit:<11} {label} {target}".rstrip(), flush=True)


def main(argv=None) -> int:
    from . import animation, batch, closed_loop, fleet, latency, lidar
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at start", flush=True)
    _print(latency.run())
    _print(closed_loop.run())
    _print(batch.run())
    _print(animation.run())
    # fleet scaling (benchmarks/fleet.py): steps/s and cost per vehicle-step for 7 … 200 vehicles
    _print(fleet.run(), label="")
    # simulated lidar and point grouping, per sensor period (benchmarks/lidar.py)
    _print(lidar.run(), label="")
    try:
        import gymnasium  # noqa: F401  (the "gym" extra)
    except ImportError:
        print("gymnasium environments: skipped (pip install \".[gym]\")")
    else:
        from . import gym_env
        _print(gym_env.run())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
