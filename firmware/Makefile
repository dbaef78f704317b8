# make            firmware: build/gpsnav-servo.elf and .hex, and its size (avr-size)
# make harness    build/simharness: the firmware on a simulated ATmega328P (libsimavr)
# make flash PORT=/dev/ttyUSB0   upload with avrdude (Arduino bootloader)
MCU = atmega328p
F_CPU = 16000000UL
BAUD = 57600
CC = avr-gcc
OBJCOPY = avr-objcopy
SIZE = avr-size
HOSTCC ?= cc
PORT ?= /dev/ttyUSB0
PROGRAMMER ?= arduino
UPLOAD_BAUD ?= 115200
BUILD ?= build

CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DBAUD=$(BAUD) -Os -std=c11 -Wall -Wextra -Werror \
	-ffunction-sections -fdata-sections
LDFLAGS = -mmcu=$(MCU) -Wl,--gc-sections

all: $(BUILD)/gpsnav-servo.hex
	$(SIZE) --format=avr --mcu=$(MCU) $(BUILD)/gpsnav-servo.elf 2>/dev/null || $(SIZE) $(BUILD)/gpsnav-servo.elf

$(BUILD)/gpsnav-servo.elf: main.c frame.h servo_map.h | $(BUILD)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ main.c

$(BUILD)/gpsnav-servo.hex: $(BUILD)/gpsnav-servo.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

harness: $(BUILD)/simharness

$(BUILD)/simharness: harness/simharness.c | $(BUILD)
	$(HOSTCC) -O2 -Wall -Wextra -I/usr/include/simavr -o $@ $< -lsimavr

flash: $(BUILD)/gpsnav-servo.hex
	avrdude -p $(MCU) -c $(PROGRAMMER) -P $(PORT) -b $(UPLOAD_BAUD) -U flash:w:$<:i

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)

.PHONY: all harness flash clean
