/*
 * A test-only FMI 2.0 C host for the native BipedPlant (tests/test_native_biped.py): no
 * Python in the process, for valgrind. Usage:
 *
 *   biped_host LIB GUID RESOURCE_URI CYCLES STEPS VR_COM_X VR_PUSH_FORCE_X
 *
 * Per cycle: instantiate (resource location RESOURCE_URI), initialize, STEPS steps of 1 ms
 * with a push, get/serialize/deserialize/set the FMU state, reset, initialize again (the kept
 * settled plant), STEPS steps, terminate, free. Prints com_x after each STEPS steps.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env, (void)category;
    if (status >= fmi2Error) fprintf(stderr, "[%s] %s\n", name, message);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

#define LOAD(name)                                                                         \
    fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name);                 \
    if (name == NULL) {                                                                    \
        fprintf(stderr, "missing fmi2" #name "\n");                                        \
        return 2;                                                                          \
    }
#define CHECK(call)                                                                        \
    if ((call) != fmi2OK) {                                                                \
        fprintf(stderr, "failed: %s\n", #call);                                            \
        return 3;                                                                          \
    }

int main(int argc, char **argv) {
    void *lib;
    long cycles, steps, k, j;
    if (argc != 8) {
        fprintf(stderr, "usage: biped_host LIB GUID RESOURCE_URI CYCLES STEPS VR_COM_X "
                "VR_PUSH_FORCE_X\n");
        return 1;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(Terminate) LOAD(Reset) LOAD(DoStep) LOAD(GetReal)
    LOAD(SetReal) LOAD(GetFMUstate) LOAD(SetFMUstate) LOAD(FreeFMUstate)
    LOAD(SerializedFMUstateSize) LOAD(SerializeFMUstate) LOAD(DeSerializeFMUstate)
    cycles = strtol(argv[4], NULL, 10);
    steps = strtol(argv[5], NULL, 10);
    for (k = 0; k < cycles; ++k) {
        fmi2Component c = Instantiate("biped", fmi2CoSimulation, argv[2], argv[3], &CALLBACKS,
                                      fmi2False, fmi2False);
        fmi2FMUstate s = NULL, s2 = NULL;
        size_t size = 0;
        char *blob;
        fmi2ValueReference vr_com = (fmi2ValueReference)strtol(argv[6], NULL, 10);
        fmi2ValueReference vr_push = (fmi2ValueReference)strtol(argv[7], NULL, 10);
        fmi2Real com = 0.0, push = 20.0;
        int round;
        if (c == NULL) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 3;
        }
        for (round = 0; round < 2; ++round) {
            CHECK(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
            CHECK(EnterInitializationMode(c));
            CHECK(ExitInitializationMode(c));
            CHECK(SetReal(c, &vr_push, 1, &push));
            for (j = 0; j < steps; ++j) CHECK(DoStep(c, j * 0.001, 0.001, fmi2True));
            CHECK(GetFMUstate(c, &s));
            CHECK(SerializedFMUstateSize(c, s, &size));
            blob = (char *)malloc(size);
            CHECK(SerializeFMUstate(c, s, blob, size));
            CHECK(DeSerializeFMUstate(c, blob, size, &s2));
            CHECK(SetFMUstate(c, s2));
            free(blob);
            CHECK(FreeFMUstate(c, &s));
            CHECK(FreeFMUstate(c, &s2));
            CHECK(GetReal(c, &vr_com, 1, &com));
            printf("%.17g\n", com);
            if (round == 0) CHECK(Reset(c));
        }
        CHECK(Terminate(c));
        FreeInstance(c);
    }
    (void)lib; /* not dlclose: valgrind then still names the leaked blocks' callers */
    return 0;
}
