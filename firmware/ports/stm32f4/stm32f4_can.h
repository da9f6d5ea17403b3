/* stm32f4_can: the bxCAN1 controller (PB8 RX, PB9 TX, to a 3.3 V transceiver such as the
 * SN65HVD230) carrying the host link's CAN frames: 500 kbit/s, 11-bit IDs, every standard data
 * frame accepted (the link endpoint filters by node; extended and remote frames are dropped). Receive through the FIFO 0 interrupt into a ring;
 * transmit into whichever of the three mailboxes is free, never waiting. Init fails (returns
 * false) when the controller never acknowledges initialisation mode: no CAN clock, or QEMU,
 * whose netduinoplus2 has no CAN model. */
#ifndef STM32F4_CAN_H
#define STM32F4_CAN_H

#include <stdbool.h>
#include <stdint.h>
#include "stride_link_frame.h"

#define STM32F4_CAN_RX_RING 32u

bool stm32f4_can_init(uint32_t apb1_hz, uint32_t bitrate);
bool stm32f4_can_send(const stride_can_frame *f); /* false: every mailbox busy */
bool stm32f4_can_recv(stride_can_frame *f);
uint32_t stm32f4_can_rx_overruns(void);

#endif
