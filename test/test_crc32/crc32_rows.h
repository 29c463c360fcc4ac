/* After an #include of crc32.c: `const unsigned NAME`, the u32 table entries
 * that build compiled (CRC32_TABLE's own unit: 16 nibble, 256 byte, 1024 slice4). */
#ifdef CRC32_ROWS
#define CRC32_ENTRIES_COMPILED(name) const unsigned name = (unsigned)(sizeof crc32_table / sizeof(uint32_t));
#else
#define CRC32_ENTRIES_COMPILED(name) const unsigned name = (unsigned)(sizeof crc32_nibble / sizeof(uint32_t));
#endif
