/*
 * pupu3's FMI 2.0 guard: the binary an importing tool loads for each of pupu3's Python FMUs.
 *
 * It exports every FMI 2.0 co-simulation function, keeps the FMI state machine of each instance
 * and forwards valid calls to PythonFMU's own binary, shipped beside it as
 * <modelIdentifier>_pythonfmu.so (.dll on Windows). It exists because PythonFMU 0.7's C layer,
 * which pupu3 cannot change from Python, breaks a C host's expectations under faults:
 *
 *  - fmi2GetBooleanStatus(fmi2Terminated) reads fmi2True once a step was discarded and stays so
 *    after later successful steps. Here it is fmi2True right after a discarded step (the slave
 *    cannot go on with these inputs, so a standard master ends the run instead of retrying the
 *    same step forever) and fmi2False again after the next successful step.
 *  - messages reach the host only if it switched logging on. Here every message of status
 *    warning or worse reaches the host's logger; messages of status OK follow fmi2Instantiate's
 *    loggingOn and fmi2SetDebugLogging's categories, as the standard has it.
 *  - a call always returns what the Python method's return allows (fmi2OK for a setter, for
 *    fmi2ExitInitializationMode, for fmi2GetReal). Here a call during which the slave logged a
 *    message of status discard, error or fatal returns that status: the slave refuses a bad
 *    parameter or input by logging it.
 *  - calls out of sequence, a NaN, infinite, zero or negative step size, a communication point
 *    other than the instance's own time, NULL arrays, and any call after fmi2Fatal reached the
 *    Python code (and could crash the host). Here they are refused with fmi2Error and a message,
 *    without reaching Python.
 *  - a non-finite value read by fmi2GetReal is refused with fmi2Error (never NaN in an output).
 *  - after a discarded step, and until a value is set, the getters return the values at the last
 *    successful time with fmi2OK (the slave keeps its last valid outputs), as the standard has it.
 *
 * An fmi2Error caused by a refused value leaves the instance as it was before the call, so that
 * a master may correct the value; fmi2Reset and fmi2FreeInstance are always allowed.
 *
 * PUPU3_GUARD_SOURCE_HASH is the SHA-256 of this file, so that a test can tell whether the
 * binaries shipped in fmu_src/guard/binaries were built from it (fmu_src/guard/build.py).
 */

#ifndef _WIN32
#define _GNU_SOURCE /* dladdr */
#endif

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
#define LIBRARY_SUFFIX ".dll"
#else
#include <dlfcn.h>
#define LIBRARY_SUFFIX ".so"
#endif

#ifndef PUPU3_GUARD_SOURCE_HASH
#define PUPU3_GUARD_SOURCE_HASH "unknown"
#endif

#ifdef _WIN32
#define GUARD_EXPORT __declspec(dllexport)
#else
#define GUARD_EXPORT __attribute__((visibility("default")))
#endif

GUARD_EXPORT const char pupu3_guard_source_hash[] = PUPU3_GUARD_SOURCE_HASH;

/* ------------------------------------------------------------------ the inner library */

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetDebugLoggingTYPE *setDebugLogging;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *getReal;
    fmi2GetIntegerTYPE *getInteger;
    fmi2GetBooleanTYPE *getBoolean;
    fmi2GetStringTYPE *getString;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2SetStringTYPE *setString;
    fmi2DoStepTYPE *doStep;
    void (*finalizePythonInterpreter)(void);
} Inner;

static Inner inner;
static int innerLoaded = 0;
static char innerError[4608] = "";

