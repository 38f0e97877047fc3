"""Plants: what the simulator flies (the controller's own model, or a JSBSim aircraft), the wind
that blows on them and the sensors the controller measures them with."""
