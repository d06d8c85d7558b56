"""Suite-wide test set-up: every process the tests start talks DDS over shared memory only.

This runs before any test module imports rclpy, so the test process and every node it spawns
(children inherit os.environ) use the suite's Fast DDS profile and a ROS_DOMAIN_ID of this run.
"""
import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
DDS_PROFILE = ROOT / 'dds' / 'fastdds_shm_only.xml'

os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(DDS_PROFILE)
os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
