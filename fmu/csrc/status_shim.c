/* cpwalk FMI 2.0 layer around the pythonfmu 0.7.0 export library (built by fmu/build.py).
 *
 * This library is the FMU's binary (binaries/linux64/<id>.so); it loads the original pythonfmu
 * library (<id>CPW_REAL_SUFFIX.so in the same folder) and forwards every FMI function, adding
 * what pythonfmu lacks:
 *
 * 1. Status. pythonfmu maps every Python exception to fmi2Fatal and do_step() -> False to
 *    fmi2Discard; it cannot return fmi2Error. The shim returns fmi2Error from any call during
 *    which the slave logged a message with status fmi2Error. The real library always gets
 *    loggingOn = fmi2True, so that error messages reach the shim; the shim forwards messages
 *    to the importer's logger when the importer enabled logging (and the category matches),
 *    and always warnings and errors.
 * 2. The FMI 2.0 state machine and the communication-step checks of fmu/native/fmi2_states.h
 *    (the same definition as the native FMUs): a call in a state that does not allow it, a
 *    non-finite or non-positive step size, or a communication point that is not the FMU's
 *    time is refused with fmi2Error and a logged message before pythonfmu sees it.
 *    fmi2Instantiate checks the instance name (non-empty), the FMU type (co-simulation) and
 *    the GUID (from <id>.guid beside this library, written by fmu/build.py with the GUID of
 *    modelDescription.xml; else from modelDescription.xml two folders up).
 * 3. FMU states. The shim's fmi2FMUstate wraps pythonfmu's (a Python object) with the FMI
 *    state and the time, so a restored state restores both. A serialized state is a header
 *    (magic "CPWP", format version, model identifier, GUID, state, time, payload size, CRC-32
 *    of header and payload) followed by pythonfmu's JSON bytes. fmi2DeSerializeFMUstate checks
 *    all of it BEFORE pythonfmu decodes anything, so a malformed, truncated, foreign or
 *    corrupted blob gives fmi2Error with a message and never reaches pythonfmu's fmi2Fatal
 *    path (whose later fmi2FreeInstance segfaults in pythonfmu 0.7.0:
 *    PySlaveInstance::~PySlaveInstance -> clearLogBuffer -> PyUnicode_AsEncodedString(NULL)).
 *    Should pythonfmu still return fmi2Fatal from any call, the shim marks the instance dead:
 *    every later call is refused with fmi2Error, and fmi2FreeInstance frees only the shim's
 *    part (the pythonfmu instance is leaked rather than destroyed into a crash).
 * 4. Exit. It works around a use-after-free of pythonfmu 0.7.0 at process exit: the static
 *    `std::shared_ptr<PyState> pyState` is destroyed by the exit handlers, then the library's
 *    destructor `onLibraryUnload` assigns to it again (finalizePythonInterpreter), corrupting
 *    the heap ("corrupted double-linked list" aborts at exit). The shim pins itself and
 *    registers an exit handler, run before that static destructor, that calls
 *    finalizePythonInterpreter, so the shared_ptr is already empty when it is destroyed.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_states.h"

#ifndef CPW_REAL_SUFFIX
#define CPW_REAL_SUFFIX "_pythonfmu"
#endif

#define EXPORT __attribute__((visibility("default")))
#define MSG_LEN 1024

typedef struct {
    fmi2Component real;
    fmi2CallbackFunctions host; /* the importer's callbacks */
    fmi2CallbackFunctions mine; /* what the real library sees (outlives the instance) */
    fmi2Boolean host_logging;
    size_t n_categories;
    char **categories;
    int error_logged;
    char *name;
    unsigned state;  /* CPW_ST_* */
    double start_time;
    double time;     /* the FMU's communication time [s] */
    int dead;        /* pythonfmu returned fmi2Fatal: the real instance must not be used */
    char last_error[512];
    char failed[512]; /* why initialization failed (state Error) */
} Shim;

