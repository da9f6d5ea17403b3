/* stride_dxl: Dynamixel Protocol 2.0 servo bus driver (see header). Layers, bottom up:
 * txn_* runs one instruction on the wire (send, drain, receive, time out) without
 * blocking; the jobs (boot, cycle, reboot, torque) are step machines that issue one
 * transaction per step and interpret its replies. */
#include "stride_dxl.h"

#include <math.h>
#include <string.h>

#define BIT(i) (1u << (i))
/* the n lowest bits, n up to 32 (1u << 32 is undefined: x86 shifts by 0, so it gave 0) */
#define LOW_BITS(n) ((n) >= 32 ? 0xFFFFFFFFu : BIT(n) - 1u)
#define FEEDBACK_ADDR 126u
#define STUFF_SLACK 4u /* bytes a reply may grow by stuffing, allowed for in timeouts */
#define RX_CHUNK 64u   /* bytes read from the UART at a time */
#define RX_HOLD 512u   /* a fast reply is left in the port's buffer until it has all landed or this
                          many bytes wait (stride_hal_uart.rx_available): 32 servos' reply fits */

_Static_assert(STRIDE_DXL_MAX_SERVOS <= STRIDE_DXL_MAX_PARTS, "a fast reply's layout must hold every servo");

enum { PH_IDLE = 0, PH_SEND, PH_DRAIN, PH_RECV, PH_DONE };
enum { RP_NONE = 0, RP_SINGLE, RP_EACH, RP_FAST };

/* boot steps */
enum { B_PING = 0, B_READ_STATE, B_TORQUE_OFF, B_RETURN_DELAY, B_MODE, B_LIMITS, B_CURRENT_LIMIT, B_P_GAIN, B_INDIRECT, B_SRL,
       B_END };
/* cycle steps */
enum { C_WRITE_POS = 0, C_WRITE_CUR, C_WRITE_PWM, C_READ, C_READ_RETRY, C_HW, C_END };
/* reboot steps */
enum { R_REBOOT = 0, R_WAIT, R_READ_STATE, R_P_GAIN, R_INDIRECT, R_SRL, R_END };

/* ---- configuration ----------------------------------------------------------------------- */

void stride_dxl_config_defaults(stride_dxl_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->return_delay = 0;
    cfg->status_return_level = 2;
    cfg->max_retries = 1;
    cfg->max_missed_cycles = 3;
    cfg->reply_margin_us = 300;
    cfg->reboot_timeout_us = 1000000;
    cfg->read_mode = STRIDE_DXL_READ_AUTO;
    cfg->sequence_check = true;
}

bool stride_dxl_config_add(stride_dxl_config *cfg, const stride_dxl_servo_config *s)
{
    if (cfg->n_servos >= STRIDE_DXL_MAX_SERVOS || s->id > STRIDE_DXL_MAX_ID || (s->direction != 1 && s->direction != -1))
        return false;
    for (int i = 0; i < cfg->n_servos; i++)
        if (cfg->servo[i].id == s->id)
            return false;
    cfg->servo[cfg->n_servos++] = *s;
    return true;
}

static bool position_only(const stride_dxl_config *cfg) { return cfg->feedback == STRIDE_DXL_FEEDBACK_POSITION; }

/* The feedback block's length and its offset from the model's full block (Present
 * Current/Load .. Present Position). */
static uint16_t feedback_len(const stride_dxl_config *cfg)
{
    return position_only(cfg) ? STRIDE_DXL_FEEDBACK_LEN_POSITION : STRIDE_DXL_FEEDBACK_LEN_FULL;
}
static uint16_t feedback_skip(const stride_dxl_config *cfg) { return position_only(cfg) ? STRIDE_DXL_POSITION_IN_FEEDBACK : 0u; }

uint16_t stride_dxl_read_len(const stride_dxl_config *cfg)
{
    return (uint16_t)(feedback_len(cfg) + (cfg->sequence_check ? 1u : 0u));
}

uint32_t stride_dxl_wire_us(uint32_t baud, uint32_t n_bytes)
{
    if (baud == 0)
        return 0;
    if (n_bytes <= 400u) /* the bits in 32 bits: no 64-bit division (a library call) */
        return (n_bytes * 10000000u + baud - 1u) / baud;
    uint64_t bits = (uint64_t)n_bytes * 10u * 1000000u;
    return (uint32_t)((bits + baud - 1u) / baud);
}

static bool same_layout(const stride_dxl_model_info *const *model, int n)
{
    for (int i = 1; i < n; i++)
        if (model[i]->feedback_addr != model[0]->feedback_addr || model[i]->feedback_len != model[0]->feedback_len)
            return false;
    return true;
}

uint32_t stride_dxl_cycle_bytes(const stride_dxl_config *cfg)
{
    uint32_t n = cfg->n_servos, n_cur = 0, n_pwm = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (cfg->servo[i].operating_mode == STRIDE_DXL_MODE_CURRENT_POSITION)
            n_cur++;
        if (cfg->servo[i].operating_mode == STRIDE_DXL_MODE_PWM)
            n_pwm++;
    }
    const uint32_t tag = cfg->sequence_check ? 1u : 0u;
    uint32_t bytes = 14u + (5u + tag) * n;          /* SYNC_WRITE Goal Position (+ tag) */
    if (n_cur)
        bytes += 14u + 3u * n_cur;                  /* SYNC_WRITE Goal Current */
    if (n_pwm)
        bytes += 14u + 3u * n_pwm;                  /* SYNC_WRITE Goal PWM */
    bytes += 14u + n;                               /* FAST_SYNC_READ instruction */
    bytes += 8u + n * (stride_dxl_read_len(cfg) + 4u); /* its one reply */
    return bytes;
}

/* lroundf (half away from zero) without the library call, exactly: below 2^31 the
 * truncation is exact and so is x - trunc(x) (it is below 1 and has no bits below x's). */
static int32_t round_i32(float x)
{
    if (!(fabsf(x) < 2147483520.0f)) /* the largest float below 2^31 */
        return (int32_t)lroundf(x);
    int32_t i = (int32_t)x;
    const float f = x - (float)i;
    if (f >= 0.5f)
        i++;
    else if (f <= -0.5f)
        i--;
    return i;
}

/* The conversions inline where a tick converts every servo (the goals, the feedback); dir is
 * the servo's direction as a float (stride_dxl_bus.dir keeps it for the goals' loop) */
static inline __attribute__((always_inline)) int32_t to_ticks(float dir, float offset, float q)
{
    float angle = dir * q + offset;
    return round_i32(angle / STRIDE_DXL_RAD_PER_TICK) + STRIDE_DXL_POSITION_CENTRE;
}

static inline __attribute__((always_inline)) float to_joint(float dir, float offset, int32_t ticks)
{
    float angle = (float)(ticks - STRIDE_DXL_POSITION_CENTRE) * STRIDE_DXL_RAD_PER_TICK;
    return (angle - offset) * dir;
}

static inline __attribute__((always_inline)) int32_t joint_to_ticks(const stride_dxl_servo_config *s, float q)
{
    return to_ticks((float)s->direction, s->offset, q);
}

static inline __attribute__((always_inline)) float ticks_to_joint(const stride_dxl_servo_config *s, int32_t ticks)
{
    return to_joint((float)s->direction, s->offset, ticks);
}

int32_t stride_dxl_joint_to_ticks(const stride_dxl_servo_config *s, float q) { return joint_to_ticks(s, q); }

