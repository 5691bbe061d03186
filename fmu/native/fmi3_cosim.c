/*
 * cpwalk native FMUs: the FMI 3.0 co-simulation adapter (hand-written, thin): each fmi3*
 * function checks the state (fmi3_states.h: the FMI 3.0 calls on the rules of fmi2_states.h)
 * and calls the version-neutral core (cpw_core.c). See fmi3_cosim.h.
 */
#include "fmi3_cosim.h"
#include "fmi3_states.h"

#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* ====================================================================== host */

static void emit3(const cpw_instance *c, int status, const char *category, const char *text) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)c->host.logger;
    if (logger != NULL) logger(c->host.env, (fmi3Status)status, category, text);
}

static void *alloc3(size_t n, size_t size) { return calloc(n, size); }

static void release3(void *p) { free(p); }

static cpw_host host3(fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage) {
    cpw_host host;
    memset(&host, 0, sizeof host);
    host.emit = emit3;
    host.alloc = alloc3;
    host.release = release3;
    host.env = env;
    host.logger = (void (*)(void))logMessage;
    return host;
}

/* Start of every fmi3 function taking an instance: the state machine (fmi3_states.h); rule:
 * the entry of CPW_CALLS3, name: the function's name for messages. */
#define BEGIN3(inst, rule, name)                                                           \
    cpw_instance *c = (cpw_instance *)(inst);                                              \
    if (c == NULL) return fmi3Error;                                                       \
    if (!cpw_begin(c, cpw_call3_masks[CPW_CALL3_##rule], name, cpw_state3_names))          \
        return fmi3Error
#define BEGIN(inst, call) BEGIN3(inst, call, "fmi3" #call)
#define END() return (fmi3Status)cpw_status(c)

/* A call of a capability the FMU does not have: fmi3Error with a message, in every state. */
static fmi3Status unsupported(fmi3Instance inst, const char *call, const char *why) {
    cpw_instance *c = (cpw_instance *)inst;
    if (c == NULL) return fmi3Error;
    c->error_logged = 0;
    cpw_log_error(c, "%s: %s is not supported: %s; call refused", CPW_MODEL_NAME, call, why);
    return fmi3Error;
}

#define NO_ME "this FMU is a co-simulation FMU only (no <ModelExchange>)"
#define NO_SE "this FMU has no scheduled execution (no <ScheduledExecution>)"
#define NO_EVENTS "this FMU has no event mode (hasEventMode=false)"
#define NO_CLOCKS "this FMU has no clocks"

/* ====================================================================== FMI: common */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    BEGIN(instance, SetDebugLogging);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn ? 1 : 0;
    END();
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    cpw_host host = host3(instanceEnvironment, logMessage);
    (void)visible;
    (void)earlyReturnAllowed; /* allowed, never used: doStep always completes */
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; /* no intermediate update (providesIntermediateUpdate
                                           * is false): nothing is ever reported */
    (void)intermediateUpdate;
    if (instanceName != NULL && instanceName[0] != '\0' && eventModeUsed) {
        cpw_host_error(&host, instanceName, "%s: fmi3InstantiateCoSimulation: eventModeUsed = "
                       "true, but %s", CPW_MODEL_NAME, NO_EVENTS);
        return NULL;
    }
    /* resourcePath: a path (the core copies it, cpw_resources) */
    return (fmi3Instance)cpw_instantiate(&host, "fmi3InstantiateCoSimulation", instanceName,
                                         instantiationToken, loggingOn ? 1 : 0, resourcePath,
                                         0);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    cpw_host host = host3(instanceEnvironment, logMessage);
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    cpw_host_error(&host, instanceName, "%s: fmi3InstantiateModelExchange: %s",
                   CPW_MODEL_NAME, NO_ME);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    cpw_host host = host3(instanceEnvironment, logMessage);
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    cpw_host_error(&host, instanceName, "%s: fmi3InstantiateScheduledExecution: %s",
                   CPW_MODEL_NAME, NO_SE);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { cpw_free_instance((cpw_instance *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN(instance, EnterInitializationMode);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    cpw_setup(c, startTime, "enterInitializationMode");
    cpw_enter_initialization(c);
    END();
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    BEGIN(instance, ExitInitializationMode);
    cpw_exit_initialization(c);
    END();
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode", NO_EVENTS);
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    BEGIN(instance, Terminate);
    cpw_terminate(c);
    END();
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    BEGIN(instance, Reset);
    cpw_reset(c);
    END();
}

/* ====================================================================== FMI: get / set */

/* nValues must equal nValueReferences: every cpwalk variable is a scalar */
static int scalar_counts(cpw_instance *c, const char *call, size_t nvr, size_t nValues) {
    if (nvr == nValues) return 1;
    cpw_log_error(c, "%s: %s: nValues = %u but %u value references of scalar variables were "
                  "given (they must be equal); nothing was read or set", CPW_MODEL_NAME, call,
                  (unsigned)nValues, (unsigned)nvr);
    return 0;
}

/* the typed get/set: check (core), then copy with the FMI 3.0 C type. TYPE -1: no variable
 * of the type exists (only empty requests succeed). */
#define GET3(call, rule, TYPE, choice, label, ctype, time_vr, expr)                        \
    fmi3Status fmi3##call(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                          ctype values[], size_t nValues) {                                \
        size_t k;                                                                          \
        BEGIN3(instance, rule, "fmi3" #call);                                              \
        if (!cpw_check_arrays(c, "fmi3" #call, nvr, vr, values)) END();                    \
        if (!scalar_counts(c, "fmi3" #call, nvr, nValues)) END();                          \
        cpw_before_get(c);                                                                 \
        if (!cpw_check_get(c, TYPE, choice, vr, nvr, label, time_vr)) {                    \
            for (k = 0; k < nvr; ++k) values[k] = 0;                                       \
            END();                                                                         \
        }                                                                                  \
        for (k = 0; k < nvr; ++k) values[k] = (expr);                                      \
        END();                                                                             \
    }
#define SET3(call, rule, TYPE, choice, label, ctype, check, expr)                          \
    fmi3Status fmi3##call(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, \
                          const ctype values[], size_t nValues) {                          \
        size_t k;                                                                          \
        BEGIN3(instance, rule, "fmi3" #call);                                              \
        if (!cpw_check_arrays(c, "fmi3" #call, nvr, vr, values)) END();                    \
        if (!scalar_counts(c, "fmi3" #call, nvr, nValues)) END();                          \
        if (!cpw_check_set(c, TYPE, choice, vr, nvr, label)) END();                        \
        for (k = 0; k < nvr; ++k)                                                          \
            if (!(check)) END();                                                           \
        for (k = 0; k < nvr; ++k) expr;                                                    \
        END();                                                                             \
    }

static int int32_range(cpw_instance *c, unsigned vr, long long value) {
    if (value >= INT_MIN && value <= INT_MAX) return 1;
    cpw_log_error(c, "%s: setInt64 refused for '%s': %lld is not one of its values (outside "
                  "the 32-bit range); nothing was set", CPW_MODEL_NAME, cpw_variables[vr].name,
                  value);
    return 0;
}

GET3(GetFloat64, GetFloat64, CPW_REAL, -1, "Float64", fmi3Float64, CPW_VR_TIME,
     vr[k] == CPW_VR_TIME ? c->time : c->r[vr[k]])
GET3(GetInt32, GetInt32, CPW_INTEGER, 0, "Int32", fmi3Int32, -1, c->i[vr[k]])
GET3(GetInt64, GetInt64, CPW_INTEGER, 1, "Int64", fmi3Int64, -1, c->i[vr[k]])
GET3(GetBoolean, GetBoolean, CPW_BOOLEAN, -1, "Boolean", fmi3Boolean, -1, c->i[vr[k]] != 0)
GET3(GetFloat32, GetOther, -1, -1, "Float32", fmi3Float32, -1, 0)
GET3(GetInt8, GetOther, -1, -1, "Int8", fmi3Int8, -1, 0)
GET3(GetUInt8, GetOther, -1, -1, "UInt8", fmi3UInt8, -1, 0)
GET3(GetInt16, GetOther, -1, -1, "Int16", fmi3Int16, -1, 0)
GET3(GetUInt16, GetOther, -1, -1, "UInt16", fmi3UInt16, -1, 0)
GET3(GetUInt32, GetOther, -1, -1, "UInt32", fmi3UInt32, -1, 0)
GET3(GetUInt64, GetOther, -1, -1, "UInt64", fmi3UInt64, -1, 0)

SET3(SetFloat64, SetFloat64, CPW_REAL, -1, "Float64", fmi3Float64, 1, c->r[vr[k]] = values[k])
SET3(SetInt32, SetInt32, CPW_INTEGER, 0, "Int32", fmi3Int32, 1, c->i[vr[k]] = values[k])
SET3(SetInt64, SetInt64, CPW_INTEGER, 1, "Int64", fmi3Int64,
     int32_range(c, vr[k], (long long)values[k]), c->i[vr[k]] = (int)values[k])
SET3(SetBoolean, SetBoolean, CPW_BOOLEAN, -1, "Boolean", fmi3Boolean, 1,
     c->i[vr[k]] = values[k] ? 1 : 0)
SET3(SetFloat32, SetOther, -1, -1, "Float32", fmi3Float32, 1, (void)values[k])
SET3(SetInt8, SetOther, -1, -1, "Int8", fmi3Int8, 1, (void)values[k])
SET3(SetUInt8, SetOther, -1, -1, "UInt8", fmi3UInt8, 1, (void)values[k])
SET3(SetInt16, SetOther, -1, -1, "Int16", fmi3Int16, 1, (void)values[k])
SET3(SetUInt16, SetOther, -1, -1, "UInt16", fmi3UInt16, 1, (void)values[k])
SET3(SetUInt32, SetOther, -1, -1, "UInt32", fmi3UInt32, 1, (void)values[k])
SET3(SetUInt64, SetOther, -1, -1, "UInt64", fmi3UInt64, 1, (void)values[k])

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    size_t k;
    BEGIN(instance, GetString);
    if (!cpw_check_arrays(c, "fmi3GetString", nvr, vr, values)) END();
    if (!scalar_counts(c, "fmi3GetString", nvr, nValues)) END();
    if (!cpw_check_get(c, CPW_STRING, -1, vr, nvr, "String", -1)) {
        for (k = 0; k < nvr; ++k) values[k] = "";
        END();
    }
    for (k = 0; k < nvr; ++k) values[k] = cpw_string(c, (int)vr[k]);
    END();
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    BEGIN(instance, SetString);
    if (!cpw_check_arrays(c, "fmi3SetString", nvr, vr, values)) END();
    if (!scalar_counts(c, "fmi3SetString", nvr, nValues)) END();
    cpw_set_strings(c, vr, nvr, values, "String");
    END();
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    BEGIN3(instance, GetOther, "fmi3GetBinary");
    (void)valueSizes;
    if (!cpw_check_arrays(c, "fmi3GetBinary", nvr, vr, values)) END();
    if (scalar_counts(c, "fmi3GetBinary", nvr, nValues))
        (void)cpw_check_get(c, -1, -1, vr, nvr, "Binary", -1);
    END();
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    BEGIN3(instance, SetOther, "fmi3SetBinary");
    (void)valueSizes;
    if (!cpw_check_arrays(c, "fmi3SetBinary", nvr, vr, values)) END();
    if (scalar_counts(c, "fmi3SetBinary", nvr, nValues))
        (void)cpw_check_set(c, -1, -1, vr, nvr, "Binary");
    END();
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    return unsupported(instance, "fmi3GetClock", NO_CLOCKS);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    return unsupported(instance, "fmi3SetClock", NO_CLOCKS);
}

/* ====================================================================== dependencies */

/* Per-element dependency information is not provided (providesPerElementDependencies is
 * false in the modelDescription, the default): the dependencies are those of <ModelStructure>
 * (outputs: none on the inputs in Step Mode; initial unknowns: all). Both calls are refused. */
#define NO_DEPENDENCIES "this FMU does not provide per-element dependencies " \
    "(providesPerElementDependencies=false); read <ModelStructure>"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    if (nDependencies != NULL) *nDependencies = 0;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies", NO_DEPENDENCIES);
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies", NO_DEPENDENCIES);
}

/* ====================================================================== FMI: FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN(instance, GetFMUState);
    cpw_state_get(c, FMUState, "fmi3GetFMUState");
    END();
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    BEGIN(instance, SetFMUState);
    cpw_state_set(c, FMUState, "fmi3SetFMUState");
    END();
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN(instance, FreeFMUState);
    cpw_state_free(c, FMUState);
    END();
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    BEGIN(instance, SerializedFMUStateSize);
    cpw_state_size(c, FMUState, size, "fmi3SerializedFMUStateSize");
    END();
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    BEGIN(instance, SerializeFMUState);
    cpw_state_serialize(c, FMUState, serializedState, size, "fmi3SerializeFMUState");
    END();
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    BEGIN(instance, DeserializeFMUState);
    cpw_state_deserialize(c, serializedState, size, FMUState, "fmi3DeserializeFMUState");
    END();
}

/* ====================================================================== FMI: not provided */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    BEGIN(instance, GetDirectionalDerivative);
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    cpw_log_error(c, "%s: directional derivatives are not provided "
                  "(providesDirectionalDerivatives=false)", CPW_MODEL_NAME);
    END();
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    BEGIN(instance, GetAdjointDerivative);
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    cpw_log_error(c, "%s: adjoint derivatives are not provided "
                  "(providesAdjointDerivatives=false)", CPW_MODEL_NAME);
    END();
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    BEGIN(instance, GetOutputDerivatives);
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    cpw_log_error(c, "%s: output derivatives are not provided (maxOutputDerivativeOrder=0)",
                  CPW_MODEL_NAME);
    END();
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode",
                       "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode",
                       "this FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                               size_t nvr, fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                               size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", NO_EVENTS);
}

/* ---------------------------------------------------------------------- model exchange */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NO_ME);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", NO_ME);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime", NO_ME);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates", NO_ME);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NO_ME);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators", NO_ME);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates", NO_ME);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NO_ME);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NO_ME);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NO_ME);
}

/* ---------------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode", NO_EVENTS);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    BEGIN(instance, DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    cpw_do_step(c, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = c->time;
    END();
}

/* ---------------------------------------------------------------------- scheduled execution */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", NO_SE);
}
