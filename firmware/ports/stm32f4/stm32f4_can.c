/* stm32f4_can: bxCAN1 for the host link (see stm32f4_can.h). */
#include "stm32f4_can.h"
#include "stm32f4_board.h"
#include "stm32f4_regs.h"

#define INIT_WAIT 100000u

static stride_can_frame ring[STM32F4_CAN_RX_RING];
static volatile uint8_t head, tail;
static volatile uint32_t overruns;

static bool wait_msr(uint32_t bit, bool set)
{
    for (uint32_t i = 0; i < INIT_WAIT; i++)
        if (((CAN_MSR & bit) != 0) == set) return true;
    return false;
}

bool stm32f4_can_init(uint32_t apb1_hz, uint32_t bitrate)
{
    CAN_MCR = 1u;                           /* INRQ, leave sleep */
    if (!wait_msr(1u, true)) return false;  /* INAK */
    /* 14 time quanta a bit: sync 1 + BS1 11 + BS2 2 (sample at 86 %), SJW 1 */
    uint32_t brp = apb1_hz / (bitrate * 14u);
    if (brp < 1u || brp > 1024u) return false;
    CAN_BTR = (0u << 24) | (1u << 20) | (10u << 16) | (brp - 1u);
    CAN_MCR = 1u | (1u << 6) | (1u << 2);   /* INRQ, automatic bus-off recovery, TX FIFO order */
    /* filter bank 0, one 32-bit mask: every standard data frame to FIFO 0. The mask
     * compares only IDE and RTR, which must be 0: extended and remote frames (other
     * devices on a shared bus) are not the link's, and the POSIX links drop them too. */
    CAN_FMR |= 1u;
    CAN_FA1R &= ~1u;
    CAN_FS1R |= 1u;
    CAN_FM1R &= ~1u;
    CAN_FFA1R &= ~1u;
    CAN_FR1(0) = 0;
    CAN_FR2(0) = CAN_RIR_IDE | CAN_RIR_RTR;
    CAN_FA1R |= 1u;
    CAN_FMR &= ~1u;
    CAN_IER = 1u << 1;                      /* FMPIE0: a frame in FIFO 0 */
    CAN_MCR &= ~1u;
    if (!wait_msr(1u, false)) return false;
    stm32f4_irq_enable(IRQ_CAN1_RX0, 0x20);
    return true;
}

void CAN1_RX0_IRQHandler(void)
{
    while (CAN_RF0R & 3u) {
        const uint32_t rir = CAN_RI0R, rdt = CAN_RDT0R, lo = CAN_RDL0R, hi = CAN_RDH0R;
        CAN_RF0R = 1u << 5;                 /* RFOM0: release the slot */
        if (rir & (CAN_RIR_IDE | CAN_RIR_RTR)) continue; /* the filter passes none; a changed one might */
        stride_can_frame f;
        f.id = (uint16_t)((rir >> 21) & 0x7FFu);
        f.dlc = (uint8_t)(rdt & 15u);
        if (f.dlc > 8) f.dlc = 8;
        for (int i = 0; i < 4; i++) {
            f.data[i] = (uint8_t)(lo >> (8 * i));
            f.data[4 + i] = (uint8_t)(hi >> (8 * i));
        }
        uint8_t next = (uint8_t)((head + 1u) % STM32F4_CAN_RX_RING);
        if (next == tail) {
            overruns++;
        } else {
            ring[head] = f;
            head = next;
        }
    }
}

bool stm32f4_can_recv(stride_can_frame *f)
{
    if (tail == head) return false;
    *f = ring[tail];
    tail = (uint8_t)((tail + 1u) % STM32F4_CAN_RX_RING);
    return true;
}

bool stm32f4_can_send(const stride_can_frame *f)
{
    uint32_t tsr = CAN_TSR;
    for (int mb = 0; mb < 3; mb++) {
        if (!(tsr & (1u << (26 + mb)))) continue; /* TMEx */
        uint32_t lo = 0, hi = 0;
        for (int i = 0; i < 4; i++) {
            lo |= (uint32_t)f->data[i] << (8 * i);
            hi |= (uint32_t)f->data[4 + i] << (8 * i);
        }
        CAN_TDTR(mb) = f->dlc;
        CAN_TDLR(mb) = lo;
        CAN_TDHR(mb) = hi;
        CAN_TIR(mb) = ((uint32_t)f->id << 21) | 1u; /* TXRQ */
        return true;
    }
    return false;
}

uint32_t stm32f4_can_rx_overruns(void) { return overruns; }
