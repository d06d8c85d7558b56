"""rclpy glue shared by the three nodes; all math lives in manipulator_kinematics."""
