/* qfi_fmi2_cs.c: the FMI 2.0 Co-Simulation interface of a controller qfi exported, over the
 * model that qfi_fmu_model.h defines (generated with the FMU; see there):
 *
 *   q_model                the model's values: the controller's state, inputs, outputs,
 *                          parameters (an FMU state is a copy of it, with the time);
 *   q_model_start(m)       every value at its start, the controller at rest;
 *   q_model_sample(m)      one control sample at the inputs as they stand (Q_SAMPLED), or the
 *                          outputs of the inputs as they stand (a static map);
 *   q_model_real(m, vr)    the address of the real variable of value reference vr, or NULL;
 *   q_model_check(vr, v)   why v cannot be the value of parameter vr, or NULL;
 *   q_kind[vr], q_names[vr], Q_REALS, Q_GUID, Q_SAMPLED, Q_TS.
 *
 * A sampled controller (Q_SAMPLED) samples at t0 + k*Q_TS (t0 the experiment's start): each
 * fmi2DoStep(t, h) takes every sample in [t, t + h) at the inputs set before the call, and its
 * outputs are the last sample's, held. Its outputs therefore depend on the inputs only through
 * a step (no direct feedthrough), so a master that steps the controller before the plant, as a
 * Gauss-Seidel master does, applies sample k over [t_k, t_k + h) exactly as qfi's simulator
 * does. A static map (an FC alone) has outputs that follow its inputs at once.
 *
 * This file is the same in every FMU qfi writes; only qfi_fmu_model.h and the controller's
 * module differ. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qfi_fmi2.h"
#include "qfi_fmu_model.h"

enum { Q_INSTANTIATED, Q_INITIALIZING, Q_STEPPING, Q_TERMINATED };

/* What an FMU state holds: everything a step reads or writes. No pointers. */
typedef struct {
    q_model model;
    double time, start_time;
    double samples; /* the index of the next sample (a whole number below 2^53) */
    int dirty;      /* an input changed since the outputs were last computed (static maps) */
} q_state;

typedef struct {
    q_state st;
    int phase;
    int logging;
    char name[256];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} q_instance;

/* The magic that starts a serialized FMU state, then its size, then the state. */
static const char q_magic[16] = "qfi-fmu-state-1";

/* Logs a message (an error always; else only with debug logging on). The logger gets the text
 * formatted, with no arguments left: it is passed as the format, so a '%' is written as '?'. */
static void q_log(q_instance *c, fmi2Status status, const char *category, const char *format, ...) {
    char text[512];
    va_list args;
    size_t i;
    if (c == NULL || c->logger == NULL || (!c->logging && status < fmi2Error)) return;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    for (i = 0; text[i] != '\0'; i++)
        if (text[i] == '%') text[i] = '?';
    c->logger(c->env, c->name, status, category, text);
}

static fmi2Status q_fail(q_instance *c, const char *function, const char *why) {
    q_log(c, fmi2Error, "logStatusError", "%s: %s", function, why);
    return fmi2Error;
}

/* Whether c may be called with function in its phase: a bit per phase in allowed. */
static int q_in(q_instance *c, const char *function, int allowed) {
    static const char *const phases[] = {"instantiated", "in initialization mode", "stepping", "terminated"};
    if (c == NULL) return 0;
    if (allowed & (1 << c->phase)) return 1;
    q_log(c, fmi2Error, "logStatusError", "%s: not allowed when the FMU is %s", function, phases[c->phase]);
    return 0;
}

#define Q_ANY_LIVE ((1 << Q_INSTANTIATED) | (1 << Q_INITIALIZING) | (1 << Q_STEPPING) | (1 << Q_TERMINATED))

static void q_restart(q_instance *c) {
    memset(&c->st, 0, sizeof c->st);
    q_model_start(&c->st.model);
    c->st.dirty = 1;
    c->phase = Q_INSTANTIATED;
}

