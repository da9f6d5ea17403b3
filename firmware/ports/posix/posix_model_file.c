/* posix_model_file: model file reading for the POSIX port (see posix_model_file.h). */
#include "posix_model_file.h"
#include <stdio.h>

static uint8_t file_buf[STRIDE_MODEL_FILE_MAX + 1];

int stride_posix_load_model(stride_model *m, const char *path)
{
    const uint8_t *blob = stride_model_default_blob;
    size_t len = stride_model_default_blob_len;
    if (path) {
        FILE *f = fopen(path, "rb");
        if (!f) {
            fprintf(stderr, "stride_fw: cannot open model file '%s'\n", path);
            return 1;
        }
        len = fread(file_buf, 1, sizeof file_buf, f);
        fclose(f);
        if (len > STRIDE_MODEL_FILE_MAX) {
            fprintf(stderr, "stride_fw: model file '%s' larger than %d bytes\n", path, STRIDE_MODEL_FILE_MAX);
            return 1;
        }
        blob = file_buf;
    }
    stride_model_result r = stride_model_load(m, blob, len);
    if (r.status != STRIDE_MODEL_OK) {
        fprintf(stderr, "stride_fw: model %s: %s", path ? path : "(built-in)", stride_model_status_str(r.status));
        if (r.element >= 0) fprintf(stderr, " (element %d)", r.element);
        fprintf(stderr, "\n");
        return 1;
    }
    return 0;
}
