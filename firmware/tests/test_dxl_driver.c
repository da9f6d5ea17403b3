/* Tests of the bus driver (stride_dxl) with a fake UART, a fake clock and small fake
 * servos in this file: the boot sequence and its refusals, a cycle's packets and unit
 * conversion, reply timeouts to the microsecond as computed from baud and packet length,
 * the bounded retry, Alert / Hardware Error Status, reboot, overruns, half-duplex
 * direction. Deterministic: time only moves when the test moves it. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "stride_dxl.h"

/* ---- fakes ---------------------------------------------------------------------------- */

static uint32_t fake_now;
static uint32_t clock_now(void *ctx) { (void)ctx; return fake_now; }

typedef struct {
    uint8_t tx[8192];
    size_t tx_len, tx_seen;
    uint8_t rx[8192];
    size_t rx_len, rx_pos;
    stride_uart_dir dir;
    int switches;
    int release_asks;        /* STRIDE_UART_RX_AFTER_TX: each checked to follow a whole packet */
    size_t ask_at;           /* tx_len at the last one */
    int tx_packets_seen;
    size_t chunk;            /* bytes accepted per write call */
    bool trickle;            /* only rx[.. rx_vis) has landed (a reply arriving byte by byte) */
    size_t rx_vis;
} fake_uart;

static fake_uart U;

static size_t u_write(void *ctx, const uint8_t *d, size_t n)
{
    (void)ctx;
    assert_int_equal(U.dir, STRIDE_UART_TX); /* the line must be ours while we send */
    if (n > U.chunk) n = U.chunk;            /* accept a few bytes per call: writes may be partial */
    memcpy(&U.tx[U.tx_len], d, n);
    U.tx_len += n;
    return n;
}
static size_t u_read(void *ctx, uint8_t *b, size_t cap)
{
    (void)ctx;
    size_t n = (U.trickle && U.rx_vis < U.rx_len ? U.rx_vis : U.rx_len) - U.rx_pos;
    if (n > cap) n = cap;
    memcpy(b, &U.rx[U.rx_pos], n);
    U.rx_pos += n;
    return n;
}
static size_t u_avail(void *ctx) { (void)ctx; return (U.trickle && U.rx_vis < U.rx_len ? U.rx_vis : U.rx_len) - U.rx_pos; }
static bool u_tx_done(void *ctx) { (void)ctx; return true; }
static void u_dir(void *ctx, stride_uart_dir d)
{
    (void)ctx;
    if (d == STRIDE_UART_RX_AFTER_TX) {
        /* asked for once the packet is all accepted: the bytes since the last ask are one
         * whole packet (header, then 7 + its length field) and the line is still ours. This
         * fake, like a port without a transmit-complete interrupt, keeps driving the line. */
        assert_int_equal(U.dir, STRIDE_UART_TX);
        const uint8_t *p = &U.tx[U.ask_at];
        assert_true(U.tx_len >= U.ask_at + 7u);
        assert_true(p[0] == 0xFF && p[1] == 0xFF && p[2] == 0xFD && p[3] == 0x00);
        assert_int_equal(U.tx_len - U.ask_at, 7u + stride_dxl_get16(&p[5]));
        U.ask_at = U.tx_len;
        U.release_asks++;
        return;
    }
    if (d != U.dir) U.switches++;
    U.dir = d;
}

typedef struct {
    uint8_t id;
    uint16_t model;
    uint8_t reg[700];
    bool silent;
    bool deaf_to_sync_write;  /* misses every SYNC_WRITE (a lost packet) */
    bool bad_fast_crc;        /* its part of a fast reply ends with a wrong CRC */
    uint8_t fast_id;          /* not 0: the ID it puts in its part of a fast reply */
} fake_servo;

/* X-series indirect addressing: Indirect Data k (224 + k - 1) stands for the address held
 * in Indirect Address k (168 + 2 (k - 1)); by default each one stands for itself */
static uint16_t resolve(const fake_servo *s, uint16_t a)
{
    return (a >= 224 && a < 252) ? stride_dxl_get16(&s->reg[168 + 2 * (a - 224)]) : a;
}
static void reg_read(const fake_servo *s, uint16_t a, uint16_t n, uint8_t *out)
{
    for (uint16_t k = 0; k < n; k++)
        out[k] = s->reg[resolve(s, (uint16_t)(a + k))];
}
static void reg_write(fake_servo *s, uint16_t a, const uint8_t *d, uint16_t n)
{
    for (uint16_t k = 0; k < n; k++)
        s->reg[resolve(s, (uint16_t)(a + k))] = d[k];
}

static fake_servo S[STRIDE_DXL_MAX_SERVOS];
static int n_fake;
static uint8_t last_read[64];  /* parameters of the last broadcast read the servos saw */
static size_t last_read_n;
static uint8_t last_read_inst;
static stride_dxl_decoder servo_dec;
static stride_dxl_packet ipkt;

static void put_status(uint8_t id, uint8_t err, const uint8_t *p, size_t n)
{
    uint8_t body[300];
    body[0] = err;
    memcpy(&body[1], p, n);
    U.rx_len += stride_dxl_encode(&U.rx[U.rx_len], sizeof U.rx - U.rx_len, id, 0x55, body, n + 1);
}

static fake_servo *servo_by_id(uint8_t id)
{
    for (int i = 0; i < n_fake; i++)
        if (S[i].id == id) return &S[i];
    return NULL;
}

static void power_on(fake_servo *s)
{
    s->reg[64] = 0; s->reg[68] = 2; s->reg[70] = 0;
    stride_dxl_put16(&s->reg[84], 800); /* Position P Gain: RAM, factory value */
    for (int k = 0; k < 28; k++)
        stride_dxl_put16(&s->reg[168 + 2 * k], (uint16_t)(224 + k));
}

static void add_servo(uint8_t id, uint16_t model)
{
    fake_servo *s = &S[n_fake++];
    memset(s, 0, sizeof *s);
    s->id = id;
    s->model = model;
    stride_dxl_put16(&s->reg[0], model);
    s->reg[9] = 250;
    s->reg[11] = 3;
    stride_dxl_put32(&s->reg[132], 2048);
    power_on(s);
}

static uint8_t alert(const fake_servo *s) { return s->reg[70] ? 0x80 : 0; }

