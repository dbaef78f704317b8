/* simharness: the firmware's real machine code on a simulated ATmega328P at 16 MHz.
 *
 *   simharness FIRMWARE.elf
 *
 * Reads commands on stdin, one per line, and runs the chip in simulated time only (as
 * fast as the host allows, the same every run):
 *   tx HEX...        put bytes on the chip's UART RX (simavr delivers them at the baud rate)
 *   pilot US [PERIOD_US]  the pilot's receiver pulse on ICP1 (PB0): US wide every PERIOD_US
 *                    (20000); 0 stops it. Takes effect at the pilot's next frame.
 *   run US           advance US microseconds; then print every level change of the servo
 *                    pin OC1B (PB2) since the last run as "E CYCLE LEVEL", every level
 *                    change the harness made on the pilot's pin as "I CYCLE LEVEL", then
 *                    "T CYCLE"
 *   quit
 * Cycles are counted from reset, 16 per microsecond. The servo pin is measured on the
 * simulated port, not read from the firmware's variables.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_cycle_timers.h"
#include "sim_elf.h"
#include "sim_irq.h"

#define F_CPU_HZ 16000000u
#define CYCLES_PER_US (F_CPU_HZ / 1000000u)
#define MAX_EDGES 65536

static avr_t *avr;
static avr_irq_t *pilot_pin;
static avr_irq_t *uart_in;

static uint64_t edge_cycle[MAX_EDGES];
static uint8_t edge_level[MAX_EDGES];
static unsigned n_edges;
static int servo_level = -1;

static uint64_t pilot_edge_cycle[MAX_EDGES];
static uint8_t pilot_edge_level[MAX_EDGES];
static unsigned n_pilot_edges;

static void pilot_set(int level)
{
	avr_raise_irq(pilot_pin, (uint32_t)level);
	if (n_pilot_edges < MAX_EDGES) {
		pilot_edge_cycle[n_pilot_edges] = avr->cycle;
		pilot_edge_level[n_pilot_edges] = (uint8_t)level;
		n_pilot_edges++;
	}
}

static uint32_t pilot_us_next, pilot_period_us = 20000;
static uint32_t pilot_us_now;
static int pilot_running;

static void on_servo_pin(struct avr_irq_t *irq, uint32_t value, void *param)
{
	(void)irq;
	(void)param;
	int level = value & 1;
	if (level == servo_level)
		return;
	servo_level = level;
	if (n_edges < MAX_EDGES) {
		edge_cycle[n_edges] = avr->cycle;
		edge_level[n_edges] = (uint8_t)level;
		n_edges++;
	}
}

static avr_cycle_count_t pilot_fall(avr_t *a, avr_cycle_count_t when, void *param);

/* start of a pilot frame: rise now, fall after the width, next frame after the period */
static avr_cycle_count_t pilot_rise(avr_t *a, avr_cycle_count_t when, void *param)
{
	(void)param;
	pilot_us_now = pilot_us_next;
	if (pilot_us_now == 0) {
		pilot_running = 0;
		return 0;
	}
	pilot_set(1);
	avr_cycle_timer_register(a, (avr_cycle_count_t)pilot_us_now * CYCLES_PER_US, pilot_fall,
				 NULL);
	return when + (avr_cycle_count_t)pilot_period_us * CYCLES_PER_US;
}

static avr_cycle_count_t pilot_fall(avr_t *a, avr_cycle_count_t when, void *param)
{
	(void)a;
	(void)when;
	(void)param;
	pilot_set(0);
	return 0;
}

/* A cycle timer at the end of a run: a sleeping core jumps to the next timer, not past it. */
static avr_cycle_count_t stop_here(avr_t *a, avr_cycle_count_t when, void *param)
{
	(void)a;
	(void)when;
	(void)param;
	return 0;
}

/* simavr's default sleep waits for the wall clock; simulated time here runs free. */
static void no_wall_clock_sleep(avr_t *a, avr_cycle_count_t how_long)
{
	(void)a;
	(void)how_long;
}

