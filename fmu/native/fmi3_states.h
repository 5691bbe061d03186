/*
 * cpwalk: the FMI 3.0 co-simulation calls on the state rules of fmi2_states.h (header-only).
 *
 * FMI 3.0 (section 4.3.1, co-simulation without event mode) has the states of FMI 2.0 under
 * other names: Instantiated, InitializationMode, StepMode (FMI 2.0: StepComplete), Terminated,
 * and the error state. cpwalk declares no structural parameters, no event mode, no clocks and
 * no early return, so ConfigurationMode, EventMode, IntermediateUpdateMode, the clock calls,
 * model exchange and scheduled execution are never reachable: fmi3_cosim.c refuses those calls
 * in every state with a message naming the missing capability (not in this table). Each FMI 3.0
 * call takes the rule (CPW_M_*) of the FMI 2.0 call it replaces, so a rule is written once:
 * fmi3EnterInitializationMode = fmi2SetupExperiment + fmi2EnterInitializationMode, the typed
 * get/set calls = fmi2Get/Set*, the FMU state calls = their FMI 2.0 namesakes.
 */
#ifndef CPW_FMI3_STATES_H
#define CPW_FMI3_STATES_H

#include "fmi2_states.h"

#define CPW_CALLS3(X)                                   \
    X(SetDebugLogging, CPW_M_ANY)                       \
    X(FreeInstance, CPW_M_ANY)                          \
    X(EnterInitializationMode, CPW_M_CONFIGURE)         \
    X(ExitInitializationMode, CPW_M_INIT)               \
    X(Terminate, CPW_M_TERMINATE)                       \
    X(Reset, CPW_M_ANY)                                 \
    X(GetFloat64, CPW_M_GET)                            \
    X(GetInt32, CPW_M_GET)                              \
    X(GetInt64, CPW_M_GET)                              \
    X(GetBoolean, CPW_M_GET)                            \
    X(GetString, CPW_M_GET)                             \
    X(GetOther, CPW_M_GET) /* types cpwalk has no variables of */ \
    X(SetFloat64, CPW_M_SET)                            \
    X(SetInt32, CPW_M_SET)                              \
    X(SetInt64, CPW_M_SET)                              \
    X(SetBoolean, CPW_M_SET)                            \
    X(SetString, CPW_M_SET)                             \
    X(SetOther, CPW_M_SET)                              \
    X(GetNumberOfVariableDependencies, CPW_M_GET)      \
    X(GetVariableDependencies, CPW_M_GET)               \
    X(GetFMUState, CPW_M_STATE)                         \
    X(SetFMUState, CPW_M_STATE)                         \
    X(FreeFMUState, CPW_M_STATE)                        \
    X(SerializedFMUStateSize, CPW_M_STATE)              \
    X(SerializeFMUState, CPW_M_STATE)                   \
    X(DeserializeFMUState, CPW_M_STATE)                 \
    X(GetDirectionalDerivative, CPW_M_DERIVATIVE)       \
    X(GetAdjointDerivative, CPW_M_DERIVATIVE)           \
    X(GetOutputDerivatives, CPW_M_AFTER_STEP)           \
    X(DoStep, CPW_M_STEP)                               \

typedef enum {
#define CPW_CALL3_ENUM(name, mask) CPW_CALL3_##name,
    CPW_CALLS3(CPW_CALL3_ENUM)
#undef CPW_CALL3_ENUM
        CPW_N_CALLS3
} cpw_call3;

static const unsigned cpw_call3_masks[CPW_N_CALLS3] = {
#define CPW_CALL3_MASK(name, mask) (mask),
    CPW_CALLS3(CPW_CALL3_MASK)
#undef CPW_CALL3_MASK
};

/* the FMI 3.0 names of the states, in the bit order of fmi2_states.h */
static const char *const cpw_state3_names[5] = {"Instantiated", "InitializationMode",
                                                "StepMode", "Terminated", "Error"};

#endif /* CPW_FMI3_STATES_H */
