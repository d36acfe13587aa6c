/* drive_unit: exercise one railcosim unit through the FMI 2.0 Co-Simulation API under ASan + UBSan.
 *
 * Compiled into one executable together with the unit's flat sources (runtime.c, the unit's physics and the
 * generated unit_variables.h), so the sanitizers see every allocation and every access without a shared library.
 * Generic over units: it knows a unit only through the FMI 2.0 API and the tables of unit_variables.h.
 *
 * Scenario: two instances stepped 2000 times with sinusoidal inputs (and input derivatives on half of the steps),
 * an independent third run that must reproduce the first instance bit for bit, FMU state get / serialise /
 * deserialise / set, misuse that must return fmi2Error with a logged message (each followed by fmi2Reset and a
 * fresh initialisation), invalid parameters, and freeing. Any unexpected status prints a line naming the call and
 * exits 1; success prints "drive_unit: OK ..." and returns 0. */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define UNIT_VARIABLE_TABLES
#include "unit_variables.h"

/* the unit's resources/ folder as a URI, for a unit that reads one (tests/test_sanitizers.py defines it) */
#ifndef RESOURCE_LOCATION
#define RESOURCE_LOCATION ""
#endif

#define STEPS 2000
#define STATE_STEPS 100
#define H 1e-3
#define AMPLITUDE 0.005
#define FREQUENCY 1.3

static const double TWO_PI = 6.28318530717958647692;

/* ------------------------------------------------------------------------------------------ callbacks */

static int env_token;                  /* its address is the componentEnvironment */
static long log_count[fmi2Pending + 1];
static long log_other;                 /* messages with a status outside the enum */
static long log_bad_env;               /* messages that did not carry our componentEnvironment */
static char last_error[2048];
static char errors_since_mark[16384];  /* every error message since mark_errors(), separated by '\n' */
static long live_allocations;

static void logger(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[2048];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "(null message)", ap);
    va_end(ap);
    if (env != (fmi2ComponentEnvironment)&env_token) log_bad_env++;
    if ((int)status >= (int)fmi2OK && (int)status <= (int)fmi2Pending) log_count[status]++;
    else log_other++;
    if (status == fmi2Error || status == fmi2Fatal) {
        snprintf(last_error, sizeof last_error, "%s", text);
        size_t used = strlen(errors_since_mark);
        if (used + 2 < sizeof errors_since_mark)
            snprintf(errors_since_mark + used, sizeof errors_since_mark - used, "%s\n", text);
    }
    if (status != fmi2OK)
        printf("  [log %s %s status=%d] %s\n", instanceName ? instanceName : "(null)",
               category ? category : "(null)", (int)status, text);
}

static void *allocate(size_t nobj, size_t size) {
    void *p = calloc(nobj, size);
    if (p) live_allocations++;
    return p;
}

static void deallocate(void *p) {
    if (p) live_allocations--;
    free(p);
}

static fmi2CallbackFunctions callbacks = {logger, allocate, deallocate, NULL, (fmi2ComponentEnvironment)&env_token};

/* ------------------------------------------------------------------------------------------ checking */

static const char *status_name(fmi2Status s) {
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    default: return "(not a status)";
    }
}

static void die(int line, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3), noreturn))
#endif
    ;

