"""Simulated execution of trajectories on the synthetic appliances, in MuJoCo."""