#ifdef _WIN32
static void *openInner(char *path) { return (void *)LoadLibraryA(path); }
static void *innerSymbol(void *library, const char *name) { return (void *)GetProcAddress((HMODULE)library, name); }
static int ownPath(char *buffer, size_t size)
{
    HMODULE self = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)&ownPath, &self))
        return 0;
    DWORD n = GetModuleFileNameA(self, buffer, (DWORD)size);
    return n > 0 && n < size;
}
#else
static void *openInner(char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *innerSymbol(void *library, const char *name) { return dlsym(library, name); }
static int ownPath(char *buffer, size_t size)
{
    Dl_info info;
    if (!dladdr((void *)&ownPath, &info) || info.dli_fname == NULL || strlen(info.dli_fname) >= size)
        return 0;
    strcpy(buffer, info.dli_fname);
    return 1;
}
#endif

/* The GUID of the FMU this library belongs to, which PythonFMU does not compare with the fmuGUID
 * a host gives (the standard wants an instance of another FMU's description refused): the file
 * resources/pupu3_guid.txt the builder writes (fmu_src/builder.py), two folders up from this
 * library (binaries/<platform>/), where every host unpacks it. Returns 0 with the reason in
 * innerError when it cannot be read. */
static int expectedGuid(char *guid, size_t size)
{
    char path[4096];
    if (!ownPath(path, sizeof(path) - 64)) {
        snprintf(innerError, sizeof(innerError), "pupu3 guard: cannot find its own file");
        return 0;
    }
    for (int up = 0; up < 3; up++) { /* the file name, then binaries/<platform>/ */
        char *cut = NULL;
        for (char *q = path; *q; q++)
            if (*q == '/' || *q == '\\')
                cut = q;
        if (cut == NULL) {
            snprintf(innerError, sizeof(innerError), "pupu3 guard: %s is not inside an FMU's binaries folder", path);
            return 0;
        }
        *cut = '\0';
    }
    strcat(path, "/resources/pupu3_guid.txt");
    FILE *file = fopen(path, "rb");
    if (file == NULL) {
        snprintf(innerError, sizeof(innerError), "pupu3 guard: cannot read %s", path);
        return 0;
    }
    size_t n = fread(guid, 1, size - 1, file);
    fclose(file);
    guid[n] = '\0';
    if (n == 0 || n == size - 1) {
        snprintf(innerError, sizeof(innerError), "pupu3 guard: %s holds no GUID", path);
        return 0;
    }
    return 1;
}


/* Load <this library's name without suffix>_pythonfmu<suffix> from this library's folder. */
static int loadInner(void)
{
    char path[4096];
    if (innerLoaded)
        return 1;
    if (!ownPath(path, sizeof(path) - 32)) {
        snprintf(innerError, sizeof(innerError), "pupu3 guard: cannot find its own file");
        return 0;
    }
    char *dot = strrchr(path, '.');
    if (dot == NULL || strcmp(dot, LIBRARY_SUFFIX) != 0) {
        snprintf(innerError, sizeof(innerError), "pupu3 guard: unexpected library name %s", path);
        return 0;
    }
    strcpy(dot, "_pythonfmu" LIBRARY_SUFFIX);
    void *library = openInner(path);
    if (library == NULL) {
#ifdef _WIN32
        snprintf(innerError, sizeof(innerError), "pupu3 guard: cannot load %s (error %lu)", path,
                 (unsigned long)GetLastError());
#else
        snprintf(innerError, sizeof(innerError), "pupu3 guard: cannot load %s: %s", path, dlerror());
#endif
        return 0;
    }
#define BIND(field, name)                                                                                \
    inner.field = (void *)innerSymbol(library, name);                                                    \
    if (inner.field == NULL) {                                                                           \
        snprintf(innerError, sizeof(innerError), "pupu3 guard: %s lacks %s", path, name);                \
        return 0;                                                                                        \
    }
    BIND(instantiate, "fmi2Instantiate")
    BIND(freeInstance, "fmi2FreeInstance")
    BIND(setDebugLogging, "fmi2SetDebugLogging")
    BIND(setupExperiment, "fmi2SetupExperiment")
    BIND(enterInitializationMode, "fmi2EnterInitializationMode")
    BIND(exitInitializationMode, "fmi2ExitInitializationMode")
    BIND(terminate, "fmi2Terminate")
    BIND(reset, "fmi2Reset")
    BIND(getReal, "fmi2GetReal")
    BIND(getInteger, "fmi2GetInteger")
    BIND(getBoolean, "fmi2GetBoolean")
    BIND(getString, "fmi2GetString")
    BIND(setReal, "fmi2SetReal")
    BIND(setInteger, "fmi2SetInteger")
    BIND(setBoolean, "fmi2SetBoolean")
    BIND(setString, "fmi2SetString")
    BIND(doStep, "fmi2DoStep")
#undef BIND
    inner.finalizePythonInterpreter = (void (*)(void))innerSymbol(library, "finalizePythonInterpreter");
    innerLoaded = 1;
    return 1;
}

/* ------------------------------------------------------------------ instances */

enum { INSTANTIATED = 1, INITIALIZATION_MODE = 2, STEP_COMPLETE = 4, STEP_FAILED = 8, TERMINATED = 16,
       FATAL = 32 };
#define ANY_LIVE (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | STEP_FAILED | TERMINATED)
#define SIMULATING (STEP_COMPLETE | STEP_FAILED)

#define CATEGORY_COUNT 5
static const char *CATEGORIES[CATEGORY_COUNT] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                                 "logStatusFatal", "logAll"};

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions forInner;
    char *name;
    int state;
    int loggingOn;
    int categoryOn[CATEGORY_COUNT];
    fmi2Status worstLogged; /* during the current call */
    double time;            /* the instance's current communication point */
    double lastSuccessfulTime;
    int terminated;         /* what fmi2GetBooleanStatus(fmi2Terminated) reads */
    int setSinceFailure;    /* a value was set since the last discarded step */
} Guard;

