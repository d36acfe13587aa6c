/* A unit that crashes: every call succeeds (values read as zero) until fmi2DoStep, which dies of SIGSEGV, as a
 * foreign unit with a bug would. For the test that a crashing GA evaluation is recorded, not fatal. */
#include <signal.h>
#include <stdlib.h>

#include "fmi2Functions.h"

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Component fmi2Instantiate(fmi2String n, fmi2Type type, fmi2String g, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)n; (void)type; (void)g; (void)res; (void)cb; (void)vis; (void)log;
    return calloc(1, 16);
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
#include "fmi2_trivial.h" /* logging, set-up, initialisation and termination: nothing to do */
OK(fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Real x[]))
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Real x[]) {
    (void)c; (void)v;
    for (size_t i = 0; i < n; i++) x[i] = 0.0;
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)c; (void)t; (void)h; (void)noSet;
    raise(SIGSEGV);
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }
#include "fmi2_unsupported.h"
