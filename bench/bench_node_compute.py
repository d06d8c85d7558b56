#!/usr/bin/env python3
"""ik_rate_node's own compute time over every period of a long run (its /diagnostics summarise
one second): the node runs in this process at ``--rate`` Hz on a shipped robot, joint states
come at the same rate from test/sweep_joint_states.py (every joint sweeping its range) and
twists at 100 Hz from a second process, for ``--seconds``; the compute time of each period (the
node's own measure: timer callback start to the command handed to rclpy) is collected and its
percentiles printed, without the first 2 s.

``--statements`` also times each top-level statement of the tick (IkRateNode._tick and
_publish) and of the pipeline's step (MotionPipeline.step and _twist_period) and prints their
medians: what a period costs where, with the caches as the running node has them (each timer
adds about 0.3 µs to its statement).

    source scripts/ros_env.sh && python bench/bench_node_compute.py [--seconds 20] \\
        [--statements] [-p check_collisions:=false ...]

DDS is confined to shared memory.
"""

import argparse
import ast
import collections
import inspect
import pathlib
import subprocess
import sys
import textwrap
import time

import numpy as np

from manipulator_testing.dds import confine_dds

confine_dds()

import rclpy  # noqa: E402

from ik_rate_node.node import IkRateNode  # noqa: E402
from manipulator_kinematics.servo.pipeline import MotionPipeline  # noqa: E402
from manipulator_node_common.node_main import make_executor  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROBOTS = ROOT / 'src' / 'manipulator_kinematics' / 'manipulator_kinematics' / 'robots'
WARM_UP_PERIODS = 2000
TWIST_PUBLISHER = """
import sys, time, rclpy
from geometry_msgs.msg import TwistStamped
rclpy.init()
node = rclpy.create_node('bench_twist')
pub = node.create_publisher(TwistStamped, '/ik_rate_node/twist_cmd', 10)
msg = TwistStamped()
msg.twist.linear.x = 0.02
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    msg.header.stamp = node.get_clock().now().to_msg()
    pub.publish(msg)
    time.sleep(0.01)
"""


def time_statements(cls, name, records):
    """Replace ``cls.name`` by a copy whose top-level statements each append their duration
    (ns) to ``records[(qualified name, line, source)]`` (a statement that returns is timed
    only when it does not)."""
    function = getattr(cls, name)
    source = textwrap.dedent(inspect.getsource(function))
    lines = source.splitlines()
    tree = ast.parse(source)
    definition = tree.body[0]
    definition.decorator_list = []
    body = []
    for statement in definition.body:
        if isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant):
            continue  # the docstring
        key = (f'{cls.__name__}.{name}', statement.lineno, lines[statement.lineno - 1].strip())
        before = ast.parse('_t0 = _clock()').body[0]
        after = ast.parse(f'_records[{key!r}].append(_clock() - _t0)').body[0]
        if isinstance(statement, ast.Return) and statement.value is not None:
            value = ast.Assign(targets=[ast.Name('_value', ast.Store())], value=statement.value)
            body += [before, value, after, ast.Return(ast.Name('_value', ast.Load()))]
        else:
            body += [before, statement, after]
    definition.body = body
    ast.fix_missing_locations(tree)
    namespace = dict(inspect.getmodule(function).__dict__)
    namespace.update(_clock=time.perf_counter_ns, _records=records)
    exec(compile(tree, f'<timed {cls.__name__}.{name}>', 'exec'), namespace)
    setattr(cls, name, namespace[definition.name])


def main():
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument('--robot', default='ur5e', help='a shipped robot')
    ap.add_argument('--rate', type=float, default=1000.0, help='control and joint-state rate (Hz)')
    ap.add_argument('--seconds', type=float, default=20.0, help='how long to run (s)')
    ap.add_argument('--statements', action='store_true', help='time every statement too')
    ap.add_argument('-p', action='append', default=[], help='a node parameter, name:=value')
    args = ap.parse_args()
    urdf = str(ROBOTS / f'{args.robot}.urdf')
    params = [f'urdf_path:={urdf}', f'rate:={args.rate}', 'check_collisions:=false', *args.p]
    rclpy.init(args=['--ros-args', *[x for p in params for x in ('-p', p)]])
    records = collections.defaultdict(list)
    if args.statements:
        for cls, name in (
            (IkRateNode, '_tick'),
            (IkRateNode, '_publish'),
            (MotionPipeline, 'step'),
            (MotionPipeline, '_twist_period'),
        ):
            time_statements(cls, name, records)
    node = IkRateNode()
    durations, cpu_times = [], []
    record = node.compute_time.record

    def collect(start_ns, end_ns, cpu_ns=-1):
        durations.append(end_ns - start_ns)
        cpu_times.append(cpu_ns)
        record(start_ns, end_ns, cpu_ns)

    node.compute_time.record = collect
    executor = make_executor()
    executor.add_node(node)
    helpers = [
        subprocess.Popen(
            [sys.executable, str(ROOT / 'test' / 'sweep_joint_states.py'), '--urdf', urdf]
            + ['--rate', str(args.rate), '--seconds', str(args.seconds + 5)]
        ),
        subprocess.Popen([sys.executable, '-c', TWIST_PUBLISHER, str(args.seconds + 5)]),
    ]
    try:
        end = time.monotonic() + args.seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        for helper in helpers:
            helper.kill()
    wall = np.array(durations[WARM_UP_PERIODS:]) / 1e3
    cpu = np.array(cpu_times[WARM_UP_PERIODS:]) / 1e3
    if not wall.size:
        print('bench_node_compute: no periods measured (no joint states?)', file=sys.stderr)
        return 1
    p50, p90, p99 = np.percentile(wall, (50, 90, 99))
    print(
        f'ik_rate_node ({args.robot}, {args.rate:g} Hz, {" ".join(args.p) or "collision off"}): '
        f'{wall.size} periods, compute time p50 {p50:.1f} µs, p90 {p90:.1f} µs, '
        f'p99 {p99:.1f} µs, max {wall.max():.1f} µs, CPU time p50 '
        f'{np.percentile(cpu, 50):.1f} µs, periods over {1e6 / args.rate:.0f} µs: '
        f'{int((wall > 1e6 / args.rate).sum())}; {node.pipeline.backend}'
    )
    if args.statements:
        print('| function | line | statement | runs | p50 (µs) |\n|---|---|---|---|---|')
        for (where, line, text), values in sorted(records.items()):
            if len(values) > WARM_UP_PERIODS:
                d = np.array(values[WARM_UP_PERIODS:]) / 1e3
                text = text.replace('|', '\\|')[:70]
                print(f'| {where} | {line} | `{text}` | {d.size} | {np.median(d):.2f} |')
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
