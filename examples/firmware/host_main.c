/*
 * The firmware built for a PC: the hardware abstraction is a pseudo-terminal (the "UART") and a
 * simulated cart-pole (the paper's equations (3)-(4), RK4 at 1 ms) in place of the motor and
 * encoders. Prints the pty's path, serves one host session at a time.
 *
 *   ./firmware-host [--fast] [--reply-timeout-ms N] [--once] [--period-ms 5] [--theta0-deg 10]
 *                   [--watchdog 2]
 *
 * At exit (--once: after the first STOP) it prints its counters as one JSON line.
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

typedef struct {
    int master;
    double x[4];     /* theta, dtheta, z, dz */
    double theta0_deg;
    double u;
    int started;
    unsigned period_ms;
    const char *failed;
} host;

/* The paper's cart-pole (DESIGN §4): m_c 1, m 0.1, l 0.54, k 0.4, a1 0.1, a2 5, g 9.8. */
static void deriv(const double *x, double f, double *dx) {
    const double mc = 1.0, m = 0.1, l = 0.54, k = 0.4, a1 = 0.1, a2 = 5.0, g = 9.8;
    double th = x[0], dth = x[1], z = x[2], dz = x[3];
    double s = sin(th), c = cos(th), mass = mc + m, ml = m * l;
    double denom = l * (4.0 / 3.0 - m / mass * c * c);
    double ddth = (g * s + c * (f + a1 * dz + a2 * z - ml * dth * dth * s) / mass - k * dth) / denom;
    double ddz = (f - a1 * dz - a2 * z + ml * (dth * dth * s - ddth * c)) / mass;
    dx[0] = dth;
    dx[1] = ddth;
    dx[2] = dz;
    dx[3] = ddz;
}

static void rk4(double *x, double f, double h) {
    double k1[4], k2[4], k3[4], k4[4], t[4];
    int i;
    deriv(x, f, k1);
    for (i = 0; i < 4; i++) t[i] = x[i] + 0.5 * h * k1[i];
    deriv(t, f, k2);
    for (i = 0; i < 4; i++) t[i] = x[i] + 0.5 * h * k2[i];
    deriv(t, f, k3);
    for (i = 0; i < 4; i++) t[i] = x[i] + h * k3[i];
    deriv(t, f, k4);
    for (i = 0; i < 4; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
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
    if (h->started && !h->failed) {
        for (i = 0; i < h->period_ms; i++) rk4(h->x, h->u, 0.001);
        if (fabs(h->x[0]) > 45.0 * M_PI / 180.0) h->failed = "pole_fell";
        if (!(h->x[0] == h->x[0])) h->failed = "diverged";
    }
    h->started = 1;
    memcpy(y, h->x, sizeof h->x);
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
    h->x[0] = theta0 * M_PI / 180.0;
    h->x[1] = 0.1;
    h->x[2] = 0.0;
    h->x[3] = 0.0;
    h->u = 0.0;
    h->started = 0;
    h->failed = NULL;
    return 0;
}

int main(int argc, char **argv) {
    host h;
    fw_config c;
    fw_hal hal;
    fw_stats st;
    struct termios t;
    int i, slave;
    const char *path;
    memset(&h, 0, sizeof h);
    memset(&c, 0, sizeof c);
    c.name = "cartpole-fw";
    c.n_sensors = 4;
    c.period_ms = 5;
    c.watchdog = 2;
    c.u_max = 5.0;
    h.theta0_deg = 10.0;
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--fast") == 0) c.fast = 1;
        else if (strcmp(argv[i], "--once") == 0) c.once = 1;
        else if (strcmp(argv[i], "--period-ms") == 0 && i + 1 < argc) c.period_ms = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--theta0-deg") == 0 && i + 1 < argc) h.theta0_deg = atof(argv[++i]);
        else if (strcmp(argv[i], "--reply-timeout-ms") == 0 && i + 1 < argc) c.reply_timeout_ms = (unsigned)atoi(argv[++i]);
        else if (strcmp(argv[i], "--watchdog") == 0 && i + 1 < argc) c.watchdog = (unsigned)atoi(argv[++i]);
        else {
            fprintf(stderr, "firmware-host: unknown argument `%s`\n", argv[i]);
            return 2;
        }
    }
    if (c.period_ms == 0) {
        fprintf(stderr, "firmware-host: --period-ms must be positive\n");
        return 2;
    }
    h.period_ms = c.period_ms;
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
    printf("{\"cycles\":%u,\"applied\":%u,\"held\":%u,\"watchdog_zero\":%u,\"stale\":%u,\"stops\":%u,"
           "\"resets\":%u,\"sessions\":%u,\"failures\":%u,\"bad_frames\":%u,\"theta_deg\":%.9g}\n",
           st.cycles, st.applied, st.held, st.watchdog_zero, st.stale, st.stops, st.resets, st.sessions,
           st.failures, st.bad_frames, h.x[0] * 180.0 / M_PI);
    close(slave);
    return 0;
}
