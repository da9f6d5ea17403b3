/* stm32f4_startup: vector table, reset (copy .data, clear .bss, paint the stack for its
 * high-water mark, FPU on, main) and the fault handlers. A fault is reported before the
 * board resets: a CrashReport frame written straight to the host link USART (and CAN when it
 * is up), a line on the console, and a record in the boot block that the next boot reports
 * again (after_reset = 1). */
#include <stdint.h>
#include <string.h>
#include "stm32f4_board.h"
#include "stm32f4_port.h"
#include "stm32f4_regs.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;
int main(void);

void Reset_Handler(void)
{
    SCB_CPACR |= 0xFu << 20; /* CP10, CP11: the FPU, before any float instruction */
    __asm volatile("dsb\n isb");
    memcpy(&_sdata, &_sidata, (size_t)((char *)&_edata - (char *)&_sdata));
    memset(&_sbss, 0, (size_t)((char *)&_ebss - (char *)&_sbss));
    /* the stack below this frame (64 bytes kept clear of it) painted for stm32f4_stack_peak */
    uint32_t *sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    for (volatile uint32_t *w = &_sstack; w < sp - 16; w++) *w = STM32F4_STACK_PAINT;
    /* the guard: region 0, the stack's lowest 32 bytes, no access (privileged included) */
    MPU_RNR = 0;
    MPU_RBAR = (uint32_t)(uintptr_t)&_sstack;
    MPU_RASR = (1u << 28) | (0u << 24) | (4u << 1) | 1u;
    MPU_CTRL = (1u << 2) | 1u;
    __asm volatile("dsb\n isb");
    SCB_SHCSR |= 7u << 16;   /* MemManage, BusFault, UsageFault get their own handlers */
    main();
    stm32f4_reset();
}

uint32_t stm32f4_stack_peak(void)
{
    const volatile uint32_t *w = &_sstack + STM32F4_STACK_GUARD / 4u; /* the guard faults if read */
    while (w < &_estack && *w == STM32F4_STACK_PAINT) w++;
    return (uint32_t)((const char *)&_estack - (const char *)w);
}

uint32_t stm32f4_stack_size(void)
{
    return (uint32_t)((const char *)&_estack - (const char *)&_sstack) - STM32F4_STACK_GUARD;
}

/* The faulting PC (from the frame the hardware stacked) and the exception number. */
void stm32f4_fault(uint32_t pc, uint32_t exc)
{
    uint32_t cfsr = SCB_CFSR;
    uint8_t cause = exc == 2 ? STRIDE_CRASH_NMI
                  : exc == 4 ? STRIDE_CRASH_MEM_MANAGE
                  : exc == 5 ? STRIDE_CRASH_BUS_FAULT
                  : exc == 6 ? STRIDE_CRASH_USAGE_FAULT : STRIDE_CRASH_HARD_FAULT;
    uint32_t fsr = (cfsr & 0xFFFFu) | (((cfsr >> 16) & 0xFu) << 16) | (((cfsr >> 24) & 0x3u) << 20);
    stm32f4_report_crash(cause, fsr, pc);
    stm32f4_reset();
}

/* Which stack the frame is on (EXC_RETURN bit 2); the MPU off, so that a frame the guard
 * refused can still be read (it holds what the stack there held: a stack overflow's PC is
 * not known); its PC; then C on a fresh stack from the top, since the old one may be what
 * ran out. Nothing is pushed before that: this function is naked. */
__attribute__((naked)) void stm32f4_fault_entry(void)
{
    __asm volatile("tst lr, #4\n"
                   "ite eq\n"
                   "mrseq r0, msp\n"
                   "mrsne r0, psp\n"
                   "movw r2, #0xED94\n"
                   "movt r2, #0xE000\n"
                   "movs r3, #0\n"
                   "str r3, [r2]\n" /* MPU_CTRL = 0 */
                   "dsb\n"
                   "isb\n"
                   "ldr r0, [r0, #24]\n"
                   "movw r2, #:lower16:_estack\n"
                   "movt r2, #:upper16:_estack\n"
                   "mov sp, r2\n"
                   "mrs r1, ipsr\n"
                   "ubfx r1, r1, #0, #9\n"
                   "b stm32f4_fault\n");
}

void Default_Handler(void)
{
    for (;;) {
    }
}

#define WEAK_IRQ(name) void name(void) __attribute__((weak, alias("Default_Handler")))
WEAK_IRQ(SVC_Handler);
WEAK_IRQ(PendSV_Handler);
WEAK_IRQ(SysTick_Handler);
WEAK_IRQ(TIM3_IRQHandler);
WEAK_IRQ(USART1_IRQHandler);
WEAK_IRQ(USART2_IRQHandler);
WEAK_IRQ(USART3_IRQHandler);
WEAK_IRQ(CAN1_RX0_IRQHandler);

#define N_IRQ 82
typedef void (*vector)(void);
__attribute__((section(".isr_vector"), used)) static const vector vectors[16 + N_IRQ] = {
    [0] = (vector)&_estack,
    [1] = Reset_Handler,
    [2] = stm32f4_fault_entry,  /* NMI */
    [3] = stm32f4_fault_entry,  /* HardFault */
    [4] = stm32f4_fault_entry,  /* MemManage */
    [5] = stm32f4_fault_entry,  /* BusFault */
    [6] = stm32f4_fault_entry,  /* UsageFault */
    [11] = SVC_Handler,
    [14] = PendSV_Handler,
    [15] = SysTick_Handler,
    [16 + IRQ_CAN1_RX0] = CAN1_RX0_IRQHandler,
    [16 + IRQ_TIM3] = TIM3_IRQHandler,
    [16 + IRQ_USART1] = USART1_IRQHandler,
    [16 + IRQ_USART2] = USART2_IRQHandler,
    [16 + IRQ_USART3] = USART3_IRQHandler,
};
