/* cartpole.c: the cart-pole of qfi's reference paper (equations 3-5 as printed; qfi's
 * `--plant cartpole`) as an FMI 2.0 FMU, Model Exchange and Co-Simulation in one library.
 *
 * States theta (pole angle from upright, rad), dtheta (rad/s), z (cart position, m), dz (m/s);
 * inputs u (the command, N) and xi (the disturbance force, N), which act together on the cart;
 * fixed parameters m_c, m, l, k, a1, a2, g as qfi's cart-pole names them. Model Exchange gives
 * the derivatives; Co-Simulation integrates them itself by the classical Runge-Kutta method in
 * sub-steps of at most `solver_step` seconds, the inputs held over each communication step.
 *
 * The arithmetic is qfi's built-in plant's, operation for operation, its sine and cosine
 * included (qfi's: the same reduction and kernels, so that a run gives qfi's bits; the C
 * library's may differ by an ulp, which a controller's discrete choices can amplify).
 * Build: `qfi fmu build examples/fmu/cartpole --out cartpole.fmu`. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qfi_fmi2.h"

#define GUID "{5d2c83a1-7b4e-4f0a-9c61-0a9e3c2f7d14}"

/* Value references, as modelDescription.xml gives them. */
enum {
    VR_THETA, VR_DTHETA, VR_Z, VR_DZ,             /* the states */
    VR_DER_THETA, VR_DER_DTHETA, VR_DER_Z, VR_DER_DZ, /* their derivatives */
    VR_U, VR_XI,                                  /* the inputs */
    VR_M_C, VR_M, VR_L, VR_K, VR_A1, VR_A2, VR_G, /* the plant's parameters */
    VR_SOLVER_STEP,                               /* Co-Simulation's sub-step */
    N_REALS
};

enum { INSTANTIATED, INITIALIZING, RUNNING, TERMINATED };

typedef struct {
    double r[N_REALS];
    double time;
    int phase;
    int me;    /* Model Exchange (else Co-Simulation) */
    int dirty; /* a state or an input changed since the derivatives were computed */
    int logging;
    char name[128];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
} model;

static void report(model *m, fmi2Status status, const char *message) {
    if (m->logger != NULL && (status >= fmi2Error || m->logging))
        m->logger(m->env, m->name, status, status >= fmi2Error ? "logStatusError" : "logAll", message);
}

static fmi2Status fail(model *m, const char *message) {
    report(m, fmi2Error, message);
    return fmi2Error;
}

/* sin x and cos x together, as qfi computes them: Cody-Waite reduction by pi/2 (pi/2 in three
 * pieces of 33 bits) and fdlibm's minimax kernels on [-pi/4, pi/4]; the C library's beyond
 * |x| = 823550. */
static void sin_cos(double x, double *s, double *c) {
    static const double pio2_1 = 1.57079632673412561417e+00, pio2_2 = 6.07710050630396597660e-11,
                        pio2_3 = 2.02226624871116645580e-21, two_over_pi = 6.36619772367581382433e-01;
    static const double s1 = -1.66666666666666324348e-01, s2 = 8.33333333332248946124e-03,
                        s3 = -1.98412698298579493134e-04, s4 = 2.75573137070700676789e-06,
                        s5 = -2.50507602534068634195e-08, s6 = 1.58969099521155010221e-10;
    static const double c1 = 4.16666666666666019037e-02, c2 = -1.38888888888741095749e-03,
                        c3 = 2.48015872894767294178e-05, c4 = -2.75573143513906633035e-07,
                        c5 = 2.08757232129817482790e-09, c6 = -1.13596475577881948265e-11;
    double k = 0.0, r = x, z, ks, kc, qx, hz, a;
    long long quadrant;
    if (isnan(x) || fabs(x) >= 823550.0) {
        *s = sin(x);
        *c = cos(x);
        return;
    }
    if (fabs(x) > 0.78539816339744830962) {
        k = round(x * two_over_pi);
        r = ((x - k * pio2_1) - k * pio2_2) - k * pio2_3;
    }
    z = r * r;
    ks = r + z * r * (s1 + z * (s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)))));
    a = z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
    qx = fabs(r) < 0.3 ? 0.0 : (fabs(r) > 0.78125 ? 0.28125 : 0.25 * z);
    hz = 0.5 * z - qx;
    kc = (1.0 - qx) - (hz - z * a);
    quadrant = ((long long)k % 4 + 4) % 4;
    switch (quadrant) {
    case 0: *s = ks; *c = kc; break;
    case 1: *s = kc; *c = -ks; break;
    case 2: *s = -ks; *c = -kc; break;
    default: *s = -kc; *c = ks; break;
    }
}

