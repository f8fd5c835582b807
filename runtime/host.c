/* runtime/host.h: CPU features, the kernel object loader, 8-bit encoding.
 *
 * The loader is the small part of a JIT linker the compiler's objects need. They are
 * emitted for MCJIT's large code model (compiler/jit.py target_machine), so code and
 * constants are reached through absolute 64-bit addresses (R_X86_64_64; the unwind
 * tables use R_X86_64_PC64) and no section has to lie within 2 GiB of another; the
 * 32-bit PC-relative kinds are handled too, with their range checked. Everything read
 * from the object is bounds-checked before use, though the kernel cache hands over
 * only entries whose SHA-256 and key it has verified. */
#define _DEFAULT_SOURCE
#include "host.h"

#include <elf.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

int sdfc_host_cpu(void) {
    __builtin_cpu_init();
    int bits = 0;
    /* libgcc reports a feature only when the OS saves its registers (XGETBV). */
    if (__builtin_cpu_supports("avx2")) bits |= SDFC_CPU_AVX2;
    if (__builtin_cpu_supports("fma")) bits |= SDFC_CPU_FMA;
    if (__builtin_cpu_supports("avx512f")) bits |= SDFC_CPU_AVX512F;
    if (__builtin_cpu_supports("avx512vl")) bits |= SDFC_CPU_AVX512VL;
    if (__builtin_cpu_supports("avx512bw")) bits |= SDFC_CPU_AVX512BW;
    if (__builtin_cpu_supports("avx512dq")) bits |= SDFC_CPU_AVX512DQ;
    if (__builtin_cpu_supports("avx512cd")) bits |= SDFC_CPU_AVX512CD;
    return bits;
}

/* -- the object loader ------------------------------------------------------------- */

typedef struct {
    unsigned char *base;
    size_t size;
} loaded_object;

enum { GROUP_CODE, GROUP_CONST, GROUP_DATA, N_GROUPS };

static int fail(char *error, size_t error_size, const char *fmt, ...) {
    if (error && error_size) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(error, error_size, fmt, ap);
        va_end(ap);
    }
    return -1;
}

static int within(size_t offset, size_t length, size_t size) {
    return offset <= size && length <= size - offset;
}

static size_t align_up(size_t v, size_t a) { return (v + a - 1) / a * a; }

