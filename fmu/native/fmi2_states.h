/*
 * cpwalk: the FMI 2.0 co-simulation state machine and the communication-step checks, the ONE
 * definition shared by both kinds of cpwalk FMU: the native FMI layers (cpw_core.c with its FMI
 * 2.0 and FMI 3.0 adapters fmi2_cosim.c, fmi3_cosim.c; fmi3_states.h maps the FMI 3.0 calls
 * onto the rules below) and the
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

/* the rules: which states allow a kind of call (the FMI 2.0 table; fmi3_states.h maps the FMI
 * 3.0 calls onto the same rules, so a rule is written once for both versions) */
#define CPW_M_ANY CPW_ST_ANY
#define CPW_M_CONFIGURE CPW_ST_INSTANTIATED /* setupExperiment, enterInitializationMode */
#define CPW_M_INIT CPW_ST_INIT_MODE         /* exitInitializationMode */
#define CPW_M_TERMINATE (CPW_ST_ANY & ~CPW_ST_TERMINATED)
#define CPW_M_GET CPW_ST_ANY
#define CPW_M_SET (CPW_ST_INSTANTIATED | CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE)
#define CPW_M_STATE CPW_ST_ANY /* get/set/free/serialize FMU state */
#define CPW_M_DERIVATIVE \
    (CPW_ST_INIT_MODE | CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)
#define CPW_M_AFTER_STEP (CPW_ST_STEP_COMPLETE | CPW_ST_TERMINATED | CPW_ST_ERROR)
#define CPW_M_STEP CPW_ST_STEP_COMPLETE
#define CPW_M_NEVER 0u

/* the FMI 2.0 calls that depend on the state, with the states that allow them */
#define CPW_CALLS(X)                                                                        \
    X(SetDebugLogging, CPW_M_ANY)                                                           \
    X(FreeInstance, CPW_M_ANY)                                                              \
    X(SetupExperiment, CPW_M_CONFIGURE)                                                     \
    X(EnterInitializationMode, CPW_M_CONFIGURE)                                             \
    X(ExitInitializationMode, CPW_M_INIT)                                                   \
    X(Terminate, CPW_M_TERMINATE)                                                           \
    X(Reset, CPW_M_ANY)                                                                     \
    X(GetReal, CPW_M_GET)                                                                   \
    X(GetInteger, CPW_M_GET)                                                                \
    X(GetBoolean, CPW_M_GET)                                                                \
    X(GetString, CPW_M_GET)                                                                 \
    X(SetReal, CPW_M_SET)                                                                   \
    X(SetInteger, CPW_M_SET)                                                                \
    X(SetBoolean, CPW_M_SET)                                                                \
    X(SetString, CPW_M_SET)                                                                 \
    X(GetFMUstate, CPW_M_STATE)                                                             \
    X(SetFMUstate, CPW_M_STATE)                                                             \
    X(FreeFMUstate, CPW_M_STATE)                                                            \
    X(SerializedFMUstateSize, CPW_M_STATE)                                                  \
    X(SerializeFMUstate, CPW_M_STATE)                                                       \
    X(DeSerializeFMUstate, CPW_M_STATE)                                                     \
    X(GetDirectionalDerivative, CPW_M_DERIVATIVE)                                           \
    X(SetRealInputDerivatives, CPW_M_SET)                                                   \
    X(GetRealOutputDerivatives, CPW_M_AFTER_STEP)                                           \
    X(DoStep, CPW_M_STEP)                                                                   \
    X(CancelStep, CPW_M_NEVER)                                                              \
    X(GetStatus, CPW_M_AFTER_STEP)                                                          \
    X(GetRealStatus, CPW_M_AFTER_STEP)                                                      \
    X(GetIntegerStatus, CPW_M_AFTER_STEP)                                                   \
    X(GetBooleanStatus, CPW_M_AFTER_STEP)                                                   \
    X(GetStringStatus, CPW_M_AFTER_STEP)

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

