/*
 * sim: the motor-controller firmware (lib/mc_core + lib/mc_link) and the IMU
 * node role (lib/imu_sampler) built for the host, with a simulated HAL.
 * See docs/sim.md.
 *
 *   sim --step PATH [--mode lockstep|realtime] [--link pty|tcp:PORT|fd:N]
 *       (--key-file PATH | --unauthenticated) [--imu-hz HZ] [--storage PATH]
 *       [--telemetry-every N] [--stats-s S] [--rt-priority P] [--speed X] [--wait-plant]
 *
 * stdout, first line: `LINK PTY /dev/pts/N`, `LINK TCP 127.0.0.1:PORT` or `LINK FD fd:N`.
 * stderr: `SIM STATS key=value ...` lines (tick jitter in real time,
 * speed in lock-step), every --stats-s seconds and at exit.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>

#include "frame_gate.h"
#include "imu_sampler.h"
#include "mc_core.h"
#include "mc_hal.h"
#include "mc_link.h"
#include "sim_clock.h"
#include "sim_port.h"
#include "sim_step.h"

#define TICK_NS 10000000LL /* 100 Hz */
#define FIRST_STEP_TIMEOUT_MS 30000
/* Link bytes handled per call between tick deadlines (per client): two full frames. The
   real-time loop checks its deadline between calls, so a flood cannot delay a tick. */
#define LINK_BYTES_PER_CALL 4096u
/* A TCP client that has not sent an authenticated frame this long after connecting is closed. */
#define CLAIM_TIMEOUT_NS (5LL * 1000000000LL)

typedef struct {
    const char *step_path;
    int lockstep;
    sim_port_kind_t link_kind;
    uint16_t link_port;
    const char *key_file;
    int unauthenticated;
    float imu_hz;
    const char *storage_path;
    unsigned telemetry_every;
    float stats_s;
    int rt_priority;                 /* SCHED_FIFO priority in real time, 0 = normal scheduling */
    float speed;                     /* real time: controller seconds per wall second */
    int wait_plant;                  /* real time: each tick waits for the plant's answer to the last */
} sim_args_t;

/* ---- simulated hardware: what mc_hal.h asks of a board ------------------- */
static sim_step_in_t g_in;        /* latest STEP record: the ADC and the IMUs */
static sim_step_out_t g_out;      /* what the H-bridges are driven with */
static int g_lockstep;
static int g_tick_clock; /* --wait-plant: the firmware's clock counts ticks */
static uint32_t g_ticks_run;
static int64_t g_t0_ns;
static int64_t g_tick_ns = TICK_NS; /* wall time per tick in real time: TICK_NS / --speed */
static const char *g_storage_path;

void mc_hal_read_adc(uint16_t raw[MC_NUM_MOTORS]) { memcpy(raw, g_in.adc_raw, sizeof g_in.adc_raw); }

void mc_hal_write_outputs(const mc_outputs_t *out)
{
    for (unsigned m = 0; m < MC_NUM_MOTORS; m++) {
        g_out.duty[m] = out->duty[m];
        g_out.dir[m] = out->direction[m] < 0 ? 0u : 1u; /* as the direction pin: LOW = pay out */
    }
}

/* Lock-step runs on virtual time (10 ms per tick), so the harness measures the
   same firmware timestamps in both modes; so does --wait-plant, whose ticks may
   run late on a loaded machine (a board's timer and clock never disagree); real
   time on CLOCK_MONOTONIC, scaled by --speed. */
uint64_t mc_hal_micros(void)
{
    if (g_lockstep || g_tick_clock) return (uint64_t)g_ticks_run * 10000u;
    return (uint64_t)((sim_clock_now_ns() - g_t0_ns) * (TICK_NS / 1000) / g_tick_ns);
}

/* The board's NVS holds the ADC table; here a file (--storage). */
bool mc_hal_storage_load(uint8_t *buf, size_t cap, size_t *len)
{
    FILE *f = g_storage_path ? fopen(g_storage_path, "rb") : NULL;
    if (f == NULL) return false;
    size_t n = fread(buf, 1, cap, f);
    int more = fgetc(f) != EOF;
    fclose(f);
    if (more) return false;
    *len = n;
    return true;
}

