/* runtime/host.h sdfc_build_tree: the compiler's bounding hierarchy (compiler/bounds.py).
 *
 * Top-down over n balls: a node's items are sorted along the widest axis of their
 * centres (ties by item number) and cut where the surface-area cost
 * area(box of the first k balls) * k + area(box of the rest) * (m - k) is least, the
 * most even of the cuts within a relative 1e-9 of the least (the first of those); from
 * depth ceil(log2 n) on every cut is the even one, which bounds the depth whatever the
 * scene. Each node's ball is the smaller of two about its items (about their box's
 * centre, about their centroid), its box theirs; both widened by compiler/bounds.py's
 * margins. Nodes come out in preorder (a left child follows its parent), a leaf's items
 * as a range of `items`.
 *
 * Plain double arithmetic in the order written (ISO C: no contraction into FMAs), so
 * every host builds the same tree. O(n log n): the items are sorted along each axis once,
 * and a node's three orders are split stably from its parent's (the same orders a sort
 * per node would give, so the same tree). Reentrant: all state is the call's. */
#include "host.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MARGIN 1e-4 /* compiler/bounds.py MARGIN */

typedef struct {
    const double *centres, *radii;
    int64_t leaf_size, even_from, nodes, depth;
    double *centre, *radius, *lo, *hi;
    int64_t *right, *first, *count, *items;
    double *pre;      /* scratch: prefix areas, then costs, n */
    int64_t *ord[3];  /* per axis the items sorted along it (ties by item), split per node */
    unsigned char *side; /* per item: 1 when it goes right at the node being split */
    int64_t *scratch; /* n */
} tree_build;

/* The items 0 .. n-1 sorted along `axis` by centre, ties by item (a total order: coordinate, then item), into
 * `out`: an LSD radix sort, 11 bits a pass, of the coordinates as unsigned keys that
 * order as the doubles do (-0.0 taken as 0.0, as comparing them does; no NaN
 * reaches here), stable, so equal keys keep the item order. `keys`: 2n words of
 * scratch, `tmp`: n more. */
static void sort_axis(const double *centres, int64_t n, int axis, int64_t *out, uint64_t *keys, int64_t *tmp) {
    uint64_t *k = keys, *k2 = keys + n;
    for (int64_t i = 0; i < n; i++) {
        double c = centres[3 * i + axis] + 0.0; /* -0.0 -> 0.0 */
        uint64_t u;
        memcpy(&u, &c, sizeof u);
        k[i] = (u >> 63) ? ~u : u | 0x8000000000000000ull;
        out[i] = i;
    }
    int64_t *src_i = out, *dst_i = tmp;
    uint64_t *src_k = k, *dst_k = k2;
    for (int shift = 0; shift < 64; shift += 11) {
        int64_t counts[2048] = {0};
        for (int64_t i = 0; i < n; i++) counts[(src_k[i] >> shift) & 2047]++;
        int64_t sum = 0;
        for (int d = 0; d < 2048; d++) {
            int64_t c = counts[d];
            counts[d] = sum;
            sum += c;
        }
        for (int64_t i = 0; i < n; i++) {
            int64_t at = counts[(src_k[i] >> shift) & 2047]++;
            dst_k[at] = src_k[i];
            dst_i[at] = src_i[i];
        }
        uint64_t *sk = src_k; src_k = dst_k; dst_k = sk;
        int64_t *si = src_i; src_i = dst_i; dst_i = si;
    }
    if (src_i != out) memcpy(out, src_i, (size_t)n * sizeof *out); /* 6 passes: back in `out` already */
}

static double area(const double lo[3], const double hi[3]) {
    double e0 = hi[0] - lo[0], e1 = hi[1] - lo[1], e2 = hi[2] - lo[2];
    return e0 * e1 + e1 * e2 + e2 * e0;
}

