/* stm32f4_board: clocks, pins, timers, watchdog and reset of an STM32F405/407 controller
 * board. The port's other modules (UART, CAN, main) call these; nothing above ports/ does.
 *
 * Clocks: HSE (STM32_HSE_HZ, default 8 MHz) through the PLL to 168 MHz, APB1 42 MHz, APB2
 * 84 MHz; HSI-fed PLL when the crystal does not start. Every wait on a ready bit is bounded,
 * so a board (or an emulator) without the bit still boots, and says so.
 *
 * Time: TIM2 (32-bit) counts microseconds, TIM5 (32-bit) counts timer-clock ticks for the
 * instruction budget, TIM3 raises the control tick interrupt. Under QEMU's netduinoplus2 the
 * RCC is not modelled (reads 0) and the timers run from a fixed 1 GHz virtual clock: the
 * board detects that (HSIRDY reads 0, impossible on silicon) and sets the prescalers for it. */
#ifndef STM32F4_BOARD_H
#define STM32F4_BOARD_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    bool emulated;          /* RCC reads 0: QEMU's netduinoplus2 */
    bool hse_ok, pll_ok;
    uint32_t sysclk_hz, apb1_hz, apb2_hz;
    uint32_t timer_hz;      /* input clock of TIM2..TIM5 */
    uint32_t reset_flags;   /* RCC_CSR at boot (IWDGRSTF bit 29, SFTRSTF 28, PORRSTF 27, PINRSTF 26) */
} stm32f4_clocks;

extern stm32f4_clocks stm32f4_clk;

void stm32f4_board_init(void);          /* clocks, pins, TIM2/TIM5 free-running */
uint32_t stm32f4_now_us(void);          /* TIM2: wraps at 2^32 us */
static inline uint32_t stm32f4_ticks(void) { return *(volatile uint32_t *)(uintptr_t)0x40000C24u; } /* TIM5 CNT */
void stm32f4_tick_start(uint32_t period_us); /* TIM3 update interrupt every period */
void stm32f4_tick_stop(void);
extern volatile uint32_t stm32f4_tick_pending; /* set by the TIM3 interrupt, cleared by main */
void stm32f4_bus_dir(bool tx);          /* servo bus direction pin (PA8): high drives the line */
void stm32f4_iwdg_start(uint32_t timeout_ms);
void stm32f4_iwdg_kick(void);
void stm32f4_irq_enable(int irq, uint8_t priority);
__attribute__((noreturn)) void stm32f4_reset(void);

/* Interrupts masked and unmasked (PRIMASK). A host build of the port's ring code (its unit
 * test, firmware/tests/test_stm32f4_uart.c) has no interrupts: there only the compiler
 * barrier remains. */
#if defined(__arm__)
#define STM32F4_PRIMASK_ASM(insn) __asm volatile(insn ::: "memory")
#else
#define STM32F4_PRIMASK_ASM(insn) __asm volatile("" ::: "memory")
#endif
static inline void stm32f4_irq_off(void) { STM32F4_PRIMASK_ASM("cpsid i"); }
static inline void stm32f4_irq_on(void) { STM32F4_PRIMASK_ASM("cpsie i"); }

#endif