bool mc_hal_storage_save(const uint8_t *buf, size_t len)
{
    FILE *f = g_storage_path ? fopen(g_storage_path, "wb") : NULL;
    if (f == NULL) return false;
    bool ok = fwrite(buf, 1, len, f) == len;
    return fclose(f) == 0 && ok;
}

/* ---- command line -------------------------------------------------------- */
static void usage(void)
{
    fprintf(stderr, "usage: sim --step PATH [--mode lockstep|realtime] [--link pty|tcp:PORT|fd:N]\n"
                    "           (--key-file PATH | --unauthenticated) [--imu-hz HZ] [--storage PATH]\n"
                    "           [--telemetry-every N] [--stats-s S] [--rt-priority P] [--speed X]\n"
                    "           [--wait-plant]\n");
}

static int parse_float(const char *s, float lo, float hi, float *out)
{
    char *end = NULL;
    float v = strtof(s, &end);
    if (end == s || *end != '\0' || !(v >= lo && v <= hi)) return -1;
    *out = v;
    return 0;
}

static int parse_args(int argc, char **argv, sim_args_t *a)
{
    memset(a, 0, sizeof *a);
    a->lockstep = 1;
    a->link_kind = SIM_PORT_PTY;
    a->imu_hz = 10.0f;
    a->telemetry_every = 1;
    a->stats_s = 10.0f;
    a->speed = 1.0f;
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        float f;
        if (strcmp(o, "--unauthenticated") == 0) { a->unauthenticated = 1; continue; }
        if (strcmp(o, "--wait-plant") == 0) { a->wait_plant = 1; continue; }
        if (v == NULL) { fprintf(stderr, "sim: %s needs a value\n", o); return -1; }
        i++;
        if (strcmp(o, "--step") == 0) a->step_path = v;
        else if (strcmp(o, "--key-file") == 0) a->key_file = v;
        else if (strcmp(o, "--storage") == 0) a->storage_path = v;
        else if (strcmp(o, "--mode") == 0) {
            if (strcmp(v, "lockstep") == 0) a->lockstep = 1;
            else if (strcmp(v, "realtime") == 0) a->lockstep = 0;
            else { fprintf(stderr, "sim: --mode must be lockstep or realtime, not '%s'\n", v); return -1; }
        } else if (strcmp(o, "--link") == 0) {
            if (sim_port_parse(v, &a->link_kind, &a->link_port) != 0) {
                fprintf(stderr, "sim: --link must be pty, tcp:PORT (0..65535) or fd:N (a connected socket), not '%s'\n", v);
                return -1;
            }
        } else if (strcmp(o, "--imu-hz") == 0) {
            if (parse_float(v, 0.0f, 100.0f, &a->imu_hz) != 0) {
                fprintf(stderr, "sim: --imu-hz must be 0 (off) .. 100, not '%s'\n", v);
                return -1;
            }
        } else if (strcmp(o, "--telemetry-every") == 0) {
            if (parse_float(v, 1.0f, 1000.0f, &f) != 0 || f != (float)(unsigned)f) {
                fprintf(stderr, "sim: --telemetry-every must be a whole number of ticks 1..1000, not '%s'\n", v);
                return -1;
            }
            a->telemetry_every = (unsigned)f;
        } else if (strcmp(o, "--rt-priority") == 0) {
            if (parse_float(v, 0.0f, 99.0f, &f) != 0 || f != (float)(int)f) {
                fprintf(stderr, "sim: --rt-priority must be a whole number 0 (off) .. 99, not '%s'\n", v);
                return -1;
            }
            a->rt_priority = (int)f;
        } else if (strcmp(o, "--speed") == 0) {
            if (parse_float(v, 0.1f, 100.0f, &a->speed) != 0) {
                fprintf(stderr, "sim: --speed must be 0.1..100 (controller s per wall s), not '%s'\n", v);
                return -1;
            }
        } else if (strcmp(o, "--stats-s") == 0) {
            if (parse_float(v, 0.1f, 3600.0f, &a->stats_s) != 0) {
                fprintf(stderr, "sim: --stats-s must be 0.1..3600 seconds, not '%s'\n", v);
                return -1;
            }
        } else {
            fprintf(stderr, "sim: unknown option '%s'\n", o);
            return -1;
        }
    }
