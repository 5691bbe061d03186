/*
 * cpw_host: a minimal FMI 2.0 co-simulation host in C (no Python anywhere), used by
 * tests/test_native_fmu.py to prove that the native FMUs run on their own, to check them
 * for memory errors and leaks under valgrind, and to time them without any Python overhead.
 * Not part of the FMUs. Build: cc -O2 -std=c99 -o cpw_host cpw_host.c -ldl (Windows, from
 * Linux: x86_64-w64-mingw32-gcc -O2 -std=c99 -o cpw_host.exe cpw_host.c).
 *
 *   cpw_host run <ctrl.so> <ctrl_guid> <plant.so> <plant_guid> <stop> <step> [setting ...]
 *       Closed loop in the DESIGN.md macro-step order (Gauss-Seidel): plant outputs ->
 *       controller inputs -> controller doStep -> controller outputs -> plant inputs -> plant
 *       doStep. A setting is <c|p>:<r|i|b>:<vr>=<value> (start value of the controller or
 *       plant). Writes one CSV row per communication point to stdout: time, the controller's
 *       Real outputs in value-reference order, then the plant's Real outputs; the time per
 *       macro step to stderr ("us_per_step <value>").
 *   cpw_host cycles <lib.so> <guid> <n> <n_steps> <input_vr> [setting ...]
 *       n times: instantiate, initialize (settings applied), n_steps doStep calls, get/set/
 *       serialize/deserialize the FMU state, a NaN on the Real input <input_vr> (doStep must
 *       return fmi2Error), recovery, reset, re-initialize, free. Exit status 0 if every call
 *       returned what it should (a setting's instance letter is x here).
 *
 * The connections are by value reference: the host is given the controller's input value
 * references and the plant's matching output value references in the fixed layout of
 * fmu/interface.py (com_x, com_y, com_vx, com_vy, zmp_x, zmp_y; zmp_cmd_x, zmp_cmd_y).
 */
#define _POSIX_C_SOURCE 200809L
#ifdef _WIN32 /* cross-compiled with mingw-w64 and run under wine (tests/test_win64.py) */
#include <windows.h>
#else
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    void *lib;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2DoStepTYPE *DoStep;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
} fmu_t;

static int n_errors_logged = 0;
static int quiet = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)category;
    if (status >= fmi2Error) ++n_errors_logged;
    if (!quiet) fprintf(stderr, "[%s %d] %s\n", name, (int)status, message);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void die(const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(2);
}

#ifdef _WIN32
#define dlclose(lib) FreeLibrary((HMODULE)(lib))
static void *sym(void *lib, const char *name) {
    void *p = (void *)GetProcAddress((HMODULE)lib, name);
    if (p == NULL) die("missing symbol %s", name);
    return p;
}

static void load(fmu_t *f, const char *path) {
    f->lib = (void *)LoadLibraryA(path);
    if (f->lib == NULL) die("LoadLibrary %s: error %lu", path, (unsigned long)GetLastError());
#else
static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) die("missing symbol %s", name);
    return p;
}

static void load(fmu_t *f, const char *path) {
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (f->lib == NULL) die("dlopen %s: %s", path, dlerror());
#endif
#define LOAD(name) *(void **)(&f->name) = sym(f->lib, "fmi2" #name)
    LOAD(Instantiate);
    LOAD(FreeInstance);
    LOAD(SetupExperiment);
    LOAD(EnterInitializationMode);
    LOAD(ExitInitializationMode);
    LOAD(Terminate);
    LOAD(Reset);
    LOAD(GetReal);
    LOAD(SetReal);
    LOAD(GetInteger);
    LOAD(SetInteger);
    LOAD(SetBoolean);
    LOAD(DoStep);
    LOAD(GetFMUstate);
    LOAD(SetFMUstate);
    LOAD(FreeFMUstate);
    LOAD(SerializedFMUstateSize);
    LOAD(SerializeFMUstate);
    LOAD(DeSerializeFMUstate);
#undef LOAD
}

