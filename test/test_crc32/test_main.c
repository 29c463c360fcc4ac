/*
 * Unity tests of lib/crc32, in all three table configurations: the host build
 * of the library (slicing-by-4) and the same source built with the 1 KiB byte
 * table (crc32_byte.c) and with the 64-byte nibble table (crc32_nibble.c, the
 * Cortex-M4F/ESP32 default).
 */
#include <string.h>

#include "crc32.h"
#include "unity.h"

/* The other builds of the same source (crc32_byte.c, crc32_nibble.c). */
uint32_t crc32_ieee_byte(const uint8_t *data, size_t n);
uint32_t crc32_ieee_update_byte(uint32_t crc, const uint8_t *data, size_t n);
uint32_t crc32_ieee_nibble(const uint8_t *data, size_t n);
uint32_t crc32_ieee_update_nibble(uint32_t crc, const uint8_t *data, size_t n);
/* The u32 table entries each build compiled (crc32_rows.h; crc32_slice4.c is the host default's). */
extern const unsigned crc32_entries_slice4, crc32_entries_byte, crc32_entries_nibble;

void setUp(void) {}
void tearDown(void) {}

typedef uint32_t (*oneshot_fn)(const uint8_t *, size_t);
typedef uint32_t (*update_fn)(uint32_t, const uint8_t *, size_t);

#define BUILDS 3u
static const oneshot_fn oneshot[BUILDS] = {crc32_ieee, crc32_ieee_byte, crc32_ieee_nibble};
static const update_fn update[BUILDS] = {crc32_ieee_update, crc32_ieee_update_byte, crc32_ieee_update_nibble};

static uint32_t crc32_bitwise(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    }
    return c ^ 0xFFFFFFFFu;
}

/* Invariant: every build gives zlib.crc32's known answers (values computed
 * with Python's zlib.crc32), so the link frame check and the ADC flash image
 * check agree with the Python side. A wrong polynomial, init, xorout or
 * reflection fails here. */
static void test_known_answers_match_zlib(void)
{
    static const char fox[] = "The quick brown fox jumps over the lazy dog";
    uint8_t seq[256], zeros[1000], ff[7];
    for (unsigned i = 0; i < 256u; i++) seq[i] = (uint8_t)i;
    memset(zeros, 0, sizeof zeros);
    memset(ff, 0xFF, sizeof ff);
    for (unsigned b = 0; b < BUILDS; b++) {
        TEST_ASSERT_EQUAL_HEX32(0x00000000u, oneshot[b](NULL, 0));
        TEST_ASSERT_EQUAL_HEX32(0xE8B7BE43u, oneshot[b]((const uint8_t *)"a", 1));
        TEST_ASSERT_EQUAL_HEX32(0xCBF43926u, oneshot[b]((const uint8_t *)"123456789", 9));
        TEST_ASSERT_EQUAL_HEX32(0x414FA339u, oneshot[b]((const uint8_t *)fox, sizeof fox - 1u));
        TEST_ASSERT_EQUAL_HEX32(0x29058C73u, oneshot[b](seq, sizeof seq));
        TEST_ASSERT_EQUAL_HEX32(0x060B1780u, oneshot[b](zeros, sizeof zeros));
        TEST_ASSERT_EQUAL_HEX32(0xFF41D9EDu, oneshot[b](ff, sizeof ff));
    }
}

/* Invariant: every table entry is right. Each byte value at each position of
 * a 4-byte slice, with every tail length after it, equals the bit-by-bit
 * definition in every build (so all 4 x 256 slicing entries, the byte table
 * and the nibble table are exercised). */
static void test_every_table_entry_matches_bitwise_definition(void)
{
    uint8_t buf[11];
    for (unsigned v = 0; v < 256u; v++) {
        for (unsigned pos = 0; pos < sizeof buf; pos++) {
            memset(buf, 0x5A, sizeof buf);
            buf[pos] = (uint8_t)v;
            for (size_t n = pos + 1u; n <= sizeof buf; n++) {
                uint32_t want = crc32_bitwise(buf, n);
                for (unsigned b = 0; b < BUILDS; b++) TEST_ASSERT_EQUAL_HEX32(want, oneshot[b](buf, n));
            }
        }
    }
}

