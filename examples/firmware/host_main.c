/*
 * The firmware built for a PC: the hardware abstraction is a pseudo-terminal (the "UART") and a
 * simulated cart-pole (the paper's equations (3)-(5), RK4 at 1 ms, operation for operation as
 * qfi's simulator computes it) in place of the motor and encoders. Prints the pty's path,
 * serves one host session at a time.
 *
 *   ./firmware-host [--fast] [--reply-timeout-ms N] [--once] [--period-ms 5] [--theta0-deg 10]
 *                   [--watchdog 2] [--log-every 1] [--duration 20]
 *
 * Built with -DQFI_ONBOARD=NAME and a module NAME.h/NAME.c that `qfi gate export-c --name NAME`
 * wrote, the controller runs on board (see firmware.h) and the host only supervises.
 *
 * At exit (--once: after the first STOP) it prints its counters as one JSON line, with the
 * plant's own metrics of the last episode over its first --duration seconds (the DESIGN §3
 * keys, integrated on the 1-ms grid as `qfi simulate` does; the host sees only the samples).
 */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 600
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "firmware.h"

#ifdef QFI_ONBOARD
/* The generated controller NAME: NAME.h declares NAME_state, NAME_init and NAME_step. */
#define QFI_STR_(x) #x
#define QFI_STR(x) QFI_STR_(x)
#define QFI_CAT_(a, b) a##b
#define QFI_CAT(a, b) QFI_CAT_(a, b)
#include QFI_STR(QFI_ONBOARD.h)
typedef QFI_CAT(QFI_ONBOARD, _state) onboard_state;
static void onboard_reset(void *s) { QFI_CAT(QFI_ONBOARD, _init)((onboard_state *)s); }
static double onboard_step(void *s, const double *y) {
    return QFI_CAT(QFI_ONBOARD, _step)((onboard_state *)s, y[0]);
}
static void onboard_gains(const void *s, double *kp, double *kd, double *ki) {
    const onboard_state *q = s;
    *kp = q->kp;
    *kd = q->kd;
    *ki = q->ki;
}
#endif

/* 180/pi and pi/180 as qfi's simulator (Rust's to_degrees / to_radians) rounds them. */
#define DEG_PER_RAD 57.2957795130823208767981548141051703
#define RAD_PER_DEG (3.14159265358979323846264338327950288 / 180.0)

/* The plant's own account of an episode, as `qfi simulate` keeps it (DESIGN §3 keys). */
typedef struct {
    double ise, iae, ise_dtheta, iae_dtheta, control_effort, max_abs_theta_deg;
    double final_abs_theta_deg, entropy_plant, t_end, settle_max;
    const char *failure;
    int done; /* the window (--duration) is over: the numbers are final */
} plant_metrics;

typedef struct {
    int master;
    double x[6];     /* theta, dtheta, z, dz, S_theta, S_z */
    double theta0_deg;
    double u;
    int started;
    unsigned period_ms;
    const char *failed;
    unsigned long k, samples; /* the episode's samples so far; the metrics' window */
    plant_metrics m;
} host;

/* sin and cos as qfi's plants compute them (src/plant/trig.rs): Cody-Waite reduction by pi/2,
 * fdlibm's kernels on [-pi/4, pi/4]; the library's beyond 823550 and for NaN. */
static double kernel_sin(double x) {
    const double s1 = -1.66666666666666324348e-01, s2 = 8.33333333332248946124e-03,
                 s3 = -1.98412698298579493134e-04, s4 = 2.75573137070700676789e-06,
                 s5 = -2.50507602534068634195e-08, s6 = 1.58969099521155010221e-10;
    double z = x * x, r = s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)));
    return x + z * x * (s1 + z * r);
}

