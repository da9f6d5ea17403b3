/* stm32f4_port: what the port's main shares with its startup code: the boot block (kept in
 * SRAM across resets: the launch mode an emulator may set, the record of the last crash)
 * and the crash report. */
#ifndef STM32F4_PORT_H
#define STM32F4_PORT_H

#include <stdint.h>
#include "stride_link.h"

/* Launch mode word at 0x20000000: STM32F4_MODE_MAGIC | flags. QEMU writes it with
 * `-device loader,addr=0x20000000,data=...,data-len=4`; on a board it is whatever SRAM
 * held, which never carries the magic, so the board always starts in real time. */
#define STM32F4_MODE_MAGIC 0x53540000u
#define STM32F4_MODE_LOCKSTEP 0x1u /* the tick waits for the bus cycle (simulation) */
#define STM32F4_MODE_BENCH 0x2u    /* instruction counts per stage on the console */
#define STM32F4_MODE_CRASH 0x4u    /* test only: fault on purpose once the bus has booted */
#define STM32F4_MODE_STACK 0x8u    /* test only: run the stack into its guard after boot */

#define STM32F4_CRASH_MAGIC 0xDEADFA17u

typedef struct {
    uint32_t mode;
    uint32_t crash_magic; /* STM32F4_CRASH_MAGIC: the fields below describe the last reset */
    uint32_t crash_cause, crash_fsr, crash_pc;
    uint32_t reserved[11];
} stm32f4_boot_block;

extern stm32f4_boot_block stm32f4_boot;

/* The stack's high-water mark: the reset handler paints the stack (8 KiB above .bss) with
 * this word, and the deepest word no longer holding it is as far as the stack has reached.
 * Bytes used so far, from the top; a scan of the unused part (some thousand loads). The
 * stack's lowest STM32F4_STACK_GUARD bytes are an MPU region nothing may touch: an
 * overflow faults there (MemManage, reported as every fault is) instead of running on into
 * .bss; stm32f4_stack_size is what lies above it. */
#define STM32F4_STACK_PAINT 0xA5C3A5C3u
#define STM32F4_STACK_GUARD 32u
uint32_t stm32f4_stack_peak(void);
uint32_t stm32f4_stack_size(void);

/* From the fault handler: CrashReport on every link and the console, record for the next boot. */
void stm32f4_report_crash(uint8_t cause, uint32_t fsr, uint32_t pc);

#endif