/* Invariant: incremental == one-shot. Splitting a buffer at any point (also
 * into empty pieces, and into three pieces at unaligned offsets) and
 * continuing the CRC gives the one-shot CRC, as zlib.crc32(b, zlib.crc32(a)). */
static void test_incremental_equals_one_shot(void)
{
    uint8_t buf[97];
    for (unsigned i = 0; i < sizeof buf; i++) buf[i] = (uint8_t)(i * 151u + 7u);
    for (unsigned b = 0; b < BUILDS; b++) {
        uint32_t whole = oneshot[b](buf, sizeof buf);
        TEST_ASSERT_EQUAL_HEX32(crc32_bitwise(buf, sizeof buf), whole);
        for (size_t cut = 0; cut <= sizeof buf; cut++) {
            uint32_t c = update[b](0u, buf, cut);
            TEST_ASSERT_EQUAL_HEX32(whole, update[b](c, buf + cut, sizeof buf - cut));
        }
        for (size_t a = 0; a < 9u; a++) {
            for (size_t m = a; m < a + 13u; m++) {
                uint32_t c = update[b](update[b](update[b](0u, buf, a), buf + a, m - a), buf + m, sizeof buf - m);
                TEST_ASSERT_EQUAL_HEX32(whole, c);
            }
        }
        TEST_ASSERT_EQUAL_HEX32(whole, update[b](whole, NULL, 0)); /* an empty piece changes nothing */
    }
}

/* Invariant: the check detects what it must: every single-bit error in a
 * 64-byte buffer changes the CRC (CRC-32 detects all 1-bit errors). */
static void test_single_bit_errors_detected(void)
{
    uint8_t buf[64];
    for (unsigned i = 0; i < sizeof buf; i++) buf[i] = (uint8_t)(i ^ 0xA5u);
    uint32_t good = crc32_ieee(buf, sizeof buf);
    for (unsigned bit = 0; bit < 8u * sizeof buf; bit++) {
        buf[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        for (unsigned b = 0; b < BUILDS; b++) TEST_ASSERT_NOT_EQUAL(good, oneshot[b](buf, sizeof buf));
        buf[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
    }
}

/* Invariant: each build compiles the table it is named for, and the library's default is
 * crc32.h's: the nibble table on the Cortex-M and the ESP32, slicing-by-4 elsewhere. All three give the same CRC, so only this sees a build that
 * silently takes another table: the nibble table's 64 bytes are why the embedded default
 * fits its flash, and a byte build carrying 4 KiB (or 1 KiB that nothing reads) would not. */
static void test_each_build_compiles_its_own_table(void)
{
#if defined(__arm__) || defined(__XTENSA__)
    TEST_ASSERT_EQUAL_INT(CRC32_TABLE_NIBBLE, CRC32_TABLE);
#else
    TEST_ASSERT_EQUAL_INT(CRC32_TABLE_SLICE4, CRC32_TABLE);
#endif
    TEST_ASSERT_EQUAL_UINT(1024u, crc32_entries_slice4);
    TEST_ASSERT_EQUAL_UINT(256u, crc32_entries_byte);
    TEST_ASSERT_EQUAL_UINT(16u, crc32_entries_nibble);
    /* crc32.h: each choice's value is its table's entries */
    TEST_ASSERT_EQUAL_UINT(CRC32_TABLE_SLICE4, crc32_entries_slice4);
    TEST_ASSERT_EQUAL_UINT(CRC32_TABLE_BYTE, crc32_entries_byte);
    TEST_ASSERT_EQUAL_UINT(CRC32_TABLE_NIBBLE, crc32_entries_nibble);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_known_answers_match_zlib);
    RUN_TEST(test_every_table_entry_matches_bitwise_definition);
    RUN_TEST(test_incremental_equals_one_shot);
    RUN_TEST(test_single_bit_errors_detected);
    RUN_TEST(test_each_build_compiles_its_own_table);
    UNITY_END();
    return 0;
}
