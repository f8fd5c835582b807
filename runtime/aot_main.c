/* The standalone renderer `sdfc compile` links around one compiled scene.
 *
 * It writes binary PPM only (its name must end in .ppm; a device such as /dev/null is
 * written into), with the paper's 8-bit conversion, under the size limits of
 * `sdfc render`. Files are written as sdfc writes them (sdfc/language/files.py): to a
 * temporary file beside the target, named so a later sdfc run removes it if this
 * process is killed, then renamed over it; a new file follows the umask, an existing
 * one keeps its mode, a symlink is written through, a read-only file needs --force. */
#define _POSIX_C_SOURCE 200809L
#define _DEFAULT_SOURCE
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "sdfc_abi.h"

/* sdfc render's limits (sdfc/language/checks.py MAX_SIDE, MAX_PIXELS). */
#define MAX_SIDE 16384
#define MAX_PIXELS (1L << 28)

int sdfc_scene_frame(sdfc_frame *frame, int width, int height);

static const char *prog;

static int fail(const char *what, const char *detail) {
    fprintf(stderr, "%s: error: %s%s%s\n", prog, what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

static int usage(void) {
    fprintf(stderr, "usage: %s -o IMAGE.ppm [--width W] [--height H] [--threads N] [--force]\n", prog);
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

static int ends_with_ppm(const char *path) {
    size_t n = strlen(path);
    return n >= 4 && (!strcmp(path + n - 4, ".ppm") || !strcmp(path + n - 4, ".PPM"));
}

static int write_all(FILE *f, const unsigned char *px, size_t n, int w, int h) {
    int ok = fprintf(f, "P6\n%d %d\n255\n", w, h) > 0 && fwrite(px, 1, n, f) == n;
    ok = fflush(f) == 0 && ok;
    return ok;
}

/* Writes binary PPM: straight into a device or pipe, else to a temporary file beside the
 * (symlink-resolved) target that is renamed over it once complete. */
static int write_ppm(const char *path, const float *rgb, int w, int h, int force) {
    size_t n = (size_t)w * h * 3;
    struct stat st;
    int exists = stat(path, &st) == 0;
    if (exists && S_ISDIR(st.st_mode))
        return fail(path, "it is a directory");
    if (exists && S_ISREG(st.st_mode) && (access(path, W_OK) != 0 || !(st.st_mode & S_IWUSR)) && !force)
        return fail(path, "the file is read-only (use --force to replace it)");
    unsigned char *px = malloc(n);
    if (!px)
        return fail("out of memory", NULL);
    for (size_t i = 0; i < n; i++)
        px[i] = quantize(rgb[i]);
    if (exists && !S_ISREG(st.st_mode)) {
        FILE *f = fopen(path, "wb");
        int ok = f != NULL && write_all(f, px, n, w, h);
        int err = errno;
        if (f && fclose(f) != 0)
            ok = 0;
        free(px);
        return ok ? 0 : fail(path, strerror(err));
    }
    char *real = exists ? realpath(path, NULL) : NULL;
    const char *target = real ? real : path;
    size_t len = strlen(target);
    char *tmp = malloc(len + 64);
    if (!tmp) {
        free(px);
        free(real);
        return fail("out of memory", NULL);
    }
    const char *slash = strrchr(target, '/');
    const int dir_len = slash ? (int)(slash - target + 1) : 0;
    const char *base = target + dir_len;
    const int stem_len = (int)strlen(base) - 4 > 80 ? 80 : (int)strlen(base) - 4;
    unsigned tag = (unsigned)time(NULL) * 2654435761u ^ (unsigned)getpid() * 40503u;
    snprintf(tmp, len + 64, "%.*s.%.*s.sdfc-tmp-%ld-%08x.ppm", dir_len, target, stem_len, base,
             (long)getpid(), tag);
    FILE *f = fopen(tmp, "wbx");
    int ok = f != NULL;
    int err = errno;
    if (ok) {
        ok = write_all(f, px, n, w, h);
        ok = (fsync(fileno(f)) == 0) && ok;
        if (!ok)
            err = errno;
        struct stat got;
        if (ok && (fstat(fileno(f), &got) != 0 || got.st_size < (off_t)n)) {
            ok = 0;
            err = EIO;
        }
        if (fclose(f) != 0 && ok) {
            ok = 0;
            err = errno;
        }
    }
    if (ok && exists && chmod(tmp, st.st_mode & 07777) != 0) {
        ok = 0;
        err = errno;
    }
    if (ok && rename(tmp, target) != 0) {
        ok = 0;
        err = errno;
    }
    if (!ok && f)
        remove(tmp);
    free(px);
    free(tmp);
    free(real);
    return ok ? 0 : fail(path, strerror(err));
}

int main(int argc, char **argv) {
    prog = argc > 0 ? argv[0] : "render";
    const char *out = NULL;
    int width = 0, height = 0, threads = 0, force = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage();
            fprintf(stderr, "  writes binary PPM (the paper's 8-bit conversion); W, H in 1..%d, W*H <= %ld\n",
                    MAX_SIDE, MAX_PIXELS);
            return 0;
        }
        if (!strcmp(a, "--force")) {
            force = 1;
            continue;
        }
        if (i + 1 >= argc)
            return usage();
        const char *v = argv[++i];
        if (!strcmp(a, "-o") || !strcmp(a, "--output"))
            out = v;
        else if (!strcmp(a, "--width")) {
            if (!parse_int(a, v, 1, MAX_SIDE, &width))
                return 1;
        } else if (!strcmp(a, "--height")) {
            if (!parse_int(a, v, 1, MAX_SIDE, &height))
                return 1;
        } else if (!strcmp(a, "--threads")) {
            if (!parse_int(a, v, 0, 256, &threads))
                return 1;
        } else
            return usage();
    }
    if (!out)
        return usage();
    struct stat st;
    const int device = stat(out, &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
    if (!device && !ends_with_ppm(out)) {
        fprintf(stderr, "%s: error: cannot write '%s': this program writes binary PPM only; name the "
                        "output IMAGE.ppm (convert it, or use `sdfc render` for PNG, EXR and the rest)\n",
                prog, out);
        return 1;
    }
    sdfc_frame frame;
    sdfc_scene_frame(&frame, width, height);
    if ((long)frame.width * frame.height > MAX_PIXELS) {
        fprintf(stderr, "%s: error: %dx%d is %ld pixels; the limit is %ld (2^28)\n", prog, frame.width,
                frame.height, (long)frame.width * frame.height, MAX_PIXELS);
        return 1;
    }
    float *rgb = malloc((size_t)frame.width * frame.height * 3 * sizeof(float));
    if (!rgb)
        return fail("out of memory", NULL);
    int status = sdfc_render(&frame, threads, rgb, NULL, NULL, NULL);
    if (status != 0) {
        free(rgb);
        return fail("the runtime failed", status == -1 ? "out of memory" : "frame rejected");
    }
    int rc = write_ppm(out, rgb, frame.width, frame.height, force);
    free(rgb);
    return rc;
}
