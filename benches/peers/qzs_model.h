/* The isolator's equations for the peer benchmarks (cvode_peer.c, rk4_peer.c), written
 * in C from the Rust model (src/model/): the default experiment only (tanh spring, variable friction,
 * a_base = 0), the same state [x, v, E_dissipated], the same friction modes
 * (sliding down, sliding up, stuck), the same pieces of the friction law (frozen
 * between events, as a Modelica tool freezes the branches of an if-expression between
 * state events) and the same events: the stop v = 0 (then stick or turn back), the
 * kinks x = 0 and x = x_star, and, while stuck, the breakaway margin
 * f(x) - |m g - R(x)|.
 *
 *   m x'' = m g - R(x) - c_v v - dir f(x),   dir = +1 down, -1 up, 0 stuck (x'' = 0)
 *   R(x)  = h tanh(k (x + x0) + d) - a
 *   f(x)  = 0 (x <= 0), b0 x / (2 x_star) (0 < x < x_star), b0 / 2 (x >= x_star)
 *   E'    = dir f(x) v + c_v v^2
 */
#ifndef QZS_PEER_MODEL_H
#define QZS_PEER_MODEL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
    double m, g, h, k, d, a, x0, b0, x_star, c_v, x_start, v_start;
} qzs_params;

/* The FMU's defaults (src/model/parameters.rs): the paper's case 2, 2000 J. */
static inline qzs_params qzs_default_params(void) {
    qzs_params p = {142.85, 9.82, 53500.0, 6.5, 1.74, 50302.12, 0.045, 3366.69, 0.35, 0.0, 0.0, 0.0};
    p.v_start = sqrt(2.0 * 2000.0 / p.m);
    return p;
}

enum { PIECE_ZERO = 0, PIECE_RAMP = 1, PIECE_SAT = 2 };

/* Absolute tolerance of each state component per unit of relative tolerance, as the
 * FMU (src/simulation.rs ABSOLUTE_SCALE). */
static const double QZS_ABS_SCALE[3] = {1e-3, 1e-2, 1e-3};

#define QZS_STOP_TIME 2.0
#define QZS_COMM_STEP 1e-3
#define QZS_GRID 2001 /* output points 0, 1 ms, ..., 2 s */

static inline double qzs_spring(const qzs_params *p, double x) {
    return p->h * tanh(p->k * (x + p->x0) + p->d) - p->a;
}

/* f(x), the whole law. */
static inline double qzs_level(const qzs_params *p, double x) {
    if (x <= 0.0) return 0.0;
    if (x < p->x_star) return 0.5 * p->b0 * x / p->x_star;
    return 0.5 * p->b0;
}

/* The friction level by the formula of one piece, continued past its range. */
static inline double qzs_piece_level(const qzs_params *p, int piece, double x) {
    switch (piece) {
    case PIECE_ZERO: return 0.0;
    case PIECE_RAMP: return 0.5 * p->b0 * x / p->x_star;
    default: return 0.5 * p->b0;
    }
}

/* The piece in force at x for a body moving in dir; exactly at a kink, the piece the
 * body moves into (src/model/friction.rs friction_piece). */
static inline int qzs_piece_of(const qzs_params *p, double x, int dir) {
    if (x < 0.0 || (x == 0.0 && dir <= 0)) return PIECE_ZERO;
    if (x < p->x_star || (x == p->x_star && dir < 0)) return PIECE_RAMP;
    return PIECE_SAT;
}

/* Every force but friction, N, + down (a_base = 0). */
static inline double qzs_applied(const qzs_params *p, double x, double v) {
    return p->m * p->g - qzs_spring(p, x) - p->c_v * v;
}

/* Mode of a body at rest at x: 0 stuck, else the direction it breaks away in. */
static inline int qzs_at_rest(const qzs_params *p, double x) {
    double f = qzs_applied(p, x, 0.0);
    if (fabs(f) <= qzs_level(p, x)) return 0;
    return f > 0.0 ? 1 : -1;
}

/* Breakaway margin while stuck: positive while static friction holds the body. */
static inline double qzs_breakaway_margin(const qzs_params *p, double x) {
    return qzs_level(p, x) - fabs(qzs_applied(p, x, 0.0));
}

/* dy/dt in mode dir with friction piece `piece`. */
static inline void qzs_rhs(const qzs_params *p, int dir, int piece, const double *y, double *dy) {
    if (dir == 0) {
        dy[0] = dy[1] = dy[2] = 0.0;
        return;
    }
    double x = y[0], v = y[1], s = (double)dir;
    double f = qzs_piece_level(p, piece, x);
    dy[0] = v;
    dy[1] = (qzs_applied(p, x, v) - s * f) / p->m;
    dy[2] = s * f * v + p->c_v * v * v;
}

static inline double qzs_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int qzs_cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median and minimum of n timings (sorts them). */
static inline void qzs_median_min(double *t, int n, double *median, double *min) {
    qsort(t, (size_t)n, sizeof(double), qzs_cmp_double);
    *median = t[n / 2];
    *min = t[0];
}

/* Comma-separated list of doubles; returns the count (at most cap). */
static inline int qzs_parse_list(const char *s, double *out, int cap) {
    int n = 0;
    char *buf = strdup(s), *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok && n < cap; tok = strtok_r(NULL, ",", &save))
        out[n++] = strtod(tok, NULL);
    free(buf);
    return n;
}

/* Writes the x grid as a JSON array. */
static inline void qzs_write_grid(FILE *out, const double *x) {
    fputc('[', out);
    for (int i = 0; i < QZS_GRID; i++) fprintf(out, "%s%.17g", i ? "," : "", x[i]);
    fputc(']', out);
}

#endif
