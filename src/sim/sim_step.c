/* Step interface records and socket (see sim_step.h, docs/sim.md). */
#define _POSIX_C_SOURCE 200809L
#include "sim_step.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>
#include <fcntl.h>
#include <poll.h>

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}

static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }

static float get_f32(const uint8_t *p)
{
    uint32_t u = get_u32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static void put_f32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_u32(p, u);
}

int sim_step_decode(const uint8_t buf[SIM_STEP_BYTES], sim_step_in_t *out)
{
    sim_step_in_t r;
    if (get_u32(buf) != SIM_STEP_MAGIC) return -1;
    r.seq = get_u32(buf + 4);
    for (unsigned m = 0; m < SIM_MOTORS; m++) {
        r.adc_raw[m] = get_u16(buf + 8 + 2 * m);
        if (r.adc_raw[m] > 4095u) return -1;
    }
    r.flags = get_u16(buf + 18);
    if (r.flags != 0u) return -1;
    for (unsigned i = 0; i < SIM_IMUS; i++) {
        for (unsigned k = 0; k < 3; k++) {
            r.accel_g[i][k] = get_f32(buf + 20 + 12 * i + 4 * k);
            if (!isfinite(r.accel_g[i][k])) return -1;
        }
    }
    *out = r;
    return 0;
}

void sim_step_encode(const sim_step_in_t *in, uint8_t buf[SIM_STEP_BYTES])
{
    put_u32(buf, SIM_STEP_MAGIC);
    put_u32(buf + 4, in->seq);
    for (unsigned m = 0; m < SIM_MOTORS; m++) put_u16(buf + 8 + 2 * m, in->adc_raw[m]);
    put_u16(buf + 18, in->flags);
    for (unsigned i = 0; i < SIM_IMUS; i++)
        for (unsigned k = 0; k < 3; k++) put_f32(buf + 20 + 12 * i + 4 * k, in->accel_g[i][k]);
}

void sim_outp_encode(const sim_step_out_t *in, uint8_t buf[SIM_OUTP_BYTES])
{
    memset(buf, 0, SIM_OUTP_BYTES);
    put_u32(buf, SIM_OUTP_MAGIC);
    put_u32(buf + 4, in->seq);
    put_u32(buf + 8, in->tick);
    memcpy(buf + 12, in->duty, SIM_MOTORS);
    memcpy(buf + 17, in->dir, SIM_MOTORS);
    buf[22] = in->state;
    put_u32(buf + 24, in->fault_flags);
}

int sim_step_connect(sim_step_link_t *s, const char *path, int timeout_ms)
{
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof addr);
    addr.sun_family = AF_UNIX;
    if (strlen(path) >= sizeof addr.sun_path) {
        fprintf(stderr, "sim: step socket path too long (max %zu bytes): %s\n", sizeof addr.sun_path - 1, path);
        errno = ENAMETOOLONG;
        return -1;
    }
    strcpy(addr.sun_path, path);
    s->fd = -1;
    s->rx_len = 0;
    for (int waited = 0;; waited += 10) {
        int fd = socket(AF_UNIX, SOCK_STREAM, 0);
        if (fd < 0) break;
        if (connect(fd, (const struct sockaddr *)&addr, sizeof addr) == 0) {
            fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
            s->fd = fd;
            return 0;
        }
        int e = errno;
        close(fd);
        errno = e;
        if ((e != ENOENT && e != ECONNREFUSED) || waited >= timeout_ms) break;
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    fprintf(stderr, "sim: cannot connect to the plant's step socket %s: %s\n", path, strerror(errno));
    return -1;
}

int sim_step_poll(sim_step_link_t *s, sim_step_in_t *rec, int latest_only)
{
    int got = 0;
    for (;;) {
        ssize_t n = read(s->fd, s->rx + s->rx_len, SIM_STEP_BYTES - s->rx_len);
        if (n == 0) {
            fprintf(stderr, "sim: plant closed the step socket\n");
            return -1;
        }
        if (n < 0) {
            if (errno == EINTR) continue;
            if (errno == EAGAIN || errno == EWOULDBLOCK) return got;
            fprintf(stderr, "sim: step socket read: %s\n", strerror(errno));
            return -2;
        }
        s->rx_len += (size_t)n;
        if (s->rx_len < SIM_STEP_BYTES) continue;
        s->rx_len = 0;
        if (sim_step_decode(s->rx, rec) != 0) {
            fprintf(stderr, "sim: malformed STEP record from the plant (magic, adc > 4095, flags != 0 or "
                            "non-finite accel)\n");
            return -2;
        }
        got = 1;
        if (!latest_only) return 1;
    }
}

int sim_step_send(sim_step_link_t *s, const sim_step_out_t *out)
{
    uint8_t buf[SIM_OUTP_BYTES];
    sim_outp_encode(out, buf);
    size_t off = 0;
    while (off < sizeof buf) {
        ssize_t n = write(s->fd, buf + off, sizeof buf - off);
        if (n < 0) {
            if (errno == EINTR) continue;
            if (errno == EAGAIN || errno == EWOULDBLOCK) {
                /* The plant has ~200 kB of our records unread: give it 100 ms, then call it dead. */
                struct pollfd p = {s->fd, POLLOUT, 0};
                if (poll(&p, 1, 100) == 1) continue;
                fprintf(stderr, "sim: plant stopped reading OUTP records\n");
                return -1;
            }
            fprintf(stderr, "sim: step socket write: %s\n", strerror(errno));
            return -1;
        }
        off += (size_t)n;
    }
    return 0;
}

void sim_step_close(sim_step_link_t *s)
{
    if (s->fd >= 0) close(s->fd);
    s->fd = -1;
}
