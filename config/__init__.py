"""The run configuration, below everything that runs.

hybridlab.config.run          RunConfig: one run's system, excitation, time step, tolerances, lab
hybridlab.config.plan         the roles and the stage order of each split (RS, HS1-HS3)
hybridlab.config.lab          the lab's actuators and sensors per channel (`--lab`)
hybridlab.config.fmu_mapping  how an FMU's variables map onto an interface (`--specimen-fmu`, ...)
"""