#ifndef SIM_LIBRARY
    if (a->step_path == NULL) { fprintf(stderr, "sim: --step PATH is required\n"); return -1; }
#endif
    if ((a->key_file == NULL) == (a->unauthenticated == 0)) {
        fprintf(stderr, "sim: give exactly one of --key-file PATH (hex link key) and --unauthenticated\n");
        return -1;
    }
    return 0;
}

/* Reads a hex key (32..128 hex digits: 16..64 bytes, surrounding whitespace ignored). */
static int read_key(const char *path, uint8_t key[LINK_KEY_MAX_BYTES], size_t *len)
{
    char text[2 * LINK_KEY_MAX_BYTES + 8];
    FILE *f = fopen(path, "r");
    if (f == NULL) { fprintf(stderr, "sim: cannot read key file %s: %s\n", path, strerror(errno)); return -1; }
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    while (n > 0 && (text[n - 1] == '\n' || text[n - 1] == '\r' || text[n - 1] == ' ')) text[--n] = '\0';
    if (n % 2 != 0 || n < 2 * LINK_KEY_MIN_BYTES || n > 2 * LINK_KEY_MAX_BYTES) {
        fprintf(stderr, "sim: key file %s holds %zu hex digits: a link key must be %u..%u hex digits "
                        "(%u..%u bytes, an even count); a shorter key can be guessed over the link\n",
                path, n, 2u * LINK_KEY_MIN_BYTES, 2u * LINK_KEY_MAX_BYTES, LINK_KEY_MIN_BYTES, LINK_KEY_MAX_BYTES);
        return -1;
    }
    for (size_t i = 0; i < n / 2; i++) {
        unsigned b;
        if (sscanf(text + 2 * i, "%2x", &b) != 1 || strchr("0123456789abcdefABCDEF", text[2 * i + 1]) == NULL) {
            fprintf(stderr, "sim: key file %s: not hex at digit %zu\n", path, 2 * i);
            return -1;
        }
        key[i] = (uint8_t)b;
    }
    *len = n / 2;
    return 0;
}

/* ---- the program --------------------------------------------------------- */
typedef struct {
    mc_core_t core;
    mc_link_t link;
    sim_port_t port;
    sim_step_link_t step;
    frame_gate_t pending_gate;       /* TCP: frames of a client waiting to prove it holds the key */
    link_rx_config_t pending_cfg;    /* the link's own key and mode */
    uint32_t host_frames_ok;         /* link.stats.frames_ok when the current host connected */
    imu_sampler_t imu[SIM_IMUS];
    unsigned imu_every;              /* ticks between IMU samples, 0 = off */
    unsigned telemetry_every;
    sim_jitter_t jitter;
} sim_t;

#ifndef SIM_LIBRARY
static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}
#endif

static void port_write(void *ctx, const uint8_t *bytes, size_t len) { sim_port_write((sim_port_t *)ctx, bytes, len); }

/* A new host on the port: what the previous one left half-sent is dropped unanswered. */
static void new_host(sim_t *s)
{
    mc_link_restart_input(&s->link);
    s->host_frames_ok = s->link.stats.frames_ok;
}

static int host_proven(const sim_t *s) { return s->link.stats.frames_ok != s->host_frames_ok; }

/* One released frame of the pending client: an authenticated one the controller would accept
   makes it the host (the frame is then handled as the host's); an untagged PING is answered
   (discovery: session and seq_top); anything else is dropped. Returns 1 on promotion. */
