"""The lab roles as pure step functions: the computational and physical substructures, the actuator and
its PI controller, sensors, delay compensation, and the FMU-backed roles. No zenoh here."""