static void run_us(uint64_t us)
{
	uint64_t target = avr->cycle + us * CYCLES_PER_US;
	if (us)
		avr_cycle_timer_register(avr, us * CYCLES_PER_US, stop_here, NULL);
	while (avr->cycle < target) {
		int state = avr_run(avr);
		if (state == cpu_Done || state == cpu_Crashed) {
			printf("X %llu crashed\n", (unsigned long long)avr->cycle);
			fflush(stdout);
			exit(2);
		}
	}
	for (unsigned i = 0; i < n_edges; i++)
		printf("E %llu %u\n", (unsigned long long)edge_cycle[i], edge_level[i]);
	n_edges = 0;
	for (unsigned i = 0; i < n_pilot_edges; i++)
		printf("I %llu %u\n", (unsigned long long)pilot_edge_cycle[i], pilot_edge_level[i]);
	n_pilot_edges = 0;
	printf("T %llu\n", (unsigned long long)avr->cycle);
	fflush(stdout);
}

int main(int argc, char *argv[])
{
	if (argc != 2) {
		fprintf(stderr, "usage: %s FIRMWARE.elf\n", argv[0]);
		return 1;
	}
	elf_firmware_t f;
	memset(&f, 0, sizeof f);
	if (elf_read_firmware(argv[1], &f) != 0) {
		fprintf(stderr, "%s: cannot read %s\n", argv[0], argv[1]);
		return 1;
	}
	strcpy(f.mmcu, "atmega328p");
	f.frequency = F_CPU_HZ;
	avr = avr_make_mcu_by_name(f.mmcu);
	if (!avr) {
		fprintf(stderr, "%s: simavr knows no atmega328p\n", argv[0]);
		return 1;
	}
	avr_init(avr);
	avr_load_firmware(avr, &f);
	avr->sleep = no_wall_clock_sleep;
	avr->frequency = F_CPU_HZ;
	avr->log = getenv("SIMHARNESS_LOG") ? atoi(getenv("SIMHARNESS_LOG")) : 0;

	pilot_pin = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 0);
	uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2), on_servo_pin,
				NULL);
	/* no "stdio" echo of the UART: the harness owns stdout */
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~AVR_UART_FLAG_STDIO;
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

	printf("READY %u\n", F_CPU_HZ);
	fflush(stdout);

	char line[4096];
	while (fgets(line, sizeof line, stdin)) {
		char *save = NULL;
		char *cmd = strtok_r(line, " \t\r\n", &save);
		if (!cmd)
			continue;
		if (!strcmp(cmd, "quit"))
			break;
		if (!strcmp(cmd, "run")) {
			char *arg = strtok_r(NULL, " \t\r\n", &save);
			run_us(arg ? strtoull(arg, NULL, 10) : 0);
		} else if (!strcmp(cmd, "peek")) { /* debugging only: the tests measure the pin */
			char *arg = strtok_r(NULL, " \t\r\n", &save);
			unsigned addr = arg ? (unsigned)strtoul(arg, NULL, 16) : 0;
			printf("P %x %02x\n", addr, addr < avr->ramend ? avr->data[addr] : 0);
			fflush(stdout);
		} else if (!strcmp(cmd, "tx")) {
			char *arg;
			while ((arg = strtok_r(NULL, " \t\r\n", &save)))
				avr_raise_irq(uart_in, (uint32_t)strtoul(arg, NULL, 16) & 0xFF);
		} else if (!strcmp(cmd, "pilot")) {
			char *arg = strtok_r(NULL, " \t\r\n", &save);
			char *period = strtok_r(NULL, " \t\r\n", &save);
			pilot_us_next = arg ? (uint32_t)strtoul(arg, NULL, 10) : 0;
			if (period)
				pilot_period_us = (uint32_t)strtoul(period, NULL, 10);
			if (pilot_us_next && !pilot_running) {
				pilot_running = 1;
				avr_cycle_timer_register(avr, 1, pilot_rise, NULL);
			}
		} else {
			fprintf(stderr, "simharness: unknown command %s\n", cmd);
		}
	}
	return 0;
}
