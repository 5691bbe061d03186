"""fmu: the FMI boundary of cpwalk (pythonfmu slaves, FMU build, co-simulation master)."""
