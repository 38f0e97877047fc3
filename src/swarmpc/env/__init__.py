"""Learning environments on the closed loop: a PettingZoo ``ParallelEnv`` (one agent per UAV),
a Gymnasium single-agent wrapper and :class:`~swarmpc.env.parallel.DMPCPolicy`, swarmpc's own
controller as a policy (optional extra ``swarmpc[env]``)."""

from swarmpc.env.parallel import DMPCPolicy, SwarmParallelEnv
from swarmpc.env.single import SingleUAVEnv

__all__ = ["DMPCPolicy", "SingleUAVEnv", "SwarmParallelEnv"]
