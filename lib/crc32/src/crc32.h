/*
 * CRC-32 (IEEE 802.3): reflected polynomial 0xEDB88320, init and xorout
 * 0xFFFFFFFF; the same function as Python's zlib.crc32 and binascii.crc32.
 * Check value: crc32_ieee("123456789", 9) = 0xCBF43926.
 *
 * The one CRC-32 of lib/: the link protocol's frame check (lib/link) and the
 * ADC table's flash image check (lib/adc_lut) both use it.
 *
 * Table choice (compile time, CRC32_TABLE; const tables live in flash):
 *   CRC32_TABLE_SLICE4  slicing-by-4, 4 KiB of tables, four independent
 *                       look-ups per 4 bytes (host default);
 *   CRC32_TABLE_BYTE    one 1 KiB byte table, one look-up per byte;
 *   CRC32_TABLE_NIBBLE  one 64-byte table, two look-ups per byte (default
 *                       when __arm__ or __XTENSA__ is defined: flash is
 *                       scarce there, and a 2 kB frame a second costs
 *                       microseconds whichever table).
 * Define CRC32_TABLE to one of them on the command line to override. All
 * give identical results (test_crc32 checks all three builds). Sizes and
 * speeds: docs/lib-crc32.md.
 *
 * No state, no heap, reentrant; safe in interrupt context (time is
 * proportional to n).
 */
#ifndef CRC32_H
#define CRC32_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CRC32_TABLE_NIBBLE 16
#define CRC32_TABLE_BYTE   256
#define CRC32_TABLE_SLICE4 1024 /* values: table entries (u32) */
#ifndef CRC32_TABLE
#if defined(__arm__) || defined(__XTENSA__)
#define CRC32_TABLE CRC32_TABLE_NIBBLE
#else
#define CRC32_TABLE CRC32_TABLE_SLICE4
#endif
#endif

/* CRC-32 of n bytes at data (data may be NULL only when n is 0). */
uint32_t crc32_ieee(const uint8_t *data, size_t n);

/* Continues a CRC: crc is the CRC-32 of the bytes before data (0 for none),
 * the result is the CRC-32 of those bytes followed by data[0..n). So
 * crc32_ieee_update(crc32_ieee(a, na), b, nb) == CRC of a then b, exactly as
 * zlib.crc32(b, zlib.crc32(a)). */
uint32_t crc32_ieee_update(uint32_t crc, const uint8_t *data, size_t n);

#ifdef __cplusplus
}
#endif
#endif /* CRC32_H */
