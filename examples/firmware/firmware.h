/*
 * The firmware's control loop over a hardware abstraction: every period it reads the sensors,
 * sends "S seq t_ms y...", waits (until the next tick) for that sample's "U" (force) or "K"
 * (gains for the onboard PID), and drives the actuator. A missing command is held for
 * `watchdog` periods, then the watchdog applies 0. "STOP" zeroes the actuator and waits for
 * the next "HELLO"; "RESET" restarts the episode (acknowledged by "HELLO"); a plant failure is
 * reported with "ERR 2 reason" and the actuator stays at 0 until RESET, STOP or HELLO.
 *
 * With a controller on board (fw_config.onboard, e.g. the module `qfi gate export-c` writes),
 * the firmware closes the loop itself: every period it reads the sensors, steps that controller
 * and actuates at once, then reports "S seq t_ms y..." and "A seq u kp kd ki" (every log_every-th
 * sample). The host only supervises: HELLO starts a session (with the on-board controller from
 * rest), RESET a new episode, STOP ends it; a "K seq kp kd ki" switches the board, from its next
 * sample and through RESETs until the next HELLO, to its own PID at those gains (a fixed-gain
 * baseline on the same board). "U" frames are not applied (counted as stale).
 */
#ifndef QFI_FIRMWARE_H
#define QFI_FIRMWARE_H

#include "qfi_link.h"

typedef struct {
    /* Monotonic time in microseconds. */
    uint64_t (*micros)(void *ctx);
    /* Waits up to timeout_us for one received byte; returns 1 with *b set, 0 on timeout, -1 if the line is gone. */
    int (*read_byte)(void *ctx, uint8_t *b, uint32_t timeout_us);
    /* Sends bytes (blocking). */
    void (*write)(void *ctx, const char *s, size_t n);
    /* The sensors: n_sensors values (called once per period, at the sample). */
    void (*read_sensors)(void *ctx, double *y);
    /* Drives the actuator with u for the coming period. */
    void (*actuate)(void *ctx, double u);
    /* NULL while the plant is fine, else the reason ("pole_fell"); checked after each sample. */
    const char *(*failure)(void *ctx);
    /* A new episode; RESET's parameters (none for HELLO); returns 0, or -1 for a bad parameter. */
    int (*restart)(void *ctx, const qfi_command *reset);
    void *ctx;
} fw_hal;

/* A controller on board: the state is the caller's, e.g. a generated module's N_state with
 * reset = N_init and step = N_step on the first sensor (the measured angle). */
typedef struct {
    void (*reset)(void *state);
    /* One sample: the sensors in, the force out (the firmware clips it to +-u_max). */
    double (*step)(void *state, const double *y);
    /* The gains the last step used (reported in the A frame); NULL: reported as 0. */
    void (*gains)(const void *state, double *kp, double *kd, double *ki);
    void *state;
} fw_onboard;

/* The PID core of the board's own PID (DESIGN §4.2): the derivative filter's time constant (s),
 * the anti-windup and back-calculation's tracking time constant (s). Its derivative acts on
 * the error, which here is the same number as on the measurement (the set-point is 0). */
enum { FW_AW_NONE, FW_AW_CONDITIONAL, FW_AW_BACK_CALCULATION };
typedef struct {
    double tf;
    int anti_windup;    /* FW_AW_NONE, FW_AW_CONDITIONAL or FW_AW_BACK_CALCULATION */
    double tt;          /* with FW_AW_BACK_CALCULATION: > 0 */
} fw_pid_core;

typedef struct {
    const char *name;
    int n_sensors;
    unsigned period_ms;
    unsigned watchdog;  /* periods a missing command is held */
    double u_max;
    int fast;           /* host builds: step as soon as the command arrives */
    unsigned reply_timeout_ms; /* with fast: how long to wait for a command (0: one period) */
    int once;           /* host builds: return after the first STOP */
    const fw_onboard *onboard; /* NULL: the host sends the commands */
    unsigned log_every; /* with onboard: report every this many samples (0 or 1: every one) */
    const fw_pid_core *pid; /* the board's own PID (after K); NULL: the default core (Tf 0.05 s, no anti-windup) */
} fw_config;

typedef struct {
    uint32_t cycles, applied, held, watchdog_zero, stale, stops, resets, sessions, failures;
    uint32_t bad_frames;
    uint32_t onboard, onboard_pid; /* samples the on-board controller, or the board's PID after K, drove */
    uint32_t overruns;  /* with onboard: samples that took longer than a period */
} fw_stats;

/* Runs until the line is gone (or, with `once`, until the first STOP). */
void fw_run(const fw_config *cfg, const fw_hal *hal, fw_stats *stats);

#endif
