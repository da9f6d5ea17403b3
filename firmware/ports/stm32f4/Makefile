# STM32F4 port: cross-builds the firmware image with Debian's gcc-arm-none-eabi (newlib for
# memcpy/memset and libm's float functions). The same firmware/core, drivers, app and default
# model as the POSIX build; only this folder differs. Called by the top-level `make firmware`.
#   make -C firmware/ports/stm32f4 OUT=build/stm32f4   -> OUT/stride_fw.elf, .bin, .map
# and the bench image OUT/stride_fw_bench.elf (.map): the same plus the per-stage instruction
# probe (firmware/bench/stride_tick_probe, linked with --wrap), run by `make bench` in QEMU
# only; kept apart so the shipped image's flash and RAM figures carry no bench code.
OUT ?= ../../../build/stm32f4
FW  := ../..
CC  := arm-none-eabi-gcc
OBJCOPY := arm-none-eabi-objcopy
MODEL ?= ref_biped

ARCH   := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
# -funroll-loops: the kinematics and dynamics are short fixed loops (3-vectors, 6 leg joints);
# unrolled, the tick takes about 11 % fewer instructions for some 30 KB more flash.
# -ffp-contract=fast: a*b+c becomes one VFMA (the M4F's fused multiply-add, rounded once, so
# as exact or more than the two operations). C11 mode would keep them apart; contracted, the
# walking tick takes about 10 % fewer instructions. Results differ from the host build's only
# in float rounding (test_stm32f4_image walks both builds side by side). Nothing is reassociated.
CFLAGS := $(ARCH) -std=c11 -O2 -funroll-loops -ffp-contract=fast -g -ffunction-sections -fdata-sections -fno-math-errno -fsingle-precision-constant \
          -Wall -Wextra -Werror -Wshadow -Wdouble-promotion \
          -I. -I$(FW)/core -I$(FW)/drivers -I$(FW)/hal -I$(FW)/app
LDFLAGS := $(ARCH) -T stm32f405.ld -nostartfiles --specs=nano.specs --specs=nosys.specs \
           -Wl,--gc-sections -Wl,-Map=$(OUT)/stride_fw.map -Wl,--print-memory-usage

PORT_SRCS := $(wildcard *.c)
FW_SRCS := $(wildcard $(FW)/core/*.c) $(wildcard $(FW)/drivers/*.c) $(wildcard $(FW)/app/*.c) $(FW)/models/$(MODEL).c
OBJS := $(patsubst %.c,$(OUT)/obj/port/%.o,$(PORT_SRCS)) $(patsubst $(FW)/%.c,$(OUT)/obj/%.o,$(FW_SRCS))

BENCH_OBJS := $(filter-out $(OUT)/obj/port/main.o,$(OBJS)) $(OUT)/obj/bench/main_bench.o $(OUT)/obj/bench/stride_tick_probe.o
WRAPS := $(FW)/bench/stride_tick_probe.wrap

all: $(OUT)/stride_fw.bin $(OUT)/stride_fw_bench.elf

# every object depends on this Makefile too: a change of flags rebuilds the image

$(OUT)/obj/%.o: $(FW)/%.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -MMD -c $< -o $@

$(OUT)/obj/port/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -MMD -c $< -o $@

$(OUT)/obj/bench/main_bench.o: main.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -DSTM32F4_BENCH -I$(FW)/bench -MMD -c $< -o $@

# the probe reads TIM5 inline (stm32f4_ticks), not through its now() pointer: a call per
# reading would count inside the stages it measures
$(OUT)/obj/bench/stride_tick_probe.o: $(FW)/bench/stride_tick_probe.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -I$(FW)/bench -include stm32f4_board.h -DSTRIDE_PROBE_CLOCK=stm32f4_ticks -MMD -c $< -o $@

$(OUT)/stride_fw.elf: $(OBJS) stm32f405.ld
	$(CC) $(LDFLAGS) $(OBJS) -lm -o $@

$(OUT)/stride_fw_bench.elf: $(BENCH_OBJS) stm32f405.ld $(WRAPS)
	$(CC) $(subst stride_fw.map,stride_fw_bench.map,$(LDFLAGS)) @$(WRAPS) $(BENCH_OBJS) -lm -o $@

$(OUT)/stride_fw.bin: $(OUT)/stride_fw.elf
	$(OBJCOPY) -O binary $< $@

-include $(OBJS:.o=.d) $(BENCH_OBJS:.o=.d)
.PHONY: all