/* The derivatives at the state x[4] with the force F on the cart, as qfi's plant. */
static void derivatives(const model *m, const double x[4], double force, double dx[4]) {
    const double *r = m->r;
    const double mass = r[VR_M_C] + r[VR_M];
    const double inv_mass = 1.0 / mass, m_over_mass = r[VR_M] / mass, ml = r[VR_M] * r[VR_L];
    const double th = x[0], dth = x[1], z = x[2], dz = x[3];
    double s, c, inv_denom;
    sin_cos(th, &s, &c);
    inv_denom = 1.0 / (r[VR_L] * (4.0 / 3.0 - m_over_mass * c * c));
    const double ddth =
        (r[VR_G] * s + c * (force + r[VR_A1] * dz + r[VR_A2] * z - ml * dth * dth * s) * inv_mass - r[VR_K] * dth) *
        inv_denom;
    const double ddz = (force - r[VR_A1] * dz - r[VR_A2] * z + ml * (dth * dth * s - ddth * c)) * inv_mass;
    dx[0] = dth;
    dx[1] = ddth;
    dx[2] = dz;
    dx[3] = ddz;
}

/* The derivative variables at the current state and inputs, when these changed. */
static void update(model *m) {
    if (!m->dirty) return;
    derivatives(m, &m->r[VR_THETA], m->r[VR_U] + m->r[VR_XI], &m->r[VR_DER_THETA]);
    m->dirty = 0;
}

/* Every value at its start, before initialization. */
static void start(model *m) {
    memset(m->r, 0, sizeof m->r);
    m->r[VR_THETA] = 0.17453292519943295; /* 10 degrees */
    m->r[VR_DTHETA] = 0.1;
    m->r[VR_M_C] = 1.0;
    m->r[VR_M] = 0.1;
    m->r[VR_L] = 0.54;
    m->r[VR_K] = 0.4;
    m->r[VR_A1] = 0.1;
    m->r[VR_A2] = 5.0;
    m->r[VR_G] = 9.8;
    m->r[VR_SOLVER_STEP] = 0.001;
    m->time = 0.0;
    m->phase = INSTANTIATED;
    m->dirty = 1;
}

