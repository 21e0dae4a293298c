/* FMI 2.0 co-simulation layer of a native FMU on fmu_base (docs/design.md §7.4).
 *
 * Every function checks its instance pointer and state, then calls the version-independent
 * core. No call can crash the host: NULL, freed or foreign instance pointers (looked up in
 * the registry of live instances, never dereferenced), unknown value references and calls in
 * the wrong state give fmi2Error (fmi2FreeInstance of such a pointer is a no-op).
 */
#include <math.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_base.h"
#include "native_fp.h"

/* ------------------------------------------------------------------ host callbacks */

typedef struct {
    fmi2CallbackFunctions functions;
} fmi2_host;

/* The host's allocateMemory: specified calloc-like, but nothing here relies on the memory
 * being zeroed (a malloc-like host works too, docs/design.md §7.4). */
static void *host_alloc(void *ctx, size_t size) {
    const fmi2_host *h = (const fmi2_host *)ctx;
    if (h && h->functions.allocateMemory) return h->functions.allocateMemory(1, size);
    return calloc(1, size);
}

static void host_release(void *ctx, void *p) {
    const fmi2_host *h = (const fmi2_host *)ctx;
    if (!p) return;
    if (h && h->functions.freeMemory)
        h->functions.freeMemory(p);
    else
        free(p);
}

/* FMI 2 hosts treat the message as a printf format: every '%' is doubled. */
static void host_message(void *ctx, const char *name, fmu_status status, const char *category,
                         const char *message) {
    const fmi2_host *h = (const fmi2_host *)ctx;
    if (!h || !h->functions.logger) return;
    char escaped[2048];
    size_t o = 0;
    for (const char *c = message; *c && o + 2 < sizeof escaped; c++) {
        if (*c == '%') escaped[o++] = '%';
        escaped[o++] = *c;
    }
    escaped[o] = '\0';
    h->functions.logger(h->functions.componentEnvironment, name, (fmi2Status)status, category,
                        escaped);
}

/* The instance behind c, or fmi2Error for NULL and foreign pointers. */
#define INSTANCE(c)                           \
    fmu_instance *inst = (fmu_instance *)(c); \
    if (!fmu_valid(inst)) return fmi2Error

/* ------------------------------------------------------------------ common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    INSTANCE(c);
    return (fmi2Status)fmu_set_debug_logging(inst, loggingOn, nCategories, categories);
}

/* fmuResourceLocation (a file URI: file:///C:/x/resources, file:/x/resources,
 * file://localhost/x/resources, percent-encoded) as a path ending in '/', in buf; NULL for
 * NULL, another scheme or a path that does not fit. */
static const char *resource_path(const char *uri, char *buf, size_t size) {
    if (!uri || strncmp(uri, "file:", 5) != 0) return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "//", 2) == 0) {
        p += 2;
        if (strncmp(p, "localhost", 9) == 0) p += 9;
        if (*p != '/') return NULL; /* file://host/...: a remote file */
    }
    /* "/C:/..." is the Windows drive C: */
    if (p[0] == '/' && p[1] && p[2] == ':' && ((p[1] | 32) >= 'a' && (p[1] | 32) <= 'z')) p++;
    size_t o = 0;
    for (; *p; p++) {
        char c = *p;
        if (c == '%' && p[1] && p[2]) {
            int v = 0;
            for (int k = 1; k <= 2; k++) {
                char h = p[k];
                int d = h >= '0' && h <= '9' ? h - '0'
                        : (h | 32) >= 'a' && (h | 32) <= 'f' ? (h | 32) - 'a' + 10 : -1;
                if (d < 0) return NULL;
                v = 16 * v + d;
            }
            c = (char)v;
            p += 2;
        }
        if (o + 2 >= size) return NULL;
        buf[o++] = c;
    }
    if (o == 0 || buf[o - 1] != '/') buf[o++] = '/';
    buf[o] = '\0';
    return buf;
}

