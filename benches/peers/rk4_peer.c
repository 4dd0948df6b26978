/* Peer benchmark: the default experiment on a fixed-step RK4 solver in the style of the
 * FMI Reference FMUs' co-simulation (their doFixedStep: a fixed solver step, the event
 * indicators checked for a sign change after each step, the event handled there), with
 * the classical 4th-order Runge-Kutta step instead of their forward Euler.
 *
 * The solver steps on its own fixed grid t_k = k h (the last step ends at 2 s). The
 * Reference FMUs need h to divide the communication step; for h = 1 ms / n this is
 * their scheme, and for other h (a step longer than the 1 ms communication step, the
 * cheapest RK4 of a given accuracy) x at the communication points comes from cubic
 * Hermite interpolation inside the step (x' = v is a state: no extra RHS), as an FMU
 * with its own step grid must do. After each step the event indicators of the current
 * mode are compared with their values at the step's start (sliding: the stop v, the
 * kinks x and x - x_star; stuck: the breakaway margin). On a sign change:
 *   --events located  (default) the crossing is located inside the step by regula falsi
 *                     (Illinois) on the step length, each trial a fresh RK4 step from
 *                     the step's start; the state there is snapped to the event (v = 0,
 *                     x = kink), the mode or friction piece switched, and the rest of
 *                     the step integrated in the new mode;
 *   --events step-end the event is handled at the end of the step where the sign change
 *                     was seen, not located (what the Reference FMUs' doFixedStep does):
 *                     an O(h) error in each event time.
 * Between events the friction piece is frozen, as in cvode_peer.c and the FMU.
 * R(x) uses libm's tanh, as generated C code would.
 *
 * One timed run: initial state, the 2 s on the solver grid, x at the 2001
 * communication points.
 *
 *   rk4_peer [--events located|step-end] --h 1e-3,1.4e-3 [--budget S] [--min-runs N] --json PATH
 *
 * Writes one JSON document: per step h the median and minimum time per run, RHS
 * evaluations (those of the event location included), solver steps, events, x_max,
 * x_min, x(2 s) and x on the 1 ms grid. scripts/bench builds it and
 * examples/bench_peers.py runs it.
 */
#include "qzs_model.h"

typedef struct {
    qzs_params p;
    int dir, piece;
    int locate;
    long rhs, steps, events;
    double x_max, x_min;
} sim;

static void rk4(sim *s, const double *y, double h, double *out) {
    double k1[3], k2[3], k3[3], k4[3], tmp[3];
    qzs_rhs(&s->p, s->dir, s->piece, y, k1);
    for (int i = 0; i < 3; i++) tmp[i] = y[i] + 0.5 * h * k1[i];
    qzs_rhs(&s->p, s->dir, s->piece, tmp, k2);
    for (int i = 0; i < 3; i++) tmp[i] = y[i] + 0.5 * h * k2[i];
    qzs_rhs(&s->p, s->dir, s->piece, tmp, k3);
    for (int i = 0; i < 3; i++) tmp[i] = y[i] + h * k3[i];
    qzs_rhs(&s->p, s->dir, s->piece, tmp, k4);
    for (int i = 0; i < 3; i++) out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    s->rhs += 4;
}

enum { EV_STOP = 0, EV_KINK0 = 1, EV_KINK1 = 2, N_EV = 3 };

/* Event indicators while sliding. */
static double indicator(const sim *s, int j, const double *y) {
    switch (j) {
    case EV_STOP: return (double)s->dir * y[1];
    case EV_KINK0: return y[0];
    default: return y[0] - s->p.x_star;
    }
}

static void note_x(sim *s, double x) {
    if (x > s->x_max) s->x_max = x;
    if (x < s->x_min) s->x_min = x;
}

typedef struct {
    double x[QZS_GRID];
    double x_max, x_min;
    long rhs, steps, events;
    int next; /* next communication point to fill */
} outcome;

/* x at the communication points in (ta, tb] of one smooth piece ya -> yb: cubic
 * Hermite interpolation of x, whose derivative v is a state (no extra RHS). */
static void emit(sim *s, outcome *o, double ta, const double *ya, double tb, const double *yb) {
    double dt = tb - ta;
    while (o->next < QZS_GRID) {
        double tc = o->next * QZS_COMM_STEP;
        if (tc > tb * (1.0 + 1e-14)) break;
        double th = dt > 0.0 ? (tc - ta) / dt : 1.0;
        if (th > 1.0) th = 1.0;
        double t2 = th * th, t3 = t2 * th;
        double x = (2 * t3 - 3 * t2 + 1) * ya[0] + (t3 - 2 * t2 + th) * dt * ya[1] + (-2 * t3 + 3 * t2) * yb[0] +
                   (t3 - t2) * dt * yb[1];
        o->x[o->next++] = x;
        note_x(s, x);
    }
}

/* One solver step from *t to t_end (or its rest after an event), x emitted at the
 * communication points passed. */
