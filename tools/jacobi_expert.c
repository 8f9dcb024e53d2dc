/* The second reference for `rescue-sim bench planner`: the same Jacobi value iteration as
 * tools/jacobi_ref.c (the paper model: 4 actions, slip to both sides, the paper's payoffs, the
 * span stopping rule; same input and output, same values bit for bit), written as one would
 * write it in C to be fast: the border handled apart so that the interior loop has no branch,
 * `restrict` row pointers, the goal column split out of its row, and an `omp simd` interior
 * loop with min/max reductions that GCC vectorizes (check with -fopt-info-vec). Built at bench
 * time with the system compiler: cc -O3 -march=native -fopenmp -ffp-contract=off (no fused
 * multiply-add, so that the values stay those of the Rust solver).
 *
 * The one thing it does not do is the Rust kernel's temporal blocking (several sweeps per pass
 * over the value array): that is an algorithm, not a way of writing the loop.
 *
 * Usage and formats: as tools/jacobi_ref.c. */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

typedef struct {
    long w, h, gc, gr;
    double pm, ps;
} Problem;

/* Payoff of an intended move into a cell whose closer payoff is `t`: -1000 into a blocked cell,
 * the closer payoff when the move brings the robot closer, 3 otherwise. */
static inline double pay(float t, int closer_move) {
    return t == -1000.0f ? -1000.0 : closer_move ? (double)t : 3.0;
}

/* One cell on the border (a move off the map stays where it is), exactly as jacobi_ref.c. */
static inline double cell(const Problem *p, const double *restrict v, const float *restrict closer,
                          long r, long c) {
    const long w = p->w, h = p->h, i = r * w + c;
    long in = r + 1 < p->h ? i + w : i, is = r > 0 ? i - w : i;
    long iw = c > 0 ? i - 1 : i, ie = c + 1 < w ? i + 1 : i;
    (void)h;
    double vn = v[in], vs = v[is], vw = v[iw], ve = v[ie];
    double qn = (closer[in] == -1000.0f ? -1000.0 : (in != i && r < p->gr) ? (double)closer[in] : 3.0) + (p->pm * vn + p->ps * (vw + ve));
    double qs = (closer[is] == -1000.0f ? -1000.0 : (is != i && r > p->gr) ? (double)closer[is] : 3.0) + (p->pm * vs + p->ps * (vw + ve));
    double qw = (closer[iw] == -1000.0f ? -1000.0 : (iw != i && c > p->gc) ? (double)closer[iw] : 3.0) + (p->pm * vw + p->ps * (vn + vs));
    double qe = (closer[ie] == -1000.0f ? -1000.0 : (ie != i && c < p->gc) ? (double)closer[ie] : 3.0) + (p->pm * ve + p->ps * (vn + vs));
    double best = qn;
    best = qs > best ? qs : best;
    best = qw > best ? qw : best;
    best = qe > best ? qe : best;
    return best;
}