static int finite4(const double x[4]) { return isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]) && isfinite(x[3]); }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n;
    (void)categories;
    if (c == NULL) return fmi2Error;
    ((model *)c)->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    model *m;
    (void)location;
    (void)visible;
    if (functions == NULL || name == NULL) return NULL;
    m = (model *)calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    strncpy(m->name, name, sizeof m->name - 1);
    m->logger = functions->logger;
    m->env = functions->componentEnvironment;
    m->logging = logging ? 1 : 0;
    m->me = type == fmi2ModelExchange;
    if (guid == NULL || strcmp(guid, GUID) != 0) {
        report(m, fmi2Error, "fmi2Instantiate: the GUID is not this FMU's");
        free(m);
        return NULL;
    }
    start(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tolerance_defined;
    (void)tolerance;
    (void)stop_defined;
    (void)stop;
    if (c == NULL) return fmi2Error;
    ((model *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    model *m = (model *)c;
    if (m == NULL || m->phase != INSTANTIATED) return m == NULL ? fmi2Error : fail(m, "fmi2EnterInitializationMode: not now");
    m->phase = INITIALIZING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    model *m = (model *)c;
    if (m == NULL || m->phase != INITIALIZING) return m == NULL ? fmi2Error : fail(m, "fmi2ExitInitializationMode: not now");
    if (!(m->r[VR_M_C] + m->r[VR_M] > 0.0) || !(m->r[VR_L] > 0.0) || !(m->r[VR_SOLVER_STEP] > 0.0))
        return fail(m, "fmi2ExitInitializationMode: m_c + m, l and solver_step must be positive");
    update(m);
    m->phase = RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (c == NULL) return fmi2Error;
    ((model *)c)->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (c == NULL) return fmi2Error;
    start((model *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    model *m = (model *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    for (i = 0; i < n; i++)
        if (vr[i] >= VR_DER_THETA && vr[i] <= VR_DER_DZ && m->phase != INSTANTIATED) update(m);
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_REALS) return fail(m, "fmi2GetReal: no such value reference");
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    model *m = (model *)c;
    size_t i;
    if (m == NULL) return fmi2Error;
    for (i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        if (r >= N_REALS || (r >= VR_DER_THETA && r <= VR_DER_DZ))
            return fail(m, "fmi2SetReal: not an input, parameter or state start");
        if (m->phase == RUNNING && r != VR_U && r != VR_XI)
            return fail(m, "fmi2SetReal: only the inputs change once initialization ends");
        if (r >= VR_M_C && !isfinite(value[i])) return fail(m, "fmi2SetReal: a parameter that is not finite");
    }
    for (i = 0; i < n; i++) m->r[vr[i]] = value[i];
    m->dirty = 1;
    return fmi2OK;
}

static fmi2Status none(fmi2Component c, size_t n) {
    if (c == NULL) return fmi2Error;
    return n == 0 ? fmi2OK : fail((model *)c, "this FMU has real variables only");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr;
    (void)v;
    return none(c, n);
}

/* No FMU state, no directional derivatives (canGetAndSetFMUstate and
 * providesDirectionalDerivative are false). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail((model *)c, "fmi2GetFMUstate: not provided");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return fail((model *)c, "fmi2SetFMUstate: not provided");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return fail((model *)c, "fmi2FreeFMUstate: not provided");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    return fail((model *)c, "fmi2SerializedFMUstateSize: not provided");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    return fail((model *)c, "fmi2SerializeFMUstate: not provided");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)b;
    (void)n;
    (void)s;
    return fail((model *)c, "fmi2DeSerializeFMUstate: not provided");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) {
    (void)u;
    (void)nu;
    (void)k;
    (void)nk;
    (void)dk;
    (void)du;
    return fail((model *)c, "fmi2GetDirectionalDerivative: not provided");
}

/* Model Exchange. */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    if (c == NULL || info == NULL) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter_event,
                                       fmi2Boolean *terminate) {
    (void)no_set_prior;
    if (c == NULL || enter_event == NULL || terminate == NULL) return fmi2Error;
    *enter_event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    if (c == NULL) return fmi2Error;
    ((model *)c)->time = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    model *m = (model *)c;
    if (m == NULL || x == NULL) return fmi2Error;
    if (n != 4) return fail(m, "fmi2SetContinuousStates: the cart-pole has 4 states");
    memcpy(&m->r[VR_THETA], x, 4 * sizeof x[0]);
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    model *m = (model *)c;
    if (m == NULL || dx == NULL) return fmi2Error;
    if (n != 4) return fail(m, "fmi2GetDerivatives: the cart-pole has 4 states");
    update(m);
    memcpy(dx, &m->r[VR_DER_THETA], 4 * sizeof dx[0]);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    (void)z;
    if (c == NULL) return fmi2Error;
    return n == 0 ? fmi2OK : fail((model *)c, "fmi2GetEventIndicators: the cart-pole has none");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    model *m = (model *)c;
    if (m == NULL || x == NULL) return fmi2Error;
    if (n != 4) return fail(m, "fmi2GetContinuousStates: the cart-pole has 4 states");
    memcpy(x, &m->r[VR_THETA], 4 * sizeof x[0]);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    size_t i;
    if (c == NULL || x == NULL) return fmi2Error;
    for (i = 0; i < n; i++) x[i] = 1.0;
    return fmi2OK;
}

/* Co-Simulation. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return n == 0 ? fmi2OK : fail((model *)c, "fmi2SetRealInputDerivatives: inputs are held, not interpolated");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return n == 0 ? fmi2OK : fail((model *)c, "fmi2GetRealOutputDerivatives: not provided");
}

/* One communication step: RK4 in n equal sub-steps of at most solver_step, the force held. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    model *m = (model *)c;
    double *x, k1[4], k2[4], k3[4], k4[4], tmp[4], force, dt, h2, h6;
    long n, j;
    int i;
    (void)no_set_prior;
    if (m == NULL) return fmi2Error;
    if (m->phase != RUNNING) return fail(m, "fmi2DoStep: not initialized");
    if (!(h >= 0.0) || !isfinite(h)) return fail(m, "fmi2DoStep: a step of no finite size");
    if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) return fail(m, "fmi2DoStep: not the FMU's time");
    n = (long)ceil(h / m->r[VR_SOLVER_STEP] - 1e-9);
    if (n < 1) n = 1;
    if (n > 100000000L) return fail(m, "fmi2DoStep: more than 10^8 sub-steps");
    dt = h / (double)n;
    h2 = 0.5 * dt;
    h6 = dt / 6.0;
    x = &m->r[VR_THETA];
    force = m->r[VR_U] + m->r[VR_XI];
    for (j = 0; j < n; j++) {
        derivatives(m, x, force, k1);
        for (i = 0; i < 4; i++) tmp[i] = x[i] + h2 * k1[i];
        derivatives(m, tmp, force, k2);
        for (i = 0; i < 4; i++) tmp[i] = x[i] + h2 * k2[i];
        derivatives(m, tmp, force, k3);
        for (i = 0; i < 4; i++) tmp[i] = x[i] + dt * k3[i];
        derivatives(m, tmp, force, k4);
        for (i = 0; i < 4; i++) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        m->dirty = 1;
        if (!finite4(x)) {
            m->time = t + (double)(j + 1) * dt;
            return fail(m, "fmi2DoStep: the state is no longer finite (the pole's equations diverged)");
        }
    }
    m->time = t + h;
    m->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail((model *)c, "fmi2CancelStep: steps are not asynchronous"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k;
    (void)v;
    return fail((model *)c, "fmi2GetStatus: no step is ever pending");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (c == NULL || v == NULL || k != fmi2LastSuccessfulTime) return fmi2Error;
    *v = ((model *)c)->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k;
    (void)v;
    return fail((model *)c, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (c == NULL || v == NULL || k != fmi2Terminated) return fmi2Error;
    *v = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k;
    (void)v;
    return fail((model *)c, "fmi2GetStringStatus: no string status");
}
