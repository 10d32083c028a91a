/*
 * pupu3's native FMUs, FMI 2.0 co-simulation: the FMI 2.0 functions over pupu3_native_core.h.
 *
 * Beyond the core's behaviour: calls out of sequence and NULL arrays are refused with fmi2Error;
 * a discarded step leaves the instance in step mode at its last successful time, with
 * fmi2GetBooleanStatus(fmi2Terminated) false, so that the master may set other inputs and step
 * again; fmi2Reset and fmi2FreeInstance are always allowed; fmi2GetDirectionalDerivative gives the
 * outputs' derivatives by the inputs. Model Exchange is not offered.
 */
#include "fmi2Functions.h"
#define P3_TIME_DECLARED 0 /* FMI 2.0 has no time variable */
#include "pupu3_native_core.h"

typedef struct {
    P3Core core;
    fmi2CallbackFunctions host;
    char name[256];
} Instance;

/* The host's logger takes a format string: the text goes as the message with its '%' doubled
 * (a host whose logger does not format, such as a ctypes callback, then reads it nearly as is). */
static void emit(void *owner, int status, const char *category, const char *text)
{
    Instance *s = (Instance *)owner;
    char escaped[2 * 2560 + 1];
    size_t n = 0;
    if (s->host.logger == NULL)
        return;
    for (const char *t = text; *t != '\0' && n + 2 < sizeof(escaped); t++) {
        escaped[n++] = *t;
        if (*t == '%')
            escaped[n++] = '%';
    }
    escaped[n] = '\0';
    s->host.logger(s->host.componentEnvironment, s->name, (fmi2Status)status, category, escaped);
}

#define ENTER(function, phases)                                                                          \
    Instance *s = (Instance *)c;                                                                         \
    if (s == NULL)                                                                                       \
        return fmi2Error;                                                                                \
    if (!p3_allowed(&s->core, function, phases))                                                         \
        return fmi2Error;

