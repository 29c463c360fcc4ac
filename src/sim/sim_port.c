/* The sim's link port: pty or loopback TCP (see sim_port.h). */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 700
#include "sim_port.h"
#include "sim_clock.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

static void set_nonblock(int fd) { fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK); }

int sim_port_parse(const char *addr, sim_port_kind_t *kind, uint16_t *port)
{
    if (strcmp(addr, "pty") == 0) {
        *kind = SIM_PORT_PTY;
        *port = 0;
        return 0;
    }
    int tcp = strncmp(addr, "tcp:", 4) == 0, fd = strncmp(addr, "fd:", 3) == 0;
    const char *num = addr + (tcp ? 4 : 3);
    if ((tcp || fd) && *num != '\0') {
        char *end = NULL;
        long v = strtol(num, &end, 10);
        if (*end != '\0' || v < 0 || v > 65535) return -1;
        *kind = tcp ? SIM_PORT_TCP : SIM_PORT_FD;
        *port = (uint16_t)v;
        return 0;
    }
    return -1;
}

static int open_pty(sim_port_t *p)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0) {
        perror("sim: posix_openpt");
        return -1;
    }
    const char *slave = ptsname(m);
    if (slave == NULL || strlen(slave) >= sizeof p->name) {
        perror("sim: ptsname");
        close(m);
        return -1;
    }
    /* Raw mode on the slave side before any client opens it: no echo of our
       own telemetry back to us, no line editing, 8 bits clean. The settings
       stay with the pty between clients. */
    int s = open(slave, O_RDWR | O_NOCTTY);
    struct termios t;
    if (s < 0 || tcgetattr(s, &t) != 0) {
        perror("sim: pty slave");
        close(m);
        return -1;
    }
    cfmakeraw(&t);
    tcsetattr(s, TCSANOW, &t);
    close(s);
    set_nonblock(m);
    strcpy(p->name, slave);
    p->fd = m;
    return 0;
}

static int open_tcp(sim_port_t *p, uint16_t port)
{
    int l = socket(AF_INET, SOCK_STREAM, 0);
    int one = 1;
    struct sockaddr_in a;
    socklen_t alen = sizeof a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK); /* loopback only: never on a real network */
    if (l < 0 || setsockopt(l, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0 ||
        bind(l, (struct sockaddr *)&a, sizeof a) != 0 || listen(l, 1) != 0 ||
        getsockname(l, (struct sockaddr *)&a, &alen) != 0) {
        fprintf(stderr, "sim: cannot listen on 127.0.0.1:%u: %s\n", (unsigned)port, strerror(errno));
        if (l >= 0) close(l);
        return -1;
    }
    set_nonblock(l);
    p->listen_fd = l;
    snprintf(p->name, sizeof p->name, "127.0.0.1:%u", (unsigned)ntohs(a.sin_port));
    return 0;
}

int sim_port_open(sim_port_t *p, sim_port_kind_t kind, uint16_t port)
{
    memset(p, 0, sizeof *p);
    p->kind = kind;
    p->fd = -1;
    p->listen_fd = -1;
    p->pending_fd = -1;
    if (kind == SIM_PORT_FD) {
        set_nonblock(port);
        p->fd = port;
        snprintf(p->name, sizeof p->name, "fd:%u", (unsigned)port);
        return 0;
    }
    return kind == SIM_PORT_PTY ? open_pty(p) : open_tcp(p, port);
}

sim_accept_t sim_port_accept(sim_port_t *p)
{
    if (p->kind != SIM_PORT_TCP) return SIM_ACCEPT_NONE;
    int c = accept(p->listen_fd, NULL, NULL);
    if (c < 0) return SIM_ACCEPT_NONE;
    int one = 1;
    setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    set_nonblock(c);
    if (p->fd < 0) {
        p->fd = c;
        p->host_since_ns = sim_clock_now_ns();
        p->tx_len = 0;
        return SIM_ACCEPT_HOST;
    }
    /* Anyone who can connect must not be able to drop the host: the newcomer waits. */
    if (p->pending_fd >= 0) close(p->pending_fd);
    p->pending_fd = c;
    p->pending_since_ns = sim_clock_now_ns();
    return SIM_ACCEPT_PENDING;
}

