#include "pngout.h"

#include <errno.h>
#include <png.h>
#include <zlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* libpng writes through this, so that a failed write keeps its errno
 * (libpng itself only says "Write Error"). */
struct wctx {
    FILE *f;
    int err;
};

static void on_write(png_structp p, png_bytep data, size_t n)
{
    struct wctx *w = png_get_io_ptr(p);
    if (fwrite(data, 1, n, w->f) != n) {
        w->err = errno ? errno : EIO;
        png_error(p, "write failed");
    }
}

static void on_flush(png_structp p)
{
    struct wctx *w = png_get_io_ptr(p);
    if (fflush(w->f) != 0) {
        w->err = errno ? errno : EIO;
        png_error(p, "write failed");
    }
}

static void on_error(png_structp p, png_const_charp what)
{
    (void)what;
    longjmp(png_jmpbuf(p), 1);
}

static void on_warning(png_structp p, png_const_charp what)
{
    (void)p;
    (void)what;
}

int png_write_rgb(const char *path, uint32_t width, uint32_t height, int depth16,
                  const void *rgb, struct trex_err *e)
{
    return png_write(path, width, height, depth16, 3, rgb, e);
}

int png_write(const char *path, uint32_t width, uint32_t height, int depth16, int channels,
              const void *rgb, struct trex_err *e)
{
    char *tmp = NULL;
    if (asprintf(&tmp, "%s.tmp-%d", path, (int)getpid()) < 0) {
        trex_err_set(e, 0, "%s: out of memory", path);
        return -ENOMEM;
    }
    FILE *f = fopen(tmp, "wb");
    if (!f) {
        int err = errno;
        trex_err_set(e, 0, "%s: cannot create: %s", path, strerror(err));
        free(tmp);
        return -err;
    }
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, on_error, on_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    uint16_t *row16 = NULL;
    int rc = 0;
    struct wctx wc = {f, 0};
    if (!png || !info) {
        rc = -ENOMEM;
        goto out;
    }
    if (setjmp(png_jmpbuf(png))) {
        rc = wc.err ? -wc.err : -EIO;
        goto out;
    }
    png_set_write_fn(png, &wc, on_write, on_flush);
    png_set_IHDR(png, info, width, height, depth16 ? 16 : 8,
                 channels == 4 ? PNG_COLOR_TYPE_RGBA : PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    /* run-length deflate over rows filtered by Sub or Up, chosen per row:
     * a quarter of the default's time for 8 % more bytes on rendered
     * frames (mostly background), so that writing frames costs playback
     * next to nothing (bench/results/2026-12-18-png-output.md) */
    png_set_compression_strategy(png, Z_RLE);
    png_set_filter(png, 0, PNG_FILTER_SUB | PNG_FILTER_UP);
    png_write_info(png, info);
    if (depth16)
        row16 = malloc((size_t)width * channels * 2);
    for (uint32_t y = 0; y < height; y++) {
        if (depth16) {
            /* PNG is big-endian */
            const uint16_t *src = (const uint16_t *)rgb + (size_t)y * width * channels;
            for (size_t i = 0; i < (size_t)width * channels; i++)
                row16[i] = (uint16_t)((src[i] >> 8) | (src[i] << 8));
            png_write_row(png, (png_const_bytep)row16);
        } else {
            png_write_row(png, (png_const_bytep)rgb + (size_t)y * width * channels);
        }
    }
    png_write_end(png, info);
out:
    png_destroy_write_struct(png ? &png : NULL, info ? &info : NULL);
    free(row16);
    if ((fflush(f) != 0 || ferror(f)) && rc == 0)
        rc = errno ? -errno : -EIO;
    if (rc == 0 && fsync(fileno(f)) < 0)
        rc = -errno;
    if (fclose(f) != 0 && rc == 0)
        rc = errno ? -errno : -EIO;
    if (rc == 0 && rename(tmp, path) < 0)
        rc = -errno;
    if (rc < 0) {
        trex_err_set(e, 0, "%s: cannot write PNG: %s", path, strerror(-rc));
        unlink(tmp);
    }
    free(tmp);
    return rc;
}
