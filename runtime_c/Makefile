# runtime_c — hand-written C99 runtime (QP solver, tick). Builds every src/*.c into
#   build/libwbcrt.so and build/libwbcrt.a
# Extra targets (used by tests/runtime/test_qp.py):
#   clang     compile the sources with clang, warnings as errors
#   cross     compile the sources with arm-none-eabi-gcc (Cortex-M7, FPv5-D16) and aarch64 gcc
#   float     compile the sources in single precision (-DWBC_REAL=float), -Wdouble-promotion as an error
#   ctest     build and run the C test driver
#   asan      build and run the C test driver with AddressSanitizer + UBSan (clang)
#   asan-lib  build/libwbcrt_asan.so: the library with ASan + UBSan (for ctypes tests)
#   valgrind  run the C test driver under valgrind (memcheck, errors are fatal)
#   fuzz      build the libFuzzer harness (clang) and run it FUZZ_SECONDS seconds
#   clean

CC      ?= cc
CLANG   ?= clang
ARMCC   ?= arm-none-eabi-gcc
A64CC   ?= aarch64-linux-gnu-gcc
WARN    := -std=c99 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wno-sign-conversion
CFLAGS  ?= -O2
CFLAGS  += $(WARN) -Iinclude
ARMFLAGS := -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
SANFLAGS := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
FUZZ_SECONDS ?= 20

SRC   := $(wildcard src/*.c)
HDR   := $(wildcard include/*.h src/*.h)
OBJ   := $(patsubst src/%.c,build/obj/%.o,$(SRC))
TESTS := tests/test_qp_c.c

.PHONY: all clang cross float ctest asan asan-lib valgrind fuzz clean

all: build/libwbcrt.so build/libwbcrt.a

build/obj/%.o: src/%.c $(HDR)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -fPIC -c $< -o $@

build/libwbcrt.so: $(OBJ)
	$(CC) -shared -o $@ $(OBJ) -lm

build/libwbcrt.a: $(OBJ)
	rm -f $@
	ar rcs $@ $(OBJ)

clang: $(SRC) $(HDR)
	@mkdir -p build/clang
	@for f in $(SRC); do echo "$(CLANG) $$f"; \
	  $(CLANG) -O2 $(WARN) -Iinclude -c $$f -o build/clang/$$(basename $$f .c).o || exit 1; done

cross: $(SRC) $(HDR)
	@mkdir -p build/arm build/aarch64
	@for f in $(SRC); do echo "$(ARMCC) $$f"; \
	  $(ARMCC) -O2 $(WARN) $(ARMFLAGS) -Iinclude -c $$f -o build/arm/$$(basename $$f .c).o || exit 1; done
	@if command -v $(A64CC) >/dev/null 2>&1; then for f in $(SRC); do echo "$(A64CC) $$f"; \
	  $(A64CC) -O2 $(WARN) -Iinclude -c $$f -o build/aarch64/$$(basename $$f .c).o || exit 1; done; fi

float: $(SRC) $(HDR)
	@for f in $(SRC); do echo "$(CC) -DWBC_REAL=float $$f"; \
	  $(CC) -O2 $(WARN) -Wdouble-promotion -DWBC_REAL=float -Iinclude -fsyntax-only $$f || exit 1; done

build/test_qp_c: $(TESTS) $(SRC) $(HDR)
	@mkdir -p build
	$(CC) -O2 -g $(WARN) -Iinclude $(TESTS) $(SRC) -o $@ -lm

ctest: build/test_qp_c
	./build/test_qp_c

build/test_qp_c_asan: $(TESTS) $(SRC) $(HDR)
	@mkdir -p build
	$(CLANG) $(SANFLAGS) $(WARN) -Iinclude $(TESTS) $(SRC) -o $@ -lm

asan: build/test_qp_c_asan
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	  ./build/test_qp_c_asan

asan-lib: build/libwbcrt_asan.so

build/libwbcrt_asan.so: $(SRC) $(HDR)
	@mkdir -p build
	$(CLANG) $(SANFLAGS) $(WARN) -Iinclude -fPIC -shared $(SRC) -o $@ -lm

valgrind: build/test_qp_c
	valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=all -q ./build/test_qp_c

build/fuzz_qp: tests/fuzz_qp.c $(SRC) $(HDR)
	@mkdir -p build
	$(CLANG) -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	  -std=c99 -Wall -Wextra -Werror -Iinclude tests/fuzz_qp.c $(SRC) -o $@ -lm

fuzz: build/fuzz_qp
	@mkdir -p build/fuzz_corpus
	./build/fuzz_qp -max_total_time=$(FUZZ_SECONDS) -max_len=4096 -timeout=5 -rss_limit_mb=1024 \
	  -print_final_stats=1 build/fuzz_corpus tests/fuzz_regressions

clean:
	rm -rf build
