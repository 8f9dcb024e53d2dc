/* The reference for `rescue-sim bench planner`: a straightforward C + OpenMP Jacobi value
 * iteration of the paper model (4 actions, slip to both sides, the paper's payoffs, the span
 * stopping rule), on the problem `rescue-sim bench` writes (see read below). Built at bench
 * time with the system compiler: cc -O3 -march=native -fopenmp -ffp-contract=off (no fused
 * multiply-add, so that its values can be compared bit for bit with the Rust solver's).
 *
 * Usage: jacobi_ref INPUT OUTPUT; prints "sweeps seconds" and writes the values (f64) to
 * OUTPUT. Input: u64 w, h, goal column, goal row, stop (0 span, 1 max change), max sweeps;
 * f64 p_main, p_slip, gamma, goal value, threshold; f32 closer[w*h] (payoff of a move into
 * each cell that brings the robot closer to the goal, -1000 into a blocked cell). */
#include <math.h>
#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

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
    const long w = (long)hdr[0], h = (long)hdr[1], gc = (long)hdr[2], gr = (long)hdr[3];
    const int stop = (int)hdr[4];
    const long max_sweeps = (long)hdr[5];
    const double pm = par[0], ps = par[1], g = par[2], goal_value = par[3], threshold = par[4];
    const long n = w * h;
    float *closer = malloc(sizeof(float) * n);
    double *v = malloc(sizeof(double) * n), *nx = malloc(sizeof(double) * n);
    if (fread(closer, 4, n, f) != (size_t)n) { fprintf(stderr, "short payoffs\n"); return 1; }
    fclose(f);
    const long goal = gr * w + gc;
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
            for (long c = 0; c < w; c++) {
                long i = r * w + c;
                if (i == goal) continue;
                /* Neighbours; a move off the map stays where it is. */
                long in = r + 1 < h ? i + w : i, is = r > 0 ? i - w : i;
                long iw = c > 0 ? i - 1 : i, ie = c + 1 < w ? i + 1 : i;
                double vn = v[in], vs = v[is], vw = v[iw], ve = v[ie];
                /* Payoff of the intended move: -1000 into a blocked cell, the closer payoff
                 * when the move brings the robot closer to the goal, 3 otherwise. */
#define PAY(t, closer_move) \
    (closer[t] == -1000.0f ? -1000.0 : ((t) != i && (closer_move)) ? (double)closer[t] : 3.0)
                double qn = PAY(in, r < gr) + (pm * vn + ps * (vw + ve));
                double qs = PAY(is, r > gr) + (pm * vs + ps * (vw + ve));
                double qw = PAY(iw, c > gc) + (pm * vw + ps * (vn + vs));
                double qe = PAY(ie, c < gc) + (pm * ve + ps * (vn + vs));
#undef PAY
                double best = qn;
                if (qs > best) best = qs;
                if (qw > best) best = qw;
                if (qe > best) best = qe;
                double nv = g * best;
                double d = nv - v[i];
                if (d < lo) lo = d;
                if (d > hi) hi = d;
                nx[i] = nv;
            }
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
