/*
 * A small FMI 2.0 co-simulation host in C, for pupu3's native FMUs (tests/test_native_fmu.py).
 *
 *     fmi2_host <binary> <guid> <script>
 *
 * The script is whitespace-separated numbers:
 *     np  (vr value) * np          parameters, set before initialization
 *     ni  vr * ni   no  vr * no    the input and output references
 *     ns  (t h u_1 .. u_ni) * ns   steps: set the inputs, read the outputs, doStep
 *
 * It instantiates with logging off, sets the parameters, initializes, runs the steps printing
 * "OUT <status of GetReal> y...", "DERIV <status of GetDirectionalDerivative> <finite>" (every
 * output along all the inputs at once) and "STEP <status of DoStep>", then feeds a NaN input
 * ("BAD <status of SetReal> <of GetReal> <of DoStep> <terminated> <outputs finite>"), resets ("RESET <status>
 * <status of a GetReal right after>"), runs the first step again ("AGAIN <status> y..."), and
 * frees the instance. Every logged message is printed as "LOG <status> <category> <text>".
 * On Linux it prints "PYTHON <n>": how many mappings of the process are of a libpython (0: no
 * Python in the process).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
#define LOAD(path) LoadLibraryA(path)
#define SYMBOL(lib, name) (void *)GetProcAddress((HMODULE)(lib), name)
#else
#include <dlfcn.h>
#define LOAD(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof(text), message, args);
    va_end(args);
    (void)env;
    (void)name;
    printf("LOG %d %s %s\n", (int)status, category ? category : "", text);
}

#define BIND(type, name)                                                                                 \
    type *name = (type *)SYMBOL(lib, #name);                                                             \
    if (name == NULL) {                                                                                  \
        printf("MISSING %s\n", #name);                                                                   \
        return 3;                                                                                        \
    }

static int python_mappings(void)
{
#ifdef __linux__
    FILE *maps = fopen("/proc/self/maps", "r");
    char line[4096];
    int count = 0;
    if (maps == NULL)
        return -1;
    while (fgets(line, sizeof(line), maps))
        count += strstr(line, "libpython") != NULL;
    fclose(maps);
    return count;
#else
    return -1;
#endif
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: fmi2_host <binary> <guid> <script>\n");
        return 2;
    }
    void *lib = LOAD(argv[1]);
    if (lib == NULL) {
        printf("LOADFAIL\n");
        return 3;
    }
    BIND(fmi2InstantiateTYPE, fmi2Instantiate)
    BIND(fmi2FreeInstanceTYPE, fmi2FreeInstance)
    BIND(fmi2SetupExperimentTYPE, fmi2SetupExperiment)
    BIND(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode)
    BIND(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode)
    BIND(fmi2SetRealTYPE, fmi2SetReal)
    BIND(fmi2GetRealTYPE, fmi2GetReal)
    BIND(fmi2DoStepTYPE, fmi2DoStep)
    BIND(fmi2GetBooleanStatusTYPE, fmi2GetBooleanStatus)
    BIND(fmi2ResetTYPE, fmi2Reset)
    BIND(fmi2TerminateTYPE, fmi2Terminate)
    BIND(fmi2GetDirectionalDerivativeTYPE, fmi2GetDirectionalDerivative)

    FILE *script = fopen(argv[3], "r");
    if (script == NULL)
        return 2;
    int np, ni, no, ns;
    if (fscanf(script, "%d", &np) != 1)
        return 2;
    fmi2ValueReference *pvr = calloc(np + 1, sizeof(*pvr));
    double *pv = calloc(np + 1, sizeof(*pv));
    for (int i = 0; i < np; i++)
        if (fscanf(script, "%u %lf", &pvr[i], &pv[i]) != 2)
            return 2;
    if (fscanf(script, "%d", &ni) != 1)
        return 2;
    fmi2ValueReference *ivr = calloc(ni + 1, sizeof(*ivr));
    for (int i = 0; i < ni; i++)
        if (fscanf(script, "%u", &ivr[i]) != 1)
            return 2;
    if (fscanf(script, "%d", &no) != 1)
        return 2;
    fmi2ValueReference *ovr = calloc(no + 1, sizeof(*ovr));
    for (int i = 0; i < no; i++)
        if (fscanf(script, "%u", &ovr[i]) != 1)
            return 2;
    if (fscanf(script, "%d", &ns) != 1)
        return 2;
    double *steps = calloc((size_t)ns * (ni + 2) + 1, sizeof(double));
    for (int k = 0; k < ns * (ni + 2); k++)
        if (fscanf(script, "%lf", &steps[k]) != 1)
            return 2;
    fclose(script);
    double *y = calloc(no + 1, sizeof(double)), *dy = calloc(no + 1, sizeof(double));
    double *ones = calloc(ni + 1, sizeof(double));
    for (int i = 0; i < ni; i++)
        ones[i] = 1.0;

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "file:///nowhere", &callbacks, fmi2False,
                                      fmi2False);
    if (c == NULL) {
        printf("INSTANTIATE NULL\n");
        return 3;
    }
    for (int again = 0; again < 2; again++) {
        fmi2SetupExperiment(c, fmi2False, 0.0, steps[0], fmi2False, 0.0);
        printf("PARAMS %d\n", (int)fmi2SetReal(c, pvr, np, pv));
        fmi2EnterInitializationMode(c);
        fmi2SetReal(c, ivr, ni, steps + 2);
        printf("INIT %d\n", (int)fmi2ExitInitializationMode(c));
        int count = again ? 1 : ns;
        for (int k = 0; k < count; k++) {
            double *row = steps + (size_t)k * (ni + 2);
            fmi2SetReal(c, ivr, ni, row + 2);
            int status = fmi2GetReal(c, ovr, no, y);
            printf(again ? "AGAIN %d" : "OUT %d", status);
            for (int i = 0; i < no; i++)
                printf(" %.17g", y[i]);
            if (!again) {
                int derived = fmi2GetDirectionalDerivative(c, ovr, no, ivr, ni, ones, dy), finite = 1;
                for (int i = 0; i < no; i++)
                    finite &= isfinite(dy[i]) != 0;
                printf("\nDERIV %d %d", derived, finite);
            }
            printf("\nSTEP %d\n", (int)fmi2DoStep(c, row[0], row[1], fmi2True));
        }
        if (again)
            break;
        double *last = steps + (size_t)(ns - 1) * (ni + 2);
        double t = last[0] + last[1], bad = NAN;
        int set = fmi2SetReal(c, ivr, 1, &bad);
        int got = fmi2GetReal(c, ovr, no, y);
        int stepped = fmi2DoStep(c, t, last[1], fmi2True);
        fmi2Boolean terminated = fmi2True;
        fmi2GetBooleanStatus(c, fmi2Terminated, &terminated);
        int finite = 1;
        for (int i = 0; i < no; i++)
            finite &= isfinite(y[i]) != 0;
        printf("BAD %d %d %d %d %d\n", set, got, stepped, (int)terminated, finite);
        fmi2Terminate(c);
        int reset = fmi2Reset(c);
        printf("RESET %d %d\n", reset, (int)fmi2GetReal(c, ovr, no, y));
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    free(pvr);
    free(pv);
    free(ivr);
    free(ovr);
    free(steps);
    free(y);
    free(dy);
    free(ones);
    printf("PYTHON %d\n", python_mappings());
    return 0;
}