/* the servos answer every complete instruction sent so far */
static void serve(void)
{
    while (U.tx_seen < U.tx_len) {
        size_t n = stride_dxl_decoder_push(&servo_dec, &U.tx[U.tx_seen], U.tx_len - U.tx_seen);
        U.tx_seen += n;
    }
    while (stride_dxl_decoder_next(&servo_dec, &ipkt)) {
        U.tx_packets_seen++;
        const uint8_t *p = ipkt.params;
        if (ipkt.id == 0xFE) {
            if (ipkt.inst == STRIDE_DXL_SYNC_WRITE) {
                uint16_t a = stride_dxl_get16(p), l = stride_dxl_get16(&p[2]);
                for (size_t k = 4; k + 1u + l <= ipkt.n_params; k += 1u + l) {
                    fake_servo *s = servo_by_id(p[k]);
                    if (s && !s->deaf_to_sync_write) reg_write(s, a, &p[k + 1], l);
                }
            } else if (ipkt.inst == STRIDE_DXL_FAST_SYNC_READ || ipkt.inst == STRIDE_DXL_SYNC_READ ||
                       ipkt.inst == STRIDE_DXL_FAST_BULK_READ || ipkt.inst == STRIDE_DXL_BULK_READ) {
                /* each servo's (ID, address, length): one address and length for all in a sync
                 * read, (ID, address, length) per servo in a bulk read */
                const bool bulk = ipkt.inst == STRIDE_DXL_FAST_BULK_READ || ipkt.inst == STRIDE_DXL_BULK_READ;
                last_read_inst = ipkt.inst;
                last_read_n = ipkt.n_params < sizeof last_read ? ipkt.n_params : sizeof last_read;
                memcpy(last_read, p, last_read_n);
                const size_t n = bulk ? ipkt.n_params / 5u : ipkt.n_params - 4u;
                uint8_t ids[32];
                uint16_t addr[32], len[32];
                for (size_t k = 0; k < n && k < 32; k++) {
                    ids[k] = bulk ? p[5 * k] : p[4 + k];
                    addr[k] = stride_dxl_get16(bulk ? &p[5 * k + 1] : p);
                    len[k] = stride_dxl_get16(bulk ? &p[5 * k + 3] : &p[2]);
                }
                if (ipkt.inst == STRIDE_DXL_SYNC_READ || ipkt.inst == STRIDE_DXL_BULK_READ) {
                    for (size_t k = 0; k < n; k++) {
                        fake_servo *s = servo_by_id(ids[k]);
                        uint8_t data[64];
                        if (s && !s->silent) {
                            reg_read(s, addr[k], len[k], data);
                            put_status(s->id, alert(s), data, len[k]);
                        }
                    }
                } else {
                    uint8_t *o = &U.rx[U.rx_len];
                    const uint8_t h[] = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0, 0, 0x55};
                    memcpy(o, h, 8);
                    size_t total = 1;
                    for (size_t j = 0; j < n; j++) total += len[j] + 4u;
                    stride_dxl_put16(&o[5], (uint16_t)total);
                    size_t k = 8;
                    bool broken = false;
                    for (size_t j = 0; j < n && !broken; j++) {
                        fake_servo *s = servo_by_id(ids[j]);
                        if (!s || s->silent) { broken = true; break; }
                        o[k++] = alert(s);
                        o[k++] = s->fast_id ? s->fast_id : s->id;
                        reg_read(s, addr[j], len[j], &o[k]);
                        k += len[j];
                        stride_dxl_put16(&o[k], (uint16_t)(stride_dxl_crc16(0, o, k) ^ (s->bad_fast_crc ? 0x0101u : 0u)));
                        k += 2;
                    }
                    U.rx_len += k; /* a silent servo leaves the packet short */
                }
            }
            continue;
        }
        fake_servo *s = servo_by_id(ipkt.id);
        if (!s || s->silent)
            continue;
        bool all = s->reg[68] == 2;
        switch (ipkt.inst) {
        case STRIDE_DXL_PING: {
            uint8_t r[3] = {(uint8_t)s->model, (uint8_t)(s->model >> 8), 46};
            put_status(s->id, alert(s), r, 3);
            break;
        }
        case STRIDE_DXL_READ: {
            uint8_t data[64];
            reg_read(s, stride_dxl_get16(p), stride_dxl_get16(&p[2]), data);
            put_status(s->id, alert(s), data, stride_dxl_get16(&p[2]));
            break;
        }
        case STRIDE_DXL_WRITE:
            reg_write(s, stride_dxl_get16(p), &p[2], (uint16_t)(ipkt.n_params - 2u));
            if (all) put_status(s->id, alert(s), NULL, 0);
            break;
        case STRIDE_DXL_REBOOT:
            if (all) put_status(s->id, alert(s), NULL, 0);
            power_on(s);
            break;
        default:
            break;
        }
    }
}

/* ---- helpers ---------------------------------------------------------------------------- */

static stride_dxl_bus bus;
static stride_dxl_config cfg;

static bool with_avail; /* give the driver stride_hal_uart.rx_available */

static void setup_bus(uint32_t baud)
{
    memset(&U, 0, sizeof U);
    U.dir = STRIDE_UART_RX;
    U.chunk = 7;
    fake_now = 1000;
    stride_dxl_decoder_init(&servo_dec);
    stride_hal_uart hal = {u_write, u_read, u_tx_done, u_dir, NULL, baud, with_avail ? u_avail : NULL};
    stride_hal_clock clk = {clock_now, NULL};
    int bad = 0;
    assert_true(stride_dxl_init(&bus, &cfg, &hal, &clk, &bad));
    assert_int_equal(bad, -1);
}

static void add_cfg(uint8_t id, uint16_t model, int8_t dir, float offset, uint8_t mode)
{
    stride_dxl_servo_config s = {id, model, dir, offset, -1.0f, 1.0f, mode, 0.0f, 0};
    assert_true(stride_dxl_config_add(&cfg, &s));
}

/* poll, let the servos answer, move time 1 us, until the job is done */
static int run(int max_steps)
{
    int steps = 0;
    while (stride_dxl_poll(&bus) && steps < max_steps) {
        serve();
        fake_now += 1;
        steps++;
    }
    serve(); /* what the last poll sent (a write needs no answer, but must arrive) */
    return steps;
}

static int setup(void **state)
{
    (void)state;
    n_fake = 0;
    with_avail = false;
    stride_dxl_config_defaults(&cfg);
    return 0;
}

/* ---- tests ------------------------------------------------------------------------------ */

