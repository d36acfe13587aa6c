/* The monolithic reference: every unit's physics in one library, all their states under one RK4, the outputs
 * exchanged to the inputs at every stage (no coupling error, no FMI boundary in the loop). Driven by
 * railcosim.monolithic; the units' code is the same as in their FMUs. No global state. */
#include <stddef.h>
#include <string.h>

typedef int (*SetReal)(void *, const unsigned *, size_t, const double *);
typedef int (*GetReal)(void *, const unsigned *, size_t, double *);
typedef void (*Outputs)(void *, double, const double *);
typedef void (*Derivatives)(void *, double, const double *, double *);

typedef struct {
    void *component;
    SetReal set_real;
    GetReal get_real;
    Outputs outputs;
    Derivatives derivatives;
    int n_in, n_out, n_x;
    const unsigned *in_vr, *out_vr;
    double *u;
    int y_offset, x_offset;
    int n_feed;
    const int *feed_target, *feed_source;
    const double *feed_gain;
} Slot;

typedef struct {
    int slot, n;
    const unsigned *vr;
    double *buffer;
    const int *columns;
} Recorder;

static void feed(Slot *s, const double *y) {
    if (s->n_in == 0) return;
    for (int k = 0; k < s->n_in; k++) s->u[k] = 0.0;
    for (int j = 0; j < s->n_feed; j++) s->u[s->feed_target[j]] += s->feed_gain[j] * y[s->feed_source[j]];
    s->set_real(s->component, s->in_vr, (size_t)s->n_in, s->u);
}

static void collect(Slot *s, double *y) {
    if (s->n_out) s->get_real(s->component, s->out_vr, (size_t)s->n_out, y + s->y_offset);
}

/* dx at (t, x) with the sources' values src: first the outputs that follow from the states (order a: each unit
 * after those whose outputs it needs), then the derivatives (order b), exchanging after every unit */
static void evaluate(Slot *slots, const int *order_a, int na, const int *order_b, int nb, double t,
                     const double *x, double *dx, double *y, const double *src, int n_src, const int *src_at) {
    for (int j = 0; j < n_src; j++) y[src_at[j]] = src[j];
    for (int i = 0; i < na; i++) {
        Slot *s = &slots[order_a[i]];
        feed(s, y);
        s->outputs(s->component, t, x + s->x_offset);
        collect(s, y);
    }
    for (int i = 0; i < nb; i++) {
        Slot *s = &slots[order_b[i]];
        feed(s, y);
        s->derivatives(s->component, t, x + s->x_offset, dx + s->x_offset);
        collect(s, y);
    }
}

/* n_steps RK4 steps of h from t0; sources: n_src rows of values at every half step (stride values each);
 * records a row every record_every steps (after the step, with the outputs at its end). scratch: 5 n_x doubles. */
void railcosim_monolithic(Slot *slots, const int *order_a, int na, const int *order_b, int nb, double *x, int n_x,
                          double *y, double t0, double h, long n_steps, const double *sources, int n_src,
                          const int *src_at, long stride, Recorder *recorders, int n_recorders, int record_every,
                          double *record, int n_columns, long *record_row, double *scratch, double *src_now) {
    double *k1 = scratch, *k2 = scratch + n_x, *k3 = scratch + 2 * n_x, *k4 = scratch + 3 * n_x,
           *xt = scratch + 4 * n_x;
#define SOURCES(half)                                                                                          \
    do {                                                                                                       \
        for (int j = 0; j < n_src; j++) src_now[j] = sources[(long)j * stride + (half)];                     \
    } while (0)
    for (long m = 0; m < n_steps; m++) {
        double t = t0 + (double)m * h;
        SOURCES(2 * m);
        evaluate(slots, order_a, na, order_b, nb, t, x, k1, y, src_now, n_src, src_at);
        for (int i = 0; i < n_x; i++) xt[i] = x[i] + 0.5 * h * k1[i];
        SOURCES(2 * m + 1);
        evaluate(slots, order_a, na, order_b, nb, t + 0.5 * h, xt, k2, y, src_now, n_src, src_at);
        for (int i = 0; i < n_x; i++) xt[i] = x[i] + 0.5 * h * k2[i];
        evaluate(slots, order_a, na, order_b, nb, t + 0.5 * h, xt, k3, y, src_now, n_src, src_at);
        for (int i = 0; i < n_x; i++) xt[i] = x[i] + h * k3[i];
        SOURCES(2 * m + 2);
        evaluate(slots, order_a, na, order_b, nb, t + h, xt, k4, y, src_now, n_src, src_at);
        for (int i = 0; i < n_x; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if ((m + 1) % record_every == 0) {
            /* the outputs at the step's end, for the record */
            evaluate(slots, order_a, na, order_b, nb, t + h, x, k1, y, src_now, n_src, src_at);
            double *row = record + (*record_row) * n_columns;
            for (int r = 0; r < n_recorders; r++) {
                Recorder *rc = &recorders[r];
                Slot *s = &slots[rc->slot];
                s->get_real(s->component, rc->vr, (size_t)rc->n, rc->buffer);
                for (int c = 0; c < rc->n; c++) row[rc->columns[c]] = rc->buffer[c];
            }
            (*record_row)++;
        }
    }
#undef SOURCES
}

/* dx at (t, x) with the sources' values src: one evaluation of the whole system, for its linearisation */
void railcosim_derivatives(Slot *slots, const int *order_a, int na, const int *order_b, int nb, double t,
                           const double *x, double *dx, double *y, const double *src, int n_src, const int *src_at) {
    evaluate(slots, order_a, na, order_b, nb, t, x, dx, y, src, n_src, src_at);
}
