/* stm32f4_regs: the few STM32F405/407 and Cortex-M4 registers this port touches, written
 * from the reference manual (RM0090) and the ARMv7-M architecture manual: no vendor library
 * is needed to build. Only what the port uses is here; addresses are the F405/F407's. */
#ifndef STM32F4_REGS_H
#define STM32F4_REGS_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* ---- Cortex-M4 core ---------------------------------------------------------------------- */
#define SCB_CPACR REG32(0xE000ED88u)   /* coprocessor access: CP10/CP11 full for the FPU */
#define SCB_AIRCR REG32(0xE000ED0Cu)
#define SCB_AIRCR_RESET (0x05FA0000u | (1u << 2)) /* VECTKEY | SYSRESETREQ */
#define SCB_SHCSR REG32(0xE000ED24u)   /* enables MemManage/BusFault/UsageFault (bits 16..18) */
#define SCB_CFSR REG32(0xE000ED28u)    /* configurable fault status: MMFSR | BFSR << 8 | UFSR << 16 */
#define SCB_HFSR REG32(0xE000ED2Cu)
#define SCB_BFAR REG32(0xE000ED38u)
#define SCB_VTOR REG32(0xE000ED08u)
/* MPU (PMSAv7): the stack guard's one region */
#define MPU_CTRL REG32(0xE000ED94u) /* ENABLE bit 0, PRIVDEFENA bit 2 (the default map for the rest) */
#define MPU_RNR REG32(0xE000ED98u)
#define MPU_RBAR REG32(0xE000ED9Cu)
#define MPU_RASR REG32(0xE000EDA0u) /* XN bit 28, AP 26:24 (0: no access), SIZE 5:1 (2^(SIZE+1) B), ENABLE 0 */
#define SYST_CSR REG32(0xE000E010u)
#define NVIC_ISER(n) REG32(0xE000E100u + 4u * (n))
#define NVIC_IPR8(n) (*(volatile uint8_t *)(0xE000E400u + (n)))

/* ---- RCC, flash interface ---------------------------------------------------------------- */
#define RCC_BASE 0x40023800u
#define RCC_CR REG32(RCC_BASE + 0x00u)
#define RCC_CR_HSEON (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_PLLON (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)
#define RCC_PLLCFGR REG32(RCC_BASE + 0x04u)
#define RCC_CFGR REG32(RCC_BASE + 0x08u)
#define RCC_CSR REG32(RCC_BASE + 0x74u)  /* reset flags: IWDGRSTF bit 29, SFTRSTF 28, PORRSTF 27 */
#define RCC_CSR_RMVF (1u << 24)
#define RCC_AHB1ENR REG32(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG32(RCC_BASE + 0x40u)
#define RCC_APB2ENR REG32(RCC_BASE + 0x44u)
#define FLASH_ACR REG32(0x40023C00u)

/* ---- GPIO -------------------------------------------------------------------------------- */
#define GPIOA_BASE 0x40020000u
#define GPIOB_BASE 0x40020400u
#define GPIO_MODER(b) REG32((b) + 0x00u)
#define GPIO_OTYPER(b) REG32((b) + 0x04u)
#define GPIO_OSPEEDR(b) REG32((b) + 0x08u)
#define GPIO_PUPDR(b) REG32((b) + 0x0Cu)
#define GPIO_BSRR(b) REG32((b) + 0x18u)
#define GPIO_AFRL(b) REG32((b) + 0x20u)
#define GPIO_AFRH(b) REG32((b) + 0x24u)