static void test_boot_configures(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1060); add_servo(3, 1120);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1060, -1, 0.1f, 0); add_cfg(3, 1120, 1, 0.0f, STRIDE_DXL_MODE_CURRENT_POSITION);
    setup_bus(2000000);
    stride_dxl_boot(&bus);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_BOOTING);
    run(100000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    assert_int_equal(stride_dxl_fault_mask(&bus), 0);
    for (int i = 0; i < 3; i++) {
        assert_int_equal(S[i].reg[9], 0);   /* Return Delay Time */
        assert_int_equal(S[i].reg[68], 2);  /* Status Return Level */
        assert_int_equal(S[i].reg[64], 0);  /* torque off after boot */
    }
    assert_int_equal(S[2].reg[11], 5);      /* current-based position */
    /* limits: q in [-1, 1] -> ticks 2048 -+ 652; servo 2 reversed with offset 0.1 */
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[48]), 2048 + 652);
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[52]), 2048 - 652);
    assert_int_equal((int32_t)stride_dxl_get32(&S[1].reg[48]), 2048 + 652 + 65);
    assert_int_equal((int32_t)stride_dxl_get32(&S[1].reg[52]), 2048 - 652 + 65);
    assert_int_equal(stride_dxl_servo(&bus, 1)->model_number, 1060);
    assert_int_equal(U.dir, STRIDE_UART_RX); /* line released between packets */
    assert_true(U.switches >= 2 * 3 * 6);
    assert_int_equal(U.release_asks, U.tx_packets_seen); /* and asked to be, after each one */
}

/* The Position P Gain the model gives is written at boot and again after a reboot (the
 * stiffness the compliance compensation assumes); 0 leaves the servo's own. */
static void test_boot_writes_the_position_gain(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    stride_dxl_servo_config a = {1, 1020, 1, 0.0f, -1.0f, 1.0f, 0, 0.0f, 1600};
    stride_dxl_servo_config b = {2, 1020, 1, 0.0f, -1.0f, 1.0f, 0, 0.0f, 0};
    assert_true(stride_dxl_config_add(&cfg, &a));
    assert_true(stride_dxl_config_add(&cfg, &b));
    setup_bus(2000000);
    stride_dxl_boot(&bus);
    run(100000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    assert_int_equal(stride_dxl_get16(&S[0].reg[84]), 1600);
    assert_int_equal(stride_dxl_get16(&S[1].reg[84]), 800);
    /* a reboot puts the RAM back at its factory values: the driver writes the gain again */
    assert_true(stride_dxl_reboot(&bus, 0));
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    assert_int_equal(stride_dxl_get16(&S[0].reg[84]), 1600);
}

static void test_boot_refuses_missing_and_wrong_model(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1060, 1, 0.0f, 0); add_cfg(3, 1020, 1, 0.0f, 0);
    setup_bus(1000000);
    stride_dxl_boot(&bus);
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_BOOT_FAILED);
    assert_int_equal(stride_dxl_servo(&bus, 0)->fault, 0);
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, STRIDE_DXL_FAULT_MODEL);
    assert_int_equal(stride_dxl_servo(&bus, 2)->fault, STRIDE_DXL_FAULT_MISSING);
    assert_int_equal(S[0].reg[9], 250);      /* nothing configured */
    float q[3] = {0};
    assert_false(stride_dxl_cycle_start(&bus, q, NULL));
}

static void booted(void)
{
    stride_dxl_boot(&bus);
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
}

static void test_cycle_units(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1060); add_servo(3, 1120);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1060, -1, 0.1f, 0); add_cfg(3, 1120, -1, 0.0f, STRIDE_DXL_MODE_CURRENT_POSITION);
    setup_bus(4000000);
    booted();
    /* present state in servo units */
    stride_dxl_put32(&S[0].reg[132], 3072);                 /* +pi/2 */
    stride_dxl_put32(&S[0].reg[128], 100);                  /* 100 * 0.229 rpm */
    stride_dxl_put16(&S[0].reg[126], (uint16_t)-200);       /* -200 * 2.69 mA */
    stride_dxl_put32(&S[1].reg[132], 2048 + 65);            /* = offset 0.1 rad: q = 0 */
    stride_dxl_put16(&S[1].reg[126], 500);                  /* load 50 % */
    stride_dxl_put16(&S[2].reg[126], 100);
    float q[3] = {0.5f, 0.25f, -2.0f}, cur[3] = {0.0f, 0.0f, 0.538f};
    int tx0 = U.tx_packets_seen;
    assert_true(stride_dxl_cycle_start(&bus, q, cur));
    run(100000);
    assert_int_equal(U.tx_packets_seen - tx0, 3);          /* goal position, goal current, one read */
    const stride_dxl_servo_status *a = stride_dxl_servo(&bus, 0), *b = stride_dxl_servo(&bus, 1),
                                  *c = stride_dxl_servo(&bus, 2);
    assert_true(fabsf(a->q - 1.5707963f) < 1e-5f);
    assert_true(fabsf(a->qd - 100 * 0.229f * 6.2831853f / 60.0f) < 1e-4f);
    assert_true(fabsf(a->current - (-0.538f)) < 1e-4f);
    assert_true(isnan(a->load));
    assert_true(fabsf(b->q) < 2e-3f);
    assert_true(isnan(b->current));
    assert_true(fabsf(b->load - (-0.5f)) < 1e-6f);        /* direction -1 */
    assert_true(fabsf(c->current - (-0.269f)) < 1e-4f);
    /* goals in servo units: direction and offset applied, clamped to the joint limits */
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[116]), 2048 + 326);
    assert_int_equal((int32_t)stride_dxl_get32(&S[1].reg[116]), stride_dxl_joint_to_ticks(&cfg.servo[1], 0.25f));
    assert_int_equal((int32_t)stride_dxl_get32(&S[2].reg[116]), 2048 + 652); /* -2 clamped to -1, reversed */
    assert_int_equal((int16_t)stride_dxl_get16(&S[2].reg[102]), -200);       /* 0.538 A reversed */
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 1);
    assert_true(stride_dxl_servo(&bus, 0)->valid);
}

/* The goal conversion rounds as lroundf does (half away from zero), over the whole turn,
 * at the halves between two ticks and for a far-off angle (no limits to clamp it). */
static void test_joint_to_ticks_rounds_as_lroundf(void **st)
{
    (void)st;
    stride_dxl_servo_config c = {.id = 1, .model_number = 1020, .direction = -1, .offset = 0.01f};
    for (int k = -200000; k <= 200000; k++) {
        float q = (float)k * 1.7e-5f;
        for (int d = -1; d <= 1; d += 2) {
            c.direction = (int8_t)d;
            float angle = (float)c.direction * q + c.offset;
            assert_int_equal(stride_dxl_joint_to_ticks(&c, q),
                             (int32_t)lroundf(angle / STRIDE_DXL_RAD_PER_TICK) + STRIDE_DXL_POSITION_CENTRE);
        }
    }
    c.direction = 1;
    c.offset = 0.0f;
    for (int k = -3000; k <= 3000; k++) { /* exactly half a tick off: away from zero */
        float q = ((float)k + 0.5f) * STRIDE_DXL_RAD_PER_TICK;
        float angle = q;
        assert_int_equal(stride_dxl_joint_to_ticks(&c, q),
                         (int32_t)lroundf(angle / STRIDE_DXL_RAD_PER_TICK) + STRIDE_DXL_POSITION_CENTRE);
    }
    assert_int_equal(stride_dxl_joint_to_ticks(&c, 1e5f), (int32_t)lroundf(1e5f / STRIDE_DXL_RAD_PER_TICK) + 2048);
}

