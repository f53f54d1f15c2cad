/* qfi_link: see qfi_link.h. */
#include "qfi_link.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef QFI_FORMAT_DOUBLE
/* 17 significant digits: every double reads back exactly. */
#define QFI_FORMAT_DOUBLE(buf, cap, x) snprintf((buf), (cap), "%.17g", (x))
#endif

uint8_t qfi_checksum(const char *body, size_t n) {
    uint8_t x = 0;
    size_t i;
    for (i = 0; i < n; i++) x ^= (uint8_t)body[i];
    return x;
}

void qfi_rx_init(qfi_rx *rx) { memset(rx, 0, sizeof *rx); }

static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1; /* upper case only, as the host writes */
}

/* A finite decimal number occupying the whole field. */
static int parse_number(const char *s, double *out) {
    char *end;
    const char *p;
    double v;
    if (*s == '\0') return 0;
    for (p = s; *p; p++) {
        if (!((*p >= '0' && *p <= '9') || *p == '-' || *p == '+' || *p == '.' || *p == 'e' || *p == 'E')) return 0;
    }
    v = strtod(s, &end);
    if (*end != '\0' || v != v || v > 1.7976931348623157e308 || v < -1.7976931348623157e308) return 0;
    *out = v;
    return 1;
}

static int parse_u32(const char *s, uint32_t *out) {
    char *end;
    unsigned long v;
    if (*s < '0' || *s > '9') return 0;
    v = strtoul(s, &end, 10);
    if (*end != '\0' || v > 0xFFFFFFFFUL) return 0;
    *out = (uint32_t)v;
    return 1;
}

/* Splits the body in place at spaces; returns the field count (at most max). */
static int split(char *body, char **field, int max) {
    int n = 0;
    char *p = body;
    while (n < max) {
        field[n++] = p;
        p = strchr(p, ' ');
        if (!p) break;
        *p++ = '\0';
    }
    return p ? max + 1 : n;
}

static qfi_kind parse_line(qfi_rx *rx, qfi_command *cmd) {
    char *line = rx->line;
    size_t n = rx->len;
    char *star;
    char *f[3 + QFI_MAX_ACTUATORS + QFI_MAX_RESET_PARAMS];
    int nf, i, hi, lo;
    memset(cmd, 0, sizeof *cmd);
    if (n > 0 && line[n - 1] == '\r') line[--n] = '\0';
    for (i = 0; i < (int)n; i++) {
        if ((unsigned char)line[i] < 0x20 || (unsigned char)line[i] > 0x7e) return QFI_BAD;
    }
    star = strrchr(line, '*');
    if (!star || strlen(star) != 3) return QFI_BAD;
    hi = hexval(star[1]);
    lo = hexval(star[2]);
    if (hi < 0 || lo < 0 || (uint8_t)(hi * 16 + lo) != qfi_checksum(line, (size_t)(star - line))) return QFI_BAD;
    *star = '\0';
    nf = split(line, f, (int)(sizeof f / sizeof f[0]));
    if (nf > (int)(sizeof f / sizeof f[0])) return QFI_BAD;
    if (strcmp(f[0], "HELLO") == 0) {
        return (nf == 3 && strcmp(f[1], "qfi") == 0) ? QFI_HELLO : QFI_BAD;
    }
    if (strcmp(f[0], "STOP") == 0) return nf == 1 ? QFI_STOP : QFI_BAD;
    if (strcmp(f[0], "U") == 0) {
        if (nf < 3 || nf - 2 > QFI_MAX_ACTUATORS || !parse_u32(f[1], &cmd->seq)) return QFI_BAD;
        cmd->n_u = nf - 2;
        for (i = 0; i < cmd->n_u; i++) {
            if (!parse_number(f[2 + i], &cmd->u[i])) return QFI_BAD;
        }
        return QFI_FORCE;
    }
    if (strcmp(f[0], "K") == 0) {
        if (nf != 5 || !parse_u32(f[1], &cmd->seq) || !parse_number(f[2], &cmd->kp) ||
            !parse_number(f[3], &cmd->kd) || !parse_number(f[4], &cmd->ki))
            return QFI_BAD;
        return QFI_GAINS;
    }
    if (strcmp(f[0], "RESET") == 0) {
        if (nf - 1 > QFI_MAX_RESET_PARAMS) return QFI_BAD;
        for (i = 1; i < nf; i++) {
            char *eq = strchr(f[i], '=');
            if (!eq || eq == f[i]) return QFI_BAD;
            *eq = '\0';
            cmd->key[cmd->n_params] = f[i];
            cmd->value[cmd->n_params] = eq + 1;
            cmd->n_params++;
        }
        return QFI_RESET;
    }
    return QFI_BAD;
}