/* The interior columns [c0, c1) of row r (0 < r < h - 1): no border, no goal. */
static void interior(const Problem *p, const double *restrict v, double *restrict nx,
                     const float *restrict closer, long r, long c0, long c1, double g, double *lo,
                     double *hi) {
    const long w = p->w;
    const double *restrict up = v + (r + 1) * w, *restrict mid = v + r * w,
                           *restrict down = v + (r - 1) * w;
    const float *restrict cu = closer + (r + 1) * w, *restrict cm = closer + r * w,
                          *restrict cd = closer + (r - 1) * w;
    double *restrict out = nx + r * w;
    const int north_closer = r < p->gr, south_closer = r > p->gr;
    const double pm = p->pm, ps = p->ps;
    const long gc = p->gc;
    double l = *lo, hgh = *hi;
#pragma omp simd reduction(min : l) reduction(max : hgh)
    for (long c = c0; c < c1; c++) {
        double vn = up[c], vs = down[c], vw = mid[c - 1], ve = mid[c + 1];
        double qn = pay(cu[c], north_closer) + (pm * vn + ps * (vw + ve));
        double qs = pay(cd[c], south_closer) + (pm * vs + ps * (vw + ve));
        double qw = pay(cm[c - 1], c > gc) + (pm * vw + ps * (vn + vs));
        double qe = pay(cm[c + 1], c < gc) + (pm * ve + ps * (vn + vs));
        double best = qn;
        best = qs > best ? qs : best;
        best = qw > best ? qw : best;
        best = qe > best ? qe : best;
        double nv = g * best;
        double d = nv - mid[c];
        l = d < l ? d : l;
        hgh = d > hgh ? d : hgh;
        out[c] = nv;
    }
    *lo = l;
    *hi = hgh;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s INPUT OUTPUT\n", argv[0]);
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 1; }
    uint64_t hdr[6];
    double par[5];
    if (fread(hdr, 8, 6, f) != 6 || fread(par, 8, 5, f) != 5) { fprintf(stderr, "short header\n"); return 1; }
    Problem p = {(long)hdr[0], (long)hdr[1], (long)hdr[2], (long)hdr[3], par[0], par[1]};
    const int stop = (int)hdr[4];
    const long max_sweeps = (long)hdr[5];
    const double g = par[2], goal_value = par[3], threshold = par[4];
    const long w = p.w, h = p.h, n = w * h, goal = p.gr * w + p.gc;
    float *closer = malloc(sizeof(float) * n);
    double *v = malloc(sizeof(double) * n), *nx = malloc(sizeof(double) * n);
    if (fread(closer, 4, n, f) != (size_t)n) { fprintf(stderr, "short payoffs\n"); return 1; }
    fclose(f);
    for (long i = 0; i < n; i++) v[i] = -1000.0;
    v[goal] = goal_value;
    nx[goal] = goal_value;

    double t0 = omp_get_wtime();
    long sweeps = 0;
    double residual = INFINITY;
    while (sweeps < max_sweeps) {
        double lo = INFINITY, hi = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min : lo) reduction(max : hi)
        for (long r = 0; r < h; r++) {
            double l = INFINITY, hg = -INFINITY;
            if (r == 0 || r == h - 1 || w < 3) {
                for (long c = 0; c < w; c++) {
                    if (r * w + c == goal) continue;
                    double nv = g * cell(&p, v, closer, r, c);
                    double d = nv - v[r * w + c];
                    l = d < l ? d : l;
                    hg = d > hg ? d : hg;
                    nx[r * w + c] = nv;
                }
            } else {
                for (long c = 0; c < w; c += w - 1) {
                    if (r * w + c == goal) continue;
                    double nv = g * cell(&p, v, closer, r, c);
                    double d = nv - v[r * w + c];
                    l = d < l ? d : l;
                    hg = d > hg ? d : hg;
                    nx[r * w + c] = nv;
                }
                if (r == p.gr && p.gc > 0 && p.gc < w - 1) {
                    interior(&p, v, nx, closer, r, 1, p.gc, g, &l, &hg);
                    interior(&p, v, nx, closer, r, p.gc + 1, w - 1, g, &l, &hg);
                } else {
                    interior(&p, v, nx, closer, r, 1, w - 1, g, &l, &hg);
                }
            }
            lo = l < lo ? l : lo;
            hi = hg > hi ? hg : hi;
        }
        double *tmp = v; v = nx; nx = tmp;
        sweeps++;
        residual = stop == 0 ? hi - lo : fmax(fabs(lo), fabs(hi));
        if (residual < threshold) break;
    }
    double secs = omp_get_wtime() - t0;
    printf("%ld %.6f %d\n", sweeps, secs, omp_get_max_threads());
    FILE *o = fopen(argv[2], "wb");
    if (!o) { perror(argv[2]); return 1; }
    fwrite(v, 8, n, o);
    fclose(o);
    return residual < threshold ? 0 : 3;
}
