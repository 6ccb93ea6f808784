/* A minimal Kiri-Spoon board in C, on the generated protocol library alone.
 *
 * Build:  cc -std=c99 -Wall -Wextra -Werror protocol/c/examples/mini_board.c \
 *            protocol/c/kirispoon_protocol.c -o mini_board
 * Run:    ./mini_board        (prints its pty's path as its first line, as
 *                              `kirispoon sim --serial` does; connect the driver there)
 *
 * Its only physics is a first-order response of the depth to its target (time constant
 * TAU_S). It answers Identify, Heartbeat, RequestStatus, SetDepth, Stop, ClearFaults, and
 * GetParam/SetParam for the parameters in `params` below; every other command gets a Nack
 * UNKNOWN_COMMAND, and a frame that fails its checks past the CRC a Nack with the reason
 * the Python board gives (BAD_VERSION, BAD_LENGTH, OUT_OF_RANGE, INVALID_VALUE). The
 * watchdog is armed by the first valid frame and latches WATCHDOG (state FAULT) after
 * `watchdog_timeout` s without one; ClearFaults clears it once frames arrive again.
 * SPEC.md ("Writing a board") says what a board must do to pass the driver's tests.
 */
#define _XOPEN_SOURCE 600

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "../kirispoon_protocol.h"

#define TICK_S 1e-3         /* the board's tick */
#define TAU_S 0.05          /* the depth's first-order time constant */
#define ARRIVED_M 20e-6     /* HOLDING within this of the target */
#define DEPTH_LIMIT_M 0.02  /* the deepest depth a command may ask for */

typedef struct {
    uint16_t id;
    double value;
} param_value_t;

/* the parameters this board keeps (any other id: UNKNOWN_PARAM) */
static param_value_t params[] = {
    {KS_PARAM_TENSION_HARD_LIMIT, KS_TENSION_HARD_LIMIT},
    {KS_PARAM_CURRENT_HARD_LIMIT, KS_CURRENT_HARD_LIMIT},
    {KS_PARAM_STROKE_HARD_FRACTION, KS_STROKE_HARD_FRACTION},
    {KS_PARAM_SPEED_LIMIT, 0.12},
    {KS_PARAM_WATCHDOG_TIMEOUT, 0.5},
    {KS_PARAM_STROKE_LIMIT, DEPTH_LIMIT_M},
    {KS_PARAM_DEPTH_LIMIT, DEPTH_LIMIT_M},
};

static struct {
    int fd;
    uint8_t state;
    int told_state;  /* the state the last StateEvent told; -1: none yet */
    uint16_t faults;
    double depth, target;
    uint32_t cycle;
    int armed;
    double now, last_frame;
} board;

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static param_value_t *find_param(uint16_t id) {
    size_t i;
    for (i = 0; i < sizeof params / sizeof params[0]; i++) {
        if (params[i].id == id) {
            return &params[i];
        }
    }
    return NULL;
}

static void send_values(uint8_t id, const double *values) {
    uint8_t payload[KS_MAX_PAYLOAD], frame[KS_MAX_ENCODED + 1];
    int bad, n = ks_pack_values(id, values, payload, &bad);
    if (n < 0) {
        fprintf(stderr, "mini_board: cannot pack message 0x%02X (field %d)\n", id, bad);
        return;
    }
    n = ks_frame_encode(id, payload, (size_t)n, KS_PROTOCOL_VERSION, frame);
    if (write(board.fd, frame, (size_t)n) != n) {
        /* the host is not reading yet: a board drops what it cannot send */
    }
}

static void ack(uint8_t seq, uint8_t command) {
    double v[2];
    v[0] = seq;
    v[1] = command;
    send_values(KS_MSG_ACK, v);
}

static void nack(uint8_t seq, uint8_t command, uint8_t reason) {
    double v[3];
    v[0] = seq;
    v[1] = command;
    v[2] = reason;
    send_values(KS_MSG_NACK, v);
}

static void send_status(void) {
    double v[6];
    v[0] = board.state;
    v[1] = board.faults;
    v[2] = KS_ACTIVE_LIMIT_NONE;
    v[3] = KS_STATUS_FLAG_HOMED | KS_STATUS_FLAG_MOTOR_ENABLED;
    v[4] = 0.0;  /* grip force: no food here */
    v[5] = 0.0;  /* temperature rise */
    send_values(KS_MSG_STATUS_STATE, v);
    v[0] = board.depth;
    v[1] = board.depth;  /* no sheet: the pull mirrors the depth */
    send_values(KS_MSG_STATUS_MOTION, v);
    v[0] = 0.0;
    v[1] = 0.0;
    send_values(KS_MSG_STATUS_EFFORT, v);
    v[0] = 0.0;
    v[1] = board.cycle;
    v[2] = board.target;
    send_values(KS_MSG_STATUS_COUNTS, v);
}

