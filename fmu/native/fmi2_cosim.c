/*
 * cpwalk native FMUs: the FMI 2.0 co-simulation adapter (hand-written, thin): each fmi2*
 * function checks the state (fmi2_states.h) and calls the version-neutral core (cpw_core.c).
 * Messages follow fmu/_slave_common.py message for message.
 */
#include "fmi2_cosim.h"
#include "fmi2_states.h"

#include <stdio.h>
#include <string.h>

/* ====================================================================== host */

static void emit2(const cpw_instance *c, int status, const char *category, const char *text) {
    char safe[2 * CPW_MSG_LEN];
    size_t j = 0;
    const char *p;
    fmi2CallbackLogger logger = (fmi2CallbackLogger)c->host.logger;
    if (logger == NULL) return;
    /* the FMI 2.0 logger treats the message as a printf format: double every '%' */
    for (p = text; *p != '\0' && j + 2 < sizeof safe; ++p) {
        safe[j++] = *p;
        if (*p == '%') safe[j++] = '%';
    }
    safe[j] = '\0';
    logger(c->host.env, c->name != NULL ? c->name : "", (fmi2Status)status, category, safe);
}

/* Start of every fmi2 function taking an instance: the state machine (fmi2_states.h). */
#define BEGIN(comp, call)                                                                  \
    cpw_instance *c = (cpw_instance *)(comp);                                              \
    if (c == NULL) return fmi2Error;                                                       \
    if (!cpw_begin(c, cpw_call_masks[CPW_CALL_##call], cpw_call_names[CPW_CALL_##call],    \
                   NULL))                                                                  \
        return fmi2Error
#define END() return (fmi2Status)cpw_status(c)

/* ====================================================================== FMI: common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN(comp, SetDebugLogging);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn != fmi2False;
    END();
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    cpw_host host;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    memset(&host, 0, sizeof host);
    host.emit = emit2;
    host.alloc = functions->allocateMemory;
    host.release = functions->freeMemory;
    host.env = functions->componentEnvironment;
    host.logger = (void (*)(void))functions->logger;
    if (instanceName != NULL && instanceName[0] != '\0' && fmuType != fmi2CoSimulation) {
        cpw_host_error(&host, instanceName, "%s: fmi2Instantiate: this FMU supports "
                       "co-simulation only", CPW_MODEL_NAME);
        return NULL;
    }
    /* fmuResourceLocation: a file:// URI (decoded by the core, cpw_resources) */
    return cpw_instantiate(&host, "fmi2Instantiate", instanceName, fmuGUID,
                           loggingOn != fmi2False, fmuResourceLocation, 1);
}

