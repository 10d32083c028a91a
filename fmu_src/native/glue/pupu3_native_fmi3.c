/*
 * pupu3's native FMUs, FMI 3.0 co-simulation: the FMI 3.0 functions over pupu3_native_core.h.
 *
 * The same behaviour as the FMI 2.0 glue (pupu3_native_fmi2.c): Float64 variables only, no
 * event mode, no intermediate update; a discarded step returns fmi3Discard with
 * terminateSimulation false and lastSuccessfulTime the instance's time, and leaves the instance
 * in step mode; fmi3GetDirectionalDerivative gives the outputs' derivatives by the inputs. Model
 * Exchange and Scheduled Execution are not offered.
 */
#include "fmi3Functions.h"
#define P3_TIME_DECLARED 1 /* FMI 3.0: the independent variable time */
#include "pupu3_native_core.h"

typedef struct {
    P3Core core;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback logMessage;
    char name[256];
} Instance;

static void emit(void *owner, int status, const char *category, const char *text)
{
    Instance *s = (Instance *)owner;
    (void)s->name;
    if (s->logMessage != NULL)
        s->logMessage(s->environment, (fmi3Status)status, category, text);
}

#define ENTER(function, phases)                                                                          \
    Instance *s = (Instance *)instance;                                                                  \
    if (s == NULL)                                                                                       \
        return fmi3Error;                                                                                \
    if (!p3_allowed(&s->core, function, phases))                                                         \
        return fmi3Error;