float stride_dxl_ticks_to_joint(const stride_dxl_servo_config *s, int32_t ticks) { return ticks_to_joint(s, ticks); }

bool stride_dxl_init(stride_dxl_bus *bus, const stride_dxl_config *cfg, const stride_hal_uart *uart,
                     const stride_hal_clock *clock, int *bad_index)
{
    memset(bus, 0, sizeof *bus);
    if (bad_index)
        *bad_index = -1;
    if (cfg->n_servos == 0 || cfg->n_servos > STRIDE_DXL_MAX_SERVOS || uart->baud == 0 || !uart->write ||
        !uart->read || !uart->tx_done || !clock->now_us || cfg->status_return_level < 1 || cfg->status_return_level > 2 ||
        (cfg->feedback != STRIDE_DXL_FEEDBACK_FULL && cfg->feedback != STRIDE_DXL_FEEDBACK_POSITION))
        return false;
    for (int i = 0; i < cfg->n_servos; i++) {
        const stride_dxl_servo_config *s = &cfg->servo[i];
        const stride_dxl_model_info *m = stride_dxl_model_find(s->model_number);
        uint8_t mode = s->operating_mode ? s->operating_mode : STRIDE_DXL_MODE_POSITION;
        bool dup = false;
        for (int j = 0; j < i; j++)
            dup = dup || cfg->servo[j].id == s->id;
        if (!m || dup || s->id > STRIDE_DXL_MAX_ID || (s->direction != 1 && s->direction != -1) || mode > 31 ||
            !(m->mode_mask & BIT(mode)) || !(mode == STRIDE_DXL_MODE_POSITION || mode == STRIDE_DXL_MODE_CURRENT_POSITION ||
                                            mode == STRIDE_DXL_MODE_EXT_POSITION || mode == STRIDE_DXL_MODE_PWM)) {
            if (bad_index)
                *bad_index = i;
            return false;
        }
        bus->model[i] = m;
    }
    bus->cfg = *cfg;
    for (int i = 0; i < cfg->n_servos; i++) {
        stride_dxl_servo_config *c = &bus->cfg.servo[i];
        if (!c->operating_mode)
            c->operating_mode = STRIDE_DXL_MODE_POSITION;
        bus->dir[i] = (float)c->direction;
        bus->goal_lo[i] = c->q_min < c->q_max ? c->q_min : -INFINITY; /* q_min >= q_max: the servo's own */
        bus->goal_hi[i] = c->q_min < c->q_max ? c->q_max : INFINITY;
    }
    bus->same_layout = same_layout(bus->model, cfg->n_servos); /* the models are fixed from here */
    bus->uart = *uart;
    bus->clock = *clock;
    stride_dxl_decoder_init(&bus->dec);
    bus->read_cache.valid = false;
    bus->mask_stale = true;
    bus->state = STRIDE_DXL_OFF;
    bus->torque_request = -1;
    return true;
}

/* ---- transactions ---------------------------------------------------------------------- */

static uint32_t now_us(const stride_dxl_bus *b) { return stride_clock_now(&b->clock); }

static void set_dir(stride_dxl_bus *b, stride_uart_dir d)
{
    if (b->uart.set_direction)
        b->uart.set_direction(b->uart.ctx, d);
}

/* A new transaction of the tx_len bytes in t->tx (0: the encoding failed): nothing sent,
 * nothing received, no expectations or timeout yet. */
static void txn_begin(stride_dxl_txn *t, uint16_t tx_len, uint8_t reply)
{
    t->tx_len = tx_len;
    t->tx_sent = 0;
    t->phase = tx_len ? PH_SEND : PH_DONE;
    t->failed = tx_len == 0;
    t->reply = reply;
    t->n_expect = 0;
    t->got_mask = 0;
    t->tries = 0;
    t->timed = false;
    t->cached = false;
}

/* Encode the instruction into the transaction buffer; reply expectations are set after. */
static void txn_new(stride_dxl_bus *b, uint8_t id, uint8_t inst, const uint8_t *params, size_t n, uint8_t reply)
{
    stride_dxl_txn *t = &b->txn;
    txn_begin(t, (uint16_t)stride_dxl_encode(t->tx, sizeof t->tx, id, inst, params, n), reply);
}

static void txn_expect(stride_dxl_bus *b, int servo, uint16_t data_len)
{
    stride_dxl_txn *t = &b->txn;
    t->expect[t->n_expect] = (uint8_t)servo;
    t->expect_len[t->n_expect] = data_len;
    t->n_expect++;
}

static void txn_timeout(stride_dxl_bus *b)
{
    stride_dxl_txn *t = &b->txn;
    uint32_t baud = b->uart.baud;
    uint32_t us = stride_dxl_wire_us(baud, t->tx_len) + b->cfg.reply_margin_us;
    if (t->reply == RP_FAST) {
        uint32_t bytes = 8u;
        for (int k = 0; k < t->n_expect; k++) {
            bytes += t->expect_len[k] + 4u;
            us += 2u * b->rdt[t->expect[k]];
        }
        us += stride_dxl_wire_us(baud, bytes + STUFF_SLACK);
        t->reply_bytes = bytes;
    } else {
        t->reply_bytes = 0;
        for (int k = 0; k < t->n_expect; k++)
            us += stride_dxl_wire_us(baud, 11u + t->expect_len[k] + STUFF_SLACK) + 2u * b->rdt[t->expect[k]];
    }
    t->timeout_us = us;
    t->timed = true;
}

static void txn_restart(stride_dxl_bus *b)
{
    stride_dxl_txn *t = &b->txn;
    t->tx_sent = 0;
    t->phase = PH_SEND;
    t->failed = false;
    t->got_mask = 0;
    t->tries++;
    b->stats.retries++;
}

/* A status packet's ERR byte in its servo's health counts (the Alert bit is the bus's) */
static inline __attribute__((always_inline)) void status_note(stride_dxl_servo_status *s, uint8_t err)
{
    s->replies++;
    s->last_error = err;
    if (err & 0x7Fu)
        s->error_replies++;
}

static void status_seen(stride_dxl_bus *b, int i, uint8_t err)
{
    status_note(&b->servo[i], err);
    if (err & STRIDE_DXL_ALERT)
        b->alert_mask |= BIT(i);
}

static bool job_reply(stride_dxl_bus *b, int i, uint8_t err, const uint8_t *data, uint16_t n);

/* One servo's feedback block d into its status, as of stamp (full: current, velocity and
 * position; else position alone, and qd, current, load stay NaN from boot). What is the same
 * for every servo comes in as arguments: the fast read's loop works it out once. */
static inline __attribute__((always_inline)) void feedback_into(stride_dxl_servo_status *s,
                                                                const stride_dxl_servo_config *c, float dir,
                                                                const stride_dxl_model_info *m, const uint8_t *d,
                                                                bool full, uint32_t stamp)
{
    const int32_t pos = (int32_t)stride_dxl_get32(&d[full ? STRIDE_DXL_POSITION_IN_FEEDBACK : 0u]);
    s->raw_position = pos;
    s->q = to_joint(dir, c->offset, pos);
    if (full) {
        int16_t cur = (int16_t)stride_dxl_get16(&d[0]);
        int32_t vel = (int32_t)stride_dxl_get32(&d[2]);
        s->qd = (float)vel * STRIDE_DXL_RADS_PER_VEL * dir;
        if (m->has_current) {
            s->current = (float)cur * m->amp_per_count * dir;
            s->load = NAN;
        } else {
            s->current = NAN;
            s->load = (float)cur * STRIDE_DXL_LOAD_PER_COUNT * dir;
        }
    }
    s->stamp_us = stamp;
    s->valid = true;
}

