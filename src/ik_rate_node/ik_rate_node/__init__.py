"""ik_rate_node: resolved-rate control from twist commands to joint velocity commands."""