#define ARRAYS(function, a, b, n, nValues)                                                               \
    if ((n) > 0 && ((a) == NULL || (b) == NULL)) {                                                       \
        p3_log(&s->core, P3_ERROR, "%s: NULL array for %lu values", function, (unsigned long)(n));        \
        return fmi3Error;                                                                                \
    }                                                                                                    \
    if ((nValues) != (n)) {                                                                              \
        p3_log(&s->core, P3_ERROR, "%s: %lu values for %lu scalar value references", function,           \
               (unsigned long)(nValues), (unsigned long)(n));                                            \
        return fmi3Error;                                                                                \
    }

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    Instance probe;
    memset(&probe, 0, sizeof(probe));
    probe.environment = instanceEnvironment;
    probe.logMessage = logMessage;
    snprintf(probe.name, sizeof(probe.name), "%s", instanceName ? instanceName : "");
    probe.core.emit = emit;
    probe.core.owner = &probe;
    if (instantiationToken == NULL || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        p3_log(&probe.core, P3_ERROR, "fmi3InstantiateCoSimulation: instantiation token %s is not this FMU's (%s)",
               instantiationToken ? instantiationToken : "(null)", INSTANTIATION_TOKEN);
        return NULL;
    }
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        p3_log(&probe.core, P3_ERROR, "fmi3InstantiateCoSimulation: %s has no event mode and no intermediate"
               " variables", MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    Instance *s = (Instance *)calloc(1, sizeof(Instance));
    if (s == NULL) {
        p3_log(&probe.core, P3_FATAL, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    *s = probe;
    s->core.owner = s;
    s->core.logging_on = loggingOn ? 1 : 0;
    p3_reset(&s->core);
    return s;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER_STRING " offers co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER_STRING " offers co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    ENTER("fmi3SetDebugLogging", P3_ANY)
    return (fmi3Status)p3_debug_logging(&s->core, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    ENTER("fmi3EnterInitializationMode", P3_INSTANTIATED)
    (void)toleranceDefined;
    (void)tolerance;
    if (p3_start(&s->core, "fmi3EnterInitializationMode", startTime, stopTimeDefined, stopTime) != P3_OK)
        return fmi3Error;
    s->core.phase = P3_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ENTER("fmi3ExitInitializationMode", P3_INITIALIZATION)
    return (fmi3Status)p3_exit_initialization(&s->core, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    ENTER("fmi3EnterStepMode", P3_STEPPING)
    return fmi3OK; /* no event mode: ExitInitializationMode already entered step mode */
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    ENTER("fmi3Terminate", P3_STEPPING)
    s->core.phase = P3_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    ENTER("fmi3Reset", P3_ANY)
    p3_reset(&s->core);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues)
{
    ENTER("fmi3GetFloat64", P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)
    ARRAYS("fmi3GetFloat64", valueReferences, values, nValueReferences, nValues)
    return (fmi3Status)p3_get_many(&s->core, "fmi3GetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues)
{
    ENTER("fmi3SetFloat64", P3_INSTANTIATED | P3_INITIALIZATION | P3_STEPPING)
    ARRAYS("fmi3SetFloat64", valueReferences, values, nValueReferences, nValues)
    return (fmi3Status)p3_set_many(&s->core, "fmi3SetFloat64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    ENTER("fmi3DoStep", P3_STEPPING)
    (void)noSetFMUStatePriorToCurrentPoint;
    int status = p3_do_step(&s->core, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded != NULL)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL)
        *terminateSimulation = fmi3False; /* a discarded step leaves the instance ready for other inputs */
    if (earlyReturn != NULL)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL)
        *lastSuccessfulTime = s->core.time;
    return (fmi3Status)status;
}

/* The outputs' derivatives by the inputs (the core's p3_directional_derivative): where GetFloat64
 * may be called, for outputs as unknowns and inputs as knowns, all scalars (one seed per known,
 * one sensitivity per unknown). */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity)
{
    ENTER("fmi3GetDirectionalDerivative", P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)
    ARRAYS("fmi3GetDirectionalDerivative", unknowns, sensitivity, nUnknowns, nSensitivity)
    ARRAYS("fmi3GetDirectionalDerivative", knowns, seed, nKnowns, nSeed)
    return (fmi3Status)p3_directional_derivative(&s->core, "fmi3GetDirectionalDerivative", unknowns, nUnknowns,
                                                 knowns, nKnowns, seed, sensitivity);
}

/* Everything else: this FMU has Float64 variables only, no events, no states to save. */
#define UNSUPPORTED(signature, name)                                                                     \
    signature                                                                                            \
    {                                                                                                    \
        ENTER(name, P3_ANY)                                                                              \
        p3_log(&s->core, P3_ERROR, "%s: not supported by this FMU (see its modelDescription.xml)", name); \
        return fmi3Error;                                                                                \
    }
UNSUPPORTED(fmi3Status fmi3EnterEventMode(fmi3Instance instance), "fmi3EnterEventMode")
UNSUPPORTED(fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Float32 values[], size_t nValues), "fmi3GetFloat32")
UNSUPPORTED(fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Int8 values[], size_t nValues), "fmi3GetInt8")
UNSUPPORTED(fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3UInt8 values[], size_t nValues), "fmi3GetUInt8")
UNSUPPORTED(fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Int16 values[], size_t nValues), "fmi3GetInt16")
UNSUPPORTED(fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3UInt16 values[], size_t nValues), "fmi3GetUInt16")
UNSUPPORTED(fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Int32 values[], size_t nValues), "fmi3GetInt32")
UNSUPPORTED(fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3UInt32 values[], size_t nValues), "fmi3GetUInt32")
UNSUPPORTED(fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Int64 values[], size_t nValues), "fmi3GetInt64")
UNSUPPORTED(fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3UInt64 values[], size_t nValues), "fmi3GetUInt64")
UNSUPPORTED(fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Boolean values[], size_t nValues), "fmi3GetBoolean")
UNSUPPORTED(fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3String values[], size_t nValues), "fmi3GetString")
UNSUPPORTED(fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues), "fmi3GetBinary")
UNSUPPORTED(fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Clock values[]), "fmi3GetClock")
UNSUPPORTED(fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Float32 values[], size_t nValues), "fmi3SetFloat32")
UNSUPPORTED(fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Int8 values[], size_t nValues), "fmi3SetInt8")
UNSUPPORTED(fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3UInt8 values[], size_t nValues), "fmi3SetUInt8")
UNSUPPORTED(fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Int16 values[], size_t nValues), "fmi3SetInt16")
UNSUPPORTED(fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3UInt16 values[], size_t nValues), "fmi3SetUInt16")
UNSUPPORTED(fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Int32 values[], size_t nValues), "fmi3SetInt32")
UNSUPPORTED(fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3UInt32 values[], size_t nValues), "fmi3SetUInt32")
UNSUPPORTED(fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Int64 values[], size_t nValues), "fmi3SetInt64")
UNSUPPORTED(fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3UInt64 values[], size_t nValues), "fmi3SetUInt64")
UNSUPPORTED(fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Boolean values[], size_t nValues), "fmi3SetBoolean")
UNSUPPORTED(fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3String values[], size_t nValues), "fmi3SetString")
UNSUPPORTED(fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues), "fmi3SetBinary")
UNSUPPORTED(fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Clock values[]), "fmi3SetClock")
UNSUPPORTED(fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
            size_t* nDependencies), "fmi3GetNumberOfVariableDependencies")