static double kernel_cos(double x) {
    const double c1 = 4.16666666666666019037e-02, c2 = -1.38888888888741095749e-03,
                 c3 = 2.48015872894767294178e-05, c4 = -2.75573143513906633035e-07,
                 c5 = 2.08757232129817482790e-09, c6 = -1.13596475577881948265e-11;
    double z = x * x, r = z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
    double qx = fabs(x) < 0.3 ? 0.0 : (fabs(x) > 0.78125 ? 0.28125 : 0.25 * z), hz = 0.5 * z - qx;
    return (1.0 - qx) - (hz - z * r);
}

static void sin_cos(double x, double *s, double *c) {
    const double pio2_1 = 1.57079632673412561417e+00, pio2_2 = 6.07710050630396597660e-11,
                 pio2_3 = 2.02226624871116645580e-21, two_over_pi = 0.63661977236758134308,
                 pi_4 = 0.78539816339744830962;
    double k, r, ks, kc;
    long long q;
    if (x != x || fabs(x) >= 823550.0) {
        *s = sin(x);
        *c = cos(x);
        return;
    }
    if (fabs(x) <= pi_4) {
        *s = kernel_sin(x);
        *c = kernel_cos(x);
        return;
    }
    k = round(x * two_over_pi);
    r = ((x - k * pio2_1) - k * pio2_2) - k * pio2_3;
    ks = kernel_sin(r);
    kc = kernel_cos(r);
    q = ((long long)k % 4 + 4) % 4;
    *s = q == 0 ? ks : (q == 1 ? kc : (q == 2 ? -ks : -kc));
    *c = q == 0 ? kc : (q == 1 ? -ks : (q == 2 ? -kc : ks));
}

/* The paper's cart-pole (DESIGN §4): m_c 1, m 0.1, l 0.54, k 0.4, a1 0.1, a2 5, g 9.8, with the
 * entropy production of eq. (5) as two more states, written as src/plant/cartpole.rs is. */
static void deriv(const double *x, double f, double *dx) {
    const double mc = 1.0, m = 0.1, l = 0.54, k = 0.4, a1 = 0.1, a2 = 5.0, g = 9.8;
    const double mass = mc + m, inv_mass = 1.0 / mass, m_over_mass = m / mass, ml = m * l;
    double th = x[0], dth = x[1], z = x[2], dz = x[3], s, c, inv_denom, ddth, ddz;
    sin_cos(th, &s, &c);
    inv_denom = 1.0 / (l * (4.0 / 3.0 - m_over_mass * c * c));
    ddth = (g * s + c * (f + a1 * dz + a2 * z - ml * dth * dth * s) * inv_mass - k * dth) * inv_denom;
    ddz = (f - a1 * dz - a2 * z + ml * (dth * dth * s - ddth * c)) * inv_mass;
    dx[0] = dth;
    dx[1] = ddth;
    dx[2] = dz;
    dx[3] = ddz;
    dx[4] = (k * dth * dth + ml * dth * dth * dth * (2.0 * s * c) * inv_mass) * inv_denom;
    dx[5] = a1 * dz * dz;
}

/* One RK4 step; returns 0 if a state is no longer finite. */
static int rk4(double *x, double f, double h) {
    double k1[6], k2[6], k3[6], k4[6], t[6], h2 = 0.5 * h, h6 = h / 6.0;
    int i, ok = 1;
    deriv(x, f, k1);
    for (i = 0; i < 6; i++) t[i] = x[i] + h2 * k1[i];
    deriv(t, f, k2);
    for (i = 0; i < 6; i++) t[i] = x[i] + h2 * k2[i];
    deriv(t, f, k3);
    for (i = 0; i < 6; i++) t[i] = x[i] + h * k3[i];
    deriv(t, f, k4);
    for (i = 0; i < 6; i++) {
        x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!isfinite(x[i])) ok = 0;
    }
    return ok;
}

/* The metrics' closing values at the end of the window (or the failure). */
static void close_metrics(host *h) {
    h->m.final_abs_theta_deg = fabs(h->x[0]) * DEG_PER_RAD;
    h->m.entropy_plant = h->x[4] + h->x[5];
    h->m.done = 1;
}