void sim_port_promote(sim_port_t *p)
{
    if (p->pending_fd < 0) return;
    if (p->fd >= 0) close(p->fd);
    p->fd = p->pending_fd;
    p->host_since_ns = p->pending_since_ns;
    p->pending_fd = -1;
    p->tx_len = 0;
}

void sim_port_drop_pending(sim_port_t *p)
{
    if (p->pending_fd >= 0) close(p->pending_fd);
    p->pending_fd = -1;
}

long sim_port_read_pending(sim_port_t *p, uint8_t *buf, size_t cap)
{
    if (p->pending_fd < 0) return 0;
    ssize_t n = read(p->pending_fd, buf, cap);
    if (n > 0) return (long)n;
    if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        sim_port_drop_pending(p);
        return -1;
    }
    return 0;
}

void sim_port_write_pending(sim_port_t *p, const uint8_t *buf, size_t len)
{
    if (p->pending_fd < 0) return;
    ssize_t n = send(p->pending_fd, buf, len, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n >= 0 && (size_t)n != len) sim_port_drop_pending(p); /* half a frame: it cannot resync cleanly */
}

int sim_port_connected(const sim_port_t *p)
{
    if (p->fd < 0) return 0;
    if (p->kind == SIM_PORT_FD) return p->fd_heard;
    if (p->kind == SIM_PORT_TCP) return 1;
    /* A pty master reports POLLHUP while no process has the slave open. */
    struct pollfd q = {p->fd, POLLOUT, 0};
    return poll(&q, 1, 0) >= 0 && (q.revents & POLLHUP) == 0;
}

void sim_port_drop_host(sim_port_t *p)
{
    if (p->kind != SIM_PORT_PTY && p->fd >= 0) {
        close(p->fd);
        p->fd = -1;
        if (p->kind == SIM_PORT_TCP) sim_port_promote(p); /* the pending client, if any, is the host now */
    }
    p->tx_len = 0;
}

long sim_port_read(sim_port_t *p, uint8_t *buf, size_t cap)
{
    if (p->fd < 0) return 0;
    ssize_t n = read(p->fd, buf, cap);
    if (n > 0) {
        p->fd_heard = 1;
        return (long)n;
    }
    if (n == 0 && p->kind != SIM_PORT_PTY) {
        sim_port_drop_host(p);
        return -1;
    }
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        if (p->kind != SIM_PORT_PTY) {
            sim_port_drop_host(p);
            return -1;
        }
        return 0; /* pty: EIO while no client has the slave open */
    }
    return 0;
}

void sim_port_flush(sim_port_t *p)
{
    if (p->tx_len == 0) return;
    if (!sim_port_connected(p)) { /* the client left: what it did not read is lost, as on a UART */
        p->dropped_tx_bytes += (uint32_t)p->tx_len;
        p->tx_len = 0;
        return;
    }
    ssize_t n = write(p->fd, p->tx, p->tx_len);
    if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) sim_port_drop_host(p);
        return;
    }
    memmove(p->tx, p->tx + n, p->tx_len - (size_t)n);
    p->tx_len -= (size_t)n;
}

void sim_port_write(sim_port_t *p, const uint8_t *buf, size_t len)
{
    if (!sim_port_connected(p) || len > sizeof p->tx - p->tx_len) {
        p->dropped_tx_bytes += (uint32_t)len;
        return;
    }
    memcpy(p->tx + p->tx_len, buf, len);
    p->tx_len += len;
}

void sim_port_close(sim_port_t *p)
{
    sim_port_drop_pending(p);
    if (p->fd >= 0) close(p->fd);
    if (p->listen_fd >= 0) close(p->listen_fd);
    p->fd = p->listen_fd = -1;
}
