"""The closed loop and what it records: one run or a batch, disturbances, logs, metrics."""
