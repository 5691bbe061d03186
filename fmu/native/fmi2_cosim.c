/*
 * cpwalk native FMUs: the generic FMI 2.0 co-simulation layer (hand-written).
 * See fmi2_cosim.h for the semantics; they follow fmu/_slave_common.py message for message.
 */
#include "fmi2_cosim.h"
#include "fmi2_states.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const cpw_variable cpw_variables[CPW_N_VARS] = CPW_VARIABLE_TABLE;

#define CPW_SNAPSHOT_MAGIC 0x53575043u /* "CPWS" */
#define CPW_SNAPSHOT_VERSION 2u       /* 2: version, CRC-32 and ERROR phase added */

/* An FMU state (fmi2FMUstate): a flat, position-independent block (memcpy-serialisable),
 * followed by the model's blob (cpw_model_state_bytes). crc is the CRC-32 of the whole block
 * computed with crc = 0. */
typedef struct {
    unsigned int magic;
    unsigned int version;
    unsigned int bytes; /* total size including the model blob that follows */
    unsigned int crc;
    char model[64];
    char guid[64];
    int phase;
    int initialized;
    int failed;
    char failed_msg[CPW_MSG_LEN];
    double time;
    double start_time;
    double r[CPW_N_VARS];
    int i[CPW_N_VARS];
} cpw_snapshot;

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

/* ====================================================================== logging */

static void emit(cpw_instance *c, fmi2Status status, const char *category, const char *text) {
    char safe[2 * CPW_MSG_LEN];
    size_t j = 0;
    const char *p;
    if (c == NULL || c->cb.logger == NULL) return;
    /* the FMI logger treats the message as a printf format: double every '%' */
    for (p = text; *p != '\0' && j + 2 < sizeof safe; ++p) {
        safe[j++] = *p;
        if (*p == '%') safe[j++] = '%';
    }
    safe[j] = '\0';
    c->cb.logger(c->cb.componentEnvironment, c->name != NULL ? c->name : "", status, category,
                 safe);
}

