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

typedef enum { SIM_PORT_PTY, SIM_PORT_TCP } sim_port_kind_t;

typedef struct {
    sim_port_kind_t kind;
    int fd;          /**< pty master, or the connected TCP client (-1 if none) */
    int listen_fd;   /**< TCP listening socket (-1 for a pty) */
    char name[128];  /**< slave path (/dev/pts/N) or "127.0.0.1:PORT" */
    uint32_t dropped_tx_bytes; /**< bytes not sent because no reader or a full buffer */
    uint8_t tx[SIM_PORT_TX_BYTES]; /**< bytes accepted but not yet taken by the kernel */
    size_t tx_len;
} sim_port_t;

/**
 * Parses a link address: "pty" or "tcp:PORT" (PORT 0 picks a free one).
 * @return 0 and sets *kind and *port, or -1 on anything else
 */
int sim_port_parse(const char *addr, sim_port_kind_t *kind, uint16_t *port);

/**
 * Opens the port: a raw-mode pty (posix_openpt), or a TCP listener on
 * 127.0.0.1 only. @return 0, or -1 with a message on stderr
 */
int sim_port_open(sim_port_t *p, sim_port_kind_t kind, uint16_t port);

/**
 * Accepts a waiting TCP client (replacing the current one: one client, like
 * the WiFi bridge). No effect on a pty. Call when listen_fd is readable.
 */
void sim_port_accept(sim_port_t *p);

/**
 * Reads up to cap bytes without blocking.
 * @return bytes read (0 if none), or -1 when a TCP client went away (the
 *         port then waits for the next one)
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
