# mk/lcm.mk - LCM message types and the LCM publisher (docs/lcm.md).
# Included by the main Makefile after its variables (BUILD, CC, CORE_LIB,
# IO_OBJ, PROG_SRC ...) are defined.
#
#   make lcm-gen    generate C for every lcmtypes/*.lcm into $(BUILD)/gen/lcmtypes/
#   make lcm        $(BUILD)/liblcmtypes.a (the generated C, relaxed flags)
#   make lcm-jar    $(BUILD)/gyrod-lcmtypes.jar (Java classes for lcm-spy)
#
# Type files: lcmtypes/<name>.lcm holds exactly one `struct <name>` of
# package gyrod, so lcm-gen writes gyrod_<name>.{c,h}.  Include the headers
# as "lcmtypes/gyrod_<name>.h" (CPPFLAGS has -I$(BUILD)/gen).  Generated code
# lives under $(BUILD) only and is never committed.

LCM_GEN     ?= lcm-gen
JAVAC       ?= javac
JAR         ?= jar
LCM_JAVA_CP ?= /usr/share/java/lcm.jar

LCM_CFLAGS  ?= $(shell pkg-config --cflags lcm)
LCM_LIBS    ?= $(shell pkg-config --libs lcm)

LCM_SRC     := $(sort $(wildcard lcmtypes/*.lcm))
LCM_GEN_DIR := $(BUILD)/gen/lcmtypes
LCM_GEN_C   := $(LCM_SRC:lcmtypes/%.lcm=$(LCM_GEN_DIR)/gyrod_%.c)
LCM_GEN_H   := $(LCM_SRC:lcmtypes/%.lcm=$(LCM_GEN_DIR)/gyrod_%.h)
LCM_OBJ     := $(LCM_SRC:lcmtypes/%.lcm=$(BUILD)/obj/lcmtypes/gyrod_%.o)
LCM_LIB     := $(BUILD)/liblcmtypes.a
LCM_JAR     := $(BUILD)/gyrod-lcmtypes.jar

# lcm-gen's C does not pass the project warnings: plain flags, no -Werror.
LCM_GEN_CFLAGS ?= -O2 -g -std=gnu11 -w

# Objects that may include generated headers wait for them (order-only; the
# -MMD .d files then track the real dependencies).  Core objects never do.
LCM_USER_OBJ := $(IO_OBJ) $(PROG_SRC:%.c=$(BUILD)/obj/%.o) \
                $(BUILD)/obj/tests/unit/test_lcm_memq.o $(BUILD)/obj/tests/unit/test_replay.o \
                $(BUILD)/obj/tests/unit/test_flightlog.o $(BUILD)/obj/tests/unit/test_configmsg.o
# Programs that link the publisher.
LCM_PROGS ?= $(BUILD)/gyrod $(BUILD)/gyrosim

.PHONY: lcm-gen lcm lcm-jar
lcm-gen: $(LCM_GEN_C) $(LCM_GEN_H)
lcm: $(LCM_LIB)
lcm-jar: $(LCM_JAR)

# One .lcm -> one .c + one .h (a grouped pattern rule).
$(LCM_GEN_DIR)/gyrod_%.c $(LCM_GEN_DIR)/gyrod_%.h: lcmtypes/%.lcm
	@mkdir -p $(LCM_GEN_DIR)
	$(LCM_GEN) -c --c-cpath $(LCM_GEN_DIR) --c-hpath $(LCM_GEN_DIR) --cinclude lcmtypes $<
	@test -f $(LCM_GEN_DIR)/gyrod_$*.c -a -f $(LCM_GEN_DIR)/gyrod_$*.h || \
	  { echo "$<: expected package gyrod and struct $* (one struct per file)" >&2; exit 1; }
	@touch $(LCM_GEN_DIR)/gyrod_$*.c $(LCM_GEN_DIR)/gyrod_$*.h

$(BUILD)/obj/lcmtypes/gyrod_%.o: $(LCM_GEN_DIR)/gyrod_%.c $(LCM_GEN_DIR)/gyrod_%.h
	@mkdir -p $(dir $@)
	$(CC) $(LCM_GEN_CFLAGS) $(LCM_CFLAGS) -I$(BUILD)/gen -c $< -o $@

$(LCM_LIB): $(LCM_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	$(AR) rcs $@ $^

# Java classes for lcm-spy: lcm-gen --java, javac against lcm.jar, one jar.
$(LCM_JAR): $(LCM_SRC)
	rm -rf $(BUILD)/gen/java $(BUILD)/obj/java
	@mkdir -p $(BUILD)/gen/java $(BUILD)/obj/java
	$(LCM_GEN) --java --jpath $(BUILD)/gen/java $(LCM_SRC)
	$(JAVAC) -nowarn -cp $(LCM_JAVA_CP) -d $(BUILD)/obj/java \
	  $$(find $(BUILD)/gen/java -name '*.java' | sort)
	$(JAR) cf $@ -C $(BUILD)/obj/java .

$(LCM_USER_OBJ): | $(LCM_GEN_H)

# The publisher needs liblcm's compile flags (harmless if they are empty).
$(BUILD)/obj/src/io/gyr_lcm.o $(BUILD)/obj/tests/unit/test_lcm_memq.o \
$(BUILD)/obj/src/io/gyr_flightlog.o $(BUILD)/obj/tests/unit/test_flightlog.o \
$(BUILD)/obj/src/io/gyr_configmsg.o $(BUILD)/obj/tests/unit/test_configmsg.o \
$(BUILD)/obj/tests/unit/test_replay.o: CPPFLAGS += $(LCM_CFLAGS)

# Programs linking libgyrio.a link the generated types and liblcm after it
# (prerequisites of the rule with the recipe come first in $^).
$(LCM_PROGS): $(LCM_LIB)
$(LCM_PROGS): LDLIBS += $(LCM_LIBS)

# The ring test runs two threads.
$(BUILD)/tests/test_ring: LDLIBS += -pthread

# The memq test publishes through gyr_lcm.o and liblcm (explicit rule: it
# takes precedence over the main Makefile's core-only test pattern rule).
$(BUILD)/tests/test_lcm_memq: $(BUILD)/obj/tests/unit/test_lcm_memq.o \
		$(BUILD)/obj/src/io/gyr_lcm.o $(BUILD)/obj/src/io/gyr_flightlog.o $(LCM_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) $(LCM_LIBS) -lcmocka

# GYROD_CONFIG: built, encoded, written to a log, found and loaded back.
$(BUILD)/tests/test_configmsg: $(BUILD)/obj/tests/unit/test_configmsg.o \
		$(BUILD)/obj/src/io/gyr_configmsg.o $(LCM_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) $(LCM_LIBS) -lcmocka

# gyrod's own log: files in a temporary directory, failures made real
# (a file as the directory, RLIMIT_FSIZE), read back with liblcm.
$(BUILD)/tests/test_flightlog: $(BUILD)/obj/tests/unit/test_flightlog.o \
		$(BUILD)/obj/src/io/gyr_flightlog.o $(LCM_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) $(LCM_LIBS) -lcmocka

# The replay test writes a log as gyrod does and replays it (gyr_replay.o,
# gyr_telemetry.o, the generated types and liblcm's eventlog).
$(BUILD)/tests/test_replay: $(BUILD)/obj/tests/unit/test_replay.o \
		$(BUILD)/obj/src/io/gyr_replay.o $(BUILD)/obj/src/io/gyr_telemetry.o \
		$(BUILD)/obj/src/io/gyr_lcm.o $(BUILD)/obj/src/io/gyr_flightlog.o \
		$(BUILD)/obj/src/io/gyr_json.o $(LCM_LIB) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ -o $@ $(LDLIBS) $(LCM_LIBS) -pthread -lcmocka
