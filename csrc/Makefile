# csrc/Makefile - libskinlab and its test, sanitizer and fuzz builds. Everything goes to build/ at the repo top.
#   make -C csrc lib          build/lib/libskinlab.so
#   make -C csrc test         build/tests/test_skinlab (plain, links the shared library)
#   make -C csrc test-asan    build/tests/test_skinlab_asan (library sources + tests, ASan + UBSan)
#   make -C csrc fuzz         build/tests/fuzz_skinlab (clang libFuzzer + ASan + UBSan)
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
BUILD := $(ROOT)/build
SRC := $(ROOT)/csrc/src
INC := $(ROOT)/csrc/include

CC ?= cc
CLANG ?= clang
WARN := -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror
BASE := -std=c11 -D_POSIX_C_SOURCE=200809L -fPIC -fvisibility=hidden -pthread -I$(INC) $(WARN)
CFLAGS_LIB := $(BASE) -O2
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
LIBS := -lm -pthread

SOURCES := $(wildcard $(SRC)/*.c)
HEADERS := $(wildcard $(SRC)/*.h) $(INC)/skinlab.h
OBJ := $(patsubst $(SRC)/%.c,$(BUILD)/obj/%.o,$(SOURCES))
LIB := $(BUILD)/lib/libskinlab.so
TEST_SRC := $(ROOT)/tests/c/test_skinlab.c
FUZZ_SRC := $(ROOT)/tests/fuzz/fuzz_skinlab.c
METHODS_SRC := $(ROOT)/tests/c/test_methods.c

.PHONY: all lib test test-asan fuzz clean
all: lib
lib: $(LIB)
test: $(BUILD)/tests/test_skinlab $(BUILD)/tests/test_methods
test-asan: $(BUILD)/tests/test_skinlab_asan $(BUILD)/tests/test_methods_asan
fuzz: $(BUILD)/tests/fuzz_skinlab

$(BUILD)/obj/%.o: $(SRC)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_LIB) -c $< -o $@

$(LIB): $(OBJ)
	@mkdir -p $(dir $@)
	$(CC) -shared -o $@ $(OBJ) $(LIBS) -Wl,-z,defs -Wl,-soname,libskinlab.so

$(BUILD)/tests/test_skinlab: $(TEST_SRC) $(ROOT)/tests/c/check.h $(LIB) $(INC)/skinlab.h
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -pthread -I$(INC) $(WARN) $(TEST_SRC) -o $@ \
	  -L$(BUILD)/lib -lskinlab -Wl,-rpath,$(BUILD)/lib $(LIBS)

$(BUILD)/tests/test_skinlab_asan: $(TEST_SRC) $(ROOT)/tests/c/check.h $(SOURCES) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(BASE) -O1 -g $(SAN) $(TEST_SRC) $(SOURCES) -o $@ $(LIBS)

# BLEND and COR (tests/c/test_methods.c), built like the two above.
$(BUILD)/tests/test_methods: $(METHODS_SRC) $(ROOT)/tests/c/check.h $(LIB) $(INC)/skinlab.h
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -pthread -I$(INC) $(WARN) $(METHODS_SRC) -o $@ \
	  -L$(BUILD)/lib -lskinlab -Wl,-rpath,$(BUILD)/lib $(LIBS)

$(BUILD)/tests/test_methods_asan: $(METHODS_SRC) $(ROOT)/tests/c/check.h $(SOURCES) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(BASE) -O1 -g $(SAN) $(METHODS_SRC) $(SOURCES) -o $@ $(LIBS)

$(BUILD)/tests/fuzz_skinlab: $(FUZZ_SRC) $(SOURCES) $(HEADERS)
	@mkdir -p $(dir $@)
	$(CLANG) $(BASE) -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all $(FUZZ_SRC) $(SOURCES) \
	  -o $@ $(LIBS)

clean:
	rm -rf $(BUILD)/obj $(LIB) $(BUILD)/tests
