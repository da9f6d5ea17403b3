/* stm32f4_board: clocks, pins, timers, watchdog, reset (see stm32f4_board.h). */
#include "stm32f4_board.h"
#include "stm32f4_regs.h"

#ifndef STM32_HSE_HZ
#define STM32_HSE_HZ 8000000u
#endif
#define READY_WAIT 200000u /* loop passes for a ready bit: milliseconds on silicon */

stm32f4_clocks stm32f4_clk;
volatile uint32_t stm32f4_tick_pending;

static bool wait_bit(volatile uint32_t *reg, uint32_t bit)
{
    for (uint32_t i = 0; i < READY_WAIT; i++)
        if (*reg & bit) return true;
    return false;
}

static void clocks_init(void)
{
    stm32f4_clocks *k = &stm32f4_clk;
    k->reset_flags = RCC_CSR;
    RCC_CSR |= RCC_CSR_RMVF;
    k->emulated = (RCC_CR & 2u) == 0u; /* HSIRDY is 1 on any running silicon */
    k->sysclk_hz = 16000000u;          /* HSI after reset */
    k->apb1_hz = k->apb2_hz = 16000000u;
    if (!k->emulated) {
        RCC_CR |= RCC_CR_HSEON;
        k->hse_ok = wait_bit(&RCC_CR, RCC_CR_HSERDY);
        uint32_t in_hz = k->hse_ok ? STM32_HSE_HZ : 16000000u;
        uint32_t pllm = in_hz / 1000000u;          /* 1 MHz VCO input */
        /* VCO 336 MHz; P = 2 -> 168 MHz; Q = 7 -> 48 MHz (USB, SDIO) */
        RCC_PLLCFGR = pllm | (336u << 6) | (0u << 16) | ((k->hse_ok ? 1u : 0u) << 22) | (7u << 24);
        RCC_CR |= RCC_CR_PLLON;
        k->pll_ok = wait_bit(&RCC_CR, RCC_CR_PLLRDY);
        if (k->pll_ok) {
            FLASH_ACR = (1u << 8) | (1u << 9) | (1u << 10) | 5u; /* prefetch, I/D cache, 5 wait states */
            RCC_CFGR = (5u << 10) | (4u << 13);        /* APB1 = HCLK/4, APB2 = HCLK/2 */
            RCC_CFGR |= 2u;                            /* SYSCLK = PLL */
            for (uint32_t i = 0; i < READY_WAIT && ((RCC_CFGR >> 2) & 3u) != 2u; i++) {
            }
            k->sysclk_hz = 168000000u;
            k->apb1_hz = 42000000u;
            k->apb2_hz = 84000000u;
        }
    }
    /* timers on APB1 run at twice the bus clock when it is divided */
    k->timer_hz = k->emulated ? 1000000000u : (k->apb1_hz == k->sysclk_hz ? k->apb1_hz : 2u * k->apb1_hz);
}

static void pin_af(uint32_t port, int pin, int af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (2u << (2 * pin));
    GPIO_OSPEEDR(port) |= 3u << (2 * pin);
    volatile uint32_t *afr = pin < 8 ? &GPIO_AFRL(port) : &GPIO_AFRH(port);
    int s = 4 * (pin & 7);
    *afr = (*afr & ~(15u << s)) | ((uint32_t)af << s);
}

