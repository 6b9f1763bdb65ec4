# Build of the e-puck firmware: host library, tests, fuzzing, 16-bit footprint, dsPIC port.
# Run from anywhere: make -C firmware/epuck_dspic <target>. Outputs go to build/ (gitignored).

CC       ?= cc
CLANG    ?= clang
AVR_CC   ?= avr-gcc
AVR_SIZE ?= avr-size
XC16     ?= /opt/microchip/xc16
XC16_DIR ?= $(XC16)
XC16_CC  ?= $(XC16_DIR)/bin/xc16-gcc
XC16_BIN2HEX ?= $(XC16_DIR)/bin/xc16-bin2hex
FUZZ_SECONDS ?= 60
# Static RAM the 16-bit build may use: 8 KB minus 2 KB kept for the stack.
RAM_LIMIT ?= 6144

B := build
CORE_SRC := $(wildcard core/*.c)
CORE_HDR := $(wildcard core/*.h)
HOST_SRC := hal/host/host_hal.c
DSPIC_SRC := $(wildcard hal/dspic/*.c)
TEST_SRC := $(wildcard tests/*.c)
VECTORS := $(abspath ../../protocol/vectors/serial.vec)

WARN   := -std=c99 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes
# Firmware sources also get -Wconversion: silent truncation is the classic 16-bit-int bug.
FW_WARN := $(WARN) -Wconversion
CFLAGS ?= -O2 -g
HOST_CFLAGS := $(FW_WARN) $(CFLAGS) -fPIC -Icore -Ihal/host

.PHONY: all hostlib test dspic-sim-test bench dspic-check hex footprint fuzz clean
all: hostlib

# ---- host port library (tests, fuzzer, HIL stub) ----
HOST_OBJ := $(patsubst %.c,$(B)/host/obj/%.o,$(CORE_SRC) $(HOST_SRC))
$(B)/host/obj/%.o: %.c $(CORE_HDR) hal/host/epuck_host.h
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@
$(B)/host/libepuck_fw_host.a: $(HOST_OBJ)
	@rm -f $@
	ar rcs $@ $^
$(B)/host/libepuck_fw_host.so: $(HOST_OBJ)
	$(CC) -shared -o $@ $^ -lm
hostlib: $(B)/host/libepuck_fw_host.so $(B)/host/libepuck_fw_host.a

# ---- unit tests + golden vectors ----
$(B)/tests/run_tests: $(TEST_SRC) $(wildcard tests/*.h) $(B)/host/libepuck_fw_host.a
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(CFLAGS) -Icore -Ihal/host -Itests -DEPK_VECTORS='"$(VECTORS)"' \
	    $(TEST_SRC) $(B)/host/libepuck_fw_host.a -lm -o $@
# Both runners; the last line sums them (scripts/test reads it).
test: $(B)/tests/run_tests $(B)/tests_dspic/run_dspic_tests
	@$(B)/tests/run_tests > $(B)/tests/last.log 2>&1; h=$$?; cat $(B)/tests/last.log; \
	 $(B)/tests_dspic/run_dspic_tests > $(B)/tests_dspic/last.log 2>&1; d=$$?; \
	 sed 's/^C: /dsPIC port on simulated registers: /' $(B)/tests_dspic/last.log; \
	 cat $(B)/tests/last.log $(B)/tests_dspic/last.log | awk \
	     '/^C: [0-9]+ passed, [0-9]+ failed$$/ { p += $$2; f += $$4 } \
	      END { printf "C: %d passed, %d failed\n", p, f }'; \
	 [ $$h -eq 0 ] && [ $$d -eq 0 ]

# ---- benchmark: simulation speed of the host port ----
$(B)/bench/bench_host: bench/bench_host.c $(B)/host/libepuck_fw_host.a
	@mkdir -p $(dir $@)
	$(CC) $(WARN) $(CFLAGS) -Ihal/host $< $(B)/host/libepuck_fw_host.a -lm -o $@
bench: $(B)/bench/bench_host
	@$(B)/bench/bench_host

# ---- dsPIC port: compile check with the host compiler against our register header ----
dspic-check:
	@mkdir -p $(B)/dspic-check
	@for f in $(DSPIC_SRC) $(CORE_SRC); do \
	    echo "  check $$f"; \
	    $(CC) $(FW_WARN) -O2 -DEPK_DSPIC_CHECK -Icore -Ihal/dspic -c $$f \
	        -o $(B)/dspic-check/$$(basename $$f .c).o || exit 1; \
	done
	@$(CC) $(WARN) -O2 -DEPK_DSPIC_CHECK -Icore -Ihal/dspic hal/dspic/check/sfr_space.c \
	    $(B)/dspic-check/*.o -lm -o $(B)/dspic-check/port_link_check
	@echo "dspic-check: $(words $(DSPIC_SRC)) port sources + $(words $(CORE_SRC)) core sources compile cleanly and link (every hal.h function implemented)"

# ---- dsPIC port on the host against simulated registers (hal/dspic_sim, tests_dspic) ----
# The port's own C files and the core, built with -DEPK_DSPIC_SIM: every SFR access goes to
# the harness. Part of `test`; `dspic-sim-test` runs them alone.
SIM_SRC := $(wildcard hal/dspic_sim/*.c)
SIM_TEST_SRC := $(wildcard tests_dspic/*.c)
SIM_FW_OBJ := $(patsubst %.c,$(B)/tests_dspic/fw/%.o,$(CORE_SRC) $(DSPIC_SRC))
$(B)/tests_dspic/fw/%.o: %.c $(CORE_HDR) $(wildcard hal/dspic/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(FW_WARN) $(CFLAGS) -DEPK_DSPIC_SIM -Icore -Ihal/dspic -c $< -o $@
$(B)/tests_dspic/run_dspic_tests: $(SIM_FW_OBJ) $(SIM_SRC) $(SIM_TEST_SRC) tests/t_main.c \
	    $(wildcard hal/dspic_sim/*.h tests_dspic/*.h) tests/t.h
	$(CC) $(WARN) $(CFLAGS) -DEPK_DSPIC_SIM -Icore -Ihal/dspic -Ihal/dspic_sim -Itests \
	    $(SIM_SRC) $(SIM_TEST_SRC) tests/t_main.c $(SIM_FW_OBJ) -lm -o $@
dspic-sim-test: $(B)/tests_dspic/run_dspic_tests
	@$(B)/tests_dspic/run_dspic_tests

# ---- dsPIC port: the real build with Microchip XC16 ----
XC16_FLAGS := -mcpu=30F6014A -std=c99 -Wall -Wextra -Werror -O1 -Icore -Ihal/dspic
hex:
	@if [ ! -x "$(XC16_CC)" ]; then \
	    echo "XC16 not found at $(XC16_CC): install Microchip XC16 or pass XC16_DIR=<install dir>"; \
	    echo "(make dspic-check compiles the port with the host compiler meanwhile)"; exit 2; fi
	@mkdir -p $(B)/dspic
	$(XC16_CC) $(XC16_FLAGS) $(CORE_SRC) $(DSPIC_SRC) -lm \
	    -Wl,--heap=0,-Map=$(B)/dspic/epuck_fw.map -o $(B)/dspic/epuck_fw.elf
	$(XC16_BIN2HEX) $(B)/dspic/epuck_fw.elf
	cp $(B)/dspic/epuck_fw.hex $(B)/epuck.hex
	@echo "hex: $(B)/epuck.hex"

# ---- 16-bit build of the core (int is 16 bits as on the dsPIC) and its static RAM ----
AVR_FLAGS := -mmcu=atmega2560 -std=c99 -Wall -Wextra -Wconversion -Werror -Os -Icore
footprint: $(CORE_SRC) $(CORE_HDR) footprint/footprint_main.c
	@mkdir -p $(B)/footprint
	$(AVR_CC) $(AVR_FLAGS) $(CORE_SRC) footprint/footprint_main.c -lm -o $(B)/footprint/core.elf
	@$(AVR_SIZE) $(B)/footprint/core.elf
	@set -- $$($(AVR_SIZE) $(B)/footprint/core.elf | tail -1); \
	    ram=$$(($$2 + $$3)); \
	    echo "footprint: code $$1 bytes, static RAM $$ram bytes (data $$2 + bss $$3) of 8192;" \
	         "stack left $$((8192 - ram)) bytes (limit: RAM <= $(RAM_LIMIT))"; \
	    if [ $$ram -gt $(RAM_LIMIT) ]; then echo "footprint: FAIL: less than 2 KB left for the stack"; exit 1; fi

# ---- libFuzzer over the parser through the host port ----
FUZZ_FLAGS := $(WARN) -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
              -Icore -Ihal/host
$(B)/fuzz/fuzz_parser: fuzz/fuzz_parser.c $(CORE_SRC) $(HOST_SRC) $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(CLANG) $(FUZZ_FLAGS) fuzz/fuzz_parser.c $(CORE_SRC) $(HOST_SRC) -lm -o $@
fuzz: $(B)/fuzz/fuzz_parser
	@mkdir -p $(B)/fuzz/corpus $(B)/fuzz/artifacts
	$(B)/fuzz/fuzz_parser -max_total_time=$(FUZZ_SECONDS) -timeout=10 -rss_limit_mb=1024 \
	    -print_final_stats=1 -artifact_prefix=$(B)/fuzz/artifacts/ \
	    $(B)/fuzz/corpus fuzz/corpus

clean:
	rm -rf $(B)
