"""The closed loop: building agents from a scenario and stepping them with synchronous exchange."""
