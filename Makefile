# gyrod build. Everything goes to build/ (BUILD=...); nothing is built in the tree.
#   make            core library, adapters, gyrod, gyrosim, gyroctl
#   make test       unit tests, then the vcan integration tests through scripts/vcan-run.sh
#   make unit       unit tests only (no kernel CAN needed)
#   make coverage   the unit tests built -O0 --coverage into $(BUILD)/cov,
#                then gcov's line and branch figures for src/core
#   make valgrind-test  the unit tests and offline commands under memcheck
#                (part of make test)
#   make cross-test the ARM build's unit tests under qemu-user (part of make test)
#   make demo       the closed-loop demo on vcan (10 s at 1 kHz), outputs under out/demo/
#   SANITIZE=1      build with -fsanitize=address,undefined
#   SANITIZE=thread build with -fsanitize=thread (make tsan-test: the two
#                threaded unit tests under ThreadSanitizer; not in make test)
#   CROSS=aarch64-linux-gnu-  build for the flight computer's ARM CPU (Debian's
#                cross gcc, arm64 multiarch libraries, liblcm from
#                scripts/cross-sysroot.sh) into build-aarch64-linux-gnu/; the
#                unit tests run under qemu-user
CROSS   ?=
ifneq ($(CROSS),)
CC      := $(CROSS)gcc
AR      := $(CROSS)ar
CROSS_TRIPLE := $(patsubst %-,%,$(CROSS))
BUILD   ?= build-$(CROSS_TRIPLE)
CROSS_SYSROOT ?= /var/cache/gyrod-cross/sysroot-$(CROSS_TRIPLE)
LCM_CFLAGS := -isystem $(CROSS_SYSROOT)/usr/include -isystem /usr/include/glib-2.0 \
              -isystem /usr/lib/$(CROSS_TRIPLE)/glib-2.0/include
LCM_LIBS   := -L$(CROSS_SYSROOT)/usr/lib/$(CROSS_TRIPLE) -llcm -lglib-2.0
export GYR_TEST_RUNNER := qemu-$(firstword $(subst -, ,$(CROSS_TRIPLE))) -L /usr/$(CROSS_TRIPLE) \
	-E LD_LIBRARY_PATH=$(CROSS_SYSROOT)/usr/lib/$(CROSS_TRIPLE):/usr/lib/$(CROSS_TRIPLE)
endif
CC      ?= gcc
BUILD   ?= build
OUT     ?= out

WARN := -Wall -Wextra -Werror -pedantic -Wconversion -Wsign-conversion \
        -Wdouble-promotion -Wfloat-equal -Wswitch-enum -Wundef -Wshadow \
        -Wstrict-prototypes -Wmissing-prototypes
# The one version of gyrod, gyrosim and gyroctl (--version, the summaries).
GYR_VERSION := 0.3.0
CPPFLAGS += -Iinclude -I$(BUILD)/gen -D_GNU_SOURCE -MMD -MP -DGYR_VERSION='"$(GYR_VERSION)"'
CFLAGS   ?= -O2 -g
CFLAGS   += -std=c11 $(WARN)
LDLIBS   += -lm

ifeq ($(SANITIZE),1)
CFLAGS  += -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
LDFLAGS += -fsanitize=address,undefined
endif
ifeq ($(SANITIZE),thread)
CFLAGS  += -fsanitize=thread -fno-omit-frame-pointer
LDFLAGS += -fsanitize=thread
endif

