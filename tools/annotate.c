/* Annotations drawn into a finished frame (issue 14): the colour legend
 * (a bar of the transfer function's colours with its opacity curve over
 * it, tick values, the variable's name and units) and the labels (a title,
 * the step and its physical time).  Text goes through FreeType with
 * Debian's DejaVu Sans; without a font the legend's bar and curve are
 * still drawn, and that is said once.  They are drawn after the volume,
 * so both renderers and every frame of `play` get the same. */
#include "annotate.h"
#include "cli.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static FT_Library ft;
static FT_Face face;
static int font_state; /* 0 not tried, 1 loaded, -1 none */

static const char *font_path(void)
{
    const char *p = getenv("TREX_FONT");
    return p && *p ? p : "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
}

static int font(void)
{
    if (font_state == 0) {
        font_state = -1;
        if (FT_Init_FreeType(&ft) == 0) {
            if (FT_New_Face(ft, font_path(), 0, &face) == 0)
                font_state = 1;
            else
                FT_Done_FreeType(ft);
        }
        if (font_state < 0)
            cli_warn("%s: cannot load the font (fonts-dejavu-core, or TREX_FONT): annotations "
                     "without text",
                     font_path());
    }
    return font_state > 0;
}

/* One pixel of the premultiplied frame, an opaque colour c (0..255)
 * drawn over it with coverage a in [0, 1]. */
static void blend(float *px, uint32_t W, uint32_t H, long x, long y, const uint8_t c[3],
                  double a)
{
    if (x < 0 || y < 0 || x >= (long)W || y >= (long)H || !(a > 0))
        return;
    float *q = px + ((size_t)y * W + (size_t)x) * 4;
    a = a > 1 ? 1 : a;
    for (int k = 0; k < 3; k++)
        q[k] = (float)(q[k] * (1 - a) + c[k] / 255.0 * a);
    q[3] = (float)(q[3] * (1 - a) + a);
}

/* Text with its baseline at y starting at x, `size` pixels high; the
 * width it takes (0 without a font).  align: 0 left, 1 right of x, 2
 * centred on x. */
static long text(float *px, uint32_t W, uint32_t H, long x, long y,
                 const char *s, unsigned size, const uint8_t c[3], int align)
{
    if (!font() || FT_Set_Pixel_Sizes(face, 0, size) != 0)
        return 0;
    long width = 0;
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        if (FT_Load_Char(face, *p, FT_LOAD_DEFAULT) == 0)
            width += face->glyph->advance.x >> 6;
    long pen = align == 1 ? x - width : align == 2 ? x - width / 2 : x;
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (FT_Load_Char(face, *p, FT_LOAD_RENDER) != 0)
            continue;
        FT_GlyphSlot g = face->glyph;
        for (unsigned r = 0; r < g->bitmap.rows; r++)
            for (unsigned k = 0; k < g->bitmap.width; k++) {
                unsigned v = g->bitmap.buffer[r * (unsigned)g->bitmap.pitch + k];
                blend(px, W, H, pen + g->bitmap_left + (long)k, y - g->bitmap_top + (long)r, c,
                      v / 255.0);
            }
        pen += g->advance.x >> 6;
    }
    return width;
}

/* Round tick spacing: 1, 2 or 5 times a power of ten, about n per range. */
static double nice_step(double range, int n)
{
    double raw = range / n, p = pow(10, floor(log10(raw))), f = raw / p;
    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

void annot_legend_box(uint32_t W, uint32_t H, long box[4])
{
    long bw = W / 40 > 8 ? W / 40 : 8, bh = (long)(H * 0.6);
    box[2] = (long)W - (long)(W / 40) - 4; /* right */
    box[0] = box[2] - bw;                 /* left */
    box[1] = ((long)H - bh) / 2;          /* top */
    box[3] = box[1] + bh;                 /* bottom */
}

static const uint8_t WHITE[3] = {255, 255, 255}, BLACK[3] = {0, 0, 0};

int annot_draw(struct trex_frame *f, const struct annot *a, uint32_t step)
{
    float *px = f->rgba;
    uint32_t W = f->width, H = f->height;
    unsigned fs = H / 28 > 9 ? H / 28 : 9; /* font size in pixels */
    if (a->legend && a->tf && a->hi > a->lo) {
        long b[4];
        annot_legend_box(W, H, b);
        /* the bar: the transfer function's colour, high values at the top */
        double amax = 0;
        for (size_t i = 0; i < a->tf->nalpha; i++)
            amax = fmax(amax, a->tf->alpha[i].a);
        for (long y = b[1]; y < b[3]; y++) {
            double v = a->hi - (a->hi - a->lo) * (y - b[1] + 0.5) / (double)(b[3] - b[1]);
            double rgba[4];
            trex_tf_eval(a->tf, v, rgba);
            uint8_t c[3] = {(uint8_t)lrint(rgba[0] * 255), (uint8_t)lrint(rgba[1] * 255),
                            (uint8_t)lrint(rgba[2] * 255)};
            for (long x = b[0]; x < b[2]; x++)
                blend(px, W, H, x, y, c, 1);
            /* the opacity curve over it: 0 at the left edge, the peak at the right */
            long ox = b[0] + (amax > 0 ? lrint(rgba[3] / amax * (b[2] - b[0] - 1)) : 0);
            blend(px, W, H, ox, y, WHITE, 1);
            blend(px, W, H, ox - 1, y, BLACK, 0.6);
        }
        /* the frame round it */
        for (long x = b[0] - 1; x <= b[2]; x++) {
            blend(px, W, H, x, b[1] - 1, WHITE, 1);
            blend(px, W, H, x, b[3], WHITE, 1);
        }
        for (long y = b[1] - 1; y <= b[3]; y++) {
            blend(px, W, H, b[0] - 1, y, WHITE, 1);
            blend(px, W, H, b[2], y, WHITE, 1);
        }
        /* ticks and their values, left of the bar */
        double st = nice_step(a->hi - a->lo, 4);
        for (double v = ceil(a->lo / st) * st; v <= a->hi + st * 1e-9; v += st) {
            long y = b[3] - lrint((v - a->lo) / (a->hi - a->lo) * (b[3] - b[1]));
            for (long x = b[0] - 5; x < b[0] - 1; x++)
                blend(px, W, H, x, y, WHITE, 1);
            char t[32];
            snprintf(t, sizeof t, "%g", fabs(v) < st * 1e-9 ? 0.0 : v);
            text(px, W, H, b[0] - 7, y + (long)fs / 3, t, fs, WHITE, 1);
        }
        /* the variable and its units above */
        char name[160];
        snprintf(name, sizeof name, "%s%s%s%s", a->variable && a->variable[0] ? a->variable : "value",
                 a->units && a->units[0] ? " (" : "", a->units ? a->units : "",
                 a->units && a->units[0] ? ")" : "");
        text(px, W, H, b[2], b[1] - (long)fs / 2 - 2, name, fs, WHITE, 1);
    }
    if (a->title)
        text(px, W, H, (long)W / 2, (long)fs + 4, a->title, fs + fs / 4, WHITE, 2);
    if (a->label) {
        char t[160];
        double tm = a->times ? a->times[step] : NAN;
        if (tm == tm)
            snprintf(t, sizeof t, "step %u   t = %g%s%s", step, tm,
                     a->time_units && a->time_units[0] ? " " : "",
                     a->time_units ? a->time_units : "");
        else
            snprintf(t, sizeof t, "step %u", step);
        text(px, W, H, 6, (long)H - 6, t, fs, WHITE, 0);
    }
    return 0;
}
