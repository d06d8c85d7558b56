#!/usr/bin/env python3
"""Compile ik_rate_node's control period ahead: the loops of manipulator_kinematics.kernels.loops
and each shipped robot's numba-compiled Jacobian and twist period, into numba's on-disk cache
(make build runs it), so that the first node start after a build loads machine code instead of
compiling it.

    source scripts/ros_env.sh && python scripts/warm_kernels.py [--robots ur5e,panda,...]

Without numba (or with MANIPULATOR_KINEMATICS_COMPILED=0) it says so and does nothing: the
control period then runs in Python.
"""

import argparse
import time

from manipulator_kinematics import robots
from manipulator_kinematics.kernels import ChainKernels, loops
from manipulator_kinematics.kernels.compiled import kernel_cache_dir


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument(
        '--robots', default=','.join(robots.SHIPPED), help='comma-separated shipped robots'
    )
    args = ap.parse_args()
    start = time.perf_counter()
    if loops.compiled() is None:
        print(f'warm_kernels: nothing to compile, the control period runs in {loops.backend()}')
        return 0
    done = []
    for name in args.robots.split(','):
        kernels = ChainKernels(robots.load(name))
        if kernels.compiled_jacobian() is None:
            print(f'warm_kernels: the Jacobian of {name} could not be compiled (Python runs)')
        elif kernels.compiled_twist_period() is None:
            print(f'warm_kernels: the twist period of {name} could not be compiled')
        else:
            done.append(name)
    print(
        'warm_kernels: the loops, the Jacobians and the twist periods of '
        f'{", ".join(done) or "no robot"} '
        f'{loops.backend()} in {time.perf_counter() - start:.1f} s (cache: {kernel_cache_dir()})'
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
