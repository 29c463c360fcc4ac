/*
 * lib/crc32 built a second time, in the embedded configuration (one 1 KiB
 * byte table), under other names, so test_main.c can check both table
 * choices in one host binary. The library's own build (slicing-by-4 on the
 * host) is linked as usual.
 */
#define CRC32_TABLE_SLICE4 0
#define crc32_ieee crc32_ieee_bytewise
#define crc32_ieee_update crc32_ieee_update_bytewise
#include "../../lib/crc32/src/crc32.c"
