"""wrench_node: end-effector wrenches to joint torques through J^T (Craig sec. 5.9), and back."""
