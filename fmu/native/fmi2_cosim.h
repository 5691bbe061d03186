/*
 * cpwalk native FMUs: the generic FMI 2.0 co-simulation layer (hand-written).
 *
 * fmi2_cosim.c implements every fmi2* function of the co-simulation interface once, for any
 * model; a model (cp_controller.c, lip_plant.c) implements the small cpw_model_* interface
 * below. The variable table (names, value references, types, causalities, start values) is
 * generated from fmu/interface.py into cpw_model.h by fmu/native_build.py, so the value
 * references are those of the pythonfmu FMUs (the position of a variable in
 * fmu.interface.variables_of(model)).
 *
 * Semantics (identical to fmu/_slave_common.py):
 *  - fmi2Instantiate sets the table's start values; parameters are read when initialization
 *    ends (fmi2ExitInitializationMode calls cpw_model_build, then cpw_model_publish_initial
 *    so the outputs are valid at the start time).
 *  - Parameters are fixed: setting one after initialization is refused (fmi2Error).
 *  - Every call during which an error was logged returns fmi2Error; errors and warnings are
 *    always passed to the logger, other messages only when logging is on.
 *  - The FMI 2.0 state machine and the communication-step checks are those of fmi2_states.h
 *    (shared with the pythonfmu status shim): every call is checked against the instance's
 *    state here, once, before any model code runs; doStep(t, h) needs a finite h > 0 and t
 *    equal to the FMU's time (within 1e-6 h); the time is advanced to t + h by this layer
 *    after a successful cpw_model_step. A refused call changes nothing.
 *  - Controllers are sampled-data systems: one doStep computes the outputs from the inputs at
 *    t (one control period) and holds them over the whole communication step, whatever h is.
 *  - fmi2GetFMUstate / fmi2SetFMUstate / serialization save the whole instance: all values,
 *    the time, the life-cycle flags and the model's dynamic state (cpw_model_save); the plan
 *    derived from the parameters is rebuilt on restore only if the parameters differ. A
 *    state is a versioned block with the model's GUID and a CRC-32; a malformed, truncated,
 *    foreign or corrupted one is refused with fmi2Error and leaves the instance unchanged.
 *
 * No allocation happens in fmi2DoStep: everything is allocated when the instance is created
 * and when initialization ends, through the importer's allocateMemory/freeMemory callbacks.
 */
#ifndef CPW_FMI2_COSIM_H
#define CPW_FMI2_COSIM_H

#include <stddef.h>

#include "fmi2Functions.h"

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
} cpw_variable;

#include "cpw_model.h" /* generated: CPW_MODEL_NAME, CPW_MODEL_GUID, CPW_N_VARS, VR_*, table,
                        * CPW_MAX_TEXT_LENGTH (cpmodel.parameters.MAX_TEXT_LENGTH): the longest
                        * String value fmi2SetString accepts [bytes] */

#define CPW_MSG_LEN 1024

/* the FMI 2.0 state of an instance: bit k of fmi2_states.h's CPW_ST_* masks is phase k */
typedef enum {
    CPW_INSTANTIATED = 0,
    CPW_INIT_MODE = 1,
    CPW_STEP_MODE = 2, /* stepComplete */
    CPW_TERMINATED = 3,
    CPW_ERROR = 4 /* initialization failed: reset, setFMUstate, terminate, free, get only */
} cpw_phase;

typedef struct cpw_instance {
    fmi2CallbackFunctions cb; /* a copy of the importer's callbacks */
    char *name;               /* instance name (owned) */
    int logging_on;
    int error_logged;         /* an error was logged during the current call */
    cpw_phase phase;
    int initialized;          /* fmi2ExitInitializationMode succeeded */
    int failed;               /* initialization failed: every step is refused until reset */
    char failed_msg[CPW_MSG_LEN];
    double time;              /* communication time of the outputs [s] */
    double start_time;        /* [s] */
    double r[CPW_N_VARS];     /* Real values, indexed by value reference */
    int i[CPW_N_VARS];        /* Integer and Boolean values, indexed by value reference */
    char *s[CPW_N_VARS];      /* String values (owned copies; NULL = ""), by value reference */
    int s_changed;            /* a String parameter was set since the last build */
    int built;                /* the model was built from the parameter values below */
    double built_r[CPW_N_VARS];
    int built_i[CPW_N_VARS];
    void *model;              /* the model's private data (cpw_model_private_bytes) */
} cpw_instance;

/* ------------------------------------------------------------------ services for models */

/* Log with status fmi2Error (the current call then returns fmi2Error). printf format. */
void cpw_log_error(cpw_instance *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Log with status fmi2OK (only when logging is on). */
void cpw_log_info(cpw_instance *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* The value of a String variable ("" if unset). */
const char *cpw_string(const cpw_instance *c, int vr);
/* Zero-initialised memory from the importer's allocator (NULL if it fails). */
void *cpw_calloc(cpw_instance *c, size_t n, size_t size);
void cpw_free(cpw_instance *c, void *p);
/* Python's repr() of a float (shortest round-trip form: 0.1, 1e-05, 100.0, nan, inf). */
const char *cpw_repr(double x, char *buf, size_t n);

/* Log the non-finite values among the Real variables vrs[0..n-1] as one fmi2Error
 * ("<model>: non-finite input at t = ... s: com_x = nan; step refused, outputs kept").
 * Returns 1 if one was found (the step must be refused), else 0. */
int cpw_reject_nonfinite(cpw_instance *c, double t, const int *vrs, int n);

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

/* ------------------------------------------------------------------ implemented by a model */

extern const size_t cpw_model_private_bytes; /* size of the private data (c->model) */
extern const size_t cpw_model_state_bytes;   /* size of the dynamic state blob */

/* Build the model from the parameter values (validate them, build the plan / matrices).
 * Returns 0, or 1 with "`name` must be ..., got ..." in err (nothing logged). May be called
 * again (rebuild): must release what an earlier build allocated. */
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

#endif /* CPW_FMI2_COSIM_H */
