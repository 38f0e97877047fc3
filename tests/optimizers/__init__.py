"""Tests of swarmpc.optimizers."""
