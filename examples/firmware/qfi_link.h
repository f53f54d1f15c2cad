/*
 * qfi_link: the robot side of the qfi serial protocol (DESIGN §9) in portable C99.
 *
 * One frame per line, ASCII, fields separated by one space, numbers as decimal text, each
 * line ending "*HH\n" where HH is the XOR of the bytes before '*' in upper-case hex.
 * Robot -> host: "HELLO name version n_sensors n_actuators period_ms", "S seq t_ms y1 ... yn",
 * "ERR code text", and from a robot with its controller on board "A seq u kp kd ki" (what that
 * controller applied at sample seq, with its gains). Host -> robot: "HELLO qfi version", "U seq u1 ... um", "K seq kp kd ki",
 * "STOP", "RESET [key=value ...]".
 *
 * No heap, no stdio: the core needs only <string.h>, <stdlib.h> (strtod, strtoul) and
 * <stdio.h>'s snprintf for numbers (on a microcontroller, enable float support in printf, or
 * define QFI_FORMAT_DOUBLE to your own formatter). Feed received bytes to qfi_rx_byte(); it
 * returns a parsed command when a line completes.
 */
#ifndef QFI_LINK_H
#define QFI_LINK_H

#include <stddef.h>
#include <stdint.h>

#define QFI_MAX_LINE 256
#define QFI_MAX_ACTUATORS 4
#define QFI_MAX_RESET_PARAMS 8

typedef enum {
    QFI_NONE = 0,  /* no complete line yet */
    QFI_BAD,       /* a line that failed its checksum or fields: counted, ignored */
    QFI_HELLO,
    QFI_FORCE,     /* U seq u1 ... */
    QFI_GAINS,     /* K seq kp kd ki */
    QFI_STOP,
    QFI_RESET
} qfi_kind;

typedef struct {
    qfi_kind kind;
    uint32_t seq;
    int n_u;
    double u[QFI_MAX_ACTUATORS];
    double kp, kd, ki;
    int n_params;
    /* RESET key=value pairs, pointing into the receiver's line buffer (valid until the next byte). */
    const char *key[QFI_MAX_RESET_PARAMS];
    const char *value[QFI_MAX_RESET_PARAMS];
} qfi_command;

typedef struct {
    char line[QFI_MAX_LINE + 1];
    size_t len;
    int skipping;          /* inside an overlong line */
    uint32_t bad_frames;   /* lines rejected (checksum, fields, overlong) */
    uint32_t lines;        /* lines received */
} qfi_rx;

void qfi_rx_init(qfi_rx *rx);

/* Feeds one received byte; fills *cmd and returns its kind when a line completes. */
qfi_kind qfi_rx_byte(qfi_rx *rx, uint8_t byte, qfi_command *cmd);

/* XOR of n bytes. */
uint8_t qfi_checksum(const char *body, size_t n);

/* Frames into buf (NUL-terminated, "\n" included); return the length, or 0 if buf is too small. */
size_t qfi_hello(char *buf, size_t cap, const char *name, const char *version, int n_sensors,
                 int n_actuators, unsigned period_ms);
size_t qfi_sensors(char *buf, size_t cap, uint32_t seq, uint32_t t_ms, const double *y, int n);
/* "A seq u kp kd ki": the force an on-board controller applied at sample seq and its gains. */
size_t qfi_applied(char *buf, size_t cap, uint32_t seq, double u, double kp, double kd, double ki);
size_t qfi_error(char *buf, size_t cap, unsigned code, const char *text);

#endif
