/* Minimal FMI 2.0 co-simulation host for the CarbodyVertical FMU test.
 *
 * Usage: fmu_host BINARY.so RESOURCE_URI GUID N_STEPS H VR_Z1..VR_Z4 VR_DZ1..VR_DZ4 VR_OUT1..3
 * Drives track.z[j] = 1e-3 sin(2 pi 3 t - 0.4 (j-1)) with chord slopes, prints t and the
 * three outputs after each step (%.17g), then terminates, frees and dlcloses the FMU.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

#define LOAD(name)                                                               \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name);                          \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 3; }

static double track(double t, int j) {
    return 1e-3 * sin(2.0 * M_PI * 3.0 * t - 0.4 * j);
}

int main(int argc, char **argv) {
    if (argc != 6 + 8 + 3) {
        fprintf(stderr, "usage: %s BINARY URI GUID N H VR_Z*4 VR_DZ*4 VR_OUT*3\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 3; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    int n = atoi(argv[4]);
    double h = atof(argv[5]);
    fmi2ValueReference vin[8], vout[3];
    for (int i = 0; i < 8; i++) vin[i] = (fmi2ValueReference)atoi(argv[6 + i]);
    for (int i = 0; i < 3; i++) vout[i] = (fmi2ValueReference)atoi(argv[14 + i]);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, argv[3], argv[2], &cb,
                                      fmi2False, fmi2True);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 4; }
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 5;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return 5;
    if (fmi2ExitInitializationMode(c) != fmi2OK) return 5;
    for (int k = 0; k < n; k++) {
        double t = k * h, u[8], y[3];
        for (int j = 0; j < 4; j++) {
            u[j] = track(t, j);
            u[4 + j] = (track(t + h, j) - u[j]) / h;
        }
        if (fmi2SetReal(c, vin, 8, u) != fmi2OK) return 6;
        if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) return 7;
        if (fmi2GetReal(c, vout, 3, y) != fmi2OK) return 8;
        printf("%.17g %.17g %.17g %.17g\n", t + h, y[0], y[1], y[2]);
    }
    fflush(stdout);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    dlclose(lib);
    fprintf(stderr, "host: done\n");
    return 0;
}