/* The node's ball and box over items[a .. a + m). */
static void bound(tree_build *t, int64_t node, const int64_t *it, int64_t m) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double sum[3] = {0, 0, 0};
    for (int64_t q = 0; q < m; q++) {
        const double *c = t->centres + 3 * it[q];
        double r = t->radii[it[q]];
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], c[k] - r);
            hi[k] = fmax(hi[k], c[k] + r);
            sum[k] += c[k];
        }
    }
    double cand[2][3], best_r = INFINITY;
    int best = 0;
    for (int k = 0; k < 3; k++) {
        cand[0][k] = (lo[k] + hi[k]) * 0.5;
        cand[1][k] = sum[k] / (double)m;
    }
    for (int w = 0; w < 2; w++) {
        double r = -INFINITY;
        for (int64_t q = 0; q < m; q++) {
            const double *c = t->centres + 3 * it[q];
            double d0 = c[0] - cand[w][0], d1 = c[1] - cand[w][1], d2 = c[2] - cand[w][2];
            r = fmax(r, sqrt(d0 * d0 + d1 * d1 + d2 * d2) + t->radii[it[q]]);
        }
        if (w == 0 || r < best_r) {
            best_r = r;
            best = w;
        }
    }
    double far = 0.0, ext = 0.0, reach = 0.0;
    for (int k = 0; k < 3; k++) {
        far = fmax(far, fabs(cand[best][k]));
        ext = fmax(ext, hi[k] - lo[k]);
        reach = fmax(reach, fmax(fabs(lo[k]), fabs(hi[k])));
    }
    double pad = 10 * MARGIN * ext * 0.5 + MARGIN * (1.0 + reach);
    for (int k = 0; k < 3; k++) {
        t->centre[3 * node + k] = cand[best][k];
        t->lo[3 * node + k] = lo[k] - pad;
        t->hi[3 * node + k] = hi[k] + pad;
    }
    t->radius[node] = best_r * (1.0 + 10 * MARGIN) + MARGIN * (1.0 + far);
}

/* The cut of a node's items (m > leaf size): the axis it is cut along, and how many of
 * its items, in that axis's order, go left. `it`: its items in any order. */
static int64_t cut(tree_build *t, int64_t at, const int64_t *it, int64_t m, int64_t level, int *axis_out) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t q = 0; q < m; q++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], t->centres[3 * it[q] + k]);
            hi[k] = fmax(hi[k], t->centres[3 * it[q] + k]);
        }
    int axis = 0;
    for (int k = 1; k < 3; k++)
        if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    *axis_out = axis;
    const int64_t *sorted = t->ord[axis] + at; /* the items sorted along the axis, ties by item */
    if (level >= t->even_from) return m / 2;
    double blo[3] = {INFINITY, INFINITY, INFINITY}, bhi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t q = 0; q < m; q++) { /* pre[q]: area of the box of items 0 .. q */
        const double *c = t->centres + 3 * sorted[q];
        double r = t->radii[sorted[q]];
        for (int k = 0; k < 3; k++) {
            blo[k] = fmin(blo[k], c[k] - r);
            bhi[k] = fmax(bhi[k], c[k] + r);
        }
        t->pre[q] = area(blo, bhi);
    }
    for (int k = 0; k < 3; k++) {
        blo[k] = INFINITY;
        bhi[k] = -INFINITY;
    }
    double best = INFINITY;
    for (int64_t q = m - 1; q >= 1; q--) { /* a cut before item q: k = q in front */
        const double *c = t->centres + 3 * sorted[q];
        double r = t->radii[sorted[q]];
        for (int k = 0; k < 3; k++) {
            blo[k] = fmin(blo[k], c[k] - r);
            bhi[k] = fmax(bhi[k], c[k] + r);
        }
        double cost = t->pre[q - 1] * (double)q + area(blo, bhi) * (double)(m - q);
        t->pre[q - 1] = cost; /* pre[k - 1]: the cost of k in front, from here on */
        if (cost < best) best = cost;
    }
    int64_t chosen = m / 2;
    double even = INFINITY;
    for (int64_t k = 1; k < m; k++) {
        double e = fabs((double)k - (double)m / 2);
        if (t->pre[k - 1] <= best * (1 + 1e-9) && e < even) {
            even = e;
            chosen = k;
        }
    }
    return chosen;
}