static void die(int line, const char *format, ...) {
    va_list ap;
    printf("drive_unit: FAIL [%s] line %d: ", MODEL_NAME, line);
    va_start(ap, format);
    vprintf(format, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
    exit(1);
}

static void check_status(fmi2Status got, fmi2Status want, const char *call, int line) {
    if (got != want) die(line, "%s returned %s, expected %s", call, status_name(got), status_name(want));
}

static void mark_errors(void) {
    errors_since_mark[0] = '\0';
    last_error[0] = '\0';
}

#define OK(call) check_status((call), fmi2OK, #call, __LINE__)

/* The call must return fmi2Error and log at least one error message. */
#define ERR(call)                                                                                              \
    do {                                                                                                       \
        long before_ = log_count[fmi2Error];                                                                   \
        mark_errors();                                                                                         \
        check_status((call), fmi2Error, #call, __LINE__);                                                      \
        if (log_count[fmi2Error] <= before_) die(__LINE__, "%s returned fmi2Error but logged no error", #call); \
        if (!last_error[0]) die(__LINE__, "%s logged an empty error message", #call);                         \
    } while (0)

#define REQUIRE(cond, ...)                                                                                     \
    do {                                                                                                       \
        if (!(cond)) die(__LINE__, __VA_ARGS__);                                                               \
    } while (0)

/* ------------------------------------------------------------------------------------------ variables */

static fmi2ValueReference real_vr[N_REAL];
static int n_in, n_out, n_par;
static int in_idx[N_REAL], out_idx[N_REAL], par_idx[N_REAL];
static fmi2ValueReference in_vr[N_REAL], out_vr[N_REAL];
static fmi2ValueReference unknown_real_vr, unknown_integer_vr, unknown_boolean_vr;

/* unit_variables.h maps value reference -> index (real_index); invert it by scanning upwards until every Real has
 * been seen once. Value references of real units are small, so this stops early. */
static void find_variables(void) {
    int found = 0, have_unknown = 0;
    for (int k = 0; k < N_REAL; k++) real_vr[k] = 0;
    int seen[N_REAL];
    memset(seen, 0, sizeof seen);
    for (unsigned long long v = 0; v <= UINT_MAX && (found < N_REAL || !have_unknown); v++) {
        int idx = real_index((unsigned int)v);
        if (idx < 0) {
            if (!have_unknown) unknown_real_vr = (fmi2ValueReference)v;
            have_unknown = 1;
            continue;
        }
        REQUIRE(idx < N_REAL, "real_index(%llu) = %d is out of range", v, idx);
        REQUIRE(!seen[idx], "two value references map to the Real %s", REAL_NAME[idx]);
        seen[idx] = 1;
        real_vr[idx] = (fmi2ValueReference)v;
        found++;
    }
    REQUIRE(found == N_REAL && have_unknown, "only %d of %d Real value references found", found, N_REAL);
    for (unsigned int v = 0;; v++)
        if (integer_index(v) < 0) { unknown_integer_vr = v; break; }
    for (unsigned int v = 0;; v++)
        if (boolean_index(v) < 0) { unknown_boolean_vr = v; break; }
    for (int k = 0; k < N_REAL; k++) {
        if (REAL_CAUSALITY[k] == CAUSALITY_INPUT) {
            in_idx[n_in] = k;
            in_vr[n_in++] = real_vr[k];
        } else if (REAL_CAUSALITY[k] == CAUSALITY_OUTPUT) {
            out_idx[n_out] = k;
            out_vr[n_out++] = real_vr[k];
        } else if (REAL_CAUSALITY[k] == CAUSALITY_PARAMETER && REAL_VARIABILITY[k] != VARIABILITY_CONSTANT) {
            par_idx[n_par++] = k;
        }
    }
    REQUIRE(n_in == N_INPUTS, "%d Real inputs in the tables, N_INPUTS = %d", n_in, N_INPUTS);
    for (int k = 0; k < N_INPUTS; k++)
        REQUIRE(INPUT_INDEX[k] == in_idx[k], "INPUT_INDEX[%d] = %d, expected %d", k, INPUT_INDEX[k], in_idx[k]);
}

static int find_real(const char *name) {
    for (int k = 0; k < N_REAL; k++)
        if (strcmp(REAL_NAME[k], name) == 0) return k;
    return -1;
}

/* ------------------------------------------------------------------------------------------ stepping */

/* Set the sinusoidal inputs for step k, with derivatives on even steps (zero derivatives on odd ones, so that a
 * derivative never outlives its step), do the step and read every Real output. */
static void step(fmi2Component c, long k, double phase, double *outputs, int line) {
    double t = (double)k * H;
    double u[N_REAL], du[N_REAL];
    fmi2Integer order[N_REAL];
    for (int j = 0; j < n_in; j++) {
        double arg = TWO_PI * FREQUENCY * t + phase + 0.7 * j;
        u[j] = AMPLITUDE * sin(arg);
        du[j] = (k % 2 == 0) ? AMPLITUDE * TWO_PI * FREQUENCY * cos(arg) : 0.0;
        order[j] = 1;
    }
    fmi2Status s;
    if ((s = fmi2SetReal(c, in_vr, (size_t)n_in, u)) != fmi2OK)
        die(line, "step %ld: fmi2SetReal(inputs) returned %s", k, status_name(s));
    if ((s = fmi2SetRealInputDerivatives(c, in_vr, (size_t)n_in, order, du)) != fmi2OK)
        die(line, "step %ld: fmi2SetRealInputDerivatives returned %s", k, status_name(s));
    if ((s = fmi2DoStep(c, t, H, fmi2True)) != fmi2OK)
        die(line, "step %ld: fmi2DoStep(t = %g, h = %g) returned %s", k, t, H, status_name(s));
    double y[N_REAL];
    if ((s = fmi2GetReal(c, out_vr, (size_t)n_out, y)) != fmi2OK)
        die(line, "step %ld: fmi2GetReal(outputs) returned %s", k, status_name(s));
    for (int j = 0; j < n_out; j++)
        if (!isfinite(y[j])) die(line, "step %ld: output %s = %g is not finite", k, REAL_NAME[out_idx[j]], y[j]);
    if (outputs) memcpy(outputs, y, (size_t)n_out * sizeof *y);
}

/* Every Real must be readable and finite once the unit is initialised. */
static void check_all_reals(fmi2Component c, const char *when, int line) {
    double v[N_REAL];
    fmi2Status s = fmi2GetReal(c, real_vr, N_REAL, v);
    if (s != fmi2OK) die(line, "%s: fmi2GetReal(all Reals) returned %s", when, status_name(s));
    for (int k = 0; k < N_REAL; k++)
        if (!isfinite(v[k])) die(line, "%s: %s = %g is not finite", when, REAL_NAME[k], v[k]);
}

static void initialize(fmi2Component c, int line) {
    fmi2Status s;
    if ((s = fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) != fmi2OK)
        die(line, "fmi2SetupExperiment returned %s", status_name(s));
    if ((s = fmi2EnterInitializationMode(c)) != fmi2OK)
        die(line, "fmi2EnterInitializationMode returned %s", status_name(s));
    check_all_reals(c, "initialization mode", line);
    if ((s = fmi2ExitInitializationMode(c)) != fmi2OK)
        die(line, "fmi2ExitInitializationMode returned %s (last error: %s)", status_name(s), last_error);
    check_all_reals(c, "after initialization", line);
}

/* After an error: fmi2Reset must bring the instance back, and it must initialise and step again. */
static void recover(fmi2Component c, int line) {
    fmi2Status s = fmi2Reset(c);
    if (s != fmi2OK) die(line, "fmi2Reset after an error returned %s", status_name(s));
    initialize(c, line);
    for (long k = 0; k < 3; k++) step(c, k, 0.0, NULL, line);
}

#define RECOVER(c) recover((c), __LINE__)

/* ------------------------------------------------------------------------------------------ scenario */

int main(void) {
    find_variables();
    printf("drive_unit: %s, %d Reals (%d inputs, %d outputs, %d parameters), %d states, GUID %s\n", MODEL_NAME,
           N_REAL, n_in, n_out, n_par, N_STATES, INSTANTIATION_TOKEN);
    REQUIRE(strcmp(fmi2GetVersion(), fmi2Version) == 0, "fmi2GetVersion() = %s", fmi2GetVersion());
    REQUIRE(strcmp(fmi2GetTypesPlatform(), fmi2TypesPlatform) == 0, "fmi2GetTypesPlatform() = %s",
            fmi2GetTypesPlatform());

    /* --- 1./2. two instances, 2000 steps with sinusoidal inputs ------------------------------------------- */
    printf("drive_unit: two instances, %d steps\n", STEPS);
    fmi2Component a = fmi2Instantiate("a", fmi2CoSimulation, INSTANTIATION_TOKEN, RESOURCE_LOCATION, &callbacks,
                                      fmi2False, fmi2False);
    REQUIRE(a, "fmi2Instantiate(a) returned NULL (last error: %s)", last_error);
    /* the second instance logs every call (exercises the logCalls path) */
    fmi2Component b = fmi2Instantiate("b", fmi2CoSimulation, INSTANTIATION_TOKEN, RESOURCE_LOCATION, &callbacks,
                                      fmi2False, fmi2True);
    REQUIRE(b, "fmi2Instantiate(b) returned NULL (last error: %s)", last_error);
    REQUIRE(a != b, "both instances have the same address");
    initialize(a, __LINE__);
    initialize(b, __LINE__);
    long calls_logged = log_count[fmi2OK];
    size_t row = (size_t)(n_out > 0 ? n_out : 1);
    double *trajectory = (double *)calloc((size_t)STEPS * row, sizeof(double));
    double *replay = (double *)calloc((size_t)STEPS * row, sizeof(double));
    REQUIRE(trajectory && replay, "out of memory");
    for (long k = 0; k < STEPS; k++) {
        step(a, k, 0.0, trajectory + (size_t)k * row, __LINE__);
        step(b, k, 0.5, NULL, __LINE__);
    }
    check_all_reals(a, "after the run", __LINE__);
    check_all_reals(b, "after the run", __LINE__);
    REQUIRE(log_count[fmi2OK] > calls_logged, "instance b has loggingOn but logged no call");
    double last_time = 0.0;
    REQUIRE(fmi2GetRealStatus(a, fmi2LastSuccessfulTime, &last_time) == fmi2OK &&
                fabs(last_time - STEPS * H) < 1e-9,
            "fmi2GetRealStatus(fmi2LastSuccessfulTime) = %.12g, expected %.12g", last_time, STEPS * H);

    /* no shared state between instances: a third instance run alone reproduces a exactly */
    fmi2Component c3 = fmi2Instantiate("c", fmi2CoSimulation, INSTANTIATION_TOKEN, RESOURCE_LOCATION, &callbacks,
                                       fmi2False, fmi2False);
    REQUIRE(c3, "fmi2Instantiate(c) returned NULL");
    initialize(c3, __LINE__);
    for (long k = 0; k < STEPS; k++) step(c3, k, 0.0, replay + (size_t)k * row, __LINE__);
    REQUIRE(memcmp(trajectory, replay, (size_t)STEPS * row * sizeof(double)) == 0,
            "instance a (run next to b) and instance c (run alone) differ: the instances share state");
    fmi2FreeInstance(c3);

    /* --- 3. FMU state ------------------------------------------------------------------------------------ */
    printf("drive_unit: FMU state\n");
    {
        fmi2FMUstate saved = NULL, restored = NULL, probe = NULL;
        size_t size = 0;
        OK(fmi2GetFMUstate(a, &saved));
        REQUIRE(saved, "fmi2GetFMUstate gave a NULL state");
        OK(fmi2SerializedFMUstateSize(a, saved, &size));
        REQUIRE(size > 0, "serialized size is 0");
        fmi2Byte *bytes = (fmi2Byte *)malloc(size);
        fmi2Byte *after1 = (fmi2Byte *)malloc(size);
        fmi2Byte *after2 = (fmi2Byte *)malloc(size);
        REQUIRE(bytes && after1 && after2, "out of memory");
        OK(fmi2SerializeFMUstate(a, saved, bytes, size));
        OK(fmi2DeSerializeFMUstate(a, bytes, size, &restored));
        REQUIRE(restored && restored != saved, "fmi2DeSerializeFMUstate did not give a new state");

        double *y1 = (double *)calloc((size_t)STATE_STEPS * row, sizeof(double));
        double *y2 = (double *)calloc((size_t)STATE_STEPS * row, sizeof(double));
        REQUIRE(y1 && y2, "out of memory");
        for (long k = 0; k < STATE_STEPS; k++) step(a, STEPS + k, 0.0, y1 + (size_t)k * row, __LINE__);
        OK(fmi2GetFMUstate(a, &probe));
        OK(fmi2SerializeFMUstate(a, probe, after1, size));
        OK(fmi2SetFMUstate(a, restored));
        for (long k = 0; k < STATE_STEPS; k++) step(a, STEPS + k, 0.0, y2 + (size_t)k * row, __LINE__);
        OK(fmi2GetFMUstate(a, &probe)); /* reuses the existing state */
        OK(fmi2SerializeFMUstate(a, probe, after2, size));
        REQUIRE(memcmp(y1, y2, (size_t)STATE_STEPS * row * sizeof(double)) == 0,
                "outputs after fmi2SetFMUstate differ from the first run");
        REQUIRE(memcmp(after1, after2, size) == 0, "the state after the replayed steps differs from the first run");
        /* the original (not serialised) state works too */
        OK(fmi2SetFMUstate(a, saved));
        for (long k = 0; k < STATE_STEPS; k++) step(a, STEPS + k, 0.0, y2 + (size_t)k * row, __LINE__);
        REQUIRE(memcmp(y1, y2, (size_t)STATE_STEPS * row * sizeof(double)) == 0,
                "outputs after fmi2SetFMUstate(saved) differ from the first run");

        OK(fmi2FreeFMUstate(a, &saved));
        OK(fmi2FreeFMUstate(a, &restored));
        OK(fmi2FreeFMUstate(a, &probe));
        REQUIRE(!saved && !restored && !probe, "fmi2FreeFMUstate did not clear the pointer");
        OK(fmi2FreeFMUstate(a, &saved)); /* a NULL state is harmless */
        free(y1);
        free(y2);
        free(bytes);
        free(after1);
        free(after2);
    }

    /* --- 4. misuse: fmi2Error, a logged message, no crash; fmi2Reset recovers ----------------------------- */
    printf("drive_unit: misuse\n");
    {
        double nan = NAN;
        double v[N_REAL];
        fmi2Integer iv[1];
        fmi2Boolean bv[1];
        fmi2Integer order1[1] = {1};

        if (n_in > 0) {
            /* a NaN input */
            RECOVER(a);
            OK(fmi2SetReal(a, &in_vr[0], 1, &nan));
            ERR(fmi2DoStep(a, 3 * H, H, fmi2True));
            REQUIRE(strstr(errors_since_mark, REAL_NAME[in_idx[0]]), "the NaN-input error does not name %s: %s",
                    REAL_NAME[in_idx[0]], errors_since_mark);
            RECOVER(a);
            /* a NaN input derivative */
            OK(fmi2SetRealInputDerivatives(a, &in_vr[0], 1, order1, &nan));
            ERR(fmi2DoStep(a, 3 * H, H, fmi2True));
            RECOVER(a);
            /* an unsupported derivative order */
            {
                fmi2Integer order2[1] = {2};
                double zero = 0.0;
                ERR(fmi2SetRealInputDerivatives(a, &in_vr[0], 1, order2, &zero));
                RECOVER(a);
            }
        }
        /* invalid communication steps */
        ERR(fmi2DoStep(a, 3 * H, 0.0, fmi2True));
        RECOVER(a);
        ERR(fmi2DoStep(a, 3 * H, -1.0, fmi2True));
        RECOVER(a);
        ERR(fmi2DoStep(a, 3 * H, nan, fmi2True));
        RECOVER(a);
        ERR(fmi2DoStep(a, 3 * H, INFINITY, fmi2True));
        RECOVER(a);
        ERR(fmi2DoStep(a, 1.0, H, fmi2True)); /* communication point differs from the unit's time */
        RECOVER(a);
        ERR(fmi2DoStep(a, nan, H, fmi2True));
        RECOVER(a);
        /* unknown value references */
        ERR(fmi2GetReal(a, &unknown_real_vr, 1, v));
        RECOVER(a);
        ERR(fmi2SetReal(a, &unknown_real_vr, 1, v));
        RECOVER(a);
        ERR(fmi2GetInteger(a, &unknown_integer_vr, 1, iv));
        RECOVER(a);
        ERR(fmi2GetBoolean(a, &unknown_boolean_vr, 1, bv));
        RECOVER(a);
        {
            fmi2String sv[1] = {NULL};
            fmi2ValueReference zero_vr = 0;
            ERR(fmi2GetString(a, &zero_vr, 1, sv));
            RECOVER(a);
        }
        /* an output cannot be set */
        if (n_out > 0) {
            double one = 1.0;
            ERR(fmi2SetReal(a, &out_vr[0], 1, &one));
            RECOVER(a);
        }
        /* a parameter with variability fixed cannot be set after initialisation */
        for (int j = 0; j < n_par; j++) {
            if (REAL_VARIABILITY[par_idx[j]] != VARIABILITY_FIXED) continue;
            double value = REAL_START[par_idx[j]];
            ERR(fmi2SetReal(a, &real_vr[par_idx[j]], 1, &value));
            RECOVER(a);
            break;
        }
        /* fmi2DoStep before initialisation: instantiated, and in initialization mode */
        OK(fmi2Reset(a));
        ERR(fmi2DoStep(a, 0.0, H, fmi2True));
        RECOVER(a);
        OK(fmi2Reset(a));
        OK(fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        OK(fmi2EnterInitializationMode(a));
        ERR(fmi2DoStep(a, 0.0, H, fmi2True));
        RECOVER(a);
        /* fmi2ExitInitializationMode without fmi2EnterInitializationMode; entering twice */
        OK(fmi2Reset(a));
        ERR(fmi2ExitInitializationMode(a));
        RECOVER(a);
        ERR(fmi2EnterInitializationMode(a));
        RECOVER(a);
        ERR(fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        RECOVER(a);
        /* NULL arrays with nvr > 0 */
        ERR(fmi2GetReal(a, NULL, 1, v));
        RECOVER(a);
        ERR(fmi2GetReal(a, real_vr, 1, NULL));
        RECOVER(a);
        ERR(fmi2SetReal(a, NULL, 1, v));
        RECOVER(a);
        if (n_in > 0) {
            ERR(fmi2SetReal(a, in_vr, 1, NULL));
            RECOVER(a);
            ERR(fmi2SetRealInputDerivatives(a, NULL, 1, order1, v));
            RECOVER(a);
            ERR(fmi2SetRealInputDerivatives(a, in_vr, 1, NULL, v));
            RECOVER(a);
            ERR(fmi2SetRealInputDerivatives(a, in_vr, 1, order1, NULL));
            RECOVER(a);
        }
        ERR(fmi2GetInteger(a, NULL, 1, iv));
        RECOVER(a);
        ERR(fmi2GetBoolean(a, NULL, 1, bv));
        RECOVER(a);
        ERR(fmi2SetBoolean(a, NULL, 1, bv));
        RECOVER(a);
        /* nvr = 0 with NULL arrays is fine */
        OK(fmi2GetReal(a, NULL, 0, NULL));
        OK(fmi2SetReal(a, NULL, 0, NULL));

        /* FMU state: truncated, garbage and foreign bytes */
        {
            fmi2FMUstate st = NULL, out = NULL;
            size_t size = 0;
            OK(fmi2GetFMUstate(a, &st));
            OK(fmi2SerializedFMUstateSize(a, st, &size));
            fmi2Byte *bytes = (fmi2Byte *)malloc(size + 16);
            fmi2Byte *junk = (fmi2Byte *)malloc(size);
            REQUIRE(bytes && junk, "out of memory");
            OK(fmi2SerializeFMUstate(a, st, bytes, size));
            OK(fmi2FreeFMUstate(a, &st));

            ERR(fmi2SerializeFMUstate(a, NULL, bytes, size)); /* no state to serialise */
            RECOVER(a);
            OK(fmi2GetFMUstate(a, &st));
            ERR(fmi2SerializeFMUstate(a, st, bytes, size - 1)); /* buffer too small */
            OK(fmi2FreeFMUstate(a, &st));
            RECOVER(a);
            OK(fmi2GetFMUstate(a, &st));
            OK(fmi2SerializeFMUstate(a, st, bytes, size));
            OK(fmi2FreeFMUstate(a, &st));

            ERR(fmi2DeSerializeFMUstate(a, bytes, size - 1, &out)); /* truncated */
            REQUIRE(!out, "a failed fmi2DeSerializeFMUstate returned a state");
            RECOVER(a);
            ERR(fmi2DeSerializeFMUstate(a, bytes, size / 2, &out));
            REQUIRE(!out, "a failed fmi2DeSerializeFMUstate returned a state");
            RECOVER(a);
            ERR(fmi2DeSerializeFMUstate(a, bytes, 0, &out));
            RECOVER(a);
            ERR(fmi2DeSerializeFMUstate(a, bytes, size + 16, &out)); /* too long */
            RECOVER(a);
            ERR(fmi2DeSerializeFMUstate(a, NULL, size, &out));
            RECOVER(a);
            unsigned int seed = 12345u;
            for (size_t k = 0; k < size; k++) {
                seed = seed * 1103515245u + 12345u;
                junk[k] = (fmi2Byte)(seed >> 16);
            }
            ERR(fmi2DeSerializeFMUstate(a, junk, size, &out)); /* garbage of the right length */
            REQUIRE(!out, "a failed fmi2DeSerializeFMUstate returned a state");
            RECOVER(a);
            memcpy(junk, bytes, size);
            junk[0] ^= 0x55; /* corrupt header */
            ERR(fmi2DeSerializeFMUstate(a, junk, size, &out));
            RECOVER(a);
            memcpy(junk, bytes, size);
            junk[10] ^= 0x01; /* another build's token */
            ERR(fmi2DeSerializeFMUstate(a, junk, size, &out));
            RECOVER(a);
            /* the genuine bytes still deserialise */
            OK(fmi2DeSerializeFMUstate(a, bytes, size, &out));
            REQUIRE(out, "fmi2DeSerializeFMUstate gave no state");
            OK(fmi2SetFMUstate(a, out));
            OK(fmi2FreeFMUstate(a, &out));
            ERR(fmi2SetFMUstate(a, NULL));
            RECOVER(a);
            ERR(fmi2GetFMUstate(a, NULL));
            RECOVER(a);
            free(bytes);
            free(junk);
        }

        /* fmi2Instantiate refuses a wrong GUID, Model Exchange and an empty name, without leaking */
        {
            long before = log_count[fmi2Error];
            REQUIRE(!fmi2Instantiate("x", fmi2CoSimulation, "{not-the-guid}", RESOURCE_LOCATION, &callbacks, fmi2False,
                                     fmi2False),
                    "fmi2Instantiate accepted a wrong GUID");
            REQUIRE(!fmi2Instantiate("x", fmi2CoSimulation, NULL, RESOURCE_LOCATION, &callbacks, fmi2False,
                                     fmi2False),
                    "fmi2Instantiate accepted a NULL GUID");
            REQUIRE(!fmi2Instantiate("x", fmi2ModelExchange, INSTANTIATION_TOKEN, RESOURCE_LOCATION, &callbacks,
                                     fmi2False, fmi2False),
                    "fmi2Instantiate accepted Model Exchange");
            REQUIRE(!fmi2Instantiate("", fmi2CoSimulation, INSTANTIATION_TOKEN, RESOURCE_LOCATION, &callbacks,
                                     fmi2False, fmi2False),
                    "fmi2Instantiate accepted an empty instance name");
            REQUIRE(log_count[fmi2Error] >= before + 4, "a refused fmi2Instantiate logged no error");
            REQUIRE(!fmi2Instantiate("x", fmi2CoSimulation, INSTANTIATION_TOKEN, RESOURCE_LOCATION, NULL, fmi2False,
                                     fmi2False),
                    "fmi2Instantiate accepted NULL callbacks");
#ifdef UNIT_RESOURCES
            /* a unit that reads its resources refuses a location it cannot read them from, with a message */
            static const char *const nowhere[] = {NULL, "", "file:///nowhere/", "http://host/resources/",
                                                  "file://host/resources/", "relative/resources", "file:///bad%zz/",
                                                  "file:///bad%00/", "file:///trailing%"};
            for (size_t k = 0; k < sizeof nowhere / sizeof *nowhere; k++) {
                long errors = log_count[fmi2Error];
                REQUIRE(!fmi2Instantiate("x", fmi2CoSimulation, INSTANTIATION_TOKEN, nowhere[k], &callbacks, fmi2False,
                                         fmi2False),
                        "fmi2Instantiate accepted the resource location '%s'", nowhere[k] ? nowhere[k] : "(null)");
                REQUIRE(log_count[fmi2Error] > errors, "the resource location '%s' was refused without a message",
                        nowhere[k] ? nowhere[k] : "(null)");
            }
#endif
        }
        /* a NULL instance is an error, never a crash */
        check_status(fmi2DoStep(NULL, 0.0, H, fmi2True), fmi2Error, "fmi2DoStep(NULL)", __LINE__);
        check_status(fmi2GetReal(NULL, real_vr, 1, v), fmi2Error, "fmi2GetReal(NULL)", __LINE__);
        check_status(fmi2Reset(NULL), fmi2Error, "fmi2Reset(NULL)", __LINE__);
        check_status(fmi2ExitInitializationMode(NULL), fmi2Error, "fmi2ExitInitializationMode(NULL)", __LINE__);
        /* the instance still works */
        for (long k = 3; k < 10; k++) step(a, k, 0.0, NULL, __LINE__);
    }

    /* --- 5. invalid parameters --------------------------------------------------------------------------- */
    printf("drive_unit: invalid parameters\n");
    {
        int reservoir = find_real("reservoirVolume");
        if (reservoir >= 0 && REAL_CAUSALITY[reservoir] == CAUSALITY_PARAMETER) {
            double minus_one = -1.0;
            OK(fmi2Reset(a));
            OK(fmi2SetReal(a, &real_vr[reservoir], 1, &minus_one));
            OK(fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0));
            OK(fmi2EnterInitializationMode(a));
            ERR(fmi2ExitInitializationMode(a));
            REQUIRE(strstr(errors_since_mark, REAL_NAME[reservoir]), "the error does not name %s: %s",
                    REAL_NAME[reservoir], errors_since_mark);
            RECOVER(a);
        }
        REQUIRE(n_par > 0, "the unit has no Real parameter");
        int k = par_idx[0];
        double nan = NAN;
        OK(fmi2Reset(a));
        OK(fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        OK(fmi2EnterInitializationMode(a));
        OK(fmi2SetReal(a, &real_vr[k], 1, &nan));
        ERR(fmi2ExitInitializationMode(a));
        REQUIRE(strstr(errors_since_mark, REAL_NAME[k]), "the error for %s = NaN does not name it: %s", REAL_NAME[k],
                errors_since_mark);
        RECOVER(a);
        /* reading a calculated parameter in initialization mode with a bad parameter fails the same way */
        OK(fmi2Reset(a));
        OK(fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        OK(fmi2EnterInitializationMode(a));
        OK(fmi2SetReal(a, &real_vr[k], 1, &nan));
        {
            double v[N_REAL];
            ERR(fmi2GetReal(a, real_vr, N_REAL, v));
        }
        RECOVER(a);
    }

    /* --- 6. free ----------------------------------------------------------------------------------------- */
    OK(fmi2Terminate(a));
    OK(fmi2Reset(a));
    fmi2FreeInstance(a);
    fmi2FreeInstance(b); /* without fmi2Terminate: allowed in every state */
    fmi2FreeInstance(NULL);
    free(trajectory);
    free(replay);
    REQUIRE(live_allocations == 0, "%ld allocations through allocateMemory were not freed", live_allocations);
    REQUIRE(log_bad_env == 0, "%ld log messages came with the wrong componentEnvironment", log_bad_env);
    REQUIRE(log_other == 0, "%ld log messages had an invalid status", log_other);

    printf("drive_unit: OK ok=%ld warning=%ld discard=%ld error=%ld fatal=%ld pending=%ld\n", log_count[fmi2OK],
           log_count[fmi2Warning], log_count[fmi2Discard], log_count[fmi2Error], log_count[fmi2Fatal],
           log_count[fmi2Pending]);
    return 0;
}
