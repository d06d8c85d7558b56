#!/usr/bin/env python3
"""make demo: the core library on a shipped arm, printed (no ROS needed for this part)."""
import math
import time

import numpy as np

import manipulator_kinematics as mk
from manipulator_kinematics import robots


def main():
    chain = robots.load('panda')
    print(f'{chain}')
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    poses = mk.forward_kinematics(chain, q)
    J = mk.jacobian_base(chain, q)
    report = mk.singularity_report(J)
    np.set_printoptions(precision=4, suppress=True, linewidth=120)
    print('q =', q)
    print('tip position in base_link (m):', poses.tip[:3, 3])
    print('Jacobian, base_link axes at the flange (rows vx vy vz wx wy wz):')
    print(J)
    print('singular values:', report.singular_values)
    print(f'manipulability w = {report.manipulability:.5g}, condition number = '
          f'{report.condition_number:.5g}, rank = {report.rank}')
    # Sweep joint 4 towards the stretched-out (elbow) singularity and watch w fall.
    print('joint 4 sweep towards the stretched elbow:')
    for q4 in np.linspace(-2.0, -0.07, 6):
        q[3] = q4
        r = mk.singularity_report(mk.jacobian_base(chain, q))
        print(f'  q4 = {q4:+.3f} rad  w = {r.manipulability:.5f}  cond = {r.condition_number:9.2f}')
    Q = np.random.default_rng(0).uniform(-1, 1, (100000, 7))
    t = time.perf_counter()
    w = mk.manipulability_batch(mk.jacobian_batch(chain, Q))
    dt = time.perf_counter() - t
    print(f'batch: 100000 random configurations in {dt:.2f} s; min w = {w.min():.3g}, '
          f'median w = {np.median(w):.3g}')
    assert math.isfinite(w.min())


if __name__ == '__main__':
    main()
