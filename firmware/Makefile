# trifuse board firmware: ATmega8 (the seed's board) and the pin-compatible ATmega328P.
#   make        both .elf/.hex in build/
#   make size   flash and RAM use against the ATmega8 budget (8 KB flash, 1 KB RAM)
#   make test   host tests (golden vectors) and the firmware-in-the-loop test (simavr)
# Needs: gcc-avr, avr-libc (firmware); gcc (host test); simavr, libsimavr-dev,
# libelf-dev, pkg-config (harness). scripts/test.sh installs them.

F_CPU   := 14745600
MCUS    := atmega8 atmega328p
SRC     := src/main.c src/frame.c
CFLAGS  := -Os -std=gnu99 -Wall -Wextra -Werror -DF_CPU=$(F_CPU)UL -ffunction-sections -fdata-sections
LDFLAGS := -Wl,--gc-sections
BUILD   := build

ELFS := $(MCUS:%=$(BUILD)/trifuse-%.elf)
HEXS := $(MCUS:%=$(BUILD)/trifuse-%.hex)

all: $(ELFS) $(HEXS)

$(BUILD)/trifuse-%.elf: $(SRC) src/board.h src/frame.h | $(BUILD)
	avr-gcc -mmcu=$* $(CFLAGS) $(LDFLAGS) -o $@ $(SRC)

$(BUILD)/trifuse-%.hex: $(BUILD)/trifuse-%.elf
	avr-objcopy -O ihex -R .eeprom $< $@

$(BUILD):
	mkdir -p $@

# Flash = .text + .data; static RAM = .data + .bss (the stack peak is measured in simavr).
size: $(ELFS)
	@for m in $(MCUS); do \
	  avr-size -A $(BUILD)/trifuse-$$m.elf | awk -v m=$$m ' \
	    $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} \
	    END{printf "%-11s flash %5d B of 8192 (ATmega8 budget), static RAM %4d B (data %d + bss %d)\n", m, t+d, d+b, d, b; \
	        if (t+d > 8192 || d+b > 1024) { print "over budget"; exit 1 } }' || exit 1; \
	done

$(BUILD)/test_frame: test/test_frame.c src/frame.c src/frame.h | $(BUILD)
	cc -std=c99 -O2 -Wall -Wextra -Werror -o $@ test/test_frame.c src/frame.c

$(BUILD)/harness: sim/harness.c | $(BUILD)
	cc -O2 -Wall -Wextra -o $@ sim/harness.c $$(pkg-config --cflags --libs simavr) -lelf -lutil

host-test: $(BUILD)/test_frame
	$(BUILD)/test_frame protocol/golden_v1.txt

harness: $(BUILD)/harness

# The firmware-in-the-loop test lives in the crate (it drives `trifuse run`):
# tests/firmware_in_the_loop.rs, which calls `make all size harness` itself.
fil-test: all harness
	cd .. && cargo test --release --test firmware_in_the_loop -- --include-ignored --nocapture

test: size host-test fil-test

clean:
	rm -rf $(BUILD)

.PHONY: all size host-test harness fil-test test clean
