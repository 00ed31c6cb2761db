/* libFuzzer target for the transfer-function parser (text and JSON):
 * no crash, errors are one line naming the file, accepted functions are
 * sorted, finite and in range. */
#include "trex_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct trex_tf tf;
    struct trex_err msg;
    if (trex_tf_parse((const char *)data, size, "f", &tf, &msg) < 0) {
        if (strncmp(msg.msg, "f: ", 3) || strchr(msg.msg, '\n'))
            abort();
        return 0;
    }
    if (!tf.ncolor || !tf.nalpha)
        abort();
    for (size_t i = 0; i < tf.ncolor; i++)
        if (!isfinite(tf.color[i].x) || (i && tf.color[i].x < tf.color[i - 1].x))
            abort();
    for (size_t i = 0; i < tf.nalpha; i++)
        if (!(tf.alpha[i].a >= 0 && tf.alpha[i].a <= 1) || (i && tf.alpha[i].x < tf.alpha[i - 1].x))
            abort();
    double c[4];
    trex_tf_eval(&tf, 0.5, c);
    if (!(c[3] >= 0 && c[3] <= 1))
        abort();
    trex_tf_free(&tf);
    return 0;
}
