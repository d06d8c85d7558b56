#!/usr/bin/env python3
"""Node latency: JointState in -> ~/jacobian out, jacobian_node beside a bare relay node (same
executor, QoS and message sizes) measured in the same run, at ``--rate`` Hz.

    source scripts/ros_env.sh && python bench/bench_node_latency.py [--rate 1000 --seconds 10]

Latency is measured in the driver process: the i-th ~/jacobian received answers the i-th joint
state sent (counts are checked). Also the CPU% of each node process and the highest rate (of
those tried) each sustains without drops. DDS is confined to shared memory.
"""
import argparse
import os
import pathlib
import sys
import time

import numpy as np

from manipulator_bag_tools.dds import confine_dds

confine_dds()

import rclpy  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from manipulator_bag_tools.launching import NodeProcess  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
URDF = str(ROOT / 'src' / 'manipulator_kinematics' / 'manipulator_kinematics' / 'robots' / 'panda.urdf')
NAMES = [f'panda_joint{i}' for i in range(1, 8)]


def cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def measure(driver, proc, ns, rate, seconds):
    qos = QoSProfile(depth=10000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    recv = []
    sub = driver.create_subscription(Float64MultiArray, f'{ns}/jacobian', lambda m: recv.append(time.perf_counter_ns()), qos)
    pub = driver.create_publisher(JointState, '/joint_states', qos)
    end = time.monotonic() + 20
    while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) and time.monotonic() < end:
        rclpy.spin_once(driver, timeout_sec=0.05)
    # warm up
    for _ in range(200):
        pub.publish(JointState(name=NAMES, position=[0.1] * 7))
        rclpy.spin_once(driver, timeout_sec=0.001)
    t_stop = time.monotonic() + 1.0
    while time.monotonic() < t_stop:
        rclpy.spin_once(driver, timeout_sec=0.01)
    recv.clear()
    sent = []
    n = int(rate * seconds)
    period = 1.0 / rate
    cpu0, wall0 = cpu_seconds(proc.proc.pid), time.monotonic()
    t0 = time.perf_counter()
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6])
    for k in range(n):
        due = t0 + k * period
        while True:
            now = time.perf_counter()
            if now >= due:
                break
            rclpy.spin_once(driver, timeout_sec=0)
            if due - time.perf_counter() > 0.0003:
                time.sleep(0.0001)
        msg = JointState(name=NAMES, position=(q + 0.01 * np.sin(k * 0.01)).tolist())
        sent.append(time.perf_counter_ns())
        pub.publish(msg)
    t_stop = time.monotonic() + 2.0
    while time.monotonic() < t_stop and len(recv) < n:
        rclpy.spin_once(driver, timeout_sec=0.01)
    cpu = (cpu_seconds(proc.proc.pid) - cpu0) / (time.monotonic() - wall0) * 100
    driver.destroy_subscription(sub)
    driver.destroy_publisher(pub)
    m = min(len(recv), n)
    lat = (np.array(recv[:m]) - np.array(sent[:m])) / 1e3
    return {'sent': n, 'received': len(recv), 'p50': np.percentile(lat, 50), 'p90': np.percentile(lat, 90),
            'p99': np.percentile(lat, 99), 'cpu': cpu}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rate', type=float, default=1000.0)
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--sweep', type=float, nargs='*', default=[1000.0, 2000.0, 3000.0])
    args = ap.parse_args()
    rclpy.init()
    driver = rclpy.create_node(f'latency_driver_{os.getpid()}')
    rows = {}
    subjects = {'relay': (lambda: NodeProcess('relay', command=[sys.executable, str(ROOT / 'bench' / 'relay_node.py')]),
                          '/relay_node'),
                'jacobian_node': (lambda: NodeProcess('jacobian_node', params={'urdf_path': URDF,
                                                                               'publish_ellipsoids': False}),
                                  '/jacobian_node')}
    sustained = {}
    try:
        for name, (start, ns) in subjects.items():
            proc = start()
            proc.check_dds_confinement()
            try:
                rows[name] = measure(driver, proc, ns, args.rate, args.seconds)
                best = 0.0
                for rate in args.sweep:
                    r = measure(driver, proc, ns, rate, 3.0)
                    if r['received'] >= r['sent']:
                        best = rate
                sustained[name] = best
            finally:
                proc.stop()
    finally:
        driver.destroy_node()
        rclpy.shutdown()
    print(f'# {args.rate:.0f} Hz for {args.seconds:.0f} s, Panda (7-DOF), shared-memory DDS, EventsExecutor')
    tried = ', '.join(f'{r:.0f}' for r in args.sweep)
    print(f'| node | received / sent | p50 (µs) | p90 (µs) | p99 (µs) | CPU % | highest rate without drops (of {tried}) |')
    print('|---|---|---|---|---|---|---|')
    for name, r in rows.items():
        print(f"| {name} | {r['received']} / {r['sent']} | {r['p50']:.0f} | {r['p90']:.0f} | {r['p99']:.0f} | "
              f"{r['cpu']:.0f} | {sustained[name]:.0f} Hz |")
    base, ours = rows['relay'], rows['jacobian_node']
    print(f"\nadded p50 latency: {ours['p50'] - base['p50']:.0f} µs = {(ours['p50'] - base['p50']) / base['p50'] * 100:.0f}% "
          f"of the relay's p50 ({base['p50']:.0f} µs); aim <= 10%")
    return 0


if __name__ == '__main__':
    sys.exit(main())
