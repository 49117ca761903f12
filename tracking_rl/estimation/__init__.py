"""State estimation for the tracked ground target (batched linear Kalman filters)."""
