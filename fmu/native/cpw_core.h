/*
 * cpwalk native FMUs: the version-neutral instance core (hand-written), the one C core of the
 * FMI 2.0 and FMI 3.0 co-simulation FMUs (DESIGN.md/STYLE.md 14: one core, thin adapters).
 *
 * cpw_core.c implements, once, everything an instance does whatever the FMI version: the life
 * cycle and its state (the rules of fmi2_states.h), the value table, the parameter rebuild,
 * get/set checks, String values, the FMU state (snapshot, CRC-32, serialization), the
 * communication-step checks and logging. Two thin adapters map the FMI calls onto it:
 * fmi2_cosim.c (FMI 2.0) and fmi3_cosim.c (FMI 3.0). A model (cp_controller.c, lip_plant.c,
 * preview_controller.c) implements the small cpw_model_* interface below and never sees the
 * FMI version. The variable table (names, value references, types, causalities, start values,
 * which Integer parameters are choices) is generated from fmu/interface.py into cpw_model.h
 * by fmu/native_build.py, so the value references are those of the pythonfmu FMUs (the
 * position of a variable in fmu.interface.variables_of(model)), in both FMI versions.
 *
 * Semantics (identical to fmu/_slave_common.py):
 *  - instantiation sets the table's start values; parameters are read when initialization
 *    ends (exitInitializationMode calls cpw_model_build, then cpw_model_publish_initial so
 *    the outputs are valid at the start time).
 *  - Parameters are fixed: setting one after initialization is refused (error status).
 *  - Every call during which an error was logged returns the error status; errors and
 *    warnings are always passed to the logger, other messages only when logging is on.
 *  - The state machine and the communication-step checks are those of fmi2_states.h (shared
 *    with the pythonfmu status shim; fmi3_states.h maps the FMI 3.0 calls onto the same
 *    rules): every call is checked against the instance's state, once, before any model code
 *    runs; doStep(t, h) needs a finite h > 0 and t equal to the FMU's time (within 1e-6 h);
 *    the time is advanced to t + h by the core after a successful cpw_model_step. A refused
 *    call changes nothing. A model whose cpw_model.h defines CPW_MODEL_MAX_STEP [s] refuses
 *    larger steps (the check of fmi2_states.h; default: no maximum).
 *  - Controllers are sampled-data systems: one doStep computes the outputs from the inputs at
 *    t (one control period) and holds them over the whole communication step, whatever h is.
 *  - Getting / setting the FMU state and serialization save the whole instance: all numeric
 *    values, the time, the life-cycle flags and the model's dynamic state (cpw_model_save),
 *    and a CRC-32 of the String values (which may be megabytes long): a state restores only
 *    into an instance whose String values equal the saved ones (else an error, the instance
 *    unchanged); the plan derived from the parameters is rebuilt on restore only if the
 *    parameters differ. A
 *    state is a versioned block with the model's GUID (FMI 3.0: instantiation token) and a
 *    CRC-32; a malformed, truncated, foreign or corrupted one is refused with an error and
 *    leaves the instance unchanged.
 *
 * No allocation happens in doStep: everything is allocated when the instance is created and
 * when initialization ends, through the host's allocator (FMI 2.0: the importer's
 * allocateMemory/freeMemory callbacks; FMI 3.0: calloc/free).
 */
#ifndef CPW_CORE_H
#define CPW_CORE_H

#include <math.h>
#include <stddef.h>

/* variable types and causalities of the generated table */
#define CPW_REAL 0
#define CPW_INTEGER 1
#define CPW_BOOLEAN 2
#define CPW_STRING 3
#define CPW_INPUT 0
#define CPW_OUTPUT 1
#define CPW_PARAMETER 2

typedef struct {
    const char *name;
    int type;      /* CPW_REAL, CPW_INTEGER, CPW_BOOLEAN, CPW_STRING */
    int causality; /* CPW_INPUT, CPW_OUTPUT, CPW_PARAMETER */
    double start;
    int choice;    /* 1: an Integer parameter with a fixed set of values (FMI 3.0: an
                    * Enumeration, read and set with fmi3GetInt64/fmi3SetInt64) */
} cpw_variable;

/* statuses (equal numbers in FMI 2.0 and FMI 3.0: fmi2OK = fmi3OK = 0, ...Error = 3) */
#define CPW_STATUS_OK 0
#define CPW_STATUS_ERROR 3

