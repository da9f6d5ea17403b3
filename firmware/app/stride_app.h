/* stride_app: the firmware application every port runs (one folder per port in
 * firmware/ports/ supplies the HAL and calls stride_app_tick at the control rate). It ties
 * the host link (commands in, acks and telemetry out), the controller (gait, dynamics,
 * strength) and the Dynamixel servo bus together: boot, command dispatch with results, the
 * host watchdog, servo faults, emergency stop, telemetry at the configured rates. It is the
 * last gate before the servos: only finite targets inside the joint limits leave it. Goals
 * go to the servos every tick; their feedback is read at the feedback_rate parameter, and
 * besides on the tick before a step lands and while a servo's reply is missing. */
#ifndef STRIDE_APP_H
#define STRIDE_APP_H

#include <stdint.h>
#include "stride_controller.h"
#include "stride_dxl.h"
#include "stride_link.h"

typedef struct {
    const stride_model *m;
    stride_params params;
    stride_controller ctl;
    stride_link link;
    stride_dxl_bus bus;
    uint8_t bus_torque;            /* torque state last sent to the servos */
    uint8_t bus_fault_latched;
    uint8_t host_lost_latched;
    uint8_t have_bus;              /* 0: no servo bus (link-only bench runs) */
    stride_hal_clock clock;        /* times the tick for TickStats (NULL now_us: not timed) */
    uint32_t ticks;
    uint32_t overruns;             /* ticks whose bus cycle could not start (bus still busy) */
    uint32_t cycles_started;       /* bus cycles started (one goal write each) */
    uint16_t since_read;           /* cycles started since the last one that read */
    uint32_t compute_us, compute_max_us; /* the last tick's own time (not the bus wait), its maximum */
    uint16_t step_count;
    uint16_t violation_step;       /* step index of the last violation reported */
    uint32_t comfort_reported;     /* comfort control's finished steps already reported */
    uint8_t plan_host_seq[16];     /* host seq of the WalkTo/Path/Velocity behind plan k (k % 16) */
    /* the last targets that went to the servos, all finite and inside the joint limits: a
     * tick whose targets are not (a numeric fault) sends these instead and faults */
    float q_sent[STRIDE_MAX_JOINTS];
    uint32_t bad_targets;          /* ticks whose controller targets were refused (non-finite) */
    uint32_t clamped_targets;      /* targets moved back inside the joint limits */
    uint32_t servo_fault_seen;     /* servos whose fault was reported at once (ServoStatus) */
    /* A servo or bus fault mid-step: standing on one foot, freezing the pose falls. The step
     * is finished (queued ones cancelled, the feet closed as a stop does), then the fault
     * is latched and the pose held; walking commands are refused meanwhile. */
    uint16_t fault_pending;        /* error bits waiting for the step to end (0: none) */
    uint32_t fault_deadline;       /* tick by which the fault is latched, finished or not */
    uint8_t fault_step_reported;   /* the step a fault interrupted was reported skipped */
} stride_app;

/* Set up with the model, the link node and the servo bus HAL (uart may be NULL for no bus).
 * Returns 0, or -1 when the bus configuration is invalid (*bad_servo says which). */
int stride_app_init(stride_app *a, const stride_model *m, uint8_t node, const stride_hal_uart *uart,
                    const stride_hal_clock *clock, uint32_t reply_margin_us, int *bad_servo);
/* One control tick at time now_ms: commands, controller, bus cycle start, telemetry. The
 * port keeps calling stride_dxl_poll(&a->bus) between ticks to move the bus along. */
void stride_app_tick(stride_app *a, uint32_t now_ms);

#endif
