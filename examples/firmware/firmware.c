/* The firmware's control loop: see firmware.h. */
#include "firmware.h"

#include <math.h>
#include <string.h>

/* The PID of DESIGN §4.2: e = -theta, derivative through 1/(Tf s + 1) (backward Euler; Tf
 * 0.05 s unless the config's core states another), integral by the rectangle rule, u clipped to
 * +-u_max, with the core's anti-windup. */
typedef struct {
    double ts, de, ie, prev;
    int started;
    double kp, kd, ki;
    fw_pid_core core;
} pid;

/* NaN to 0, then +-u_max. */
static double clip(double u, double u_max) {
    if (u != u) return 0.0;
    return u > u_max ? u_max : (u < -u_max ? -u_max : u);
}

static double pid_step(pid *p, double theta, double u_max) {
    const double tf = p->core.tf;
    double e = 0.0 - theta, prev = p->started ? p->prev : e, ie0 = p->ie, raw, u;
    p->de = (tf * p->de + (e - prev)) / (tf + p->ts);
    p->ie += p->ts * e;
    p->prev = e;
    p->started = 1;
    raw = p->kp * e + p->kd * p->de + p->ki * p->ie;
    if (p->core.anti_windup == FW_AW_CONDITIONAL && fabs(raw) > u_max && raw * (p->ki * e) > 0.0) {
        /* Conditional integration: no integration that pushes the command past its limit. */
        p->ie = ie0;
        raw = p->kp * e + p->kd * p->de + p->ki * p->ie;
    }
    u = clip(raw, u_max);
    if (p->core.anti_windup == FW_AW_BACK_CALCULATION && p->ki != 0.0 && isfinite(p->ki) && isfinite(raw)) {
        /* Back-calculation: the integral tracks the limit with the time constant tt. */
        double corrected = p->ie + (p->ts / p->core.tt) * (u - raw) / p->ki;
        if (isfinite(corrected)) p->ie = corrected;
    }
    return u;
}

static void send(const fw_hal *h, const char *buf, size_t n) {
    if (n) h->write(h->ctx, buf, n);
}

static void hello(const fw_config *c, const fw_hal *h) {
    char buf[QFI_MAX_LINE];
    send(h, buf, qfi_hello(buf, sizeof buf, c->name, "1.0", c->n_sensors, 1, c->period_ms));
}

enum { IDLE, RUN, FAILED };

typedef struct {
    const fw_config *c;
    const fw_hal *h;
    fw_stats *st;
    qfi_rx rx;
    qfi_command cmd;
    char buf[QFI_MAX_LINE];
    int state;
    uint32_t seq;
    unsigned missing;
    double held;
    uint64_t tick;
    pid onboard;
    int pid_mode; /* with a controller on board: a K frame switched to the board's PID */
} fw;

static void new_episode(fw *f) {
    double kp = f->onboard.kp, kd = f->onboard.kd, ki = f->onboard.ki;
    f->state = RUN;
    f->seq = 0;
    f->missing = 0;
    f->held = 0.0;
    memset(&f->onboard, 0, sizeof f->onboard);
    f->onboard.ts = f->c->period_ms / 1000.0;
    if (f->c->pid) {
        f->onboard.core = *f->c->pid;
    } else {
        f->onboard.core.tf = 0.05;
        f->onboard.core.anti_windup = FW_AW_NONE;
    }
    if (f->pid_mode) {
        /* K's gains hold through RESET until the next session. */
        f->onboard.kp = kp;
        f->onboard.kd = kd;
        f->onboard.ki = ki;
    }
    if (f->c->onboard) f->c->onboard->reset(f->c->onboard->state);
    f->tick = f->h->micros(f->h->ctx);
}

