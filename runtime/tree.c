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
 * every host builds the same tree. O(n log^2 n): a sort per node. Reentrant: all state
 * is the call's. */
#include "host.h"

#include <math.h>
#include <stdlib.h>

#define MARGIN 1e-4 /* compiler/bounds.py MARGIN */

typedef struct {
    double key;
    int64_t item;
} keyed;

typedef struct {
    const double *centres, *radii;
    int64_t leaf_size, even_from, nodes, depth;
    double *centre, *radius, *lo, *hi;
    int64_t *right, *first, *count, *items;
    double *pre;  /* scratch: prefix areas, then costs, n */
    keyed *order; /* scratch: the sort, n */
} tree_build;

static int by_key(const void *a, const void *b) { /* a total order: coordinate, then item */
    const keyed *x = a, *y = b;
    if (x->key < y->key) return -1;
    if (x->key > y->key) return 1;
    return (x->item > y->item) - (x->item < y->item);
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

/* The cut of items it[0 .. m) (m > leaf size) after sorting them: how many go left. */
static int64_t cut(tree_build *t, int64_t *it, int64_t m, int64_t level) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t q = 0; q < m; q++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], t->centres[3 * it[q] + k]);
            hi[k] = fmax(hi[k], t->centres[3 * it[q] + k]);
        }
    int axis = 0;
    for (int k = 1; k < 3; k++)
        if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    for (int64_t q = 0; q < m; q++) t->order[q] = (keyed){t->centres[3 * it[q] + axis], it[q]};
    qsort(t->order, (size_t)m, sizeof *t->order, by_key);
    for (int64_t q = 0; q < m; q++) it[q] = t->order[q].item;
    if (level >= t->even_from) return m / 2;
    double blo[3] = {INFINITY, INFINITY, INFINITY}, bhi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t q = 0; q < m; q++) { /* pre[q]: area of the box of items 0 .. q */
        const double *c = t->centres + 3 * it[q];
        double r = t->radii[it[q]];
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
        const double *c = t->centres + 3 * it[q];
        double r = t->radii[it[q]];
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

static void build(tree_build *t, int64_t at, int64_t m, int64_t level) {
    int64_t node = t->nodes++;
    int64_t *it = t->items + at;
    if (level + 1 > t->depth) t->depth = level + 1;
    bound(t, node, it, m);
    if (m <= t->leaf_size) {
        t->right[node] = -1;
        t->first[node] = at;
        t->count[node] = m;
        return;
    }
    int64_t k = cut(t, it, m, level);
    t->first[node] = t->count[node] = 0;
    build(t, at, k, level + 1);
    t->right[node] = t->nodes;
    build(t, at + k, m - k, level + 1);
}

int64_t sdfc_build_tree(int64_t n, const double *centres, const double *radii, int64_t leaf_size,
                        int64_t capacity, double *centre, double *radius, double *lo, double *hi,
                        int64_t *right, int64_t *first, int64_t *count, int64_t *items, int64_t *depth) {
    if (n < 1 || leaf_size < 1 || capacity < 2 * n - 1) return -1;
    tree_build t = {centres, radii, leaf_size, 0, 0, 0, centre, radius, lo, hi,
                    right, first, count, items, NULL, NULL};
    int64_t even = 0;
    while ((int64_t)1 << even < (n > 2 ? n : 2)) even++; /* ceil(log2(max(2, n))) */
    t.even_from = even;
    t.pre = malloc((size_t)n * sizeof *t.pre);
    t.order = malloc((size_t)n * sizeof *t.order);
    if (t.pre == NULL || t.order == NULL) {
        free(t.pre);
        free(t.order);
        return -1;
    }
    for (int64_t i = 0; i < n; i++) items[i] = i;
    build(&t, 0, n, 0);
    free(t.pre);
    free(t.order);
    *depth = t.depth;
    return t.nodes;
}