UNSUPPORTED(fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t
            elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
            fmi3DependencyKind dependencyKinds[], size_t nDependencies), "fmi3GetVariableDependencies")
UNSUPPORTED(fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* FMUState), "fmi3GetFMUState")
UNSUPPORTED(fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState), "fmi3SetFMUState")
UNSUPPORTED(fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* FMUState), "fmi3FreeFMUState")
UNSUPPORTED(fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t* size),
            "fmi3SerializedFMUStateSize")
UNSUPPORTED(fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
            size_t size), "fmi3SerializeFMUState")
UNSUPPORTED(fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
            fmi3FMUState* FMUState), "fmi3DeserializeFMUState")
UNSUPPORTED(fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t
            nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
            fmi3Float64 sensitivity[], size_t nSensitivity), "fmi3GetAdjointDerivative")
UNSUPPORTED(fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance), "fmi3EnterConfigurationMode")
UNSUPPORTED(fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance), "fmi3ExitConfigurationMode")
UNSUPPORTED(fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
            size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]),
            "fmi3GetIntervalDecimal")
UNSUPPORTED(fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
            size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier
            qualifiers[]), "fmi3GetIntervalFraction")
UNSUPPORTED(fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3Float64 shifts[]), "fmi3GetShiftDecimal")
UNSUPPORTED(fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]), "fmi3GetShiftFraction")
UNSUPPORTED(fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
            size_t nValueReferences, const fmi3Float64 intervals[]), "fmi3SetIntervalDecimal")
UNSUPPORTED(fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
            size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]),
            "fmi3SetIntervalFraction")
UNSUPPORTED(fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3Float64 shifts[]), "fmi3SetShiftDecimal")
UNSUPPORTED(fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t
            nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]), "fmi3SetShiftFraction")
UNSUPPORTED(fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance), "fmi3EvaluateDiscreteStates")
UNSUPPORTED(fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
            fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean*
            valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime),
            "fmi3UpdateDiscreteStates")
UNSUPPORTED(fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance), "fmi3EnterContinuousTimeMode")
UNSUPPORTED(fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean
            noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation),
            "fmi3CompletedIntegratorStep")
UNSUPPORTED(fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time), "fmi3SetTime")
UNSUPPORTED(fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t
            nContinuousStates), "fmi3SetContinuousStates")
UNSUPPORTED(fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t
            nContinuousStates), "fmi3GetContinuousStateDerivatives")
UNSUPPORTED(fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t
            nEventIndicators), "fmi3GetEventIndicators")
UNSUPPORTED(fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t
            nContinuousStates), "fmi3GetContinuousStates")
UNSUPPORTED(fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t
            nContinuousStates), "fmi3GetNominalsOfContinuousStates")
UNSUPPORTED(fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators),
            "fmi3GetNumberOfEventIndicators")
UNSUPPORTED(fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates),
            "fmi3GetNumberOfContinuousStates")
UNSUPPORTED(fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
            size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues),
            "fmi3GetOutputDerivatives")
UNSUPPORTED(fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
            fmi3Float64 activationTime), "fmi3ActivateModelPartition")