static int pending_frame(sim_t *s, const uint8_t *wire, size_t len)
{
    const link_frame_t *f = &s->pending_gate.frame;
    if (f->authenticated && link_replay_check(&s->link.dec.replay, f->type, f->seq) == LINK_OK) {
        sim_port_promote(&s->port);
        new_host(s);
        mc_link_feed(&s->link, wire, len);
        return 1;
    }
    uint8_t out[LINK_MAX_ENCODED];
    size_t n = f->authenticated ? 0u : mc_link_discovery_pong(&s->link, f, out, sizeof out);
    if (n > 0u) sim_port_write_pending(&s->port, out, n);
    return 0;
}

/* Serves the pending client: at most LINK_BYTES_PER_CALL bytes; the rest of a chunk that
   promoted it goes to the link as the host's. */
static void service_pending(sim_t *s)
{
    uint8_t buf[LINK_BYTES_PER_CALL];
    long n = sim_port_read_pending(&s->port, buf, sizeof buf);
    s->pending_gate.dec.replay = s->link.dec.replay; /* judged by the controller's own window */
    for (long i = 0; i < n; i++) {
        size_t len = frame_gate_feed(&s->pending_gate, buf[i], NULL);
        if (len > 0u && pending_frame(s, s->pending_gate.buf, len)) {
            mc_link_feed(&s->link, buf + i + 1, (size_t)(n - i - 1));
            return;
        }
    }
}

/* Closes a TCP client that has not proved it holds the key within CLAIM_TIMEOUT_NS. */
static void drop_idle_claims(sim_t *s)
{
    int64_t now = sim_clock_now_ns();
    if (s->port.pending_fd >= 0 && now - s->port.pending_since_ns > CLAIM_TIMEOUT_NS) sim_port_drop_pending(&s->port);
    if (s->port.kind == SIM_PORT_TCP && s->port.fd >= 0 && !host_proven(s) &&
        now - s->port.host_since_ns > CLAIM_TIMEOUT_NS) {
        sim_port_drop_host(&s->port);
        if (s->port.fd >= 0) new_host(s); /* the pending client took its place */
    }
}

/* Bounded link work: at most LINK_BYTES_PER_CALL bytes from the host and as many from a
   pending client per call, so the caller can keep its tick deadline under any flood. */
static void service_link(sim_t *s)
{
    uint8_t buf[LINK_BYTES_PER_CALL];
    int had_host = s->port.fd >= 0;
    sim_accept_t a = sim_port_accept(&s->port);
    if (a == SIM_ACCEPT_HOST) new_host(s);
    else if (a == SIM_ACCEPT_PENDING) frame_gate_init(&s->pending_gate, &s->pending_cfg);
    long n = sim_port_read(&s->port, buf, sizeof buf);
    if (n > 0) mc_link_feed(&s->link, buf, (size_t)n);
    else if (n < 0 && had_host && s->port.fd >= 0) new_host(s); /* the host left; the pending one took over */
    if (s->port.pending_fd >= 0) service_pending(s);
    drop_idle_claims(s);
    sim_port_flush(&s->port);
}

static void send_imu_samples(sim_t *s, uint64_t t_us)
{
    for (unsigned i = 0; i < SIM_IMUS; i++) {
        link_imu_sample_t m;
        uint8_t out[LINK_MAX_ENCODED];
        if (!imu_sampler_sample(&s->imu[i], t_us, &m)) continue;
        size_t n = link_encode_imu_sample(&s->link.tx, &m, out, sizeof out);
        if (n > 0) sim_port_write(&s->port, out, n);
    }
}

/* One control tick with the latest STEP record; answers the plant. */
static int run_tick(sim_t *s)
{
    uint32_t tick = mc_core_next_tick(&s->core);
    uint64_t t_us = mc_hal_micros();
    mc_telemetry_t t;
    mc_core_run_tick(&s->core);
    g_ticks_run++;
    for (unsigned i = 0; i < SIM_IMUS; i++) {
        int16_t raw[3];
        for (unsigned k = 0; k < 3; k++) raw[k] = imu_sampler_counts_from_g(g_in.accel_g[i][k]);
        imu_sampler_push(&s->imu[i], raw);
    }
    g_out.seq = g_in.seq;
    g_out.tick = tick;
    if (mc_core_get_telemetry(&s->core, &t)) {
        g_out.state = t.state;
        g_out.fault_flags = t.fault_flags;
    }
    if (s->step.fd >= 0 && sim_step_send(&s->step, &g_out) != 0) return -2; /* the library has no socket */
    if (tick % s->telemetry_every == 0) (void)mc_link_send_telemetry(&s->link, t_us);
    if (s->imu_every != 0 && tick % s->imu_every == 0) send_imu_samples(s, t_us);
    sim_port_flush(&s->port);
    return 0;
}

