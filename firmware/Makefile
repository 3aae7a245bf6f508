# trifuse board firmware: ATmega8 (the seed's board) and the pin-compatible ATmega328P.
#   make            both .elf/.hex in build/ (the ELF also holds the fuses, .fuse section)
#   make size       flash and RAM use against the ATmega8 budget (8 KB flash, 1 KB RAM)
#   make host-test  frame code against the golden vectors (v1 and v2)
#   make fuse-check the ELFs' fuse bytes against README.md's fuse table
#   make fil-v2     firmware in the loop, protocol v2 (simavr; sim/fil_v2.py)
#   make test       all of the above and fil-test (the crate's firmware-in-the-loop test)
#   make fuses | flash | serial SERIAL=n   program a real board with avrdude
# Needs: gcc-avr, avr-libc (firmware); gcc (host test); simavr, libsimavr-dev,
# libelf-dev, pkg-config (harness); python3 (fil-v2, fuse-check); avrdude (a real board).
# scripts/test.sh installs them.

F_CPU   := 14745600
MCUS    := atmega8 atmega328p
SRC     := src/main.c src/frame.c
# First 32 bits of the commit (PROTOCOL.md v2 reply `build_id`); 0 outside git.
GIT_HEAD := $(shell git rev-parse HEAD 2>/dev/null)
BUILD_ID := 0x$(if $(GIT_HEAD),$(shell echo $(GIT_HEAD) | cut -c1-8),0)
CFLAGS  := -Os -std=gnu99 -Wall -Wextra -Werror -DF_CPU=$(F_CPU)UL -DBUILD_ID=$(BUILD_ID)UL -ffunction-sections -fdata-sections
LDFLAGS := -Wl,--gc-sections
BUILD   := build

# avrdude: the programmer and its port, and the part on the board.
PROGRAMMER ?= usbasp
PORT       ?= usb
MCU        ?= atmega8
AVRDUDE    ?= avrdude
AVRDUDE_PART_atmega8    := m8
AVRDUDE_PART_atmega328p := m328p
AVRDUDE_FLAGS = -p $(AVRDUDE_PART_$(MCU)) -c $(PROGRAMMER) -P $(PORT)

ELFS := $(MCUS:%=$(BUILD)/trifuse-%.elf)
HEXS := $(MCUS:%=$(BUILD)/trifuse-%.hex)

all: $(ELFS) $(HEXS)

# Rewritten only when the commit changes, so a new commit rebuilds and nothing else does.
$(BUILD)/build_id: FORCE | $(BUILD)
	@echo $(BUILD_ID) | cmp -s - $@ || echo $(BUILD_ID) > $@

$(BUILD)/trifuse-%.elf: $(SRC) src/board.h src/frame.h $(BUILD)/build_id | $(BUILD)
	avr-gcc -mmcu=$* $(CFLAGS) $(LDFLAGS) -o $@ $(SRC)

# Flash only: the fuses are written by `make fuses`, the EEPROM keeps serial and config.
$(BUILD)/trifuse-%.hex: $(BUILD)/trifuse-%.elf
	avr-objcopy -O ihex -R .eeprom -R .fuse -R .lock -R .signature $< $@

$(BUILD):
	mkdir -p $@

# Flash = .text + .data; static RAM = .data + .bss + .noinit (the stack peak is measured in simavr).
size: $(ELFS)
	@for m in $(MCUS); do \
	  avr-size -A $(BUILD)/trifuse-$$m.elf | awk -v m=$$m ' \
	    $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	    END{printf "%-11s flash %5d B of 8192 (ATmega8 budget), static RAM %4d B (data %d + bss %d + noinit %d)\n", m, t+d, d+b+n, d, b, n; \
	        if (t+d > 8192 || d+b+n > 1024) { print "over budget"; exit 1 } }' || exit 1; \
	done

$(BUILD)/test_frame: test/test_frame.c src/frame.c src/frame.h | $(BUILD)
	cc -std=c99 -O2 -Wall -Wextra -Werror -o $@ test/test_frame.c src/frame.c

$(BUILD)/harness: sim/harness.c | $(BUILD)
	cc -O2 -Wall -Wextra -Werror -o $@ sim/harness.c $$(pkg-config --cflags --libs simavr) -lelf -lutil -lm

host-test: $(BUILD)/test_frame
	$(BUILD)/test_frame protocol/golden_v1.txt
	$(BUILD)/test_frame protocol/golden_v2.txt

harness: $(BUILD)/harness

fuse-check: $(ELFS)
	python3 test/fuse_check.py README.md $(ELFS)

# Protocol v2 in the loop: commands, replies, EEPROM, watchdog (sim/fil_v2.py).
fil-v2: all harness
	python3 sim/fil_v2.py

# The firmware-in-the-loop test lives in the crate (it drives `trifuse run`):
# tests/firmware_in_the_loop.rs, which calls `make all size harness` itself.
fil-test: all harness
	cd .. && cargo test --release --test firmware_in_the_loop -- --include-ignored --nocapture

test: size host-test fuse-check fil-v2 fil-test

# ---- a real board (avrdude) ------------------------------------------------------
# Fuse bytes from the ELF's .fuse section (low, high[, extended]): the values that
# fuse-check compares with README.md.
fuses: $(BUILD)/trifuse-$(MCU).elf
	@set -e; avr-objcopy -j .fuse -O binary $< $(BUILD)/fuses-$(MCU).bin; \
	set -- $$(od -An -v -tx1 $(BUILD)/fuses-$(MCU).bin); \
	args="-U lfuse:w:0x$$1:m -U hfuse:w:0x$$2:m"; \
	if [ -n "$$3" ]; then args="$$args -U efuse:w:0x$$3:m"; fi; \
	echo $(AVRDUDE) $(AVRDUDE_FLAGS) $$args; \
	$(AVRDUDE) $(AVRDUDE_FLAGS) $$args

flash: $(BUILD)/trifuse-$(MCU).hex
	$(AVRDUDE) $(AVRDUDE_FLAGS) -U flash:w:$<:i

# The board serial: u32 little-endian at EEPROM 0x000 (PROTOCOL.md v2, EEPROM).
serial:
	@set -e; test -n "$(SERIAL)" || { echo "usage: make serial SERIAL=n [MCU=...]"; exit 2; }; \
	n=$$(( $(SERIAL) )); \
	if [ $$n -lt 0 ] || [ $$n -ge 4294967295 ]; then echo "SERIAL must be 0..4294967294"; exit 2; fi; \
	bytes=$$(printf '0x%02x,0x%02x,0x%02x,0x%02x' $$((n & 255)) $$((n >> 8 & 255)) $$((n >> 16 & 255)) $$((n >> 24 & 255))); \
	echo $(AVRDUDE) $(AVRDUDE_FLAGS) -U eeprom:w:$$bytes:m; \
	$(AVRDUDE) $(AVRDUDE_FLAGS) -U eeprom:w:$$bytes:m

clean:
	rm -rf $(BUILD)

FORCE:

.PHONY: all size host-test harness fuse-check fil-v2 fil-test test fuses flash serial clean FORCE
