/*
 * The sim's link port: the byte stream the board's UART would carry, exposed
 * on a pseudo-terminal (the default) or on a loopback TCP port. Non-blocking
 * both ways, so the control tick never waits on it.
 */
#ifndef SIM_PORT_H
#define SIM_PORT_H

#include <stddef.h>
#include <stdint.h>

/** Transmit buffer: about 0.7 s of 100 Hz telemetry, so a reader that pauses briefly loses nothing. */
#define SIM_PORT_TX_BYTES 65536u

/* FD: a connected stream socket the caller already holds (the library's host in the same
   process: one end of a socketpair, whose writes are readable at once, no kernel thread between). */
typedef enum { SIM_PORT_PTY, SIM_PORT_TCP, SIM_PORT_FD } sim_port_kind_t;

/** What sim_port_accept did with a waiting TCP client. */
typedef enum { SIM_ACCEPT_NONE, SIM_ACCEPT_HOST, SIM_ACCEPT_PENDING } sim_accept_t;

typedef struct {
    sim_port_kind_t kind;
    int fd;          /**< pty master, the current TCP host, or the given socket (-1 if none) */
    int listen_fd;   /**< TCP listening socket (-1 for a pty) */
    int pending_fd;  /**< TCP: a newer client that has not yet proved it holds the key (-1 if none) */
    int64_t host_since_ns;    /**< when the current TCP host connected (CLOCK_MONOTONIC) */
    int64_t pending_since_ns; /**< when the pending client connected */
    char name[128];  /**< slave path (/dev/pts/N), "127.0.0.1:PORT" or "fd:N" */
    uint32_t dropped_tx_bytes; /**< bytes not sent because no reader or a full buffer */
    int fd_heard;    /**< FD: the host has sent something; until then output is dropped, as for a
                          pty nobody opened (so a run's link traffic is the pty's, byte for byte) */
    uint8_t tx[SIM_PORT_TX_BYTES]; /**< bytes accepted but not yet taken by the kernel */
    size_t tx_len;
} sim_port_t;

/**
 * Parses a link address: "pty", "tcp:PORT" (PORT 0 picks a free one) or "fd:N" (a connected
 * socket, N 0..65535, returned in *port).
 * @return 0 and sets *kind and *port, or -1 on anything else
 */
int sim_port_parse(const char *addr, sim_port_kind_t *kind, uint16_t *port);

/**
 * Opens the port: a raw-mode pty (posix_openpt), or a TCP listener on
 * 127.0.0.1 only. @return 0, or -1 with a message on stderr
 */
int sim_port_open(sim_port_t *p, sim_port_kind_t kind, uint16_t port);

/**
 * Accepts a waiting TCP client. With no host it becomes the host at once;
 * otherwise it waits in the pending slot (a newer one replaces an older pending
 * client, never the host) until the caller promotes it (it sent an
 * authenticated frame) or drops it. No effect on a pty.
 */
sim_accept_t sim_port_accept(sim_port_t *p);

/** Makes the pending client the host; the old host is closed and its unsent bytes dropped. */
void sim_port_promote(sim_port_t *p);

/** Closes the pending client (if any). */
void sim_port_drop_pending(sim_port_t *p);

/** Closes the current host (if any; TCP only); a pending client then takes its place. */
void sim_port_drop_host(sim_port_t *p);

/** Reads up to cap bytes from the pending client without blocking: bytes read,
 * 0 if none, -1 when it went away (slot emptied). */
long sim_port_read_pending(sim_port_t *p, uint8_t *buf, size_t cap);

/** Sends one frame to the pending client, whole or not at all (never blocks;
 * a client that does not read loses it). */
void sim_port_write_pending(sim_port_t *p, const uint8_t *buf, size_t len);

/**
 * Reads up to cap bytes without blocking.
 * @return bytes read (0 if none), or -1 when the TCP host went away (a
 *         pending client, if any, becomes the host; else the port waits)
 */
long sim_port_read(sim_port_t *p, uint8_t *buf, size_t cap);

/**
 * Queues len bytes (one frame), whole or not at all: a frame that does not
 * fit the transmit buffer, or is written while no client is connected, is
 * dropped and counted in dropped_tx_bytes, as a UART with nobody listening
 * would lose it. Never blocks; sim_port_flush() sends.
 */
void sim_port_write(sim_port_t *p, const uint8_t *buf, size_t len);

/** Hands queued bytes to the kernel as far as it takes them; never blocks. */
void sim_port_flush(sim_port_t *p);

/** @return 1 if a client is connected (pty slave open / TCP client), else 0 */
int sim_port_connected(const sim_port_t *p);

/** Closes everything. */
void sim_port_close(sim_port_t *p);

#endif