#ifndef SIM_LIBRARY /* the program's own loops (the library is stepped by its caller) */
static void print_stats(const sim_t *s, int lockstep, int64_t start_ns)
{
    double wall_s = (double)(sim_clock_now_ns() - start_ns) * 1e-9;
    if (lockstep) {
        double rate = wall_s > 0.0 ? (double)g_ticks_run / wall_s : 0.0;
        fprintf(stderr, "SIM STATS mode=lockstep ticks=%u wall_s=%.3f ticks_per_s=%.0f realtime_factor=%.1f "
                        "dropped_tx_bytes=%u\n",
                g_ticks_run, wall_s, rate, rate * 0.01, s->port.dropped_tx_bytes);
    } else {
        fprintf(stderr, "SIM STATS mode=realtime ticks=%u wall_s=%.3f speed=%.3g late_p50_us=%u late_p99_us=%u "
                        "late_max_us=%lld overruns=%llu dropped_tx_bytes=%u\n",
                g_ticks_run, wall_s, (double)TICK_NS / (double)g_tick_ns, sim_jitter_quantile_us(&s->jitter, 0.5f),
                sim_jitter_quantile_us(&s->jitter, 0.99f), (long long)(s->jitter.max_ns / 1000),
                (unsigned long long)s->jitter.overruns, s->port.dropped_tx_bytes);
    }
    fflush(stderr);
}

/* Waits up to timeout_ms for link or step input and serves the link; in
   lock-step runs one tick per STEP record that arrived. Returns 0, or the
   sim_step_poll / run_tick end code (-1 plant gone, -2 error). */
static int wait_io(sim_t *s, int timeout_ms, int lockstep)
{
    /* A pty master reports POLLHUP at once while no client has the slave open:
       leave it out then (or poll would spin) and look again every 10 ms. */
    int host_fd = s->port.kind == SIM_PORT_TCP || sim_port_connected(&s->port) ? s->port.fd : -1;
    /* Wake also when the kernel can take more of a queued backlog, or it would wait for the next input. */
    struct pollfd p[4] = {{s->step.fd, POLLIN, 0}};
    nfds_t nfds = 1;
    if (host_fd >= 0) p[nfds++] = (struct pollfd){host_fd, (short)(POLLIN | (s->port.tx_len > 0 ? POLLOUT : 0)), 0};
    if (s->port.listen_fd >= 0) p[nfds++] = (struct pollfd){s->port.listen_fd, POLLIN, 0};
    if (s->port.pending_fd >= 0) p[nfds++] = (struct pollfd){s->port.pending_fd, POLLIN, 0};
    if (host_fd < 0 && (timeout_ms < 0 || timeout_ms > 10)) timeout_ms = 10;
    if (s->port.kind == SIM_PORT_TCP && (timeout_ms < 0 || timeout_ms > 100)) timeout_ms = 100; /* claim timeouts */
    if (poll(p, nfds, timeout_ms) < 0 && errno != EINTR) return -2;
    /* The link is read only when it has something (host, listener or pending client; or no
       client yet: TCP accepts there), or has bytes to send. */
    int link_ready = nfds == 1 || s->port.tx_len > 0;
    for (nfds_t i = 1; i < nfds; i++) link_ready |= p[i].revents != 0;
    if (link_ready) service_link(s);
    else if (s->port.kind == SIM_PORT_TCP) drop_idle_claims(s); /* claim timeouts run on a quiet link too */
    if (!lockstep || (p[0].revents & (POLLIN | POLLHUP | POLLERR)) == 0) return 0;
    /* One tick per STEP record; a plant that sent several leaves the rest readable for the next poll
       (the plant waits for each OUTP, so looking again now would only find nothing). */
    sim_step_in_t rec;
    int r = sim_step_poll(&s->step, &rec, 0);
    if (r == 1) {
        g_in = rec;
        r = run_tick(s);
    }
    return r;
}

