/* libFuzzer target for the CLI's input files: the camera path (first byte
 * 0 mod 3), the accuracy sweep JSON (1 mod 3) and convert's @LIST input
 * lists (2 mod 3).  Besides "no crash": errors are one line naming the
 * file; accepted camera paths have finite keyframes, accepted sweeps rows
 * with step_voxels > 0 and rmse >= 0, accepted lists names that are not
 * empty, hold no line break and start with the list's directory or '/'. */
#include "playfiles.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    const char *buf = (const char *)data + 1;
    size_t len = size - 1;
    struct trex_err msg;
    if (data[0] % 3 == 2) {
        char **v;
        size_t n;
        if (cli_input_list_parse(buf, len, "l/s.txt", &v, &n, &msg) < 0) {
            if (strncmp(msg.msg, "l/s.txt", 7) || strchr(msg.msg, '\n'))
                abort();
            return 0;
        }
        if (!n)
            abort();
        for (size_t i = 0; i < n; i++) {
            if (!v[i][0] || strchr(v[i], '\n') || (strncmp(v[i], "l/", 2) && v[i][0] != '/') ||
                !strcmp(v[i], "l/"))
                abort();
            free(v[i]);
        }
        free(v);
    } else if (data[0] % 3 == 0) {
        struct trex_camera base = {.at = {1, 2, 3}, .up = {0, 0, 1}};
        struct trex_camera_key *k;
        size_t n;
        if (cli_camera_path_parse(buf, len, "p", &base, &k, &n, &msg) < 0) {
            if (strncmp(msg.msg, "p:", 2) || strchr(msg.msg, '\n'))
                abort();
            return 0;
        }
        if (!n)
            abort();
        for (size_t i = 0; i < n; i++)
            for (int a = 0; a < 3; a++)
                if (!isfinite(k[i].eye[a]) || !isfinite(k[i].at[a]) || !isfinite(k[i].up[a]))
                    abort();
        free(k);
    } else {
        struct cli_acc_row *r;
        size_t n;
        if (cli_accuracy_parse(buf, len, "a", &r, &n, &msg) < 0) {
            if (strncmp(msg.msg, "a: ", 3) || strchr(msg.msg, '\n'))
                abort();
            return 0;
        }
        if (!n)
            abort();
        for (size_t i = 0; i < n; i++)
            if (!(r[i].vox > 0) || !(r[i].rmse >= 0) || r[i].bits < 1 || r[i].bits > 16)
                abort();
        free(r);
    }
    return 0;
}
