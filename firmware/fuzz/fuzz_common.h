/* fuzz_common: what every fuzz target shares: a reader over the fuzzer's bytes (reads past
 * the end give zeros, so every input is a valid program) and FUZZ_CHECK, which aborts (a
 * crash libFuzzer reports and keeps) when a property of the code under test fails. */
#ifndef STRIDE_FUZZ_COMMON_H
#define STRIDE_FUZZ_COMMON_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_CHECK(cond)                                                                    \
    do {                                                                                    \
        if (!(cond)) {                                                                      \
            fprintf(stderr, "%s:%d: property failed: %s\n", __FILE__, __LINE__, #cond);     \
            abort();                                                                        \
        }                                                                                   \
    } while (0)

typedef struct {
    const uint8_t *p;
    size_t left;
} fuzz_in;

static inline uint8_t fz_u8(fuzz_in *in)
{
    if (!in->left) return 0;
    in->left--;
    return *in->p++;
}
static inline uint16_t fz_u16(fuzz_in *in) { return (uint16_t)(fz_u8(in) | (fz_u8(in) << 8)); }
static inline uint32_t fz_u32(fuzz_in *in) { return (uint32_t)fz_u16(in) | ((uint32_t)fz_u16(in) << 16); }
/* any float32 bit pattern: NaN, infinities and denormals included */
static inline float fz_f32(fuzz_in *in)
{
    uint32_t u = fz_u32(in);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static inline size_t fz_bytes(fuzz_in *in, uint8_t *out, size_t n)
{
    size_t k = n < in->left ? n : in->left;
    memcpy(out, in->p, k);
    in->p += k;
    in->left -= k;
    return k;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
