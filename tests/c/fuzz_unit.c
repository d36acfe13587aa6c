/* fuzz_unit: random FMI 2.0 call sequences against one railcosim unit, built with AddressSanitizer and UBSan.
 *
 * Compiled into one executable with the unit's flat sources, like drive_unit.c. A program is a string of bytes;
 * each operation takes what it needs from it: which call, which of three instances, which value references
 * (mostly valid, sometimes not), which values (NaN, infinities, huge, tiny, zero, negative, start values), which
 * steps (zero, negative, NaN, huge), in any order, so most calls come in the wrong phase of the state machine.
 *
 * What must hold, checked after every call: the status is one of fmi2OK ... fmi2Pending; a call on a live instance
 * that returns fmi2Error or fmi2Fatal has logged a message through the logger; after every program all instances
 * and FMU states are freed and no allocation is left. Crashes, leaks, hangs and undefined behaviour are the
 * sanitizers' and the caller's (a timeout) to see.
 *
 *   fuzz_unit SEED PROGRAMS LENGTH     random programs from a seed (the test suite: a short run)
 *   fuzz_unit FILE...                  the programs in these files (to replay one)
 * With -DLIBFUZZER it is a libFuzzer target instead (clang -fsanitize=fuzzer,address,undefined). */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define UNIT_VARIABLE_TABLES
#include "unit_variables.h"

/* the unit's resources/ folder as a URI, for a unit that reads one (tests/test_fuzz.py defines it) */
#ifndef RESOURCE_LOCATION
#define RESOURCE_LOCATION "file:///nowhere"
#endif

#define SLOTS 3

static long messages, live_allocations, steps_done;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category; (void)message;
    messages++;
}

static void *allocate(size_t n, size_t size) {
    void *p = calloc(n, size);
    if (p) live_allocations++;
    return p;
}

static void deallocate(void *p) {
    if (p) live_allocations--;
    free(p);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, allocate, deallocate, NULL, NULL};

typedef struct {
    const uint8_t *p;
    size_t n, i;
} Bytes;

static unsigned next(Bytes *b) { return b->i < b->n ? b->p[b->i++] : 0u; }

static double value(Bytes *b, int real_index) {
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 1e-3, -1e-3, 1e300, -1e300, 1e-300, DBL_MAX, -DBL_MAX,
                                     DBL_MIN, 5e-324, 1e30, 0.5, 100.0};
    unsigned k = next(b);
    if (k < 16) return special[k];
    if (k < 24) return NAN;
    if (k < 32) return k & 1 ? INFINITY : -INFINITY;
    if (k < 128 && real_index >= 0) return REAL_START[real_index] * (1.0 + ((double)k - 80.0) * 0.01);
    return ((double)k - 192.0) * 1e-3;
}

static double step(Bytes *b) {
    static const double steps[] = {1e-3, 1e-3, 5e-4, 1e-2, 1e-4, 0.0, -1e-3, NAN, INFINITY, 1e30, 1e4, 2e-3};
    return steps[next(b) % (sizeof steps / sizeof steps[0])];
}

static fmi2ValueReference vref(Bytes *b, const unsigned int *vrs, int n, int *index) {
    unsigned k = next(b);
    *index = -1;
    if (k < 16) return (fmi2ValueReference)(k < 8 ? 0xFFFFFFFFu : 100000u + k);
    if (n == 0) return 7777u;
    *index = (int)(k % (unsigned)n);
    return vrs[*index];
}

static void check(fmi2Status status, const char *call, int live, long before) {
    if ((int)status < (int)fmi2OK || (int)status > (int)fmi2Pending) {
        fprintf(stderr, "fuzz_unit: %s returned %d, not an fmi2Status\n", call, (int)status);
        abort();
    }
    if (live && (status == fmi2Error || status == fmi2Fatal) && messages == before) {
        fprintf(stderr, "fuzz_unit: %s returned %s without a message through the logger\n", call,
                status == fmi2Error ? "fmi2Error" : "fmi2Fatal");
        abort();
    }
}

#define CALL(live, expr) do { long before_ = messages; check((expr), #expr, (live), before_); } while (0)