/* With rx_available the driver leaves a fast read's reply in the port's buffer while only
 * part of it has landed (a poll is a count and a compare), then takes it whole: the same
 * feedback as reading it as it comes. */
static void test_fast_reply_read_once_landed(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020); add_servo(3, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0); add_cfg(3, 1020, -1, 0.0f, 0);
    with_avail = true;
    setup_bus(4000000);
    booted();
    stride_dxl_put32(&S[0].reg[132], 3072); /* +pi/2 */
    stride_dxl_put32(&S[2].reg[132], 1024); /* -pi/2, reversed: +pi/2 */
    float q[3] = {0.0f, 0.0f, 0.0f};
    U.trickle = true;
    U.rx_vis = U.rx_len;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    for (int i = 0; i < 100 && U.rx_len == U.rx_vis; i++) { /* until the read's reply is queued */
        assert_true(stride_dxl_poll(&bus));
        serve();
    }
    assert_true(U.rx_len > U.rx_vis + 20);
    U.rx_vis = U.rx_pos + 20; /* 20 bytes of the reply have landed */
    size_t pos = U.rx_pos;
    assert_true(stride_dxl_poll(&bus));
    assert_int_equal(U.rx_pos, pos);       /* left where they are */
    assert_false(stride_dxl_servo(&bus, 0)->valid);
    U.rx_vis = U.rx_len;                   /* the rest */
    run(1000);
    assert_int_equal(U.rx_pos, U.rx_len);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 1);
    assert_true(fabsf(stride_dxl_servo(&bus, 0)->q - 1.5707963f) < 1e-5f);
    assert_true(fabsf(stride_dxl_servo(&bus, 1)->q) < 1e-5f);
    assert_true(fabsf(stride_dxl_servo(&bus, 2)->q - 1.5707963f) < 1e-5f);
}

/* With rx_available, a fast reply cut short by a silent servo never reaches its length: it
 * is left in the port's buffer until the read times out, then the retry's SYNC_READ finds
 * who answers (the short reply's bytes are cleared first, not taken for feedback). */
static void test_short_fast_reply_with_avail_retries(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020); add_servo(3, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0); add_cfg(3, 1020, 1, 0.0f, 0);
    with_avail = true;
    setup_bus(4000000);
    booted();
    S[2].silent = true;
    stride_dxl_put32(&S[0].reg[132], 3072); /* +pi/2 */
    uint32_t retries = stride_dxl_get_stats(&bus)->retries;
    float q[3] = {0.0f, 0.0f, 0.0f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    assert_true(run(1000000) < 1000000);
    assert_int_equal(stride_dxl_get_stats(&bus)->retries, retries + 1);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles_partial, 1);
    assert_true(stride_dxl_servo(&bus, 0)->valid && stride_dxl_servo(&bus, 1)->valid);
    assert_false(stride_dxl_servo(&bus, 2)->valid);
    assert_int_equal(stride_dxl_servo(&bus, 2)->missed, 1);
    assert_true(fabsf(stride_dxl_servo(&bus, 0)->q - 1.5707963f) < 1e-5f);
    assert_int_equal(U.rx_pos, U.rx_len); /* everything that came was read */
}

/* A fast reply whose packet CRC holds but one servo's part is wrong (its own CRC, or
 * another ID in its place): the parts before it are taken, that part and those after it are
 * not (even when valid), and the cycle's SYNC_READ retry asks only for those. */
static void test_fast_reply_part_refused(void **st)
{
    (void)st;
    for (int bad = 0; bad < 2; bad++) {
        n_fake = 0;
        memset(&cfg, 0, sizeof cfg);
        stride_dxl_config_defaults(&cfg);
        for (uint8_t id = 1; id <= 4; id++) {
            add_servo(id, 1060);
            add_cfg(id, 1060, 1, 0.0f, STRIDE_DXL_MODE_POSITION);
        }
        setup_bus(2000000);
        booted();
        if (bad == 0)
            S[1].bad_fast_crc = true; /* the last part's CRC is the packet's: a middle one */
        else
            S[1].fast_id = 9;
        stride_dxl_put32(&S[0].reg[132], 3072); /* +pi/2 */
        stride_dxl_put32(&S[3].reg[132], 1024); /* -pi/2 */
        uint32_t replies[4];
        for (int i = 0; i < 4; i++) replies[i] = stride_dxl_servo(&bus, i)->replies;
        const uint32_t retries = stride_dxl_get_stats(&bus)->retries, crc = stride_dxl_get_stats(&bus)->crc_errors;
        float q[4] = {0.0f, 0.0f, 0.0f, 0.0f};
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        assert_true(run(1000000) < 1000000);
        const stride_dxl_stats *stats = stride_dxl_get_stats(&bus);
        assert_int_equal(stats->retries, retries + 1);
        assert_int_equal(stats->crc_errors, crc); /* the packet itself was sound */
        assert_int_equal(last_read_inst, STRIDE_DXL_SYNC_READ);
        assert_int_equal(last_read_n, 4 + 3);    /* the retry: address, length, IDs 2, 3, 4 */
        assert_int_equal(last_read[4], 2);
        assert_int_equal(last_read[5], 3);
        assert_int_equal(last_read[6], 4);
        /* the first servo once (its fast part), the others once (the retry's replies) */
        for (int i = 0; i < 4; i++) {
            assert_int_equal(stride_dxl_servo(&bus, i)->replies, replies[i] + 1);
            assert_true(stride_dxl_servo(&bus, i)->valid);
            assert_int_equal(stride_dxl_servo(&bus, i)->missed, 0);
        }
        assert_true(fabsf(stride_dxl_servo(&bus, 0)->q - 1.5707963f) < 1e-5f);
        assert_true(fabsf(stride_dxl_servo(&bus, 3)->q + 1.5707963f) < 1e-5f);
        assert_int_equal(stats->cycles_partial, 0); /* everyone answered in the end */
        /* the fault gone, each next cycle is one fast read again: its reply layout is set
         * anew after the retry's plain replies (the read itself comes from the read cache) */
        S[1].bad_fast_crc = false;
        S[1].fast_id = 0;
        for (int c = 0; c < 2; c++) {
            const uint32_t r0 = stats->retries, c0 = stats->cycles;
            assert_true(stride_dxl_cycle_start(&bus, q, NULL));
            assert_true(run(1000000) < 1000000);
            assert_int_equal(stats->retries, r0);
            assert_int_equal(stats->cycles, c0 + 1);
            assert_int_equal(last_read_inst, STRIDE_DXL_FAST_SYNC_READ);
        }
    }
}

