/*
 * pupu3's native FMUs: what FMI 2.0 and FMI 3.0 share, independent of the FMI version.
 *
 * The model itself is C that CasADi generated from pupu3's Python at build time
 * (<modelIdentifier>_model.c); pupu3_native_model.h, written by the same build, gives its
 * variables, start values and checks. This file keeps one instance: the values by value
 * reference, the evaluation and its refusals, and the log. pupu3_native_fmi2.c and
 * pupu3_native_fmi3.c map the FMI functions of each version onto it.
 *
 * Behaviour, the same as the project's Python FMUs (docs/fmus.md):
 *  - outputs follow the inputs directly: they are evaluated when read after an input changed;
 *  - a parameter may change only before initialization is over, and only to a finite value;
 *  - the parameters are checked as a set when the model is first needed (at the latest in
 *    ExitInitializationMode): every problem is logged, the call returns Error;
 *  - inputs the model cannot evaluate make the call that needs them return Discard, with the
 *    reason logged; the outputs keep their last valid values (never NaN or infinite);
 *  - after a discarded step, and until a value is set, the getters give the outputs of the
 *    last successful time with OK, and the FMI 2.0 status fmi2Terminated reads true (so that
 *    a standard master ends the run rather than retry the step forever; the instance itself
 *    can go on, and the flag is false again after the next successful step);
 *  - messages of status Warning or worse always reach the host's logger, whatever its
 *    logging settings; messages of status OK only when logging is on;
 *  - the directional derivatives of the outputs by the inputs come from the model's forward
 *    derivatives, generated with it (<modelIdentifier>_derivatives.c), at the inputs as they are
 *    set and the state as it is: where the outputs cannot be evaluated, neither can they.
 */
#ifndef PUPU3_NATIVE_CORE_H
#define PUPU3_NATIVE_CORE_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pupu3_native_model.h"

enum { P3_OK = 0, P3_WARNING = 1, P3_DISCARD = 2, P3_ERROR = 3, P3_FATAL = 4 }; /* as fmi2Status, fmi3Status */
enum { P3_PARAMETER = 0, P3_INPUT = 1, P3_OUTPUT = 2, P3_NONE = 3, P3_TIME = 4 }; /* what a value reference names */

/* the instance's phase, as a bit so that a function can list the phases it is allowed in */
enum {
    P3_INSTANTIATED = 1 << 0,
    P3_INITIALIZATION = 1 << 1,
    P3_STEPPING = 1 << 2,
    P3_TERMINATED = 1 << 3,
};
#define P3_ANY (P3_INSTANTIATED | P3_INITIALIZATION | P3_STEPPING | P3_TERMINATED)

typedef void (*p3_emit)(void *owner, int status, const char *category, const char *text);

typedef struct {
    double p[N_PARAMETERS];
    double u[N_INPUTS];
    double y[N_OUTPUTS]; /* the last valid outputs */
    double x[N_STATES + 1]; /* the model's state after the last valid evaluation */
    int state_known;     /* x holds a state of the current parameters (else: the start state) */
    double time;
    int phase;
    int stale;           /* an input or parameter changed since the last evaluation */
    int failure;         /* the status of the last evaluation (P3_OK: y holds its outputs) */
    int parameters_known; /* the parameter check ran on the current values */
    int parameters_ok;
    char reason[2048];   /* why the last evaluation or parameter check failed */
    int discarded;       /* the last step was discarded, and no value was set since */
    int logging_on;
    p3_emit emit;
    void *owner;
    /* CasADi's work arrays, per instance so that instances may run in threads of their own */
    const double *arg[MODEL_SZ_ARG > 1 ? MODEL_SZ_ARG : 1];
    double *res[MODEL_SZ_RES > 1 ? MODEL_SZ_RES : 1];
    long long iw[MODEL_SZ_IW > 0 ? MODEL_SZ_IW : 1];
    double w[MODEL_SZ_W > 0 ? MODEL_SZ_W : 1];
    double y_new[N_OUTPUTS];
    double x_new[N_STATES + 1];
    double ok[N_ANY_CHECKS + 1];
    double values[4 * N_ANY_CHECKS + 4];
#if MODEL_STEPPED
    double candidate[N_INPUTS];
    double piece[PIECE_SIZE + 1], piece_new[PIECE_SIZE + 1], totals[N_TOTALS + 1], part[N_TOTALS + 1], pieces;
    double dpiece[PIECE_SIZE + 1], dpiece_new[PIECE_SIZE + 1]; /* the pieces' end along the inputs' direction */
#endif
} P3Core;

static void p3_log(P3Core *c, int status, const char *format, ...)
{
    char text[2560];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    if (status == P3_OK && !c->logging_on)
        return;
    c->emit(c->owner, status, status >= P3_FATAL ? "logStatusFatal" : status >= P3_ERROR ? "logStatusError"
            : status == P3_DISCARD ? "logStatusDiscard" : status == P3_WARNING ? "logStatusWarning" : "logAll", text);
}

static void p3_reset(P3Core *c)
{
    memcpy(c->p, PARAMETER_START, sizeof(c->p));
    memcpy(c->u, INPUT_START, sizeof(c->u));
    memset(c->y, 0, sizeof(c->y));
    c->time = 0.0;
    c->phase = P3_INSTANTIATED;
    c->stale = 1;
    c->failure = P3_OK;
    c->parameters_known = 0;
    c->state_known = 0;
    c->discarded = 0;
    c->reason[0] = '\0';
}

/* FMI 3.0 declares the time as a variable (the independent one), FMI 2.0 does not: there its value
 * reference is as undeclared as any other beyond the table. Each glue says which it is. */
#ifndef P3_TIME_DECLARED
#error "define P3_TIME_DECLARED (1: the time has a value reference, FMI 3.0; 0: FMI 2.0) before this header"
#endif

static int p3_kind(unsigned long vr, int *index)
{
    if (vr >= N_VR || (VR_KIND[vr] == P3_TIME && !P3_TIME_DECLARED))
        return P3_NONE;
    *index = VR_INDEX[vr];
    return VR_KIND[vr];
}

/* Append the message of check i (its printf format and four values) to c->reason. */
static void p3_explain(P3Core *c, const char *format, const double *v)
{
    size_t used = strlen(c->reason);
    if (used > 0 && used + 2 < sizeof(c->reason)) {
        strcpy(c->reason + used, "; ");
        used += 2;
    }
    if (used < sizeof(c->reason))
        snprintf(c->reason + used, sizeof(c->reason) - used, format, v[0], v[1], v[2], v[3]);
}

/* The parameter set's checks, run once per set: P3_OK, or P3_ERROR with every problem in reason. */
static int p3_check_parameters(P3Core *c)
{
    if (c->parameters_known)
        return c->parameters_ok ? P3_OK : P3_ERROR;
    c->arg[0] = c->p;
    c->res[0] = c->ok;
    c->res[1] = c->values;
    c->reason[0] = '\0';
    c->parameters_ok = 1;
    if (MODEL_VALIDATE(c->arg, c->res, c->iw, c->w, 0) != 0) {
        c->parameters_ok = 0;
        strcpy(c->reason, "invalid parameters: the parameter check could not be evaluated");
    } else {
        for (int i = 0; i < N_PARAMETER_CHECKS; i++) {
            if (!(c->ok[i] == 1.0)) {
                c->parameters_ok = 0;
                p3_explain(c, PARAMETER_CHECK_MESSAGE[i], c->values + 4 * i);
            }
        }
    }
    c->parameters_known = 1;
    return c->parameters_ok ? P3_OK : P3_ERROR;
}

#if MODEL_HAS_COUPLING
static int p3_coupling(P3Core *c, const double *du, double *out);
#endif

/* Evaluate the outputs for the current inputs when they changed: P3_OK, or the status of the
 * first failed check (its reason in c->reason; c->y keeps the last valid outputs). */
static int p3_evaluate(P3Core *c)
{
    if (!c->stale)
        return c->failure;
    c->stale = 0;
    c->failure = p3_check_parameters(c);
    if (c->failure != P3_OK)
        return c->failure;
    if (!c->state_known) {
        c->arg[0] = c->p;
        c->res[0] = c->x;
        if (MODEL_START(c->arg, c->res, c->iw, c->w, 0) != 0) {
            strcpy(c->reason, "the model's start state could not be evaluated");
            return c->failure = P3_ERROR;
        }
        c->state_known = 1;
    }
    c->arg[0] = c->p;
    c->arg[1] = c->u;
    c->arg[2] = c->x;
    c->res[0] = c->y_new;
    c->res[1] = c->x_new;
    c->res[2] = c->ok;
    c->res[3] = c->values;
    c->reason[0] = '\0';
    if (MODEL_EVALUATE(c->arg, c->res, c->iw, c->w, 0) != 0) {
        strcpy(c->reason, "the model could not be evaluated");
        return c->failure = P3_DISCARD;
    }
    for (int i = 0; i < N_CHECKS; i++) {
        if (!(c->ok[i] == 1.0)) {
            p3_explain(c, CHECK_MESSAGE[i], c->values + 4 * i);
            return c->failure = CHECK_STATUS[i];
        }
    }
#if MODEL_HAS_COUPLING
    int coupled = p3_coupling(c, NULL, c->y_new + (N_OUTPUTS - N_COUPLING_OUTPUTS));
    if (coupled != P3_OK)
        return c->failure = coupled;
#endif
    for (int i = 0; i < N_OUTPUTS; i++) {
        if (!isfinite(c->y_new[i])) {
            snprintf(c->reason, sizeof(c->reason), "output %s would not be finite (%g)", OUTPUT_NAME[i], c->y_new[i]);
            return c->failure = P3_DISCARD;
        }
    }
    memcpy(c->y, c->y_new, sizeof(c->y));
    memcpy(c->x, c->x_new, sizeof(c->x));
    return c->failure = P3_OK;
}

/* Log the reason of a failed evaluation, with the instance's time. */
static int p3_refuse_evaluation(P3Core *c, const char *function, int status)
{
    p3_log(c, status, "%s: %s (at t = %.6g s)", function, c->reason, c->time);
    return status;
}

#if MODEL_STEPPED
/* A stepped model checks an input when it is set: P3_OK, or P3_ERROR with the reason logged and
 * the old value kept. With invalid parameters only finiteness can be checked. */
static int p3_check_input(P3Core *c, const char *function, int index, double value)
{
    memcpy(c->candidate, c->u, sizeof(c->candidate));
    c->candidate[index] = value;
    if (p3_check_parameters(c) != P3_OK) {
        if (isfinite(value))
            return P3_OK;
        p3_log(c, P3_ERROR, "%s: input %s is not finite (%g)", function, INPUT_NAME[index], value);
        return P3_ERROR;
    }
    c->arg[0] = c->p;
    c->arg[1] = c->candidate;
    c->res[0] = c->ok;
    c->res[1] = c->values;
    if (MODEL_INPUTS(c->arg, c->res, c->iw, c->w, 0) != 0) {
        p3_log(c, P3_ERROR, "%s: input %s could not be checked", function, INPUT_NAME[index]);
        return P3_ERROR;
    }
    for (int i = 0; i < N_INPUT_CHECKS; i++) {
        if (!(c->ok[i] == 1.0)) {
            c->reason[0] = '\0';
            p3_explain(c, INPUT_CHECK_MESSAGE[i], c->values + 4 * i);
            p3_log(c, P3_ERROR, "%s: %s (at t = %.6g s)", function, c->reason, c->time);
            return P3_ERROR;
        }
    }
    return P3_OK;
}
#endif

static int p3_set(P3Core *c, const char *function, unsigned long vr, double value)
{
    int index = 0;
    c->discarded = 0;
    switch (p3_kind(vr, &index)) {
    case P3_PARAMETER:
        if (c->phase & (P3_STEPPING | P3_TERMINATED)) {
            p3_log(c, P3_ERROR, "%s: parameter %s is fixed once initialization is over: reset the instance to change"
                   " it (at t = %.6g s)", function, PARAMETER_NAME[index], c->time);
            return P3_ERROR;
        }
        if (!isfinite(value)) {
            p3_log(c, P3_ERROR, "%s: parameter %s must be finite, got %g", function, PARAMETER_NAME[index], value);
            return P3_ERROR;
        }
        if (c->p[index] != value) {
            c->p[index] = value;
            c->parameters_known = c->state_known = 0;
            c->stale = 1;
        }
        return P3_OK;
    case P3_INPUT:
#if MODEL_STEPPED
        if (p3_check_input(c, function, index, value) != P3_OK)
            return P3_ERROR;
#endif
        if (c->u[index] != value || value != value) {
            c->u[index] = value;
            c->stale = 1;
        }
        return P3_OK;
    case P3_OUTPUT:
        p3_log(c, P3_ERROR, "%s: value reference %lu (%s) is an output: it cannot be set", function, vr,
               OUTPUT_NAME[index]);
        return P3_ERROR;
    case P3_TIME:
        p3_log(c, P3_ERROR, "%s: value reference %lu is the time: it cannot be set", function, vr);
        return P3_ERROR;
    default:
        p3_log(c, P3_ERROR, "%s: value reference %lu is not a variable of this FMU", function, vr);
        return P3_ERROR;
    }
}