/* What a reply part of the cycle's feedback read gives (e: its ERR byte less the alert bit;
 * data, n: its data; the rest the same for every servo of the read): PART_TAKEN, its
 * feedback into s; PART_EMPTY, nothing to take (an error reply, or too short); PART_STALE,
 * refused: its tag is another cycle's (counted). */
enum { PART_STALE = -1, PART_EMPTY = 0, PART_TAKEN = 1 };
static inline __attribute__((always_inline)) int read_part(stride_dxl_bus *b, stride_dxl_servo_status *s,
                                                           const stride_dxl_servo_config *c,
                                                           const stride_dxl_model_info *m, uint8_t e,
                                                           const uint8_t *data, uint16_t n, bool seq, bool full,
                                                           uint16_t need, uint8_t tag, uint32_t stamp)
{
    if (e || n < need)
        return PART_EMPTY;
    if (seq && data[0] != tag) { /* the tag first, then the feedback */
        b->stats.stale_replies++;
        return PART_STALE;
    }
    feedback_into(s, c, (float)c->direction, m, &data[seq ? 1 : 0], full, stamp);
    return PART_TAKEN;
}

/* Servo i's part of the cycle's feedback read, from its own reply: false when the tag shows
 * it stale. */
static bool cycle_read_part(stride_dxl_bus *b, int i, uint8_t e, const uint8_t *data, uint16_t n)
{
    const int r = read_part(b, &b->servo[i], &b->cfg.servo[i], b->model[i], e, data, n, b->cfg.sequence_check,
                            !position_only(&b->cfg), stride_dxl_read_len(&b->cfg), b->seq, b->rx_stamp);
    if (r == PART_TAKEN)
        b->cycle_got |= BIT(i);
    return r != PART_STALE;
}

/* The parts of a fast read's reply, from q (the first part's ID; its ERR is err), each as
 * status_seen and cycle_read_part take a reply (read_part), in order, until one is not the
 * servo's (its ID, then its CRC; the last one's is the packet's). It runs for every servo
 * every tick, so: the layout (seq, full) is a constant of each copy of the loop (fast_parts
 * has one for each), and so is each part's length: a fast read is only ever the cycle's
 * (cycle_read), which expects stride_dxl_read_len bytes of every servo (txn_packet calls it
 * only when the decoder's layout says so); what is the same for every servo is read once;
 * and a part with anything unusual (an ERR byte, another cycle's tag) takes read_part's
 * whole path apart, so the usual part goes straight to its feedback with few registers
 * live. The parts taken: BIT(k) below k but the refused (stale) ones. */
static inline __attribute__((always_inline)) void fast_parts_as(stride_dxl_bus *b, const uint8_t *restrict q,
                                                                uint8_t err, const bool seq, const bool full)
{
    stride_dxl_txn *t = &b->txn;
    const int n = t->n_expect;
    const uint16_t len = stride_dxl_read_len(&b->cfg);
    const uint8_t tag = b->seq;
    const uint32_t stamp = b->rx_stamp;
    const uint16_t *crc = b->dec.fast_crc;
    uint32_t seen = b->cycle_got, refused = 0;
    int k = 0;
    for (; k < n; k++) {
        const int i = t->expect[k];
        const bool last = k + 1 == n;
        if (q[0] != b->cfg.servo[i].id || (!last && stride_dxl_get16(&q[1 + len]) != crc[k]))
            break;
        stride_dxl_servo_status *s = &b->servo[i];
        if (__builtin_expect(err != 0 || (seq && q[1] != tag), 0)) {
            status_seen(b, i, err);
            const int r = read_part(b, s, &b->cfg.servo[i], b->model[i], err & 0x7Fu, &q[1], len, seq, full, len,
                                    tag, stamp);
            if (r == PART_TAKEN)
                seen |= BIT(i);
            else if (r == PART_STALE)
                refused |= BIT(k);
        } else {
            s->replies++; /* status_seen with no ERR byte */
            s->last_error = 0;
            const stride_dxl_servo_config *c = &b->cfg.servo[i];
            feedback_into(s, c, (float)c->direction, b->model[i], &q[1 + (seq ? 1 : 0)], full, stamp);
            seen |= BIT(i);
        }
        if (!last)
            err = q[3 + len];
        q += 4 + len;
    }
    t->got_mask |= LOW_BITS(k) & ~refused;
    b->cycle_got = seen;
}

/* Out of line: a loop of its own registers, where inside txn_poll it spilled them. */
static __attribute__((noinline)) void fast_parts(stride_dxl_bus *b, const uint8_t *q, uint8_t err)
{
    const bool full = !position_only(&b->cfg);
    if (b->cfg.sequence_check) {
        if (full)
            fast_parts_as(b, q, err, true, true);
        else
            fast_parts_as(b, q, err, true, false);
    } else {
        if (full)
            fast_parts_as(b, q, err, false, true);
        else
            fast_parts_as(b, q, err, false, false);
    }
}

static void txn_packet(stride_dxl_bus *b, const stride_dxl_packet *p)
{
    stride_dxl_txn *t = &b->txn;
    b->stats.rx_packets++;
    if (p->inst != STRIDE_DXL_STATUS)
        return; /* our own instruction echoed by a half-duplex line */
    b->rx_stamp = now_us(b); /* a fast read's one packet carries every servo's feedback */
    if (t->reply == RP_FAST) {
        if (p->id != STRIDE_DXL_BROADCAST_ID) {
            b->stats.stray_packets++;
            return;
        }
        /* A fast read is only ever the cycle's. The decoder marks the reply fast_have when it
         * has the layout these expectations give (the total length, broadcast, status), so
         * every part lies where the lengths put it; it checked the packet's CRC and kept the
         * running CRC at each part's end. A reply of another length has no parts to take
         * (stride_dxl_fast_split_checked would find none either): the cycle retries. Each
         * part, in order, is checked as that split does (its ID, then its CRC; the last
         * one's is the packet's) and goes straight to the feedback, no list of parts
         * between: this runs for every servo every tick. fast_parts takes every part to be
         * of the cycle's read length, as cycle_read expects them: the decoder's fast_seg
         * says they are all one length, and which. */
        if (b->job == STRIDE_DXL_JOB_CYCLE && b->step != C_HW && b->dec.fast_have &&
            (size_t)p->n_params + 11u == b->dec.fast_total &&
            b->dec.fast_seg == 4u + stride_dxl_read_len(&b->cfg))
            fast_parts(b, p->params, p->error);
        if (t->got_mask != LOW_BITS(t->n_expect))
            t->failed = true;
        t->phase = PH_DONE;
        return;
    }
    for (int k = 0; k < t->n_expect; k++) {
        int i = t->expect[k];
        /* the right ID and the expected size (an error reply may come without data):
         * a late reply to another kind of request is not taken for this one */
        bool size_ok = p->n_params == t->expect_len[k] || ((p->error & 0x7Fu) && p->n_params == 0);
        if (!(t->got_mask & BIT(k)) && b->cfg.servo[i].id == p->id && size_ok) {
            status_seen(b, i, p->error);
            /* an error reply carries no data; hand over what came. Refused (stale): keep waiting */
            if (!job_reply(b, i, p->error, p->params, p->n_params))
                return;
            t->got_mask |= BIT(k);
            if (t->got_mask == LOW_BITS(t->n_expect))
                t->phase = PH_DONE;
            return;
        }
    }
    b->stats.stray_packets++;
}