#include "cpw_model.h" /* generated: CPW_MODEL_NAME, CPW_MODEL_GUID, CPW_N_VARS, VR_*, table,
                        * CPW_MAX_TEXT_LENGTH (cpmodel.parameters.MAX_TEXT_LENGTH): the longest
                        * String value a setString accepts [bytes] */

#define CPW_MSG_LEN 1024

/* the state of an instance: bit k of fmi2_states.h's CPW_ST_* masks is phase k */
typedef enum {
    CPW_INSTANTIATED = 0,
    CPW_INIT_MODE = 1,
    CPW_STEP_MODE = 2, /* FMI 2.0 stepComplete, FMI 3.0 StepMode */
    CPW_TERMINATED = 3,
    CPW_ERROR = 4 /* initialization failed: reset, setFMUstate, terminate, free, get only */
} cpw_phase;

struct cpw_instance;

/* What an adapter gives the core: the logger and the allocator of its FMI version. */
typedef struct {
    /* pass one message (plain text, no format) to the importer's logger */
    void (*emit)(const struct cpw_instance *c, int status, const char *category,
                 const char *text);
    void *(*alloc)(size_t n, size_t size); /* zeroed memory (calloc semantics) */
    void (*release)(void *p);
    void *env;               /* componentEnvironment / instanceEnvironment */
    void (*logger)(void);    /* the importer's logger (the adapter casts it back) */
} cpw_host;

typedef struct cpw_instance {
    cpw_host host;            /* a copy of the adapter's host */
    char *name;               /* instance name (owned) */
    int logging_on;
    int error_logged;         /* an error was logged during the current call */
    cpw_phase phase;
    int initialized;          /* exitInitializationMode succeeded */
    int failed;               /* initialization failed: every step is refused until reset */
    char failed_msg[CPW_MSG_LEN];
    double time;              /* communication time of the outputs [s] */
    double start_time;        /* [s] */
    double r[CPW_N_VARS];     /* Real values, indexed by value reference */
    int i[CPW_N_VARS];        /* Integer and Boolean values, indexed by value reference */
    char *s[CPW_N_VARS];      /* String values (owned copies; NULL = ""), by value reference */
    int s_changed;            /* a String parameter was set since the last build */
    int built;                /* the model was built from the parameter values below */
    char *resources;          /* the FMU's resources folder as a local path (owned; NULL if
                               * the importer gave none or not a local file:// URI) */
    double built_r[CPW_N_VARS];
    int built_i[CPW_N_VARS];
    void *model;              /* the model's private data (cpw_model_private_bytes) */
} cpw_instance;

/* ------------------------------------------------------------------ services for models */