int sdfc_object_load(const unsigned char *image, size_t size, const char *const *names, int n_names,
                     uint64_t *addresses, void **handle, char *error, size_t error_size) {
    if (error && error_size) error[0] = '\0';
    if (handle) *handle = NULL;
    if (!image || !handle || n_names < 0 || (n_names && (!names || !addresses)))
        return fail(error, error_size, "bad arguments");
    for (int i = 0; i < n_names; i++) addresses[i] = 0;
    if (size < sizeof(Elf64_Ehdr)) return fail(error, error_size, "not an ELF object (%zu bytes)", size);
    Elf64_Ehdr eh;
    memcpy(&eh, image, sizeof eh);
    if (memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 || eh.e_ident[EI_CLASS] != ELFCLASS64 ||
        eh.e_ident[EI_DATA] != ELFDATA2LSB)
        return fail(error, error_size, "not a 64-bit little-endian ELF object");
    if (eh.e_type != ET_REL || eh.e_machine != EM_X86_64)
        return fail(error, error_size, "not an x86-64 relocatable object (type %u, machine %u)", eh.e_type,
                    eh.e_machine);
    size_t shnum = eh.e_shnum;
    if (eh.e_shentsize != sizeof(Elf64_Shdr) || shnum == 0 || shnum >= SHN_LORESERVE ||
        !within(eh.e_shoff, shnum * sizeof(Elf64_Shdr), size))
        return fail(error, error_size, "bad section header table");
    Elf64_Shdr *sh = malloc(shnum * sizeof *sh);
    size_t *place = calloc(shnum, sizeof *place);
    unsigned char *loaded = calloc(shnum, 1);
    if (!sh || !place || !loaded) {
        free(sh), free(place), free(loaded);
        return fail(error, error_size, "out of memory");
    }
    memcpy(sh, image + eh.e_shoff, shnum * sizeof *sh);
    int rc = -1;
    unsigned char *base = MAP_FAILED;
    size_t total = 0;
    size_t symtab = 0;

    /* Lay the allocated sections out: code, then constants, then data, each group on
     * its own pages so that each can be protected as it should. */
    size_t group_size[N_GROUPS] = {0}, group_start[N_GROUPS];
    size_t page = (size_t)sysconf(_SC_PAGESIZE);
    for (size_t i = 1; i < shnum; i++) {
        if (sh[i].sh_type == SHT_SYMTAB) {
            if (symtab) {
                fail(error, error_size, "more than one symbol table");
                goto out;
            }
            symtab = i;
        }
        if (!(sh[i].sh_flags & SHF_ALLOC) || sh[i].sh_size == 0) continue;
        size_t align = sh[i].sh_addralign ? sh[i].sh_addralign : 1;
        if ((align & (align - 1)) || align > page || sh[i].sh_size > ((size_t)1 << 32) ||
            (sh[i].sh_type != SHT_NOBITS && !within(sh[i].sh_offset, sh[i].sh_size, size))) {
            fail(error, error_size, "bad section %zu", i);
            goto out;
        }
        int g = (sh[i].sh_flags & SHF_EXECINSTR) ? GROUP_CODE : (sh[i].sh_flags & SHF_WRITE) ? GROUP_DATA : GROUP_CONST;
        place[i] = align_up(group_size[g], align);
        group_size[g] = place[i] + sh[i].sh_size;
        loaded[i] = (unsigned char)(g + 1);
    }
    if (!symtab) {
        fail(error, error_size, "no symbol table");
        goto out;
    }
    for (int g = 0; g < N_GROUPS; g++) {
        group_start[g] = total;
        total += align_up(group_size[g], page);
    }
    if (total == 0) {
        fail(error, error_size, "no code");
        goto out;
    }
    base = mmap(NULL, total, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (base == MAP_FAILED) {
        fail(error, error_size, "cannot map %zu bytes for the kernels", total);
        goto out;
    }
    for (size_t i = 1; i < shnum; i++) {
        if (!loaded[i]) continue;
        place[i] += group_start[loaded[i] - 1];
        if (sh[i].sh_type != SHT_NOBITS) memcpy(base + place[i], image + sh[i].sh_offset, sh[i].sh_size);
    }

    /* The symbol table and its strings. */
    const Elf64_Shdr *st = &sh[symtab];
    if (st->sh_entsize != sizeof(Elf64_Sym) || !within(st->sh_offset, st->sh_size, size) ||
        st->sh_link == 0 || st->sh_link >= shnum || !within(sh[st->sh_link].sh_offset, sh[st->sh_link].sh_size, size)) {
        fail(error, error_size, "bad symbol table");
        goto out;
    }
    size_t nsyms = st->sh_size / sizeof(Elf64_Sym);
    const unsigned char *syms = image + st->sh_offset;
    const char *strs = (const char *)image + sh[st->sh_link].sh_offset;
    size_t strs_size = sh[st->sh_link].sh_size;

    /* Relocations of the loaded sections (those of others, debug info, are skipped). */
    for (size_t r = 1; r < shnum; r++) {
        if (sh[r].sh_type == SHT_REL) {
            fail(error, error_size, "REL relocations are not supported");
            goto out;
        }
        if (sh[r].sh_type != SHT_RELA) continue;
        size_t target = sh[r].sh_info;
        if (target == 0 || target >= shnum || !loaded[target]) continue;
        if (sh[r].sh_link != symtab || sh[r].sh_entsize != sizeof(Elf64_Rela) ||
            !within(sh[r].sh_offset, sh[r].sh_size, size)) {
            fail(error, error_size, "bad relocation section %zu", r);
            goto out;
        }
        size_t n = sh[r].sh_size / sizeof(Elf64_Rela);
        for (size_t k = 0; k < n; k++) {
            Elf64_Rela rel;
            memcpy(&rel, image + sh[r].sh_offset + k * sizeof rel, sizeof rel);
            unsigned type = (unsigned)ELF64_R_TYPE(rel.r_info);
            size_t symi = ELF64_R_SYM(rel.r_info);
            if (type == R_X86_64_NONE) continue;
            size_t width = (type == R_X86_64_64 || type == R_X86_64_PC64) ? 8 : 4;
            if (!within(rel.r_offset, width, sh[target].sh_size) || symi >= nsyms) {
                fail(error, error_size, "relocation %zu of section %zu is out of bounds", k, target);
                goto out;
            }
            Elf64_Sym sym;
            memcpy(&sym, syms + symi * sizeof sym, sizeof sym);
            uint64_t s;
            if (sym.st_shndx == SHN_ABS) {
                s = sym.st_value;
            } else if (sym.st_shndx == SHN_UNDEF || sym.st_shndx >= shnum || !loaded[sym.st_shndx]) {
                const char *name = "?";
                if (sym.st_name < strs_size && memchr(strs + sym.st_name, 0, strs_size - sym.st_name))
                    name = strs + sym.st_name;
                fail(error, error_size, "the object needs the symbol '%.64s', which nothing defines", name);
                goto out;
            } else {
                s = (uint64_t)(uintptr_t)(base + place[sym.st_shndx]) + sym.st_value;
            }
            unsigned char *p = base + place[target] + rel.r_offset;
            uint64_t pa = (uint64_t)(uintptr_t)p;
            int64_t a = rel.r_addend;
            if (type == R_X86_64_64) {
                uint64_t v = s + (uint64_t)a;
                memcpy(p, &v, 8);
            } else if (type == R_X86_64_PC64) {
                uint64_t v = s + (uint64_t)a - pa;
                memcpy(p, &v, 8);
            } else if (type == R_X86_64_PC32 || type == R_X86_64_PLT32 || type == R_X86_64_32 ||
                       type == R_X86_64_32S) {
                int pc = type == R_X86_64_PC32 || type == R_X86_64_PLT32;
                int64_t v = (int64_t)(s + (uint64_t)a - (pc ? pa : 0));
                int ok = type == R_X86_64_32 ? (uint64_t)v <= UINT32_MAX : v >= INT32_MIN && v <= INT32_MAX;
                if (!ok) {
                    fail(error, error_size, "relocation %zu of section %zu does not fit in 32 bits", k, target);
                    goto out;
                }
                uint32_t v32 = (uint32_t)v;
                memcpy(p, &v32, 4);
            } else {
                fail(error, error_size, "relocation type %u is not supported", type);
                goto out;
            }
        }
    }

    /* The named functions. */
    for (size_t i = 1; i < nsyms; i++) {
        Elf64_Sym sym;
        memcpy(&sym, syms + i * sizeof sym, sizeof sym);
        int bind = ELF64_ST_BIND(sym.st_info);
        if ((bind != STB_GLOBAL && bind != STB_WEAK) || sym.st_shndx == SHN_UNDEF || sym.st_shndx >= shnum ||
            !loaded[sym.st_shndx] || sym.st_name >= strs_size || sym.st_value > sh[sym.st_shndx].sh_size)
            continue;
        const char *name = strs + sym.st_name;
        size_t room = strs_size - sym.st_name;
        for (int j = 0; j < n_names; j++) {
            size_t len = strlen(names[j]);
            if (len < room && memcmp(name, names[j], len + 1) == 0)
                addresses[j] = (uint64_t)(uintptr_t)(base + place[sym.st_shndx]) + sym.st_value;
        }
    }

    /* Code read+execute, constants read-only, data (if any) stays writable. */
    if ((group_size[GROUP_CODE] &&
         mprotect(base + group_start[GROUP_CODE], align_up(group_size[GROUP_CODE], page), PROT_READ | PROT_EXEC)) ||
        (group_size[GROUP_CONST] &&
         mprotect(base + group_start[GROUP_CONST], align_up(group_size[GROUP_CONST], page), PROT_READ))) {
        fail(error, error_size, "cannot make the kernels executable");
        goto out;
    }
    loaded_object *h = malloc(sizeof *h);
    if (!h) {
        fail(error, error_size, "out of memory");
        goto out;
    }
    h->base = base, h->size = total;
    *handle = h;
    base = MAP_FAILED;
    rc = 0;
out:
    if (rc != 0 && n_names > 0 && addresses)
        for (int i = 0; i < n_names; i++) addresses[i] = 0;
    if (base != MAP_FAILED) munmap(base, total);
    free(sh), free(place), free(loaded);
    return rc;
}

void sdfc_object_free(void *handle) {
    loaded_object *h = handle;
    if (!h) return;
    munmap(h->base, h->size);
    free(h);
}

/* -- 8-bit encoding ------------------------------------------------------------------ */

void sdfc_encode_linear8(const float *rgb, size_t n_pixels, float scale, unsigned char *codes,
                         uint64_t *counts) {
    uint64_t black = 0, clipped = 0;
    for (size_t i = 0; i < n_pixels; i++) {
        unsigned char hi = 0;
        for (int c = 0; c < 3; c++) {
            float x = rgb[3 * i + c] * scale;
            unsigned char code = !(x > 0.0f) ? 0 : x >= 1.0f ? 255 : (unsigned char)(x * 255.0f);
            codes[3 * i + c] = code;
            hi = code > hi ? code : hi;
        }
        black += hi == 0;
        clipped += hi == 255;
    }
    if (counts) counts[0] = black, counts[1] = clipped;
}
