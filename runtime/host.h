/* What the Python process needs of C beyond the render (sdfc_abi.h), so that a
 * kernel-cache hit needs neither LLVM nor numpy:
 *
 *   - sdfc_host_cpu: the CPU features the targets need, as bits (SDFC_CPU_*), the
 *     operating system's support for the wider registers included;
 *   - sdfc_object_load / sdfc_object_free: a relocatable x86-64 ELF object of the
 *     compiler's (the bytes the kernel cache keeps) loaded into executable memory,
 *     its relocations applied, the addresses of the named functions returned;
 *   - sdfc_encode_linear8: the paper's 8-bit conversion of float radiance, with the
 *     counts of black and clipped pixels the CLI's exposure hint reads;
 *   - sdfc_build_tree: the compiler's bounding hierarchy over n balls (runtime/tree.c,
 *     compiler/bounds.py), which Python would build a hundred times slower.
 *
 * Mirrored by sdfc.runtime.abi.HOST_FUNCTIONS (tests/runtime/test_runtime_abi.py). */
#ifndef SDFC_HOST_H
#define SDFC_HOST_H

#include <stddef.h>
#include <stdint.h>

#define SDFC_CPU_AVX2 1
#define SDFC_CPU_FMA 2
#define SDFC_CPU_AVX512F 4
#define SDFC_CPU_AVX512VL 8
#define SDFC_CPU_AVX512BW 16
#define SDFC_CPU_AVX512DQ 32
#define SDFC_CPU_AVX512CD 64

/* Bits of SDFC_CPU_* this CPU has and the OS saves the registers of. */
int sdfc_host_cpu(void);

/* Load an ELF64 x86-64 relocatable object (ET_REL) of `size` bytes: every allocated
 * section is copied into one fresh mapping, relocations of types R_X86_64_64, PC64,
 * PC32, PLT32, 32 and 32S are applied (an undefined symbol is an error: the kernels
 * call nothing), code is made read+execute and constants read-only.
 * addresses[i] receives the address of the global function names[i], 0 when the
 * object defines no such symbol. Returns 0 and a handle for sdfc_object_free, or -1
 * with a one-line reason in `error` (always NUL-terminated when error_size > 0). */
int sdfc_object_load(const unsigned char *image, size_t size, const char *const *names, int n_names,
                     uint64_t *addresses, void **handle, char *error, size_t error_size);
void sdfc_object_free(void *handle);

/* codes[i] = trunc(min(1, v * scale) * 255) for v = rgb[i] * scale > 0, else 0 (NaN,
 * negatives, -inf); +inf gives 255. n_pixels RGB triples. counts[0] receives the
 * pixels whose three codes are all 0, counts[1] those with a code of 255. */
void sdfc_encode_linear8(const float *rgb, size_t n_pixels, float scale, unsigned char *codes,
                         uint64_t *counts);

/* The bounding hierarchy over n balls (centres: n x 3, radii: n), leaves of at most
 * leaf_size items, nodes in preorder (runtime/tree.c): per node its widened ball
 * (centre: 3, radius) and box (lo, hi: 3 each), its right child (-1: a leaf; the left
 * child is the next node), a leaf's items as items[first .. first + count). The arrays
 * hold `capacity` >= 2n - 1 nodes; items n. Returns the node count and the depth
 * (nodes on the longest root-to-leaf path), or -1 (bad sizes, no memory). */
int64_t sdfc_build_tree(int64_t n, const double *centres, const double *radii, int64_t leaf_size,
                        int64_t capacity, double *centre, double *radius, double *lo, double *hi,
                        int64_t *right, int64_t *first, int64_t *count, int64_t *items, int64_t *depth);

#endif