/* HELLO, RESET or STOP (in f->cmd): returns 1 to return from fw_run. */
static int session_command(fw *f) {
    const fw_hal *h = f->h;
    h->actuate(h->ctx, 0.0);
    switch (f->cmd.kind) {
    case QFI_HELLO:
        f->st->sessions++;
        f->pid_mode = 0;
        hello(f->c, h);
        h->restart(h->ctx, NULL);
        new_episode(f);
        return 0;
    case QFI_RESET:
        if (f->state == IDLE) return 0;
        f->st->resets++;
        if (h->restart(h->ctx, &f->cmd) != 0) {
            send(h, f->buf, qfi_error(f->buf, sizeof f->buf, 3, "bad RESET parameter"));
            h->restart(h->ctx, NULL);
        }
        hello(f->c, h);
        new_episode(f);
        return 0;
    case QFI_STOP:
        f->st->stops++;
        f->state = IDLE;
        return f->c->once;
    default:
        return 0;
    }
}

/* Reads bytes until `until` (us) or a complete line of interest; returns its kind, QFI_NONE at
 * the deadline, or -1 when the line is gone. */
static int receive(fw *f, uint64_t until) {
    const fw_hal *h = f->h;
    for (;;) {
        uint8_t b;
        int r;
        uint64_t now = h->micros(h->ctx);
        qfi_kind k;
        if (now >= until) return QFI_NONE;
        r = h->read_byte(h->ctx, &b, (uint32_t)(until - now > 100000u ? 100000u : until - now));
        if (r < 0) return -1;
        if (r == 0) continue;
        k = qfi_rx_byte(&f->rx, b, &f->cmd);
        if (k != QFI_NONE && k != QFI_BAD) return k;
    }
}

/* Whatever has arrived, without waiting; as receive(). */
static int receive_now(fw *f) {
    const fw_hal *h = f->h;
    for (;;) {
        uint8_t b;
        int r = h->read_byte(h->ctx, &b, 0);
        qfi_kind k;
        if (r < 0) return -1;
        if (r == 0) return QFI_NONE;
        k = qfi_rx_byte(&f->rx, b, &f->cmd);
        if (k != QFI_NONE && k != QFI_BAD) return k;
    }
}

/* Measures and reports a plant failure: returns 1 (the episode has ended) or 0. */
static int failed(fw *f) {
    const fw_hal *h = f->h;
    if (!h->failure(h->ctx)) return 0;
    f->st->failures++;
    h->actuate(h->ctx, 0.0);
    send(h, f->buf, qfi_error(f->buf, sizeof f->buf, 2, h->failure(h->ctx)));
    f->state = FAILED;
    return 1;
}

/* One sample with the controller on board: measure, step, actuate at once, then report and take
 * the host's frames until the next tick (on fast host builds: what has arrived). Returns -1
 * when the line is gone, 1 to return from fw_run, else 0. */
static int onboard_cycle(fw *f) {
    const fw_config *c = f->c;
    const fw_hal *h = f->h;
    const fw_onboard *ob = c->onboard;
    double y[16], u, uo, kp = 0.0, kd = 0.0, ki = 0.0;
    int k;
    h->read_sensors(h->ctx, y);
    if (failed(f)) return 0;
    /* The board's PID follows every sample, so that a K frame finds it where a host's would be. */
    uo = pid_step(&f->onboard, y[0], c->u_max);
    if (f->pid_mode) {
        u = uo;
        kp = f->onboard.kp;
        kd = f->onboard.kd;
        ki = f->onboard.ki;
        f->st->onboard_pid++;
    } else {
        u = ob->step(ob->state, y);
        if (ob->gains) ob->gains(ob->state, &kp, &kd, &ki);
        f->st->onboard++;
    }
    u = clip(u, c->u_max);
    h->actuate(h->ctx, u);
    if (c->log_every <= 1 || f->seq % c->log_every == 0) {
        send(h, f->buf, qfi_sensors(f->buf, sizeof f->buf, f->seq, f->seq * c->period_ms, y, c->n_sensors));
        send(h, f->buf, qfi_applied(f->buf, sizeof f->buf, f->seq, u, kp, kd, ki));
    }
    f->st->cycles++;
    f->seq++;
    f->tick += (uint64_t)c->period_ms * 1000u;
    if (!c->fast && h->micros(h->ctx) >= f->tick) {
        /* This sample took longer than a period (a slow line): start the next one now and keep
         * the period from there, rather than run the missed ticks back to back. */
        f->st->overruns++;
        f->tick = h->micros(h->ctx);
    }
    for (;;) {
        k = c->fast ? receive_now(f) : receive(f, f->tick);
        if (k < 0) return -1;
        if (k == QFI_NONE) break;
        if (k == QFI_GAINS) {
            f->pid_mode = 1;
            f->onboard.kp = f->cmd.kp;
            f->onboard.kd = f->cmd.kd;
            f->onboard.ki = f->cmd.ki;
        } else if (k == QFI_FORCE) {
            f->st->stale++;
        } else {
            return session_command(f);
        }
    }
    if (c->fast) f->tick = h->micros(h->ctx);
    return 0;
}