/* Takes the newest STEP record if one arrived (real time): 1 taken, 0 none, < 0 the end code. */
static int take_latest(sim_t *s)
{
    sim_step_in_t rec;
    int r = sim_step_poll(&s->step, &rec, 1);
    if (r == 1) g_in = rec;
    return r;
}

static int run_lockstep(sim_t *s, const sim_args_t *a, int64_t start_ns)
{
    int64_t next_stats = start_ns + (int64_t)(a->stats_s * 1e9f);
    int r = run_tick(s);
    while (r == 0 && !g_stop) {
        r = wait_io(s, 100, 1);
        if (sim_clock_now_ns() >= next_stats) {
            print_stats(s, 1, start_ns);
            next_stats += (int64_t)(a->stats_s * 1e9f);
        }
    }
    print_stats(s, 1, start_ns);
    return r;
}

static int run_realtime(sim_t *s, const sim_args_t *a, int64_t start_ns)
{
    int64_t next_stats = start_ns + (int64_t)(a->stats_s * 1e9f);
    int64_t deadline = g_t0_ns;
    int r = 0;
    int fresh = 1; /* a STEP record came since the last tick (the first one before tick 0) */
    while (r == 0 && !g_stop) {
        /* Serve the link until about 1 ms before the deadline, then sleep to it exactly. With
           --wait-plant also until the plant answered the last tick: the sensors are never stale
           (a plant is physics, it does not lag); a slow plant makes the tick late instead. */
        for (int64_t left = deadline - sim_clock_now_ns(); r == 0 && !g_stop && (left > 1000000 || !fresh);
             left = deadline - sim_clock_now_ns()) {
            r = wait_io(s, left > 1000000 ? (int)(left / 1000000) - 1 : 1, 0);
            if (r == 0 && (r = take_latest(s)) == 1) { fresh = 1; r = 0; }
        }
        if (r != 0 || g_stop) break;
        sim_clock_sleep_until(deadline);
        sim_jitter_add(&s->jitter, sim_clock_now_ns() - deadline, g_tick_ns);
        if ((r = take_latest(s)) == 1) r = 0;
        if (r == 0) r = run_tick(s);
        fresh = !a->wait_plant;
        deadline += g_tick_ns;
        if (sim_clock_now_ns() >= next_stats) {
            print_stats(s, 0, start_ns);
            next_stats += (int64_t)(a->stats_s * 1e9f);
        }
    }
    print_stats(s, 0, start_ns);
    return r;
}

/* Returns the exit status: 0 when stopped by a signal or when the plant
   closed the step socket (its normal end of a run), 1 on an error. */
static int run(sim_t *s, const sim_args_t *a)
{
    int64_t start_ns = sim_clock_now_ns();
    /* The first STEP record gives the ADC something real to read before any tick. */
    sim_step_in_t rec;
    int r = 0;
    for (int waited = 0; r == 0 && !g_stop; waited += 10) {
        if (waited > FIRST_STEP_TIMEOUT_MS) {
            fprintf(stderr, "sim: no STEP record from the plant within %d ms\n", FIRST_STEP_TIMEOUT_MS);
            return 1;
        }
        struct pollfd p = {s->step.fd, POLLIN, 0};
        poll(&p, 1, 10);
        r = sim_step_poll(&s->step, &rec, !a->lockstep);
        service_link(s);
    }
    if (r < 0 || g_stop) return r == -2 ? 1 : 0;
    g_in = rec;
    if (!a->lockstep && a->rt_priority > 0) {
        /* Like the board's tick task at the highest priority: a busy machine then delays a tick
           by microseconds, not milliseconds. The sim needs ~4 us of CPU per tick. */
        struct sched_param sp = {.sched_priority = a->rt_priority};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            fprintf(stderr, "sim: SCHED_FIFO %d not permitted (%s): normal scheduling\n", a->rt_priority,
                    strerror(errno));
        else if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) /* no page fault inside a tick */
            fprintf(stderr, "sim: mlockall failed (%s)\n", strerror(errno));
    }
    g_t0_ns = sim_clock_now_ns();
    r = a->lockstep ? run_lockstep(s, a, start_ns) : run_realtime(s, a, start_ns);
    return r == -2 ? 1 : 0;
}

