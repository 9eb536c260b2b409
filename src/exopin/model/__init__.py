"""The robot: its model and joint roles, its scales, the perturbed true plant and its drives."""
