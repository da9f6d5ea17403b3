/* posix_model_file: reads a compiled model file (`stride model compile`) into a static
 * buffer and hands it to the core loader; the only file I/O of the POSIX firmware. */
#ifndef STRIDE_POSIX_MODEL_FILE_H
#define STRIDE_POSIX_MODEL_FILE_H

#include "stride_model.h"

#define STRIDE_MODEL_FILE_MAX 16384 /* bytes: a 32-joint model packs to about 7 KiB */

/* Load path (or the built-in default model when path is NULL). On failure prints one line
 * naming the file and the reason to stderr and returns non-zero. */
int stride_posix_load_model(stride_model *m, const char *path);

#endif