static void run_program(const uint8_t *data, size_t size) {
    (void)real_index, (void)integer_index, (void)boolean_index; /* the header's lookups, used by the runtime */
    Bytes b = {data, size, 0};
    fmi2Component inst[SLOTS] = {NULL, NULL, NULL};
    fmi2FMUstate state[SLOTS] = {NULL, NULL, NULL};
    double t[SLOTS] = {0.0, 0.0, 0.0};
    fmi2Byte blob[1 << 16];
    while (b.i < b.n) {
        unsigned op = next(&b) % 26, s = next(&b) % SLOTS;
        if (!inst[s] && next(&b) % 8) op = 0; /* mostly calls on a live instance: they reach the physics */
        fmi2Component c = inst[s];
        int live = c != NULL;
        fmi2ValueReference vr[4];
        fmi2Real reals[4];
        fmi2Integer ints[4], order[4];
        fmi2Boolean bools[4];
        fmi2String strings[4] = {"", NULL, "x", ""};
        size_t n = 1 + next(&b) % 4;
        int index;
        for (size_t k = 0; k < n; k++) {
            vr[k] = vref(&b, REAL_VR, N_REAL, &index);
            reals[k] = value(&b, index);
            ints[k] = (fmi2Integer)next(&b) - 128;
            bools[k] = (fmi2Boolean)(next(&b) % 3);
            order[k] = (fmi2Integer)(next(&b) % 4);
        }
        switch (op) {
        case 0: {
            if (c) break;
            unsigned how = next(&b) % 8;
            const char *token = how == 1 ? "{not-the-token}" : INSTANTIATION_TOKEN;
            long before = messages;
            inst[s] = fmi2Instantiate(how == 2 ? "" : "fuzz", how == 3 ? fmi2ModelExchange : fmi2CoSimulation,
                                      token, how == 4 ? NULL : how == 7 ? "file:///nowhere" : RESOURCE_LOCATION,
                                      how == 5 ? NULL : &CALLBACKS,
                                      fmi2False, (fmi2Boolean)(how == 6));
            if (!inst[s] && how != 5 && messages == before) {
                fprintf(stderr, "fuzz_unit: fmi2Instantiate (variant %u) failed without a message\n", how);
                abort();
            }
            t[s] = 0.0;
            break;
        }
        case 1:
            if (state[s] && c) CALL(1, fmi2FreeFMUstate(c, &state[s]));
            state[s] = NULL;
            fmi2FreeInstance(c);
            inst[s] = NULL;
            break;
        case 2: t[s] = isfinite(reals[0]) ? reals[0] : 0.0;
                CALL(live, fmi2SetupExperiment(c, bools[0], reals[1], reals[0], bools[1], reals[2])); break;
        case 3: CALL(live, fmi2EnterInitializationMode(c)); break;
        case 4: CALL(live, fmi2ExitInitializationMode(c)); break;
        case 5: CALL(live, fmi2Terminate(c)); break;
        case 6: t[s] = 0.0; CALL(live, fmi2Reset(c)); break;
        case 7: case 8: CALL(live, fmi2SetReal(c, vr, n, reals)); break;
        case 9: CALL(live, fmi2GetReal(c, vr, n, reals)); break;
        case 10: CALL(live, fmi2SetInteger(c, vr, n, ints)); break;
        case 11: CALL(live, fmi2GetInteger(c, vr, n, ints)); break;
        case 12: CALL(live, fmi2SetBoolean(c, vr, n, bools)); break;
        case 13: CALL(live, fmi2GetBoolean(c, vr, n, bools)); break;
        case 14: CALL(live, fmi2SetString(c, vr, n, strings)); break;
        case 15: CALL(live, fmi2GetString(c, vr, n, strings)); break;
        case 16: case 17: {
            double h = step(&b), at = next(&b) % 5 ? t[s] : value(&b, -1);
            long before = messages;
            fmi2Status st = fmi2DoStep(c, at, h, bools[0]);
            check(st, "fmi2DoStep", live, before);
            if (st == fmi2OK) t[s] = at + h, steps_done++;
            break;
        }
        case 18: CALL(live, fmi2SetRealInputDerivatives(c, vr, n, order, reals)); break;
        case 19: CALL(live, fmi2GetRealOutputDerivatives(c, vr, n, order, reals)); break;
        case 20:
            if (!c) break;
            if (state[s]) CALL(1, fmi2SetFMUstate(c, state[s]));
            else CALL(1, fmi2GetFMUstate(c, &state[s]));
            break;
        case 21: {
            if (!c || !state[s]) break;
            size_t size = 0;
            CALL(1, fmi2SerializedFMUstateSize(c, state[s], &size));
            if (size == 0 || size > sizeof blob) break;
            CALL(1, fmi2SerializeFMUstate(c, state[s], blob, size));
            size_t cut = next(&b) % 4 == 0 ? size / 2 : size;  /* a short blob, or a flipped byte */
            if (next(&b) % 4 == 0) blob[next(&b) % size] ^= (fmi2Byte)(1 + next(&b) % 255);
            fmi2FMUstate copy = NULL;
            CALL(1, fmi2DeSerializeFMUstate(c, blob, cut, &copy));
            if (copy) {
                CALL(1, fmi2SetFMUstate(c, copy));
                CALL(1, fmi2FreeFMUstate(c, &copy));
            }
            break;
        }
        case 22: {
            fmi2Status status;
            fmi2Real r;
            fmi2Integer i;
            fmi2Boolean bo;
            fmi2String str;
            CALL(live, fmi2GetStatus(c, (fmi2StatusKind)(next(&b) % 4), &status));
            CALL(live, fmi2GetRealStatus(c, (fmi2StatusKind)(next(&b) % 4), &r));
            CALL(live, fmi2GetIntegerStatus(c, (fmi2StatusKind)(next(&b) % 4), &i));
            CALL(live, fmi2GetBooleanStatus(c, (fmi2StatusKind)(next(&b) % 4), &bo));
            CALL(live, fmi2GetStringStatus(c, (fmi2StatusKind)(next(&b) % 4), &str));
            CALL(live, fmi2CancelStep(c));
            break;
        }
        case 23: case 24: { /* a proper start and a few steps, so that the calls reach the physics */
            if (!c) break;
            t[s] = 0.0;
            CALL(1, fmi2Reset(c));
            if (next(&b) % 2) CALL(1, fmi2SetReal(c, vr, n, reals)); /* parameters, maybe absurd ones */
            CALL(1, fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
            CALL(1, fmi2EnterInitializationMode(c));
            CALL(1, fmi2ExitInitializationMode(c));
            for (unsigned k = 1 + next(&b) % 16; k > 0; k--) {
                long before = messages;
                fmi2Status st = fmi2DoStep(c, t[s], 1e-3, fmi2True);
                check(st, "fmi2DoStep", 1, before);
                if (st != fmi2OK) break;
                t[s] += 1e-3, steps_done++;
            }
            break;
        }
        default: {
            const char *categories[3] = {"logStatusError", NULL, "noSuchCategory"};
            CALL(live, fmi2SetDebugLogging(c, bools[0], next(&b) % 4, next(&b) % 2 ? categories : NULL));
            break;
        }
        }
    }
    for (int s = 0; s < SLOTS; s++) {
        if (state[s] && inst[s]) CALL(1, fmi2FreeFMUstate(inst[s], &state[s]));
        fmi2FreeInstance(inst[s]);
    }
    if (live_allocations != 0) {
        fprintf(stderr, "fuzz_unit: %ld allocations left after freeing every instance and state\n",
                live_allocations);
        abort();
    }
}

#ifdef LIBFUZZER
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    run_program(data, size);
    return 0;
}
#else
int main(int argc, char **argv) {
    if (argc == 4 && atol(argv[2]) > 0) {
        uint64_t x = strtoull(argv[1], NULL, 10) * 0x9E3779B97F4A7C15ull + 1;
        long programs = atol(argv[2]), length = atol(argv[3]);
        uint8_t *data = malloc((size_t)length);
        if (!data) return 2;
        for (long k = 0; k < programs; k++) {
            for (long i = 0; i < length; i++) { /* xorshift64* */
                x ^= x >> 12, x ^= x << 25, x ^= x >> 27;
                data[i] = (uint8_t)((x * 0x2545F4914F6CDD1Dull) >> 56);
            }
            run_program(data, (size_t)length);
        }
        free(data);
        printf("fuzz_unit: OK, %ld programs of %ld bytes, %ld messages logged, %ld steps taken\n", programs, length,
               messages, steps_done);
        return 0;
    }
    for (int a = 1; a < argc; a++) {
        FILE *f = fopen(argv[a], "rb");
        if (!f) { fprintf(stderr, "fuzz_unit: cannot read %s\n", argv[a]); return 2; }
        static uint8_t data[1 << 20];
        size_t n = fread(data, 1, sizeof data, f);
        fclose(f);
        run_program(data, n);
    }
    printf("fuzz_unit: OK, %d programs\n", argc - 1);
    return 0;
}
#endif