#endif

/* Everything before the first tick: arguments, key, core, ADC table, link, IMU samplers, port.
   Returns 0, or the exit status (2 bad input, 1 error). */
static int setup(sim_t *s, sim_args_t *a, int argc, char **argv)
{
    uint8_t key[LINK_KEY_MAX_BYTES];
    size_t key_len = 0;
    uint32_t session;

    if (parse_args(argc, argv, a) != 0) { usage(); return 2; }
    if (a->key_file != NULL && read_key(a->key_file, key, &key_len) != 0) return 2;
    g_lockstep = a->lockstep;
    g_tick_clock = a->wait_plant;
    g_tick_ns = (int64_t)((float)TICK_NS / a->speed);
    g_storage_path = a->storage_path;
    g_ticks_run = 0;

    if (mc_core_init(&s->core, NULL) != MC_CONFIG_OK) { fprintf(stderr, "sim: mc_core_init failed\n"); return 1; }
    if (a->storage_path != NULL) {
        adc_lut_status_t st = mc_core_load_adc_table_from_storage(&s->core);
        if (st != ADC_LUT_OK) {
            fprintf(stderr, "sim: ADC table in %s rejected (adc_lut status %d); nothing applied\n", a->storage_path,
                    (int)st);
            return 2;
        }
    }
    if (getrandom(&session, sizeof session, 0) != (ssize_t)sizeof session) session = (uint32_t)sim_clock_now_ns();
    if (mc_link_init(&s->link, &s->core, key_len ? key : NULL, key_len, session, a->unauthenticated != 0, port_write,
                     &s->port) != LINK_OK) {
        fprintf(stderr, "sim: link setup failed (key length %zu)\n", key_len);
        return 2;
    }
    s->pending_cfg = (link_rx_config_t){&s->link.auth, s->link.unauth_allowed};
    for (unsigned i = 0; i < SIM_IMUS; i++) {
        uint8_t kind = i == SIM_IMUS - 1 ? LINK_IMU_KIND_TILT : LINK_IMU_KIND_WIRE_DIRECTION;
        if (!imu_sampler_init(&s->imu[i], (uint8_t)i, kind, 10)) return 1;
    }
    s->imu_every = a->imu_hz > 0.0f ? (unsigned)(100.0f / a->imu_hz + 0.5f) : 0u;
    s->telemetry_every = a->telemetry_every;
    sim_jitter_init(&s->jitter);
    s->step.fd = -1;
    if (sim_port_open(&s->port, a->link_kind, a->link_port) != 0) return 1;
    if (a->unauthenticated) fprintf(stderr, "sim: WARNING: link accepts UNAUTHENTICATED commands (bench mode)\n");
    return 0;
}

#ifndef SIM_LIBRARY
int main(int argc, char **argv)
{
    static sim_t s; /* about 40 kB: static, not on the stack */
    sim_args_t a;

    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    signal(SIGPIPE, SIG_IGN);
    int rc = setup(&s, &a, argc, argv);
    if (rc != 0) return rc;
    printf("LINK %s %s\n", a.link_kind == SIM_PORT_PTY ? "PTY" : a.link_kind == SIM_PORT_TCP ? "TCP" : "FD", s.port.name);
    fflush(stdout);
    if (sim_step_connect(&s.step, a.step_path, 10000) != 0) return 1;
    rc = run(&s, &a);
    sim_step_close(&s.step);
    sim_port_close(&s.port);
    return rc;
}
#else
/* ---- the sim as a library: lock-step inside the plant's own process -----
   (hil/sim_process.py SimLibrary). The same firmware and link as the program; the step
   interface is a call instead of a socket round trip (two context switches a tick), and the
   host's frames are read when it lets the sim look (sim_lib_service) and before every tick,
   so what the firmware sees at each tick is what the program's lock-step gives it. One
   instance per loaded copy of the library (its state is static, as on the board). */
