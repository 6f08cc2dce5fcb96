"""Actuator and sensor placement (thesis ch. 6 and 7.4), solved exactly."""