/* ---- USART ------------------------------------------------------------------------------- */
#define USART1_BASE 0x40011000u  /* APB2: servo bus */
#define USART2_BASE 0x40004400u  /* APB1: host link */
#define USART3_BASE 0x40004800u  /* APB1: text console */
#define USART_SR(b) REG32((b) + 0x00u)
#define USART_DR(b) REG32((b) + 0x04u)
#define USART_BRR(b) REG32((b) + 0x08u)
#define USART_CR1(b) REG32((b) + 0x0Cu)
#define USART_CR3(b) REG32((b) + 0x14u)
#define USART_SR_ORE (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TC (1u << 6)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_RE (1u << 2)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TCIE (1u << 6)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_UE (1u << 13)
#define USART_CR3_HDSEL (1u << 3)
#define IRQ_USART1 37
#define IRQ_USART2 38
#define IRQ_USART3 39

/* ---- general-purpose timers (TIM2 and TIM5 are 32-bit) ----------------------------------- */
#define TIM2_BASE 0x40000000u
#define TIM3_BASE 0x40000400u
#define TIM_CR1(b) REG32((b) + 0x00u)
#define TIM_DIER(b) REG32((b) + 0x0Cu)
#define TIM_SR(b) REG32((b) + 0x10u)
#define TIM_EGR(b) REG32((b) + 0x14u)
#define TIM_CNT(b) REG32((b) + 0x24u)
#define TIM_PSC(b) REG32((b) + 0x28u)
#define TIM_ARR(b) REG32((b) + 0x2Cu)
#define IRQ_TIM3 29

/* ---- independent watchdog ---------------------------------------------------------------- */
#define IWDG_KR REG32(0x40003000u)
/* the peripherals a debugger's halt freezes (RM0090 38.16.4): DBG_TIM2_STOP bit 0, TIM3 1,
 * TIM5 3, DBG_IWDG_STOP 12; only while the core is halted, so no effect when none is attached */
#define DBGMCU_APB1_FZ REG32(0xE0042008u)
#define IWDG_PR REG32(0x40003004u)
#define IWDG_RLR REG32(0x40003008u)
#define IWDG_SR REG32(0x4000300Cu)

/* ---- bxCAN1 ------------------------------------------------------------------------------ */
#define CAN1_BASE 0x40006400u
#define CAN_MCR REG32(CAN1_BASE + 0x000u)
#define CAN_MSR REG32(CAN1_BASE + 0x004u)
#define CAN_TSR REG32(CAN1_BASE + 0x008u)
#define CAN_RF0R REG32(CAN1_BASE + 0x00Cu)
#define CAN_IER REG32(CAN1_BASE + 0x014u)
#define CAN_BTR REG32(CAN1_BASE + 0x01Cu)
#define CAN_TIR(n) REG32(CAN1_BASE + 0x180u + 0x10u * (n))
#define CAN_TDTR(n) REG32(CAN1_BASE + 0x184u + 0x10u * (n))
#define CAN_TDLR(n) REG32(CAN1_BASE + 0x188u + 0x10u * (n))
#define CAN_TDHR(n) REG32(CAN1_BASE + 0x18Cu + 0x10u * (n))
#define CAN_RI0R REG32(CAN1_BASE + 0x1B0u)
#define CAN_RIR_IDE (1u << 2)   /* in CAN_RIxR and a filter register: extended identifier */
#define CAN_RIR_RTR (1u << 1)   /* remote frame */
#define CAN_RDT0R REG32(CAN1_BASE + 0x1B4u)
#define CAN_RDL0R REG32(CAN1_BASE + 0x1B8u)
#define CAN_RDH0R REG32(CAN1_BASE + 0x1BCu)
#define CAN_FMR REG32(CAN1_BASE + 0x200u)
#define CAN_FM1R REG32(CAN1_BASE + 0x204u)
#define CAN_FS1R REG32(CAN1_BASE + 0x20Cu)
#define CAN_FFA1R REG32(CAN1_BASE + 0x214u)
#define CAN_FA1R REG32(CAN1_BASE + 0x21Cu)
#define CAN_FR1(n) REG32(CAN1_BASE + 0x240u + 8u * (n))
#define CAN_FR2(n) REG32(CAN1_BASE + 0x244u + 8u * (n))
#define IRQ_CAN1_RX0 20

#endif