#define CHECK(expr, want)                                                              \
    do {                                                                               \
        fmi2Status st_ = (expr);                                                       \
        if (st_ != (want)) die("%s:%d: %s returned %d, expected %d", __FILE__, __LINE__, \
                               #expr, (int)st_, (int)(want));                          \
    } while (0)

/* apply the settings of one instance ('c' or 'p') */
static void apply(fmu_t *f, fmi2Component c, char who, int argc, char **argv) {
    int k;
    for (k = 0; k < argc; ++k) {
        char inst, type;
        unsigned vr;
        char value[64];
        if (sscanf(argv[k], "%c:%c:%u=%63s", &inst, &type, &vr, value) != 4)
            die("bad setting %s", argv[k]);
        if (inst != who) continue;
        if (type == 'r') {
            fmi2Real x = strtod(value, NULL);
            CHECK(f->SetReal(c, &vr, 1, &x), fmi2OK);
        } else if (type == 'i') {
            fmi2Integer x = atoi(value);
            CHECK(f->SetInteger(c, &vr, 1, &x), fmi2OK);
        } else {
            fmi2Boolean x = atoi(value) != 0;
            CHECK(f->SetBoolean(c, &vr, 1, &x), fmi2OK);
        }
    }
}

/* value references of the interface (fmu/interface.py order) */
static const fmi2ValueReference CTRL_IN[6] = {0, 1, 2, 3, 4, 5};       /* com..., zmp_x/y */
static const fmi2ValueReference CTRL_REAL_OUT[17] = {6,  7,  8,  9,  10, 11, 12, 13, 14,
                                                     15, 16, 17, 18, 19, 20, 21, 22};
static const fmi2ValueReference CTRL_INT_OUT[2] = {23, 24};            /* support, step_index */
static const fmi2ValueReference PLANT_OUT[8] = {0, 1, 2, 3, 4, 5, 8, 9}; /* com, vel, zmp, cp */
static const fmi2ValueReference PLANT_IN[2] = {6, 7};                  /* zmp_cmd_x/y */
static const fmi2ValueReference CTRL_CMD[2] = {6, 7};                  /* zmp_cmd_x/y */

static double now(void) {
#ifdef _WIN32
    LARGE_INTEGER c, f;
    QueryPerformanceCounter(&c);
    QueryPerformanceFrequency(&f);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

static int run(int argc, char **argv) {
    fmu_t fc, fp;
    fmi2Component c, p;
    double stop, h, y[8], u[17], cmd[2], t0, t1;
    fmi2Integer iv[2];
    long k, n;
    int j;
    if (argc < 6) die("usage: cpw_host run ctrl.so guid plant.so guid stop step [settings]");
    load(&fc, argv[0]);
    load(&fp, argv[2]);
    stop = strtod(argv[4], NULL);
    h = strtod(argv[5], NULL);
    c = fc.Instantiate("controller", fmi2CoSimulation, argv[1], "", &CALLBACKS, fmi2False,
                       fmi2False);
    p = fp.Instantiate("plant", fmi2CoSimulation, argv[3], "", &CALLBACKS, fmi2False,
                       fmi2False);
    if (c == NULL || p == NULL) die("fmi2Instantiate failed");
    CHECK(fp.SetupExperiment(p, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    CHECK(fc.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    /* plants first, then the controller with the plant's initial outputs */
    CHECK(fp.EnterInitializationMode(p), fmi2OK);
    apply(&fp, p, 'p', argc - 6, argv + 6);
    CHECK(fp.ExitInitializationMode(p), fmi2OK);
    CHECK(fc.EnterInitializationMode(c), fmi2OK);
    apply(&fc, c, 'c', argc - 6, argv + 6);
    CHECK(fp.GetReal(p, PLANT_OUT, 6, y), fmi2OK);
    CHECK(fc.SetReal(c, CTRL_IN, 6, y), fmi2OK);
    CHECK(fc.ExitInitializationMode(c), fmi2OK);
    n = (long)(stop / h + 0.5) + 1;
    t0 = now();
    for (k = 0; k < n; ++k) {
        double t = (double)k * h;
        CHECK(fp.GetReal(p, PLANT_OUT, 8, y), fmi2OK);
        CHECK(fc.SetReal(c, CTRL_IN, 6, y), fmi2OK);
        CHECK(fc.DoStep(c, t, h, fmi2True), fmi2OK);
        CHECK(fc.GetReal(c, CTRL_REAL_OUT, 17, u), fmi2OK);
        CHECK(fc.GetInteger(c, CTRL_INT_OUT, 2, iv), fmi2OK);
        if (!quiet) {
            printf("%.17g", t);
            for (j = 0; j < 17; ++j) printf(",%.17g", u[j]);
            for (j = 0; j < 8; ++j) printf(",%.17g", y[j]);
            printf(",%d,%d\n", (int)iv[0], (int)iv[1]);
        }
        cmd[0] = u[0], cmd[1] = u[1];
        (void)CTRL_CMD;
        CHECK(fp.SetReal(p, PLANT_IN, 2, cmd), fmi2OK);
        CHECK(fp.DoStep(p, t, h, fmi2True), fmi2OK);
    }
    t1 = now();
    fprintf(stderr, "us_per_step %.4f\n", 1e6 * (t1 - t0) / (double)n);
    CHECK(fc.Terminate(c), fmi2OK);
    CHECK(fp.Terminate(p), fmi2OK);
    fc.FreeInstance(c);
    fp.FreeInstance(p);
    dlclose(fc.lib);
    dlclose(fp.lib);
    return 0;
}

static int cycles(int argc, char **argv) {
    fmu_t f;
    long n, k, m, n_steps;
    double h = 0.001;
    fmi2ValueReference bad_vr;
    if (argc < 5) die("usage: cpw_host cycles lib.so guid n n_steps input_vr [settings]");
    load(&f, argv[0]);
    n = atol(argv[2]);
    n_steps = atol(argv[3]);
    bad_vr = (fmi2ValueReference)atol(argv[4]);
    quiet = 1;
    for (k = 0; k < n; ++k) {
        fmi2FMUstate s = NULL, s2 = NULL;
        size_t size;
        fmi2Byte *buf;
        double zero = 0.0, bad = strtod("nan", NULL);
        double t_next = (double)(n_steps + 1) * h;
        fmi2Component c = f.Instantiate("cycle", fmi2CoSimulation, argv[1], "", &CALLBACKS,
                                        fmi2False, k % 2 == 0);
        if (c == NULL) die("fmi2Instantiate failed in cycle %ld", k);
        CHECK(f.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        CHECK(f.EnterInitializationMode(c), fmi2OK);
        apply(&f, c, 'x', argc - 5, argv + 5);
        CHECK(f.ExitInitializationMode(c), fmi2OK);
        for (m = 0; m < n_steps; ++m) CHECK(f.DoStep(c, (double)m * h, h, fmi2False), fmi2OK);
        CHECK(f.GetFMUstate(c, &s), fmi2OK);
        CHECK(f.GetFMUstate(c, &s), fmi2OK); /* reuse the same state */
        CHECK(f.SerializedFMUstateSize(c, s, &size), fmi2OK);
        buf = (fmi2Byte *)malloc(size);
        CHECK(f.SerializeFMUstate(c, s, buf, size), fmi2OK);
        CHECK(f.DeSerializeFMUstate(c, buf, size, &s2), fmi2OK);
        free(buf);
        CHECK(f.DoStep(c, (double)n_steps * h, h, fmi2False), fmi2OK);
        CHECK(f.SetFMUstate(c, s2), fmi2OK);
        CHECK(f.DoStep(c, (double)n_steps * h, h, fmi2False), fmi2OK);
        CHECK(f.FreeFMUstate(c, &s), fmi2OK);
        CHECK(f.FreeFMUstate(c, &s2), fmi2OK);
        /* errors are errors, not crashes: a NaN input refuses the step, then it recovers */
        CHECK(f.SetReal(c, &bad_vr, 1, &bad), fmi2OK);
        CHECK(f.DoStep(c, t_next, h, fmi2False), fmi2Error);
        CHECK(f.SetReal(c, &bad_vr, 1, &zero), fmi2OK);
        CHECK(f.DoStep(c, t_next, h, fmi2False), fmi2OK);
        CHECK(f.Reset(c), fmi2OK);
        CHECK(f.SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        CHECK(f.EnterInitializationMode(c), fmi2OK);
        CHECK(f.ExitInitializationMode(c), fmi2OK);
        CHECK(f.DoStep(c, 0.0, h, fmi2False), fmi2OK);
        CHECK(f.Terminate(c), fmi2OK);
        f.FreeInstance(c);
    }
    dlclose(f.lib);
    return 0;
}

int main(int argc, char **argv) {
    if (argc >= 2 && strcmp(argv[1], "run") == 0) return run(argc - 2, argv + 2);
    if (argc >= 2 && strcmp(argv[1], "cycles") == 0) return cycles(argc - 2, argv + 2);
    if (argc >= 2 && strcmp(argv[1], "time") == 0) {
        quiet = 1;
        return run(argc - 2, argv + 2);
    }
    die("usage: cpw_host run|time|cycles ...");
    return 2;
}
