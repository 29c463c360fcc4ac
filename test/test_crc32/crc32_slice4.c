/*
 * lib/crc32 built once more with CRC32_TABLE_SLICE4 (the host default, which
 * the library's own build uses), under other names, only so test_main.c can
 * see which table this build compiled (crc32_entries_slice4).
 */
#define CRC32_TABLE CRC32_TABLE_SLICE4
#define crc32_ieee crc32_ieee_slice4
#define crc32_ieee_update crc32_ieee_update_slice4
#include "../../lib/crc32/src/crc32.c"
#include "crc32_rows.h"
CRC32_ENTRIES_COMPILED(crc32_entries_slice4)
