/*
 * CRC-32 (IEEE 802.3): reflected polynomial 0xEDB88320, init and xorout
 * 0xFFFFFFFF; the same function as Python's zlib.crc32 and binascii.crc32.
 * Check value: crc32_ieee("123456789", 9) = 0xCBF43926.
 *
 * The one CRC-32 of lib/: the link protocol's frame check (lib/link) and the
 * ADC table's flash image check (lib/adc_lut) both use it.
 *
 * Table choice (compile time, const tables live in flash):
 *   CRC32_TABLE_SLICE4 1  slicing-by-4, 4 KiB of tables, four independent
 *                         look-ups per 4 bytes (host default);
 *   CRC32_TABLE_SLICE4 0  one 1 KiB byte table, one look-up per byte
 *                         (default when __arm__ or __XTENSA__ is defined:
 *                         flash is scarce there and frames are short).
 * Define CRC32_TABLE_SLICE4 to 0 or 1 on the command line to override.
 * Both give identical results (test_crc32 checks both builds). Sizes and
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

#ifndef CRC32_TABLE_SLICE4
#if defined(__arm__) || defined(__XTENSA__)
#define CRC32_TABLE_SLICE4 0
#else
#define CRC32_TABLE_SLICE4 1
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
