"""The patient in the cuffs: the interaction torque models."""