static int categoryIndex(const char *category)
{
    for (int i = 0; category != NULL && i < CATEGORY_COUNT; i++)
        if (strcmp(category, CATEGORIES[i]) == 0)
            return i;
    return -1;
}

/* Send text to the host's logger as the message (its '%' doubled: the message is a format string). */
static void toHost(Guard *g, fmi2Status status, const char *category, const char *text)
{
    if (g->host.logger == NULL)
        return;
    size_t n = strlen(text), percents = 0;
    for (size_t i = 0; i < n; i++)
        percents += text[i] == '%';
    char *escaped = malloc(n + percents + 1);
    if (escaped == NULL)
        return;
    char *out = escaped;
    for (size_t i = 0; i < n; i++) {
        *out++ = text[i];
        if (text[i] == '%')
            *out++ = '%';
    }
    *out = '\0';
    g->host.logger(g->host.componentEnvironment, g->name, status, category, escaped);
    free(escaped);
}

static void guardLog(Guard *g, fmi2Status status, const char *format, ...)
{
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    if (status > g->worstLogged)
        g->worstLogged = status;
    toHost(g, status, status == fmi2Fatal ? "logStatusFatal" : status >= fmi2Error ? "logStatusError"
                      : status == fmi2Discard ? "logStatusDiscard" : "logStatusWarning", text);
}

/* The logger PythonFMU's binary calls: remember the worst status, forward what the host wants. */
static void innerLogger(fmi2ComponentEnvironment environment, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    Guard *g = (Guard *)environment;
    (void)instanceName;
    if (g == NULL || message == NULL)
        return;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof(text), message, args);
    va_end(args);
    if (status > g->worstLogged && status <= fmi2Fatal)
        g->worstLogged = status;
    int index = categoryIndex(category);
    int wanted = status != fmi2OK || (g->loggingOn && (index < 0 ? g->categoryOn[CATEGORY_COUNT - 1]
                                                                  : g->categoryOn[index]));
    if (wanted)
        toHost(g, status, category, text);
}

static const char *stateName(int state)
{
    switch (state) {
    case INSTANTIATED: return "instantiated";
    case INITIALIZATION_MODE: return "initialization mode";
    case STEP_COMPLETE: return "step complete";
    case STEP_FAILED: return "step failed (discarded)";
    case TERMINATED: return "terminated";
    case FATAL: return "fatal (only fmi2FreeInstance is allowed)";
    default: return "unknown";
    }
}

static int allowed(Guard *g, const char *function, int states)
{
    g->worstLogged = fmi2OK;
    if (g->state & states)
        return 1;
    guardLog(g, fmi2Error, "%s: illegal call sequence: the instance is in state '%s'", function,
             stateName(g->state));
    return 0;
}

/* The status of a forwarded call: the worse of what it returned and what was logged meanwhile. */
static fmi2Status settle(Guard *g, fmi2Status status)
{
    if (status < 0 || status > fmi2Pending)
        status = fmi2Fatal;
    if (g->worstLogged > status && g->worstLogged <= fmi2Fatal)
        status = g->worstLogged;
    if (status == fmi2Fatal)
        g->state = FATAL;
    return status;
}

static int arraysGiven(Guard *g, const char *function, const void *vr, const void *value, size_t nvr)
{
    if (nvr == 0 || (vr != NULL && value != NULL))
        return 1;
    guardLog(g, fmi2Error, "%s: NULL array for %lu values", function, (unsigned long)nvr);
    return 0;
}