static void raise_fault(uint16_t fault) {
    double v[3];
    board.faults |= fault;
    board.state = KS_STATE_FAULT;
    board.target = board.depth;  /* hold where it is */
    v[0] = fault;
    v[1] = board.faults;
    v[2] = board.cycle;
    send_values(KS_MSG_FAULT_EVENT, v);
}

static void set_param(uint8_t seq, uint16_t id, double value) {
    const ks_param_t *desc = ks_param(id);
    param_value_t *mine = find_param(id);
    double reply[3];
    if (desc == NULL || mine == NULL) {
        nack(seq, KS_MSG_SET_PARAM, KS_NACK_REASON_UNKNOWN_PARAM);
        return;
    }
    if (desc->access == KS_ACCESS_HARD) {
        nack(seq, KS_MSG_SET_PARAM, KS_NACK_REASON_HARD_LIMIT);
        return;
    }
    if (desc->access == KS_ACCESS_RO) {
        nack(seq, KS_MSG_SET_PARAM, KS_NACK_REASON_READ_ONLY);
        return;
    }
    if (ks_param_check(desc, value) != KS_OK) {
        int whole = desc->kind == KS_PARAM_FLOAT || value == (double)(long long)value;
        nack(seq, KS_MSG_SET_PARAM, value == value && value - value == 0.0 && whole
                                        ? KS_NACK_REASON_OUT_OF_RANGE
                                        : KS_NACK_REASON_INVALID_VALUE);
        return;
    }
    mine->value = value;
    reply[0] = seq;
    reply[1] = id;
    reply[2] = value;
    send_values(KS_MSG_PARAM_VALUE, reply);
}

static void execute(uint8_t id, const double *v) {
    uint8_t seq = (uint8_t)v[0];
    switch (id) {
    case KS_MSG_IDENTIFY: {
        double reply[7];
        if ((int)v[1] != KS_PROTOCOL_VERSION) {
            nack(seq, id, KS_NACK_REASON_BAD_VERSION);
            return;
        }
        reply[0] = seq;
        reply[1] = KS_PROTOCOL_VERSION;
        reply[2] = 0;  /* firmware 0.1.0 */
        reply[3] = 1;
        reply[4] = 0;
        reply[5] = 'E';
        reply[6] = KS_CAN_DEFAULT_NODE;
        send_values(KS_MSG_IDENTIFY_REPLY, reply);
        return;
    }
    case KS_MSG_HEARTBEAT:
        return;  /* fed the watchdog; not acknowledged */
    case KS_MSG_REQUEST_STATUS:
        send_status();
        ack(seq, id);
        return;
    case KS_MSG_SET_DEPTH:
        if (board.faults) {
            nack(seq, id, KS_NACK_REASON_FAULTED);
        } else if (!(0.0 <= v[1] && v[1] <= DEPTH_LIMIT_M)) {
            nack(seq, id, KS_NACK_REASON_OUT_OF_RANGE);
        } else {
            board.target = v[1];
            board.state = KS_STATE_MOVING;
            ack(seq, id);
        }
        return;
    case KS_MSG_STOP:
        if (board.faults) {
            nack(seq, id, KS_NACK_REASON_FAULTED);
            return;
        }
        board.target = board.depth;
        board.state = KS_STATE_HOLDING;
        ack(seq, id);
        return;
    case KS_MSG_CLEAR_FAULTS:  /* the watchdog's cause is gone: this frame arrived */
        board.faults = 0;
        if (board.state == KS_STATE_FAULT) {
            board.state = KS_STATE_READY;
        }
        ack(seq, id);
        return;
    case KS_MSG_GET_PARAM: {
        param_value_t *mine = find_param((uint16_t)v[1]);
        double reply[3];
        if (mine == NULL) {
            nack(seq, id, KS_NACK_REASON_UNKNOWN_PARAM);
            return;
        }
        reply[0] = seq;
        reply[1] = v[1];
        reply[2] = mine->value;
        send_values(KS_MSG_PARAM_VALUE, reply);
        return;
    }
    case KS_MSG_SET_PARAM:
        set_param(seq, (uint16_t)v[1], v[2]);
        return;
    default:
        nack(seq, id, KS_NACK_REASON_UNKNOWN_COMMAND);
    }
}

/* a frame that failed past the CRC: nack it as the Python board does, if it names a
 * command and a seq */
