/*
 * cpwalk: the FMI 2.0 co-simulation state machine and the communication-step checks, the ONE
 * definition shared by both kinds of cpwalk FMU: the native FMI layer (fmi2_cosim.c) and the
 * status shim around pythonfmu (fmu/csrc/status_shim.c). Header-only (static functions), C99.
 *
 * States (FMI 2.0 standard, section 4.2.4, co-simulation; cpwalk has no asynchronous steps,
 * so stepInProgress/stepCanceled never occur, and a refused doStep leaves the slave in
 * stepComplete with its outputs unchanged):
 *
 *   Instantiated --enterInitializationMode--> InitializationMode
 *   InitializationMode --exitInitializationMode OK--> StepComplete
 *   InitializationMode --exitInitializationMode fmi2Error--> Error (parameters invalid)
 *   any state but Terminated --terminate--> Terminated
 *   any state --reset--> Instantiated               any state --setFMUstate--> saved state
 *
 * Every call made in a state that does not allow it returns fmi2Error with a logged message
 * naming the call and the state, and changes nothing. A call refused for a bad argument also
 * changes nothing (never fmi2Fatal). The masks follow the standard's table (and the Modelica
 * Reference FMUs), with two leniencies: fmi2Terminate is accepted in every state but
 * Terminated (an importer may terminate every instance of a system after one failed, also
 * those that never stepped; terminating twice is still refused), and fmi2Get* in
 * Instantiated (it returns the start values; the cpwalk master reads the controller's start
 * outputs while it initializes the plants).
 *
 * Communication step (cpw_check_step): the step size must be finite, > 0 and at most the
 * model's maximum step; the communication point must be finite and equal the FMU's time
 * within CPW_TIME_RTOL * step size (plus 4 ulp of the time for round-off), i.e. a tolerance
 * tied to the step size, not to the absolute time.
 */
#ifndef CPW_FMI2_STATES_H
#define CPW_FMI2_STATES_H

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* states (bit masks) */
#define CPW_ST_INSTANTIATED 1u
#define CPW_ST_INIT_MODE 2u
#define CPW_ST_STEP_COMPLETE 4u
#define CPW_ST_TERMINATED 8u
#define CPW_ST_ERROR 16u
#define CPW_ST_ANY 31u

/* relative tolerance on the communication point, as a fraction of the step size [-] */
#define CPW_TIME_RTOL 1e-6

/* the calls that depend on the state, with the states that allow them */
#define CPW_CALLS(X)                                                                        \
    X(SetDebugLogging, CPW_ST_ANY)                                                          \
    X(FreeInstance, CPW_ST_ANY)                                                             \
    X(SetupExperiment, CPW_ST_INSTANTIATED)                                                 \
    X(EnterInitializationMode, CPW_ST_INSTANTIATED)                                         \
    X(ExitInitializationMode, CPW_ST_INIT_MODE)                                             \
    X(Terminate, CPW_ST_ANY & ~CPW_ST_TERMINATED)                                           \
    X(Reset, CPW_ST_ANY)                                                                    \
    X(GetReal, CPW_ST_ANY) \
    X(GetInteger, CPW_ST_ANY) \
    X(GetBoolean, CPW_ST_ANY) \
    X(GetString, CPW_ST_ANY) \
    X(SetReal, CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE)               \
    X(SetInteger, CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE)            \
    X(SetBoolean, CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE)            \
    X(SetString, CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE)             \
    X(GetFMUstate, CPW_ST_ANY)                                                              \
    X(SetFMUstate, CPW_ST_ANY)                                                              \
    X(FreeFMUstate, CPW_ST_ANY)                                                             \
    X(SerializedFMUstateSize, CPW_ST_ANY)                                                   \
    X(SerializeFMUstate, CPW_ST_ANY)                                                        \
    X(DeSerializeFMUstate, CPW_ST_ANY)                                                      \
    X(GetDirectionalDerivative,                                                             \
      CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)           \
    X(SetRealInputDerivatives, CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE) \
    X(GetRealOutputDerivatives, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)    \
    X(DoStep, CPW_ST_STEP_COMPLETE)                                                         \
    X(CancelStep, 0u)                                                                       \
    X(GetStatus, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)                   \
    X(GetRealStatus, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)               \
    X(GetIntegerStatus, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)            \
    X(GetBooleanStatus, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)            \
    X(GetStringStatus, CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)

typedef enum {
#define CPW_CALL_ENUM(name, mask) CPW_CALL_##name,
    CPW_CALLS(CPW_CALL_ENUM)
#undef CPW_CALL_ENUM
        CPW_N_CALLS
} cpw_call;

