/* The standalone renderer `sdfc compile` links around one compiled scene. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sdfc_abi.h"

int sdfc_scene_frame(sdfc_frame *frame, int width, int height);

static const char *prog;

static int fail(const char *what, const char *detail) {
    fprintf(stderr, "%s: error: %s%s%s\n", prog, what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

static int usage(void) {
    fprintf(stderr, "usage: %s -o IMAGE.ppm [--width W] [--height H] [--threads N]\n", prog);
    return 1;
}

static int parse_int(const char *flag, const char *text, int lo, int hi, int *out) {
    char *end;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (errno || end == text || *end || v < lo || v > hi) {
        fprintf(stderr, "%s: error: %s expects a whole number in %d..%d, got '%s'\n", prog, flag, lo, hi, text);
        return 0;
    }
    *out = (int)v;
    return 1;
}

/* The paper's quantization, as the Python side's: trunc(clamp(v, 0, 1) * 255), NaN -> 0. */
static unsigned char quantize(float v) {
    if (!(v > 0.0f))
        return 0;
    if (v > 1.0f)
        v = 1.0f;
    return (unsigned char)(v * 255.0f);
}

/* Writes binary PPM to a temporary file beside the target, then renames it over. */
static int write_ppm(const char *path, const float *rgb, int w, int h) {
    size_t n = (size_t)w * h * 3;
    unsigned char *px = malloc(n);
    if (!px)
        return fail("out of memory", NULL);
    for (size_t i = 0; i < n; i++)
        px[i] = quantize(rgb[i]);
    size_t len = strlen(path);
    char *tmp = malloc(len + 16);
    if (!tmp) {
        free(px);
        return fail("out of memory", NULL);
    }
    snprintf(tmp, len + 16, "%s.tmp%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    int ok = f != NULL;
    if (ok) {
        ok = fprintf(f, "P6\n%d %d\n255\n", w, h) > 0 && fwrite(px, 1, n, f) == n;
        ok = (fclose(f) == 0) && ok;
    }
    if (ok)
        ok = rename(tmp, path) == 0;
    int err = errno;
    if (!ok)
        remove(tmp);
    free(px);
    free(tmp);
    return ok ? 0 : fail(path, strerror(err));
}

int main(int argc, char **argv) {
    prog = argc > 0 ? argv[0] : "render";
    const char *out = NULL;
    int width = 0, height = 0, threads = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage();
            return 0;
        }
        if (i + 1 >= argc)
            return usage();
        const char *v = argv[++i];
        if (!strcmp(a, "-o") || !strcmp(a, "--output"))
            out = v;
        else if (!strcmp(a, "--width")) {
            if (!parse_int(a, v, 1, 1 << 15, &width))
                return 1;
        } else if (!strcmp(a, "--height")) {
            if (!parse_int(a, v, 1, 1 << 15, &height))
                return 1;
        } else if (!strcmp(a, "--threads")) {
            if (!parse_int(a, v, 0, 256, &threads))
                return 1;
        } else
            return usage();
    }
    if (!out)
        return usage();
    sdfc_frame frame;
    sdfc_scene_frame(&frame, width, height);
    float *rgb = malloc((size_t)frame.width * frame.height * 3 * sizeof(float));
    if (!rgb)
        return fail("out of memory", NULL);
    int status = sdfc_render(&frame, threads, rgb, NULL, NULL, NULL);
    if (status != 0) {
        free(rgb);
        return fail("the runtime failed", status == -1 ? "out of memory" : "frame rejected");
    }
    int rc = write_ppm(out, rgb, frame.width, frame.height);
    free(rgb);
    return rc;
}