/* One period under the held command, 1-ms steps; inside the window the metrics follow each
 * step (trapezoid rule on the grid, as qfi's Rig::step). */
static void advance(host *h) {
    const double dt = 0.001, ts = h->period_ms / 1000.0, fail = 45.0 * RAD_PER_DEG;
    const double settle_from = 0.8 * ((double)h->samples * ts);
    int metered = !h->m.done;
    unsigned j;
    double t = (double)h->k * ts;
    for (j = 0; j < h->period_ms; j++) {
        double t0 = t + (double)j * dt, t1 = t0 + dt, th0 = h->x[0], dth0 = h->x[1], th1, dth1;
        if (!rk4(h->x, h->u, dt)) {
            h->failed = "diverged";
            if (metered) {
                h->m.failure = h->failed;
                h->m.t_end = t0;
                close_metrics(h);
            }
            return;
        }
        th1 = h->x[0];
        dth1 = h->x[1];
        if (metered) {
            h->m.ise += 0.5 * dt * (th0 * th0 + th1 * th1);
            h->m.iae += 0.5 * dt * (fabs(th0) + fabs(th1));
            h->m.ise_dtheta += 0.5 * dt * (dth0 * dth0 + dth1 * dth1);
            h->m.iae_dtheta += 0.5 * dt * (fabs(dth0) + fabs(dth1));
            h->m.control_effort += dt * h->u * h->u;
            h->m.max_abs_theta_deg = fmax(h->m.max_abs_theta_deg, fabs(th1) * DEG_PER_RAD);
            if (t1 >= settle_from - 1e-12) h->m.settle_max = fmax(h->m.settle_max, fabs(th1) * DEG_PER_RAD);
        }
        if (fabs(th1) > fail) {
            h->failed = "pole_fell";
            if (metered) {
                h->m.failure = h->failed;
                h->m.t_end = t1;
                close_metrics(h);
            }
            return;
        }
    }
    h->k++;
    if (metered && h->k >= h->samples) {
        h->m.t_end = (double)(h->k - 1) * ts + ts;
        close_metrics(h);
    }
}