/* A write-only cycle (stride_dxl_cycle_write): the goals go out in one SYNC_WRITE and
 * nothing is read, so the servo status keeps the last read's feedback, a silent servo's
 * missed count does not move (reads count it), no round trip is booked, and
 * stride_dxl_fed says the status is not this cycle's. The next reading cycle reads again
 * and counts the silent servo's miss. */
static void test_write_only_cycle_reads_nothing(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    stride_dxl_put32(&S[0].reg[132], 3072); /* +pi/2 */
    float q[2] = {0.25f, -0.25f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(1000000);
    assert_true(stride_dxl_fed(&bus));
    const stride_dxl_stats *stats = stride_dxl_get_stats(&bus);
    const uint32_t cycles = stats->cycles, tx = stats->tx_packets, rx = stats->rx_packets;
    const uint32_t rtt_sum = (uint32_t)stats->rtt_sum_us, replies = stride_dxl_servo(&bus, 0)->replies;
    assert_true(fabsf(stride_dxl_servo(&bus, 0)->q - 1.5707963f) < 1e-5f);

    /* the servo moves and one falls silent: a write-only cycle sees neither */
    stride_dxl_put32(&S[0].reg[132], 1024); /* -pi/2 */
    S[1].silent = true;
    const int seen = U.tx_packets_seen;
    q[0] = 0.5f;
    assert_true(stride_dxl_cycle_write(&bus, q, NULL));
    assert_false(stride_dxl_fed(&bus)); /* in flight */
    run(1000000);
    assert_int_equal(U.tx_packets_seen, seen + 1); /* the SYNC_WRITE alone */
    assert_int_equal(stats->tx_packets, tx + 1);
    assert_int_equal(stats->rx_packets, rx);
    assert_int_equal(stats->write_cycles, 1);
    assert_int_equal(stats->cycles, cycles);
    assert_int_equal(stats->cycles_partial, 0);
    assert_int_equal((uint32_t)stats->rtt_sum_us, rtt_sum);
    assert_false(stride_dxl_fed(&bus));
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    for (int i = 0; i < 2; i++) assert_int_equal(stride_dxl_servo(&bus, i)->missed, 0);
    assert_int_equal(stride_dxl_servo(&bus, 0)->replies, replies);
    assert_true(fabsf(stride_dxl_servo(&bus, 0)->q - 1.5707963f) < 1e-5f); /* the last read's */
    /* the goal did go out, in servo units: 2048 + 0.5 rad */
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[116]), stride_dxl_joint_to_ticks(&cfg.servo[0], 0.5f));

    /* a reading cycle: the new position, and the silent servo's first miss */
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(1000000);
    assert_true(stride_dxl_fed(&bus));
    assert_true(fabsf(stride_dxl_servo(&bus, 0)->q + 1.5707963f) < 1e-5f);
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 1);
    assert_int_equal(stats->cycles_partial, 1);
    /* write-only cycles while it stays silent never fault it; reads do, after max_missed */
    for (int c = 0; c < 10; c++) {
        assert_true(stride_dxl_cycle_write(&bus, q, NULL));
        run(1000000);
    }
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 1);
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, 0);
    for (int c = 0; c < cfg.max_missed_cycles; c++) {
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        run(1000000);
    }
    assert_true(stride_dxl_servo(&bus, 1)->fault & STRIDE_DXL_FAULT_NO_REPLY);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_FAULT);
}

/* As many servos as the bus takes (STRIDE_DXL_MAX_SERVOS = 32, every bit of the masks): one
 * fast read brings them all, no retry, and every goal counts as sent. */
static void test_a_full_bus(void **st)
{
    (void)st;
    for (int i = 0; i < STRIDE_DXL_MAX_SERVOS; i++) {
        add_servo((uint8_t)(i + 1), 1060);
        add_cfg((uint8_t)(i + 1), 1060, 1, 0.0f, STRIDE_DXL_MODE_POSITION);
        stride_dxl_put32(&S[i].reg[132], (uint32_t)(2048 + 10 * i));
    }
    setup_bus(4000000);
    booted();
    float q[STRIDE_DXL_MAX_SERVOS] = {0};
    for (int c = 0; c < 3; c++) {
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        assert_true(run(1000000) < 1000000);
    }
    const stride_dxl_stats *stats = stride_dxl_get_stats(&bus);
    assert_int_equal(stats->retries, 0);
    assert_int_equal(stats->cycles, 3);
    assert_int_equal(stats->cycles_partial, 0);
    assert_int_equal(last_read_inst, STRIDE_DXL_FAST_SYNC_READ);
    for (int i = 0; i < STRIDE_DXL_MAX_SERVOS; i++) {
        assert_true(stride_dxl_servo(&bus, i)->valid);
        assert_true(fabsf(stride_dxl_servo(&bus, i)->q - (float)(10 * i) * STRIDE_DXL_RAD_PER_TICK) < 1e-5f);
        assert_int_equal(stride_dxl_get32(&S[i].reg[116]), 2048); /* Goal Position: q = 0 */
    }
    /* a goal that is not finite holds the last one sent, for the last servo (bit 31) too */
    q[STRIDE_DXL_MAX_SERVOS - 1] = NAN;
    stride_dxl_put32(&S[STRIDE_DXL_MAX_SERVOS - 1].reg[116], 0);
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(1000000);
    assert_int_equal(stride_dxl_get32(&S[STRIDE_DXL_MAX_SERVOS - 1].reg[116]), 2048);
}

