/* Instances an FMU does not own (tests/test_native_conformance.py, docs/design.md §7.4).
 *
 * Loads the binaries of several native FMUs of one FMI version into one process and hands
 * every function of each FMU that takes an instance pointer: NULL, an instance of that FMU
 * already freed, a live instance of every other FMU, a pointer into unmapped memory and a
 * pointer to a buffer that is no instance. Each call must return Error (FreeInstance: do
 * nothing), write nothing into the caller's buffers, and crash nothing; the foreign instances
 * must then still work in their own FMU. Built with AddressSanitizer and UBSan (the FMU
 * binaries too, or the shipped ones): reading freed or unmapped memory is a report.
 * Prints the functions called ("functions: ..."), then "foreign: N calls ok" and exits 0, or
 * names every mismatch and exits 1.
 * Usage: foreign_host FMI LIBRARY TOKEN [LIBRARY TOKEN ...]; FMU_TEST_RESOURCES_<i> (i from 0,
 * ending in '/'): the resources/ directory of the i-th FMU, for one that reads its data there
 * (a carbody build).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#define MAX_FMUS 5
#define SENTINEL 0xC3 /* every byte of the caller's buffers before and after the calls */

static long calls, mismatches;
static int listing = 1; /* the first pass prints the names of the functions it calls */

static void *need(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        printf("missing export %s\n", name);
        exit(2);
    }
    return f;
}

static void expect(const char *fn, const char *what, int status) {
    calls++;
    if (listing) printf(" %s", fn);
    if (status != 3) {
        mismatches++;
        printf("\n%s(%s) returned %d, expected 3 (Error)\n", fn, what, status);
    }
}

static void void_call(const char *fn) {
    calls++;
    if (listing) printf(" %s", fn);
}

/* The caller's buffers: filled with SENTINEL, checked unchanged afterwards. */
typedef struct {
    double r[8];
    float f[8];
    int32_t i32[8];
    int64_t i64[8];
    uint64_t u64[8];
    unsigned char bytes[256];
    const char *strings[8];
    const unsigned char *binaries[8];
    size_t sizes[8];
    int ints[8];
    void *state;
} buffers;

static buffers buf, pristine;
static const unsigned int VR[4] = {0, 1, 2, 3};
static const char *const CATEGORIES[1] = {"logEvents"};
static char not_an_instance[4096]; /* readable memory that is no instance */

static void check_buffers(const char *fn, const char *what) {
    if (memcmp(&buf, &pristine, sizeof buf) != 0) {
        mismatches++;
        printf("\n%s(%s) wrote into the caller's buffers\n", fn, what);
        buf = pristine;
    }
}

/* ------------------------------------------------------------------ FMI 2 */
static void fmi2_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    (void)env, (void)name, (void)status, (void)category, (void)message;
}
static const fmi2CallbackFunctions FMI2_CALLBACKS = {fmi2_logger, calloc, free, NULL, NULL};

static void *fmi2_new(void *lib, const char *token, const char *resources) {
    static char uri[4200];
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)need(lib, "fmi2Instantiate");
    if (resources) snprintf(uri, sizeof uri, "file://%s", resources);
    return inst("foreign", fmi2CoSimulation, token, resources ? uri : NULL, &FMI2_CALLBACKS,
                fmi2False, fmi2False);
}