static uint64_t micros(void *ctx) {
    struct timespec ts;
    (void)ctx;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static int read_byte(void *ctx, uint8_t *b, uint32_t timeout_us) {
    host *h = ctx;
    struct pollfd p;
    ssize_t n;
    p.fd = h->master;
    p.events = POLLIN;
    p.revents = 0;
    if (poll(&p, 1, (int)((timeout_us + 999) / 1000)) <= 0) return 0;
    n = read(h->master, b, 1);
    if (n == 1) return 1;
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return 0;
    return n == 0 ? 0 : -1;
}

static void write_all(void *ctx, const char *s, size_t n) {
    host *h = ctx;
    while (n > 0) {
        ssize_t w = write(h->master, s, n);
        if (w <= 0) {
            if (w < 0 && (errno == EINTR || errno == EAGAIN)) continue;
            return;
        }
        s += w;
        n -= (size_t)w;
    }
}

/* Time passes between samples: the plant advances one period under the command held since the
 * last sample (none before an episode's first). */
static void read_sensors(void *ctx, double *y) {
    host *h = ctx;
    unsigned i;
    if (h->started && !h->failed) advance(h);
    h->started = 1;
    for (i = 0; i < 4; i++) y[i] = h->x[i];
}

/* The motor driver: holds u until the next call. */
static void actuate(void *ctx, double u) { ((host *)ctx)->u = u; }

static const char *failure(void *ctx) { return ((host *)ctx)->failed; }

static int restart(void *ctx, const qfi_command *reset) {
    host *h = ctx;
    double theta0 = h->theta0_deg;
    int i;
    if (reset) {
        for (i = 0; i < reset->n_params; i++) {
            char *end;
            double v = strtod(reset->value[i], &end);
            if (strcmp(reset->key[i], "init.theta0_deg") == 0 && *end == '\0') {
                theta0 = v;
            } else {
                return -1;
            }
        }
    }
    h->x[0] = theta0 * RAD_PER_DEG;
    h->x[1] = 0.1;
    h->x[2] = 0.0;
    h->x[3] = 0.0;
    h->x[4] = 0.0;
    h->x[5] = 0.0;
    h->u = 0.0;
    h->started = 0;
    h->failed = NULL;
    h->k = 0;
    memset(&h->m, 0, sizeof h->m);
    h->m.max_abs_theta_deg = fabs(h->x[0]) * DEG_PER_RAD;
    return 0;
}

int main(int argc, char **argv) {
    host h;
    fw_config c;
    fw_hal hal;
    fw_stats st;
    struct termios t;
    int i, slave;
    const char *path, *onboard_name = NULL;
    double duration = 20.0;
    fw_pid_core core;
#ifdef QFI_ONBOARD
    static onboard_state ob_state;
    fw_onboard ob;
    ob.reset = onboard_reset;
    ob.step = onboard_step;
    ob.gains = onboard_gains;
    ob.state = &ob_state;
    onboard_name = QFI_STR(QFI_ONBOARD);
#endif
    memset(&h, 0, sizeof h);
    memset(&c, 0, sizeof c);
    c.name = "cartpole-fw";
    c.n_sensors = 4;
    c.period_ms = 5;
    c.watchdog = 2;
    c.u_max = 5.0;
    h.theta0_deg = 10.0;
    core.tf = 0.05;
    core.anti_windup = FW_AW_NONE;
    core.tt = 0.0;
    c.pid = &core;
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--fast") == 0) c.fast = 1;
        else if (strcmp(argv[i], "--once") == 0) c.once = 1;
        else if (strcmp(argv[i], "--period-ms") == 0 && i + 1 < argc) c.period_ms = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--theta0-deg") == 0 && i + 1 < argc) h.theta0_deg = atof(argv[++i]);
        else if (strcmp(argv[i], "--reply-timeout-ms") == 0 && i + 1 < argc) c.reply_timeout_ms = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--watchdog") == 0 && i + 1 < argc) c.watchdog = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--log-every") == 0 && i + 1 < argc) c.log_every = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--duration") == 0 && i + 1 < argc) duration = atof(argv[++i]);
        else if (strcmp(argv[i], "--pid-tf") == 0 && i + 1 < argc) core.tf = atof(argv[++i]);
        else if (strcmp(argv[i], "--pid-tt") == 0 && i + 1 < argc) core.tt = atof(argv[++i]);
        else if (strcmp(argv[i], "--pid-anti-windup") == 0 && i + 1 < argc) {
            const char *aw = argv[++i];
            if (strcmp(aw, "none") == 0) core.anti_windup = FW_AW_NONE;
            else if (strcmp(aw, "conditional") == 0) core.anti_windup = FW_AW_CONDITIONAL;
            else if (strcmp(aw, "back-calculation") == 0) core.anti_windup = FW_AW_BACK_CALCULATION;
            else {
                fprintf(stderr, "firmware-host: --pid-anti-windup: expected none, conditional or back-calculation\n");
                return 2;
            }
        }
        else {
            fprintf(stderr, "firmware-host: unknown argument `%s`\n", argv[i]);
            return 2;
        }
    }
    if (c.period_ms == 0 || c.period_ms > 1000) {
        fprintf(stderr, "firmware-host: --period-ms: expected 1..1000\n");
        return 2;
    }
    if (!(core.tf >= 0.0 && core.tf <= 1e4) || (core.anti_windup == FW_AW_BACK_CALCULATION && !(core.tt > 0.0 && core.tt <= 1e4))) {
        fprintf(stderr, "firmware-host: --pid-tf: expected 0..1e4 s; --pid-tt: expected (0, 1e4] s with back-calculation\n");
        return 2;
    }
    if (!(duration > 0.0 && duration <= 1e6)) {
        fprintf(stderr, "firmware-host: --duration: expected a positive number of seconds up to 1e6\n");
        return 2;
    }
