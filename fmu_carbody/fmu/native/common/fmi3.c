/* FMI 3.0 co-simulation layer of a native FMU on fmu_base (docs/design.md §7.4).
 *
 * The same variables as scalars (Float64, Int32, Boolean) plus the independent variable
 * time. No event mode (an importer asking for it with eventModeUsed is refused at
 * instantiation), no intermediate update, no clocks: fmi3DoStep never requests event
 * handling, never returns early and reports lastSuccessfulTime. Every unsupported function
 * returns fmi3Error with a log message; none can crash the host (instance pointers are looked
 * up in the registry of live instances, never dereferenced).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_base.h"
#include "native_fp.h"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} fmi3_host;

static void *host_alloc(void *ctx, size_t size) {
    (void)ctx;
    return calloc(1, size);
}

static void host_release(void *ctx, void *p) {
    (void)ctx;
    free(p);
}

/* FMI 3 log messages are plain text (no printf formatting by the host). */
static void host_message(void *ctx, const char *name, fmu_status status, const char *category,
                         const char *message) {
    const fmi3_host *h = (const fmi3_host *)ctx;
    (void)name;
    if (h && h->log) h->log(h->env, (fmi3Status)status, category, message);
}

#define INSTANCE(i)                               \
    fmu_instance *inst = (fmu_instance *)(i);     \
    if (!fmu_valid(inst)) return fmi3Error

#define READABLE (FMU_INITIALIZATION | FMU_STEP | FMU_TERMINATED | FMU_FAILED)
#define WRITABLE (FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP)