static void pins_init(void)
{
    RCC_AHB1ENR |= 3u;                                 /* GPIOA, GPIOB */
    RCC_APB1ENR |= (1u << 0) | (1u << 1) | (1u << 3) | (1u << 17) | (1u << 18) | (1u << 25); /* TIM2,3,5 USART2,3 CAN1 */
    RCC_APB2ENR |= 1u << 4;                            /* USART1 */
    pin_af(GPIOA_BASE, 9, 7);                          /* USART1 TX: servo bus */
    pin_af(GPIOA_BASE, 10, 7);                         /* USART1 RX */
    pin_af(GPIOA_BASE, 2, 7);                          /* USART2 TX: host link */
    pin_af(GPIOA_BASE, 3, 7);                          /* USART2 RX */
    pin_af(GPIOB_BASE, 10, 7);                         /* USART3 TX: console */
    pin_af(GPIOB_BASE, 11, 7);                         /* USART3 RX */
    pin_af(GPIOB_BASE, 8, 9);                          /* CAN1 RX */
    pin_af(GPIOB_BASE, 9, 9);                          /* CAN1 TX */
    GPIO_BSRR(GPIOA_BASE) = 1u << (8 + 16);            /* PA8 low (receive) before it drives */
    GPIO_MODER(GPIOA_BASE) = (GPIO_MODER(GPIOA_BASE) & ~(3u << 16)) | (1u << 16); /* PA8 output */
}

static void timer_free_run(uint32_t base, uint32_t psc)
{
    TIM_CR1(base) = 0;
    TIM_PSC(base) = psc;
    TIM_ARR(base) = 0xFFFFFFFFu;
    TIM_EGR(base) = 1u; /* load the prescaler now */
    TIM_CR1(base) = 1u;
}

void stm32f4_board_init(void)
{
    clocks_init();
    /* a breakpoint on the bench stops the watchdog and the clocks with the core: no reset
     * while halted, and no bus timeouts from the time spent there (QEMU: not modelled) */
    if (!stm32f4_clk.emulated) DBGMCU_APB1_FZ |= (1u << 0) | (1u << 1) | (1u << 3) | (1u << 12);
    pins_init();
    timer_free_run(TIM2_BASE, stm32f4_clk.timer_hz / 1000000u - 1u);
    timer_free_run(0x40000C00u, 0u); /* TIM5 */
}

uint32_t stm32f4_now_us(void) { return TIM_CNT(TIM2_BASE); }

void stm32f4_tick_start(uint32_t period_us)
{
    TIM_CR1(TIM3_BASE) = 0;
    TIM_PSC(TIM3_BASE) = stm32f4_clk.timer_hz / 1000000u - 1u;
    TIM_ARR(TIM3_BASE) = period_us - 1u;   /* 16-bit: periods up to 65 ms */
    TIM_EGR(TIM3_BASE) = 1u;
    TIM_SR(TIM3_BASE) = 0;
    TIM_DIER(TIM3_BASE) = 1u;              /* update interrupt */
    stm32f4_irq_enable(IRQ_TIM3, 0x40);
    TIM_CR1(TIM3_BASE) = 1u;
}

void stm32f4_tick_stop(void) { TIM_CR1(TIM3_BASE) = 0; }

void TIM3_IRQHandler(void)
{
    TIM_SR(TIM3_BASE) = 0;
    stm32f4_tick_pending++;
}

void stm32f4_bus_dir(bool tx) { GPIO_BSRR(GPIOA_BASE) = tx ? (1u << 8) : (1u << (8 + 16)); }

void stm32f4_iwdg_start(uint32_t timeout_ms)
{
    /* LSI ~32 kHz, prescaler /32 -> 1 ms per count (0.5..2 ms over the LSI's tolerance) */
    IWDG_KR = 0x5555u;
    IWDG_PR = 3u;
    IWDG_RLR = timeout_ms > 4095u ? 4095u : timeout_ms;
    IWDG_KR = 0xAAAAu;
    IWDG_KR = 0xCCCCu;
}

void stm32f4_iwdg_kick(void) { IWDG_KR = 0xAAAAu; }

void stm32f4_irq_enable(int irq, uint8_t priority)
{
    NVIC_IPR8(irq) = priority;
    NVIC_ISER((uint32_t)irq >> 5) = 1u << ((uint32_t)irq & 31u);
}

void stm32f4_reset(void)
{
    __asm volatile("dsb");
    SCB_AIRCR = SCB_AIRCR_RESET;
    __asm volatile("dsb");
    for (;;) {
    }
}
