"""Core models: UAV dynamics and rollout, references, formations and communication topologies."""
