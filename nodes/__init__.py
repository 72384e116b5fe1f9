"""Lab-role processes (computational, actuator/controller, physical, coordinator): see issue "distributed lockstep emulator". Not built yet."""
