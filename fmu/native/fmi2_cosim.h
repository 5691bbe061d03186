/*
 * cpwalk native FMUs: the FMI 2.0 co-simulation adapter (fmi2_cosim.c) over the instance core
 * cpw_core.c. Every fmi2* function of the co-simulation interface checks its call against the
 * state rules of fmi2_states.h and maps it onto one core function; all semantics are the
 * core's (cpw_core.h).
 */
#ifndef CPW_FMI2_COSIM_H
#define CPW_FMI2_COSIM_H

#include "cpw_core.h"
#include "fmi2Functions.h"

#endif /* CPW_FMI2_COSIM_H */