void fmi2FreeInstance(fmi2Component comp) { cpw_free_instance((cpw_instance *)comp); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(comp, SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    cpw_setup(c, startTime, "setupExperiment");
    END();
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    BEGIN(comp, EnterInitializationMode);
    cpw_enter_initialization(c);
    END();
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    BEGIN(comp, ExitInitializationMode);
    cpw_exit_initialization(c);
    END();
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    BEGIN(comp, Terminate);
    cpw_terminate(c);
    END();
}

fmi2Status fmi2Reset(fmi2Component comp) {
    BEGIN(comp, Reset);
    cpw_reset(c);
    END();
}

/* ====================================================================== FMI: get / set */

/* the typed get/set: check (core), then copy with the FMI 2.0 C type */
#define GET2(call, TYPE, label, ctype, expr)                                               \
    fmi2Status fmi2##call(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,   \
                          ctype value[]) {                                                 \
        size_t k;                                                                          \
        BEGIN(comp, call);                                                                 \
        if (!cpw_check_arrays(c, "fmi2" #call, nvr, vr, value)) END();                     \
        cpw_before_get(c);                                                                 \
        if (!cpw_check_get(c, TYPE, -1, vr, nvr, label, -1)) {                             \
            for (k = 0; k < nvr; ++k) value[k] = 0;                                        \
            END();                                                                         \
        }                                                                                  \
        for (k = 0; k < nvr; ++k) value[k] = (expr);                                       \
        END();                                                                             \
    }
#define SET2(call, TYPE, label, ctype, expr)                                               \
    fmi2Status fmi2##call(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,   \
                          const ctype value[]) {                                           \
        size_t k;                                                                          \
        BEGIN(comp, call);                                                                 \
        if (!cpw_check_arrays(c, "fmi2" #call, nvr, vr, value)) END();                     \
        if (cpw_check_set(c, TYPE, -1, vr, nvr, label))                                    \
            for (k = 0; k < nvr; ++k) expr;                                                \
        END();                                                                             \
    }

GET2(GetReal, CPW_REAL, "Real", fmi2Real, c->r[vr[k]])
GET2(GetInteger, CPW_INTEGER, "Integer", fmi2Integer, c->i[vr[k]])
GET2(GetBoolean, CPW_BOOLEAN, "Boolean", fmi2Boolean, c->i[vr[k]] ? fmi2True : fmi2False)
SET2(SetReal, CPW_REAL, "Real", fmi2Real, c->r[vr[k]] = value[k])
SET2(SetInteger, CPW_INTEGER, "Integer", fmi2Integer, c->i[vr[k]] = value[k])
SET2(SetBoolean, CPW_BOOLEAN, "Boolean", fmi2Boolean, c->i[vr[k]] = value[k] != fmi2False)

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    size_t k;
    BEGIN(comp, GetString);
    if (!cpw_check_arrays(c, "fmi2GetString", nvr, vr, value)) END();
    if (!cpw_check_get(c, CPW_STRING, -1, vr, nvr, "String", -1)) {
        for (k = 0; k < nvr; ++k) value[k] = "";
        END();
    }
    for (k = 0; k < nvr; ++k) value[k] = cpw_string(c, (int)vr[k]);
    END();
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    BEGIN(comp, SetString);
    if (!cpw_check_arrays(c, "fmi2SetString", nvr, vr, value)) END();
    cpw_set_strings(c, vr, nvr, value, "String");
    END();
}

/* ====================================================================== FMI: FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN(comp, GetFMUstate);
    cpw_state_get(c, FMUstate, "getFMUstate");
    END();
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    BEGIN(comp, SetFMUstate);
    cpw_state_set(c, FMUstate, "setFMUstate");
    END();
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN(comp, FreeFMUstate);
    cpw_state_free(c, FMUstate);
    END();
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN(comp, SerializedFMUstateSize);
    cpw_state_size(c, FMUstate, size, "serializedFMUstateSize");
    END();
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    BEGIN(comp, SerializeFMUstate);
    cpw_state_serialize(c, FMUstate, (unsigned char *)serializedState, size,
                        "serializeFMUstate");
    END();
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    BEGIN(comp, DeSerializeFMUstate);
    cpw_state_deserialize(c, (const unsigned char *)serializedState, size, FMUstate,
                          "deSerializeFMUstate");
    END();
}

/* ====================================================================== FMI: not provided */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp,
                                        const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    BEGIN(comp, GetDirectionalDerivative);
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown;
    (void)dvUnknown;
    cpw_log_error(c, "%s: directional derivatives are not provided", CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    BEGIN(comp, SetRealInputDerivatives);
    (void)vr, (void)nvr, (void)order, (void)value;
    cpw_log_error(c, "%s: input derivatives are not supported (canInterpolateInputs=false)",
                  CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    BEGIN(comp, GetRealOutputDerivatives);
    (void)vr, (void)nvr, (void)order, (void)value;
    cpw_log_error(c, "%s: output derivatives are not provided (maxOutputDerivativeOrder=0)",
                  CPW_MODEL_NAME);
    END();
}

/* ====================================================================== FMI: stepping */

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN(comp, DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    cpw_do_step(c, currentCommunicationPoint, communicationStepSize, "fmi2DoStep");
    END();
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    BEGIN(comp, CancelStep);
    cpw_log_error(c, "%s: fmi2CancelStep: doStep always completes synchronously", CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN(comp, GetStatus);
    (void)s;
    if (value != NULL) *value = fmi2OK;
    cpw_log_error(c, "%s: fmi2GetStatus: doStep is synchronous, no status to query",
                  CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(comp, GetRealStatus);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = c->time;
        END();
    }
    cpw_log_error(c, "%s: fmi2GetRealStatus: only fmi2LastSuccessfulTime is provided",
                  CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN(comp, GetIntegerStatus);
    (void)s;
    (void)value;
    cpw_log_error(c, "%s: fmi2GetIntegerStatus: no integer status", CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN(comp, GetBooleanStatus);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the slave never asks to terminate */
        END();
    }
    cpw_log_error(c, "%s: fmi2GetBooleanStatus: only fmi2Terminated is provided",
                  CPW_MODEL_NAME);
    END();
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    BEGIN(comp, GetStringStatus);
    (void)s;
    if (value != NULL) *value = "";
    cpw_log_error(c, "%s: fmi2GetStringStatus: no string status", CPW_MODEL_NAME);
    END();
}