/* After a node at [at, at + m) is cut along `axis` (its first k items in that order go
 * left), each other axis's order of the node's items is split the same way, stably:
 * every child's range of each order then holds its items, still sorted. */
static void split_orders(tree_build *t, int64_t at, int64_t m, int64_t k, int axis) {
    const int64_t *sorted = t->ord[axis] + at;
    for (int64_t q = 0; q < m; q++) t->side[sorted[q]] = q >= k;
    for (int b = 0; b < 3; b++) {
        if (b == axis) continue;
        int64_t *o = t->ord[b] + at, l = 0, r = k;
        for (int64_t q = 0; q < m; q++) t->scratch[t->side[o[q]] ? r++ : l++] = o[q];
        for (int64_t q = 0; q < m; q++) o[q] = t->scratch[q];
    }
}

/* The node over [at, at + m) of the orders; `it`: its items in the order the build
 * before sorted them (its parent's axis; the input's for the root), which its ball,
 * and a leaf's items, follow. */
static void build(tree_build *t, int64_t at, int64_t m, int64_t level, const int64_t *it) {
    int64_t node = t->nodes++;
    if (level + 1 > t->depth) t->depth = level + 1;
    bound(t, node, it, m);
    if (m <= t->leaf_size) {
        t->right[node] = -1;
        t->first[node] = at;
        t->count[node] = m;
        for (int64_t q = 0; q < m; q++) t->items[at + q] = it[q];
        return;
    }
    int axis;
    int64_t k = cut(t, at, it, m, level, &axis);
    split_orders(t, at, m, k, axis);
    t->first[node] = t->count[node] = 0;
    const int64_t *sorted = t->ord[axis] + at;
    build(t, at, k, level + 1, sorted);
    t->right[node] = t->nodes;
    build(t, at + k, m - k, level + 1, sorted + k);
}

int64_t sdfc_build_tree(int64_t n, const double *centres, const double *radii, int64_t leaf_size,
                        int64_t capacity, double *centre, double *radius, double *lo, double *hi,
                        int64_t *right, int64_t *first, int64_t *count, int64_t *items, int64_t *depth) {
    if (n < 1 || leaf_size < 1 || capacity < 2 * n - 1) return -1;
    tree_build t = {centres, radii, leaf_size, 0, 0, 0, centre, radius, lo, hi,
                    right, first, count, items, NULL, {NULL, NULL, NULL}, NULL, NULL};
    int64_t even = 0;
    while ((int64_t)1 << even < (n > 2 ? n : 2)) even++; /* ceil(log2(max(2, n))) */
    t.even_from = even;
    /* scratch: prefix areas; the items sorted along each axis (once: a node's orders
     * are split from its parent's, so the build is O(n log n)); sides; a buffer */
    uint64_t *order = malloc(2 * (size_t)n * sizeof *order);
    int64_t *identity = malloc((size_t)n * sizeof *identity);
    t.pre = malloc((size_t)n * sizeof *t.pre);
    t.side = malloc((size_t)n);
    t.scratch = malloc((size_t)n * sizeof *t.scratch);
    for (int b = 0; b < 3; b++) t.ord[b] = malloc((size_t)n * sizeof *t.ord[b]);
    int64_t result = -1;
    if (order && identity && t.pre && t.side && t.scratch && t.ord[0] && t.ord[1] && t.ord[2]) {
        for (int b = 0; b < 3; b++) sort_axis(centres, n, b, t.ord[b], order, t.scratch);
        for (int64_t i = 0; i < n; i++) identity[i] = i;
        build(&t, 0, n, 0, identity);
        *depth = t.depth;
        result = t.nodes;
    }
    free(order);
    free(identity);
    free(t.pre);
    free(t.side);
    free(t.scratch);
    for (int b = 0; b < 3; b++) free(t.ord[b]);
    return result;
}