#define ARRAYS(function, a, b, n)                                                                        \
    if ((n) > 0 && ((a) == NULL || (b) == NULL)) {                                                       \
        p3_log(&s->core, P3_ERROR, "%s: NULL array for %lu values", function, (unsigned long)(n));        \
        return fmi2Error;                                                                                \
    }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL)
        return NULL; /* nobody to tell why */
    Instance probe;
    memset(&probe, 0, sizeof(probe));
    probe.host = *functions;
    snprintf(probe.name, sizeof(probe.name), "%s", instanceName ? instanceName : "");
    probe.core.emit = emit;
    probe.core.owner = &probe;
    if (fmuType != fmi2CoSimulation) {
        p3_log(&probe.core, P3_ERROR, "fmi2Instantiate: %s offers co-simulation only", MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        p3_log(&probe.core, P3_ERROR, "fmi2Instantiate: GUID %s is not this FMU's (%s)", fmuGUID ? fmuGUID : "(null)",
               INSTANTIATION_TOKEN);
        return NULL;
    }
    Instance *s = (Instance *)calloc(1, sizeof(Instance));
    if (s == NULL) {
        p3_log(&probe.core, P3_FATAL, "fmi2Instantiate: out of memory");
        return NULL;
    }
    *s = probe;
    s->core.owner = s;
    s->core.logging_on = loggingOn ? 1 : 0;
    p3_reset(&s->core);
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ENTER("fmi2SetDebugLogging", P3_ANY)
    return (fmi2Status)p3_debug_logging(&s->core, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER("fmi2SetupExperiment", P3_INSTANTIATED)
    (void)toleranceDefined;
    (void)tolerance;
    return (fmi2Status)p3_start(&s->core, "fmi2SetupExperiment", startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER("fmi2EnterInitializationMode", P3_INSTANTIATED)
    s->core.phase = P3_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER("fmi2ExitInitializationMode", P3_INITIALIZATION)
    return (fmi2Status)p3_exit_initialization(&s->core, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER("fmi2Terminate", P3_STEPPING)
    s->core.phase = P3_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER("fmi2Reset", P3_ANY)
    p3_reset(&s->core);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    ENTER("fmi2GetReal", P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)
    ARRAYS("fmi2GetReal", vr, value, nvr)
    return (fmi2Status)p3_get_many(&s->core, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    ENTER("fmi2SetReal", P3_INSTANTIATED | P3_INITIALIZATION | P3_STEPPING)
    ARRAYS("fmi2SetReal", vr, value, nvr)
    return (fmi2Status)p3_set_many(&s->core, "fmi2SetReal", vr, nvr, value);
}

/* This FMU has Reals only. */
#define NO_VARIABLES(Type, ctype, qualifier)                                                             \
    fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, ctype value[]) \
    {                                                                                                    \
        ENTER("fmi2Get" #Type, P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)                          \
        (void)value;                                                                                     \
        if (nvr == 0)                                                                                    \
            return fmi2OK;                                                                               \
        p3_log(&s->core, P3_ERROR, "fmi2Get" #Type ": value reference %u is not a " #Type " variable"     \
               " (this FMU has Reals only)", vr ? vr[0] : 0u);                                           \
        return fmi2Error;                                                                                \
    }                                                                                                    \
    fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,                 \
                             qualifier ctype value[])                                                    \
    {                                                                                                    \
        ENTER("fmi2Set" #Type, P3_INSTANTIATED | P3_INITIALIZATION | P3_STEPPING)                        \
        (void)value;                                                                                     \
        if (nvr == 0)                                                                                    \
            return fmi2OK;                                                                               \
        p3_log(&s->core, P3_ERROR, "fmi2Set" #Type ": value reference %u is not a " #Type " variable"     \
               " (this FMU has Reals only)", vr ? vr[0] : 0u);                                           \
        return fmi2Error;                                                                                \
    }
NO_VARIABLES(Integer, fmi2Integer, const)
NO_VARIABLES(Boolean, fmi2Boolean, const)
NO_VARIABLES(String, fmi2String, const)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ENTER("fmi2DoStep", P3_STEPPING)
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)p3_do_step(&s->core, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

/* The outputs' derivatives by the inputs (the core's p3_directional_derivative): where GetReal may
 * be called, for outputs as unknowns and inputs as knowns. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    ENTER("fmi2GetDirectionalDerivative", P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)
    ARRAYS("fmi2GetDirectionalDerivative", vUnknown_ref, dvUnknown, nUnknown)
    ARRAYS("fmi2GetDirectionalDerivative", vKnown_ref, dvKnown, nKnown)
    return (fmi2Status)p3_directional_derivative(&s->core, "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown,
                                                 vKnown_ref, nKnown, dvKnown, dvUnknown);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ENTER("fmi2CancelStep", P3_STEPPING)
    p3_log(&s->core, P3_ERROR, "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

/* The statuses this FMU does not have: its steps are synchronous, fmi2LastSuccessfulTime and
 * fmi2Terminated are its only real and boolean ones. */
#define NO_STATUS(name, ctype, why)                                                                      \
    fmi2Status name(fmi2Component c, const fmi2StatusKind kind, ctype *value)                            \
    {                                                                                                    \
        ENTER(#name, P3_STEPPING | P3_TERMINATED)                                                        \
        (void)kind;                                                                                      \
        (void)value;                                                                                     \
        p3_log(&s->core, P3_DISCARD, "%s: %s", #name, why);                                              \
        return fmi2Discard;                                                                              \
    }
NO_STATUS(fmi2GetStatus, fmi2Status, "steps are never asynchronous here")

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    ENTER("fmi2GetRealStatus", P3_STEPPING | P3_TERMINATED)
    if (kind != fmi2LastSuccessfulTime || value == NULL) {
        p3_log(&s->core, P3_DISCARD, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is a real status");
        return fmi2Discard;
    }
    *value = s->core.time;
    return fmi2OK;
}

NO_STATUS(fmi2GetIntegerStatus, fmi2Integer, "there is no integer status")
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    ENTER("fmi2GetBooleanStatus", P3_STEPPING | P3_TERMINATED)
    if (kind != fmi2Terminated || value == NULL) {
        p3_log(&s->core, P3_DISCARD, "fmi2GetBooleanStatus: only fmi2Terminated is a boolean status");
        return fmi2Discard;
    }
    *value = s->core.discarded ? fmi2True : fmi2False; /* the core's header says why */
    return fmi2OK;
}

NO_STATUS(fmi2GetStringStatus, fmi2String, "there is no string status")
#define UNSUPPORTED(signature, name)                                                                     \
    fmi2Status signature                                                                                 \
    {                                                                                                    \
        ENTER(name, P3_ANY)                                                                              \
        p3_log(&s->core, P3_ERROR, "%s: not supported by this FMU (see its modelDescription.xml)", name); \
        return fmi2Error;                                                                                \
    }
UNSUPPORTED(fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state), "fmi2GetFMUstate")
UNSUPPORTED(fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state), "fmi2SetFMUstate")
UNSUPPORTED(fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state), "fmi2FreeFMUstate")
UNSUPPORTED(fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *n), "fmi2SerializedFMUstateSize")
UNSUPPORTED(fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte b[], size_t n),
            "fmi2SerializeFMUstate")
UNSUPPORTED(fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *state),
            "fmi2DeSerializeFMUstate")
UNSUPPORTED(fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], const fmi2Real value[]),
            "fmi2SetRealInputDerivatives")
UNSUPPORTED(fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                         const fmi2Integer order[], fmi2Real value[]),
            "fmi2GetRealOutputDerivatives")
