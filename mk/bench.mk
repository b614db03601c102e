# mk/bench.mk - the benchmarks (issue 7, docs/bench.md).
# Included by the main Makefile after its variables (BUILD, OUT, CC, CORE_LIB,
# IO_LIB ...) are defined.  Sources in bench/ build with the project flags
# through the main Makefile's $(BUILD)/obj/%.o rule.
#
#   make bench       all of it: table on stdout, out/bench/bench.json
#   make bench-bin   only the bench programs under $(BUILD)/bench/
#
# Knobs (environment or command line): BENCH_GUEST_S (seconds per lateness
# run in the guest, default 10), BENCH_NO_GUEST=1 (native parts only),
# BENCH_CG_CYCLES (cycles per callgrind measurement, default 10000).

BENCH_CORE_BIN := $(BUILD)/bench/busload
BENCH_IO_BIN   := $(BUILD)/bench/canlat $(BUILD)/bench/canreply
BENCH_BIN      := $(BUILD)/bench/cycle $(BENCH_CORE_BIN) $(BENCH_IO_BIN)

.PHONY: bench bench-bin bench-tools

# The JSON they print goes through the one writer (gyr_json, from the adapters).
$(BENCH_CORE_BIN): $(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(BUILD)/obj/src/io/gyr_json.o $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

# The cycle bench, its RK4 baseline (bench/baseline.c) and cantools' C code
# for can/gyrod.dbc (generated here, at build time, never committed; the
# generated code builds without the project's warning set, which it does
# not meet).  The baseline is also linked into the unit test that keeps it
# honest (test_baseline).
CANTOOLS_GEN := $(BUILD)/gen/cantools
$(CANTOOLS_GEN)/gyrod.c: can/gyrod.dbc
	@mkdir -p $(dir $@)
	python3 -m cantools generate_c_source $< -o $(CANTOOLS_GEN) >/dev/null
$(CANTOOLS_GEN)/gyrod.h: $(CANTOOLS_GEN)/gyrod.c
$(BUILD)/obj/gen/cantools/gyrod.o: $(CANTOOLS_GEN)/gyrod.c $(CANTOOLS_GEN)/gyrod.h
	@mkdir -p $(dir $@)
	$(CC) -O2 -g -std=c11 -I$(CANTOOLS_GEN) -c $< -o $@
$(BUILD)/obj/bench/cycle.o: $(CANTOOLS_GEN)/gyrod.h
$(BUILD)/bench/cycle: $(BUILD)/obj/bench/cycle.o $(BUILD)/obj/bench/baseline.o \
		$(BUILD)/obj/gen/cantools/gyrod.o $(BUILD)/obj/src/io/gyr_json.o $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

$(BUILD)/obj/tests/unit/test_baseline.o: CPPFLAGS += -Ibench
$(BUILD)/tests/test_baseline: $(BUILD)/obj/tests/unit/test_baseline.o $(BUILD)/obj/bench/baseline.o \
		$(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) -lcmocka

$(BENCH_IO_BIN): $(BUILD)/bench/%: $(BUILD)/obj/bench/%.o $(IO_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS)

# valgrind (callgrind and its client-request header) and rt-tests
# (cyclictest) are checked (and installed if missing) before the bench
# objects compile, so that bench/cycle.c sees <valgrind/callgrind.h>.
$(BENCH_BIN:$(BUILD)/bench/%=$(BUILD)/obj/bench/%.o): | bench-tools
bench-tools:
	@bench/tools.sh

bench-bin: $(BENCH_BIN) $(BUILD)/gyrod

bench: bench-bin
	@bench/run.sh $(BUILD) $(OUT)/bench