/* Set many values; on a refusal the values before it stay set, the refused one keeps its old value. */
static int p3_set_many(P3Core *c, const char *function, const unsigned int *vr, size_t n, const double *value)
{
    int worst = P3_OK;
    for (size_t i = 0; i < n; i++) {
        int status = p3_set(c, function, vr[i], value[i]);
        if (status > worst)
            worst = status;
    }
    return worst;
}

static int p3_get_many(P3Core *c, const char *function, const unsigned int *vr, size_t n, double *value)
{
    int status = P3_OK, evaluated = 0;
    for (size_t i = 0; i < n; i++) {
        int index = 0;
        switch (p3_kind(vr[i], &index)) {
        case P3_PARAMETER: value[i] = c->p[index]; break;
        case P3_INPUT: value[i] = c->u[index]; break;
        case P3_TIME: value[i] = c->time; break;
        case P3_OUTPUT:
            if (!evaluated && !c->discarded) {
                evaluated = 1;
                int outcome = p3_evaluate(c);
                if (outcome != P3_OK)
                    status = p3_refuse_evaluation(c, function, outcome);
            }
            value[i] = c->y[index];
            break;
        default:
            p3_log(c, P3_ERROR, "%s: value reference %u is not a variable of this FMU", function, vr[i]);
            return P3_ERROR;
        }
    }
    return status;
}

/* ExitInitializationMode: the parameters and the initial inputs must be usable. */
static int p3_exit_initialization(P3Core *c, const char *function)
{
#if MODEL_STEPPED
    if (p3_check_parameters(c) == P3_OK) {
        for (int i = 0; i < N_INPUTS; i++)
            if (p3_check_input(c, function, i, c->u[i]) != P3_OK)
                return P3_ERROR; /* the initial input is refused: logged; set another and call again */
    }
#endif
    int outcome = p3_evaluate(c);
    if (outcome != P3_OK) {
        p3_refuse_evaluation(c, function, P3_ERROR);
        return P3_ERROR; /* the instance stays in initialization mode: correct the values and call again */
    }
    c->phase = P3_STEPPING;
    return P3_OK;
}

#if MODEL_STEPPED
/* The step of h from the state x as one piece, or cut into the pieces step_start asks for
 * (each from the last one's end): the end in c->piece, the integrals in c->totals, and
 * c->arg[0..3] set to (p, u, x, the end). With du, also the end's derivative along the inputs'
 * direction du in c->dpiece (the forward derivatives of step_start and of each piece, the
 * number of pieces constant there). */