#define GUARD(function, states)                                                                          \
    Guard *g = (Guard *)c;                                                                               \
    if (g == NULL)                                                                                       \
        return fmi2Error;                                                                                \
    if (!allowed(g, function, states))                                                                   \
        return fmi2Error;

/* ------------------------------------------------------------------ FMI 2.0 functions */

GUARD_EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
GUARD_EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }

GUARD_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                           fmi2String fmuResourceLocation,
                                           const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                           fmi2Boolean loggingOn)
{
    if (functions == NULL || functions->logger == NULL)
        return NULL; /* nobody to tell why */
    Guard probe = {0};
    probe.host = *functions;
    probe.name = (char *)(instanceName ? instanceName : "");
    if (instanceName == NULL || fmuGUID == NULL || fmuResourceLocation == NULL) {
        guardLog(&probe, fmi2Error, "fmi2Instantiate: instanceName, fmuGUID and fmuResourceLocation must be given");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        guardLog(&probe, fmi2Error, "fmi2Instantiate: this FMU is for co-simulation only");
        return NULL;
    }
    if (!loadInner()) {
        guardLog(&probe, fmi2Error, "fmi2Instantiate: %s", innerError);
        return NULL;
    }
    char guid[256];
    if (!expectedGuid(guid, sizeof(guid))) {
        guardLog(&probe, fmi2Error, "fmi2Instantiate: %s", innerError);
        return NULL;
    }
    if (strcmp(guid, fmuGUID) != 0) {
        guardLog(&probe, fmi2Error, "fmi2Instantiate: fmuGUID %s is not this FMU's GUID %s (the modelDescription.xml"
                 " of another FMU, or of another build of it)", fmuGUID, guid);
        return NULL;
    }
    Guard *g = calloc(1, sizeof(Guard));
    if (g == NULL)
        return NULL;
    g->host = *functions;
    g->name = malloc(strlen(instanceName) + 1);
    if (g->name == NULL) {
        free(g);
        return NULL;
    }
    strcpy(g->name, instanceName);
    g->loggingOn = loggingOn != fmi2False;
    for (int i = 0; i < CATEGORY_COUNT; i++)
        g->categoryOn[i] = 1;
    g->forInner = *functions;
    g->forInner.logger = innerLogger;
    g->forInner.componentEnvironment = g;
    g->inner = inner.instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &g->forInner, visible,
                                 fmi2True);
    if (g->inner != NULL)
        inner.setDebugLogging(g->inner, fmi2True, 0, NULL); /* everything to us; we filter for the host */
    if (g->inner == NULL || g->worstLogged >= fmi2Error) {
        if (g->worstLogged < fmi2Error)
            guardLog(g, fmi2Error, "fmi2Instantiate: PythonFMU could not instantiate the slave");
        if (g->inner != NULL)
            inner.freeInstance(g->inner);
        free(g->name);
        free(g);
        return NULL;
    }
    g->state = INSTANTIATED;
    return g;
}

GUARD_EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Guard *g = (Guard *)c;
    if (g == NULL)
        return;
    if (g->state != FATAL) /* after fmi2Fatal the slave's interpreter may be broken: leave it alone */
        inner.freeInstance(g->inner);
    free(g->name);
    free(g);
}

GUARD_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                            const fmi2String categories[])
{
    GUARD("fmi2SetDebugLogging", ANY_LIVE)
    if (nCategories > 0 && categories == NULL) {
        guardLog(g, fmi2Error, "fmi2SetDebugLogging: NULL categories for %lu categories", (unsigned long)nCategories);
        return fmi2Error;
    }
    for (size_t i = 0; i < nCategories; i++) {
        if (categoryIndex(categories[i]) < 0) {
            guardLog(g, fmi2Error, "fmi2SetDebugLogging: unknown log category '%s'",
                     categories[i] ? categories[i] : "(NULL)");
            return fmi2Error;
        }
    }
    g->loggingOn = loggingOn != fmi2False;
    for (int i = 0; i < CATEGORY_COUNT; i++)
        g->categoryOn[i] = nCategories == 0;
    for (size_t i = 0; i < nCategories; i++)
        g->categoryOn[categoryIndex(categories[i])] = 1;
    return fmi2OK;
}

