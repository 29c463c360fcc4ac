/*
 * lib/crc32 built once more with CRC32_TABLE_BYTE, under other names
 * (crc32_ieee_byte, crc32_ieee_update_byte), so test_main.c can check every
 * table choice in one host binary. The library's own host build
 * (slicing-by-4) is linked as usual.
 */
#define CRC32_TABLE CRC32_TABLE_BYTE
#define crc32_ieee crc32_ieee_byte
#define crc32_ieee_update crc32_ieee_update_byte
#include "../../lib/crc32/src/crc32.c"
#include "crc32_rows.h"
CRC32_ENTRIES_COMPILED(crc32_entries_byte)
