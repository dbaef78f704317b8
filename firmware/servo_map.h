/* Duty byte -> servo pulse width (us): the one mapping of the firmware.
 *
 * The same mapping as gpsnav.pwm.servo.ServoChannel() with its defaults (1100 / 1500 /
 * 1900 us, not reversed): byte 127 is trim exactly, bytes below 127 steer right (longer
 * pulse) up to byte 0 = max, bytes above steer left down to byte 255 = min. Python rounds
 * half to even (round()); so does this, so both agree on every byte
 * (tests/test_firmware.py checks all 256 on the host compiler and on the simulated chip).
 * Pure C, no AVR headers: the test builds it for the host too.
 */
#ifndef SERVO_MAP_H
#define SERVO_MAP_H

#include <stdint.h>

#define SERVO_MIN_US 1100u
#define SERVO_TRIM_US 1500u
#define SERVO_MAX_US 1900u
#define NEUTRAL_BYTE 127u

/* num / den rounded to the nearest integer, halves to even (as Python's round()). */
static inline uint16_t div_round_half_even(uint32_t num, uint32_t den)
{
	uint32_t q = num / den, r = num % den;
	if (2u * r > den || (2u * r == den && (q & 1u)))
		q++;
	return (uint16_t)q;
}

/* Pulse width (us) for a duty byte. */
static inline uint16_t byte_to_us(uint8_t duty)
{
	if (duty <= NEUTRAL_BYTE)
		return SERVO_TRIM_US + div_round_half_even(
			(uint32_t)(NEUTRAL_BYTE - duty) * (SERVO_MAX_US - SERVO_TRIM_US), NEUTRAL_BYTE);
	return SERVO_TRIM_US - div_round_half_even(
		(uint32_t)(duty - NEUTRAL_BYTE) * (SERVO_TRIM_US - SERVO_MIN_US), 255u - NEUTRAL_BYTE);
}

#endif
