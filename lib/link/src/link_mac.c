/* HMAC-SHA-256 (RFC 2104) on mbedTLS's heap-free SHA-256; see link_mac.h. */
#include "link_mac.h"

#include <string.h>
#include "mbedtls/version.h"

/* mbedTLS 3 renamed the *_ret functions (2.x keeps both; the ESP32 cores ship either). */
#if MBEDTLS_VERSION_MAJOR >= 3
#define SHA_START(c) mbedtls_sha256_starts((c), 0)
#define SHA_UPDATE(c, d, n) mbedtls_sha256_update((c), (d), (n))
#define SHA_FINISH(c, o) mbedtls_sha256_finish((c), (o))
#else
#define SHA_START(c) mbedtls_sha256_starts_ret((c), 0)
#define SHA_UPDATE(c, d, n) mbedtls_sha256_update_ret((c), (d), (n))
#define SHA_FINISH(c, o) mbedtls_sha256_finish_ret((c), (o))
#endif

#define BLOCK 64u

static void pad_key(const link_auth_t *auth, uint8_t xor_byte, uint8_t out[BLOCK])
{
    for (unsigned i = 0; i < BLOCK; i++) out[i] = (uint8_t)(auth->key_block[i] ^ xor_byte);
}

void link_mac_start(link_mac_t *m, const link_auth_t *auth)
{
    uint8_t block[BLOCK];
    uint8_t session[4];
    m->auth = auth;
    pad_key(auth, 0x36u, block);
    session[0] = (uint8_t)auth->session;
    session[1] = (uint8_t)(auth->session >> 8);
    session[2] = (uint8_t)(auth->session >> 16);
    session[3] = (uint8_t)(auth->session >> 24);
    mbedtls_sha256_init(&m->sha);
    (void)SHA_START(&m->sha);
    (void)SHA_UPDATE(&m->sha, block, BLOCK);
    (void)SHA_UPDATE(&m->sha, session, sizeof session);
    memset(block, 0, sizeof block);
}

void link_mac_update(link_mac_t *m, const uint8_t *data, size_t len)
{
    (void)SHA_UPDATE(&m->sha, data, len);
}

void link_mac_finish(link_mac_t *m, uint8_t tag[LINK_TAG_BYTES])
{
    uint8_t inner[32];
    uint8_t outer[32];
    uint8_t block[BLOCK];
    (void)SHA_FINISH(&m->sha, inner);
    pad_key(m->auth, 0x5cu, block);
    (void)SHA_START(&m->sha);
    (void)SHA_UPDATE(&m->sha, block, BLOCK);
    (void)SHA_UPDATE(&m->sha, inner, sizeof inner);
    (void)SHA_FINISH(&m->sha, outer);
    mbedtls_sha256_free(&m->sha);
    memcpy(tag, outer, LINK_TAG_BYTES);
    memset(block, 0, sizeof block);
}

void link_mac_compute(const link_auth_t *auth, const uint8_t *data, size_t len, uint8_t tag[LINK_TAG_BYTES])
{
    link_mac_t m;
    link_mac_start(&m, auth);
    link_mac_update(&m, data, len);
    link_mac_finish(&m, tag);
}

int link_mac_equal(const uint8_t a[LINK_TAG_BYTES], const uint8_t b[LINK_TAG_BYTES])
{
    uint8_t diff = 0;
    for (unsigned i = 0; i < LINK_TAG_BYTES; i++) diff |= (uint8_t)(a[i] ^ b[i]);
    return diff == 0;
}