static void advance(sim *s, outcome *o, double *y, double *t, double t_end) {
    while (*t < t_end) {
        if (s->dir == 0) {
            if (qzs_breakaway_margin(&s->p, y[0]) < 0.0) { /* breakaway */
                s->dir = qzs_applied(&s->p, y[0], 0.0) > 0.0 ? 1 : -1;
                s->piece = qzs_piece_of(&s->p, y[0], s->dir);
                s->events++;
                continue;
            }
            emit(s, o, *t, y, t_end, y); /* held: x'' = 0 */
            *t = t_end;
            return;
        }
        double h = t_end - *t, y1[3];
        rk4(s, y, h, y1);
        s->steps++;
        /* Sign changes; a kink the segment starts on is not watched (x is monotone
         * while sliding), the stop at v = 0 after a turn counts as positive. */
        int first = -1;
        double tau_first = h, y_first[3];
        for (int j = 0; j < N_EV; j++) {
            double g0 = indicator(s, j, y);
            double side = g0 > 0.0 ? 1.0 : (g0 < 0.0 ? -1.0 : (j == EV_STOP ? 1.0 : 0.0));
            if (side == 0.0) continue;
            double gb = side * indicator(s, j, y1);
            if (gb > 0.0) continue;
            double tau = h, yt[3];
            memcpy(yt, y1, sizeof yt);
            if (s->locate) { /* Illinois on the step length */
                double a = 0.0, ga = fmax(side * g0, 1e-300), b = h;
                int last = 0;
                for (int it = 0; it < 60 && b - a > 1e-14 * (1.0 + *t); it++) {
                    double c = b - gb * (b - a) / (gb - ga), yc[3];
                    if (!(c > a && c < b)) c = 0.5 * (a + b);
                    rk4(s, y, c, yc);
                    double gc = side * indicator(s, j, yc);
                    if (gc > 0.0) {
                        a = c, ga = gc;
                        if (last == 1) gb *= 0.5;
                        last = 1;
                    } else {
                        b = c, gb = gc;
                        memcpy(yt, yc, sizeof yt);
                        if (last == -1) ga *= 0.5;
                        last = -1;
                        if (gc == 0.0) break;
                    }
                }
                tau = b;
            }
            if (first < 0 || tau < tau_first) {
                first = j, tau_first = tau;
                memcpy(y_first, yt, sizeof y_first);
            }
        }
        if (first < 0) {
            emit(s, o, *t, y, t_end, y1);
            memcpy(y, y1, 3 * sizeof(double));
            *t = t_end;
            return;
        }
        double t_ev = s->locate ? *t + tau_first : t_end;
        emit(s, o, *t, y, t_ev, y_first);
        memcpy(y, y_first, 3 * sizeof(double));
        *t = t_ev;
        s->events++;
        if (first == EV_STOP) {
            y[1] = 0.0;
            note_x(s, y[0]);
            s->dir = qzs_at_rest(&s->p, y[0]);
        } else if (s->locate) {
            y[0] = first == EV_KINK0 ? 0.0 : s->p.x_star;
        }
        s->piece = qzs_piece_of(&s->p, y[0], s->dir);
    }
}

/* The 2 s run on the fixed solver grid t_k = k h (the last step ends at 2 s). */
static void run(int locate, double h, outcome *o) {
    sim s = {.p = qzs_default_params(), .locate = locate};
    double y[3] = {s.p.x_start, s.p.v_start, 0.0}, t = 0.0;
    s.dir = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : qzs_at_rest(&s.p, y[0]));
    s.piece = qzs_piece_of(&s.p, y[0], s.dir);
    s.x_max = s.x_min = y[0];
    o->x[0] = y[0];
    o->next = 1;
    for (long k = 1; t < QZS_STOP_TIME; k++) {
        double t_end = k * h;
        if (t_end > QZS_STOP_TIME * (1.0 - 1e-14)) t_end = QZS_STOP_TIME;
        advance(&s, o, y, &t, t_end);
    }
    while (o->next < QZS_GRID) o->x[o->next++] = y[0];
    o->x_max = s.x_max;
    o->x_min = s.x_min;
    o->rhs = s.rhs;
    o->steps = s.steps;
    o->events = s.events;
}

int main(int argc, char **argv) {
    const char *json = NULL, *h_arg = "1e-3", *events = "located";
    double budget = 0.3;
    int min_runs = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--h")) h_arg = argv[i + 1];
        else if (!strcmp(argv[i], "--events")) events = argv[i + 1];
        else if (!strcmp(argv[i], "--budget")) budget = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--min-runs")) min_runs = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--json")) json = argv[i + 1];
        else {
            fprintf(stderr, "rk4_peer: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    int locate = !strcmp(events, "located");
    if (!locate && strcmp(events, "step-end")) {
        fprintf(stderr, "rk4_peer: --events located|step-end\n");
        return 2;
    }
    double hs[64];
    int nh = qzs_parse_list(h_arg, hs, 64);
    FILE *out = json ? fopen(json, "w") : stdout;
    if (!out) {
        perror(json);
        return 1;
    }
    static outcome o;
    static double times[100000];
    fprintf(out, "{\"peer\": \"rk4\", \"events\": \"%s\", \"results\": [", events);
    for (int k = 0; k < nh; k++) {
        double h = hs[k];
        run(locate, h, &o); /* warm-up, and the run whose results are written */
        int runs = 0;
        double start = qzs_now();
        while (runs < 100000 && (runs < min_runs || qzs_now() - start < budget)) {
            double t0 = qzs_now();
            run(locate, h, &o);
            times[runs++] = qzs_now() - t0;
        }
        double median, min;
        qzs_median_min(times, runs, &median, &min);
        fprintf(out,
                "%s\n{\"h\": %.6e, \"runs\": %d, \"per_run_s_median\": %.6e, "
                "\"per_run_s_min\": %.6e, \"rhs\": %ld, \"steps\": %ld, \"events\": %ld, \"x_max\": %.17g, "
                "\"x_min\": %.17g, \"x_end\": %.17g, \"x\": ",
                k ? "," : "", h, runs, median, min, o.rhs, o.steps, o.events, o.x_max,
                o.x_min, o.x[QZS_GRID - 1]);
        qzs_write_grid(out, o.x);
        fputc('}', out);
        fprintf(stderr, "rk4 (%s) h = %.4g ms: %.1f us per run, %ld RHS, %ld steps, %ld events\n", events, h * 1e3,
                median * 1e6, o.rhs, o.steps, o.events);
    }
    fprintf(out, "\n]}\n");
    if (json) fclose(out);
    return 0;
}
