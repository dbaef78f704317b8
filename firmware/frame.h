/* The serial frame from the navigator (gpsnav.pwm.frame is the Python side).
 *
 * Three bytes per update; only the first has its top bit set, so a receiver that lost or
 * got a corrupted byte finds the start of the next frame by itself:
 *
 *   byte 0  1 0 0 0 T T T V   T = type (0 steer, 1 release), V = bit 7 of the value
 *   byte 1  0 v v v v v v v   the value's bits 6..0 (steer: the duty byte)
 *   byte 2  0 c c c c c c c   CRC-7 (x^7 + x^3 + 1, as MMC/SD cards) of bytes 0 and 1
 *
 * CRC-7 over these 16 bits detects every 1- and 2-bit error and every burst up to 7 bits.
 * Pure C, no AVR headers.
 */
#ifndef FRAME_H
#define FRAME_H

#include <stdint.h>

#define FRAME_BYTES 3u
#define FRAME_START 0x80u
#define FRAME_TYPE_STEER 0u
#define FRAME_TYPE_RELEASE 1u

static inline uint8_t crc7(uint8_t b0, uint8_t b1)
{
	uint8_t crc = 0;
	uint16_t data = ((uint16_t)b0 << 8) | b1;
	for (int8_t i = 15; i >= 0; i--) {
		uint8_t bit = (data >> i) & 1u;
		uint8_t top = (crc >> 6) & 1u;
		crc = (uint8_t)((crc << 1) & 0x7Fu);
		if (bit ^ top)
			crc ^= 0x09u;
	}
	return crc;
}

#endif