/* the shim's fmi2FMUstate */
#define STATE_MAGIC 0x50575043u /* "CPWP" */
typedef struct {
    uint32_t magic;
    fmi2FMUstate real;
    unsigned state;
    double start_time, time;
    char failed[512];
} ShimState;

/* header of a serialized state (followed by pythonfmu's bytes) */
#define BLOB_VERSION 1u
typedef struct {
    uint32_t magic; /* STATE_MAGIC */
    uint32_t version;
    uint32_t header_bytes;
    uint32_t payload_bytes;
    uint32_t crc; /* CRC-32 of header (crc = 0) and payload */
    uint32_t state;
    double start_time, time;
    char model[64];
    char guid[64];
    char failed[512];
} BlobHeader;

#define REAL_FUNCTIONS(X) \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance) \
    X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) \
    X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) \
    X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) \
    X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate) \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives) \
    X(DoStep) X(CancelStep) X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) \
    X(GetBooleanStatus) X(GetStringStatus)

static struct {
#define DECLARE(name) fmi2##name##TYPE* name;
    REAL_FUNCTIONS(DECLARE)
#undef DECLARE
} real;

static void (*real_finalize)(void) = NULL;
static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char load_error[1024] = "";
static char model_id[64] = "";  /* the library's name without ".so" */
static char model_guid[64] = ""; /* from ../../modelDescription.xml */

static void release_python_state(void)
{
    if (real_finalize != NULL) real_finalize();
}

/* the GUID from <id>.guid beside this library (written by fmu/build.py); 0 if found */
static int read_guid_file(const char *path)
{
    size_t n;
    FILE *f = fopen(path, "rb");
    if (f == NULL) return 1;
    n = fread(model_guid, 1, sizeof model_guid - 1, f);
    fclose(f);
    model_guid[n] = '\0';
    while (n > 0 && (model_guid[n - 1] == '\n' || model_guid[n - 1] == '\r'))
        model_guid[--n] = '\0';
    return n == 0;
}

/* the guid attribute of modelDescription.xml (path given); 0 if found */
static int read_guid(const char *xml_path)
{
    char buf[16384];
    size_t n;
    const char *p, *q;
    FILE *f = fopen(xml_path, "rb");
    if (f == NULL) return 1;
    n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    p = strstr(buf, "<fmiModelDescription");
    if (p == NULL) return 1;
    p = strstr(p, " guid=\"");
    if (p == NULL) return 1;
    p += 7;
    q = strchr(p, '"');
    if (q == NULL || (size_t)(q - p) >= sizeof model_guid) return 1;
    memcpy(model_guid, p, (size_t)(q - p));
    model_guid[q - p] = '\0';
    return 0;
}

static void load_real(void)
{
    Dl_info info;
    char path[4096];
    const char *base;
    size_t n, k, len;
    if (!dladdr((void*)&load_real, &info) || info.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "cpwalk shim: cannot locate its own library");
        return;
    }
    n = strlen(info.dli_fname);
    if (n < 3 || n + 32 > sizeof path || strcmp(info.dli_fname + n - 3, ".so") != 0) {
        snprintf(load_error, sizeof load_error, "cpwalk shim: unexpected library name %.900s",
                 info.dli_fname);
        return;
    }
    base = strrchr(info.dli_fname, '/');
    base = base != NULL ? base + 1 : info.dli_fname;
    len = strlen(base) - 3;
    if (len >= sizeof model_id) len = sizeof model_id - 1;
    memcpy(model_id, base, len);
    model_id[len] = '\0';
    /* <fmu>/binaries/<platform>/<id>.guid, else <fmu>/modelDescription.xml */
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, ".guid");
    if (read_guid_file(path) == 0) goto guid_found;
    memcpy(path, info.dli_fname, n + 1);
    for (k = 0; k < 3; ++k) {
        char *slash = strrchr(path, '/');
        if (slash == NULL) break;
        *slash = '\0';
    }
    if (k < 3 || strlen(path) + 32 > sizeof path) {
        snprintf(load_error, sizeof load_error, "cpwalk shim: %.900s is not inside an FMU",
                 info.dli_fname);
        return;
    }
    strcat(path, "/modelDescription.xml");
    if (read_guid(path) != 0) {
        snprintf(load_error, sizeof load_error,
                 "cpwalk shim: cannot read the FMU's GUID (%.900s)", path);
        return;
    }