static void instantiate_error(const fmi2CallbackFunctions *f, fmi2String name, const char *msg) {
    if (f && f->logger)
        f->logger(f->componentEnvironment, name ? name : "?", fmi2Error, "logStatusError", msg);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)visible;
    if (!functions) return NULL;
    if (!instanceName) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: instanceName is NULL");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        instantiate_error(functions, instanceName,
                          "fmi2Instantiate: " FMU_MODEL_IDENTIFIER
                          " is a co-simulation FMU only (fmuType must be fmi2CoSimulation)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, FMU_INSTANTIATION_TOKEN) != 0) {
        instantiate_error(functions, instanceName,
                          "fmi2Instantiate: the GUID does not match this binary's "
                          FMU_INSTANTIATION_TOKEN " (modelDescription.xml of another build?)");
        return NULL;
    }
    if ((functions->allocateMemory == NULL) != (functions->freeMemory == NULL)) {
        instantiate_error(functions, instanceName,
                          "fmi2Instantiate: allocateMemory and freeMemory must both be given");
        return NULL;
    }
    fmi2_host tmp = {*functions}; /* the host's allocator allocates the host record too */
    fmi2_host *h = (fmi2_host *)host_alloc(&tmp, sizeof *h);
    if (!h) return NULL;
    h->functions = *functions;
    fmu_host host = {host_alloc, host_release, host_message, h};
    char resources[4096];
    fmu_instance *inst = fmu_create(2, instanceName, &host, loggingOn,
                                    resource_path(fmuResourceLocation, resources, sizeof resources));
    if (!inst) { /* fmu_create logged why */
        host_release(h, h);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    fmu_instance *inst = (fmu_instance *)c;
    if (!fmu_valid(inst)) return;
    fmi2_host *h = (fmi2_host *)inst->host.ctx;
    fmi2_host copy = *h;
    fmu_destroy(inst);
    host_release(&copy, h);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    INSTANCE(c);
    (void)toleranceDefined;
    (void)tolerance;
    if (!fmu_allowed(inst, "fmi2SetupExperiment", FMU_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime))
        return (fmi2Status)fmu_error(inst, "fmi2SetupExperiment: startTime %g must be finite",
                                     startTime);
    inst->start_time = inst->time = startTime;
    fmu_set_stop_time(inst, stopTimeDefined && isfinite(stopTime), stopTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return (fmi2Status)fmu_enter_initialization(inst, "fmi2EnterInitializationMode",
                                                inst->start_time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return (fmi2Status)fmu_exit_initialization(inst, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c);
    return (fmi2Status)fmu_terminate(inst, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE(c);
    return (fmi2Status)fmu_reset(inst, "fmi2Reset");
}

/* ------------------------------------------------------------------ get / set */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_get(inst, "fmi2GetReal", FMU_REAL, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    for (size_t i = 0; i < nvr; i++) value[i] = fmu_get(inst, vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_get(inst, "fmi2GetInteger", FMU_INTEGER, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    for (size_t i = 0; i < nvr; i++) value[i] = (fmi2Integer)fmu_get(inst, vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_get(inst, "fmi2GetBoolean", FMU_BOOLEAN, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    for (size_t i = 0; i < nvr; i++) value[i] = fmu_get(inst, vr[i]) != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    INSTANCE(c);
    if (!fmu_allowed(inst, "fmi2GetString",
                     FMU_INITIALIZATION | FMU_STEP | FMU_TERMINATED | FMU_FAILED))
        return fmi2Error;
    if (nvr == 0) return fmi2OK;
    (void)vr;
    (void)value;
    return (fmi2Status)fmu_error(inst, "fmi2GetString: this FMU has no String variables");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_set(inst, "fmi2SetReal", FMU_REAL, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], value[i], &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_set(inst, "fmi2SetInteger", FMU_INTEGER, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], (double)value[i], &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    INSTANCE(c);
    fmu_status s = fmu_check_set(inst, "fmi2SetBoolean", FMU_BOOLEAN, vr, nvr, value);
    if (s != FMU_OK) return (fmi2Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], value[i] ? 1.0 : 0.0, &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    INSTANCE(c);
    if (!fmu_allowed(inst, "fmi2SetString", FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP))
        return fmi2Error;
    if (nvr == 0) return fmi2OK;
    (void)vr;
    (void)value;
    return (fmi2Status)fmu_error(inst, "fmi2SetString: this FMU has no String variables");
}

/* ------------------------------------------------------------------ FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    return (fmi2Status)fmu_get_state(inst, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    INSTANCE(c);
    return (fmi2Status)fmu_set_state(inst, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    return (fmi2Status)fmu_free_state(inst, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    INSTANCE(c);
    return (fmi2Status)fmu_state_size(inst, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    INSTANCE(c);
    return (fmi2Status)fmu_serialize(inst, "fmi2SerializeFMUstate", FMUstate,
                                     (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    return (fmi2Status)fmu_deserialize(inst, "fmi2DeSerializeFMUstate",
                                       (const unsigned char *)serializedState, size, FMUstate);
}

/* ------------------------------------------------------------------ not provided */

static fmi2Status not_provided(fmi2Component c, const char *fn, const char *why) {
    fmu_instance *inst = (fmu_instance *)c;
    if (!fmu_valid(inst)) return fmi2Error;
    return (fmi2Status)fmu_error(inst, "%s: %s", fn, why);
}

#define CS_ONLY "this is a co-simulation FMU (no model exchange)"

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    return not_provided(c, "fmi2GetDirectionalDerivative",
                        "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    return not_provided(c, "fmi2EnterEventMode", CS_ONLY);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    (void)fmi2eventInfo;
    return not_provided(c, "fmi2NewDiscreteStates", CS_ONLY);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return not_provided(c, "fmi2EnterContinuousTimeMode", CS_ONLY);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_provided(c, "fmi2CompletedIntegratorStep", CS_ONLY);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return not_provided(c, "fmi2SetTime", CS_ONLY);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x, (void)nx;
    return not_provided(c, "fmi2SetContinuousStates", CS_ONLY);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives, (void)nx;
    return not_provided(c, "fmi2GetDerivatives", CS_ONLY);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators, (void)ni;
    return not_provided(c, "fmi2GetEventIndicators", CS_ONLY);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x, (void)nx;
    return not_provided(c, "fmi2GetContinuousStates", CS_ONLY);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal, (void)nx;
    return not_provided(c, "fmi2GetNominalsOfContinuousStates", CS_ONLY);
}

/* ------------------------------------------------------------------ co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    INSTANCE(c);
    return (fmi2Status)fmu_set_input_derivatives(inst, "fmi2SetRealInputDerivatives", vr, nvr,
                                                 order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    INSTANCE(c);
    return (fmi2Status)fmu_get_output_derivatives(inst, "fmi2GetRealOutputDerivatives", vr, nvr,
                                                  order, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)fmu_do_step(inst, "fmi2DoStep", currentCommunicationPoint,
                                   communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return not_provided(c, "fmi2CancelStep", "doStep is synchronous: there is no step to cancel");
}

static fmi2Status status_query(fmi2Component c, const char *fn, const void *value) {
    fmu_instance *inst = (fmu_instance *)c;
    if (!fmu_valid(inst)) return fmi2Error;
    if (!fmu_allowed(inst, fn, FMU_STEP | FMU_TERMINATED | FMU_FAILED)) return fmi2Error;
    if (!value) return (fmi2Status)fmu_error(inst, "%s: NULL value pointer", fn);
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    fmi2Status st = status_query(c, "fmi2GetStatus", value);
    if (st != fmi2OK) return st;
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = fmi2OK; /* doStep is synchronous: never pending */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    fmi2Status st = status_query(c, "fmi2GetRealStatus", value);
    if (st != fmi2OK) return st;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((fmu_instance *)c)->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    fmi2Status st = status_query(c, "fmi2GetIntegerStatus", value);
    (void)s;
    return st != fmi2OK ? st : fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    fmi2Status st = status_query(c, "fmi2GetBooleanStatus", value);
    if (st != fmi2OK) return st;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = ((fmu_instance *)c)->failed ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    fmi2Status st = status_query(c, "fmi2GetStringStatus", value);
    (void)s;
    return st != fmi2OK ? st : fmi2Discard;
}
