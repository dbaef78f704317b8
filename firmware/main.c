/* gpsnav servo controller: the paper's controlling microcontroller on an ATmega328P.
 *
 * Arduino Uno / Nano at 16 MHz. Pins:
 *   RX  (PD0, D0)   duty frames from the navigator, 57600 8N1 (frame.h)
 *   OC1B (PB2, D10) servo pulse, 50 Hz
 *   ICP1 (PB0, D8)  the pilot's receiver channel (input capture)
 *
 * What drives the servo, in this order, once per 20 ms frame:
 *   1. the pilot's pulse when it is longer than 1.5 ms (the paper's manual override);
 *   2. the navigator's last duty byte, while a valid steer frame came in the last 0.5 s;
 *   3. neutral (trim) for the next 0.5 s after that: the navigator fell silent;
 *   4. the pilot's pulse (neutral when there is none): released, after a release frame or
 *      1 s without a valid frame. Never a frozen deflection.
 *
 * Timing. The paper's PIC runs at 10 MHz; its timer ticks at the instruction clock F/4 =
 * 2.5 MHz, divided by the prescaler 256 = 102.4 us per count, so 20 ms is 195.3 counts
 * and the 8-bit timer is reloaded with 256 - 195 = 61 (gpsnav.pwm.pic_timer_reload); a
 * 1.5 ms pulse is 1.5 ms x 2.5 MHz = 3750 instruction cycles (pulse_width_counts).
 * The AVR executes one instruction per clock (no /4): Timer1 is 16 bits with prescaler 8,
 * 16 MHz / 8 = 2 MHz = 0.5 us per count, so 20 ms is 40000 counts: the hardware counts
 * 0..39999 (fast PWM, TOP = OCR1A, mode 15) and needs no reload from software, and 1.5 ms
 * is 3000 counts (the paper's 3750). Prescaler 256 would give 16 us counts (1250 for
 * 20 ms), coarser than one duty step (3.1 us). The pulse itself is the hardware's: OC1B
 * goes high at BOTTOM and low when TCNT1 reaches OCR1B, so interrupts cannot jitter it.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "frame.h"
#include "servo_map.h"

#ifndef BAUD
#define BAUD 57600
#endif
#include <util/setbaud.h>

#define TICKS_PER_US 2u                       /* 16 MHz / prescaler 8 */
#define FRAME_TICKS 40000u                    /* 20 ms */
#define MANUAL_THRESHOLD_TICKS (1500u * TICKS_PER_US)
#define PILOT_MIN_TICKS (800u * TICKS_PER_US) /* outside 800..2200 us: no signal */
#define PILOT_MAX_TICKS (2200u * TICKS_PER_US)
#define PILOT_STALE_FRAMES 3u                 /* no pilot pulse for 60 ms: no pilot */
#define HOLD_FRAMES 25u                       /* 0.5 s without a valid frame: neutral */
#define RELEASE_FRAMES 50u                    /* 1 s: released to the pilot */
#define LINK_RELEASED 255u
#define PULSE_MAX_TICKS PILOT_MAX_TICKS      /* no pulse is longer than 2.2 ms */
#define APPLY_MARGIN_TICKS 200u               /* 100 us clear of a pulse edge */
#define SAFE_POINT_T2_TICKS 40u               /* 2.56 ms after a pulse ends (64 us ticks) */

static volatile uint16_t nav_ticks = SERVO_TRIM_US * TICKS_PER_US;
static volatile uint8_t link_age = LINK_RELEASED; /* frames since the last steer frame */
static volatile uint16_t pilot_ticks;
static volatile uint8_t pilot_age = 255;          /* frames since the last pilot pulse */
static uint16_t pilot_rise;
static uint8_t pilot_have_rise;
static uint8_t rx[FRAME_BYTES];
static uint8_t rx_n;

/* The pulse width (timer counts) the servo should get now, by the rules above. */
static uint16_t output_ticks(void)
{
	uint8_t pilot_ok = pilot_age <= PILOT_STALE_FRAMES;
	if (pilot_ok && pilot_ticks > MANUAL_THRESHOLD_TICKS)
		return pilot_ticks;
	if (link_age <= HOLD_FRAMES)
		return nav_ticks;
	if (link_age <= RELEASE_FRAMES)
		return SERVO_TRIM_US * TICKS_PER_US;
	return pilot_ok ? pilot_ticks : SERVO_TRIM_US * TICKS_PER_US;
}

static void set_pulse(uint16_t ticks)
{
	OCR1B = ticks - 1u; /* high for OCR1B + 1 counts */
}

/* OCR1B is written only while no pulse can be high (after 2.2 ms into the frame, not in
 * its last 100 us): the new width goes out with the next frame. The hardware buffers OCR1B
 * until BOTTOM anyway; simavr does not, and writing then keeps every pulse whole in both. */
static void apply_if_between_pulses(void)
{
	uint16_t now = TCNT1;
	if (now > PULSE_MAX_TICKS + APPLY_MARGIN_TICKS && now < FRAME_TICKS - APPLY_MARGIN_TICKS)
		set_pulse(output_ticks());
}