guid_found:
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, CPW_REAL_SUFFIX ".so");
    void* h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (h == NULL) {
        snprintf(load_error, sizeof load_error, "cpwalk shim: %.900s", dlerror());
        return;
    }
#define LOAD(name)                                                                \
    real.name = (fmi2##name##TYPE*)dlsym(h, "fmi2" #name);                        \
    if (real.name == NULL) {                                                      \
        snprintf(load_error, sizeof load_error,                                   \
                 "cpwalk shim: fmi2" #name " missing in %.900s", path);           \
        return;                                                                   \
    }
    REAL_FUNCTIONS(LOAD)
#undef LOAD
    /* pin the shim: the exit handler below must stay valid until the process exits */
    dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
    real_finalize = (void (*)(void))dlsym(h, "finalizePythonInterpreter");
    if (real_finalize != NULL) atexit(release_python_state);
}

static int category_enabled(const Shim* s, fmi2String category)
{
    if (!s->host_logging) return 0;
    if (s->n_categories == 0) return 1;
    if (category == NULL) return 0;
    for (size_t i = 0; i < s->n_categories; ++i)
        if (strcmp(s->categories[i], category) == 0) return 1;
    return 0;
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName,
                        fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Shim* s = (Shim*)env;
    char small[1024];
    char* buf = small;
    va_list args;
    int len;
    if (message == NULL) message = "";
    va_start(args, message);
    len = vsnprintf(small, sizeof small, message, args);
    va_end(args);
    if (status >= fmi2Error) {
        s->error_logged = 1;
        snprintf(s->last_error, sizeof s->last_error, "%.500s", small);
    }
    if (s->host.logger == NULL) return;
    if (status < fmi2Warning && !category_enabled(s, category)) return;
    if (len >= (int)sizeof small) {
        char* big = (char*)malloc((size_t)len + 1);
        if (big != NULL) {
            va_start(args, message);
            vsnprintf(big, (size_t)len + 1, message, args);
            va_end(args);
            buf = big;
        }
    }
    s->host.logger(s->host.componentEnvironment, instanceName, status, category, "%s", buf);
    if (buf != small) free(buf);
}

/* log an error of the shim itself (always forwarded) */
static void shim_error(Shim* s, const char* fmt, ...)
{
    char msg[MSG_LEN];
    va_list args;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    s->error_logged = 1;
    if (s->host.logger != NULL)
        s->host.logger(s->host.componentEnvironment, s->name, fmi2Error, "logStatusError",
                       "%s", msg);
}

static fmi2Status finish(Shim* s, fmi2Status status)
{
    if (status == fmi2Fatal) {
        s->dead = 1; /* pythonfmu dropped its Python objects: never call it again */
        status = fmi2Error;
    }
    if (s->error_logged && status < fmi2Error) status = fmi2Error;
    s->error_logged = 0;
    return status;
}

/* the state machine, before anything is forwarded; 1 if the call may proceed */
static int allowed(Shim* s, cpw_call call)
{
    char msg[MSG_LEN];
    s->error_logged = 0;
    if (s->dead && call != CPW_CALL_FreeInstance) {
        shim_error(s, "%s: %s refused: the instance failed fatally earlier (%s); only "
                   "fmi2FreeInstance is possible", model_id, cpw_call_names[call],
                   s->last_error);
        return 0;
    }
    if (cpw_call_allowed(call, s->state, model_id, msg, sizeof msg)) return 1;
    if (s->state == CPW_ST_ERROR && s->failed[0] != '\0')
        shim_error(s, "%s: initialization failed: %s", msg, s->failed);
    else
        shim_error(s, "%s", msg);
    return 0;
}

#define S ((Shim*)c)
#define BEGIN(call)                                                   \
    if (c == NULL) return fmi2Error;                                  \
    if (!allowed(S, CPW_CALL_##call)) { S->error_logged = 0; return fmi2Error; }
#define CALL(expr) (S->error_logged = 0, finish(S, (expr)))

EXPORT const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
EXPORT const char* fmi2GetVersion(void) { return fmi2Version; }

static void host_error(const fmi2CallbackFunctions* functions, fmi2String instanceName,
                       const char* fmt, ...)
{
    char msg[MSG_LEN];
    va_list args;
    if (functions == NULL || functions->logger == NULL) return;
    va_start(args, fmt);
    vsnprintf(msg, sizeof msg, fmt, args);
    va_end(args);
    functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                      fmi2Error, "logStatusError", "%s", msg);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions* functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Shim* s;
    pthread_once(&load_once, load_real);
    if (load_error[0] != '\0') {
        host_error(functions, instanceName, "%s", load_error);
        return NULL;
    }
    if (instanceName == NULL || instanceName[0] == '\0') {
        host_error(functions, "", "%s: fmi2Instantiate: instanceName must be a non-empty "
                   "string", model_id);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        host_error(functions, instanceName, "%s: fmi2Instantiate: fmuType must be "
                   "fmi2CoSimulation (%d), got %d: this FMU supports co-simulation only",
                   model_id, (int)fmi2CoSimulation, (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, model_guid) != 0) {
        host_error(functions, instanceName, "%s: fmi2Instantiate: GUID %.200s does not match "
                   "the FMU's %s", model_id, fmuGUID != NULL ? fmuGUID : "(null)", model_guid);
        return NULL;
    }
    if (fmuResourceLocation == NULL) {
        host_error(functions, instanceName, "%s: fmi2Instantiate: fmuResourceLocation must "
                   "not be NULL (the slave script is in resources/)", model_id);
        return NULL;
    }
    s = (Shim*)calloc(1, sizeof(Shim));
    if (s == NULL) return NULL;
    s->name = strdup(instanceName);
    if (s->name == NULL) {
        free(s);
        return NULL;
    }
    if (functions) s->host = *functions;
    s->mine = s->host;
    s->mine.logger = shim_logger;
    s->mine.componentEnvironment = s;
    s->host_logging = loggingOn;
    s->state = CPW_ST_INSTANTIATED;
    s->real = real.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &s->mine,
                               visible, fmi2True);
    if (s->real == NULL) {
        free(s->name);
        free(s);
        return NULL;
    }
    s->error_logged = 0;
    return s;
}

static void free_categories(Shim* s)
{
    for (size_t i = 0; i < s->n_categories; ++i) free(s->categories[i]);
    free(s->categories);
    s->categories = NULL;
    s->n_categories = 0;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    if (!S->dead) real.FreeInstance(S->real);
    free_categories(S);
    free(S->name);
    free(S);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                      const fmi2String categories[])
{
    BEGIN(SetDebugLogging);
    if (n > 0 && categories == NULL) {
        shim_error(S, "%s: fmi2SetDebugLogging: categories must not be NULL", model_id);
        return finish(S, fmi2Error);
    }
    free_categories(S);
    S->host_logging = loggingOn;
    if (n > 0) {
        S->categories = (char**)calloc(n, sizeof(char*));
        if (S->categories == NULL) return fmi2Error;
        for (size_t i = 0; i < n; ++i) {
            S->categories[i] = strdup(categories[i] ? categories[i] : "");
            if (S->categories[i] == NULL) return fmi2Error;
            S->n_categories = i + 1;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    fmi2Status st;
    BEGIN(SetupExperiment);
    st = CALL(real.SetupExperiment(S->real, toleranceDefined, tolerance, startTime,
                                   stopTimeDefined, stopTime));
    if (st <= fmi2Warning) S->start_time = startTime;
    return st;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    fmi2Status st;
    BEGIN(EnterInitializationMode);
    st = CALL(real.EnterInitializationMode(S->real));
    if (st <= fmi2Warning) S->state = CPW_ST_INIT_MODE;
    return st;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmi2Status st;
    BEGIN(ExitInitializationMode);
    S->last_error[0] = '\0';
    st = CALL(real.ExitInitializationMode(S->real));
    if (st <= fmi2Warning) {
        S->state = CPW_ST_STEP_COMPLETE;
        S->time = S->start_time;
        S->failed[0] = '\0';
    } else {
        S->state = CPW_ST_ERROR;
        snprintf(S->failed, sizeof S->failed, "%s", S->last_error);
    }
    return st;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    fmi2Status st;
    BEGIN(Terminate);
    st = CALL(real.Terminate(S->real));
    if (st <= fmi2Error) S->state = CPW_ST_TERMINATED;
    return st;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    fmi2Status st;
    BEGIN(Reset);
    st = CALL(real.Reset(S->real));
    if (st <= fmi2Warning) {
        S->state = CPW_ST_INSTANTIATED;
        S->time = S->start_time = 0.0;
        S->failed[0] = '\0';
    }
    return st;
}

#define GETSET(Name, T)                                                                \
    EXPORT fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[],    \
                                    size_t nvr, T value[])                             \
    {                                                                                  \
        BEGIN(Get##Name);                                                              \
        if (nvr > 0 && (vr == NULL || value == NULL)) {                                \
            shim_error(S, "%s: fmi2Get" #Name ": vr and value must not be NULL",       \
                       model_id);                                                      \
            return finish(S, fmi2Error);                                               \
        }                                                                              \
        return CALL(real.Get##Name(S->real, vr, nvr, value));                          \
    }                                                                                  \
    EXPORT fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[],    \
                                    size_t nvr, const T value[])                       \
    {                                                                                  \
        BEGIN(Set##Name);                                                              \
        if (nvr > 0 && (vr == NULL || value == NULL)) {                                \
            shim_error(S, "%s: fmi2Set" #Name ": vr and value must not be NULL",       \
                       model_id);                                                      \
            return finish(S, fmi2Error);                                               \
        }                                                                              \
        return CALL(real.Set##Name(S->real, vr, nvr, value));                          \
    }
GETSET(Real, fmi2Real)
GETSET(Integer, fmi2Integer)
GETSET(Boolean, fmi2Boolean)

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[])
{
    BEGIN(GetString);
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        shim_error(S, "%s: fmi2GetString: vr and value must not be NULL", model_id);
        return finish(S, fmi2Error);
    }
    return CALL(real.GetString(S->real, vr, nvr, value));
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[])
{
    BEGIN(SetString);
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        shim_error(S, "%s: fmi2SetString: vr and value must not be NULL", model_id);
        return finish(S, fmi2Error);
    }
    for (size_t i = 0; i < nvr; ++i)
        if (value[i] == NULL) {
            shim_error(S, "%s: fmi2SetString: value[%u] is NULL", model_id, (unsigned)i);
            return finish(S, fmi2Error);
        }
    return CALL(real.SetString(S->real, vr, nvr, value));
}

/* ------------------------------------------------------------------ FMU state */

static int is_state(const void* p) { return p != NULL && ((const ShimState*)p)->magic == STATE_MAGIC; }

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    ShimState* ss;
    fmi2Status st;
    BEGIN(GetFMUstate);
    if (state == NULL || (*state != NULL && !is_state(*state))) {
        shim_error(S, "%s: fmi2GetFMUstate: FMUstate must point to NULL or to a state of "
                   "this FMU", model_id);
        return finish(S, fmi2Error);
    }
    ss = (ShimState*)*state;
    if (ss == NULL) {
        ss = (ShimState*)calloc(1, sizeof *ss);
        if (ss == NULL) {
            shim_error(S, "%s: fmi2GetFMUstate: out of memory", model_id);
            return finish(S, fmi2Error);
        }
        ss->magic = STATE_MAGIC;
    }
    {
        fmi2FMUstate fresh = NULL;
        st = CALL(real.GetFMUstate(S->real, &fresh));
        if (st > fmi2Warning || fresh == NULL) {
            if (*state == NULL) free(ss);
            return st > fmi2Warning ? st : fmi2Error;
        }
        if (ss->real != NULL) {
            fmi2Status ignored = real.FreeFMUstate(S->real, &ss->real);
            (void)ignored;
        }
        ss->real = fresh;
    }
    ss->state = S->state;
    ss->start_time = S->start_time;
    ss->time = S->time;
    memcpy(ss->failed, S->failed, sizeof ss->failed);
    *state = ss;
    return st;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    ShimState* ss = (ShimState*)state;
    fmi2Status st;
    BEGIN(SetFMUstate);
    if (!is_state(ss) || ss->real == NULL) {
        shim_error(S, "%s: fmi2SetFMUstate: not a state of this FMU; instance unchanged",
                   model_id);
        return finish(S, fmi2Error);
    }
    st = CALL(real.SetFMUstate(S->real, ss->real));
    if (st <= fmi2Warning) {
        S->state = ss->state;
        S->start_time = ss->start_time;
        S->time = ss->time;
        memcpy(S->failed, ss->failed, sizeof S->failed);
    }
    return st;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state)
{
    ShimState* ss;
    fmi2Status st = fmi2OK;
    BEGIN(FreeFMUstate);
    if (state == NULL || *state == NULL) return fmi2OK;
    ss = (ShimState*)*state;
    if (!is_state(ss)) {
        shim_error(S, "%s: fmi2FreeFMUstate: not a state of this FMU", model_id);
        return finish(S, fmi2Error);
    }
    if (ss->real != NULL) st = CALL(real.FreeFMUstate(S->real, &ss->real));
    ss->magic = 0;
    free(ss);
    *state = NULL;
    return st;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size)
{
    ShimState* ss = (ShimState*)state;
    size_t n = 0;
    fmi2Status st;
    BEGIN(SerializedFMUstateSize);
    if (size == NULL || !is_state(ss)) {
        shim_error(S, "%s: fmi2SerializedFMUstateSize: need a state of this FMU and a size "
                   "pointer", model_id);
        return finish(S, fmi2Error);
    }
    st = CALL(real.SerializedFMUstateSize(S->real, ss->real, &n));
    if (st <= fmi2Warning) *size = sizeof(BlobHeader) + n;
    return st;
}

static uint32_t blob_crc(const BlobHeader* h, const fmi2Byte* payload)
{
    BlobHeader tmp = *h;
    unsigned long crc;
    tmp.crc = 0;
    crc = cpw_crc32(0, (const unsigned char*)&tmp, sizeof tmp);
    crc = cpw_crc32(crc, (const unsigned char*)payload, h->payload_bytes);
    return (uint32_t)crc;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state,
                                        fmi2Byte serializedState[], size_t size)
{
    ShimState* ss = (ShimState*)state;
    BlobHeader h;
    size_t n = 0;
    fmi2Status st;
    BEGIN(SerializeFMUstate);
    if (serializedState == NULL || !is_state(ss)) {
        shim_error(S, "%s: fmi2SerializeFMUstate: need a state of this FMU and a buffer",
                   model_id);
        return finish(S, fmi2Error);
    }
    st = CALL(real.SerializedFMUstateSize(S->real, ss->real, &n));
    if (st > fmi2Warning) return st;
    if (size != sizeof h + n || n > 0x7fffffffu) {
        shim_error(S, "%s: fmi2SerializeFMUstate: size must be %u bytes "
                   "(fmi2SerializedFMUstateSize), got %u", model_id,
                   (unsigned)(sizeof h + n), (unsigned)size);
        return finish(S, fmi2Error);
    }
    st = CALL(real.SerializeFMUstate(S->real, ss->real, serializedState + sizeof h, n));
    if (st > fmi2Warning) return st;
    memset(&h, 0, sizeof h);
    h.magic = STATE_MAGIC;
    h.version = BLOB_VERSION;
    h.header_bytes = (uint32_t)sizeof h;
    h.payload_bytes = (uint32_t)n;
    h.state = ss->state;
    h.start_time = ss->start_time;
    h.time = ss->time;
    snprintf(h.model, sizeof h.model, "%s", model_id);
    snprintf(h.guid, sizeof h.guid, "%s", model_guid);
    memcpy(h.failed, ss->failed, sizeof h.failed);
    h.failed[sizeof h.failed - 1] = '\0';
    h.crc = blob_crc(&h, serializedState + sizeof h);
    memcpy(serializedState, &h, sizeof h);
    return st;
}

/* NULL if the blob is an intact state of this FMU, else why not */
static const char* blob_problem(const fmi2Byte* blob, size_t size, BlobHeader* h)
{
    if (size < sizeof *h) return "too short for a cpwalk state (truncated or foreign)";
    memcpy(h, blob, sizeof *h);
    if (h->magic != STATE_MAGIC) return "not a cpwalk pythonfmu state (bad magic number)";
    if (h->version != BLOB_VERSION || h->header_bytes != sizeof *h)
        return "a state of another cpwalk version";
    if (memchr(h->model, '\0', sizeof h->model) == NULL || strcmp(h->model, model_id) != 0)
        return "a state of another model";
    if (memchr(h->guid, '\0', sizeof h->guid) == NULL || strcmp(h->guid, model_guid) != 0)
        return "a state of another build of this model (GUID differs)";
    if ((size_t)h->payload_bytes != size - sizeof *h) return "wrong size (truncated or padded)";
    if (blob_crc(h, blob + sizeof *h) != h->crc) return "checksum mismatch (corrupted)";
    if (h->state == 0 || (h->state & (h->state - 1)) != 0 || h->state > CPW_ST_ERROR)
        return "invalid FMI state";
    if (!isfinite(h->time) || !isfinite(h->start_time)) return "non-finite time";
    if (memchr(h->failed, '\0', sizeof h->failed) == NULL) return "malformed header";
    return NULL;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                          size_t size, fmi2FMUstate* state)
{
    BlobHeader h;
    ShimState* ss;
    const char* why;
    fmi2FMUstate fresh = NULL;
    fmi2Status st;
    BEGIN(DeSerializeFMUstate);
    if (serializedState == NULL || state == NULL || (*state != NULL && !is_state(*state))) {
        shim_error(S, "%s: fmi2DeSerializeFMUstate: need the serialized bytes and a pointer "
                   "to NULL or to a state of this FMU", model_id);
        return finish(S, fmi2Error);
    }
    why = blob_problem(serializedState, size, &h);
    if (why != NULL) {
        shim_error(S, "%s: fmi2DeSerializeFMUstate: the %u bytes are not a state serialized "
                   "by this FMU: %s; nothing changed", model_id, (unsigned)size, why);
        return finish(S, fmi2Error);
    }
    st = CALL(real.DeSerializeFMUstate(S->real, serializedState + sizeof h, h.payload_bytes,
                                       &fresh));
    if (st > fmi2Warning || fresh == NULL) return st > fmi2Warning ? st : fmi2Error;
    ss = (ShimState*)*state;
    if (ss == NULL) {
        ss = (ShimState*)calloc(1, sizeof *ss);
        if (ss == NULL) {
            fmi2Status ignored = real.FreeFMUstate(S->real, &fresh);
            (void)ignored;
            shim_error(S, "%s: fmi2DeSerializeFMUstate: out of memory", model_id);
            return finish(S, fmi2Error);
        }
        ss->magic = STATE_MAGIC;
    } else if (ss->real != NULL) {
        fmi2Status ignored = real.FreeFMUstate(S->real, &ss->real);
        (void)ignored;
    }
    ss->real = fresh;
    ss->state = h.state;
    ss->start_time = h.start_time;
    ss->time = h.time;
    memcpy(ss->failed, h.failed, sizeof ss->failed);
    *state = ss;
    return st;
}

/* ------------------------------------------------------------------ the rest */

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                               const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown,
                                               const fmi2ValueReference vKnown_ref[],
                                               size_t nKnown, const fmi2Real dvKnown[],
                                               fmi2Real dvUnknown[])
{
    BEGIN(GetDirectionalDerivative);
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown;
    (void)dvUnknown;
    shim_error(S, "%s: directional derivatives are not provided", model_id);
    return finish(S, fmi2Error);
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t nvr, const fmi2Integer order[],
                                              const fmi2Real value[])
{
    BEGIN(SetRealInputDerivatives);
    (void)vr, (void)nvr, (void)order, (void)value;
    shim_error(S, "%s: input derivatives are not supported (canInterpolateInputs=false)",
               model_id);
    return finish(S, fmi2Error);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t nvr, const fmi2Integer order[],
                                               fmi2Real value[])
{
    BEGIN(GetRealOutputDerivatives);
    (void)vr, (void)nvr, (void)order, (void)value;
    shim_error(S, "%s: output derivatives are not provided", model_id);
    return finish(S, fmi2Error);
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    char msg[MSG_LEN];
    fmi2Status st;
    BEGIN(DoStep);
    /* the model's own maximum step (if any) is checked by its slave (e.g. BipedPlant) */
    if (cpw_check_step(model_id, S->time, currentCommunicationPoint, communicationStepSize,
                       INFINITY, msg, sizeof msg)) {
        shim_error(S, "%s", msg);
        return finish(S, fmi2Error);
    }
    st = CALL(real.DoStep(S->real, currentCommunicationPoint, communicationStepSize,
                          noSetFMUStatePriorToCurrentPoint));
    if (st <= fmi2Warning) S->time = currentCommunicationPoint + communicationStepSize;
    return st;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    BEGIN(CancelStep);
    return fmi2Error; /* unreachable: never allowed (doStep is synchronous) */
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value)
{
    BEGIN(GetStatus);
    (void)s, (void)value;
    shim_error(S, "%s: fmi2GetStatus: doStep is synchronous, no status to query", model_id);
    return finish(S, fmi2Error);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value)
{
    BEGIN(GetRealStatus);
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = S->time;
        return fmi2OK;
    }
    shim_error(S, "%s: fmi2GetRealStatus: only fmi2LastSuccessfulTime is provided", model_id);
    return finish(S, fmi2Error);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Integer* value)
{
    BEGIN(GetIntegerStatus);
    (void)s, (void)value;
    shim_error(S, "%s: fmi2GetIntegerStatus: no integer status", model_id);
    return finish(S, fmi2Error);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Boolean* value)
{
    BEGIN(GetBooleanStatus);
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    shim_error(S, "%s: fmi2GetBooleanStatus: only fmi2Terminated is provided", model_id);
    return finish(S, fmi2Error);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                      fmi2String* value)
{
    BEGIN(GetStringStatus);
    (void)s;
    if (value != NULL) *value = "";
    shim_error(S, "%s: fmi2GetStringStatus: no string status", model_id);
    return finish(S, fmi2Error);
}