void fw_run(const fw_config *c, const fw_hal *h, fw_stats *st) {
    fw f;
    memset(&f, 0, sizeof f);
    memset(st, 0, sizeof *st);
    f.c = c;
    f.h = h;
    f.st = st;
    f.state = IDLE;
    qfi_rx_init(&f.rx);
    for (;;) {
        uint64_t period = (uint64_t)c->period_ms * 1000u;
        int k, fresh = 0, pending = 0;
        double u = 0.0;
        if (f.state != RUN) {
            k = receive(&f, h->micros(h->ctx) + 100000u);
            if (k < 0) break;
            if ((k == QFI_HELLO || k == QFI_STOP || k == QFI_RESET) && session_command(&f)) break;
            continue;
        }
        if (c->onboard) {
            k = onboard_cycle(&f);
            if (k) break;
            continue;
        }
        /* One control cycle: measure, send, wait for this sample's command until the next tick. */
        {
            double y[16];
            h->read_sensors(h->ctx, y);
            if (failed(&f)) continue;
            send(h, f.buf, qfi_sensors(f.buf, sizeof f.buf, f.seq, f.seq * c->period_ms, y, c->n_sensors));
            while (!fresh) {
                k = receive(&f, f.tick + (c->fast && c->reply_timeout_ms ? c->reply_timeout_ms * 1000u : period));
                if (k < 0) goto done;
                if (k == QFI_NONE) break;
                if ((k == QFI_FORCE || k == QFI_GAINS) && f.cmd.seq != f.seq) {
                    st->stale++;
                } else if (k == QFI_FORCE && f.cmd.n_u == 1) {
                    fresh = 1;
                    u = f.cmd.u[0];
                } else if (k == QFI_GAINS) {
                    fresh = 2;
                    f.onboard.kp = f.cmd.kp;
                    f.onboard.kd = f.cmd.kd;
                    f.onboard.ki = f.cmd.ki;
                } else if (k == QFI_HELLO || k == QFI_STOP || k == QFI_RESET) {
                    pending = 1;
                    break;
                }
            }
            if (pending) {
                if (session_command(&f)) goto done;
                continue;
            }
            /* The onboard PID follows every sample, so that K frames find it where the host's is. */
            {
                double uo = pid_step(&f.onboard, y[0], c->u_max);
                if (fresh == 2) u = uo;
            }
        }
        if (fresh) {
            f.missing = 0;
            f.held = u;
            st->applied++;
        } else if (++f.missing <= c->watchdog) {
            u = f.held;
            st->held++;
        } else {
            u = 0.0; /* the watchdog */
            st->watchdog_zero++;
        }
        u = clip(u, c->u_max);
        h->actuate(h->ctx, u);
        st->cycles++;
        f.seq++;
        if (c->fast) {
            f.tick = h->micros(h->ctx);
        } else {
            /* Until the next tick, take what comes: late commands are stale. */
            f.tick += period;
            for (;;) {
                k = receive(&f, f.tick);
                if (k < 0) goto done;
                if (k == QFI_NONE) break;
                if (k == QFI_FORCE || k == QFI_GAINS) {
                    st->stale++;
                } else if (session_command(&f)) {
                    goto done;
                } else {
                    break;
                }
            }
        }
    }
done:
    h->actuate(h->ctx, 0.0);
    st->bad_frames = f.rx.bad_frames;
}
