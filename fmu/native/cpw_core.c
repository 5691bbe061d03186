/*
 * cpwalk native FMUs: the version-neutral instance core (hand-written) of the FMI 2.0 and
 * FMI 3.0 adapters (fmi2_cosim.c, fmi3_cosim.c). See cpw_core.h for the semantics; they follow
 * fmu/_slave_common.py message for message.
 */
#include "cpw_core.h"
#include "fmi2_states.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const cpw_variable cpw_variables[CPW_N_VARS] = CPW_VARIABLE_TABLE;

#define CPW_SNAPSHOT_MAGIC 0x53575043u /* "CPWS" */
#define CPW_SNAPSHOT_VERSION 3u /* 2: version, CRC-32, ERROR phase; 3: String values' CRC */

/* An FMU state (fmi2FMUstate, fmi3FMUState): a flat, position-independent block
 * (memcpy-serialisable),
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
    unsigned int strings_crc; /* CRC-32 of the String values (strings_crc): a String may be
                               * megabytes long, so the state holds its checksum, not its text */
} cpw_snapshot;


/* ====================================================================== logging */

static void emit(cpw_instance *c, int status, const char *category, const char *text) {
    if (c == NULL || c->host.emit == NULL) return;
    c->host.emit(c, status, category, text);
}

void cpw_log_error(cpw_instance *c, const char *fmt, ...) {
    char msg[CPW_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->error_logged = 1;
    emit(c, CPW_STATUS_ERROR, "logStatusError", msg); /* errors are logged whatever loggingOn says */
}

void cpw_log_info(cpw_instance *c, const char *fmt, ...) {
    char msg[CPW_MSG_LEN];
    va_list ap;
    if (!c->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(c, CPW_STATUS_OK, "logAll", msg);
}

void *cpw_calloc(cpw_instance *c, size_t n, size_t size) {
    if (n == 0 || size == 0) n = size = 1;
    return c->host.alloc(n, size);
}

void cpw_free(cpw_instance *c, void *p) {
    if (p != NULL) c->host.release(p);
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

int cpw_nonfinite_refused(cpw_instance *c, double t, const int *vrs, int n) {
    char msg[CPW_MSG_LEN], v[48];
    size_t len;
    int k, bad = 0;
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

const char *cpw_resources(const cpw_instance *c) { return c->resources; }

static int hex_digit(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

int cpw_resource_path(const char *location, int uri, char *out, size_t n) {
    const char *p = location;
    size_t len = 0;
    if (location == NULL || n == 0) return 1;
    if (uri) {
        /* RFC 8089: file:///path, file:/path, file://localhost/path (case-insensitive scheme) */
        if (strncmp(p, "file:", 5) != 0 && strncmp(p, "FILE:", 5) != 0) return 1;
        p += 5;
        if (p[0] == '/' && p[1] == '/') {
            p += 2;
            if (strncmp(p, "localhost", 9) == 0) p += 9;
            if (*p != '/') return 1; /* file://host/...: not a local file */
        }
        if (*p != '/') return 1;
        /* file:///C:/x (Windows): the drive letter starts the path */
        if (((p[1] >= 'A' && p[1] <= 'Z') || (p[1] >= 'a' && p[1] <= 'z')) && p[2] == ':')
            ++p;
        for (; *p != '\0'; ++p) {
            char ch = *p;
            if (ch == '%') {
                int hi = hex_digit(p[1]), lo = hi < 0 ? -1 : hex_digit(p[2]);
                if (hi < 0 || lo < 0) return 1;
                ch = (char)(hi * 16 + lo);
                if (ch == '\0') return 1;
                p += 2;
            }
            if (len + 1 >= n) return 1;
            out[len++] = ch;
        }
    } else {
        for (; *p != '\0'; ++p) {
            if (len + 1 >= n) return 1;
            out[len++] = *p;
        }
    }
    while (len > 1 && (out[len - 1] == '/' || out[len - 1] == '\\')) --len;
    if (len == 0) return 1;
    out[len] = '\0';
    return 0;
}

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
    int rc;
    c->built = 0;
    rc = cpw_model_build(c, err, n);
    if (rc) return rc;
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

/* Outputs in Initialization Mode (FMI 2.0 InitialUnknowns, FMI 3.0 InitialUnknown): the
 * values at the start time from the current parameters and inputs, as after exitInitializationMode (same as the
 * pythonfmu slaves, fmu/_slave_common.py). Importers such as libcosim read them to propagate
 * initial values before initialization ends. Errors are left to exitInitializationMode,
 * which reports them; nothing is logged here. */
void cpw_initial_unknowns(cpw_instance *c) {
    char err[CPW_MSG_LEN / 2];
    if (c->phase != CPW_INIT_MODE || c->failed) return;
    if (params_changed(c) && build(c, err, sizeof err)) return;
    c->time = c->start_time;
    (void)cpw_model_publish_initial(c);
}

/* ====================================================================== life cycle */

void cpw_host_error(const cpw_host *host, const char *instance_name, const char *fmt, ...) {
    cpw_instance tmp; /* for logging before the instance exists */
    char msg[CPW_MSG_LEN];
    va_list ap;
    if (host == NULL || host->emit == NULL) return;
    memset(&tmp, 0, sizeof tmp);
    tmp.host = *host;
    tmp.name = (char *)(instance_name != NULL ? instance_name : "");
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    host->emit(&tmp, CPW_STATUS_ERROR, "logStatusError", msg);
}

cpw_instance *cpw_instantiate(const cpw_host *host, const char *call, const char *name,
                              const char *token, int logging_on, const char *resources,
                              int uri) {
    cpw_instance *c;
    size_t len;
    char path[4096];
    if (host == NULL || host->alloc == NULL || host->release == NULL) return NULL;
    if (name == NULL || name[0] == '\0') {
        cpw_host_error(host, name, "%s: %s: instanceName must be a non-empty string",
                       CPW_MODEL_NAME, call);
        return NULL;
    }
    if (token == NULL || strcmp(token, CPW_MODEL_GUID) != 0) {
        cpw_host_error(host, name, "%s: %s: %s %s does not match the binary's %s",
                       CPW_MODEL_NAME, call,
                       strncmp(call, "fmi2", 4) == 0 ? "GUID" : "instantiationToken",
                       token != NULL ? token : "(null)", CPW_MODEL_GUID);
        return NULL;
    }
    c = (cpw_instance *)host->alloc(1, sizeof(cpw_instance));
    if (c == NULL) return NULL;
    memset(c, 0, sizeof *c);
    c->host = *host;
    len = strlen(name);
    c->name = (char *)host->alloc(len + 1, 1);
    c->model = host->alloc(1, cpw_model_private_bytes > 0 ? cpw_model_private_bytes : 1);
    if (c->name == NULL || c->model == NULL) {
        if (c->name != NULL) host->release(c->name);
        if (c->model != NULL) host->release(c->model);
        host->release(c);
        return NULL;
    }
    memcpy(c->name, name, len + 1);
    memset(c->model, 0, cpw_model_private_bytes);
    if (cpw_resource_path(resources, uri, path, sizeof path) == 0) {
        c->resources = (char *)host->alloc(strlen(path) + 1, 1);
        if (c->resources != NULL) memcpy(c->resources, path, strlen(path) + 1);
    }
    c->logging_on = logging_on != 0;
    c->phase = CPW_INSTANTIATED;
    set_start_values(c);
    return c;
}

void cpw_free_instance(cpw_instance *c) {
    void (*release_memory)(void *);
    if (c == NULL) return;
    release(c);
    free_strings(c);
    release_memory = c->host.release;
    release_memory(c->model);
    if (c->resources != NULL) release_memory(c->resources);
    release_memory(c->name);
    release_memory(c);
}

int cpw_begin_refused(cpw_instance *c, unsigned mask, unsigned state, const char *call,
                      const char *const *names) {
    char msg[CPW_MSG_LEN];
    if (cpw_mask_allows(mask, call, state, CPW_MODEL_NAME, names, msg, sizeof msg)) return 1;
    if (c->phase == CPW_ERROR && c->failed)
        cpw_log_error(c, "%s: initialization failed: %s", msg, c->failed_msg);
    else
        cpw_log_error(c, "%s", msg);
    return 0;
}

void cpw_setup(cpw_instance *c, double start_time, const char *what) {
    char err[CPW_MSG_LEN / 2], fmt[64];
    if (cpw_check_finite(start_time, "startTime", err, sizeof err)) {
        snprintf(fmt, sizeof fmt, "%%s: %s: %%s", what);
        fail(c, fmt, err);
    } else {
        c->start_time = start_time;
    }
}

void cpw_enter_initialization(cpw_instance *c) { c->phase = CPW_INIT_MODE; }

void cpw_exit_initialization(cpw_instance *c) {
    char err[CPW_MSG_LEN / 2];
    if (c->failed) {
        cpw_log_error(c, "%s: initialization failed earlier: %s", CPW_MODEL_NAME, c->failed_msg);
        c->phase = CPW_ERROR;
        return;
    }
    switch (build(c, err, sizeof err)) {
    case 0:
        break;
    case 2: /* not a parameter: e.g. a resource that cannot be loaded */
        fail(c, "%s: initialization failed: %s", err);
        c->phase = CPW_ERROR;
        return;
    default:
        fail(c, "%s: invalid parameter: %s", err);
        c->phase = CPW_ERROR;
        return;
    }
    c->time = c->start_time;
    if (cpw_model_publish_initial(c)) {
        char v[48], detail[128];
        snprintf(detail, sizeof detail, "%s", cpw_repr(c->start_time, v, sizeof v));
        fail(c, "%s: the outputs at the start time %s s could not be computed", detail);
        c->phase = CPW_ERROR;
        return;
    }
    c->initialized = 1;
    c->phase = CPW_STEP_MODE;
}

void cpw_terminate(cpw_instance *c) {
#ifdef CPW_MODEL_HAS_TERMINATE
    cpw_model_terminate(c);
#endif
    c->phase = CPW_TERMINATED;
}

void cpw_reset(cpw_instance *c) {
#ifdef CPW_MODEL_KEEPS_BUILD
    c->built = 0; /* the model keeps its private data; cpw_model_build starts from it */
#else
    release(c);
    memset(c->model, 0, cpw_model_private_bytes);
#endif
    c->phase = CPW_INSTANTIATED;
    c->initialized = 0;
    c->failed = 0;
    c->failed_msg[0] = '\0';
    c->time = 0.0;
    c->start_time = 0.0;
    set_start_values(c);
}

void cpw_do_step(cpw_instance *c, double t, double h, const char *call) {
    char v[48], msg[CPW_MSG_LEN];
    /* the native models are exact for any step (LipPlant: closed-form discretisation) or
     * sampled-data (controllers: outputs held over the step), so no maximum step: INFINITY;
     * a model with a maximum defines CPW_MODEL_MAX_STEP (BipedPlant: 1 s) */
#ifdef CPW_MODEL_MAX_STEP
    const double max_step = CPW_MODEL_MAX_STEP;
#else
    const double max_step = INFINITY;
#endif
    if (cpw_check_step_of(call, CPW_MODEL_NAME, c->time, t, h, max_step, msg, sizeof msg)) {
        cpw_log_error(c, "%s", msg);
        return;
    }
    if (c->failed) {
        cpw_log_error(c, "%s: doStep refused at t = %s s, initialization failed: %s",
                      CPW_MODEL_NAME, cpw_repr(t, v, sizeof v), c->failed_msg);
        return;
    }
    if (!c->initialized) {
        cpw_log_error(c, "%s: doStep at t = %s s before initialization ended", CPW_MODEL_NAME,
                      cpw_repr(t, v, sizeof v));
        return;
    }
    if (cpw_model_step(c, t, h) == 0 && !c->error_logged) c->time = t + h;
}

/* ====================================================================== get / set */

static void list_vrs(char *out, size_t n, const unsigned vr[], size_t nvr) {
    size_t k, len;
    snprintf(out, n, "[");
    for (k = 0; k < nvr; ++k) {
        len = strlen(out);
        snprintf(out + len, n - len, "%s%u", k ? ", " : "", (unsigned)vr[k]);
    }
    len = strlen(out);
    snprintf(out + len, n - len, "]");
}

int cpw_arrays_refused(cpw_instance *c, const char *call, size_t nvr, const void *vr) {
    cpw_log_error(c, "%s: %s: %s is NULL with nvr = %lu; nothing was read or written",
                  CPW_MODEL_NAME, call, vr == NULL ? "the value-reference array" : "the value array",
                  (unsigned long)nvr);
    return 0;
}

int cpw_get_refused(cpw_instance *c, const unsigned vr[], size_t nvr, const char *label) {
    char list[CPW_MSG_LEN / 2];
    list_vrs(list, sizeof list, vr, nvr);
    cpw_log_error(c, "%s: get%s: value references %s are not all %s variables", CPW_MODEL_NAME,
                  label, list, label);
    return 0;
}

int cpw_set_refused(cpw_instance *c, int type, int choice, const unsigned vr[], size_t nvr,
                    const char *label) {
    char list[CPW_MSG_LEN / 2];
    size_t k, len, nbad = 0;
    snprintf(list, sizeof list, "[");
    for (k = 0; k < nvr; ++k) {
        if (cpw_settable(c, vr[k], type, choice)) continue;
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
    cpw_log_error(c, "%s: set%s refused for %s%s; nothing was set", CPW_MODEL_NAME, label, list,
                  c->initialized ? " after initialization (parameters are fixed)" : "");
    return 0;
}

void cpw_set_strings(cpw_instance *c, const unsigned vr[], size_t nvr,
                     const char *const value[], const char *label) {
    size_t k, len;
    char *copy[16];
    if (nvr > sizeof copy / sizeof copy[0]) {
        cpw_log_error(c, "%s: set%s: at most %d values per call, got %u; nothing was set",
                      CPW_MODEL_NAME, label, (int)(sizeof copy / sizeof copy[0]), (unsigned)nvr);
        return;
    }
    if (!cpw_check_set(c, CPW_STRING, -1, vr, nvr, label)) return;
    for (k = 0; k < nvr; ++k) { /* validate every value before setting any */
        if (value[k] == NULL) {
            cpw_log_error(c, "%s: set%s: the value of '%s' is a NULL pointer; nothing was "
                          "set", CPW_MODEL_NAME, label, cpw_variables[vr[k]].name);
            return;
        }
        for (len = 0; len <= (size_t)CPW_MAX_TEXT_LENGTH && value[k][len] != '\0'; ++len) {
        }
        if (len > (size_t)CPW_MAX_TEXT_LENGTH) {
            cpw_log_error(c, "%s: set%s refused for '%s': a text of more than %d "
                          "characters, at most %d characters allowed; nothing was set",
                          CPW_MODEL_NAME, label, cpw_variables[vr[k]].name,
                          CPW_MAX_TEXT_LENGTH, CPW_MAX_TEXT_LENGTH);
            return;
        }
    }
    for (k = 0; k < nvr; ++k) {
        len = strlen(value[k]);
        copy[k] = (char *)cpw_calloc(c, len + 1, 1);
        if (copy[k] == NULL) {
            while (k > 0) cpw_free(c, copy[--k]);
            cpw_log_error(c, "%s: set%s: out of memory; nothing was set", CPW_MODEL_NAME,
                          label);
            return;
        }
        memcpy(copy[k], value[k], len + 1);
    }
    for (k = 0; k < nvr; ++k) {
        if (c->s[vr[k]] != NULL) cpw_free(c, c->s[vr[k]]);
        c->s[vr[k]] = copy[k];
    }
    c->s_changed = 1;
}

/* ====================================================================== FMU state */

static size_t snapshot_bytes(void) { return sizeof(cpw_snapshot) + cpw_model_state_bytes; }

/* CRC-32 of every String variable's value reference and text (with its NUL) */
static unsigned int strings_crc(const cpw_instance *c) {
    unsigned long crc = 0;
    int k;
    for (k = 0; k < CPW_N_VARS; ++k) {
        const char *text;
        if (cpw_variables[k].type != CPW_STRING) continue;
        text = cpw_string(c, k);
        crc = cpw_crc32(crc, (const unsigned char *)&k, sizeof k);
        crc = cpw_crc32(crc, (const unsigned char *)text, strlen(text) + 1);
    }
    return (unsigned int)crc;
}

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
    s->strings_crc = strings_crc(c);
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

void cpw_state_get(cpw_instance *c, void **state, const char *what) {
    cpw_snapshot *s;
    if (state == NULL) {
        cpw_log_error(c, "%s: %s: FMUstate must not be NULL", CPW_MODEL_NAME, what);
        return;
    }
    s = (cpw_snapshot *)*state;
    if (s != NULL && ((const cpw_snapshot *)s)->magic != CPW_SNAPSHOT_MAGIC) {
        cpw_log_error(c, "%s: %s: the given FMUstate was not made by this FMU", CPW_MODEL_NAME,
                      what);
        return;
    }
    if (s == NULL) s = (cpw_snapshot *)cpw_calloc(c, 1, snapshot_bytes());
    if (s == NULL) {
        cpw_log_error(c, "%s: %s: out of memory", CPW_MODEL_NAME, what);
        return;
    }
    save(c, s);
    *state = s;
}

void cpw_state_set(cpw_instance *c, const void *state, const char *what) {
    const cpw_snapshot *s = (const cpw_snapshot *)state;
    char err[CPW_MSG_LEN / 2];
    const char *why = snapshot_problem(s, snapshot_bytes());
    if (why != NULL) {
        cpw_log_error(c, "%s: %s failed: not a state saved by a %s instance: %s; instance "
                      "unchanged", CPW_MODEL_NAME, what, CPW_MODEL_NAME, why);
        return;
    }
    if (s->strings_crc != strings_crc(c)) {
        cpw_log_error(c, "%s: %s failed: the state was saved with other String values (e.g. "
                      "footsteps) than this instance has; set them to the saved values first; "
                      "instance unchanged", CPW_MODEL_NAME, what);
        return;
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
            cpw_log_error(c, "%s: %s failed: %s", CPW_MODEL_NAME, what, err);
            return;
        }
        if (cpw_model_state_bytes > 0) cpw_model_restore(c, (const char *)s + sizeof *s);
    }
}

void cpw_state_free(cpw_instance *c, void **state) {
    if (state != NULL && *state != NULL) {
        cpw_free(c, *state);
        *state = NULL;
    }
}

void cpw_state_size(cpw_instance *c, const void *state, size_t *size, const char *what) {
    if (size == NULL || !valid_snapshot((const cpw_snapshot *)state)) {
        cpw_log_error(c, "%s: %s: not a state of this FMU", CPW_MODEL_NAME, what);
        return;
    }
    *size = snapshot_bytes();
}

void cpw_state_serialize(cpw_instance *c, const void *state, unsigned char *out, size_t size,
                         const char *what) {
    if (out == NULL || !valid_snapshot((const cpw_snapshot *)state) || size < snapshot_bytes()) {
        cpw_log_error(c, "%s: %s: need a state of this FMU and %u bytes", CPW_MODEL_NAME, what,
                      (unsigned)snapshot_bytes());
        return;
    }
    memcpy(out, state, snapshot_bytes());
}

void cpw_state_deserialize(cpw_instance *c, const unsigned char *in, size_t size, void **state,
                           const char *what) {
    void *s;
    const char *why;
    if (in == NULL || state == NULL) {
        cpw_log_error(c, "%s: %s: serializedState and FMUstate must not be NULL",
                      CPW_MODEL_NAME, what);
        return;
    }
    why = snapshot_problem((const cpw_snapshot *)(const void *)in, size);
    if (why != NULL) {
        cpw_log_error(c, "%s: %s: the %u bytes are not a state serialized by this FMU (%u "
                      "bytes): %s; nothing changed", CPW_MODEL_NAME, what, (unsigned)size,
                      (unsigned)snapshot_bytes(), why);
        return;
    }
    s = *state;
    if (s != NULL && !valid_snapshot((const cpw_snapshot *)s)) s = NULL; /* not ours: new one */
    if (s == NULL) s = cpw_calloc(c, 1, snapshot_bytes());
    if (s == NULL) {
        cpw_log_error(c, "%s: %s: out of memory", CPW_MODEL_NAME, what);
        return;
    }
    memcpy(s, in, snapshot_bytes());
    *state = s;
}
