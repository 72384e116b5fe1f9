"""Lab-role processes (computational, actuator/controller, physical, coordinator). Not built yet."""