static int p3_pieces(P3Core *c, double h, const double *du)
{
    double piece_h = 0.0;
    c->arg[0] = c->p;
    c->arg[1] = c->u;
    c->arg[2] = c->x;
    c->arg[3] = &h;
    c->res[0] = c->piece;
    c->res[1] = c->totals;
    c->res[2] = &c->pieces;
    if (MODEL_STEP_START(c->arg, c->res, c->iw, c->w, 0) != 0) {
        strcpy(c->reason, "the step could not be evaluated");
        return P3_DISCARD;
    }
    if (du != NULL && !(c->pieces > 0.0)) {
        c->arg[MODEL_STEP_START_N_IN] = du; /* the seed after the function's own arguments */
        c->res[0] = c->dpiece;
        if (MODEL_STEP_START_FWD(c->arg, c->res, c->iw, c->w, 0) != 0) {
            strcpy(c->reason, "the step's derivatives could not be evaluated");
            return P3_DISCARD;
        }
    }
    if (c->pieces > 0.0) {
        int n = (int)c->pieces; /* step_start bounds it */
        memcpy(c->piece, c->x, sizeof(double) * PIECE_SIZE);
        memset(c->totals, 0, sizeof(c->totals));
        memset(c->dpiece, 0, sizeof(c->dpiece)); /* the first piece starts from the state */
        piece_h = h / n;
        for (int k = 0; k < n; k++) {
            c->arg[0] = c->p;
            c->arg[1] = c->u;
            c->arg[2] = c->x;
            c->arg[3] = c->piece;
            c->arg[4] = &piece_h;
            c->arg[5] = &h; /* the whole step's: its electrical law holds in every piece */
            c->res[0] = c->piece_new;
            c->res[1] = c->part;
            if (MODEL_PIECE(c->arg, c->res, c->iw, c->w, 0) != 0) {
                strcpy(c->reason, "a sub-step could not be evaluated");
                return P3_DISCARD;
            }
            if (du != NULL) { /* from the piece's start, still in c->piece; the seeds after its arguments */
                c->arg[MODEL_PIECE_N_IN] = du;
                c->arg[MODEL_PIECE_N_IN + 1] = c->dpiece;
                c->res[0] = c->dpiece_new;
                if (MODEL_PIECE_FWD(c->arg, c->res, c->iw, c->w, 0) != 0) {
                    strcpy(c->reason, "a sub-step's derivatives could not be evaluated");
                    return P3_DISCARD;
                }
                memcpy(c->dpiece, c->dpiece_new, sizeof(double) * PIECE_SIZE);
            }
            memcpy(c->piece, c->piece_new, sizeof(double) * PIECE_SIZE);
            for (int i = 0; i < N_TOTALS; i++)
                c->totals[i] += c->part[i];
        }
    }
    /* what takes the step's end next (step_end, coupling) reads p, u, x and the end first */
    c->arg[0] = c->p;
    c->arg[1] = c->u;
    c->arg[2] = c->x;
    c->arg[3] = c->piece;
    return P3_OK;
}

/* One step of h of a stepped model, from its state x: its pieces, then step_end's new state and
 * checks. P3_OK with x moved on, or the failed check's status with x as it was. */
static int p3_step_model(P3Core *c, double h)
{
    if (p3_check_parameters(c) != P3_OK)
        return P3_ERROR;
    if (!c->state_known) {
        c->arg[0] = c->p;
        c->res[0] = c->x;
        if (MODEL_START(c->arg, c->res, c->iw, c->w, 0) != 0) {
            strcpy(c->reason, "the model's start state could not be evaluated");
            return P3_ERROR;
        }
        c->state_known = 1;
    }
    int outcome = p3_pieces(c, h, NULL);
    if (outcome != P3_OK)
        return outcome;
    c->arg[4] = c->totals;
    c->arg[5] = &h;
    c->res[0] = c->x_new;
    c->res[1] = c->ok;
    c->res[2] = c->values;
    c->reason[0] = '\0';
    if (MODEL_STEP_END(c->arg, c->res, c->iw, c->w, 0) != 0) {
        strcpy(c->reason, "the step could not be evaluated");
        return P3_DISCARD;
    }
    for (int i = 0; i < N_STEP_CHECKS; i++) {
        if (!(c->ok[i] == 1.0)) {
            p3_explain(c, STEP_CHECK_MESSAGE[i], c->values + 4 * i);
            return STEP_CHECK_STATUS[i];
        }
    }
    memcpy(c->x, c->x_new, sizeof(double) * N_STATES);
    c->stale = 1; /* the outputs follow the state */
    return P3_OK;
}
#endif

#if MODEL_HAS_COUPLING
/* The last outputs, the coupling's: the step of the parameter COUPLING_STEP_INDEX from the
 * state x with the inputs as they are (its pieces only: nothing is kept), into out; with du,
 * their derivatives along the inputs' direction du instead. */
static int p3_coupling(P3Core *c, const double *du, double *out)
{
    int outcome = p3_pieces(c, c->p[COUPLING_STEP_INDEX], du);
    if (outcome != P3_OK)
        return outcome;
    c->res[0] = out;
    int failed;
    if (du == NULL) {
        failed = MODEL_COUPLING(c->arg, c->res, c->iw, c->w, 0) != 0;
    } else {
        c->arg[MODEL_COUPLING_N_IN] = du;
        c->arg[MODEL_COUPLING_N_IN + 1] = c->dpiece;
        failed = MODEL_COUPLING_FWD(c->arg, c->res, c->iw, c->w, 0) != 0;
    }
    if (failed) {
        strcpy(c->reason, du == NULL ? "the coupling outputs could not be evaluated"
                                     : "the coupling outputs' derivatives could not be evaluated");
        return P3_DISCARD;
    }
    return P3_OK;
}
#endif

