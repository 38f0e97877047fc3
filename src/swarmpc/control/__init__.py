"""One UAV's controller: messages and relay, the local MPC problem, trigger conditions and rules,
the agent.
"""