static void refuse(int rc, uint8_t id, const uint8_t *payload, size_t len) {
    const ks_message_t *m = ks_message(id);
    uint8_t reason;
    if (id == 0 || len == 0 || (m != NULL && !m->is_command)) {
        return;
    }
    if (rc == KS_ERR_VERSION) {
        reason = KS_NACK_REASON_BAD_VERSION;
    } else if (rc == KS_ERR_UNKNOWN_ID) {
        reason = KS_NACK_REASON_UNKNOWN_COMMAND;
    } else if (rc == KS_ERR_LENGTH) {
        reason = KS_NACK_REASON_BAD_LENGTH;
    } else if (rc == KS_ERR_FIELD) {
        double v[KS_MAX_PAYLOAD];
        int bad = 0;
        float x;
        ks_unpack_values(id, payload, len, v, &bad);
        reason = KS_NACK_REASON_OUT_OF_RANGE;
        if (m->fields[bad].kind == 4) {  /* a float32: NaN or infinite is INVALID_VALUE */
            memcpy(&x, payload + m->fields[bad].at, 4);
            if (!(x == x && x - x == 0.0f)) {
                reason = KS_NACK_REASON_INVALID_VALUE;
            }
        }
    } else {
        return;
    }
    nack(payload[0], id, reason);
}

/* StateEvent once per change of state, at the tick after it */
static void tell_state(void) {
    double v[3];
    if (board.state == board.told_state) {
        return;
    }
    board.told_state = board.state;
    v[0] = board.state;
    v[1] = board.faults;
    v[2] = board.cycle;
    send_values(KS_MSG_STATE_EVENT, v);
}

static void tick(void) {
    board.cycle += 10;  /* (the 10 kHz cycle counter of a real board) */
    board.depth += (board.target - board.depth) * TICK_S / TAU_S;
    if (board.state == KS_STATE_MOVING && board.target - board.depth < ARRIVED_M &&
            board.depth - board.target < ARRIVED_M) {
        board.state = KS_STATE_HOLDING;
    }
    if (board.armed && !(board.faults & KS_FAULT_WATCHDOG) &&
            board.now - board.last_frame > find_param(KS_PARAM_WATCHDOG_TIMEOUT)->value) {
        raise_fault(KS_FAULT_WATCHDOG);
    }
    tell_state();
}

int main(void) {
    ks_deframer_t deframer;
    struct termios raw;
    int slave;
    double next_tick;
    board.fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (board.fd < 0 || grantpt(board.fd) != 0 || unlockpt(board.fd) != 0) {
        perror("mini_board: pty");
        return 1;
    }
    /* hold the slave open in raw mode, so the pty stays up between hosts */
    slave = open(ptsname(board.fd), O_RDWR | O_NOCTTY);
    if (slave < 0 || tcgetattr(slave, &raw) != 0) {
        perror("mini_board: pty slave");
        return 1;
    }
    raw.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON);
    raw.c_oflag &= ~(tcflag_t)OPOST;
    raw.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    raw.c_cflag &= ~(tcflag_t)(CSIZE | PARENB);
    raw.c_cflag |= CS8;
    tcsetattr(slave, TCSANOW, &raw);
    printf("%s\n", ptsname(board.fd));
    fflush(stdout);
    ks_deframer_init(&deframer, KS_PROTOCOL_VERSION);
    board.state = KS_STATE_READY;  /* homed at once: it has no sheet to find */
    board.told_state = -1;
    board.now = now_s();
    next_tick = board.now + TICK_S;
    for (;;) {
        fd_set in;
        struct timeval wait;
        uint8_t bytes[256];
        ssize_t n, i;
        double left = next_tick - now_s();
        FD_ZERO(&in);
        FD_SET(board.fd, &in);
        wait.tv_sec = 0;
        wait.tv_usec = left > 0.0 ? (long)(left * 1e6) : 0;
        if (select(board.fd + 1, &in, NULL, NULL, &wait) < 0 && errno != EINTR) {
            perror("mini_board: select");
            return 1;
        }
        board.now = now_s();
        if (FD_ISSET(board.fd, &in)) {
            n = read(board.fd, bytes, sizeof bytes);
            for (i = 0; i < n; i++) {
                uint8_t id, payload[KS_MAX_PAYLOAD];
                size_t len;
                int rc = ks_deframer_feed(&deframer, bytes[i], &id, payload, &len);
                if (rc == KS_DEFRAME_FRAME) {
                    double v[KS_MAX_PAYLOAD];
                    int bad;
                    board.armed = 1;
                    board.last_frame = board.now;
                    ks_unpack_values(id, payload, len, v, &bad);
                    if (ks_message(id)->is_command) {
                        execute(id, v);
                    }
                } else if (rc < 0) {
                    refuse(rc, id, payload, len);
                }
            }
        }
        while (board.now >= next_tick) {
            tick();
            next_tick += TICK_S;
        }
    }
}