static void test_efforts_only_when_given_and_pwm(void **st)
{
    (void)st;
    add_servo(1, 1120); add_servo(2, 1060);
    add_cfg(1, 1120, 1, 0.0f, STRIDE_DXL_MODE_CURRENT_POSITION); add_cfg(2, 1060, -1, 0.0f, STRIDE_DXL_MODE_PWM);
    setup_bus(2000000);
    booted();
    assert_int_equal(S[1].reg[11], 16);
    stride_dxl_put16(&S[0].reg[102], 777);  /* what the servo holds */
    float q[2] = {0.0f, 0.0f}, e[2] = {1.0f, 0.5f};
    int tx0 = U.tx_packets_seen;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(U.tx_packets_seen - tx0, 2);           /* goal position and the read only */
    assert_int_equal(stride_dxl_get16(&S[0].reg[102]), 777);
    tx0 = U.tx_packets_seen;
    assert_true(stride_dxl_cycle_start(&bus, q, e));
    run(100000);
    assert_int_equal(U.tx_packets_seen - tx0, 4);           /* + Goal Current, + Goal PWM */
    assert_int_equal(stride_dxl_get16(&S[0].reg[102]), 372); /* 1 A / 2.69 mA */
    assert_int_equal((int16_t)stride_dxl_get16(&S[1].reg[100]), -443); /* 50 % reversed */
    assert_int_equal(stride_dxl_cycle_bytes(&cfg), 14 + 12 + 17 + 17 + 16 + 8 + 30);
}

static void test_timeout_from_baud_and_length(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0);
    cfg.reply_margin_us = 100;
    cfg.max_retries = 1;
    setup_bus(1000000);
    booted();
    S[1].silent = true;
    U.chunk = sizeof U.tx; /* whole packets per write, so the read goes out in the first poll */
    float q[2] = {0};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    /* the SYNC_WRITE goes out with no reply; then FAST_SYNC_READ (14 + 2 bytes). Its reply:
     * 8 + 2 * (1 + 10 + 4) = 38 bytes (tag, feedback), +4 stuffing slack; Return Delay Time 0. */
    uint32_t expect = stride_dxl_wire_us(1000000, 16) + 100 + stride_dxl_wire_us(1000000, 38 + 4);
    assert_int_equal(expect, 160 + 100 + 420);
    int packets_before;
    stride_dxl_poll(&bus);                      /* sends SYNC_WRITE and FAST_SYNC_READ at once */
    uint32_t t_start = fake_now;
    serve();
    packets_before = U.tx_packets_seen;
    while (fake_now - t_start < expect) {       /* up to the deadline: waiting, no retry */
        fake_now++;
        stride_dxl_poll(&bus);
        serve();
        assert_int_equal(U.tx_packets_seen, packets_before);
    }
    fake_now++;                                 /* one microsecond past it: the retry goes out */
    stride_dxl_poll(&bus);
    serve();
    assert_int_equal(U.tx_packets_seen, packets_before + 1);
    /* the fast reply stopped short at the silent servo, so nobody's data came through:
     * SYNC_READ of both, whose separate replies show which one is silent */
    assert_int_equal(ipkt.inst, STRIDE_DXL_SYNC_READ);
    assert_int_equal(ipkt.n_params, 6);
    assert_int_equal(ipkt.params[4], 1);
    assert_int_equal(ipkt.params[5], 2);
    run(100000);
    const stride_dxl_stats *s = stride_dxl_get_stats(&bus);
    assert_int_equal(s->retries, 1);
    assert_int_equal(s->cycles_partial, 1);
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 1);
    assert_int_equal(stride_dxl_servo(&bus, 0)->missed, 0);
    /* after max_missed_cycles more misses it is faulted and left out; the bus keeps going */
    for (int k = 0; k < 3; k++) {
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        run(100000);
    }
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_FAULT);
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, STRIDE_DXL_FAULT_NO_REPLY);
    uint32_t replies = stride_dxl_servo(&bus, 0)->replies;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_servo(&bus, 0)->replies, replies + 1);
    /* it comes back after a reboot */
    S[1].silent = false;
    assert_true(stride_dxl_reboot(&bus, 1));
    run(10000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
}

static void test_all_silent_never_hangs(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    S[0].silent = S[1].silent = true;
    float q[2] = {0};
    for (int k = 0; k < 8; k++) {       /* past the point where every servo is faulted */
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        assert_true(run(100000) < 100000);
    }
    assert_int_equal(stride_dxl_fault_mask(&bus), 3);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_FAULT);
}

static void test_alert_reads_hardware_error_and_reboot_clears(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    S[1].reg[70] = 0x24; /* overheating + overload */
    float q[2] = {0};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_FAULT);
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, STRIDE_DXL_FAULT_HARDWARE);
    assert_int_equal(stride_dxl_servo(&bus, 1)->hw_error, 0x24);
    assert_true(stride_dxl_servo(&bus, 1)->last_error & 0x80);
    assert_int_equal(stride_dxl_fault_mask(&bus), 2);
    /* the next cycle reads both in one fast read again: its reply layout is set anew after
     * the Hardware Error Status read's plain reply */
    const uint32_t r0 = stride_dxl_get_stats(&bus)->retries, c0 = stride_dxl_get_stats(&bus)->cycles;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_get_stats(&bus)->retries, r0);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, c0 + 1);
    assert_true(stride_dxl_reboot(&bus, 1));
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    assert_int_equal(stride_dxl_servo(&bus, 1)->hw_error, 0);
    assert_int_equal(S[1].reg[70], 0);
}

static void test_hardware_error_at_boot(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1120);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1120, 1, 0.0f, 0);
    setup_bus(2000000);
    S[1].reg[70] = STRIDE_DXL_HW_VOLTAGE;
    stride_dxl_boot(&bus);
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_BOOT_FAILED);
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, STRIDE_DXL_FAULT_HARDWARE);
    assert_int_equal(stride_dxl_servo(&bus, 1)->hw_error, STRIDE_DXL_HW_VOLTAGE);
    assert_true(stride_dxl_reboot(&bus, 1));
    run(1000000);
    assert_int_equal(S[1].reg[70], 0);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_BOOT_FAILED); /* until booted again */
    booted();
}

