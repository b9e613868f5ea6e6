# The TowrISIR controller as Cortex-M7 firmware, run under qemu-system-arm (mps2-an500, semihosting).
#   make -C examples/cortex_m7 run    build (below) and run it; exits with the firmware's status
#   make -C examples/cortex_m7        build/firmware.elf only, with its size report
# Everything goes in build/ (BUILD=... elsewhere): libtowr_isir_wbc.a from generated_c/towr_isir with that
# folder's own Makefile (`make static`, the embedded build of the README), the states from states.py, the
# firmware objects, firmware.elf and firmware.map.
HERE     := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
REPO     := $(abspath $(HERE)/../..)
GEN      := $(REPO)/generated_c/towr_isir
RUNTIME  := $(REPO)/runtime_c
BUILD    ?= $(HERE)/build
LIBDIR   := $(BUILD)/lib
PYTHON   ?= $(REPO)/.venv/bin/python
# recorded states per stance set (two sets): 4 gives 8 ticks
PER_SET  ?= 4
JOBS     ?= 2
CC       := arm-none-eabi-gcc
SIZE     := arm-none-eabi-size
QEMU     := qemu-system-arm
M7_FLAGS := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard
# the library's flags: those of the README's Cortex-M7 line (the cross tests' too)
LIB_CFLAGS := -std=c99 -O2 $(M7_FLAGS)
# qemu's virtual clock: 2^ICOUNT_SHIFT ns per instruction; main.c turns SysTick counts into instructions
ICOUNT_SHIFT := 7
CFLAGS   := -std=c99 -O2 -Wall -Wextra -pedantic $(M7_FLAGS) -ffunction-sections -fdata-sections \
            -DQEMU_ICOUNT_SHIFT=$(ICOUNT_SHIFT) -I$(GEN) -I$(RUNTIME)/include
LDFLAGS  := $(M7_FLAGS) -specs=nano.specs -nostartfiles -T $(HERE)/m7.ld -Wl,--gc-sections \
            -Wl,-Map=$(BUILD)/firmware.map
LIB      := $(LIBDIR)/libtowr_isir_wbc.a
OBJS     := $(BUILD)/startup.o $(BUILD)/main.o $(BUILD)/semihost.o $(BUILD)/states.o

.PHONY: all run lib clean
all: $(BUILD)/firmware.elf

run: $(BUILD)/firmware.elf
	$(QEMU) -M mps2-an500 -nographic -semihosting-config enable=on,target=native \
	  -icount shift=$(ICOUNT_SHIFT) -kernel $< 2>&1 < /dev/null

# The generated folder's own Makefile decides what to rebuild (kernels, step, runtime); its objects and
# libraries go in $(LIBDIR), none in generated_c.
lib:
	@$(MAKE) --no-print-directory -s -j$(JOBS) -C $(GEN) static STATIC_DIR=$(LIBDIR) CC=$(CC) \
	  CFLAGS="$(LIB_CFLAGS)" RUNTIME=$(RUNTIME)
$(LIB): lib

$(BUILD):
	@mkdir -p $@

$(BUILD)/states.bin: $(HERE)/states.py | $(BUILD)
	@echo "  PY  states.py -> $@"
	@cd $(REPO) && $(PYTHON) $(HERE)/states.py $@ $(PER_SET)

$(BUILD)/states.o: $(HERE)/states.S $(BUILD)/states.bin
	@echo "  AS  $<"
	@$(CC) $(M7_FLAGS) -Wa,-I$(BUILD) -c $< -o $@

$(BUILD)/startup.o: $(HERE)/startup.S | $(BUILD)
	@echo "  AS  $<"
	@$(CC) $(M7_FLAGS) -c $< -o $@

$(BUILD)/%.o: $(HERE)/%.c $(HERE)/semihost.h $(GEN)/towr_isir_wbc.h | $(BUILD)
	@echo "  CC  $<"
	@$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/firmware.elf: $(OBJS) $(LIB) $(HERE)/m7.ld
	@echo "  LD  $@"
	@$(CC) $(LDFLAGS) $(OBJS) $(LIB) -lm -o $@
	@$(SIZE) $@
	@$(SIZE) -A -x $@ | grep -E '^(section|\.vectors|\.text|\.ARM|\.stack|\.data|\.bss|\.dtcm_work|\.axi_work) '

clean:
	rm -rf $(BUILD)