/* The outputs' derivatives along the inputs' direction du, into dy, at the inputs and the state
 * the outputs are evaluated at (evaluated first if they changed): P3_OK, or the status of the
 * evaluation that fails (its reason in c->reason). The state is where the evaluation left it:
 * for the mechanics, the pose found for these inputs, where Newton's iteration stays. */
static int p3_derivatives(P3Core *c, const double *du, double *dy)
{
    int outcome = p3_evaluate(c);
    if (outcome != P3_OK)
        return outcome;
    c->arg[0] = c->p;
    c->arg[1] = c->u;
    c->arg[2] = c->x;
    c->arg[MODEL_EVALUATE_N_IN] = du;
    c->res[0] = dy;
    if (MODEL_EVALUATE_FWD(c->arg, c->res, c->iw, c->w, 0) != 0) {
        strcpy(c->reason, "the outputs' derivatives could not be evaluated");
        return P3_DISCARD;
    }
#if MODEL_HAS_COUPLING
    outcome = p3_coupling(c, du, dy + (N_OUTPUTS - N_COUPLING_OUTPUTS));
    if (outcome != P3_OK)
        return outcome;
#endif
    for (int i = 0; i < N_OUTPUTS; i++) {
        if (!isfinite(dy[i])) {
            snprintf(c->reason, sizeof(c->reason), "the derivative of output %s would not be finite (%g)",
                     OUTPUT_NAME[i], dy[i]);
            return P3_DISCARD;
        }
    }
    return P3_OK;
}

/* What a value reference names, for a refusal: "an output (lambda_A)", "a parameter (r)", ... */
static void p3_describe(unsigned long vr, char *text, size_t size)
{
    int index = 0;
    switch (p3_kind(vr, &index)) {
    case P3_PARAMETER: snprintf(text, size, "a parameter (%s)", PARAMETER_NAME[index]); break;
    case P3_INPUT: snprintf(text, size, "an input (%s)", INPUT_NAME[index]); break;
    case P3_OUTPUT: snprintf(text, size, "an output (%s)", OUTPUT_NAME[index]); break;
    case P3_TIME: snprintf(text, size, "the time"); break;
    default: snprintf(text, size, "not a variable of this FMU"); break;
    }
}

/* GetDirectionalDerivative: the derivatives of the outputs `unknowns` along the inputs `knowns`
 * with one seed each (sum_j d unknown_i / d known_j seed_j), into sensitivity. Only outputs by
 * inputs: a known that is no input, an unknown that is no output, a seed that is not finite are
 * refused with P3_ERROR and nothing computed. */
static int p3_directional_derivative(P3Core *c, const char *function, const unsigned int *unknowns, size_t n_unknowns,
                                     const unsigned int *knowns, size_t n_knowns, const double *seed,
                                     double *sensitivity)
{
    double du[N_INPUTS + 1], dy[N_OUTPUTS + 1];
    char what[160];
    if (!MODEL_HAS_DERIVATIVES) {
        p3_log(c, P3_ERROR, "%s: this build of the FMU has no directional derivatives (pupu3 build-fmu --native"
               " builds them; pupu3 cosim's cache leaves them out)", function);
        return P3_ERROR;
    }
    memset(du, 0, sizeof(du));
    for (size_t j = 0; j < n_knowns; j++) {
        int index = 0;
        if (p3_kind(knowns[j], &index) != P3_INPUT) {
            p3_describe(knowns[j], what, sizeof(what));
            p3_log(c, P3_ERROR, "%s: known %lu, value reference %u, is %s: the derivatives are by the inputs only",
                   function, (unsigned long)j, knowns[j], what);
            return P3_ERROR;
        }
        if (!isfinite(seed[j])) {
            p3_log(c, P3_ERROR, "%s: the seed of input %s must be finite, got %g", function, INPUT_NAME[index],
                   seed[j]);
            return P3_ERROR;
        }
        du[index] += seed[j];
    }
    for (size_t i = 0; i < n_unknowns; i++) {
        int index = 0;
        if (p3_kind(unknowns[i], &index) != P3_OUTPUT) {
            p3_describe(unknowns[i], what, sizeof(what));
            p3_log(c, P3_ERROR, "%s: unknown %lu, value reference %u, is %s: the derivatives are of the outputs only",
                   function, (unsigned long)i, unknowns[i], what);
            return P3_ERROR;
        }
    }
    if (n_unknowns == 0)
        return P3_OK;
    int outcome = p3_derivatives(c, du, dy);
    if (outcome != P3_OK)
        return p3_refuse_evaluation(c, function, outcome);
    for (size_t i = 0; i < n_unknowns; i++) {
        int index = 0;
        p3_kind(unknowns[i], &index);
        sensitivity[i] = dy[index];
    }
    return P3_OK;
}