/* Call the function name of lib (resolved by F) with the arguments: Error, nothing written. */
#define EXPECT(F, name, ...)                                 \
    do {                                                     \
        expect(#name, what, (int)F(name)(__VA_ARGS__));      \
        check_buffers(#name, what);                          \
    } while (0)
#define F2(name) ((name##TYPE *)need(lib, #name))
#define E2(name, ...) EXPECT(F2, name, __VA_ARGS__)

static void fmi2_all(void *lib, void *c, const char *what) {
    void *dummy = not_an_instance + 64;
    fmi2FMUstate *state = (fmi2FMUstate *)&buf.state;
    fmi2Real *r = buf.r;
    fmi2Boolean *b = (fmi2Boolean *)buf.ints;
    fmi2EventInfo *info = (fmi2EventInfo *)buf.bytes;
    E2(fmi2SetDebugLogging, c, fmi2True, 1, CATEGORIES);
    E2(fmi2SetupExperiment, c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    E2(fmi2EnterInitializationMode, c);
    E2(fmi2ExitInitializationMode, c);
    E2(fmi2Terminate, c);
    E2(fmi2Reset, c);
    E2(fmi2GetReal, c, VR, 2, r);
    E2(fmi2GetInteger, c, VR, 2, buf.ints);
    E2(fmi2GetBoolean, c, VR, 2, b);
    E2(fmi2GetString, c, VR, 2, buf.strings);
    E2(fmi2SetReal, c, VR, 2, r);
    E2(fmi2SetInteger, c, VR, 2, buf.ints);
    E2(fmi2SetBoolean, c, VR, 2, b);
    E2(fmi2SetString, c, VR, 2, buf.strings);
    E2(fmi2GetFMUstate, c, state);
    E2(fmi2SetFMUstate, c, dummy);
    E2(fmi2FreeFMUstate, c, state);
    E2(fmi2SerializedFMUstateSize, c, dummy, buf.sizes);
    E2(fmi2SerializeFMUstate, c, dummy, (fmi2Byte *)buf.bytes, sizeof buf.bytes);
    E2(fmi2DeSerializeFMUstate, c, (const fmi2Byte *)buf.bytes, sizeof buf.bytes, state);
    E2(fmi2GetDirectionalDerivative, c, VR, 1, VR, 1, r, r + 4);
    E2(fmi2EnterEventMode, c);
    E2(fmi2NewDiscreteStates, c, info);
    E2(fmi2EnterContinuousTimeMode, c);
    E2(fmi2CompletedIntegratorStep, c, fmi2True, b, b + 1);
    E2(fmi2SetTime, c, 0.0);
    E2(fmi2SetContinuousStates, c, r, 2);
    E2(fmi2GetDerivatives, c, r, 2);
    E2(fmi2GetEventIndicators, c, r, 2);
    E2(fmi2GetContinuousStates, c, r, 2);
    E2(fmi2GetNominalsOfContinuousStates, c, r, 2);
    E2(fmi2SetRealInputDerivatives, c, VR, 1, buf.ints, r);
    E2(fmi2GetRealOutputDerivatives, c, VR, 1, buf.ints, r);
    E2(fmi2DoStep, c, 0.0, 1e-3, fmi2True);
    E2(fmi2CancelStep, c);
    E2(fmi2GetStatus, c, fmi2DoStepStatus, (fmi2Status *)buf.ints);
    E2(fmi2GetRealStatus, c, fmi2LastSuccessfulTime, r);
    E2(fmi2GetIntegerStatus, c, fmi2LastSuccessfulTime, buf.ints);
    E2(fmi2GetBooleanStatus, c, fmi2Terminated, b);
    E2(fmi2GetStringStatus, c, fmi2PendingStatus, buf.strings);
    F2(fmi2FreeInstance)(c);
    void_call("fmi2FreeInstance");
    check_buffers("fmi2FreeInstance", what);
}

/* A foreign instance after all that, in its own FMU: still Instantiated and working. */
static int fmi2_alive(void *lib, void *c) {
    return F2(fmi2SetupExperiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK &&
           F2(fmi2EnterInitializationMode)(c) == fmi2OK;
}

static void fmi2_free(void *lib, void *c) { F2(fmi2FreeInstance)(c); }

/* ------------------------------------------------------------------ FMI 3 */
static void fmi3_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                        fmi3String message) {
    (void)env, (void)status, (void)category, (void)message;
}

static void *fmi3_new(void *lib, const char *token, const char *resources) {
    fmi3InstantiateCoSimulationTYPE *inst =
        (fmi3InstantiateCoSimulationTYPE *)need(lib, "fmi3InstantiateCoSimulation");
    return inst("foreign", token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                fmi3_logger, NULL);
}

#define F3(name) ((name##TYPE *)need(lib, #name))
#define E3(name, ...) EXPECT(F3, name, __VA_ARGS__)
#define GET3(T, CT) E3(fmi3Get##T, c, VR, 2, (CT *)buf.bytes, 2)
#define SET3(T, CT) E3(fmi3Set##T, c, VR, 2, (const CT *)buf.bytes, 2)

static void fmi3_all(void *lib, void *c, const char *what) {
    void *dummy = not_an_instance + 64;
    fmi3FMUState *state = (fmi3FMUState *)&buf.state;
    fmi3Float64 *r = buf.r;
    fmi3Boolean *b = (fmi3Boolean *)buf.ints;
    E3(fmi3SetDebugLogging, c, fmi3True, 1, CATEGORIES);
    E3(fmi3EnterInitializationMode, c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    E3(fmi3ExitInitializationMode, c);
    E3(fmi3EnterEventMode, c);
    E3(fmi3Terminate, c);
    E3(fmi3Reset, c);
    GET3(Float32, fmi3Float32);
    GET3(Float64, fmi3Float64);
    GET3(Int8, fmi3Int8);
    GET3(UInt8, fmi3UInt8);
    GET3(Int16, fmi3Int16);
    GET3(UInt16, fmi3UInt16);
    GET3(Int32, fmi3Int32);
    GET3(UInt32, fmi3UInt32);
    GET3(Int64, fmi3Int64);
    GET3(UInt64, fmi3UInt64);
    GET3(Boolean, fmi3Boolean);
    E3(fmi3GetString, c, VR, 2, buf.strings, 2);
    E3(fmi3GetBinary, c, VR, 2, buf.sizes, buf.binaries, 2);
    E3(fmi3GetClock, c, VR, 2, b);
    SET3(Float32, fmi3Float32);
    SET3(Float64, fmi3Float64);
    SET3(Int8, fmi3Int8);
    SET3(UInt8, fmi3UInt8);
    SET3(Int16, fmi3Int16);
    SET3(UInt16, fmi3UInt16);
    SET3(Int32, fmi3Int32);
    SET3(UInt32, fmi3UInt32);
    SET3(Int64, fmi3Int64);
    SET3(UInt64, fmi3UInt64);
    SET3(Boolean, fmi3Boolean);
    E3(fmi3SetString, c, VR, 2, buf.strings, 2);
    E3(fmi3SetBinary, c, VR, 2, buf.sizes, buf.binaries, 2);
    E3(fmi3SetClock, c, VR, 2, b);
    E3(fmi3GetNumberOfVariableDependencies, c, 0, buf.sizes);
    E3(fmi3GetVariableDependencies, c, 0, buf.sizes, (fmi3ValueReference *)buf.i32, buf.sizes + 4,
       (fmi3DependencyKind *)buf.ints, 1);
    E3(fmi3GetFMUState, c, state);
    E3(fmi3SetFMUState, c, dummy);
    E3(fmi3FreeFMUState, c, state);
    E3(fmi3SerializedFMUStateSize, c, dummy, buf.sizes);
    E3(fmi3SerializeFMUState, c, dummy, buf.bytes, sizeof buf.bytes);
    E3(fmi3DeserializeFMUState, c, buf.bytes, sizeof buf.bytes, state);
    E3(fmi3GetDirectionalDerivative, c, VR, 1, VR, 1, r, 1, r + 4, 1);
    E3(fmi3GetAdjointDerivative, c, VR, 1, VR, 1, r, 1, r + 4, 1);
    E3(fmi3EnterConfigurationMode, c);
    E3(fmi3ExitConfigurationMode, c);
    E3(fmi3GetIntervalDecimal, c, VR, 1, r, (fmi3IntervalQualifier *)buf.ints);
    E3(fmi3GetIntervalFraction, c, VR, 1, buf.u64, buf.u64 + 4, (fmi3IntervalQualifier *)buf.ints);
    E3(fmi3GetShiftDecimal, c, VR, 1, r);
    E3(fmi3GetShiftFraction, c, VR, 1, buf.u64, buf.u64 + 4);
    E3(fmi3SetIntervalDecimal, c, VR, 1, r);
    E3(fmi3SetIntervalFraction, c, VR, 1, buf.u64, buf.u64 + 4);
    E3(fmi3SetShiftDecimal, c, VR, 1, r);
    E3(fmi3SetShiftFraction, c, VR, 1, buf.u64, buf.u64 + 4);
    E3(fmi3EvaluateDiscreteStates, c);
    E3(fmi3UpdateDiscreteStates, c, b, b + 1, b + 2, b + 3, b + 4, r);
    E3(fmi3EnterContinuousTimeMode, c);
    E3(fmi3CompletedIntegratorStep, c, fmi3True, b, b + 1);
    E3(fmi3SetTime, c, 0.0);
    E3(fmi3SetContinuousStates, c, r, 2);
    E3(fmi3GetContinuousStateDerivatives, c, r, 2);
    E3(fmi3GetEventIndicators, c, r, 2);
    E3(fmi3GetContinuousStates, c, r, 2);
    E3(fmi3GetNominalsOfContinuousStates, c, r, 2);
    E3(fmi3GetNumberOfEventIndicators, c, buf.sizes);
    E3(fmi3GetNumberOfContinuousStates, c, buf.sizes);
    E3(fmi3EnterStepMode, c);
    E3(fmi3GetOutputDerivatives, c, VR, 1, buf.i32, r, 1);
    E3(fmi3DoStep, c, 0.0, 1e-3, fmi3True, b, b + 1, b + 2, r);
    E3(fmi3ActivateModelPartition, c, 0, 0.0);
    F3(fmi3FreeInstance)(c);
    void_call("fmi3FreeInstance");
    check_buffers("fmi3FreeInstance", what);
}

static int fmi3_alive(void *lib, void *c) {
    return F3(fmi3EnterInitializationMode)(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK;
}

static void fmi3_free(void *lib, void *c) { F3(fmi3FreeInstance)(c); }

/* ------------------------------------------------------------------ main */
int main(int argc, char **argv) {
    if (argc < 4 || argc % 2 != 0 || (argc - 2) / 2 > MAX_FMUS) {
        fprintf(stderr, "usage: foreign_host FMI LIBRARY TOKEN [LIBRARY TOKEN ...]\n");
        return 2;
    }
    int fmi = atoi(argv[1]), n = (argc - 2) / 2;
    void *(*make)(void *, const char *, const char *) = fmi == 3 ? fmi3_new : fmi2_new;
    void (*all)(void *, void *, const char *) = fmi == 3 ? fmi3_all : fmi2_all;
    int (*alive)(void *, void *) = fmi == 3 ? fmi3_alive : fmi2_alive;
    void (*release)(void *, void *) = fmi == 3 ? fmi3_free : fmi2_free;
    void *lib[MAX_FMUS], *live[MAX_FMUS], *freed[MAX_FMUS];
    for (int i = 0; i < n; i++) {
        lib[i] = dlopen(argv[2 + 2 * i], RTLD_NOW | RTLD_LOCAL);
        if (!lib[i]) {
            printf("cannot load %s: %s\n", argv[2 + 2 * i], dlerror());
            return 2;
        }
    }
    const char *resources[MAX_FMUS];
    for (int i = 0; i < n; i++) {
        char key[32];
        snprintf(key, sizeof key, "FMU_TEST_RESOURCES_%d", i);
        resources[i] = getenv(key);
    }
    /* Live instances first, then the freed ones: no later allocation reuses a freed block. */
    for (int i = 0; i < n; i++) live[i] = make(lib[i], argv[3 + 2 * i], resources[i]);
    for (int i = 0; i < n; i++) {
        freed[i] = make(lib[i], argv[3 + 2 * i], resources[i]);
        if (!live[i] || !freed[i]) {
            printf("instantiation of %s failed\n", argv[2 + 2 * i]);
            return 2;
        }
        release(lib[i], freed[i]);
    }
    memset(&buf, SENTINEL, sizeof buf);
    memset(not_an_instance, 0x5A, sizeof not_an_instance);
    pristine = buf;
    for (int i = 0; i < n; i++) {
        char what[64];
        if (i == 0) printf("functions:");
        all(lib[i], NULL, "NULL");
        if (i == 0) puts("");
        listing = 0;
        all(lib[i], freed[i], "a freed instance of this FMU");
        all(lib[i], (void *)(uintptr_t)16, "a pointer into unmapped memory");
        all(lib[i], not_an_instance, "a pointer to memory that is no instance");
        for (int j = 0; j < n; j++) {
            if (j == i) continue;
            snprintf(what, sizeof what, "a live instance of FMU %d", j + 1);
            all(lib[i], live[j], what);
        }
    }
    for (int j = 0; j < n; j++) {
        if (!alive(lib[j], live[j])) {
            mismatches++;
            printf("the instance of FMU %d no longer works in its own FMU\n", j + 1);
        }
        release(lib[j], live[j]);
    }
    for (int i = 0; i < n; i++) dlclose(lib[i]);
    if (mismatches) {
        printf("foreign: %ld mismatches in %ld calls\n", mismatches, calls);
        return 1;
    }
    printf("foreign: %ld calls ok\n", calls);
    return 0;
}
