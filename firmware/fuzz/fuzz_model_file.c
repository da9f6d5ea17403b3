/* fuzz_model_file: the POSIX firmware's model file reader (ports/posix/posix_model_file.c,
 * stride_fw --model FILE): arbitrary file contents, oversized files included, through a
 * memory file. Properties: no out-of-bounds access or UB; it returns 0 exactly when the
 * core loader accepts the same bytes, and the model is then the one those bytes describe. */
#define _GNU_SOURCE
#include <sys/mman.h>
#include <unistd.h>
#include "fuzz_common.h"
#include "posix_model_file.h"

static stride_model a, b;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int fd = memfd_create("stride-model", 0);
    if (fd < 0) abort();
    FUZZ_CHECK(write(fd, data, size) == (ssize_t)size);
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    int rc = stride_posix_load_model(&a, path);
    close(fd);
    int fits = size <= STRIDE_MODEL_FILE_MAX;
    int ok = fits && stride_model_load(&b, data, size).status == STRIDE_MODEL_OK;
    FUZZ_CHECK((rc == 0) == ok);
    if (ok) FUZZ_CHECK(!memcmp(&a, &b, sizeof a));
    return 0;
}
