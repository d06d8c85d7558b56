#!/usr/bin/env python3
"""Run every benchmark (make bench). Not part of make test."""

import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
for script in (
    'bench_kinematics.py',
    'bench_scaling.py',
    'bench_node_latency.py',
    'bench_node_compute.py',
    'bench_ik_jitter.py',
    'bench_bag_report.py',
    'bench_qp_solvers.py',
    'bench_qp_limits.py',
    'bench_view_frames.py',
):
    if (HERE / script).exists():
        print(f'\n## {script}\n', flush=True)
        code = subprocess.call([sys.executable, str(HERE / script)])
        if code:
            sys.exit(code)
