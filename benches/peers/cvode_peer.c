/* Peer benchmark: the default experiment integrated by SUNDIALS CVODE (Debian
 * libsundials-dev, SUNDIALS 6) as a Modelica tool's co-simulation FMU integrates it:
 * the model's equations with their if-branches frozen between state events, zero
 * crossing functions for every relation that switches the equations (the stop v = 0,
 * the friction law's kinks x = 0 and x = x_star, the breakaway margin while stuck),
 * CVODE's root finding to locate them, and at each event the discrete update (stop:
 * v = 0, then stick or turn back; kink: the next piece of the friction law) followed
 * by CVodeReInit. Communication points every 1 ms (CVode in CV_NORMAL mode: the
 * integrator steps past a point and interpolates there, no restart), x read at each.
 *
 * Methods: "bdf" (variable-order BDF with Newton iteration and a dense linear solver,
 * difference-quotient Jacobian: what Modelica tools' CVODE export uses) and "adams"
 * (Adams-Moulton with fixed-point iteration, CVODE's non-stiff option). Relative
 * tolerance tol, absolute tolerances tol * [1e-3 m, 1e-2 m/s, 1e-3 J] as the FMU.
 *
 * One timed run = everything an FMU instance does from fmi2Instantiate to
 * fmi2FreeInstance: context, vector, CVODE memory, linear solver, tolerances, roots,
 * the 2000 communication steps, free.
 *
 *   cvode_peer --method bdf|adams --tols 1e-6,1e-8 [--budget S] [--min-runs N] --json PATH
 *
 * Writes one JSON document: per tolerance the median and minimum time per run, the
 * RHS evaluations (those of the difference-quotient Jacobian included), the steps,
 * the events, x_max, x_min, x(2 s) and x on the 1 ms grid. scripts/bench builds it
 * and examples/bench_peers.py runs it.
 */
#include "qzs_model.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

typedef struct {
    qzs_params p;
    int dir;   /* +1 sliding down, -1 sliding up, 0 stuck */
    int piece; /* friction piece frozen for the current segment */
    long rhs;  /* right-hand side evaluations */
} model;

