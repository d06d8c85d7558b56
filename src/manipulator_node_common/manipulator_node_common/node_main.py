"""main() for the nodes: init, spin, clean exit on Ctrl-C / SIGTERM, one-line reason on bad setup."""
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .parameters import ParameterError
from .robot_model import ModelUnavailable


def make_executor():
    """rclpy's EventsExecutor (a C++ event queue, far less overhead per callback than the wait-set
    executors) when this rclpy has it, else SingleThreadedExecutor. Only its spin_once is used:
    EventsExecutor.spin() runs no callbacks with the PyPI Jazzy wheels."""
    if os.environ.get('MANIPULATOR_EXECUTOR', 'events') == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def run(node_class, args=None):
    """Run ``node_class()`` until shutdown. A node may define ``on_shutdown()`` (e.g. a final zero
    command), which runs while the context is still valid. Exit code 0 on Ctrl-C/SIGTERM, 1 when
    the node cannot start (the reason is logged on one line)."""
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {'requested': False}

    def request_stop(signum, frame):
        stop['requested'] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    node = None
    code = 0
    try:
        try:
            node = node_class()
        except (ModelUnavailable, ParameterError) as e:
            rclpy.logging.get_logger(node_class.NODE_NAME).fatal(f'cannot start: {e}')
            return 1
        executor = make_executor()
        executor.add_node(node)
        errors = 0
        while not stop['requested'] and rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.05)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as e:  # a bug must not take the node down: log it and go on
                errors += 1
                if errors <= 10 or errors % 1000 == 0:
                    node.get_logger().error(f'callback failed ({errors} so far): {e!r}')
                if hasattr(node, 'on_callback_error'):
                    node.on_callback_error(e)
        if hasattr(node, 'on_shutdown'):
            node.on_shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None and hasattr(node, 'on_shutdown'):
            node.on_shutdown()
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


def main_for(node_class):
    def main(args=None):
        sys.exit(run(node_class, args))
    return main
