/* Loader of the compiled model blob: the default model loads with the expected shape and
 * derived leg geometry; damaged blobs are refused with the right reason. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>
#include <math.h>
#include "stride_model.h"

static stride_model m;
static uint8_t buf[16384];

static void default_model_loads(void **state)
{
    (void)state;
    stride_model_result r = stride_model_load(&m, stride_model_default_blob, stride_model_default_blob_len);
    assert_int_equal(r.status, STRIDE_MODEL_OK);
    assert_true(m.n_joints >= 12 && m.n_joints <= STRIDE_MAX_JOINTS);
    assert_int_equal(m.n_bodies, m.n_joints + 1);
    assert_true(m.total_mass > 0.5f);
    for (int s = 0; s < 2; s++) {
        const stride_leg_geom *g = &m.leg_geom[s];
        assert_true(g->thigh > 0.01f && g->shank > 0.01f);
        /* straight leg: hip, knee, ankle nearly in line */
        assert_true(fabsf(g->length - (g->thigh + g->shank)) < 0.02f * g->length);
        /* left hip on +y, right on -y (REP-103) */
        assert_true(s == 0 ? g->hip.y > 0.0f : g->hip.y < 0.0f);
        assert_true(g->ankle.z < g->hip.z);
    }
    assert_int_equal(stride_model_joint_index(&m, m.joints[3].name), 3);
    assert_int_equal(stride_model_joint_index(&m, "no_such_joint"), -1);
}

static stride_model_status load_modified(size_t len)
{
    return stride_model_load(&m, buf, len).status;
}

static void damaged_blobs_refused(void **state)
{
    (void)state;
    size_t n = stride_model_default_blob_len;
    assert_true(n < sizeof buf);
    memcpy(buf, stride_model_default_blob, n);
    assert_int_equal(load_modified(n), STRIDE_MODEL_OK);
    /* truncated anywhere: never accepted */
    for (size_t cut = 0; cut < n; cut += 97) assert_int_not_equal(load_modified(cut), STRIDE_MODEL_OK);
    buf[0] ^= 1u;
    assert_int_equal(load_modified(n), STRIDE_MODEL_ERR_MAGIC);
    buf[0] ^= 1u;
    uint8_t version = buf[4];
    buf[4] = 99;
    assert_int_equal(load_modified(n), STRIDE_MODEL_ERR_VERSION);
    buf[4] = version;
    buf[100] ^= 0x40u;
    assert_int_equal(load_modified(n), STRIDE_MODEL_ERR_CRC);
    buf[100] ^= 0x40u;
    assert_int_equal(load_modified(n), STRIDE_MODEL_OK);
    /* a failed load leaves nothing half-filled */
    buf[100] ^= 0x40u;
    load_modified(n);
    assert_int_equal(m.n_joints, 0);
    buf[100] ^= 0x40u;
    assert_int_equal(stride_model_load(&m, NULL, 0).status, STRIDE_MODEL_ERR_SHORT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(default_model_loads),
        cmocka_unit_test(damaged_blobs_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