/* The pulse just ended: start Timer2 as a one-shot to the frame's safe point. */
ISR(TIMER1_COMPB_vect)
{
	TCNT2 = 0;
	TIFR2 = _BV(OCF2A);
	TCCR2B = _BV(CS22) | _BV(CS21) | _BV(CS20); /* 16 MHz / 1024 = 64 us */
}

/* Once per frame, at least 2.56 ms after the pulse (3.66 ms into the frame): age the
 * inputs and set the next pulse. */
ISR(TIMER2_COMPA_vect)
{
	TCCR2B = 0;
	if (link_age < LINK_RELEASED - 1u)
		link_age++;
	if (pilot_age < 255u)
		pilot_age++;
	set_pulse(output_ticks());
}

/* The pilot's pulse: rising edge, then falling edge; its width in timer counts. */
ISR(TIMER1_CAPT_vect)
{
	uint16_t t = ICR1;
	if (TCCR1B & _BV(ICES1)) {
		pilot_rise = t;
		pilot_have_rise = 1;
		TCCR1B &= (uint8_t)~_BV(ICES1);
	} else {
		TCCR1B |= _BV(ICES1);
		if (pilot_have_rise) {
			uint16_t w = t >= pilot_rise ? t - pilot_rise : t + FRAME_TICKS - pilot_rise;
			if (w >= PILOT_MIN_TICKS && w <= PILOT_MAX_TICKS) {
				pilot_ticks = w;
				pilot_age = 0;
				apply_if_between_pulses();
			}
		}
		pilot_have_rise = 0;
	}
	/* The edge change may set ICF1 again: clear it, but only when it is set. simavr (1.6)
	 * clears every pending Timer1 flag on any TIFR1 write, which would lose a compare B
	 * that came during this ISR; the hardware clears only the bits written. */
	if (TIFR1 & _BV(ICF1))
		TIFR1 = _BV(ICF1);
}

/* One byte of a frame; a bad byte drops the frame, a start byte always begins one. */
ISR(USART_RX_vect)
{
	uint8_t status = UCSR0A;
	uint8_t b = UDR0;
	if (status & (_BV(FE0) | _BV(DOR0) | _BV(UPE0))) {
		rx_n = 0;
		return;
	}
	if (b & FRAME_START) {
		rx[0] = b;
		rx_n = 1;
		return;
	}
	if (rx_n == 0)
		return; /* waiting for a start byte */
	rx[rx_n++] = b;
	if (rx_n < FRAME_BYTES)
		return;
	rx_n = 0;
	if (crc7(rx[0], rx[1]) != rx[2] || (rx[0] & 0x70u))
		return;
	uint8_t type = (rx[0] >> 1) & 0x07u;
	uint8_t value = (uint8_t)((rx[0] & 1u) << 7) | rx[1];
	if (type == FRAME_TYPE_STEER) {
		nav_ticks = byte_to_us(value) * TICKS_PER_US;
		link_age = 0;
	} else if (type == FRAME_TYPE_RELEASE) {
		link_age = LINK_RELEASED;
	} else {
		return; /* a type this firmware does not know */
	}
	apply_if_between_pulses();
}

int main(void)
{
	MCUSR = 0;
	wdt_disable();

	/* servo out, pilot in */
	DDRB = _BV(PB2);
	PORTB = 0;

#if USE_2X
	UCSR0A = _BV(U2X0);
#else
	UCSR0A = 0;
#endif
	UBRR0H = UBRRH_VALUE; /* after U2X0: simavr derives its bit time from both then */
	UBRR0L = UBRRL_VALUE;
	UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
	UCSR0B = _BV(RXEN0) | _BV(RXCIE0);

	/* Timer1: fast PWM, TOP = OCR1A (mode 15), OC1B non-inverting, prescaler 8;
	 * input capture with noise canceller, rising edge first. */
	OCR1A = FRAME_TICKS - 1u;
	set_pulse(SERVO_TRIM_US * TICKS_PER_US);
	TCCR1A = _BV(COM1B1) | _BV(WGM11) | _BV(WGM10);
	TIFR1 = _BV(ICF1) | _BV(OCF1B);
	TIMSK1 = _BV(ICIE1) | _BV(OCIE1B);
	TCCR1B = _BV(ICNC1) | _BV(ICES1) | _BV(WGM13) | _BV(WGM12) | _BV(CS11);
	/* Timer2: CTC one-shot (stopped until Timer1's compare B starts it) */
	TCCR2A = _BV(WGM21);
	OCR2A = SAFE_POINT_T2_TICKS - 1u;
	TIMSK2 = _BV(OCIE2A);

	wdt_enable(WDTO_250MS); /* a hung firmware resets, and restarts at neutral */
	set_sleep_mode(SLEEP_MODE_IDLE);
	sei();
	for (;;) {
		wdt_reset();
		sleep_mode(); /* every interrupt wakes it; at least one per frame */
	}
}