static const unsigned cpw_call_masks[CPW_N_CALLS] = {
#define CPW_CALL_MASK(name, mask) (mask),
    CPW_CALLS(CPW_CALL_MASK)
#undef CPW_CALL_MASK
};

static const char *const cpw_call_names[CPW_N_CALLS] = {
#define CPW_CALL_NAME(name, mask) "fmi2" #name,
    CPW_CALLS(CPW_CALL_NAME)
#undef CPW_CALL_NAME
};

static inline const char *cpw_state_name(unsigned state) {
    switch (state) {
    case CPW_ST_INSTANTIATED: return "Instantiated";
    case CPW_ST_INIT_MODE: return "InitializationMode";
    case CPW_ST_STEP_COMPLETE: return "StepComplete";
    case CPW_ST_TERMINATED: return "Terminated";
    case CPW_ST_ERROR: return "Error";
    default: return "unknown";
    }
}

/* 1 if `call` is allowed in `state`; else 0 with the message in msg ("<model>: fmi2DoStep is
 * not allowed in state Terminated (allowed in: StepComplete); call refused"). */
static inline int cpw_call_allowed(cpw_call call, unsigned state, const char *model, char *msg,
                            size_t n) {
    unsigned mask = cpw_call_masks[call], bit;
    size_t len;
    int first = 1;
    if (mask & state) return 1;
    len = (size_t)snprintf(msg, n, "%s: %s is not allowed in state %s (allowed in: ", model,
                           cpw_call_names[call], cpw_state_name(state));
    for (bit = 1u; bit <= CPW_ST_ERROR && len < n; bit <<= 1) {
        if (!(mask & bit)) continue;
        len += (size_t)snprintf(msg + len, n - len, "%s%s", first ? "" : ", ",
                                cpw_state_name(bit));
        first = 0;
    }
    if (len < n) snprintf(msg + len, n - len, "%s); call refused", first ? "no state" : "");
    return 0;
}

/* Format a double with the fewest %g digits that read back exactly (2.001, not
 * 2.0009999999999999) into buf. */
static inline const char *cpw_g17(double x, char *buf, size_t n) {
    int prec;
    for (prec = 1; prec < 17; ++prec) {
        snprintf(buf, n, "%.*g", prec, x);
        if (strtod(buf, NULL) == x) return buf;
    }
    snprintf(buf, n, "%.17g", x);
    return buf;
}

/* Check one communication step: 0 if fine, else 1 with the message in msg.
 * fmu_time: the FMU's current time; t, h: the doStep arguments; max_step: the largest step
 * the model accepts [s] (INFINITY for none). */
static inline int cpw_check_step(const char *model, double fmu_time, double t, double h,
                          double max_step, char *msg, size_t n) {
    char a[40], b[40], d[40];
    double tol;
    if (!isfinite(h) || !(h > 0.0)) {
        snprintf(msg, n, "%s: fmi2DoStep: communicationStepSize must be finite and > 0 s, "
                 "got %s; step refused", model, cpw_g17(h, a, sizeof a));
        return 1;
    }
    if (h > max_step) {
        snprintf(msg, n, "%s: fmi2DoStep: communicationStepSize must be <= %s s (the model's "
                 "maximum step), got %s; step refused", model, cpw_g17(max_step, b, sizeof b),
                 cpw_g17(h, a, sizeof a));
        return 1;
    }
    if (!isfinite(t)) {
        snprintf(msg, n, "%s: fmi2DoStep: currentCommunicationPoint must be finite, got %s; "
                 "step refused", model, cpw_g17(t, a, sizeof a));
        return 1;
    }
    tol = CPW_TIME_RTOL * h + 4.0 * DBL_EPSILON * fabs(fmu_time);
    if (fabs(t - fmu_time) > tol) {
        snprintf(msg, n, "%s: fmi2DoStep: currentCommunicationPoint = %s s but the FMU is at "
                 "t = %s s (tolerance %s s = %g x step size); step refused", model,
                 cpw_g17(t, a, sizeof a), cpw_g17(fmu_time, b, sizeof b),
                 cpw_g17(tol, d, sizeof d), CPW_TIME_RTOL);
        return 1;
    }
    return 0;
}

/* CRC-32 (IEEE 802.3, reflected, as zlib.crc32) of n bytes, continuing from crc (start 0). */
static inline unsigned long cpw_crc32(unsigned long crc, const unsigned char *p, size_t n) {
    size_t i;
    int k;
    crc = ~crc & 0xffffffffUL;
    for (i = 0; i < n; ++i) {
        crc ^= p[i];
        for (k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320UL & (0UL - (crc & 1UL)));
    }
    return ~crc & 0xffffffffUL;
}

#endif /* CPW_FMI2_STATES_H */
