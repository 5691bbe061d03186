/*
 * cpwalk native FMUs: the FMI 3.0 co-simulation adapter (fmi3_cosim.c) over the instance core
 * cpw_core.c, the same core as the FMI 2.0 adapter (fmi2_cosim.c); all semantics are the
 * core's (cpw_core.h).
 *
 * FMI 3.0 specifics:
 *  - Variables: Real -> Float64, Integer -> Int32, Boolean -> Boolean, String -> String, and
 *    the Integer parameters with a fixed set of values (cpw_variable.choice) -> Enumeration,
 *    read and set with fmi3GetInt64/fmi3SetInt64 (values outside the 32-bit range are refused
 *    at set time, the choices are checked when initialization ends, as in FMI 2.0). The
 *    value references are those of the FMI 2.0 FMU; the independent variable `time` has the
 *    value reference CPW_VR_TIME (= CPW_N_VARS) and reads the FMU's time.
 *  - Every scalar get/set needs nValues == nValueReferences (no arrays).
 *  - fmi3EnterInitializationMode takes the start time (FMI 2.0: fmi2SetupExperiment).
 *  - fmi3DoStep never returns early, never asks for event handling or termination, and
 *    reports the FMU's time as lastSuccessfulTime.
 *  - Co-simulation only, without event mode: fmi3InstantiateModelExchange and
 *    fmi3InstantiateScheduledExecution return NULL with a logged message, instantiating with
 *    eventModeUsed = true is refused, and every model-exchange, scheduled-execution, event
 *    mode, configuration mode, clock and interval call returns fmi3Error with a logged
 *    message (all are exported, as fmi3Functions.h declares them).
 *  - Memory: calloc/free (FMI 3.0 has no allocator callbacks).
 */
#ifndef CPW_FMI3_COSIM_H
#define CPW_FMI3_COSIM_H

#include "cpw_core.h"
#include "fmi3Functions.h"

/* value reference of the independent variable `time` */
#define CPW_VR_TIME CPW_N_VARS

#endif /* CPW_FMI3_COSIM_H */