GUARD_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                            fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    GUARD("fmi2SetupExperiment", INSTANTIATED)
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        guardLog(g, fmi2Error, "fmi2SetupExperiment: start time %g and stop time %g are not a time span",
                 startTime, stopTimeDefined ? stopTime : startTime);
        return fmi2Error;
    }
    fmi2Status status = settle(g, inner.setupExperiment(g->inner, toleranceDefined, tolerance, startTime,
                                                        stopTimeDefined, stopTime));
    if (status <= fmi2Warning)
        g->time = g->lastSuccessfulTime = startTime;
    return status;
}

GUARD_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    GUARD("fmi2EnterInitializationMode", INSTANTIATED)
    fmi2Status status = settle(g, inner.enterInitializationMode(g->inner));
    if (status <= fmi2Warning)
        g->state = INITIALIZATION_MODE;
    return status;
}

GUARD_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    GUARD("fmi2ExitInitializationMode", INITIALIZATION_MODE)
    fmi2Status status = settle(g, inner.exitInitializationMode(g->inner));
    if (status <= fmi2Warning)
        g->state = STEP_COMPLETE;
    return status;
}

GUARD_EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    GUARD("fmi2Terminate", SIMULATING)
    fmi2Status status = settle(g, inner.terminate(g->inner));
    if (status <= fmi2Warning)
        g->state = TERMINATED;
    return status;
}

GUARD_EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    GUARD("fmi2Reset", ANY_LIVE)
    fmi2Status status = settle(g, inner.reset(g->inner));
    if (status <= fmi2Warning) {
        g->state = INSTANTIATED;
        g->time = g->lastSuccessfulTime = 0.0;
        g->terminated = 0;
    }
    return status;
}

/* After a discarded step, with nothing set since, a getter's values are those at the last
   successful time (the slave keeps its last valid outputs): what the standard asks of them. */
static fmi2Status atLastSuccess(Guard *g, fmi2Status status)
{
    if (status == fmi2Discard && g->state == STEP_FAILED && !g->setSinceFailure)
        return fmi2OK;
    return status;
}