/* DoStep: outputs follow the inputs, so a step only checks that they can be evaluated and
 * advances the time; a step whose inputs cannot be evaluated is discarded at the same time. */
static int p3_do_step(P3Core *c, const char *function, double point, double step)
{
    if (!isfinite(step) || !(step > 0.0)) {
        p3_log(c, P3_ERROR, "%s: the communication step size must be a positive number, got %g", function, step);
        return P3_ERROR;
    }
    double slack = 1e-3 * step + 1e-12 * fabs(c->time);
    if (!isfinite(point) || fabs(point - c->time) > slack) {
        p3_log(c, P3_ERROR, "%s: the communication point %.17g s is not the instance's time %.17g s", function,
               point, c->time);
        return P3_ERROR;
    }
    c->time = point;
#if MODEL_STEPPED
    int outcome = p3_step_model(c, step);
#else
    int outcome = p3_evaluate(c);
#endif
    if (outcome != P3_OK) {
        c->discarded = 1;
        return p3_refuse_evaluation(c, function, outcome);
    }
    c->discarded = 0;
    c->time = point + step;
    return P3_OK;
}

/* SetupExperiment (FMI 2.0) or EnterInitializationMode (FMI 3.0): the start time. */
static int p3_start(P3Core *c, const char *function, double start, int stop_defined, double stop)
{
    if (!isfinite(start) || (stop_defined && !(stop >= start))) {
        p3_log(c, P3_ERROR, "%s: the start time %g s must be finite and not after the stop time %g s", function,
               start, stop_defined ? stop : INFINITY);
        return P3_ERROR;
    }
    c->time = start;
    return P3_OK;
}

static const char *p3_phase_name(int phase)
{
    switch (phase) {
    case P3_INSTANTIATED: return "instantiated";
    case P3_INITIALIZATION: return "initialization mode";
    case P3_STEPPING: return "step mode";
    case P3_TERMINATED: return "terminated";
    default: return "unknown";
    }
}

static int p3_allowed(P3Core *c, const char *function, int phases)
{
    if (c->phase & phases)
        return 1;
    p3_log(c, P3_ERROR, "%s: illegal call sequence: the instance is in state '%s'", function,
           p3_phase_name(c->phase));
    return 0;
}

static const char *const P3_CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                             "logStatusFatal", "logAll"};

/* SetDebugLogging: the categories must be the model description's (Warning and worse are logged anyway). */
static int p3_debug_logging(P3Core *c, const char *function, int on, size_t n, const char *const categories[])
{
    if (n > 0 && categories == NULL) {
        p3_log(c, P3_ERROR, "%s: NULL array for %lu categories", function, (unsigned long)n);
        return P3_ERROR;
    }
    for (size_t i = 0; i < n; i++) {
        int known = 0;
        for (size_t k = 0; k < sizeof(P3_CATEGORIES) / sizeof(P3_CATEGORIES[0]); k++)
            known |= categories[i] != NULL && strcmp(categories[i], P3_CATEGORIES[k]) == 0;
        if (!known) {
            p3_log(c, P3_ERROR, "%s: unknown log category '%s' (this FMU has logStatusWarning, logStatusDiscard,"
                   " logStatusError, logStatusFatal, logAll)", function, categories[i] ? categories[i] : "(null)");
            return P3_ERROR;
        }
    }
    c->logging_on = on ? 1 : 0;
    return P3_OK;
}

#endif