/* ------------------------------------------------------------------ common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INSTANCE(instance);
    return (fmi3Status)fmu_set_debug_logging(inst, loggingOn, nCategories, categories);
}

static void instantiate_error(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                              const char *msg) {
    if (log) log(env, fmi3Error, "logStatusError", msg);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn;
    instantiate_error(instanceEnvironment, logMessage,
                      "fmi3InstantiateModelExchange: " FMU_MODEL_IDENTIFIER
                      " is a co-simulation FMU only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible, (void)earlyReturnAllowed, /* permission only: never returns early */
        (void)requiredIntermediateVariables, (void)intermediateUpdate;
    if (!instanceName) {
        instantiate_error(instanceEnvironment, logMessage,
                          "fmi3InstantiateCoSimulation: instanceName is NULL");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, FMU_INSTANTIATION_TOKEN) != 0) {
        instantiate_error(instanceEnvironment, logMessage,
                          "fmi3InstantiateCoSimulation: the instantiation token does not match "
                          "this binary's " FMU_INSTANTIATION_TOKEN
                          " (modelDescription.xml of another build?)");
        return NULL;
    }
    if (eventModeUsed) {
        /* FMI 3.0 §4.2 (fmi3InstantiateCoSimulation): eventModeUsed may be true only if
         * hasEventMode = true, otherwise the FMU must raise an error. */
        instantiate_error(instanceEnvironment, logMessage,
                          "fmi3InstantiateCoSimulation: eventModeUsed = true, but "
                          FMU_MODEL_IDENTIFIER " has no event mode (hasEventMode = false): "
                          "instantiate with eventModeUsed = false; fmi3DoStep then never "
                          "needs event handling");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        instantiate_error(instanceEnvironment, logMessage,
                          "fmi3InstantiateCoSimulation: this FMU provides no intermediate "
                          "update (providesIntermediateUpdate = false)");
        return NULL;
    }
    fmi3_host *h = (fmi3_host *)calloc(1, sizeof *h);
    if (!h) return NULL;
    h->env = instanceEnvironment;
    h->log = logMessage;
    fmu_host host = {host_alloc, host_release, host_message, h};
    /* resourcePath is a native path, normally ending in a separator; add one if not. */
    char resources[4096];
    const char *res = NULL;
    if (resourcePath && strlen(resourcePath) + 2 < sizeof resources) {
        size_t len = strlen(resourcePath);
        memcpy(resources, resourcePath, len + 1);
        if (len == 0 || (resources[len - 1] != '/' && resources[len - 1] != '\\')) {
            resources[len] = '/';
            resources[len + 1] = '\0';
        }
        res = resources;
    }
    fmu_instance *inst = fmu_create(3, instanceName, &host, loggingOn, res);
    if (!inst) { /* fmu_create logged why */
        free(h);
        return NULL;
    }
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible,
        (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    instantiate_error(instanceEnvironment, logMessage,
                      "fmi3InstantiateScheduledExecution: " FMU_MODEL_IDENTIFIER
                      " is a co-simulation FMU only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    fmu_instance *inst = (fmu_instance *)instance;
    if (!fmu_valid(inst)) return;
    void *h = inst->host.ctx;
    fmu_destroy(inst);
    free(h);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE(instance);
    (void)toleranceDefined, (void)tolerance;
    if (!fmu_allowed(inst, "fmi3EnterInitializationMode", FMU_INSTANTIATED)) return fmi3Error;
    fmu_set_stop_time(inst, stopTimeDefined && isfinite(stopTime), stopTime);
    return (fmi3Status)fmu_enter_initialization(inst, "fmi3EnterInitializationMode", startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)fmu_exit_initialization(inst, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)fmu_terminate(inst, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE(instance);
    return (fmi3Status)fmu_reset(inst, "fmi3Reset");
}

/* ------------------------------------------------------------------ get / set */

static fmu_status count_check(fmu_instance *inst, const char *fn, size_t nvr, size_t nValues) {
    if (nValues != nvr)
        return fmu_error(inst, "%s: nValues = %zu but %zu scalar variables were named", fn,
                         nValues, nvr);
    return FMU_OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3GetFloat64";
    fmu_status s = fmu_check_get(inst, fn, FMU_REAL, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    for (size_t i = 0; i < nvr; i++) values[i] = fmu_get(inst, vr[i]);
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3GetInt32";
    fmu_status s = fmu_check_get(inst, fn, FMU_INTEGER, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    for (size_t i = 0; i < nvr; i++) values[i] = (fmi3Int32)fmu_get(inst, vr[i]);
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3GetBoolean";
    fmu_status s = fmu_check_get(inst, fn, FMU_BOOLEAN, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    for (size_t i = 0; i < nvr; i++) values[i] = fmu_get(inst, vr[i]) != 0.0;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3SetFloat64";
    fmu_status s = fmu_check_set(inst, fn, FMU_REAL, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], values[i], &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3SetInt32";
    fmu_status s = fmu_check_set(inst, fn, FMU_INTEGER, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], (double)values[i], &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    INSTANCE(instance);
    const char *fn = "fmi3SetBoolean";
    fmu_status s = fmu_check_set(inst, fn, FMU_BOOLEAN, vr, nvr, values);
    if (s == FMU_OK) s = count_check(inst, fn, nvr, nValues);
    if (s != FMU_OK) return (fmi3Status)s;
    int inputs = 0, parameters = 0;
    for (size_t i = 0; i < nvr; i++) fmu_set(inst, vr[i], values[i] ? 1.0 : 0.0, &inputs, &parameters);
    fmu_set_done(inst, inputs, parameters);
    return fmi3OK;
}

/* Types this FMU has no variables of: an empty call is fine, any value reference is unknown. */
static fmi3Status no_such_type(fmi3Instance instance, const char *fn, unsigned mask, size_t nvr,
                               const char *type) {
    INSTANCE(instance);
    if (!fmu_allowed(inst, fn, mask)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)fmu_error(inst, "%s: this FMU has no %s variables", fn, type);
}

#define NO_GET(T, CT)                                                                        \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,  \
                          CT values[], size_t nValues) {                                     \
        (void)vr, (void)values, (void)nValues;                                               \
        return no_such_type(instance, "fmi3Get" #T, READABLE, nvr, #T);                      \
    }
#define NO_SET(T, CT)                                                                        \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,  \
                          const CT values[], size_t nValues) {                               \
        (void)vr, (void)values, (void)nValues;                                               \
        return no_such_type(instance, "fmi3Set" #T, WRITABLE, nvr, #T);                      \
    }

NO_GET(Float32, fmi3Float32)
NO_GET(Int8, fmi3Int8)
NO_GET(UInt8, fmi3UInt8)
NO_GET(Int16, fmi3Int16)
NO_GET(UInt16, fmi3UInt16)
NO_GET(UInt32, fmi3UInt32)
NO_GET(Int64, fmi3Int64)
NO_GET(UInt64, fmi3UInt64)
NO_GET(String, fmi3String)
NO_SET(Float32, fmi3Float32)
NO_SET(Int8, fmi3Int8)
NO_SET(UInt8, fmi3UInt8)
NO_SET(Int16, fmi3Int16)
NO_SET(UInt16, fmi3UInt16)
NO_SET(UInt32, fmi3UInt32)
NO_SET(Int64, fmi3Int64)
NO_SET(UInt64, fmi3UInt64)
NO_SET(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3GetBinary", READABLE, nvr, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return no_such_type(instance, "fmi3SetBinary", WRITABLE, nvr, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_such_type(instance, "fmi3GetClock", READABLE, nvr, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr, (void)values;
    return no_such_type(instance, "fmi3SetClock", WRITABLE, nvr, "Clock");
}

/* ------------------------------------------------------------------ FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    return (fmi3Status)fmu_get_state(inst, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE(instance);
    return (fmi3Status)fmu_set_state(inst, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    return (fmi3Status)fmu_free_state(inst, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    INSTANCE(instance);
    return (fmi3Status)fmu_state_size(inst, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    INSTANCE(instance);
    return (fmi3Status)fmu_serialize(inst, "fmi3SerializeFMUState", FMUState, serializedState,
                                     size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    return (fmi3Status)fmu_deserialize(inst, "fmi3DeserializeFMUState", serializedState, size,
                                       FMUState);
}

/* ------------------------------------------------------------------ not provided */

static fmi3Status not_provided(fmi3Instance instance, const char *fn, const char *why) {
    INSTANCE(instance);
    return (fmi3Status)fmu_error(inst, "%s: %s", fn, why);
}

#define CS_ONLY "this is a co-simulation FMU (no model exchange)"
#define NO_EVENTS "this FMU has no event mode (hasEventMode = false)"
#define NO_CLOCKS "this FMU has no clocks"

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterEventMode", NO_EVENTS);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies",
                        "not provided: the ModelStructure of modelDescription.xml declares the "
                        "dependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents,
        (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies",
                        "not provided: the ModelStructure of modelDescription.xml declares the "
                        "dependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed,
        (void)sensitivity, (void)nSensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative",
                        "not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed,
        (void)sensitivity, (void)nSensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative",
                        "not provided (providesAdjointDerivatives = false)");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterConfigurationMode",
                        "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3ExitConfigurationMode",
                        "this FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return not_provided(instance, "fmi3EvaluateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation,
        (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged,
        (void)nextEventTimeDefined, (void)nextEventTime;
    return not_provided(instance, "fmi3UpdateDiscreteStates", NO_EVENTS);
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterContinuousTimeMode", CS_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_provided(instance, "fmi3CompletedIntegratorStep", CS_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return not_provided(instance, "fmi3SetTime", CS_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3SetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStateDerivatives", CS_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return not_provided(instance, "fmi3GetEventIndicators", CS_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNominalsOfContinuousStates", CS_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return not_provided(instance, "fmi3GetNumberOfEventIndicators", CS_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNumberOfContinuousStates", CS_ONLY);
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterStepMode",
                        "without event mode the instance is in step mode after "
                        "fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    INSTANCE(instance);
    if (nValues != nvr)
        return (fmi3Status)fmu_error(inst,
                                     "fmi3GetOutputDerivatives: nValues = %zu, but the %zu "
                                     "variables are scalars; nothing done",
                                     nValues, nvr);
    return (fmi3Status)fmu_get_output_derivatives(inst, "fmi3GetOutputDerivatives", vr, nvr,
                                                  orders, values);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", NO_CLOCKS);
}

/* ------------------------------------------------------------------ co-simulation step */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return (fmi3Status)fmu_error(inst, "fmi3DoStep: NULL output argument; nothing done");
    fmu_status s =
        fmu_do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = inst->failed ? fmi3True : fmi3False;
    /* On success the instance is at t + h; otherwise it stayed where it was. */
    *lastSuccessfulTime = inst->time;
    return (fmi3Status)s;
}