/* Move the transaction on; true when it is finished (t->failed tells how). */
static bool txn_poll(stride_dxl_bus *b)
{
    stride_dxl_txn *t = &b->txn;
    uint8_t chunk[RX_CHUNK];
    if (t->phase == PH_SEND) {
        if (t->tx_sent == 0) {
            /* late replies of an earlier transaction: read and count them, then start clean */
            size_t n;
            while ((n = b->uart.read(b->uart.ctx, chunk, sizeof chunk)) > 0) {
                b->stats.rx_bytes += (uint32_t)n;
                size_t off = 0;
                while (off < n) {
                    off += stride_dxl_decoder_push(&b->dec, &chunk[off], n - off);
                    while (stride_dxl_decoder_next(&b->dec, &b->pkt)) {
                        b->stats.rx_packets++;
                        if (b->pkt.inst == STRIDE_DXL_STATUS)
                            b->stats.stray_packets++;
                    }
                }
            }
            stride_dxl_decoder_reset(&b->dec);
            /* a fast read's reply layout: its CRC check keeps what the split needs. The
             * decoder keeps it through resets, so the tick's usual read, copied from the
             * read cache, finds it already set from the cache the last time; an
             * instruction without replies (the tick's goals) leaves it (what comes back
             * then is an echo or late, stray either way, and a fast layout's CRC check
             * passes and fails what the plain one does). */
            const bool cached = t->cached && t->reply == RP_FAST;
            if (t->reply != RP_NONE && !(cached && b->dec_has_cached)) {
                stride_dxl_decoder_expect_fast(&b->dec, t->expect_len, t->reply == RP_FAST ? t->n_expect : 0u);
                b->dec_has_cached = cached;
            }
            t->crc_at_start = b->dec.crc_errors;
            set_dir(b, STRIDE_UART_TX);
            t->t_start = now_us(b);
            if (!t->timed)
                txn_timeout(b);
        }
        size_t w = b->uart.write(b->uart.ctx, &t->tx[t->tx_sent], (size_t)(t->tx_len - t->tx_sent));
        t->tx_sent = (uint16_t)(t->tx_sent + w);
        if (t->tx_sent < t->tx_len)
            return false;
        b->stats.tx_packets++;
        b->stats.tx_bytes += t->tx_len;
        set_dir(b, STRIDE_UART_RX_AFTER_TX); /* the packet is all handed over */
        t->phase = PH_DRAIN;
    }
    if (t->phase == PH_DRAIN) {
        if (!b->uart.tx_done(b->uart.ctx)) {
            if ((uint32_t)(now_us(b) - t->t_start) > t->timeout_us) {
                set_dir(b, STRIDE_UART_RX);
                t->failed = true;
                t->phase = PH_DONE;
            }
            return t->phase == PH_DONE;
        }
        set_dir(b, STRIDE_UART_RX);
        t->phase = (t->reply == RP_NONE || t->n_expect == 0) ? PH_DONE : PH_RECV;
    }
    if (t->phase == PH_RECV) {
        /* straight into the decoder's buffer (room > 0: _next always leaves some), a chunk at
         * a time as before (a fast reply's rest at once): a poll while a long reply trickles
         * in costs a read and the decoder's short look at the new bytes */
        bool wait = false;
        if (t->reply_bytes && b->uart.rx_available) {
            /* a fast read's one reply, of known length (a fast reply is not stuffed): read it
             * once it has all landed (or RX_HOLD bytes wait), then decode it whole in one go;
             * until then nothing could change but the decoder's searched mark */
            size_t avail = b->uart.rx_available(b->uart.ctx);
            wait = avail < RX_HOLD && b->dec.len + avail < t->reply_bytes;
        }
        while (!wait) {
            size_t room = stride_dxl_decoder_room(&b->dec), cap = room < sizeof chunk ? room : sizeof chunk;
            size_t rest = b->dec.len < t->reply_bytes ? t->reply_bytes - b->dec.len : 0;
            if (rest > cap) /* the rest of a fast reply in one read: decoded whole, no search inside */
                cap = rest < room ? rest : room;
            size_t n = b->uart.read(b->uart.ctx, stride_dxl_decoder_tail(&b->dec), cap);
            if (n == 0)
                break;
            b->stats.rx_bytes += (uint32_t)n;
            stride_dxl_decoder_commit(&b->dec, n);
            while (t->phase == PH_RECV && stride_dxl_decoder_next(&b->dec, &b->pkt))
                txn_packet(b, &b->pkt);
            if (t->phase != PH_RECV)
                break;
        }
        if (t->phase == PH_RECV) {
            bool corrupt = b->dec.crc_errors != t->crc_at_start && t->reply != RP_EACH;
            if (corrupt || (uint32_t)(now_us(b) - t->t_start) > t->timeout_us) {
                t->failed = true;
                t->phase = PH_DONE;
            }
        }
        if (t->phase == PH_DONE) {
            uint32_t crc = b->dec.crc_errors - t->crc_at_start;
            b->stats.crc_errors += crc;
            if (t->failed && crc == 0)
                b->stats.timeouts++;
            /* a checksum failure is the fault of the servos that did not get through (none,
             * as a rule: then not one bit of the mask is looked at) */
            if (t->got_mask != LOW_BITS(t->n_expect))
                for (int k = 0; k < t->n_expect; k++)
                    if (!(t->got_mask & BIT(k))) {
                        if (crc)
                            b->servo[t->expect[k]].crc_errors++;
                        else
                            b->servo[t->expect[k]].timeouts++;
                    }
        }
    }
    return t->phase == PH_DONE;
}

/* ---- jobs ------------------------------------------------------------------------------ */

static bool job_reply(stride_dxl_bus *b, int i, uint8_t err, const uint8_t *data, uint16_t n)
{
    stride_dxl_servo_status *s = &b->servo[i];
    uint8_t e = err & 0x7Fu;
    switch (b->job) {
    case STRIDE_DXL_JOB_BOOT:
    case STRIDE_DXL_JOB_REBOOT: {
        bool boot = b->job == STRIDE_DXL_JOB_BOOT;
        uint8_t step = b->step;
        if ((boot && step == B_PING) || (!boot && step == R_WAIT)) {
            if (n >= 3) {
                s->model_number = stride_dxl_get16(data);
                s->firmware = data[2];
            }
        } else if ((boot && step == B_READ_STATE) || (!boot && step == R_READ_STATE)) {
            if (!e && n >= 7) {
                b->srl[i] = data[4];
                s->hw_error = data[6];
                if (data[6])
                    s->fault |= STRIDE_DXL_FAULT_HARDWARE;
            } else {
                s->fault |= STRIDE_DXL_FAULT_CONFIG;
            }
        } else if (e && !(!boot && step == R_REBOOT)) {
            s->fault |= STRIDE_DXL_FAULT_CONFIG; /* a configuration write was refused */
        }
        break;
    }
    case STRIDE_DXL_JOB_CYCLE:
        if (b->step != C_HW)
            return cycle_read_part(b, i, e, data, n);
        if (!e && n >= 1) {
            s->hw_error = data[0];
            if (data[0])
                s->fault |= STRIDE_DXL_FAULT_HARDWARE;
        }
        break;
    default:
        break;
    }
    return true;
}