#ifdef QFI_ONBOARD
    /* The generated controller was made for one period and one force limit. */
    if (fabs(QFI_CAT(QFI_ONBOARD, _TS) * 1000.0 - c.period_ms) > 1e-9) {
        fprintf(stderr, "firmware-host: --period-ms %u: the on-board controller %s was generated for %g ms\n",
                c.period_ms, onboard_name, QFI_CAT(QFI_ONBOARD, _TS) * 1000.0);
        return 2;
    }
    c.u_max = QFI_CAT(QFI_ONBOARD, _U_MAX);
    c.onboard = &ob;
#endif
    h.period_ms = c.period_ms;
    h.samples = (unsigned long)floor(duration * 1000.0 / c.period_ms + 0.5);
    h.master = posix_openpt(O_RDWR | O_NOCTTY);
    if (h.master < 0 || grantpt(h.master) != 0 || unlockpt(h.master) != 0 || !(path = ptsname(h.master))) {
        perror("firmware-host: pseudo-terminal");
        return 1;
    }
    /* Keep the slave open (so the master does not see hang-ups between hosts), raw mode. */
    slave = open(path, O_RDWR | O_NOCTTY);
    if (slave < 0 || tcgetattr(slave, &t) != 0) {
        perror("firmware-host: slave");
        return 1;
    }
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    printf("%s\n", path);
    fflush(stdout);
    restart(&h, NULL);
    hal.micros = micros;
    hal.read_byte = read_byte;
    hal.write = write_all;
    hal.read_sensors = read_sensors;
    hal.actuate = actuate;
    hal.failure = failure;
    hal.restart = restart;
    hal.ctx = &h;
    fw_run(&c, &hal, &st);
    if (!h.m.done) close_metrics(&h); /* the session ended inside the window: the metrics so far */
    if (!h.m.failure && h.m.t_end == 0.0) h.m.t_end = (double)h.k * (c.period_ms / 1000.0);
    printf("{\"cycles\":%u,\"applied\":%u,\"held\":%u,\"watchdog_zero\":%u,\"stale\":%u,\"stops\":%u,"
           "\"resets\":%u,\"sessions\":%u,\"failures\":%u,\"bad_frames\":%u,\"theta_deg\":%.9g,"
           "\"onboard\":%s%s%s,\"onboard_samples\":%u,\"onboard_pid_samples\":%u,\"overruns\":%u,",
           st.cycles, st.applied, st.held, st.watchdog_zero, st.stale, st.stops, st.resets, st.sessions,
           st.failures, st.bad_frames, h.x[0] * DEG_PER_RAD, onboard_name ? "\"" : "",
           onboard_name ? onboard_name : "null", onboard_name ? "\"" : "", st.onboard, st.onboard_pid, st.overruns);
    printf("\"plant\":{\"samples\":%lu,\"window_samples\":%lu,\"window_complete\":%s,\"metrics\":{"
           "\"ise\":%.17g,\"iae\":%.17g,\"ise_dtheta\":%.17g,\"iae_dtheta\":%.17g,\"control_effort\":%.17g,"
           "\"entropy_plant\":%.17g,\"max_abs_theta_deg\":%.17g,\"final_abs_theta_deg\":%.17g,"
           "\"failed\":%s,\"failure\":%s%s%s,\"t_end\":%.17g,\"settled\":%s}}}\n",
           h.k, h.samples, h.k >= h.samples || h.m.failure ? "true" : "false", h.m.ise, h.m.iae,
           h.m.ise_dtheta, h.m.iae_dtheta, h.m.control_effort, h.m.entropy_plant, h.m.max_abs_theta_deg,
           h.m.final_abs_theta_deg, h.m.failure ? "true" : "false", h.m.failure ? "\"" : "",
           h.m.failure ? h.m.failure : "null", h.m.failure ? "\"" : "", h.m.t_end,
           !h.m.failure && h.m.settle_max <= 1.0 ? "true" : "false");
    close(slave);
    return 0;
}
