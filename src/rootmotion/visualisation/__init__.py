"""Pictures a person can check: learning curves, root trajectories, skeleton videos."""
