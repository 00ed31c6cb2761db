/* PNG output (libpng), written under a temporary name and renamed. */
#ifndef TREX_PNGOUT_H
#define TREX_PNGOUT_H

#include <stddef.h>
#include <stdint.h>

#include "trex_common.h"

/* rgb: width * height * 3 samples, 8-bit or (depth16) 16-bit in host
 * order, row 0 at the top.  0 or -errno with a message in e. */
int png_write_rgb(const char *path, uint32_t width, uint32_t height, int depth16,
                  const void *rgb, struct trex_err *e);
/* The same with `channels` 3 (RGB) or 4 (RGBA, straight alpha). */
int png_write(const char *path, uint32_t width, uint32_t height, int depth16, int channels,
              const void *pixels, struct trex_err *e);

#endif