/* 1 if a call allowed in the states `mask` may be made in `state`; else 0 with the message
 * in msg ("<model>: fmi2DoStep is not allowed in state Terminated (allowed in: StepComplete);
 * call refused"). `name`: the call's FMI name; `names`: the 5 state names in bit order (NULL:
 * the FMI 2.0 names of cpw_state_name). */
static inline int cpw_mask_allows(unsigned mask, const char *name, unsigned state,
                                  const char *model, const char *const *names, char *msg,
                                  size_t n) {
    unsigned bit, k;
    size_t len;
    int first = 1;
    const char *state_name = cpw_state_name(state);
    if (mask & state) return 1;
    if (names != NULL)
        for (k = 0; k < 5; ++k)
            if (state == 1u << k) state_name = names[k];
    len = (size_t)snprintf(msg, n, "%s: %s is not allowed in state %s (allowed in: ", model,
                           name, state_name);
    for (bit = 1u, k = 0; bit <= CPW_ST_ERROR && len < n; bit <<= 1, ++k) {
        if (!(mask & bit)) continue;
        len += (size_t)snprintf(msg + len, n - len, "%s%s", first ? "" : ", ",
                                names != NULL ? names[k] : cpw_state_name(bit));
        first = 0;
    }
    if (len < n) snprintf(msg + len, n - len, "%s); call refused", first ? "no state" : "");
    return 0;
}

/* 1 if the FMI 2.0 `call` is allowed in `state`; else 0 with the message in msg. */
static inline int cpw_call_allowed(cpw_call call, unsigned state, const char *model, char *msg,
                            size_t n) {
    return cpw_mask_allows(cpw_call_masks[call], cpw_call_names[call], state, model, NULL,
                           msg, n);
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
 * call: the FMI name of the step call (fmi2DoStep, fmi3DoStep); fmu_time: the FMU's current
 * time; t, h: the doStep arguments; max_step: the largest step the model accepts [s] (INFINITY
 * for none). */
static inline int cpw_check_step_of(const char *call, const char *model, double fmu_time,
                                    double t, double h, double max_step, char *msg,
                                    size_t n) {
    char a[40], b[40], d[40];
    double tol;
    if (!isfinite(h) || !(h > 0.0)) {
        snprintf(msg, n, "%s: %s: communicationStepSize must be finite and > 0 s, "
                 "got %s; step refused", model, call, cpw_g17(h, a, sizeof a));
        return 1;
    }
    if (h > max_step) {
        snprintf(msg, n, "%s: %s: communicationStepSize must be <= %s s (the model's "
                 "maximum step), got %s; step refused", model, call,
                 cpw_g17(max_step, b, sizeof b), cpw_g17(h, a, sizeof a));
        return 1;
    }
    if (!isfinite(t)) {
        snprintf(msg, n, "%s: %s: currentCommunicationPoint must be finite, got %s; "
                 "step refused", model, call, cpw_g17(t, a, sizeof a));
        return 1;
    }
    tol = CPW_TIME_RTOL * h + 4.0 * DBL_EPSILON * fabs(fmu_time);
    if (fabs(t - fmu_time) > tol) {
        snprintf(msg, n, "%s: %s: currentCommunicationPoint = %s s but the FMU is at "
                 "t = %s s (tolerance %s s = %g x step size); step refused", model, call,
                 cpw_g17(t, a, sizeof a), cpw_g17(fmu_time, b, sizeof b),
                 cpw_g17(tol, d, sizeof d), CPW_TIME_RTOL);
        return 1;
    }
    return 0;
}

/* cpw_check_step_of for fmi2DoStep. */
static inline int cpw_check_step(const char *model, double fmu_time, double t, double h,
                                 double max_step, char *msg, size_t n) {
    return cpw_check_step_of("fmi2DoStep", model, fmu_time, t, h, max_step, msg, n);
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
