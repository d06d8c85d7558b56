"""jacobian_node: the live Jacobian and what people read off it, for every joint state."""