void cpw_log_error(cpw_instance *c, const char *fmt, ...) {
    char msg[CPW_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->error_logged = 1;
    emit(c, fmi2Error, "logStatusError", msg); /* errors are logged whatever loggingOn says */
}

void cpw_log_info(cpw_instance *c, const char *fmt, ...) {
    char msg[CPW_MSG_LEN];
    va_list ap;
    if (!c->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(c, fmi2OK, "logAll", msg);
}

void *cpw_calloc(cpw_instance *c, size_t n, size_t size) {
    if (n == 0 || size == 0) n = size = 1;
    return c->cb.allocateMemory(n, size);
}

void cpw_free(cpw_instance *c, void *p) {
    if (p != NULL) c->cb.freeMemory(p);
}

/* ====================================================================== Python-style repr */

const char *cpw_repr(double x, char *out, size_t n) {
    char buf[48], digits[24];
    int prec, exp10, nd = 0, k;
    const char *q;
    size_t len = 0;
    if (isnan(x)) {
        snprintf(out, n, "nan");
        return out;
    }
    if (isinf(x)) {
        snprintf(out, n, x > 0 ? "inf" : "-inf");
        return out;
    }
    if (x == 0.0) {
        snprintf(out, n, signbit(x) ? "-0.0" : "0.0");
        return out;
    }
    for (prec = 1; prec <= 17; ++prec) { /* shortest round-trip digits */
        snprintf(buf, sizeof buf, "%.*e", prec - 1, x);
        if (strtod(buf, NULL) == x) break;
    }
    q = buf;
    if (*q == '-') ++q;
    for (; *q != 'e' && *q != '\0'; ++q)
        if (*q >= '0' && *q <= '9' && nd < (int)sizeof digits - 1) digits[nd++] = *q;
    digits[nd] = '\0';
    exp10 = (*q == 'e') ? atoi(q + 1) : 0;
    while (nd > 1 && digits[nd - 1] == '0') digits[--nd] = '\0';
#define PUT(ch)                         \
    do {                                \
        if (len + 1 < n) out[len++] = (ch); \
    } while (0)
    if (x < 0) PUT('-');
    if (exp10 >= -4 && exp10 < 16) { /* fixed notation, always with a fraction */
        if (exp10 >= 0) {
            for (k = 0; k <= exp10; ++k) PUT(k < nd ? digits[k] : '0');
            PUT('.');
            if (nd > exp10 + 1) {
                for (k = exp10 + 1; k < nd; ++k) PUT(digits[k]);
            } else {
                PUT('0');
            }
        } else {
            PUT('0');
            PUT('.');
            for (k = 0; k < -exp10 - 1; ++k) PUT('0');
            for (k = 0; k < nd; ++k) PUT(digits[k]);
        }
    } else { /* d[.ddd]e+XX */
        char e[16];
        PUT(digits[0]);
        if (nd > 1) {
            PUT('.');
            for (k = 1; k < nd; ++k) PUT(digits[k]);
        }
        snprintf(e, sizeof e, "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
        for (k = 0; e[k] != '\0'; ++k) PUT(e[k]);
    }
#undef PUT
    if (n > 0) out[len < n ? len : n - 1] = '\0';
    return out;
}

/* ====================================================================== validation helpers */

void cpw_param_error(char *err, size_t n, const char *name, double value, const char *allowed,
                     const char *detail) {
    char v[48];
    cpw_repr(value, v, sizeof v);
    if (detail != NULL && detail[0] != '\0')
        snprintf(err, n, "`%s` must be %s, got %s (%s)", name, allowed, v, detail);
    else
        snprintf(err, n, "`%s` must be %s, got %s", name, allowed, v);
}

void cpw_param_error_int(char *err, size_t n, const char *name, int value, const char *allowed) {
    snprintf(err, n, "`%s` must be %s, got %d", name, allowed, value);
}

int cpw_check_finite(double x, const char *name, char *err, size_t n) {
    if (isfinite(x)) return 0;
    cpw_param_error(err, n, name, x, "a finite real number", NULL);
    return 1;
}

int cpw_check_positive(double x, const char *name, const char *unit, char *err, size_t n) {
    char allowed[64];
    if (cpw_check_finite(x, name, err, n)) return 1;
    if (x > 0.0) return 0;
    snprintf(allowed, sizeof allowed, "> 0%s%s", unit[0] ? " " : "", unit);
    cpw_param_error(err, n, name, x, allowed, NULL);
    return 1;
}

int cpw_check_nonnegative(double x, const char *name, const char *unit, char *err, size_t n) {
    char allowed[64];
    if (cpw_check_finite(x, name, err, n)) return 1;
    if (x >= 0.0) return 0;
    snprintf(allowed, sizeof allowed, ">= 0%s%s", unit[0] ? " " : "", unit);
    cpw_param_error(err, n, name, x, allowed, NULL);
    return 1;
}

int cpw_check_in_range(double x, const char *name, double low, double high, const char *unit,
                       char *err, size_t n) {
    char allowed[96];
    if (cpw_check_finite(x, name, err, n)) return 1;
    if (x >= low && x <= high) return 0;
    snprintf(allowed, sizeof allowed, "in [%g, %g]%s%s", low, high, unit[0] ? " " : "", unit);
    cpw_param_error(err, n, name, x, allowed, NULL);
    return 1;
}

int cpw_reject_nonfinite(cpw_instance *c, double t, const int *vrs, int n) {
    char msg[CPW_MSG_LEN], v[48];
    size_t len;
    int k, bad = 0;
    for (k = 0; k < n; ++k) bad |= !isfinite(c->r[vrs[k]]);
    if (!bad) return 0; /* the hot path: no formatting */
    bad = 0;
    snprintf(msg, sizeof msg, "%s: non-finite input at t = %s s: ", CPW_MODEL_NAME,
             cpw_repr(t, v, sizeof v));
    for (k = 0; k < n; ++k) {
        if (isfinite(c->r[vrs[k]])) continue;
        len = strlen(msg);
        snprintf(msg + len, sizeof msg - len, "%s%s = %s", bad ? ", " : "",
                 cpw_variables[vrs[k]].name, cpw_repr(c->r[vrs[k]], v, sizeof v));
        bad = 1;
    }
    if (!bad) return 0;
    len = strlen(msg);
    snprintf(msg + len, sizeof msg - len, "; step refused, outputs kept");
    cpw_log_error(c, "%s", msg);
    return 1;
}

/* ====================================================================== instance helpers */

const char *cpw_string(const cpw_instance *c, int vr) {
    return (vr >= 0 && vr < CPW_N_VARS && c->s[vr] != NULL) ? c->s[vr] : "";
}

static void free_strings(cpw_instance *c) {
    int k;
    for (k = 0; k < CPW_N_VARS; ++k) {
        if (c->s[k] != NULL) cpw_free(c, c->s[k]);
        c->s[k] = NULL;
    }
    c->s_changed = 1;
}

static void set_start_values(cpw_instance *c) {
    int k;
    free_strings(c); /* every String variable starts as "" */
    for (k = 0; k < CPW_N_VARS; ++k) {
        c->r[k] = 0.0;
        c->i[k] = 0;
        if (cpw_variables[k].type == CPW_REAL)
            c->r[k] = cpw_variables[k].start;
        else if (cpw_variables[k].type == CPW_INTEGER)
            c->i[k] = (int)cpw_variables[k].start;
        else if (cpw_variables[k].type == CPW_BOOLEAN)
            c->i[k] = cpw_variables[k].start != 0.0;
    }
}

static void fail(cpw_instance *c, const char *fmt, const char *detail) {
    snprintf(c->failed_msg, sizeof c->failed_msg, fmt, CPW_MODEL_NAME, detail);
    c->failed = 1;
    c->initialized = 0;
    cpw_log_error(c, "%s", c->failed_msg);
}

static int params_changed(const cpw_instance *c) {
    int k;
    if (!c->built || c->s_changed) return 1;
    for (k = 0; k < CPW_N_VARS; ++k) {
        if (cpw_variables[k].causality != CPW_PARAMETER) continue;
        if (cpw_variables[k].type == CPW_REAL) {
            /* bitwise: NaN parameters never compare equal, which forces a (failing) rebuild */
            if (memcmp(&c->r[k], &c->built_r[k], sizeof(double)) != 0) return 1;
        } else if (c->i[k] != c->built_i[k]) {
            return 1;
        }
    }
    return 0;
}

static int build(cpw_instance *c, char *err, size_t n) {
    c->built = 0;
    if (cpw_model_build(c, err, n)) return 1;
    c->s_changed = 0;
    memcpy(c->built_r, c->r, sizeof c->r);
    memcpy(c->built_i, c->i, sizeof c->i);
    c->built = 1;
    return 0;
}

static void release(cpw_instance *c) {
    if (c->built || c->model != NULL) cpw_model_release(c);
    c->built = 0;
}

/* Outputs in Initialization Mode (FMI 2.0 InitialUnknowns): the values at the start time from
 * the current parameters and inputs, as after fmi2ExitInitializationMode (same as the
 * pythonfmu slaves, fmu/_slave_common.py). Importers such as libcosim read them to propagate
 * initial values before initialization ends. Errors are left to fmi2ExitInitializationMode,
 * which reports them; nothing is logged here. */
static void initial_unknowns(cpw_instance *c) {
    char err[CPW_MSG_LEN / 2];
    if (c->phase != CPW_INIT_MODE || c->failed) return;
    if (params_changed(c) && build(c, err, sizeof err)) return;
    c->time = c->start_time;
    (void)cpw_model_publish_initial(c);
}

/* Start of every fmi2 function taking an instance: the state machine (fmi2_states.h). */
#define BEGIN(comp, call)                                                                  \
    cpw_instance *c = (cpw_instance *)(comp);                                              \
    if (c == NULL) return fmi2Error;                                                       \
    c->error_logged = 0;                                                                   \
    if (!state_allows(c, CPW_CALL_##call)) return fmi2Error
#define END() return c->error_logged ? fmi2Error : fmi2OK

static int state_allows(cpw_instance *c, cpw_call call) {
    char msg[CPW_MSG_LEN];
    unsigned state = (c->phase >= CPW_INSTANTIATED && c->phase <= CPW_ERROR)
                         ? 1u << (unsigned)c->phase : 0u;
    if (cpw_call_allowed(call, state, CPW_MODEL_NAME, msg, sizeof msg)) return 1;
    if (c->phase == CPW_ERROR && c->failed)
        cpw_log_error(c, "%s: initialization failed: %s", msg, c->failed_msg);
    else
        cpw_log_error(c, "%s", msg);
    return 0;
}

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
    cpw_instance tmp, *c;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    memset(&tmp, 0, sizeof tmp); /* for logging before the instance exists */
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName != NULL ? instanceName : "");
    if (instanceName == NULL || instanceName[0] == '\0') {
        cpw_log_error(&tmp, "%s: fmi2Instantiate: instanceName must be a non-empty string",
                      CPW_MODEL_NAME);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        cpw_log_error(&tmp, "%s: fmi2Instantiate: this FMU supports co-simulation only",
                      CPW_MODEL_NAME);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, CPW_MODEL_GUID) != 0) {
        cpw_log_error(&tmp, "%s: fmi2Instantiate: GUID %s does not match the binary's %s",
                      CPW_MODEL_NAME, fmuGUID != NULL ? fmuGUID : "(null)", CPW_MODEL_GUID);
        return NULL;
    }
    c = (cpw_instance *)functions->allocateMemory(1, sizeof(cpw_instance));
    if (c == NULL) return NULL;
    memset(c, 0, sizeof *c);
    c->cb = *functions;
    len = strlen(instanceName);
    c->name = (char *)functions->allocateMemory(len + 1, 1);
    c->model = functions->allocateMemory(1, cpw_model_private_bytes > 0
                                                ? cpw_model_private_bytes : 1);
    if (c->name == NULL || c->model == NULL) {
        if (c->name != NULL) functions->freeMemory(c->name);
        if (c->model != NULL) functions->freeMemory(c->model);
        functions->freeMemory(c);
        return NULL;
    }
    memcpy(c->name, instanceName, len + 1);
    memset(c->model, 0, cpw_model_private_bytes);
    c->logging_on = loggingOn != fmi2False;
    c->phase = CPW_INSTANTIATED;
    set_start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    cpw_instance *c = (cpw_instance *)comp;
    fmi2CallbackFreeMemory free_memory;
    if (c == NULL) return;
    release(c);
    free_strings(c);
    free_memory = c->cb.freeMemory;
    free_memory(c->model);
    free_memory(c->name);
    free_memory(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    char err[CPW_MSG_LEN / 2];
    BEGIN(comp, SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (cpw_check_finite(startTime, "startTime", err, sizeof err))
        fail(c, "%s: setupExperiment: %s", err);
    else
        c->start_time = startTime;
    END();
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    BEGIN(comp, EnterInitializationMode);
    c->phase = CPW_INIT_MODE;
    END();
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    char err[CPW_MSG_LEN / 2];
    BEGIN(comp, ExitInitializationMode);
    if (c->failed) {
        cpw_log_error(c, "%s: initialization failed earlier: %s", CPW_MODEL_NAME, c->failed_msg);
        c->phase = CPW_ERROR;
        END();
    }
    if (build(c, err, sizeof err)) {
        fail(c, "%s: invalid parameter: %s", err);
        c->phase = CPW_ERROR;
        END();
    }
    c->time = c->start_time;
    if (cpw_model_publish_initial(c)) {
        char v[48], detail[128];
        snprintf(detail, sizeof detail, "%s", cpw_repr(c->start_time, v, sizeof v));
        fail(c, "%s: the outputs at the start time %s s could not be computed", detail);
        c->phase = CPW_ERROR;
        END();
    }
    c->initialized = 1;
    c->phase = CPW_STEP_MODE;
    END();
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    BEGIN(comp, Terminate);
    c->phase = CPW_TERMINATED;
    END();
}

fmi2Status fmi2Reset(fmi2Component comp) {
    BEGIN(comp, Reset);
    release(c);
    memset(c->model, 0, cpw_model_private_bytes);
    c->phase = CPW_INSTANTIATED;
    c->initialized = 0;
    c->failed = 0;
    c->failed_msg[0] = '\0';
    c->time = 0.0;
    c->start_time = 0.0;
    set_start_values(c);
    END();
}

/* ====================================================================== FMI: get / set */

static void list_vrs(char *out, size_t n, const fmi2ValueReference vr[], size_t nvr) {
    size_t k, len;
    snprintf(out, n, "[");
    for (k = 0; k < nvr; ++k) {
        len = strlen(out);
        snprintf(out + len, n - len, "%s%u", k ? ", " : "", (unsigned)vr[k]);
    }
    len = strlen(out);
    snprintf(out + len, n - len, "]");
}

static int readable(const fmi2ValueReference vr[], size_t nvr, int type) {
    size_t k;
    for (k = 0; k < nvr; ++k)
        if (vr[k] >= CPW_N_VARS || cpw_variables[vr[k]].type != type) return 0;
    return 1;
}

static int settable(const cpw_instance *c, fmi2ValueReference vr, int type) {
    int causality;
    if (vr >= CPW_N_VARS || cpw_variables[vr].type != type) return 0;
    causality = cpw_variables[vr].causality;
    if (causality == CPW_INPUT) return 1;
    return causality == CPW_PARAMETER && !c->initialized;
}

static void bad_get(cpw_instance *c, int type, const fmi2ValueReference vr[], size_t nvr) {
    char list[CPW_MSG_LEN / 2];
    list_vrs(list, sizeof list, vr, nvr);
    cpw_log_error(c, "%s: get%s: value references %s are not all %s variables", CPW_MODEL_NAME,
                  TYPE_NAMES[type], list, TYPE_NAMES[type]);
}

static int check_set(cpw_instance *c, int type, const fmi2ValueReference vr[], size_t nvr) {
    char list[CPW_MSG_LEN / 2];
    size_t k, len, nbad = 0;
    for (k = 0; k < nvr; ++k)
        if (!settable(c, vr[k], type)) ++nbad;
    if (nbad == 0) return 1;
    snprintf(list, sizeof list, "[");
    nbad = 0;
    for (k = 0; k < nvr; ++k) {
        if (settable(c, vr[k], type)) continue;
        len = strlen(list);
        if (vr[k] < CPW_N_VARS)
            snprintf(list + len, sizeof list - len, "%s'%s'", nbad ? ", " : "",
                     cpw_variables[vr[k]].name);
        else
            snprintf(list + len, sizeof list - len, "%s'%u'", nbad ? ", " : "", (unsigned)vr[k]);
        ++nbad;
    }
    len = strlen(list);
    snprintf(list + len, sizeof list - len, "]");
    cpw_log_error(c, "%s: set%s refused for %s%s; nothing was set", CPW_MODEL_NAME,
                  TYPE_NAMES[type], list,
                  c->initialized ? " after initialization (parameters are fixed)" : "");
    return 0;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t k;
    BEGIN(comp, GetReal);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (c->phase == CPW_INIT_MODE) initial_unknowns(c);
    if (!readable(vr, nvr, CPW_REAL)) {
        for (k = 0; k < nvr; ++k) value[k] = 0.0;
        bad_get(c, CPW_REAL, vr, nvr);
        END();
    }
    for (k = 0; k < nvr; ++k) value[k] = c->r[vr[k]];
    END();
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    size_t k;
    BEGIN(comp, GetInteger);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (c->phase == CPW_INIT_MODE) initial_unknowns(c);
    if (!readable(vr, nvr, CPW_INTEGER)) {
        for (k = 0; k < nvr; ++k) value[k] = 0;
        bad_get(c, CPW_INTEGER, vr, nvr);
        END();
    }
    for (k = 0; k < nvr; ++k) value[k] = c->i[vr[k]];
    END();
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    size_t k;
    BEGIN(comp, GetBoolean);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (c->phase == CPW_INIT_MODE) initial_unknowns(c);
    if (!readable(vr, nvr, CPW_BOOLEAN)) {
        for (k = 0; k < nvr; ++k) value[k] = fmi2False;
        bad_get(c, CPW_BOOLEAN, vr, nvr);
        END();
    }
    for (k = 0; k < nvr; ++k) value[k] = c->i[vr[k]] ? fmi2True : fmi2False;
    END();
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    size_t k;
    BEGIN(comp, GetString);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (!readable(vr, nvr, CPW_STRING)) {
        for (k = 0; k < nvr; ++k) value[k] = "";
        bad_get(c, CPW_STRING, vr, nvr);
        END();
    }
    for (k = 0; k < nvr; ++k) value[k] = cpw_string(c, (int)vr[k]);
    END();
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t k;
    BEGIN(comp, SetReal);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (check_set(c, CPW_REAL, vr, nvr))
        for (k = 0; k < nvr; ++k) c->r[vr[k]] = value[k];
    END();
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    size_t k;
    BEGIN(comp, SetInteger);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (check_set(c, CPW_INTEGER, vr, nvr))
        for (k = 0; k < nvr; ++k) c->i[vr[k]] = value[k];
    END();
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    size_t k;
    BEGIN(comp, SetBoolean);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (check_set(c, CPW_BOOLEAN, vr, nvr))
        for (k = 0; k < nvr; ++k) c->i[vr[k]] = value[k] != fmi2False;
    END();
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    size_t k, len;
    char *copy[16];
    BEGIN(comp, SetString);
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    if (nvr > sizeof copy / sizeof copy[0]) {
        cpw_log_error(c, "%s: setString: at most %d values per call, got %u; nothing was set",
                      CPW_MODEL_NAME, (int)(sizeof copy / sizeof copy[0]), (unsigned)nvr);
        END();
    }
    if (!check_set(c, CPW_STRING, vr, nvr)) END();
    for (k = 0; k < nvr; ++k) { /* validate every value before setting any */
        if (value[k] == NULL) {
            cpw_log_error(c, "%s: setString: the value of '%s' is a NULL pointer; nothing was "
                          "set", CPW_MODEL_NAME, cpw_variables[vr[k]].name);
            END();
        }
        for (len = 0; len <= (size_t)CPW_MAX_TEXT_LENGTH && value[k][len] != '\0'; ++len) {
        }
        if (len > (size_t)CPW_MAX_TEXT_LENGTH) {
            cpw_log_error(c, "%s: setString refused for '%s': a text of more than %d "
                          "characters, at most %d characters allowed; nothing was set",
                          CPW_MODEL_NAME, cpw_variables[vr[k]].name, CPW_MAX_TEXT_LENGTH,
                          CPW_MAX_TEXT_LENGTH);
            END();
        }
    }
    for (k = 0; k < nvr; ++k) {
        len = strlen(value[k]);
        copy[k] = (char *)cpw_calloc(c, len + 1, 1);
        if (copy[k] == NULL) {
            while (k > 0) cpw_free(c, copy[--k]);
            cpw_log_error(c, "%s: setString: out of memory; nothing was set", CPW_MODEL_NAME);
            END();
        }
        memcpy(copy[k], value[k], len + 1);
    }
    for (k = 0; k < nvr; ++k) {
        if (c->s[vr[k]] != NULL) cpw_free(c, c->s[vr[k]]);
        c->s[vr[k]] = copy[k];
    }
    c->s_changed = 1;
    END();
}

/* ====================================================================== FMI: FMU state */

static size_t snapshot_bytes(void) { return sizeof(cpw_snapshot) + cpw_model_state_bytes; }

static void save(const cpw_instance *c, cpw_snapshot *s) {
    memset(s, 0, snapshot_bytes());
    s->magic = CPW_SNAPSHOT_MAGIC;
    s->version = CPW_SNAPSHOT_VERSION;
    s->bytes = (unsigned int)snapshot_bytes();
    snprintf(s->model, sizeof s->model, "%s", CPW_MODEL_NAME);
    snprintf(s->guid, sizeof s->guid, "%s", CPW_MODEL_GUID);
    s->phase = (int)c->phase;
    s->initialized = c->initialized;
    s->failed = c->failed;
    memcpy(s->failed_msg, c->failed_msg, sizeof s->failed_msg);
    s->time = c->time;
    s->start_time = c->start_time;
    memcpy(s->r, c->r, sizeof s->r);
    memcpy(s->i, c->i, sizeof s->i);
    if (c->initialized && cpw_model_state_bytes > 0) cpw_model_save(c, (char *)s + sizeof *s);
    s->crc = (unsigned int)cpw_crc32(0, (const unsigned char *)s, snapshot_bytes());
}

/* NULL if `s` (a block of at least `size` readable bytes) is a complete, intact state of this
 * model and build, else why not (for the message). */
static const char *snapshot_problem(const cpw_snapshot *s, size_t size) {
    cpw_snapshot head;
    unsigned int crc, want;
    if (s == NULL) return "no state given (NULL)";
    if (size < sizeof head) return "too short for a cpwalk state (truncated or foreign)";
    memcpy(&head, s, sizeof head);
    if (head.magic != CPW_SNAPSHOT_MAGIC) return "not a cpwalk FMU state (bad magic number)";
    if (head.version != CPW_SNAPSHOT_VERSION) return "a state of another cpwalk version";
    if (memchr(head.model, '\0', sizeof head.model) == NULL ||
        strcmp(head.model, CPW_MODEL_NAME) != 0)
        return "a state of another model";
    if (memchr(head.guid, '\0', sizeof head.guid) == NULL ||
        strcmp(head.guid, CPW_MODEL_GUID) != 0)
        return "a state of another build of this model (GUID differs)";
    if (head.bytes != snapshot_bytes() || size != snapshot_bytes())
        return "wrong size (truncated or padded)";
    want = head.crc;
    head.crc = 0;
    crc = (unsigned int)cpw_crc32(0, (const unsigned char *)&head, sizeof head);
    crc = (unsigned int)cpw_crc32(crc, (const unsigned char *)s + sizeof head,
                                  snapshot_bytes() - sizeof head);
    if (crc != want) return "checksum mismatch (corrupted)";
    if (head.phase < CPW_INSTANTIATED || head.phase > CPW_ERROR) return "invalid phase";
    if (!isfinite(head.time) || !isfinite(head.start_time)) return "non-finite time";
    return NULL;
}

static int valid_snapshot(const cpw_snapshot *s) {
    return snapshot_problem(s, snapshot_bytes()) == NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    cpw_snapshot *s;
    BEGIN(comp, GetFMUstate);
    if (FMUstate == NULL) {
        cpw_log_error(c, "%s: getFMUstate: FMUstate must not be NULL", CPW_MODEL_NAME);
        END();
    }
    s = (cpw_snapshot *)*FMUstate;
    if (s != NULL && ((const cpw_snapshot *)s)->magic != CPW_SNAPSHOT_MAGIC) {
        cpw_log_error(c, "%s: getFMUstate: the given FMUstate was not made by this FMU",
                      CPW_MODEL_NAME);
        END();
    }
    if (s == NULL) s = (cpw_snapshot *)cpw_calloc(c, 1, snapshot_bytes());
    if (s == NULL) {
        cpw_log_error(c, "%s: getFMUstate: out of memory", CPW_MODEL_NAME);
        END();
    }
    save(c, s);
    *FMUstate = s;
    END();
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    const cpw_snapshot *s = (const cpw_snapshot *)FMUstate;
    char err[CPW_MSG_LEN / 2];
    const char *why;
    BEGIN(comp, SetFMUstate);
    why = snapshot_problem(s, snapshot_bytes());
    if (why != NULL) {
        cpw_log_error(c, "%s: setFMUstate failed: not a state saved by a %s instance: %s; "
                      "instance unchanged", CPW_MODEL_NAME, CPW_MODEL_NAME, why);
        END();
    }
    memcpy(c->r, s->r, sizeof c->r);
    memcpy(c->i, s->i, sizeof c->i);
    c->time = s->time;
    c->start_time = s->start_time;
    c->failed = s->failed;
    memcpy(c->failed_msg, s->failed_msg, sizeof c->failed_msg);
    c->initialized = s->initialized;
    c->phase = (cpw_phase)s->phase;
    if (c->initialized) {
        if (params_changed(c) && build(c, err, sizeof err)) {
            c->initialized = 0;
            cpw_log_error(c, "%s: setFMUstate failed: %s", CPW_MODEL_NAME, err);
            END();
        }
        if (cpw_model_state_bytes > 0) cpw_model_restore(c, (const char *)s + sizeof *s);
    }
    END();
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN(comp, FreeFMUstate);
    if (FMUstate != NULL && *FMUstate != NULL) {
        cpw_free(c, *FMUstate);
        *FMUstate = NULL;
    }
    END();
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN(comp, SerializedFMUstateSize);
    if (size == NULL || !valid_snapshot((const cpw_snapshot *)FMUstate)) {
        cpw_log_error(c, "%s: serializedFMUstateSize: not a state of this FMU", CPW_MODEL_NAME);
        END();
    }
    *size = snapshot_bytes();
    END();
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    BEGIN(comp, SerializeFMUstate);
    if (serializedState == NULL || !valid_snapshot((const cpw_snapshot *)FMUstate) ||
        size < snapshot_bytes()) {
        cpw_log_error(c, "%s: serializeFMUstate: need a state of this FMU and %u bytes",
                      CPW_MODEL_NAME, (unsigned)snapshot_bytes());
        END();
    }
    memcpy(serializedState, FMUstate, snapshot_bytes());
    END();
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    void *s;
    const char *why;
    BEGIN(comp, DeSerializeFMUstate);
    if (serializedState == NULL || FMUstate == NULL) {
        cpw_log_error(c, "%s: deSerializeFMUstate: serializedState and FMUstate must not be "
                      "NULL", CPW_MODEL_NAME);
        END();
    }
    why = snapshot_problem((const cpw_snapshot *)(const void *)serializedState, size);
    if (why != NULL) {
        cpw_log_error(c, "%s: deSerializeFMUstate: the %u bytes are not a state serialized by "
                      "this FMU (%u bytes): %s; nothing changed", CPW_MODEL_NAME,
                      (unsigned)size, (unsigned)snapshot_bytes(), why);
        END();
    }
    s = *FMUstate;
    if (s != NULL && !valid_snapshot((const cpw_snapshot *)s)) s = NULL; /* not ours: new one */
    if (s == NULL) s = cpw_calloc(c, 1, snapshot_bytes());
    if (s == NULL) {
        cpw_log_error(c, "%s: deSerializeFMUstate: out of memory", CPW_MODEL_NAME);
        END();
    }
    memcpy(s, serializedState, snapshot_bytes());
    *FMUstate = s;
    END();
}

/* ====================================================================== FMI: not provided */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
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
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    char v[48], msg[CPW_MSG_LEN];
    BEGIN(comp, DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (cpw_check_step(CPW_MODEL_NAME, c->time, currentCommunicationPoint,
                       communicationStepSize, INFINITY, msg, sizeof msg)) {
        cpw_log_error(c, "%s", msg);
        END();
    }
    if (c->failed) {
        cpw_log_error(c, "%s: doStep refused at t = %s s, initialization failed: %s",
                      CPW_MODEL_NAME, cpw_repr(currentCommunicationPoint, v, sizeof v),
                      c->failed_msg);
        END();
    }
    if (!c->initialized) {
        cpw_log_error(c, "%s: doStep at t = %s s before initialization ended", CPW_MODEL_NAME,
                      cpw_repr(currentCommunicationPoint, v, sizeof v));
        END();
    }
    /* the native models are exact for any step (LipPlant: closed-form discretisation) or
     * sampled-data (controllers: outputs held over the step), so no maximum step: INFINITY */
    if (cpw_model_step(c, currentCommunicationPoint, communicationStepSize) == 0 &&
        !c->error_logged)
        c->time = currentCommunicationPoint + communicationStepSize;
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