#define GETTER(Type, TYPE, getter)                                                                       \
    GUARD_EXPORT fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,    \
                                          TYPE value[])                                                  \
    {                                                                                                    \
        GUARD("fmi2Get" #Type, INITIALIZATION_MODE | SIMULATING | TERMINATED)                            \
        if (!arraysGiven(g, "fmi2Get" #Type, vr, value, nvr))                                            \
            return fmi2Error;                                                                            \
        return atLastSuccess(g, settle(g, inner.getter(g->inner, vr, nvr, value)));                      \
    }
GETTER(Integer, fmi2Integer, getInteger)
GETTER(Boolean, fmi2Boolean, getBoolean)
GETTER(String, fmi2String, getString)

GUARD_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    GUARD("fmi2GetReal", INITIALIZATION_MODE | SIMULATING | TERMINATED)
    if (!arraysGiven(g, "fmi2GetReal", vr, value, nvr))
        return fmi2Error;
    fmi2Status status = atLastSuccess(g, settle(g, inner.getReal(g->inner, vr, nvr, value)));
    if (status >= fmi2Error)
        return status;
    for (size_t i = 0; i < nvr; i++) {
        if (!isfinite(value[i])) {
            guardLog(g, fmi2Error, "fmi2GetReal: the value of value reference %u is %g, which pupu3 never returns",
                     vr[i], value[i]);
            return fmi2Error;
        }
    }
    return status;
}

#define SETTER(Type, TYPE, setter)                                                                       \
    GUARD_EXPORT fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,    \
                                          const TYPE value[])                                            \
    {                                                                                                    \
        GUARD("fmi2Set" #Type, INSTANTIATED | INITIALIZATION_MODE | SIMULATING)                          \
        if (!arraysGiven(g, "fmi2Set" #Type, vr, value, nvr))                                            \
            return fmi2Error;                                                                            \
        g->setSinceFailure = 1;                                                                          \
        return settle(g, inner.setter(g->inner, vr, nvr, value));                                        \
    }
SETTER(Real, fmi2Real, setReal)
SETTER(Integer, fmi2Integer, setInteger)
SETTER(Boolean, fmi2Boolean, setBoolean)
SETTER(String, fmi2String, setString)

GUARD_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                   fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    GUARD("fmi2DoStep", SIMULATING)
    if (!isfinite(communicationStepSize) || !(communicationStepSize > 0.0)) {
        guardLog(g, fmi2Error, "fmi2DoStep: the communication step size must be a positive number, got %g",
                 communicationStepSize);
        return fmi2Error;
    }
    /* a master that accumulates t += h drifts by rounding only: a thousandth of a step is a real mismatch */
    double slack = 1e-3 * communicationStepSize + 1e-12 * fabs(g->time);
    if (!isfinite(currentCommunicationPoint) || fabs(currentCommunicationPoint - g->time) > slack) {
        guardLog(g, fmi2Error, "fmi2DoStep: the communication point %.17g s is not the instance's time %.17g s",
                 currentCommunicationPoint, g->time);
        return fmi2Error;
    }
    fmi2Status status = settle(g, inner.doStep(g->inner, currentCommunicationPoint, communicationStepSize,
                                               noSetFMUStatePriorToCurrentPoint));
    if (status <= fmi2Warning) {
        g->time = g->lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;
        g->terminated = 0;
        g->state = STEP_COMPLETE;
    } else if (status == fmi2Discard) {
        g->lastSuccessfulTime = g->time; /* the step did not advance */
        g->terminated = 1;
        g->setSinceFailure = 0;
        g->state = STEP_FAILED;
    }
    return status;
}

GUARD_EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    GUARD("fmi2CancelStep", ANY_LIVE)
    guardLog(g, fmi2Error, "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

GUARD_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    GUARD("fmi2GetStatus", SIMULATING | TERMINATED)
    (void)s;
    (void)value;
    guardLog(g, fmi2Discard, "fmi2GetStatus: no step is pending (steps are never asynchronous here)");
    return fmi2Discard;
}

GUARD_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    GUARD("fmi2GetRealStatus", SIMULATING | TERMINATED)
    if (s != fmi2LastSuccessfulTime || value == NULL) {
        guardLog(g, fmi2Discard, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is a real status");
        return fmi2Discard;
    }
    *value = g->lastSuccessfulTime;
    return fmi2OK;
}

GUARD_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    GUARD("fmi2GetIntegerStatus", SIMULATING | TERMINATED)
    (void)s;
    (void)value;
    guardLog(g, fmi2Discard, "fmi2GetIntegerStatus: there is no integer status");
    return fmi2Discard;
}

GUARD_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    GUARD("fmi2GetBooleanStatus", SIMULATING | TERMINATED)
    if (s != fmi2Terminated || value == NULL) {
        guardLog(g, fmi2Discard, "fmi2GetBooleanStatus: only fmi2Terminated is a boolean status");
        return fmi2Discard;
    }
    *value = g->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

GUARD_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    GUARD("fmi2GetStringStatus", SIMULATING | TERMINATED)
    (void)s;
    (void)value;
    guardLog(g, fmi2Discard, "fmi2GetStringStatus: there is no string status");
    return fmi2Discard;
}

#define UNSUPPORTED(signature, name)                                                                     \
    GUARD_EXPORT fmi2Status signature                                                                    \
    {                                                                                                    \
        GUARD(name, ANY_LIVE)                                                                            \
        guardLog(g, fmi2Error, "%s: not supported by this FMU (see its modelDescription.xml)", name);    \
        return fmi2Error;                                                                                \
    }
UNSUPPORTED(fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s), "fmi2GetFMUstate")
UNSUPPORTED(fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s), "fmi2SetFMUstate")
UNSUPPORTED(fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s), "fmi2FreeFMUstate")
UNSUPPORTED(fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n), "fmi2SerializedFMUstateSize")
UNSUPPORTED(fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), "fmi2SerializeFMUstate")
UNSUPPORTED(fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s),
            "fmi2DeSerializeFMUstate")
UNSUPPORTED(fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                         const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                         fmi2Real dz[]),
            "fmi2GetDirectionalDerivative")
UNSUPPORTED(fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], const fmi2Real value[]),
            "fmi2SetRealInputDerivatives")
UNSUPPORTED(fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                         const fmi2Integer order[], fmi2Real value[]),
            "fmi2GetRealOutputDerivatives")

/* pupu3's fmpy driver releases PythonFMU's interpreter state through this (pupu3/fmi.py). */
GUARD_EXPORT void finalizePythonInterpreter(void)
{
    if (innerLoaded && inner.finalizePythonInterpreter != NULL)
        inner.finalizePythonInterpreter();
}