static void test_overrun_and_torque(void **st)
{
    (void)st;
    add_servo(1, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    float q[1] = {0};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    assert_false(stride_dxl_cycle_start(&bus, q, NULL)); /* still busy: refused, not queued */
    assert_int_equal(stride_dxl_get_stats(&bus)->overruns, 1);
    run(100000);
    stride_dxl_set_torque(&bus, true);
    run(100000);
    assert_int_equal(S[0].reg[64], 1);
}

static void test_bad_configuration(void **st)
{
    (void)st;
    add_cfg(1, 1020, 1, 0.0f, 0);
    stride_dxl_servo_config dup = {1, 1020, 1, 0.0f, 0.0f, 0.0f, 0, 0.0f, 0};
    assert_false(stride_dxl_config_add(&cfg, &dup));
    stride_dxl_servo_config bad_dir = {2, 1020, 0, 0.0f, 0.0f, 0.0f, 0, 0.0f, 0};
    assert_false(stride_dxl_config_add(&cfg, &bad_dir));
    stride_dxl_servo_config xl_current = {3, 1060, 1, 0.0f, 0.0f, 0.0f, STRIDE_DXL_MODE_CURRENT_POSITION, 0.0f, 0};
    assert_true(stride_dxl_config_add(&cfg, &xl_current));
    stride_hal_uart hal = {u_write, u_read, u_tx_done, u_dir, NULL, 1000000, NULL};
    stride_hal_clock clk = {clock_now, NULL};
    int bad = 0;
    assert_false(stride_dxl_init(&bus, &cfg, &hal, &clk, &bad)); /* XL430 has no current mode */
    assert_int_equal(bad, 1);
    cfg.servo[1].model_number = 4242;
    assert_false(stride_dxl_init(&bus, &cfg, &hal, &clk, &bad)); /* unknown model */
    assert_int_equal(bad, 1);
}

static void test_cycle_bytes_reference_robot(void **st)
{
    (void)st;
    for (int i = 0; i < 21; i++)
        add_cfg((uint8_t)(i + 1), 1020, 1, 0.0f, 0);
    assert_int_equal(stride_dxl_cycle_bytes(&cfg), 140 + 35 + 323); /* with the sequence tag */
    cfg.sequence_check = false;
    assert_int_equal(stride_dxl_cycle_bytes(&cfg), 119 + 35 + 302);
    assert_int_equal(stride_dxl_wire_us(2000000, 456), 2280);
}

static void test_sequence_check_refuses_stale_feedback(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    /* boot mapped the windows: goal position + tag, tag + feedback */
    assert_int_equal(stride_dxl_get16(&S[0].reg[168]), 116);
    assert_int_equal(stride_dxl_get16(&S[0].reg[176]), 228);
    assert_int_equal(stride_dxl_get16(&S[0].reg[178]), 126);
    float q[2] = {0.1f, 0.2f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 1);
    assert_int_equal((int32_t)stride_dxl_get32(&S[1].reg[116]), stride_dxl_joint_to_ticks(&cfg.servo[1], 0.2f));
    /* servo 2 misses the write: its feedback carries last cycle's tag and is refused */
    S[1].deaf_to_sync_write = true;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    const stride_dxl_stats *s = stride_dxl_get_stats(&bus);
    assert_int_equal(s->cycles_partial, 1);
    assert_int_equal(s->stale_replies, 2);        /* the fast reply's part and the retry's */
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 1);
    assert_int_equal(stride_dxl_servo(&bus, 0)->missed, 0);
    S[1].deaf_to_sync_write = false;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 0);
}

static void test_without_sequence_check(void **st)
{
    (void)st;
    add_servo(1, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0);
    cfg.sequence_check = false;
    setup_bus(2000000);
    booted();
    assert_int_equal(stride_dxl_get16(&S[0].reg[168]), 224);  /* indirect map untouched */
    float q[1] = {0.3f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 1);
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[116]), stride_dxl_joint_to_ticks(&cfg.servo[0], 0.3f));
}

/* feedback = POSITION (the firmware's control loop): boot maps tag + Present Position into
 * the read window, each cycle reads 5 bytes a servo (4 without the tag) in every read mode,
 * the position arrives in joint units, velocity, current and load stay NaN, and the tag
 * still refuses stale feedback. */
static void test_position_only_feedback(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1060);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1060, -1, 0.1f, 0);
    cfg.feedback = STRIDE_DXL_FEEDBACK_POSITION;
    assert_int_equal(stride_dxl_read_len(&cfg), 5);
    setup_bus(2000000);
    booted();
    assert_int_equal(stride_dxl_get16(&S[0].reg[176]), 228);      /* Indirect Address 5: the tag */
    for (int k = 0; k < 4; k++) assert_int_equal(stride_dxl_get16(&S[0].reg[178 + 2 * k]), 132 + k);
    assert_int_equal(stride_dxl_get16(&S[0].reg[186]), 233);      /* Indirect Address 10: left alone */
    stride_dxl_put32(&S[0].reg[132], 3072);                       /* +pi/2 */
    stride_dxl_put32(&S[0].reg[128], 100);
    stride_dxl_put16(&S[0].reg[126], (uint16_t)-200);
    stride_dxl_put32(&S[1].reg[132], 2048 + 65 - 652);            /* reversed, offset 0.1: q = 1 */
    const stride_dxl_read_mode modes[] = {STRIDE_DXL_READ_AUTO, STRIDE_DXL_READ_SYNC, STRIDE_DXL_READ_BULK,
                                          STRIDE_DXL_READ_FAST_BULK};
    float q[2] = {0.1f, 0.2f};
    for (int seq = 1; seq >= 0; seq--) {
        for (size_t m = 0; m < sizeof modes / sizeof modes[0]; m++) {
            bus.cfg.read_mode = modes[m];
            bus.cfg.sequence_check = seq != 0; /* the map stays: without the tag the read goes to 132 */
            const stride_dxl_stats *stats = stride_dxl_get_stats(&bus);
            uint32_t rx0 = stats->rx_bytes, c0 = stats->cycles, r0 = stats->retries;
            assert_true(stride_dxl_cycle_start(&bus, q, NULL));
            run(100000);
            assert_int_equal(stats->cycles, c0 + 1);
            assert_int_equal(stats->retries, r0);
            uint32_t per = (uint32_t)(4 + seq), got = stats->rx_bytes - rx0;
            /* one fast reply (8 + 2 x (per + 4)) or two status packets (2 x (11 + per)) */
            if (modes[m] == STRIDE_DXL_READ_AUTO || modes[m] == STRIDE_DXL_READ_FAST_BULK)
                assert_int_equal(got, 8 + 2 * (per + 4));
            else
                assert_int_equal(got, 2 * (11 + per));
            const stride_dxl_servo_status *a = stride_dxl_servo(&bus, 0), *b = stride_dxl_servo(&bus, 1);
            assert_true(fabsf(a->q - 1.5707963f) < 1e-5f);
            assert_true(fabsf(b->q - 1.0f) < 2e-3f);
            assert_int_equal(a->raw_position, 3072);
            assert_true(isnan(a->qd) && isnan(a->current) && isnan(a->load));
            assert_true(isnan(b->qd) && isnan(b->current) && isnan(b->load));
        }
    }
    bus.cfg.read_mode = STRIDE_DXL_READ_AUTO;
    bus.cfg.sequence_check = true;
    S[1].deaf_to_sync_write = true; /* its tag is last cycle's: refused */
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(stride_dxl_get_stats(&bus)->stale_replies, 2);
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 1);
    /* the reference robot's cycle: the reply 126 bytes shorter */
    stride_dxl_config ref;
    stride_dxl_config_defaults(&ref);
    for (int i = 0; i < 21; i++) {
        stride_dxl_servo_config sc = {(uint8_t)(i + 1), 1020, 1, 0.0f, -1.0f, 1.0f, 0, 0.0f, 0};
        assert_true(stride_dxl_config_add(&ref, &sc));
    }
    ref.feedback = STRIDE_DXL_FEEDBACK_POSITION;
    assert_int_equal(stride_dxl_cycle_bytes(&ref), 140 + 35 + 197);
    ref.feedback = (stride_dxl_feedback)7; /* not a feedback set: refused */
    stride_hal_uart hal = {u_write, u_read, u_tx_done, u_dir, NULL, 2000000, NULL};
    stride_hal_clock clk = {clock_now, NULL};
    int bad = 0;
    assert_false(stride_dxl_init(&bus, &ref, &hal, &clk, &bad));
}

