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


def main(argv=None) -> int:
    from . import closed_loop, fleet
    print(f"machine: {machine()}")
    rows = closed_loop.run()
    width = max(len(r[0]) for r in rows)
    for what, value, unit, target in rows:
        print(f"{what:<{width}}  {value:>12,.0f} {unit:<8} target {target}")
    # fleet scaling (benchmarks/fleet.py): steps/s and cost per vehicle-step for 7 … 200 vehicles
    rows = fleet.run()
    width = max(len(r[0]) for r in rows)
    for what, value, unit, note in rows:
        print(f"{what:<{width}}  {value:>12,.0f} {unit:<8} {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
