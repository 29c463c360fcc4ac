/*
 * HMAC-SHA-256 over the mbedTLS SHA-256 primitive, for lib/link only.
 *
 * Why not mbedtls/md.h: mbedtls_md_setup() allocates its contexts on the heap,
 * and lib/ has no heap. mbedtls_sha256_context is a plain struct, so the RFC 2104
 * construction (inner hash over key^ipad, outer over key^opad) runs on it here,
 * in caller-owned memory. This is the only file that includes mbedTLS.
 */
#ifndef LINK_MAC_H
#define LINK_MAC_H

#include <stddef.h>
#include <stdint.h>
#include "mbedtls/sha256.h"
#include "link.h"

typedef struct {
    mbedtls_sha256_context sha;   /* inner hash while running */
    const link_auth_t *auth;
} link_mac_t;

/* Starts a tag: inner hash over (key ^ ipad) and the session id (u32 LE). */
void link_mac_start(link_mac_t *m, const link_auth_t *auth);
/* Adds len bytes of the frame. */
void link_mac_update(link_mac_t *m, const uint8_t *data, size_t len);
/* Finishes: writes the first LINK_TAG_BYTES of HMAC-SHA-256 into tag. */
void link_mac_finish(link_mac_t *m, uint8_t tag[LINK_TAG_BYTES]);
/* Tag of one contiguous buffer (start, update, finish). */
void link_mac_compute(const link_auth_t *auth, const uint8_t *data, size_t len, uint8_t tag[LINK_TAG_BYTES]);
/* Constant-time comparison of two tags: 1 if equal. */
int link_mac_equal(const uint8_t a[LINK_TAG_BYTES], const uint8_t b[LINK_TAG_BYTES]);

#endif /* LINK_MAC_H */