/* Log with the error status (the current call then returns an error). printf format. */
void cpw_log_error(cpw_instance *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Log with status OK (only when logging is on). */
void cpw_log_info(cpw_instance *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The value of a String variable ("" if unset). */
const char *cpw_string(const cpw_instance *c, int vr);
/* The FMU's resources folder as a local path without a trailing '/' (FMI 2.0: decoded from
 * the file:// URI fmuResourceLocation; FMI 3.0: resourcePath), or NULL if the importer gave
 * none (or a URI that is not a local file). */
const char *cpw_resources(const cpw_instance *c);
/* Zero-initialised memory from the importer's allocator (NULL if it fails). */
void *cpw_calloc(cpw_instance *c, size_t n, size_t size);
void cpw_free(cpw_instance *c, void *p);
/* Python's repr() of a float (shortest round-trip form: 0.1, 1e-05, 100.0, nan, inf). */
const char *cpw_repr(double x, char *buf, size_t n);

/* cpw_reject_nonfinite: log the non-finite values among the Real variables vrs[0..n-1] as
 * one error ("<model>: non-finite input at t = ... s: com_x = nan; step refused, outputs
 * kept"). Returns 1 if one was found (the step must be refused), else 0. The message is
 * formatted by cpw_nonfinite_refused, out of line. */
int cpw_nonfinite_refused(cpw_instance *c, double t, const int *vrs, int n);
static inline int cpw_reject_nonfinite(cpw_instance *c, double t, const int *vrs, int n) {
    int k, bad = 0;
    for (k = 0; k < n; ++k) bad |= !isfinite(c->r[vrs[k]]);
    return bad ? cpw_nonfinite_refused(c, t, vrs, n) : 0; /* the hot path: no formatting */
}

/* Error helpers writing "`name` must be <allowed>, got <value>" (cpmodel.errors style). */
void cpw_param_error(char *err, size_t n, const char *name, double value, const char *allowed,
                     const char *detail);
void cpw_param_error_int(char *err, size_t n, const char *name, int value, const char *allowed);
/* cpmodel._validation.check_finite / check_positive / check_nonnegative / check_in_range:
 * 0 if fine, else 1 with the message in err. */
int cpw_check_finite(double x, const char *name, char *err, size_t n);
int cpw_check_positive(double x, const char *name, const char *unit, char *err, size_t n);
int cpw_check_nonnegative(double x, const char *name, const char *unit, char *err, size_t n);
int cpw_check_in_range(double x, const char *name, double low, double high, const char *unit,
                       char *err, size_t n);

/* ------------------------------------------------------------------ for the FMI adapters */

extern const cpw_variable cpw_variables[CPW_N_VARS];

/* Log an error before an instance exists (instantiate refused). */
void cpw_host_error(const cpw_host *host, const char *instance_name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* A new instance in state Instantiated with the start values, or NULL (reason logged).
 * call: the FMI name of the instantiate call; token: the GUID / instantiation token given;
 * resources: the importer's resource location (may be NULL), a file:// URI if uri is 1
 * (FMI 2.0 fmuResourceLocation: "file:///a/b%20c/resources/", "file:/a/b/resources",
 * "file://localhost/a/b"; percent-escapes decoded), else a path (FMI 3.0 resourcePath). */
cpw_instance *cpw_instantiate(const cpw_host *host, const char *call, const char *name,
                              const char *token, int logging_on, const char *resources,
                              int uri);
/* The local path of a resource location (see cpw_instantiate) written into out (at most n
 * bytes, no trailing '/'); 0 ok, 1 if it is not a local file location or too long. */
int cpw_resource_path(const char *location, int uri, char *out, size_t n);
void cpw_free_instance(cpw_instance *c);
/* The refusals behind the inline checks below (cpw_core.c): they format and log the message
 * and return 0. The checks themselves are inline because every get, set and doStep of a
 * co-simulation step runs them: a refused call is the only one that leaves its fast path. */
int cpw_begin_refused(cpw_instance *c, unsigned mask, unsigned state, const char *call,
                      const char *const *names);
int cpw_get_refused(cpw_instance *c, const unsigned vr[], size_t nvr, const char *label);
int cpw_set_refused(cpw_instance *c, int type, int choice, const unsigned vr[], size_t nvr,
                    const char *label);
int cpw_arrays_refused(cpw_instance *c, const char *call, size_t nvr, const void *vr);
void cpw_initial_unknowns(cpw_instance *c);

/* Start of a call: clear the error flag, check the state against `mask` (fmi2_states.h
 * CPW_M_*); 1 if allowed, else 0 with the message logged. names: state names (NULL: FMI 2). */
static inline int cpw_begin(cpw_instance *c, unsigned mask, const char *call,
                            const char *const *names) {
    unsigned state = (c->phase >= CPW_INSTANTIATED && c->phase <= CPW_ERROR)
                         ? 1u << (unsigned)c->phase : 0u;
    c->error_logged = 0;
    if (mask & state) return 1;
    return cpw_begin_refused(c, mask, state, call, names);
}
/* CPW_STATUS_ERROR if an error was logged during the current call, else CPW_STATUS_OK. */
static inline int cpw_status(const cpw_instance *c) {
    return c->error_logged ? CPW_STATUS_ERROR : CPW_STATUS_OK;
}

/* life cycle; `what` prefixes messages (e.g. "setupExperiment") */
void cpw_setup(cpw_instance *c, double start_time, const char *what);
void cpw_enter_initialization(cpw_instance *c);
void cpw_exit_initialization(cpw_instance *c);
void cpw_terminate(cpw_instance *c);
void cpw_reset(cpw_instance *c);
/* doStep(t, h) with the checks of fmi2_states.h; call: its FMI name */
void cpw_do_step(cpw_instance *c, double t, double h, const char *call);

/* get/set checks: value references of variables of `type`; choice: -1 any, 0 not a choice,
 * 1 a choice (FMI 3.0 Enumeration); label names the call in messages ("Real", "Float64").
 * time_vr: a value reference that reads the FMU's time (FMI 3.0 independent variable), or -1.
 * cpw_check_get logs and returns 0 if one is not readable; cpw_check_set likewise for set. */
static inline int cpw_of_type(unsigned vr, int type, int choice) {
    if (vr >= CPW_N_VARS || cpw_variables[vr].type != type) return 0;
    return choice < 0 || cpw_variables[vr].choice == choice;
}
static inline int cpw_settable(const cpw_instance *c, unsigned vr, int type, int choice) {
    int causality;
    if (!cpw_of_type(vr, type, choice)) return 0;
    causality = cpw_variables[vr].causality;
    if (causality == CPW_INPUT) return 1;
    return causality == CPW_PARAMETER && !c->initialized;
}
static inline int cpw_check_get(cpw_instance *c, int type, int choice, const unsigned vr[],
                                size_t nvr, const char *label, long time_vr) {
    size_t k;
    for (k = 0; k < nvr; ++k)
        if (!cpw_of_type(vr[k], type, choice) &&
            !(time_vr >= 0 && vr[k] == (unsigned long)time_vr))
            return cpw_get_refused(c, vr, nvr, label);
    return 1;
}
static inline int cpw_check_set(cpw_instance *c, int type, int choice, const unsigned vr[],
                                size_t nvr, const char *label) {
    size_t k;
    for (k = 0; k < nvr; ++k)
        if (!cpw_settable(c, vr[k], type, choice))
            return cpw_set_refused(c, type, choice, vr, nvr, label);
    return 1;
}
/* the arrays of a get/set call: logs an error naming `call` and returns 0 if nvr > 0 and vr
 * or values is NULL (nothing is read or written then); 1 if they can be used */
static inline int cpw_check_arrays(cpw_instance *c, const char *call, size_t nvr,
                                   const void *vr, const void *values) {
    if (nvr == 0 || (vr != NULL && values != NULL)) return 1;
    return cpw_arrays_refused(c, call, nvr, vr);
}
/* before reading outputs in initialization mode: compute them from the current values */
static inline void cpw_before_get(cpw_instance *c) {
    if (c->phase == CPW_INIT_MODE) cpw_initial_unknowns(c);
}
/* set String values (validated, copied; nothing set if one is refused); label as above */
void cpw_set_strings(cpw_instance *c, const unsigned vr[], size_t nvr,
                     const char *const value[], const char *label);

/* FMU state; `what` names the call in messages (e.g. "getFMUstate") */
void cpw_state_get(cpw_instance *c, void **state, const char *what);
void cpw_state_set(cpw_instance *c, const void *state, const char *what);
void cpw_state_free(cpw_instance *c, void **state);
void cpw_state_size(cpw_instance *c, const void *state, size_t *size, const char *what);
void cpw_state_serialize(cpw_instance *c, const void *state, unsigned char *out, size_t size,
                         const char *what);
void cpw_state_deserialize(cpw_instance *c, const unsigned char *in, size_t size, void **state,
                           const char *what);

/* ------------------------------------------------------------------ implemented by a model */

extern const size_t cpw_model_private_bytes; /* size of the private data (c->model) */
extern const size_t cpw_model_state_bytes;   /* size of the dynamic state blob */

/* Build the model from the parameter values (validate them, build the plan / matrices).
 * Returns 0, or 1 with "`name` must be ..., got ..." in err (nothing logged), or 2 if the
 * build failed for another reason than a parameter (err says why, e.g. a resource that cannot
 * be loaded). May be called again (rebuild): must release what an earlier build allocated.
 * A model whose cpw_model.h defines CPW_MODEL_KEEPS_BUILD keeps its private data over a
 * reset (the core does not release and clear it; e.g. the biped's settled plant, so that a
 * rebuild with equal parameters is cheap); its cpw_model_build must then start from any
 * earlier state. */
int cpw_model_build(cpw_instance *c, char *err, size_t n);
/* Outputs at c->start_time from the current inputs; 0 ok, else 1 (reason logged). */
int cpw_model_publish_initial(cpw_instance *c);
/* One communication step from t to t + h; 0 ok, else 1 (reason logged, outputs kept). */
int cpw_model_step(cpw_instance *c, double t, double h);
/* Save / restore the dynamic state (cpw_model_state_bytes bytes). */
void cpw_model_save(const cpw_instance *c, void *blob);
void cpw_model_restore(cpw_instance *c, const void *blob);
/* Release what cpw_model_build allocated (the private block itself is freed by the layer). */
void cpw_model_release(cpw_instance *c);
#ifdef CPW_MODEL_HAS_TERMINATE
/* Called by terminate before the state changes (a model that defines CPW_MODEL_HAS_TERMINATE
 * in its cpw_model.h), e.g. to log a summary. */
void cpw_model_terminate(cpw_instance *c);
#endif

#endif /* CPW_CORE_H */
