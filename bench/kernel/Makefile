# bench/kernel/Makefile - the kernel benchmark, linked against build/lib/libskinlab.so.
#   make -C bench/kernel            -> build/bench/bench_kernel
#   make -C bench/kernel objects    compile only (no library needed)
# Warnings are errors, as for the library.
REPO := $(abspath ../..)
OUT := $(REPO)/build/bench
OBJ := $(OUT)/obj
LIBDIR ?= $(REPO)/build/lib
CC ?= cc
WARN := -Wall -Wextra -Wpedantic -Werror -Wshadow -Wconversion -Wsign-conversion -Wstrict-prototypes \
        -Wmissing-prototypes -Wcast-qual -Wvla -Wformat=2 -Wundef
CFLAGS ?= -O2 -g
ALL_CFLAGS := -std=c11 $(CFLAGS) $(WARN) -I$(REPO)/csrc/include -pthread
SRCS := main.c mesh.c stream.c check.c cpu.c util.c
OBJS := $(SRCS:%.c=$(OBJ)/%.o)
# bench_methods (BLEND, COR and the COR precompute): its own main, the shared mesh and stream code.
METHODS_OBJS := $(OBJ)/methods.o $(OBJ)/mesh.o $(OBJ)/stream.o $(OBJ)/util.o
# bench_flags (the block kernels per library build; bench/run.sh flags)
FLAGS_OBJS := $(OBJ)/flags.o $(OBJ)/mesh.o $(OBJ)/util.o
# bench_instr (one case under callgrind; bench/run.sh instructions): needs valgrind's headers, so not in `all`
INSTR_OBJS := $(OBJ)/instr.o $(OBJ)/mesh.o $(OBJ)/util.o
# bench_shapes (shape keys mixed, then skinned, against the same skin without keys).
SHAPES_OBJS := $(OBJ)/shapes.o $(OBJ)/mesh.o $(OBJ)/cpu.o $(OBJ)/util.o

.PHONY: all objects clean FORCE
all: $(OUT)/bench_kernel $(OUT)/bench_methods $(OUT)/bench_flags $(OUT)/bench_shapes
objects: $(OBJS) $(OBJ)/methods.o $(OBJ)/flags.o $(OBJ)/shapes.o

$(OBJ)/%.o: %.c bench.h $(REPO)/csrc/include/skinlab.h | $(OBJ)
	$(CC) $(ALL_CFLAGS) -DBENCH_CFLAGS='"$(CC) $(ALL_CFLAGS)"' -c $< -o $@

# Always relinked (it is cheap): the rpath names LIBDIR, which make cannot see change.
$(OUT)/bench_kernel: $(OBJS) $(LIBDIR)/libskinlab.so FORCE
	$(CC) $(ALL_CFLAGS) -o $@ $(OBJS) -L$(LIBDIR) -lskinlab -Wl,-rpath,$(LIBDIR) -lm

$(OUT)/bench_methods: $(METHODS_OBJS) $(LIBDIR)/libskinlab.so FORCE
	$(CC) $(ALL_CFLAGS) -o $@ $(METHODS_OBJS) -L$(LIBDIR) -lskinlab -Wl,-rpath,$(LIBDIR) -lm

$(OUT)/bench_flags: $(FLAGS_OBJS) $(LIBDIR)/libskinlab.so FORCE
	$(CC) $(ALL_CFLAGS) -o $@ $(FLAGS_OBJS) -L$(LIBDIR) -lskinlab -Wl,-rpath,$(LIBDIR) -lm

$(OUT)/bench_instr: $(INSTR_OBJS) $(LIBDIR)/libskinlab.so FORCE
	$(CC) $(ALL_CFLAGS) -o $@ $(INSTR_OBJS) -L$(LIBDIR) -lskinlab -Wl,-rpath,$(LIBDIR) -lm
$(OUT)/bench_shapes: $(SHAPES_OBJS) $(LIBDIR)/libskinlab.so FORCE
	$(CC) $(ALL_CFLAGS) -o $@ $(SHAPES_OBJS) -L$(LIBDIR) -lskinlab -Wl,-rpath,$(LIBDIR) -lm

$(OBJ):
	mkdir -p $@

FORCE:

clean:
	rm -rf $(OBJ) $(OUT)/bench_kernel