/* A static map's outputs at its inputs, when an input changed. */
static void q_settle(q_instance *c) {
#if !Q_SAMPLED
    if (c->st.dirty) {
        q_model_sample(&c->st.model);
        c->st.dirty = 0;
    }
#else
    (void)c;
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    q_instance *c = (q_instance *)component;
    size_t i;
    if (!q_in(c, "fmi2SetDebugLogging", Q_ANY_LIVE)) return fmi2Error;
    for (i = 0; i < n; i++)
        if (categories[i] == NULL ||
            (strcmp(categories[i], "logAll") != 0 && strcmp(categories[i], "logStatusError") != 0))
            return q_fail(c, "fmi2SetDebugLogging", "unknown log category (expected logAll or logStatusError)");
    c->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    q_instance *c;
    (void)location;
    (void)visible;
    if (functions == NULL || name == NULL || name[0] == '\0') return NULL;
    c = (q_instance *)calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    strncpy(c->name, name, sizeof c->name - 1);
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging = logging ? 1 : 0;
    if (type != fmi2CoSimulation) {
        q_log(c, fmi2Error, "logStatusError", "fmi2Instantiate: this FMU is for Co-Simulation only");
        free(c);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, Q_GUID) != 0) {
        q_log(c, fmi2Error, "logStatusError", "fmi2Instantiate: the GUID is not this FMU's (%s)", Q_GUID);
        free(c);
        return NULL;
    }
    q_restart(c);
    return c;
}