qfi_kind qfi_rx_byte(qfi_rx *rx, uint8_t byte, qfi_command *cmd) {
    qfi_kind k;
    if (byte != '\n') {
        if (rx->skipping) return QFI_NONE;
        if (rx->len >= QFI_MAX_LINE) {
            rx->skipping = 1;
            rx->len = 0;
            return QFI_NONE;
        }
        rx->line[rx->len++] = (char)byte;
        return QFI_NONE;
    }
    rx->lines++;
    if (rx->skipping) {
        rx->skipping = 0;
        k = QFI_BAD;
    } else {
        rx->line[rx->len] = '\0';
        k = parse_line(rx, cmd);
    }
    rx->len = 0;
    if (k == QFI_BAD) rx->bad_frames++;
    cmd->kind = k;
    return k;
}

/* Appends the checksum and newline to the body in buf[0..n). */
static size_t seal(char *buf, size_t cap, size_t n) {
    static const char hex[] = "0123456789ABCDEF";
    uint8_t c;
    if (n + 5 > cap) return 0;
    c = qfi_checksum(buf, n);
    buf[n++] = '*';
    buf[n++] = hex[c >> 4];
    buf[n++] = hex[c & 15];
    buf[n++] = '\n';
    buf[n] = '\0';
    return n;
}

size_t qfi_hello(char *buf, size_t cap, const char *name, const char *version, int n_sensors,
                 int n_actuators, unsigned period_ms) {
    int n = snprintf(buf, cap, "HELLO %s %s %d %d %u", name, version, n_sensors, n_actuators, period_ms);
    if (n < 0 || (size_t)n >= cap) return 0;
    return seal(buf, cap, (size_t)n);
}

/* Appends " v1 ... vn" to the n bytes in buf and seals the frame (non-finite values as 0). */
static size_t numbers(char *buf, size_t cap, size_t n, const double *y, int n_y) {
    int i, w;
    for (i = 0; i < n_y; i++) {
        double v = (y[i] == y[i] && y[i] <= 1.7976931348623157e308 && y[i] >= -1.7976931348623157e308) ? y[i] : 0.0;
        if (n + 1 >= cap) return 0;
        buf[n++] = ' ';
        w = QFI_FORMAT_DOUBLE(buf + n, cap - n, v);
        if (w < 0 || (size_t)w >= cap - n) return 0;
        n += (size_t)w;
    }
    return seal(buf, cap, n);
}

size_t qfi_sensors(char *buf, size_t cap, uint32_t seq, uint32_t t_ms, const double *y, int n_y) {
    int w = snprintf(buf, cap, "S %lu %lu", (unsigned long)seq, (unsigned long)t_ms);
    if (w < 0 || (size_t)w >= cap) return 0;
    return numbers(buf, cap, (size_t)w, y, n_y);
}

size_t qfi_applied(char *buf, size_t cap, uint32_t seq, double u, double kp, double kd, double ki) {
    double v[4];
    int w = snprintf(buf, cap, "A %lu", (unsigned long)seq);
    if (w < 0 || (size_t)w >= cap) return 0;
    v[0] = u;
    v[1] = kp;
    v[2] = kd;
    v[3] = ki;
    return numbers(buf, cap, (size_t)w, v, 4);
}

size_t qfi_error(char *buf, size_t cap, unsigned code, const char *text) {
    size_t n, i;
    int w = snprintf(buf, cap, "ERR %u %s", code, text);
    if (w < 0 || (size_t)w >= cap) return 0;
    n = (size_t)w;
    for (i = 0; i < n; i++) {
        if (buf[i] == '*' || buf[i] == '\n' || buf[i] == '\r') buf[i] = ' ';
    }
    return seal(buf, cap, n);
}