/* The tick's read instruction is built once and copied after (stride_dxl_read_cache): the
 * same packet and timeout every cycle; a servo that falls silent is left out of the next
 * read, and it is read again once a reboot brings it back. */
static void test_read_instruction_rebuilt_when_the_servos_change(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020); add_servo(3, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, 1, 0.0f, 0); add_cfg(3, 1020, 1, 0.0f, 0);
    cfg.max_missed_cycles = 1;
    setup_bus(2000000);
    booted();
    float q[3] = {0.1f, 0.2f, 0.3f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    const uint8_t all[7] = {228, 0, 11, 0, 1, 2, 3}; /* the tag's address, 11 bytes, IDs 1..3 */
    assert_int_equal(last_read_inst, STRIDE_DXL_FAST_SYNC_READ);
    assert_int_equal(last_read_n, sizeof all);
    assert_memory_equal(last_read, all, sizeof all);
    const uint32_t timeout = bus.txn.timeout_us;
    last_read_n = 0;
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(last_read_n, sizeof all);
    assert_memory_equal(last_read, all, sizeof all);
    assert_int_equal(bus.txn.timeout_us, timeout);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 2);
    /* servo 2 falls silent: after max_missed_cycles + 1 cycles it is faulted and not read */
    S[1].silent = true;
    for (int k = 0; k < 2; k++) {
        assert_true(stride_dxl_cycle_start(&bus, q, NULL));
        run(100000);
    }
    assert_int_equal(stride_dxl_servo(&bus, 1)->fault, STRIDE_DXL_FAULT_NO_REPLY);
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    const uint8_t two[6] = {228, 0, 11, 0, 1, 3};
    assert_int_equal(last_read_inst, STRIDE_DXL_FAST_SYNC_READ);
    assert_int_equal(last_read_n, sizeof two);
    assert_memory_equal(last_read, two, sizeof two);
    assert_true(bus.txn.timeout_us < timeout); /* one reply fewer to wait for */
    /* back after a reboot: read again, with the first packet's timeout */
    S[1].silent = false;
    assert_true(stride_dxl_reboot(&bus, 1));
    run(1000000);
    assert_int_equal(stride_dxl_get_state(&bus), STRIDE_DXL_READY);
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    assert_int_equal(last_read_n, sizeof all);
    assert_memory_equal(last_read, all, sizeof all);
    assert_int_equal(bus.txn.timeout_us, timeout);
    assert_int_equal(stride_dxl_servo(&bus, 1)->missed, 0);
}

/* A NaN or infinite goal (a bug upstream) never reaches a servo: it keeps its last goal,
 * and the count says it happened; a NaN effort writes no effort. */
static void test_non_finite_goals_are_never_sent(void **st)
{
    (void)st;
    add_servo(1, 1020); add_servo(2, 1020);
    add_cfg(1, 1020, 1, 0.0f, 0); add_cfg(2, 1020, -1, 0.0f, 0);
    setup_bus(2000000);
    booted();
    float q[2] = {0.3f, -0.2f};
    assert_true(stride_dxl_cycle_start(&bus, q, NULL));
    run(100000);
    int32_t t0 = (int32_t)stride_dxl_get32(&S[0].reg[116]), t1 = (int32_t)stride_dxl_get32(&S[1].reg[116]);
    assert_int_equal(t0, stride_dxl_joint_to_ticks(&cfg.servo[0], 0.3f));
    float bad[2] = {NAN, -INFINITY}, effort[2] = {NAN, NAN};
    assert_true(stride_dxl_cycle_start(&bus, bad, effort));
    run(100000);
    assert_int_equal((int32_t)stride_dxl_get32(&S[0].reg[116]), t0);
    assert_int_equal((int32_t)stride_dxl_get32(&S[1].reg[116]), t1);
    assert_int_equal(stride_dxl_get_stats(&bus)->bad_goals, 4);
    assert_int_equal(stride_dxl_get_stats(&bus)->cycles, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_joint_to_ticks_rounds_as_lroundf),
        cmocka_unit_test_setup(test_boot_configures, setup),
        cmocka_unit_test_setup(test_boot_writes_the_position_gain, setup),
        cmocka_unit_test_setup(test_short_fast_reply_with_avail_retries, setup),
        cmocka_unit_test_setup(test_boot_refuses_missing_and_wrong_model, setup),
        cmocka_unit_test_setup(test_cycle_units, setup),
        cmocka_unit_test_setup(test_efforts_only_when_given_and_pwm, setup),
        cmocka_unit_test_setup(test_timeout_from_baud_and_length, setup),
        cmocka_unit_test_setup(test_all_silent_never_hangs, setup),
        cmocka_unit_test_setup(test_alert_reads_hardware_error_and_reboot_clears, setup),
        cmocka_unit_test_setup(test_hardware_error_at_boot, setup),
        cmocka_unit_test_setup(test_overrun_and_torque, setup),
        cmocka_unit_test_setup(test_bad_configuration, setup),
        cmocka_unit_test_setup(test_cycle_bytes_reference_robot, setup),
        cmocka_unit_test_setup(test_fast_reply_part_refused, setup),
        cmocka_unit_test_setup(test_a_full_bus, setup),
        cmocka_unit_test_setup(test_write_only_cycle_reads_nothing, setup),
        cmocka_unit_test_setup(test_sequence_check_refuses_stale_feedback, setup),
        cmocka_unit_test_setup(test_fast_reply_read_once_landed, setup),
        cmocka_unit_test_setup(test_without_sequence_check, setup),
        cmocka_unit_test_setup(test_position_only_feedback, setup),
        cmocka_unit_test_setup(test_read_instruction_rebuilt_when_the_servos_change, setup),
        cmocka_unit_test_setup(test_non_finite_goals_are_never_sent, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