CORE_SRC := $(sort $(wildcard src/core/*.c))
IO_SRC   := $(sort $(wildcard src/io/*.c))
CORE_OBJ := $(CORE_SRC:%.c=$(BUILD)/obj/%.o)
IO_OBJ   := $(IO_SRC:%.c=$(BUILD)/obj/%.o)
CORE_LIB := $(BUILD)/libgyrcore.a
IO_LIB   := $(BUILD)/libgyrio.a

PROGS := $(BUILD)/gyroctl $(BUILD)/gyrod $(BUILD)/gyrosim
GYROD_SRC := src/gyrod.c src/gyrod_cycle.c src/gyrod_report.c
PROG_SRC := src/gyroctl.c $(GYROD_SRC) sim/gyrosim.c

UNIT_SRC := $(sort $(wildcard tests/unit/test_*.c))
UNIT_BIN := $(UNIT_SRC:tests/unit/%.c=$(BUILD)/tests/%)
# kept after linking (make would delete them as intermediates, and say so)
.SECONDARY: $(UNIT_SRC:%.c=$(BUILD)/obj/%.o)
ifneq ($(CROSS),)
# Under qemu-user the two multi-threaded tests (a million messages between two
# threads; glib's memq threads) take longer than the rest together or stall:
# they are built, and run natively.
UNIT_RUN := $(filter-out %/test_ring %/test_lcm_memq,$(UNIT_BIN))
else
UNIT_RUN := $(UNIT_BIN)
endif

.PHONY: all test unit coverage san-test tsan-test valgrind-test fuzz-test vcan-test cross-test demo soak clean
all: $(CORE_LIB) $(IO_LIB) $(PROGS) lcm-jar

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(CORE_LIB): $(CORE_OBJ)
	@mkdir -p $(dir $@)
	$(AR) rcs $@ $^

$(IO_LIB): $(IO_OBJ)
	@mkdir -p $(dir $@)
	$(AR) rcs $@ $^

$(BUILD)/gyroctl: $(BUILD)/obj/src/gyroctl.o $(BUILD)/obj/gen/gyr_lcmcsv.o $(IO_LIB) $(CORE_LIB)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

$(BUILD)/gyrod: $(GYROD_SRC:%.c=$(BUILD)/obj/%.o) $(IO_LIB) $(CORE_LIB)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

$(BUILD)/gyrosim: $(BUILD)/obj/sim/gyrosim.o $(BUILD)/obj/sim/sim_fault.o $(IO_LIB) $(CORE_LIB)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/obj/tests/unit/%.o $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka

# The JSON writer's test links it from the adapters (pure otherwise).
$(BUILD)/tests/test_json: $(BUILD)/obj/tests/unit/test_json.o $(BUILD)/obj/src/io/gyr_json.o
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka

# So does the option parser's.
$(BUILD)/tests/test_opt: $(BUILD)/obj/tests/unit/test_opt.o $(BUILD)/obj/src/io/gyr_opt.o
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka

# The journal-priority filter's test links it from the adapters (pure functions).
$(BUILD)/tests/test_journal: $(BUILD)/obj/tests/unit/test_journal.o $(BUILD)/obj/src/io/gyr_journal.o
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka

# test_can writes its vectors (and a DBC that differs) into this build's
# folder, where test_can_dbc.py reads them: any BUILD= works.
unit: export GYR_CAN_VECTORS = $(BUILD)/tests/can_vectors.txt
unit: export GYR_CAN_DBC_GENERATED = $(BUILD)/tests/gyrod.dbc.generated
# test_replay leaves a log there for test_outputs.py (the programs' outputs)
unit: export GYR_REPLAY_LOG = $(abspath $(BUILD))/tests/replay_fixture.lcm
unit: $(UNIT_BIN) $(PROGS)
	@scripts/run-unit-tests.sh $(UNIT_RUN)
	@python3 tests/unit/test_can_dbc.py
	@python3 tests/unit/test_candump_busload.py
	@python3 tests/unit/test_design_output.py $(BUILD)
	@python3 tests/unit/test_outputs.py $(BUILD)
	@python3 tests/unit/test_cli.py $(BUILD)

SPY_PROBE := $(BUILD)/tests/java/SpyProbe.class
$(SPY_PROBE): tests/vcan/java/SpyProbe.java $(LCM_JAR)
	@mkdir -p $(dir $@)
	javac -nowarn -cp /usr/share/java/lcm.jar -d $(dir $@) $<

# The harness's own test boots guests itself; the integration tests share
# one guest; the candump is decoded against the DBC on the host (cantools).
vcan-test: all $(SPY_PROBE)
	@tests/vcan/test_harness.sh
	@scripts/vcan-run.sh --timeout 1500 -- tests/vcan/run-all.sh $(BUILD)
	@python3 tests/vcan/check_candump_dbc.py out/vcan-test/guest_timer_loop/candump.log \
		out/vcan-test/guest_timer_loop/truth.csv

# Line and branch coverage of src/core by the unit tests (gcov): a build of
# its own under $(BUILD)/cov, then scripts/coverage.sh's table.
coverage:
	@rm -f $$(find $(BUILD)/cov -name '*.gcda' 2>/dev/null)
	@CFLAGS='-O0 -g --coverage' LDFLAGS=--coverage $(MAKE) -s BUILD=$(BUILD)/cov unit
	@scripts/coverage.sh $(BUILD)/cov src/core

# The unit tests again under AddressSanitizer and UBSan (a build of its own),
# and the fuzzers for a bounded time: part of make test.
# The status is the sanitizer build's own (a pipe into sed would hide it).
san-test:
	@mkdir -p $(BUILD)
	@$(MAKE) -s BUILD=$(BUILD)-san SANITIZE=1 unit >$(BUILD)/san-test.log 2>&1; rc=$$?; \
		sed 's/^unit:/unit (asan+ubsan):/' $(BUILD)/san-test.log; exit $$rc

# ThreadSanitizer over the unit tests that start threads (a build of its
# own): test_ring (a producer and a consumer thread on the SPSC ring, the
# telemetry path's) and test_lcm_memq (gyrod's LCM publisher thread).  Any
# race report fails the run; tests/tsan.supp ignores what is called from the
# uninstrumented glib and liblcm.
TSAN_TESTS := test_ring test_lcm_memq
tsan-test:
	@$(MAKE) -s BUILD=$(BUILD)-tsan SANITIZE=thread $(TSAN_TESTS:%=$(BUILD)-tsan/tests/%)
	@TSAN_OPTIONS="halt_on_error=1 exitcode=66 suppressions=tests/tsan.supp $${TSAN_OPTIONS:-}" \
		scripts/run-unit-tests.sh $(TSAN_TESTS:%=$(BUILD)-tsan/tests/%)

# memcheck: no error, no definite or indirect leak (tests/valgrind.supp holds
# liblcm's one, with its stack); gyrod and gyrosim live: guest_valgrind.
valgrind-test: $(UNIT_BIN) $(PROGS)
	@scripts/valgrind-unit.sh $(BUILD)

fuzz-test:
	@FUZZ_BUILD=$(BUILD)/fuzz fuzz/run.sh $${FUZZ_SECONDS:-30}

# The ARM build and its unit tests under qemu-user (scripts/cross-sysroot.sh,
# which scripts/install-deps.sh runs, prepares the toolchain).
cross-test:
	@command -v aarch64-linux-gnu-gcc >/dev/null || \
		{ echo "cross-test: no aarch64-linux-gnu-gcc: run scripts/cross-sysroot.sh" >&2; exit 1; }
	@$(MAKE) -s CROSS=aarch64-linux-gnu- unit | sed 's/^unit:/unit (aarch64, qemu-user):/'

test: unit san-test valgrind-test fuzz-test cross-test vcan-test

demo: all
	@scripts/vcan-run.sh -- scripts/demo.sh $(BUILD) $(OUT)/demo
	@python3 tests/vcan/check_candump_dbc.py $(OUT)/demo/candump.log $(OUT)/demo/truth.csv \
		| sed 's/^result: /  bus         /'
	@$(BUILD)/gyroctl evaluate --scenario all --json >$(OUT)/demo/evaluate.json
	@python3 scripts/demo-report.py --evaluate $(OUT)/demo/evaluate.json
	@echo "  plots       $(OUT)/demo/demo_*.png"

# Not part of make test: 10 minutes in the guest (SOAK_S=... to change).
soak: all
	@scripts/vcan-run.sh --timeout $$(( $${SOAK_S:-600} + 300 )) -- scripts/soak.sh $(BUILD) $(OUT)/soak $${SOAK_S:-600}

clean:
	rm -rf $(BUILD) $(BUILD)-san $(OUT)

LCM_PROGS := $(BUILD)/gyrod $(BUILD)/gyrosim $(BUILD)/gyroctl
include mk/lcm.mk
include mk/bench.mk
include mk/install.mk
$(LCM_PROGS): LDLIBS += -pthread

# CSV printers of the LCM types, generated from the same .lcm files.
$(BUILD)/gen/gyr_lcmcsv.c: scripts/lcm-csv-gen.py $(LCM_SRC)
	@mkdir -p $(dir $@)
	python3 scripts/lcm-csv-gen.py $@ $(LCM_SRC)
$(BUILD)/obj/gen/gyr_lcmcsv.o: $(BUILD)/gen/gyr_lcmcsv.c | $(LCM_GEN_H)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)

# gyrod's real cycle on the in-memory CAN port (gyrod_cycle.o, the adapters,
# the publisher's objects, which it links but does not start).
$(BUILD)/tests/test_cycle: $(BUILD)/obj/tests/unit/test_cycle.o $(BUILD)/obj/src/gyrod_cycle.o \
		$(IO_LIB) $(LCM_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) $(LCM_LIBS) -pthread -lcmocka
$(BUILD)/obj/tests/unit/test_cycle.o: | $(LCM_GEN_H)

# The notify protocol against the test's own datagram socket (AF_UNIX).
$(BUILD)/tests/test_notify: $(BUILD)/obj/tests/unit/test_notify.o $(BUILD)/obj/src/io/gyr_notify.o
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka
