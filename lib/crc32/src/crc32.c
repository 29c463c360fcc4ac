/* CRC-32 (IEEE 802.3); see crc32.h. */
#include "crc32.h"
#include "crc32_tables.h" /* the entries, generated from the polynomial */

#if CRC32_TABLE == CRC32_TABLE_NIBBLE
/* CRC of each 4-bit value: two look-ups per byte, low nibble first. */
static const uint32_t crc32_nibble[16] = {CRC32_NIBBLE_ENTRIES};

uint32_t crc32_ieee_update(uint32_t crc, const uint8_t *p, size_t n)
{
    uint32_t c = crc ^ 0xFFFFFFFFu;
    for (; n > 0u; p++, n--) {
        c ^= *p;
        c = crc32_nibble[c & 0xFu] ^ (c >> 4);
        c = crc32_nibble[c & 0xFu] ^ (c >> 4);
    }
    return c ^ 0xFFFFFFFFu;
}

#elif CRC32_TABLE == CRC32_TABLE_BYTE || CRC32_TABLE == CRC32_TABLE_SLICE4
/* [0] is the byte table of the reflected polynomial; for slicing-by-4,
 * [k][i] = ([k-1][i] >> 8) ^ [0][[k-1][i] & 0xFF] (tools/gen_crc32_tables.py).
 * test_crc32 checks every entry against the bit-by-bit definition. */
#define CRC32_ROWS (CRC32_TABLE / 256)
static const uint32_t crc32_table[CRC32_ROWS][256] = {
    {CRC32_ROW0_ENTRIES},
#if CRC32_ROWS == 4
    {CRC32_ROW1_ENTRIES},
    {CRC32_ROW2_ENTRIES},
    {CRC32_ROW3_ENTRIES},
#endif
};

uint32_t crc32_ieee_update(uint32_t crc, const uint8_t *p, size_t n)
{
    uint32_t c = crc ^ 0xFFFFFFFFu;
#if CRC32_ROWS == 4
    for (; n >= 4u; p += 4, n -= 4u) {
        c ^= (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
        c = crc32_table[3][c & 0xFFu] ^ crc32_table[2][(c >> 8) & 0xFFu] ^ crc32_table[1][(c >> 16) & 0xFFu] ^
            crc32_table[0][c >> 24];
    }
#endif
    for (; n > 0u; p++, n--) c = crc32_table[0][(c ^ *p) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

#else
#error "CRC32_TABLE must be CRC32_TABLE_NIBBLE, CRC32_TABLE_BYTE or CRC32_TABLE_SLICE4"
#endif

uint32_t crc32_ieee(const uint8_t *data, size_t n) { return crc32_ieee_update(0u, data, n); }
