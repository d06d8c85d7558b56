"""Start-up shared by the bag tools' command lines."""
import signal

import rclpy

from .dds import confine_dds


def start_node(name, ros_args, confine=False):
    """(node, stop): rclpy initialised without its own signal handlers, a node called ``name``,
    and ``stop['now']`` set by SIGINT / SIGTERM so the caller's loop can finish cleanly (close a
    file, report counts) instead of being interrupted."""
    if confine:
        confine_dds()
    rclpy.init(args=ros_args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {'now': False}
    signal.signal(signal.SIGINT, lambda *a: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *a: stop.update(now=True))
    return rclpy.create_node(name), stop
