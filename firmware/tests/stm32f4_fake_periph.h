/* For the STM32F4 port's tests on the host: APB1 and APB2 (0x40000000, 128 KiB, every
 * USART and CAN1) as ordinary zeroed memory at the chip's own addresses, so the port's
 * code runs unchanged, its register macros pointing there. A cmocka group setup; include
 * after cmocka.h. */
#ifndef STM32F4_FAKE_PERIPH_H
#define STM32F4_FAKE_PERIPH_H

#include <stdint.h>
#include <sys/mman.h>

#define STM32F4_FAKE_PERIPH 0x40000000u
#define STM32F4_FAKE_PERIPH_SIZE 0x20000u

static int stm32f4_fake_periph_map(void **state)
{
    (void)state;
    void *at = mmap((void *)(uintptr_t)STM32F4_FAKE_PERIPH, STM32F4_FAKE_PERIPH_SIZE, PROT_READ | PROT_WRITE,
                    MAP_PRIVATE | MAP_ANONYMOUS | MAP_FIXED_NOREPLACE, -1, 0);
    if (at != (void *)(uintptr_t)STM32F4_FAKE_PERIPH) {
        print_error("cannot map fake registers at 0x%08x\n", STM32F4_FAKE_PERIPH);
        return -1;
    }
    return 0;
}

#endif