void fmi2FreeInstance(fmi2Component component) { free(component); }

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    q_instance *c = (q_instance *)component;
    (void)tolerance_defined;
    (void)tolerance;
    (void)stop_defined;
    (void)stop;
    if (!q_in(c, "fmi2SetupExperiment", 1 << Q_INSTANTIATED)) return fmi2Error;
    if (!isfinite(start)) return q_fail(c, "fmi2SetupExperiment", "the start time is not finite");
    c->st.start_time = start;
    c->st.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2EnterInitializationMode", 1 << Q_INSTANTIATED)) return fmi2Error;
    c->phase = Q_INITIALIZING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2ExitInitializationMode", 1 << Q_INITIALIZING)) return fmi2Error;
    q_settle(c);
    c->phase = Q_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2Terminate", 1 << Q_STEPPING)) return fmi2Error;
    c->phase = Q_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2Reset", Q_ANY_LIVE)) return fmi2Error;
    q_restart(c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    q_instance *c = (q_instance *)component;
    size_t i;
    if (!q_in(c, "fmi2GetReal", Q_ANY_LIVE)) return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) return q_fail(c, "fmi2GetReal", "a null array");
    if (c->phase != Q_INSTANTIATED) q_settle(c);
    for (i = 0; i < n; i++) {
        double *p = q_model_real(&c->st.model, vr[i]);
        if (p == NULL) {
            q_log(c, fmi2Error, "logStatusError", "fmi2GetReal: no real variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = *p;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    q_instance *c = (q_instance *)component;
    size_t i;
    if (!q_in(c, "fmi2SetReal", (1 << Q_INSTANTIATED) | (1 << Q_INITIALIZING) | (1 << Q_STEPPING))) return fmi2Error;
    if (n > 0 && (vr == NULL || value == NULL)) return q_fail(c, "fmi2SetReal", "a null array");
    /* Every reference is checked before any value is set: a refused call changes nothing. */
    for (i = 0; i < n; i++) {
        const char *why;
        int kind;
        if (q_model_real(&c->st.model, vr[i]) == NULL) {
            q_log(c, fmi2Error, "logStatusError", "fmi2SetReal: no real variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        kind = q_kind[vr[i]];
        if (kind == Q_OUTPUT || kind == Q_LOCAL || kind == Q_CONSTANT) {
            q_log(c, fmi2Error, "logStatusError", "fmi2SetReal: `%s` is not an input or a parameter", q_names[vr[i]]);
            return fmi2Error;
        }
        if (kind == Q_FIXED && c->phase == Q_STEPPING) {
            q_log(c, fmi2Error, "logStatusError", "fmi2SetReal: `%s` is fixed once initialization ends",
                  q_names[vr[i]]);
            return fmi2Error;
        }
        why = q_model_check(vr[i], value[i]);
        if (why != NULL) {
            q_log(c, fmi2Error, "logStatusError", "fmi2SetReal: `%s` = %g: %s", q_names[vr[i]], value[i], why);
            return fmi2Error;
        }
    }
    for (i = 0; i < n; i++) {
        *q_model_real(&c->st.model, vr[i]) = value[i];
        if (q_kind[vr[i]] == Q_INPUT) c->st.dirty = 1;
    }
    return fmi2OK;
}

/* This FMU has real variables only. */
static fmi2Status q_none(q_instance *c, const char *function, size_t n) {
    if (!q_in(c, function, Q_ANY_LIVE)) return fmi2Error;
    return n == 0 ? fmi2OK : q_fail(c, function, "this FMU has real variables only");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2GetInteger", n);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2GetBoolean", n);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2GetString", n);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2SetInteger", n);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2SetBoolean", n);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return q_none((q_instance *)c, "fmi2SetString", n);
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state) {
    q_instance *c = (q_instance *)component;
    q_state *s;
    if (!q_in(c, "fmi2GetFMUstate", Q_ANY_LIVE)) return fmi2Error;
    if (state == NULL) return q_fail(c, "fmi2GetFMUstate", "a null state pointer");
    s = (q_state *)*state;
    if (s == NULL) {
        s = (q_state *)malloc(sizeof *s);
        if (s == NULL) return q_fail(c, "fmi2GetFMUstate", "out of memory");
    }
    *s = c->st;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2SetFMUstate", Q_ANY_LIVE)) return fmi2Error;
    if (state == NULL) return q_fail(c, "fmi2SetFMUstate", "a null state");
    c->st = *(const q_state *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2FreeFMUstate", Q_ANY_LIVE)) return fmi2Error;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size) {
    q_instance *c = (q_instance *)component;
    (void)state;
    if (!q_in(c, "fmi2SerializedFMUstateSize", Q_ANY_LIVE)) return fmi2Error;
    if (size == NULL) return q_fail(c, "fmi2SerializedFMUstateSize", "a null size pointer");
    *size = sizeof q_magic + sizeof(size_t) + sizeof(q_state);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    q_instance *c = (q_instance *)component;
    const size_t body = sizeof(q_state);
    if (!q_in(c, "fmi2SerializeFMUstate", Q_ANY_LIVE)) return fmi2Error;
    if (state == NULL || bytes == NULL) return q_fail(c, "fmi2SerializeFMUstate", "a null state or array");
    if (size < sizeof q_magic + sizeof body + body)
        return q_fail(c, "fmi2SerializeFMUstate", "the array is shorter than fmi2SerializedFMUstateSize");
    memcpy(bytes, q_magic, sizeof q_magic);
    memcpy(bytes + sizeof q_magic, &body, sizeof body);
    memcpy(bytes + sizeof q_magic + sizeof body, state, body);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    q_instance *c = (q_instance *)component;
    size_t body = 0;
    q_state *s;
    if (!q_in(c, "fmi2DeSerializeFMUstate", Q_ANY_LIVE)) return fmi2Error;
    if (bytes == NULL || state == NULL) return q_fail(c, "fmi2DeSerializeFMUstate", "a null array or state pointer");
    if (size >= sizeof q_magic + sizeof body) memcpy(&body, bytes + sizeof q_magic, sizeof body);
    if (size != sizeof q_magic + sizeof body + sizeof(q_state) || memcmp(bytes, q_magic, sizeof q_magic) != 0 ||
        body != sizeof(q_state))
        return q_fail(c, "fmi2DeSerializeFMUstate", "not a state this FMU serialized");
    s = (q_state *)*state;
    if (s == NULL) {
        s = (q_state *)malloc(sizeof *s);
        if (s == NULL) return q_fail(c, "fmi2DeSerializeFMUstate", "out of memory");
    }
    memcpy(s, bytes + sizeof q_magic + sizeof body, sizeof *s);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknowns[], size_t n_unknowns,
                                        const fmi2ValueReference knowns[], size_t n_knowns, const fmi2Real dv_known[],
                                        fmi2Real dv_unknown[]) {
    (void)unknowns;
    (void)n_unknowns;
    (void)knowns;
    (void)n_knowns;
    (void)dv_known;
    (void)dv_unknown;
    return q_fail((q_instance *)c, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
}

/* Model Exchange: not this FMU's kind (fmi2Instantiate refuses it); the functions exist so
 * that an importer that looks every symbol up finds them. */
static fmi2Status q_not_me(fmi2Component c, const char *function) {
    return q_fail((q_instance *)c, function, "this FMU is for Co-Simulation only");
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { return q_not_me(c, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)info;
    return q_not_me(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return q_not_me(c, "fmi2EnterContinuousTimeMode"); }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate) {
    (void)no_set_prior;
    (void)enter_event;
    (void)terminate;
    return q_not_me(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    (void)t;
    return q_not_me(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    (void)x;
    (void)n;
    return q_not_me(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    (void)dx;
    (void)n;
    return q_not_me(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    (void)z;
    (void)n;
    return q_not_me(c, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)x;
    (void)n;
    return q_not_me(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)x;
    (void)n;
    return q_not_me(c, "fmi2GetNominalsOfContinuousStates");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (n == 0) return fmi2OK;
    return q_fail((q_instance *)c, "fmi2SetRealInputDerivatives", "inputs are not interpolated (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    if (n == 0) return fmi2OK;
    return q_fail((q_instance *)c, "fmi2GetRealOutputDerivatives", "no output derivatives (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    q_instance *c = (q_instance *)component;
    double end;
    (void)no_set_prior;
    if (!q_in(c, "fmi2DoStep", 1 << Q_STEPPING)) return fmi2Error;
    if (!isfinite(t) || !isfinite(h) || h < 0.0) return q_fail(c, "fmi2DoStep", "a step of no finite size");
    if (fabs(t - c->st.time) > 1e-9 * (1.0 + fabs(t))) {
        q_log(c, fmi2Error, "logStatusError", "fmi2DoStep: the communication point %.17g is not the FMU's time %.17g",
              t, c->st.time);
        return fmi2Error;
    }
    end = t + h;
#if Q_SAMPLED
    /* Every sample instant in [t, t + h), each at the inputs as set; a millionth of a period's
     * slack keeps the instants of a master that adds up its steps. */
    while (c->st.start_time + c->st.samples * Q_TS < end - 1e-6 * Q_TS) {
        q_model_sample(&c->st.model);
        c->st.samples += 1.0;
    }
#else
    q_settle(c);
#endif
    c->st.time = end;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return q_fail((q_instance *)c, "fmi2CancelStep", "steps are not asynchronous (canRunAsynchronuously=false)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    (void)kind;
    (void)value;
    return q_fail((q_instance *)c, "fmi2GetStatus", "no step is ever pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind kind, fmi2Real *value) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2GetRealStatus", Q_ANY_LIVE)) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime || value == NULL)
        return q_fail(c, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is a real status");
    *value = c->st.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    (void)kind;
    (void)value;
    return q_fail((q_instance *)c, "fmi2GetIntegerStatus", "no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind kind, fmi2Boolean *value) {
    q_instance *c = (q_instance *)component;
    if (!q_in(c, "fmi2GetBooleanStatus", Q_ANY_LIVE)) return fmi2Error;
    if (kind != fmi2Terminated || value == NULL)
        return q_fail(c, "fmi2GetBooleanStatus", "only fmi2Terminated is a boolean status");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    (void)kind;
    (void)value;
    return q_fail((q_instance *)c, "fmi2GetStringStatus", "no string status");
}