static sim_t g_lib;
static sim_args_t g_lib_args;
static int g_lib_open;

int sim_lib_open(int argc, char **argv);
const char *sim_lib_link_name(void);
void sim_lib_service(void);
int sim_lib_step(const uint8_t rec[SIM_STEP_BYTES], uint8_t outp[SIM_OUTP_BYTES]);
unsigned sim_lib_dropped_tx_bytes(void);
void sim_lib_close(void);

/* Arguments as the program's, less --step (lock-step only). Returns 0 or the program's exit status. */
int sim_lib_open(int argc, char **argv)
{
    if (g_lib_open) { fprintf(stderr, "sim: this copy of the library is already open\n"); return 1; }
    /* Every run starts from the same state, whatever an earlier run of this copy left behind
     * (setup() sets most of it, not all: the link's counters, the last outputs). */
    memset(&g_lib, 0, sizeof g_lib);
    memset(&g_lib_args, 0, sizeof g_lib_args);
    memset(&g_in, 0, sizeof g_in);
    memset(&g_out, 0, sizeof g_out);
    g_lockstep = g_tick_clock = 0;
    g_ticks_run = 0u;
    g_t0_ns = 0;
    g_tick_ns = TICK_NS;
    g_storage_path = NULL;
    signal(SIGPIPE, SIG_IGN); /* a host that left: the write fails, the process goes on */
    int rc = setup(&g_lib, &g_lib_args, argc, argv);
    if (rc == 0 && !g_lib_args.lockstep) {
        fprintf(stderr, "sim: the library runs lock-step only\n");
        rc = 2;
    }
    g_lib_open = rc == 0;
    return rc;
}

const char *sim_lib_link_name(void) { return g_lib.port.name; }

/* Serves the link if it has anything (or bytes to send), without waiting: wait_io's rule. */
void sim_lib_service(void)
{
    sim_t *s = &g_lib;
    int host_fd = s->port.kind == SIM_PORT_TCP || sim_port_connected(&s->port) ? s->port.fd : -1;
    struct pollfd p[3];
    nfds_t nfds = 0;
    if (host_fd >= 0) p[nfds++] = (struct pollfd){host_fd, (short)(POLLIN | (s->port.tx_len > 0 ? POLLOUT : 0)), 0};
    if (s->port.listen_fd >= 0) p[nfds++] = (struct pollfd){s->port.listen_fd, POLLIN, 0};
    if (s->port.pending_fd >= 0) p[nfds++] = (struct pollfd){s->port.pending_fd, POLLIN, 0};
    int link_ready = nfds == 0 || s->port.tx_len > 0;
    if (nfds > 0 && poll(p, nfds, 0) > 0)
        for (nfds_t i = 0; i < nfds; i++) link_ready |= p[i].revents != 0;
    if (link_ready) service_link(s);
    else if (s->port.kind == SIM_PORT_TCP) drop_idle_claims(s);
}

/* One lock-step tick on a STEP record; writes its OUTP record. Returns 0, or -1 on a malformed
   STEP record or an unopened library (nothing run). */
int sim_lib_step(const uint8_t rec[SIM_STEP_BYTES], uint8_t outp[SIM_OUTP_BYTES])
{
    sim_step_in_t in;
    if (!g_lib_open || sim_step_decode(rec, &in) != 0) return -1;
    sim_lib_service();
    g_in = in;
    if (run_tick(&g_lib) != 0) return -1;
    sim_outp_encode(&g_out, outp);
    return 0;
}

unsigned sim_lib_dropped_tx_bytes(void) { return g_lib.port.dropped_tx_bytes; }

void sim_lib_close(void)
{
    if (!g_lib_open) return;
    sim_port_close(&g_lib.port);
    g_lib_open = 0;
}
#endif
