/*
 * cpw_host3: a minimal FMI 3.0 co-simulation host in C (no Python anywhere), used by
 * tests/test_native_fmi3.py to prove that the FMI 3.0 native FMUs export every function of
 * fmi3Functions.h and run on their own. Not part of the FMUs.
 * Build: cc -O2 -std=c99 -I fmu/native/fmi3 -o cpw_host3 cpw_host3.c -ldl (Windows, from
 * Linux: x86_64-w64-mingw32-gcc -O2 -std=c99 -I fmu/native/fmi3 -o cpw_host3.exe cpw_host3.c).
 *
 *   cpw_host3 <lib.so> <token> <n_steps> <out_vr> <set_vr> <set_value> <fmi3 function> ...
 *       Resolves every named function with dlsym (exit 2 and "missing <name>" if one is not
 *       exported); checks that fmi3InstantiateModelExchange returns NULL (exit 4);
 *       instantiates a co-simulation instance, sets the Float64 <set_vr> to <set_value> in
 *       Initialization Mode, steps n_steps times at 1 ms, prints the Float64 <out_vr> ("%.17g"),
 *       saves and serializes the FMU state, steps n_steps more (prints the value), then
 *       deserializes the state, restores it, steps n_steps again and prints the value: the
 *       last two lines must be equal (exit 3 if not). Exit 1 if any call fails.
 * The function names are given by the caller (parsed from fmi3Functions.h), so the list is
 * written once, in the standard's header.
 */
#define _POSIX_C_SOURCE 200809L
#ifdef _WIN32 /* cross-compiled with mingw-w64 and run under wine (tests/test_win64.py) */
#include <windows.h>
#define dlopen(path, flags) ((void *)LoadLibraryA(path))
#define dlsym(lib, name) ((void *)GetProcAddress((HMODULE)(lib), (name)))
#define dlclose(lib) FreeLibrary((HMODULE)(lib))
#define dlerror() "LoadLibrary failed"
#else
#include <dlfcn.h>
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d] %s: %s\n", (int)status, category, message);
}

#define CHECK(call)                                                                        \
    do {                                                                                   \
        if ((call) != fmi3OK) {                                                            \
            fprintf(stderr, "failed: %s\n", #call);                                        \
            return 1;                                                                      \
        }                                                                                  \
    } while (0)

static int steps(fmi3DoStepTYPE *step, fmi3Instance inst, int k0, int n) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    for (int k = k0; k < k0 + n; ++k)
        if (step(inst, k * 1e-3, 1e-3, fmi3True, &event, &terminate, &early, &last) != fmi3OK)
            return 1;
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 8) {
        fprintf(stderr, "usage: cpw_host3 lib token n_steps out_vr set_vr set_value names...\n");
        return 1;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    for (int j = 7; j < argc; ++j)
        if (dlsym(lib, argv[j]) == NULL) {
            printf("missing %s\n", argv[j]);
            return 2;
        }
    const char *token = argv[2];
    int n = atoi(argv[3]);
    fmi3ValueReference out_vr = (fmi3ValueReference)strtoul(argv[4], NULL, 10);
    fmi3ValueReference set_vr = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    fmi3Float64 set_value = strtod(argv[6], NULL), y[3];
    fmi3InstantiateModelExchangeTYPE *me =
        (fmi3InstantiateModelExchangeTYPE *)dlsym(lib, "fmi3InstantiateModelExchange");
    fmi3InstantiateCoSimulationTYPE *cs =
        (fmi3InstantiateCoSimulationTYPE *)dlsym(lib, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter =
        (fmi3EnterInitializationModeTYPE *)dlsym(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_init =
        (fmi3ExitInitializationModeTYPE *)dlsym(lib, "fmi3ExitInitializationMode");
    fmi3SetFloat64TYPE *set = (fmi3SetFloat64TYPE *)dlsym(lib, "fmi3SetFloat64");
    fmi3GetFloat64TYPE *get = (fmi3GetFloat64TYPE *)dlsym(lib, "fmi3GetFloat64");
    fmi3DoStepTYPE *step = (fmi3DoStepTYPE *)dlsym(lib, "fmi3DoStep");
    fmi3GetFMUStateTYPE *get_state = (fmi3GetFMUStateTYPE *)dlsym(lib, "fmi3GetFMUState");
    fmi3SetFMUStateTYPE *set_state = (fmi3SetFMUStateTYPE *)dlsym(lib, "fmi3SetFMUState");
    fmi3FreeFMUStateTYPE *free_state = (fmi3FreeFMUStateTYPE *)dlsym(lib, "fmi3FreeFMUState");
    fmi3SerializedFMUStateSizeTYPE *size_of =
        (fmi3SerializedFMUStateSizeTYPE *)dlsym(lib, "fmi3SerializedFMUStateSize");
    fmi3SerializeFMUStateTYPE *serialize =
        (fmi3SerializeFMUStateTYPE *)dlsym(lib, "fmi3SerializeFMUState");
    fmi3DeserializeFMUStateTYPE *deserialize =
        (fmi3DeserializeFMUStateTYPE *)dlsym(lib, "fmi3DeserializeFMUState");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)dlsym(lib, "fmi3FreeInstance");
    if (!me || !cs || !enter || !exit_init || !set || !get || !step || !get_state ||
        !set_state || !free_state || !size_of || !serialize || !deserialize || !free_instance) {
        fprintf(stderr, "a co-simulation function is missing\n");
        return 2;
    }
    if (me("me", token, "", fmi3False, fmi3False, NULL, logger) != NULL) return 4;
    fmi3Instance inst = cs("host3", token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL,
                           0, NULL, logger, NULL);
    if (inst == NULL) return 1;
    CHECK(enter(inst, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(set(inst, &set_vr, 1, &set_value, 1));
    CHECK(exit_init(inst));
    if (steps(step, inst, 0, n)) return 1;
    CHECK(get(inst, &out_vr, 1, &y[0], 1));
    fmi3FMUState state = NULL, restored = NULL;
    size_t size = 0;
    CHECK(get_state(inst, &state));
    CHECK(size_of(inst, state, &size));
    fmi3Byte *blob = (fmi3Byte *)malloc(size);
    if (blob == NULL) return 1;
    CHECK(serialize(inst, state, blob, size));
    CHECK(free_state(inst, &state));
    if (steps(step, inst, n, n)) return 1;
    CHECK(get(inst, &out_vr, 1, &y[1], 1));
    CHECK(deserialize(inst, blob, size, &restored));
    CHECK(set_state(inst, restored));
    CHECK(free_state(inst, &restored));
    free(blob);
    if (steps(step, inst, n, n)) return 1;
    CHECK(get(inst, &out_vr, 1, &y[2], 1));
    printf("%.17g\n%.17g\n%.17g\n", y[0], y[1], y[2]);
    free_instance(inst);
    dlclose(lib);
    return memcmp(&y[1], &y[2], sizeof y[1]) == 0 ? 0 : 3;
}
