/* The reference of issue #18's first row: the work of one 20-s fixed-PID run of `qfi report`
 * in S1, written as a plain C loop — the paper's cart-pole (DESIGN §4) with the entropy
 * production integrated alongside (6 states), RK4 at 1 ms, the PID sampled every 5 ms with its
 * derivative filter (Tf = 0.05 s), the command held and saturated to ±5 N, a Gaussian force
 * (σ = 1 N) drawn once per sample, the trapezoid metrics (ISE, IAE of θ and θ̇, effort, max |θ|)
 * and the failure check at 45°. glibc's sincos; the noise is xoshiro256+ and Box–Muller (not
 * qfi's generator: the work is the same, the draws are not).
 *
 *   cc -O2 -std=c99 -o cartpole_pid cartpole_pid.c -lm && ./cartpole_pid RUNS
 *
 * prints the runs, the wall time, ns per run and the mean ISE (a check that it controls). */
#define _GNU_SOURCE
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static const double MC = 1.0, M = 0.1, L = 0.54, K = 0.4, A1 = 0.1, A2 = 5.0, G = 9.8, UMAX = 5.0;

static void derivative(const double *x, double u, double *dx) {
    double s, c;
    sincos(x[0], &s, &c);
    const double inv_mass = 1.0 / (MC + M), m_over_mass = M / (MC + M), ml = M * L;
    const double dth = x[1], z = x[2], dz = x[3];
    const double inv_denom = 1.0 / (L * (4.0 / 3.0 - m_over_mass * c * c));
    const double ddth = (G * s + c * (u + A1 * dz + A2 * z - ml * dth * dth * s) * inv_mass - K * dth) * inv_denom;
    const double ddz = (u - A1 * dz - A2 * z + ml * (dth * dth * s - ddth * c)) * inv_mass;
    dx[0] = dth;
    dx[1] = ddth;
    dx[2] = dz;
    dx[3] = ddz;
    dx[4] = (K * dth * dth + ml * dth * dth * dth * (2.0 * s * c) * inv_mass) * inv_denom;
    dx[5] = A1 * dz * dz;
}

static uint64_t rng[4];
static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
static double uniform01(void) {
    const uint64_t r = rng[0] + rng[3], t = rng[1] << 17;
    rng[2] ^= rng[0];
    rng[3] ^= rng[1];
    rng[1] ^= rng[2];
    rng[0] ^= rng[3];
    rng[2] ^= t;
    rng[3] = rotl(rng[3], 45);
    return (double)(r >> 11) * 0x1.0p-53;
}
static double gaussian(void) {
    const double u1 = 1.0 - uniform01(), u2 = uniform01();
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static double run(uint64_t seed, double kp, double kd, double ki) {
    for (int i = 0; i < 4; i++) {
        seed += 0x9E3779B97F4A7C15ull;
        uint64_t z = seed;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        rng[i] = z ^ (z >> 31);
    }
    const double dt = 0.001, ts = 0.005, tf = 0.05, fail = 45.0 * M_PI / 180.0;
    double x[6] = {10.0 * M_PI / 180.0, 0.1, 0.0, 0.0, 0.0, 0.0};
    double k1[6], k2[6], k3[6], k4[6], tmp[6];
    double ise = 0, iae = 0, ise_d = 0, iae_d = 0, effort = 0, max_th = fabs(x[0]);
    double prev = 0, de = 0, ie = 0;
    for (int k = 0; k < 4000; k++) {
        const double e = -x[0];
        if (k == 0) prev = e;
        de = (tf * de + (e - prev)) / (tf + ts);
        ie += ts * e;
        prev = e;
        double u = kp * e + kd * de + ki * ie;
        u = u > UMAX ? UMAX : (u < -UMAX ? -UMAX : u);
        const double f = u + gaussian();
        for (int j = 0; j < 5; j++) {
            const double th0 = x[0], dth0 = x[1];
            derivative(x, f, k1);
            for (int i = 0; i < 6; i++) tmp[i] = x[i] + 0.5 * dt * k1[i];
            derivative(tmp, f, k2);
            for (int i = 0; i < 6; i++) tmp[i] = x[i] + 0.5 * dt * k2[i];
            derivative(tmp, f, k3);
            for (int i = 0; i < 6; i++) tmp[i] = x[i] + dt * k3[i];
            derivative(tmp, f, k4);
            for (int i = 0; i < 6; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            for (int i = 0; i < 6; i++)
                if (!isfinite(x[i])) return NAN;
            const double th1 = x[0], dth1 = x[1];
            ise += 0.5 * dt * (th0 * th0 + th1 * th1);
            iae += 0.5 * dt * (fabs(th0) + fabs(th1));
            ise_d += 0.5 * dt * (dth0 * dth0 + dth1 * dth1);
            iae_d += 0.5 * dt * (fabs(dth0) + fabs(dth1));
            effort += dt * u * u;
            if (fabs(th1) > max_th) max_th = fabs(th1);
            if (fabs(th1) > fail) return NAN;
        }
    }
    /* Everything computed is used, so the compiler keeps the work. */
    return ise + 1e-300 * (iae + ise_d + iae_d + effort + max_th + x[4] + x[5]);
}

int main(int argc, char **argv) {
    const int runs = argc > 1 ? atoi(argv[1]) : 1000;
    /* The gains of kb/cartpole/pid-s1s2.json. */
    const double kp = 196.2437924955791, kd = 18.863853375859293, ki = 18.085589177016647;
    struct timespec a, b;
    double sum = 0;
    int kept = 0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (int r = 0; r < runs; r++) {
        const double ise = run(100001 + (uint64_t)r, kp, kd, ki);
        if (!isnan(ise)) {
            sum += ise;
            kept++;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    const double s = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    printf("c-loop: %d runs in %.3f s: %.0f ns/run, mean ISE %.5f over %d\n", runs, s, 1e9 * s / runs, sum / kept, kept);
    return 0;
}