static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *data) {
    (void)t;
    model *m = (model *)data;
    m->rhs++;
    qzs_rhs(&m->p, m->dir, m->piece, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return 0;
}

/* Zero-crossing functions: 0 the stop (v) while sliding, the breakaway margin while
 * stuck; 1 the kink at x = 0; 2 the kink at x = x_star. */
static int roots(sunrealtype t, N_Vector yv, sunrealtype *g, void *data) {
    (void)t;
    model *m = (model *)data;
    const double *y = N_VGetArrayPointer(yv);
    g[0] = m->dir != 0 ? y[1] : qzs_breakaway_margin(&m->p, y[0]);
    g[1] = y[0];
    g[2] = y[0] - m->p.x_star;
    return 0;
}

static void set_directions(void *mem, int dir) {
    /* Sliding down v falls through 0, sliding up it rises; the margin falls. */
    int d[3] = {dir > 0 ? -1 : (dir < 0 ? 1 : -1), 0, 0};
    CVodeSetRootDirection(mem, d);
}

typedef struct {
    double x[QZS_GRID];
    double x_max, x_min;
    long rhs, steps, events;
} outcome;

#define CHECK(call)                                                                      \
    do {                                                                                 \
        int flag_ = (call);                                                              \
        if (flag_ < 0) {                                                                 \
            fprintf(stderr, "cvode_peer: %s failed with %d\n", #call, flag_);            \
            exit(1);                                                                     \
        }                                                                                \
    } while (0)

static void run(int adams, double tol, outcome *o) {
    SUNContext ctx;
    CHECK(SUNContext_Create(NULL, &ctx));
    model m = {.p = qzs_default_params()};
    N_Vector y = N_VNew_Serial(3, ctx), atol = N_VNew_Serial(3, ctx);
    double *yy = N_VGetArrayPointer(y), *aa = N_VGetArrayPointer(atol);
    yy[0] = m.p.x_start;
    yy[1] = m.p.v_start;
    yy[2] = 0.0;
    for (int i = 0; i < 3; i++) aa[i] = tol * QZS_ABS_SCALE[i];
    m.dir = yy[1] > 0 ? 1 : (yy[1] < 0 ? -1 : qzs_at_rest(&m.p, yy[0]));
    m.piece = qzs_piece_of(&m.p, yy[0], m.dir);

    void *mem = CVodeCreate(adams ? CV_ADAMS : CV_BDF, ctx);
    SUNMatrix A = NULL;
    SUNLinearSolver LS = NULL;
    SUNNonlinearSolver NLS = NULL;
    CHECK(CVodeInit(mem, rhs, 0.0, y));
    CHECK(CVodeSetUserData(mem, &m));
    CHECK(CVodeSVtolerances(mem, tol, atol));
    if (adams) {
        NLS = SUNNonlinSol_FixedPoint(y, 0, ctx);
        CHECK(CVodeSetNonlinearSolver(mem, NLS));
    } else {
        A = SUNDenseMatrix(3, 3, ctx);
        LS = SUNLinSol_Dense(y, A, ctx);
        CHECK(CVodeSetLinearSolver(mem, LS, A));
    }
    CHECK(CVodeSetMaxNumSteps(mem, 100000));
    CHECK(CVodeRootInit(mem, 3, roots));
    set_directions(mem, m.dir);

    long steps = 0, events = 0, nst;
    o->x[0] = yy[0];
    o->x_max = o->x_min = yy[0];
    double t = 0.0;
    for (int i = 1; i < QZS_GRID; i++) {
        double tout = i * QZS_COMM_STEP;
        for (;;) {
            int flag = CVode(mem, tout, y, &t, CV_NORMAL);
            CHECK(flag);
            if (flag != CV_ROOT_RETURN) break;
            /* An event at t: the discrete update, then a restart. */
            int found[3];
            CHECK(CVodeGetRootInfo(mem, found));
            events++;
            if (m.dir != 0 && found[0]) { /* stop */
                yy[1] = 0.0;
                if (yy[0] > o->x_max) o->x_max = yy[0];
                if (yy[0] < o->x_min) o->x_min = yy[0];
                m.dir = qzs_at_rest(&m.p, yy[0]);
            } else if (m.dir == 0 && found[0]) { /* breakaway */
                m.dir = qzs_applied(&m.p, yy[0], 0.0) > 0.0 ? 1 : -1;
            } else if (found[2]) { /* kink at x_star */
                yy[0] = m.p.x_star;
            } else if (found[1]) { /* kink at 0 */
                yy[0] = 0.0;
            }
            m.piece = qzs_piece_of(&m.p, yy[0], m.dir);
            CHECK(CVodeGetNumSteps(mem, &nst));
            steps += nst;
            CHECK(CVodeReInit(mem, t, y));
            set_directions(mem, m.dir);
            if (t >= tout) break;
        }
        o->x[i] = yy[0];
        if (yy[0] > o->x_max) o->x_max = yy[0];
        if (yy[0] < o->x_min) o->x_min = yy[0];
    }
    CHECK(CVodeGetNumSteps(mem, &nst));
    o->steps = steps + nst;
    o->events = events;
    o->rhs = m.rhs;

    CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (A) SUNMatDestroy(A);
    if (NLS) SUNNonlinSolFree(NLS);
    N_VDestroy(y);
    N_VDestroy(atol);
    SUNContext_Free(&ctx);
}

int main(int argc, char **argv) {
    const char *method = "bdf", *json = NULL, *tols_arg = "1e-8";
    double budget = 0.3;
    int min_runs = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--method")) method = argv[i + 1];
        else if (!strcmp(argv[i], "--tols")) tols_arg = argv[i + 1];
        else if (!strcmp(argv[i], "--budget")) budget = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--min-runs")) min_runs = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--json")) json = argv[i + 1];
        else {
            fprintf(stderr, "cvode_peer: unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    int adams = !strcmp(method, "adams");
    if (!adams && strcmp(method, "bdf")) {
        fprintf(stderr, "cvode_peer: --method bdf|adams\n");
        return 2;
    }
    double tols[64];
    int ntol = qzs_parse_list(tols_arg, tols, 64);
    FILE *out = json ? fopen(json, "w") : stdout;
    if (!out) {
        perror(json);
        return 1;
    }
    static outcome o;
    static double times[100000];
    fprintf(out, "{\"peer\": \"cvode\", \"method\": \"%s\", \"sundials\": \"%s\", \"results\": [", method,
            SUNDIALS_VERSION);
    for (int k = 0; k < ntol; k++) {
        run(adams, tols[k], &o); /* warm-up, and the run whose results are written */
        int n = 0;
        double start = qzs_now();
        while (n < 100000 && (n < min_runs || qzs_now() - start < budget)) {
            double t0 = qzs_now();
            run(adams, tols[k], &o);
            times[n++] = qzs_now() - t0;
        }
        double median, min;
        qzs_median_min(times, n, &median, &min);
        fprintf(out,
                "%s\n{\"tol\": %.3e, \"runs\": %d, \"per_run_s_median\": %.6e, \"per_run_s_min\": %.6e, "
                "\"rhs\": %ld, \"steps\": %ld, \"events\": %ld, \"x_max\": %.17g, \"x_min\": %.17g, "
                "\"x_end\": %.17g, \"x\": ",
                k ? "," : "", tols[k], n, median, min, o.rhs, o.steps, o.events, o.x_max, o.x_min,
                o.x[QZS_GRID - 1]);
        qzs_write_grid(out, o.x);
        fputc('}', out);
        fprintf(stderr, "cvode %s tol %.1e: %.1f us per run, %ld RHS, %ld steps, %ld events\n", method,
                tols[k], median * 1e6, o.rhs, o.steps, o.events);
    }
    fprintf(out, "\n]}\n");
    if (json) fclose(out);
    return 0;
}