static bool expects_write_reply(const stride_dxl_bus *b, int i) { return b->srl[i] >= 2; }

/* single-servo instruction with an optional reply */
static void txn_one(stride_dxl_bus *b, int i, uint8_t inst, const uint8_t *params, size_t n, bool reply, uint16_t len)
{
    txn_new(b, b->cfg.servo[i].id, inst, params, n, reply ? RP_SINGLE : RP_NONE);
    if (reply)
        txn_expect(b, i, len);
}

static void write_reg(stride_dxl_bus *b, int i, uint16_t addr, const uint8_t *data, size_t n)
{
    uint8_t p[2 + 32];
    stride_dxl_put16(p, addr);
    memcpy(&p[2], data, n);
    txn_one(b, i, STRIDE_DXL_WRITE, p, 2 + n, expects_write_reply(b, i), 0);
}

static void read_reg(stride_dxl_bus *b, int i, uint16_t addr, uint16_t len)
{
    uint8_t p[4];
    stride_dxl_put16(p, addr);
    stride_dxl_put16(&p[2], len);
    txn_one(b, i, STRIDE_DXL_READ, p, 4, true, len);
}

static int32_t clamp_i32(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* Issue the transaction of a configuration step for servo i; false when the step does not
 * apply to it (skip to the next). Shared by boot and reboot. */
static bool config_step(stride_dxl_bus *b, int i, uint8_t step)
{
    const stride_dxl_servo_config *c = &b->cfg.servo[i];
    const stride_dxl_model_info *m = b->model[i];
    uint8_t d[8];
    switch (step) {
    case B_PING:
        txn_one(b, i, STRIDE_DXL_PING, NULL, 0, true, 3);
        return true;
    case B_READ_STATE:
        read_reg(b, i, STRIDE_DXL_ADDR_TORQUE_ENABLE, 7); /* 64 torque .. 68 SRL .. 70 HW error */
        return true;
    case B_TORQUE_OFF:
        d[0] = 0;
        write_reg(b, i, STRIDE_DXL_ADDR_TORQUE_ENABLE, d, 1);
        return true;
    case B_RETURN_DELAY:
        d[0] = b->cfg.return_delay;
        write_reg(b, i, STRIDE_DXL_ADDR_RETURN_DELAY, d, 1);
        return true;
    case B_MODE:
        d[0] = c->operating_mode;
        write_reg(b, i, STRIDE_DXL_ADDR_OPERATING_MODE, d, 1);
        return true;
    case B_LIMITS: {
        if (!(c->q_min < c->q_max) || c->operating_mode == STRIDE_DXL_MODE_EXT_POSITION)
            return false;
        int32_t a = stride_dxl_joint_to_ticks(c, c->q_min), z = stride_dxl_joint_to_ticks(c, c->q_max);
        int32_t lo = clamp_i32(a < z ? a : z, 0, STRIDE_DXL_TICKS_PER_REV - 1);
        int32_t hi = clamp_i32(a < z ? z : a, 0, STRIDE_DXL_TICKS_PER_REV - 1);
        stride_dxl_put32(&d[0], (uint32_t)hi); /* 48 Max Position Limit */
        stride_dxl_put32(&d[4], (uint32_t)lo); /* 52 Min Position Limit */
        write_reg(b, i, STRIDE_DXL_ADDR_MAX_POSITION, d, 8);
        return true;
    }
    case B_CURRENT_LIMIT: {
        if (!(c->current_limit > 0.0f) || !m->has_current || m->current_limit_max == 0)
            return false;
        int32_t v = clamp_i32((int32_t)lroundf(c->current_limit / m->amp_per_count), 0, m->current_limit_max);
        stride_dxl_put16(d, (uint16_t)v);
        write_reg(b, i, STRIDE_DXL_ADDR_CURRENT_LIMIT, d, 2);
        return true;
    }
    case B_P_GAIN:
        /* the stiffness the controller's compliance compensation assumes is this gain's */
        if (c->p_gain == 0)
            return false;
        stride_dxl_put16(d, c->p_gain);
        write_reg(b, i, STRIDE_DXL_ADDR_POSITION_P_GAIN, d, 2);
        return true;
    case B_INDIRECT: {
        if (!b->cfg.sequence_check)
            return false;
        /* Indirect Address 1..4 -> Goal Position, 5 stays on itself (the tag byte),
         * 6..15 -> Present Current/Load .. Present Position (6..9 -> Present Position when
         * only the position is read) */
        uint8_t map[2 * (5 + STRIDE_DXL_FEEDBACK_LEN_FULL)];
        const int n_map = 5 + feedback_len(&b->cfg);
        const uint16_t first = (uint16_t)(m->feedback_addr + feedback_skip(&b->cfg));
        for (int k = 0; k < n_map; k++) {
            uint16_t target = k < 4 ? (uint16_t)(STRIDE_DXL_ADDR_GOAL_POSITION + k)
                            : k == 4 ? (uint16_t)(STRIDE_DXL_INDIRECT_DATA + 4)
                                     : (uint16_t)(first + (k - 5));
            stride_dxl_put16(&map[2 * k], target);
        }
        write_reg(b, i, STRIDE_DXL_INDIRECT_ADDR, map, (size_t)(2 * n_map));
        return true;
    }
    case B_SRL:
        d[0] = b->cfg.status_return_level;
        write_reg(b, i, STRIDE_DXL_ADDR_STATUS_RETURN, d, 1);
        return true;
    default:
        return false;
    }
}

/* After a configuration step's transaction succeeded: what it changed. */
static void config_done(stride_dxl_bus *b, int i, uint8_t step)
{
    b->read_cache.valid = false; /* a Return Delay Time changes the read's timeout */
    if (step == B_RETURN_DELAY)
        b->rdt[i] = b->cfg.return_delay;
    else if (step == B_SRL)
        b->srl[i] = b->cfg.status_return_level;
}

static void finish_state(stride_dxl_bus *b)
{
    b->state = stride_dxl_fault_mask(b) ? STRIDE_DXL_FAULT : STRIDE_DXL_READY;
}

static void boot_issue(stride_dxl_bus *b)
{
    int n = b->cfg.n_servos;
    for (;;) {
        if (b->step == B_PING && b->index >= n) {
            /* every servo pinged: refuse to go on when one is missing or of the wrong model */
            for (int i = 0; i < n; i++)
                if (b->servo[i].fault & (STRIDE_DXL_FAULT_MISSING | STRIDE_DXL_FAULT_MODEL)) {
                    b->state = STRIDE_DXL_BOOT_FAILED;
                    b->job = STRIDE_DXL_JOB_NONE;
                    return;
                }
            b->step = B_READ_STATE;
            b->index = 0;
        }
        if (b->step != B_PING && b->index >= n) {
            b->index = 0;
            b->step++;
        }
        if (b->step >= B_END) {
            b->job = STRIDE_DXL_JOB_NONE;
            b->state = stride_dxl_fault_mask(b) ? STRIDE_DXL_BOOT_FAILED : STRIDE_DXL_READY;
            return;
        }
        if (config_step(b, b->index, b->step))
            return;
        b->index++;
    }
}

static void boot_done(stride_dxl_bus *b)
{
    int i = b->index;
    stride_dxl_txn *t = &b->txn;
    if (t->failed && t->tries < b->cfg.max_retries) {
        txn_restart(b);
        return;
    }
    if (b->step == B_PING) {
        if (t->failed)
            b->servo[i].fault |= STRIDE_DXL_FAULT_MISSING;
        else if (b->servo[i].model_number != b->cfg.servo[i].model_number)
            b->servo[i].fault |= STRIDE_DXL_FAULT_MODEL;
    } else if (t->failed) {
        b->servo[i].fault |= STRIDE_DXL_FAULT_CONFIG;
    } else {
        config_done(b, i, b->step);
    }
    b->index++;
    boot_issue(b);
}

void stride_dxl_boot(stride_dxl_bus *bus)
{
    if (bus->cfg.n_servos == 0)
        return;
    set_dir(bus, STRIDE_UART_RX);
    for (int i = 0; i < bus->cfg.n_servos; i++) {
        memset(&bus->servo[i], 0, sizeof bus->servo[i]);
        bus->servo[i].current = NAN;
        bus->servo[i].load = NAN;
        if (position_only(&bus->cfg))
            bus->servo[i].qd = NAN; /* never read */
        bus->srl[i] = 2;     /* power-up default; READ_STATE learns the real one */
        bus->rdt[i] = 254;   /* assume the longest Return Delay Time until it is written */
    }
    bus->read_cache.valid = false; /* Return Delay Times back to the assumed longest */
    bus->mask_stale = true;
    bus->alert_mask = 0;
    bus->reboot_mask = 0;
    bus->fed = false;
    bus->torque_request = -1;
    bus->torque_on = false;
    bus->state = STRIDE_DXL_BOOTING;
    bus->job = STRIDE_DXL_JOB_BOOT;
    bus->step = B_PING;
    bus->index = 0;
    bus->txn.phase = PH_IDLE;
    boot_issue(bus);
}

/* -- cycle -- */

static uint32_t active_mask(const stride_dxl_bus *b)
{
    uint32_t m = 0;
    for (int i = 0; i < b->cfg.n_servos; i++)
        if (!(b->servo[i].fault & (STRIDE_DXL_FAULT_NO_REPLY | STRIDE_DXL_FAULT_MISSING)))
            m |= BIT(i);
    return m;
}

static stride_dxl_read_mode read_mode(const stride_dxl_bus *b)
{
    if (b->cfg.read_mode != STRIDE_DXL_READ_AUTO)
        return b->cfg.read_mode;
    return b->same_layout ? STRIDE_DXL_READ_FAST_SYNC : STRIDE_DXL_READ_FAST_BULK;
}

static void cycle_read(stride_dxl_bus *b, uint32_t mask, stride_dxl_read_mode mode)
{
    stride_dxl_read_cache *rc = &b->read_cache;
    stride_dxl_txn *t = &b->txn;
    if (rc->valid && rc->mask == mask && rc->mode == (uint8_t)mode && rc->seq == b->cfg.sequence_check &&
        rc->feedback == (uint8_t)b->cfg.feedback && rc->margin_us == b->cfg.reply_margin_us) {
        /* the tick's usual read: as built before, with its expectations and timeout */
        memcpy(t->tx, rc->tx, rc->tx_len);
        txn_begin(t, rc->tx_len, rc->reply);
        t->n_expect = rc->n_expect;
        memcpy(t->expect, rc->expect, rc->n_expect);
        memcpy(t->expect_len, rc->expect_len, sizeof t->expect_len[0] * rc->n_expect);
        t->timeout_us = rc->timeout_us;
        t->reply_bytes = rc->reply_bytes;
        t->timed = true;
        t->cached = true;
        return;
    }
    uint8_t p[4 + 5 * STRIDE_DXL_MAX_SERVOS];
    size_t n = 0;
    bool bulk = mode == STRIDE_DXL_READ_BULK || mode == STRIDE_DXL_READ_FAST_BULK;
    bool fast = mode == STRIDE_DXL_READ_FAST_SYNC || mode == STRIDE_DXL_READ_FAST_BULK;
    bool seq = b->cfg.sequence_check;
    const uint16_t skip = feedback_skip(&b->cfg), len = stride_dxl_read_len(&b->cfg);
    uint16_t sync_addr = seq ? STRIDE_DXL_SEQ_READ_ADDR : (uint16_t)(FEEDBACK_ADDR + skip);
    if (!bulk) {
        stride_dxl_put16(&p[0], sync_addr);
        stride_dxl_put16(&p[2], len);
        n = 4;
    }
    for (int i = 0; i < b->cfg.n_servos; i++) {
        if (!(mask & BIT(i)))
            continue;
        p[n++] = b->cfg.servo[i].id;
        if (bulk) {
            stride_dxl_put16(&p[n], seq ? STRIDE_DXL_SEQ_READ_ADDR : (uint16_t)(b->model[i]->feedback_addr + skip));
            stride_dxl_put16(&p[n + 2], len);
            n += 4;
        }
    }
    uint8_t inst = bulk ? (fast ? STRIDE_DXL_FAST_BULK_READ : STRIDE_DXL_BULK_READ)
                        : (fast ? STRIDE_DXL_FAST_SYNC_READ : STRIDE_DXL_SYNC_READ);
    txn_new(b, STRIDE_DXL_BROADCAST_ID, inst, p, n, fast ? RP_FAST : RP_EACH);
    for (int i = 0; i < b->cfg.n_servos; i++)
        if (mask & BIT(i))
            txn_expect(b, i, len);
    txn_timeout(b); /* what it depends on (baud, lengths, delays, margin) is in the key or clears it */
    b->dec_has_cached = false; /* the cache's layout changes here */
    rc->valid = t->tx_len > 0 && t->tx_len <= sizeof rc->tx;
    if (!rc->valid)
        return;
    rc->mask = mask;
    rc->mode = (uint8_t)mode;
    rc->seq = b->cfg.sequence_check;
    rc->feedback = (uint8_t)b->cfg.feedback;
    rc->margin_us = b->cfg.reply_margin_us;
    rc->reply = t->reply;
    rc->n_expect = t->n_expect;
    rc->tx_len = t->tx_len;
    memcpy(rc->tx, t->tx, t->tx_len);
    memcpy(rc->expect, t->expect, t->n_expect);
    memcpy(rc->expect_len, t->expect_len, sizeof t->expect_len[0] * t->n_expect);
    rc->timeout_us = t->timeout_us;
    rc->reply_bytes = t->reply_bytes;
}

static void cycle_issue(stride_dxl_bus *b)
{
    int n = b->cfg.n_servos;
    for (;;) {
        switch (b->step) {
        case C_WRITE_POS: {
            uint8_t p[4 + 6 * STRIDE_DXL_MAX_SERVOS];
            bool seq = b->cfg.sequence_check;
            stride_dxl_put16(&p[0], seq ? STRIDE_DXL_INDIRECT_DATA : STRIDE_DXL_ADDR_GOAL_POSITION);
            stride_dxl_put16(&p[2], seq ? STRIDE_DXL_SEQ_WRITE_LEN : 4);
            /* ID and goal per servo, and the cycle's tag after each with the sequence check */
            uint8_t *o = &p[4];
            const stride_dxl_servo_config *sc = b->cfg.servo;
            const int32_t *goal = b->goal_ticks;
            const size_t step = seq ? 6u : 5u;
            const uint8_t tag = b->seq;
            for (int i = 0; i < n; i++, o += step) {
                o[0] = sc[i].id;
                stride_dxl_put32(&o[1], (uint32_t)goal[i]);
                o[5] = tag; /* the next servo's ID overwrites it without the check */
            }
            txn_new(b, STRIDE_DXL_BROADCAST_ID, STRIDE_DXL_SYNC_WRITE, p, (size_t)(o - p), RP_NONE);
            return;
        }
        case C_WRITE_CUR:
        case C_WRITE_PWM: {
            /* Goal Current of current-based position servos, Goal PWM of PWM servos: only
             * when the controller gave efforts (otherwise what the servos hold stays) */
            bool pwm = b->step == C_WRITE_PWM;
            uint8_t mode = pwm ? STRIDE_DXL_MODE_PWM : STRIDE_DXL_MODE_CURRENT_POSITION;
            uint8_t p[4 + 3 * STRIDE_DXL_MAX_SERVOS];
            stride_dxl_put16(&p[0], pwm ? STRIDE_DXL_ADDR_GOAL_PWM : STRIDE_DXL_ADDR_GOAL_CURRENT);
            stride_dxl_put16(&p[2], 2);
            size_t k = 4;
            for (int i = 0; i < n && b->write_effort; i++)
                if (b->cfg.servo[i].operating_mode == mode) {
                    p[k] = b->cfg.servo[i].id;
                    stride_dxl_put16(&p[k + 1], (uint16_t)b->goal_current[i]);
                    k += 3;
                }
            if (k == 4)
                break;
            txn_new(b, STRIDE_DXL_BROADCAST_ID, STRIDE_DXL_SYNC_WRITE, p, k, RP_NONE);
            return;
        }
        case C_READ: {
            uint32_t m = b->cycle_reads ? b->cycle_mask : 0u;
            if (!m)
                break;
            cycle_read(b, m, read_mode(b));
            return;
        }
        case C_READ_RETRY:
            break; /* issued by cycle_done when needed; reached here only to move past it */
        case C_HW:
            /* read Hardware Error Status of servos that raised the Alert bit, one by one */
            while (b->index < n && (b->alert_mask >> b->index)) {
                int i = b->index;
                if ((b->alert_mask & BIT(i)) && !(b->servo[i].fault & STRIDE_DXL_FAULT_HARDWARE)) {
                    read_reg(b, i, STRIDE_DXL_ADDR_HW_ERROR, 1);
                    return;
                }
                b->index++;
            }
            break;
        default: {
            /* end of cycle: book-keeping */
            b->job = STRIDE_DXL_JOB_NONE;
            if (!b->cycle_reads) { /* goals written, nothing read: no servo answered or missed */
                b->stats.write_cycles++;
                finish_state(b);
                return;
            }
            uint32_t expected = b->cycle_mask;
            uint32_t rtt = now_us(b) - b->cycle_t0;
            b->stats.rtt_last_us = rtt;
            if (rtt > b->stats.rtt_max_us)
                b->stats.rtt_max_us = rtt;
            b->stats.rtt_sum_us += rtt;
            /* a missed count changes only for a servo that missed this cycle or the last:
             * the usual cycle, every servo answering again, looks at none */
            const uint32_t touch = expected & (~b->cycle_got | b->missed_mask);
            for (int i = 0; touch && i < n; i++) {
                if (!(touch & BIT(i)))
                    continue;
                stride_dxl_servo_status *s = &b->servo[i];
                if (b->cycle_got & BIT(i)) {
                    s->missed = 0;
                    b->missed_mask &= ~BIT(i);
                } else {
                    b->missed_mask |= BIT(i);
                    if (++s->missed > b->cfg.max_missed_cycles) {
                        s->fault |= STRIDE_DXL_FAULT_NO_REPLY;
                        b->mask_stale = true;
                    }
                }
            }
            if (expected && (b->cycle_got & expected) == expected)
                b->stats.cycles++;
            else
                b->stats.cycles_partial++;
            b->alert_mask = 0;
            b->fed = true;
            finish_state(b);
            return;
        }
        }
        b->step++;
        b->index = 0;
    }
}

static void cycle_done(stride_dxl_bus *b)
{
    stride_dxl_txn *t = &b->txn;
    if (b->step == C_READ || b->step == C_READ_RETRY) {
        uint32_t missing = b->cycle_mask & ~b->cycle_got;
        if (t->failed && missing && b->read_tries < b->cfg.max_retries) {
            /* retry with SYNC_READ of the missing servos: separate replies show who is silent */
            b->read_tries++;
            b->stats.retries++;
            cycle_read(b, missing, STRIDE_DXL_READ_SYNC);
            b->step = C_READ_RETRY;
            return;
        }
        b->step = C_HW;
        b->index = 0;
    } else if (b->step == C_HW) {
        b->index++;
    } else {
        b->step++;
        b->index = 0;
    }
    cycle_issue(b);
}

static bool cycle_begin(stride_dxl_bus *bus, const float *q_goal, const float *effort_goal, bool reads)
{
    if ((bus->state != STRIDE_DXL_READY && bus->state != STRIDE_DXL_FAULT) || bus->job != STRIDE_DXL_JOB_NONE) {
        bus->stats.overruns++;
        return false;
    }
    const int n = bus->cfg.n_servos;
    const uint32_t sent = bus->goal_sent;
    for (int i = 0; i < n; i++) {
        const stride_dxl_servo_config *c = &bus->cfg.servo[i];
        float q = q_goal[i];
        if (!isfinite(q)) {
            /* never a wild target: hold the last goal sent (or where the servo is) */
            bus->stats.bad_goals++;
            q = sent & BIT(i) ? ticks_to_joint(c, bus->goal_ticks[i])
                              : (bus->servo[i].valid ? bus->servo[i].q : 0.5f * (c->q_min + c->q_max));
        }
        const float lo = bus->goal_lo[i], hi = bus->goal_hi[i]; /* +-inf: no limits to keep */
        q = q < lo ? lo : (q > hi ? hi : q);
        bus->goal_ticks[i] = to_ticks(bus->dir[i], c->offset, q);
    }
    bus->goal_sent = sent | LOW_BITS(n);
    memset(bus->goal_current, 0, sizeof bus->goal_current[0] * (size_t)n);
    for (int i = 0; effort_goal && i < n; i++) {
        const stride_dxl_servo_config *c = &bus->cfg.servo[i];
        if (!isfinite(effort_goal[i])) {
            bus->stats.bad_goals++; /* no effort rather than a wild one */
        } else if (c->operating_mode == STRIDE_DXL_MODE_PWM) {
            int32_t v = (int32_t)lroundf((float)c->direction * effort_goal[i] * (float)STRIDE_DXL_PWM_MAX);
            bus->goal_current[i] = (int16_t)clamp_i32(v, -STRIDE_DXL_PWM_MAX, STRIDE_DXL_PWM_MAX);
        } else if (bus->model[i]->has_current) {
            int32_t lim = bus->model[i]->current_limit_max;
            int32_t v = (int32_t)lroundf((float)c->direction * effort_goal[i] / bus->model[i]->amp_per_count);
            bus->goal_current[i] = (int16_t)clamp_i32(v, -lim, lim);
        }
    }
    bus->write_effort = effort_goal != NULL;
    bus->cycle_reads = reads;
    bus->fed = false;
    bus->job = STRIDE_DXL_JOB_CYCLE;
    bus->step = C_WRITE_POS;
    bus->index = 0;
    bus->cycle_got = 0;
    /* who is read: only a boot, a reboot or a servo falling silent at a cycle's end changes it */
    if (bus->mask_stale) {
        bus->cycle_mask = active_mask(bus);
        bus->mask_stale = false;
    }
    bus->read_tries = 0;
    bus->seq++;
    bus->cycle_t0 = now_us(bus);
    cycle_issue(bus);
    return true;
}

bool stride_dxl_cycle_start(stride_dxl_bus *bus, const float *q_goal, const float *effort_goal)
{
    return cycle_begin(bus, q_goal, effort_goal, true);
}

bool stride_dxl_cycle_write(stride_dxl_bus *bus, const float *q_goal, const float *effort_goal)
{
    return cycle_begin(bus, q_goal, effort_goal, false);
}

bool stride_dxl_fed(const stride_dxl_bus *bus) { return bus->fed && bus->job == STRIDE_DXL_JOB_NONE; }

/* -- reboot -- */

static void reboot_issue(stride_dxl_bus *b)
{
    int i = b->index;
    switch (b->step) {
    case R_REBOOT:
        b->job_t0 = now_us(b);
        txn_one(b, i, STRIDE_DXL_REBOOT, NULL, 0, expects_write_reply(b, i), 0);
        return;
    case R_WAIT:
        txn_one(b, i, STRIDE_DXL_PING, NULL, 0, true, 3);
        return;
    case R_READ_STATE:
        b->srl[i] = 2; /* RAM is back at its power-up values */
        config_step(b, i, B_READ_STATE);
        return;
    case R_P_GAIN: /* a RAM register: back at the factory value after a reboot */
        if (config_step(b, i, B_P_GAIN))
            return;
        b->step = R_INDIRECT;
        /* fall through */
    case R_INDIRECT:
        if (!config_step(b, i, B_INDIRECT)) {
            b->step = R_SRL;
            config_step(b, i, B_SRL);
        }
        return;
    case R_SRL:
        config_step(b, i, B_SRL);
        return;
    default:
        b->job = STRIDE_DXL_JOB_NONE;
        if (b->state != STRIDE_DXL_BOOT_FAILED) /* after a failed boot, only a new boot makes it ready */
            finish_state(b);
        return;
    }
}

static void reboot_done(stride_dxl_bus *b)
{
    int i = b->index;
    stride_dxl_txn *t = &b->txn;
    stride_dxl_servo_status *s = &b->servo[i];
    switch (b->step) {
    case R_REBOOT:
        if (t->failed && t->tries < b->cfg.max_retries) {
            txn_restart(b);
            return;
        }
        s->fault = 0;
        s->hw_error = 0;
        s->missed = 0;
        b->missed_mask &= ~BIT(i);
        b->step = R_WAIT;
        break;
    case R_WAIT:
        if (t->failed) {
            if ((uint32_t)(now_us(b) - b->job_t0) < b->cfg.reboot_timeout_us) {
                txn_restart(b); /* keep pinging until it is back */
                return;
            }
            s->fault |= STRIDE_DXL_FAULT_NO_REPLY;
            b->step = R_END;
        } else {
            b->step = R_READ_STATE;
        }
        break;
    case R_READ_STATE:
    case R_P_GAIN:
    case R_INDIRECT:
    case R_SRL:
        if (t->failed && t->tries < b->cfg.max_retries) {
            txn_restart(b);
            return;
        }
        if (t->failed)
            s->fault |= STRIDE_DXL_FAULT_CONFIG;
        else if (b->step == R_SRL)
            config_done(b, i, B_SRL);
        b->step++;
        break;
    default:
        b->step = R_END;
        break;
    }
    reboot_issue(b);
}

static void start_pending(stride_dxl_bus *b)
{
    bool running = b->state == STRIDE_DXL_READY || b->state == STRIDE_DXL_FAULT;
    /* a reboot may also clear a hardware error that failed the boot (boot again after it) */
    if (!running && !(b->state == STRIDE_DXL_BOOT_FAILED && b->reboot_mask))
        return;
    if (b->reboot_mask) {
        int i = 0;
        while (!(b->reboot_mask & BIT(i)))
            i++;
        b->reboot_mask &= ~BIT(i);
        b->mask_stale = true; /* its faults are cleared, or it stays silent */
        b->job = STRIDE_DXL_JOB_REBOOT;
        b->step = R_REBOOT;
        b->index = (uint8_t)i;
        reboot_issue(b);
    } else if (running && b->torque_request >= 0) {
        uint8_t p[4 + 2 * STRIDE_DXL_MAX_SERVOS];
        stride_dxl_put16(&p[0], STRIDE_DXL_ADDR_TORQUE_ENABLE);
        stride_dxl_put16(&p[2], 1);
        size_t k = 4;
        for (int i = 0; i < b->cfg.n_servos; i++) {
            p[k++] = b->cfg.servo[i].id;
            p[k++] = (uint8_t)b->torque_request;
        }
        b->torque_on = b->torque_request == 1;
        b->torque_request = -1;
        b->job = STRIDE_DXL_JOB_TORQUE;
        txn_new(b, STRIDE_DXL_BROADCAST_ID, STRIDE_DXL_SYNC_WRITE, p, k, RP_NONE);
    }
}

bool stride_dxl_poll(stride_dxl_bus *bus)
{
    /* a few rounds: a step that completes at once (no reply) lets the next one start now */
    for (int round = 0; round < 4; round++) {
        if (bus->job == STRIDE_DXL_JOB_NONE)
            start_pending(bus);
        if (bus->job == STRIDE_DXL_JOB_NONE)
            return false;
        if (!txn_poll(bus))
            return true;
        bus->txn.phase = PH_IDLE;
        switch (bus->job) {
        case STRIDE_DXL_JOB_BOOT: boot_done(bus); break;
        case STRIDE_DXL_JOB_CYCLE: cycle_done(bus); break;
        case STRIDE_DXL_JOB_REBOOT: reboot_done(bus); break;
        default: bus->job = STRIDE_DXL_JOB_NONE; break;
        }
    }
    return bus->job != STRIDE_DXL_JOB_NONE;
}

void stride_dxl_set_torque(stride_dxl_bus *bus, bool on) { bus->torque_request = on ? 1 : 0; }

bool stride_dxl_reboot(stride_dxl_bus *bus, int i)
{
    if (i < 0 || i >= bus->cfg.n_servos)
        return false;
    bus->reboot_mask |= BIT(i);
    return true;
}

bool stride_dxl_busy(const stride_dxl_bus *bus) { return bus->job != STRIDE_DXL_JOB_NONE; }
stride_dxl_state stride_dxl_get_state(const stride_dxl_bus *bus) { return bus->state; }
const stride_dxl_stats *stride_dxl_get_stats(const stride_dxl_bus *bus) { return &bus->stats; }

const stride_dxl_servo_status *stride_dxl_servo(const stride_dxl_bus *bus, int i)
{
    return (i >= 0 && i < bus->cfg.n_servos) ? &bus->servo[i] : NULL;
}

uint32_t stride_dxl_fault_mask(const stride_dxl_bus *bus)
{
    uint32_t m = 0;
    for (int i = 0; i < bus->cfg.n_servos; i++)
        if (bus->servo[i].fault)
            m |= BIT(i);
    return m;
}

const char *stride_dxl_state_str(stride_dxl_state s)
{
    switch (s) {
    case STRIDE_DXL_OFF: return "off";
    case STRIDE_DXL_BOOTING: return "booting";
    case STRIDE_DXL_READY: return "ready";
    case STRIDE_DXL_BOOT_FAILED: return "boot-failed";
    case STRIDE_DXL_FAULT: return "fault";
    }
    return "?";
}
